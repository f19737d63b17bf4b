"""Benchmark: the reference autopilot (DUT) per 4 ms control period, 1 and 3 IMUs.

A 20 s hover is simulated (hil_dynamics, truth controller) and measured by the default sensor models
(hil_sensors: ICM-20689 1 kHz, IST8310 50 Hz, MS5611 100 Hz, u-blox M8N 5 Hz); the DUT starts airborne
and runs its whole period (EKF per IMU, selector, failsafes, mission, control, mixer) on that data.
Reported per period: ``update()`` (the Python API, inputs pushed beforehand), ``core.step`` called
directly (what a compiled loop pays, minus the dispatch), and ``push_imu`` of one period's block of 4
samples per IMU (what a closed loop pushing period by period adds). Median and p99 over the run, after a
warm-up (the numba cache is filled by the first run).

The closed loop's quality (hover and waypoint errors) is measured by ``bench/closed_loop_quality.py``.
Usage:
    .venv/bin/python bench/bench_autopilot.py [--seconds S]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("hil_common", "hil_autopilot", "hil_dynamics", "hil_sensors", "hil_faults")]

from hil_autopilot.models import core as C  # noqa: E402
from hil_autopilot.models.autopilot import ReferenceAutopilot  # noqa: E402
from hil_autopilot.models.mission import MissionItem  # noqa: E402
from hil_dynamics.models.sim import simulate  # noqa: E402
from hil_sensors.models.baro import BaroModel  # noqa: E402
from hil_sensors.models.config import load_chip  # noqa: E402
from hil_sensors.models.gnss_receivers import make_gnss_receiver  # noqa: E402
from hil_sensors.models.imu import ImuModel  # noqa: E402
from hil_sensors.models.mag import MagModel  # noqa: E402

PERIOD_NS = 4_000_000


def sensor_data(seconds: float, n_imu: int) -> tuple[object, list[object], object, object, object]:
    truth = simulate("quad_x_f450", {"type": "hover", "alt_m": 10.0}, seconds, seed=1)
    rng = np.random.default_rng(1)
    t_end = int(truth.t_ns[-1])
    imus = [ImuModel(load_chip("icm20689"), f"imu{i}").measure(truth, np.arange(0, t_end + 1, 1_000_000), rng)
            for i in range(n_imu)]
    slow = []
    for model in (MagModel(load_chip("ist8310")), BaroModel(load_chip("ms5611")),
                  make_gnss_receiver(load_chip("ublox_m8n"))):
        slow.append(model.measure(truth, np.arange(0, t_end + 1, model.period_ns), rng))
    return truth, imus, slow[0], slow[1], slow[2]


def make_dut(n_imu: int, truth: object, imus: list[object], mag: object, baro: object, gnss: object,
             push_imu: bool) -> ReferenceAutopilot:
    ap = ReferenceAutopilot("quad_x_f450", [MissionItem("hold", (0.0, 0.0, -10.0))], n_imu=n_imu,
                            imu_capacity=40_000, capacity=4_000)
    ap.airborne_start(0, truth.pos_ned_m[0], truth.vel_ned_mps[0], truth.quat_wxyz[0])  # type: ignore[attr-defined]
    if push_imu:
        for i, s in enumerate(imus):
            ap.push_imu(i, s.t_ns, s.faulted.gyro_frd_radps, s.faulted.accel_frd_mps2)  # type: ignore[attr-defined]
    ap.push_mag(0, mag.t_ns, mag.faulted * 1e4)  # type: ignore[attr-defined]
    ap.push_baro(0, baro.t_ns, baro.pressure_pa_faulted, baro.temp_degc_faulted)  # type: ignore[attr-defined]
    f = gnss.faulted  # type: ignore[attr-defined]
    for k in np.flatnonzero(gnss.valid):  # type: ignore[attr-defined]
        ap.push_gnss(0, int(gnss.t_ns[k]), int(f.fix_type[k]), float(f.lat_deg[k]), float(f.lon_deg[k]),  # type: ignore[attr-defined]
                     float(f.alt_m[k]), f.vel_ned_mps[k], float(f.h_acc_m[k]), float(f.v_acc_m[k]),
                     float(f.s_acc_mps[k]), int(f.satellites_used[k]))
    return ap


def bench(n_imu: int, seconds: float) -> dict[str, tuple[float, float]]:
    truth, imus, mag, baro, gnss = sensor_data(seconds, n_imu)
    n = int(seconds * 250) - 1
    out: dict[str, tuple[float, float]] = {}
    # 1. update() with every input pushed beforehand
    ap = make_dut(n_imu, truth, imus, mag, baro, gnss, push_imu=True)
    dt = np.empty(n)
    for k in range(n):
        t = (k + 1) * PERIOD_NS
        t0 = time.perf_counter_ns()
        ap.update(t)
        dt[k] = time.perf_counter_ns() - t0
    out["update()"] = (float(np.median(dt)) / 1e3, float(np.percentile(dt, 99)) / 1e3)
    assert ap.mode == "mission" and ap.armed, ap.mode
    # 2. core.step directly (a compiled loop's cost without the Python wrapper)
    ap = make_dut(n_imu, truth, imus, mag, baro, gnss, push_imu=True)
    a = ap.arrays
    for k in range(n):
        t = (k + 1) * PERIOD_NS
        t0 = time.perf_counter_ns()
        C.step(t, *a)
        dt[k] = time.perf_counter_ns() - t0
    out["core.step"] = (float(np.median(dt)) / 1e3, float(np.percentile(dt, 99)) / 1e3)
    # 3. push_imu of one period's 4 samples per IMU, then update()
    ap = make_dut(n_imu, truth, imus, mag, baro, gnss, push_imu=False)
    dp = np.empty(n)
    for k in range(n):
        t = (k + 1) * PERIOD_NS
        t0 = time.perf_counter_ns()
        for i, s in enumerate(imus):
            sl = slice(4 * k, 4 * k + 4)  # the samples stamped before the period at t
            ap.push_imu(i, s.t_ns[sl], s.faulted.gyro_frd_radps[sl], s.faulted.accel_frd_mps2[sl])  # type: ignore[attr-defined]
        dp[k] = time.perf_counter_ns() - t0
        ap.update(t)
    out["push_imu x n_imu"] = (float(np.median(dp)) / 1e3, float(np.percentile(dp, 99)) / 1e3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    bench(1, 2.0)  # warm-up / compile
    for n_imu in (1, 3):
        res = bench(n_imu, args.seconds)
        for name, (med, p99) in res.items():
            print(f"{n_imu} IMU  {name:18s} median {med:7.2f} us   p99 {p99:7.2f} us   per 4 ms period")


if __name__ == "__main__":
    main()
