"""Benchmark: the constellation GNSS receiver, 60 s campaign at 10 Hz, 31 satellites, all error sources.

Target (issue 8): >= 50x real time offline with the EKF. Prints wall time and real-time factor per
receiver filter and per batching (one call for the whole run; 1 s batches; one call per solution, as a
live node would), through the GnssReceiver interface (clean twin + faulted solution, conversion to
GnssSample) and for the receiver core alone. Each figure is the best of ``--repeat`` runs (the machine
is shared; take ratios, not absolutes).

    .venv/bin/python bench/bench_gnss.py [--repeat 3] [--duration 60] [--rate 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    sys.path.insert(0, str(ROOT / "src" / pkg))

from hil_faults.models.fault import FaultCase  # noqa: E402
from hil_sensors.models.config import load_sensor_config  # noqa: E402
from hil_sensors.models.gnss_constellation.config import parse_constellation_config  # noqa: E402
from hil_sensors.models.gnss_constellation.receiver import ConstellationReceiver  # noqa: E402
from hil_sensors.models.gnss_constellation.scenario import level_flight_truth  # noqa: E402
from hil_sensors.models.gnss_receivers import make_gnss_receiver  # noqa: E402


def _faults() -> list[FaultCase]:
    # the three GNSS faults of ADAHRS Table 4, squeezed into 60 s, so the fault paths are timed too
    return [
        FaultCase(fault_id="pll", target="gnss0", layer="receiver", mode="pll_loss", onset_s=10.0, duration_s=8.0),
        FaultCase(fault_id="sats", target="gnss0", layer="receiver", mode="sat_loss", params={"fraction": 0.5},
                  onset_s=25.0, duration_s=8.0, seed=4),
        FaultCase(fault_id="kf", target="gnss0", layer="receiver", mode="filter_freeze", onset_s=40.0,
                  duration_s=8.0),
    ]


def best_of(repeat: int, fn) -> float:  # type: ignore[no-untyped-def]
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return float(best)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=60.0, help="campaign length [s]")
    ap.add_argument("--rate", type=float, default=10.0, help="solution rate [Hz]")
    args = ap.parse_args(argv)
    truth = level_flight_truth(args.duration + 1.0, 100.0, speed_mps=50.0, turn_rate_dps=3.0)
    period = int(round(1e9 / args.rate))
    t = np.arange(1, int(args.duration * args.rate) + 1, dtype=np.int64) * period
    chip = load_sensor_config(ROOT / "config" / "sensors" / "ublox_m8n.yaml")
    const = parse_constellation_config({})
    print(f"constellation receiver: {args.duration:g} s at {args.rate:g} Hz = {t.size} solutions, "
          f"{len(const.almanac)} satellites, all error sources on, faults: PLL loss, satellite loss, freeze")
    print(f"{'filter':<6} {'path':<34} {'wall [s]':>9} {'x real time':>12}")
    for filt in ("ekf", "wls", "ukf"):
        cfg = dataclasses.replace(chip, fidelity="constellation", rate_hz=args.rate,
                                  constellation={"filter": filt})

        def whole(batch: int, cfg=cfg) -> None:  # type: ignore[no-untyped-def]
            rx = make_gnss_receiver(cfg, "gnss0", _faults())
            rng = np.random.default_rng(0)
            for i in range(0, t.size, batch):
                rx.measure(truth, t[i:i + batch], rng)

        def core(filt=filt) -> None:  # type: ignore[no-untyped-def]
            rx = ConstellationReceiver(const.with_filter(filt), "gnss0", _faults())
            rx.process(truth, t, np.random.default_rng(0))

        runs = [("GnssReceiver.measure, one call", lambda: whole(t.size)),
                ("GnssReceiver.measure, 1 s batches", lambda: whole(int(args.rate)))]
        if filt == "ekf":
            runs.append(("GnssReceiver.measure, per solution", lambda: whole(1)))
        runs.append(("receiver core, one call", core))
        for name, fn in runs:
            wall = best_of(args.repeat, fn)
            print(f"{filt:<6} {name:<34} {wall:9.3f} {args.duration / wall:12.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
