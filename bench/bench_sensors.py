"""Offline generation of all four sensors (no ROS): real-time factor of the measurement models.

    python bench/bench_sensors.py [--seconds 60] [--repeat 5] [--truth truth.npz]

Truth: a recorded TruthBatch (``np.savez`` of ``TruthBatch.to_dict()``) or, by default, a
synthetic 1 kHz climbing circle with wind. Each sensor runs its shipped chip file at its default
rate (IMU 1 kHz publish with 8 kHz gyro / 4 kHz accel chip samples, mag 50 Hz, baro 100 Hz, GNSS
5 Hz) as one whole-flight call. Prints the best of ``--repeat`` runs per sensor (process CPU time
and wall time: the machine is shared, CPU time is the stable figure), the total and the real-time
factor (target >= 1000x), then the per-call cost of the node path (one sample per call).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hil_dynamics.models.state import TruthBatch
from hil_sensors.models.baro import BaroModel
from hil_sensors.models.config import load_chip
from hil_sensors.models.gnss import make_gnss_receiver
from hil_sensors.models.imu import ImuModel
from hil_sensors.models.mag import MagModel
from hil_sensors.models.synthetic import circle_truth


def _models():
    return {
        "imu (icm20689)": ImuModel(load_chip("icm20689")),
        "mag (ist8310)": MagModel(load_chip("ist8310")),
        "baro (ms5611)": BaroModel(load_chip("ms5611")),
        "gnss (ublox_m8n)": make_gnss_receiver(load_chip("ublox_m8n")),
    }


def _times(model, truth: TruthBatch) -> np.ndarray:
    return np.arange(0, int(truth.t_ns[-1]) + 1, model.period_ns, dtype=np.int64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--truth", default=None, help="npz of TruthBatch.to_dict() (default: synthetic circle)")
    args = ap.parse_args()
    if args.truth:
        with np.load(args.truth) as z:
            truth = TruthBatch.from_dict({k: z[k] for k in z.files})
    else:
        truth = circle_truth(args.seconds)
    flight_s = (int(truth.t_ns[-1]) - int(truth.t_ns[0])) * 1e-9
    print(f"truth: {len(truth)} samples, {flight_s:.1f} s")
    best: dict[str, float] = {}
    wall: dict[str, float] = {}
    counts: dict[str, int] = {}
    for name, model in _models().items():  # warm-up: numba caches, imports
        model.measure(truth.slice(0, 3), _times(model, truth.slice(0, 3)), np.random.default_rng(0))
    for r in range(args.repeat):
        for name, model in _models().items():
            t = _times(model, truth)
            c0, w0 = time.process_time(), time.perf_counter()
            s = model.measure(truth, t, np.random.default_rng(r))
            c1, w1 = time.process_time(), time.perf_counter()
            best[name] = min(best.get(name, np.inf), c1 - c0)
            wall[name] = min(wall.get(name, np.inf), w1 - w0)
            counts[name] = len(s)
    total = sum(best.values())
    total_wall = sum(wall.values())
    for name, dt in best.items():
        print(f"  {name:18s} {counts[name]:7d} samples  cpu {dt * 1e3:7.1f} ms  wall {wall[name] * 1e3:7.1f} ms  "
              f"{flight_s / dt:8.0f}x real time (cpu)")
    print(f"all four sensors: cpu {total * 1e3:.1f} ms (wall {total_wall * 1e3:.1f} ms) for {flight_s:.0f} s -> "
          f"{flight_s / total:.0f}x real time by CPU time, {flight_s / total_wall:.0f}x by wall time "
          f"(best of {args.repeat})")

    # node path: one sample per call, the truth window the nodes keep
    print("node path (one sample per call):")
    for name, model in _models().items():
        t = _times(model, truth)[:200]
        rng = np.random.default_rng(0)
        lookback = int(round(getattr(model.cfg, "latency_s", 0.0) * 1e9)) + model.period_ns
        windows = []
        for tk in t:
            i0 = int(np.searchsorted(truth.t_ns, tk - lookback, side="right")) - 1
            i1 = int(np.searchsorted(truth.t_ns, tk, side="right"))
            windows.append(truth.slice(max(0, i0), i1))
        c0 = time.process_time()
        for tk, win in zip(t, windows, strict=True):
            model.measure(win, [tk], rng)
        per = (time.process_time() - c0) / len(t)
        print(f"  {name:18s} {per * 1e6:8.0f} us cpu per sample  (budget at {model.rate_hz:g} Hz: "
              f"{1e6 / model.rate_hz:.0f} us, {per * model.rate_hz * 100:.0f} % of one core)")


if __name__ == "__main__":
    main()
