"""Benchmark: the closed-loop offline flight on the chip path against the message path.

The same campaign (default ``fpga_fig10_chip``: waypoint mission, 4 sensors, accel noise and the MISO
open circuit; ``--duration`` shortens it, faults beyond the end do nothing) is flown by
``hil_campaigns.closedloop.fly`` twice, with ``dut.path`` ``message`` and ``chip``, no twin and no
bag: the loop alone (dynamics, sensor models, DUT). For the chip path it also reports the share of
the chip side (``ChipDut.push``: physical samples into the emulators, NAV-PVT framing) and of the
board (``Board.run_until``: PX4's driver loops over the emulated buses). Process CPU time is the
figure (the machine is shared); real-time factor = sim seconds / CPU seconds, best of ``--repeat``,
after a warm-up flight (imports, numba caches).

    .venv/bin/python bench/bench_chip_path.py [--campaign fpga_fig10_chip] [--duration 30] [--repeat 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable
from typing import Any


def _timed(cls: Any, name: str, acc: dict[str, float]) -> None:
    """Wrap ``cls.name`` so its process CPU time adds up in ``acc[name]`` (bench only)."""
    fn: Callable[..., Any] = getattr(cls, name)

    def wrapper(*a: Any, **kw: Any) -> Any:
        t0 = time.process_time()
        try:
            return fn(*a, **kw)
        finally:
            acc[name] = acc.get(name, 0.0) + time.process_time() - t0

    setattr(cls, name, wrapper)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", default="fpga_fig10_chip")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()

    from hil_autopilot.board import Board
    from hil_campaigns.campaign import load_campaign
    from hil_campaigns.closedloop import fly
    from hil_campaigns.closedloop_chip import ChipDut
    from hil_campaigns.runner.models import sim_kwargs
    from hil_campaigns.runner.offline import sensor_factory

    acc: dict[str, float] = {}
    _timed(ChipDut, "push", acc)
    _timed(Board, "run_until", acc)
    base = load_campaign(args.campaign)
    rows = []
    for path in ("message", "chip"):
        c = dataclasses.replace(base, duration_s=min(args.duration, base.duration_s),
                                dut=dataclasses.replace(base.dut, path=path, twin=False))
        warm = dataclasses.replace(c, duration_s=2.0)
        fly(warm, warm.dut, sim_kwargs(warm), sensor_factory(warm))
        best = None
        for _ in range(args.repeat):
            acc.clear()
            t0, w0 = time.process_time(), time.perf_counter()
            flight = fly(c, c.dut, sim_kwargs(c), sensor_factory(c))
            cpu, wall = time.process_time() - t0, time.perf_counter() - w0
            if best is None or cpu < best[0]:
                best = (cpu, wall, dict(acc), flight)
        assert best is not None
        cpu, wall, parts, flight = best
        rows.append((path, c.duration_s, cpu, wall, parts))
        print(f"{path:8s} {c.duration_s:6.1f} s sim  {cpu:7.2f} s CPU  {c.duration_s / cpu:6.1f}x  "
              f"(wall {wall:6.2f} s, {c.duration_s / wall:5.1f}x)")
        if path == "chip":
            print(f"         chip side (ChipDut.push) {parts.get('push', 0.0):6.2f} s CPU, "
                  f"board drivers (Board.run_until) {parts.get('run_until', 0.0):6.2f} s CPU")
            print(f"         drivers: {getattr(flight.log, 'drivers', {})}")
    if len(rows) == 2:
        print(f"chip path / message path CPU: {rows[1][2] / rows[0][2]:.2f}")


if __name__ == "__main__":
    main()
