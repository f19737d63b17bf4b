"""Benchmark of the fault library: faults applied to 60 s of 1 kHz 3-axis data (us per sample).

    .venv/bin/python bench/bench_faults.py [--repeat 3]

For each measurement mode alone, the default campaign's three faults and a six-fault mix it times
``pre`` + ``post`` over the whole 60 s at once, in 1 s batches (what the offline runner and the
sensor nodes do) and sample by sample for the first second (the worst case of a live node); then
``apply_bus_faults`` per 15-byte SPI burst and ``receiver_effects`` at 5 Hz. Best of --repeat.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src" / pkg))

from hil_faults.models import catalog  # noqa: E402
from hil_faults.models.communication import apply_bus_faults  # noqa: E402
from hil_faults.models.fault import FaultCase  # noqa: E402
from hil_faults.models.measurement import MeasurementFaults  # noqa: E402
from hil_faults.models.receiver import receiver_effects  # noqa: E402

RATE_HZ = 1000
DURATION_S = 60
N = RATE_HZ * DURATION_S
T = np.arange(N, dtype=np.int64) * (1_000_000_000 // RATE_HZ)
U = np.random.default_rng(1).normal([0.0, 0.0, -9.81], 0.05, size=(N, 3))
FS = 16 * 9.80665

MAG = {"scale": 1.5, "bias": 0.5, "noise": 10.0, "vibration": 2.0, "temperature": 1.0, "delayed": 0.02,
       "drift": 0.1, "wrong": 3.0, "spike": 50.0, "slow": 4.0}
PARAMS = {"noise": {"std": 0.3}, "spike": {"samples": 2, "train_period_s": 1.0}}
INTER = {"intermittent": dict(intermittency="periodic", period_s=1.0, duty=0.3)}


def fault(mode: str, **kw: object) -> FaultCase:
    base: dict[str, object] = dict(fault_id=mode, target="imu0", quantity="accel", mode=mode,
                                   magnitude=MAG.get(mode, 0.0), params=PARAMS.get(mode, {}),
                                   onset_s=10.0, duration_s=40.0, seed=3)
    base.update(INTER.get(mode, {}))
    base.update(kw)
    return FaultCase(**base).validate()  # type: ignore[arg-type]


def best(fn: Callable[[], None], repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def run_chain(faults: list[FaultCase], batch: int, n: int = N) -> None:
    m = MeasurementFaults(faults, "imu0", "accel", 3, FS)
    for i in range(0, n, batch):
        t, u = T[i:i + batch], U[i:i + batch]
        pre = m.pre(t)
        m.post(t, u * pre.scale + pre.bias + pre.extra_noise)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sets: list[tuple[str, list[FaultCase]]] = [("(no fault)", [])]
    sets += [(m, [fault(m)]) for m in catalog.modes("measurement")]
    sets.append(("default campaign (3)", [fault("bias", axes_mask=1), fault("noise", fault_id="n", onset_s=20.0),
                                          fault("stuck", onset_s=30.0)]))
    mix = [fault("stuck", intermittency="random", rate_hz=2.0), fault("spike"), fault("delayed"),
           fault("slow"), fault("garbage", axes_mask=4, onset_s=40.0), fault("noise")]
    sets.append(("six-fault mix", mix))
    print(f"measurement faults, {DURATION_S} s of {RATE_HZ} Hz x 3 axes (pre + post), us per sample")
    print(f"{'faults':<22} {'one batch':>10} {'1 s batches':>12} {'per sample':>11}")
    for name, faults in sets:
        whole = best(lambda f=faults: run_chain(f, N), args.repeat) / N * 1e6
        per_s = best(lambda f=faults: run_chain(f, RATE_HZ), args.repeat) / N * 1e6
        # per-sample calls on the first second after the onset (inside the windows)
        single = best(lambda f=faults: run_chain([g.replace(onset_s=0.0) for g in f], 1, RATE_HZ),
                      args.repeat) / RATE_HZ * 1e6
        print(f"{name:<22} {whole:>10.3f} {per_s:>12.3f} {single:>11.1f}")

    frame = bytes(range(15))
    bus = [FaultCase(fault_id="n", target="imu0", layer="communication", mode="noise", params={"ber": 1e-3},
                     onset_s=0.0, seed=1).validate(),
           FaultCase(fault_id="o", target="imu0", layer="communication", mode="open",
                     params={"byte_offset": 1, "byte_count": 2}, onset_s=0.0).validate()]
    n_tr = 5000

    def transfers() -> None:
        for i in range(n_tr):
            apply_bus_faults(frame, bus, int(T[i]), "miso")

    print(f"\napply_bus_faults, 15-byte transfer, noise + open: {best(transfers, args.repeat) / n_tr * 1e6:.1f} "
          "us per transfer")
    rx = [FaultCase(fault_id="p", target="gnss0", layer="receiver", mode="pll_loss", onset_s=16, duration_s=30),
          FaultCase(fault_id="s", target="gnss0", layer="receiver", mode="sat_loss", magnitude=4, onset_s=60,
                    duration_s=30)]
    t5 = np.arange(0, DURATION_S * 5 * 3, dtype=np.int64) * 200_000_000
    dt = best(lambda: receiver_effects(rx, "gnss0", t5), args.repeat)
    print(f"receiver_effects, {t5.size} GNSS epochs at once: {dt / t5.size * 1e6:.2f} us per epoch")
    eff = receiver_effects(rx, "gnss0", t5)
    prns = np.arange(1, 17)
    dt = best(lambda: [eff.dropped_prns(prns, int(t)) for t in t5[300:450]], args.repeat)
    print(f"dropped_prns, 16 visible, during sat_loss: {dt / 150 * 1e6:.1f} us per epoch")
    return 0


if __name__ == "__main__":
    sys.exit(main())
