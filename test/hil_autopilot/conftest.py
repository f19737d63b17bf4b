"""Shared rigs of the hil_autopilot tests: the platform (hil_dynamics truth, hil_sensors models) feeding
the DUT the way the lead's runner will (FRD body, NED, SI; magnetometer in gauss).

The DUT package never imports the platform; only these tests do, to make realistic sensor data with a
truth reference.
"""

from __future__ import annotations

import sys
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_dynamics.models.sim import Simulator
from hil_dynamics.models.state import TruthBatch
from hil_sensors.models.baro import BaroModel
from hil_sensors.models.config import load_chip
from hil_sensors.models.gnss_receivers import make_gnss_receiver
from hil_sensors.models.imu import ImuModel
from hil_sensors.models.mag import MagModel

GAUSS_PER_T = 1.0e4
CTRL_NS = 4_000_000


@dataclass
class Sensors:
    imus: list[Any]
    mags: list[Any]
    baros: list[Any]
    gnss: list[Any]
    rngs: dict[str, np.random.Generator] = field(default_factory=dict)


def make_sensors(n_imu: int = 1, seed: int = 7, faults: tuple[Any, ...] = ()) -> Sensors:
    imus = [ImuModel(load_chip("icm20689"), f"imu{i}", faults) for i in range(n_imu)]
    s = Sensors(imus, [MagModel(load_chip("ist8310"), "mag0", faults)], [BaroModel(load_chip("ms5611"), "baro0", faults)],
                [make_gnss_receiver(load_chip("ublox_m8n"), "gnss0", faults)])
    root = np.random.SeedSequence(seed)
    names = [f"imu{i}" for i in range(n_imu)] + ["mag0", "baro0", "gnss0"]
    for name, ss in zip(names, root.spawn(len(names)), strict=True):
        s.rngs[name] = np.random.default_rng(ss)
    return s


def push_imu(ap: ReferenceAutopilot, i: int, smp: Any, hook: Any = None) -> None:
    g = np.where(smp.gyro_valid[:, None], smp.faulted.gyro_frd_radps, np.nan)
    a = np.where(smp.accel_valid[:, None], smp.faulted.accel_frd_mps2, np.nan)
    if hook is not None:
        g, a = hook(i, smp.t_ns, g.copy(), a.copy())
    ap.push_imu(i, smp.t_ns, g, a)


def push_mag(ap: ReferenceAutopilot, smp: Any) -> None:
    m = np.where(smp.valid[:, None], smp.faulted * GAUSS_PER_T, np.nan)
    ap.push_mag(0, smp.t_ns, m)


def push_baro(ap: ReferenceAutopilot, smp: Any) -> None:
    p = np.where(smp.valid, smp.pressure_pa_faulted, np.nan)
    ap.push_baro(0, smp.t_ns, p, smp.temp_degc_faulted)


def push_gnss(ap: ReferenceAutopilot, smp: Any, keep: Any = None) -> None:
    f = smp.faulted
    for k in range(len(smp)):
        if not smp.valid[k] or (keep is not None and not keep(int(smp.t_ns[k]))):
            continue
        ap.push_gnss(0, int(smp.t_ns[k]), int(f.fix_type[k]), float(f.lat_deg[k]), float(f.lon_deg[k]),
                     float(f.alt_m[k]), f.vel_ned_mps[k], float(f.h_acc_m[k]), float(f.v_acc_m[k]),
                     float(f.s_acc_mps[k]), int(f.satellites_used[k]))


@dataclass
class Log:
    t_s: list[float] = field(default_factory=list)
    true_pos: list[Any] = field(default_factory=list)
    true_vel: list[Any] = field(default_factory=list)
    true_q: list[Any] = field(default_factory=list)
    est_pos: list[Any] = field(default_factory=list)
    est_vel: list[Any] = field(default_factory=list)
    est_q: list[Any] = field(default_factory=list)
    flags: list[int] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    u: list[Any] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


class ClosedLoop:
    """hil_dynamics Simulator (1 kHz) + hil_sensors models + the DUT, the DUT stepped every 4 ms.

    Each period: 4 physics steps with the DUT's last command, then every sensor sample stamped in
    the period, before its end, is measured from the truth rows and pushed, then ``update`` at the end
    (the products' rule, hil_campaigns.closedloop.fly and the node: a sample stamped at the period's
    time is the next period's).
    """

    def __init__(self, vehicle: str, task: dict[str, Any], ap: ReferenceAutopilot, *, seed: int = 7,
                 faults: tuple[Any, ...] = (), airborne: bool = True, wind: dict[str, Any] | None = None,
                 n_imu: int = 1, imu_hook: Any = None, gnss_keep: Any = None, motor_hook: Any = None) -> None:
        self.imu_hook, self.gnss_keep, self.motor_hook = imu_hook, gnss_keep, motor_hook
        self.sim = Simulator(vehicle, task, rate_hz=1000.0, seed=seed, wind=wind)
        self.ap = ap
        self.sensors = make_sensors(n_imu, seed, faults)
        self.rows: deque[TruthBatch] = deque(maxlen=160)
        row = self.sim.state_row()
        self.rows.append(row)
        if airborne:
            ap.airborne_start(0, row.pos_ned_m[0], row.vel_ned_mps[0], row.quat_wxyz[0])
        self.u = np.zeros(ap.n_act)
        self.k = 0
        self.periods: dict[str, int] = {}
        self.next_ns = {"mag": 0, "baro": 0, "gnss": 0}
        self.imu_next_ns = 0
        self.log = Log()

    def _window(self, n: int) -> TruthBatch:
        rows = list(self.rows)[-n:]
        return TruthBatch.concat(rows) if len(rows) > 1 else rows[0]

    def _measure_imu(self, t_end: int) -> None:
        s = self.sensors
        t = np.arange(self.imu_next_ns, t_end, 1_000_000, dtype=np.int64)
        if t.size == 0:
            return
        self.imu_next_ns = int(t[-1]) + 1_000_000
        win = self._window(t.size + 1)
        for i, m in enumerate(s.imus):
            push_imu(self.ap, i, m.measure(win, t, s.rngs[f"imu{i}"]), self.imu_hook)

    def _measure_slow(self, t_end: int) -> None:
        s = self.sensors
        for name, model, n in (("mag", s.mags[0], 30), ("baro", s.baros[0], 30), ("gnss", s.gnss[0], 150)):
            period = model.period_ns
            if self.next_ns[name] >= t_end:
                continue
            t = np.arange(self.next_ns[name], t_end, period, dtype=np.int64)
            self.next_ns[name] = int(t[-1]) + period
            win = self._window(n)
            if t[0] < win.t_ns[0]:  # the first samples at t = 0
                win = self.rows[0] if len(self.rows) == 1 else TruthBatch.concat(list(self.rows))
            smp = model.measure(win, t, s.rngs[f"{name}0"])
            if name == "gnss":
                push_gnss(self.ap, smp, self.gnss_keep)
            else:
                {"mag": push_mag, "baro": push_baro}[name](self.ap, smp)

    def run(self, duration_s: float) -> Log:
        n = int(round(duration_s * 250))
        for _ in range(n):
            for _ in range(4):
                row = self.sim.step(self.u, armed=self.ap.armed)
                self.rows.append(row)
            t = int(row.t_ns[0])
            self._measure_imu(t)
            self._measure_slow(t)
            self.u = self.ap.update(t)
            if self.motor_hook is not None:
                self.u = self.motor_hook(t * 1e-9, self.u)
            e = self.ap.estimate()
            lg = self.log
            lg.t_s.append(t * 1e-9)
            lg.true_pos.append(row.pos_ned_m[0].copy())
            lg.true_vel.append(row.vel_ned_mps[0].copy())
            lg.true_q.append(row.quat_wxyz[0].copy())
            lg.est_pos.append(e.pos_ned_m)
            lg.est_vel.append(e.vel_ned_mps)
            lg.est_q.append(e.quat_wxyz)
            lg.flags.append(self.ap.status().fault_flags)
            lg.mode.append(self.ap.mode)
            lg.u.append(self.u)
        return self.log


def measure_all(truth: TruthBatch, sensors: Sensors) -> dict[str, Any]:
    """Every sensor over the whole flight (open loop): IMU 1 kHz, mag/baro/GNSS on their grids."""
    t_end = int(truth.t_ns[-1])
    t_imu = np.arange(0, t_end + 1, 1_000_000, dtype=np.int64)
    out: dict[str, Any] = {"imu": [m.measure(truth, t_imu, sensors.rngs[f"imu{i}"]) for i, m in enumerate(sensors.imus)]}
    for name, model in (("mag", sensors.mags[0]), ("baro", sensors.baros[0]), ("gnss", sensors.gnss[0])):
        t = np.arange(0, t_end + 1, model.period_ns, dtype=np.int64)
        out[name] = model.measure(truth, t, sensors.rngs[f"{name}0"])
    return out


def push_all(ap: ReferenceAutopilot, smp: dict[str, Any], imu_hook: Any = None, gnss_keep: Any = None,
             baro_keep: Any = None) -> None:
    for i, s in enumerate(smp["imu"]):
        push_imu(ap, i, s, imu_hook)
    push_mag(ap, smp["mag"])
    b = smp["baro"]
    keep = np.ones(len(b), dtype=bool) if baro_keep is None else np.array([baro_keep(int(t)) for t in b.t_ns])
    p = np.where(b.valid & keep, b.pressure_pa_faulted, np.nan)
    ap.push_baro(0, b.t_ns, p, b.temp_degc_faulted)
    push_gnss(ap, smp["gnss"], gnss_keep)


def open_loop_feed(ap: ReferenceAutopilot, truth: TruthBatch, sensors: Sensors) -> None:
    """Measure the whole flight with every sensor and push it all (the DUT consumes it period by period)."""
    t_end = int(truth.t_ns[-1])
    t_imu = np.arange(0, t_end + 1, 1_000_000, dtype=np.int64)
    for i, m in enumerate(sensors.imus):
        push_imu(ap, i, m.measure(truth, t_imu, sensors.rngs[f"imu{i}"]))
    for name, model, push in (("mag", sensors.mags[0], push_mag), ("baro", sensors.baros[0], push_baro),
                              ("gnss", sensors.gnss[0], push_gnss)):
        t = np.arange(0, t_end + 1, model.period_ns, dtype=np.int64)
        push(ap, model.measure(truth, t, sensors.rngs[f"{name}0"]))


def run_estimator(ap: ReferenceAutopilot, truth: TruthBatch, t_end_s: float) -> Log:
    """``update`` every 4 ms; the estimate against the truth row at the same time."""
    lg = Log()
    idx = {int(t): k for k, t in enumerate(truth.t_ns)}
    for t in range(CTRL_NS, int(t_end_s * 1e9) + 1, CTRL_NS):
        ap.update(t)
        e = ap.estimate()
        k = idx[t]
        lg.t_s.append(t * 1e-9)
        lg.true_pos.append(truth.pos_ned_m[k])
        lg.true_vel.append(truth.vel_ned_mps[k])
        lg.true_q.append(truth.quat_wxyz[k])
        lg.est_pos.append(e.pos_ned_m)
        lg.est_vel.append(e.vel_ned_mps)
        lg.est_q.append(e.quat_wxyz)
        lg.flags.append(ap.status().fault_flags)
        lg.mode.append(ap.mode)
    return lg


def wrap_deg(a: Any) -> np.ndarray:
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


@pytest.fixture(scope="session")
def rig() -> Any:
    """This module: the rigs and helpers above (tests import nothing from conftest directly)."""
    return sys.modules[__name__]
