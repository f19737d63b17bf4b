"""``ReferenceAutopilot``: the Python face of the compiled core (sensor samples in, motor commands out).

The caller pushes sensor samples as they are produced (``push_imu`` / ``push_mag`` / ``push_baro``
/ ``push_gnss``: one sample or a block, times in ns on the sim clock) and calls ``update(t_ns)``
once per control period: the core consumes every pushed sample stamped before the period, ``t <
t_ns`` (later ones wait for a later period; a sample stamped at ``t_ns`` is the next period's), runs the estimators, the instance selector, the failsafes, the mission and
the controller in ONE compiled call, and returns the normalised motor commands. The state lives
in numpy arrays (``arrays``), so a compiled closed loop can call ``core.step(t_ns, *ap.arrays)``
itself. No clocks, no random numbers: the same inputs give the same outputs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_autopilot.errors import AutopilotError
from hil_autopilot.models import core as C
from hil_autopilot.models.events import MODE_NAMES, Event, flag_names
from hil_autopilot.models.mission import MissionItem, compile_mission
from hil_autopilot.models.params import Params, load_params, pack
from hil_common.frames import quat_to_euler, quat_to_yaw

__all__ = ["Estimate", "EstimatorStatus", "ReferenceAutopilot"]

_MAX_INSTANCES = {"imu": 3, "mag": 2, "baro": 2, "gnss": 2}


@dataclass(frozen=True, eq=False)
class Estimate:
    """The selected (or a given) instance's estimate; NED about home, FRD body, SI."""

    t_ns: int
    instance: int
    pos_ned_m: NDArray[np.float64]
    vel_ned_mps: NDArray[np.float64]
    quat_wxyz: NDArray[np.float64]  # body FRD -> NED
    gyro_bias_frd_radps: NDArray[np.float64]
    accel_bias_frd_mps2: NDArray[np.float64]
    cov_diag: NDArray[np.float64]  # (15,) dtheta_ned, dv_ned, dp_ned, dbg, dba variances

    @property
    def euler_rpy_rad(self) -> NDArray[np.float64]:
        """ZYX Euler angles ``[roll, pitch, yaw]`` [rad] (hil_common.frames.quat_to_euler)."""
        return quat_to_euler(self.quat_wxyz)


@dataclass(frozen=True, eq=False)
class EstimatorStatus:
    """PX4 estimator_status meaning: innovations, test ratios (> 1 rejected), flags, sensors in use."""

    t_ns: int
    instance: int
    selected: int
    innov_vel_ned_mps: NDArray[np.float64]
    innov_pos_ne_m: NDArray[np.float64]
    innov_hgt_m: float
    innov_heading_rad: float
    test_ratio_vel: float
    test_ratio_pos: float
    test_ratio_hgt: float
    test_ratio_heading: float
    fault_flags: int  # core.F_* bits, names in events.EKF_FLAG_NAMES
    control_mode_flags: int  # core.CM_* bits: sensors in use
    solution_status_flags: int  # core.SOL_* bits
    imu_consistency_gyro_radps: float
    imu_consistency_accel_mps2: float
    combined_test_ratio: float
    mode: str
    armed: bool

    @property
    def fault_names(self) -> list[str]:
        return flag_names(self.fault_flags)


class ReferenceAutopilot:
    """The reference DUT: ``n_imu`` EKF instances (one per IMU) and one controller; see the module doc."""

    def __init__(self, params: Params | str | Path | Mapping[str, Any], mission: Sequence[MissionItem] = (), *,
                 n_imu: int = 1, n_mag: int = 1, n_baro: int = 1, n_gnss: int = 1, imu_capacity: int = 1024,
                 capacity: int = 64, event_capacity: int = 1024) -> None:
        self.params = params if isinstance(params, Params) else load_params(params)
        counts = {"imu": n_imu, "mag": n_mag, "baro": n_baro, "gnss": n_gnss}
        for name, n in counts.items():
            lo = 1 if name == "imu" else 0
            if isinstance(n, bool) or not isinstance(n, int) or not lo <= n <= _MAX_INSTANCES[name]:
                raise AutopilotError(f"n_{name}: {n!r} outside [{lo}, {_MAX_INSTANCES[name]}]")
        for name, v in (("imu_capacity", imu_capacity), ("capacity", capacity), ("event_capacity", event_capacity)):
            if not isinstance(v, int) or v < 8:
                raise AutopilotError(f"{name}: {v!r} must be an integer >= 8")
        self.n_imu, self.n_mag, self.n_baro, self.n_gnss = n_imu, n_mag, n_baro, n_gnss
        self.mission = tuple(mission)
        self.n_act = self.params.n_act
        PRM, ROT, MIX = pack(self.params)
        MIS = compile_mission(self.mission)
        if MIS.shape[0] == 0:
            MIS = np.zeros((0, C.M_N))
        X = np.zeros((n_imu, C.X_N))
        X[:, C.X_Q] = 1.0
        for k in (C.X_TLAST, C.X_STUCK_T0, C.X_STUCK_A0, C.X_T_START, C.X_T_CONS0, C.X_T_REJ0):
            X[:, k] = -1.0
        PC = np.zeros((n_imu, 15, 15))
        for i in range(n_imu):
            PC[i] = np.eye(15)
        IB = np.full((n_imu, imu_capacity, 7), np.nan)
        MB = np.full((n_mag, capacity, 4), np.nan)
        BB = np.full((n_baro, capacity, 3), np.nan)
        GB = np.full((n_gnss, capacity, C.G_N), np.nan)
        QI = np.zeros((4, 3, 3), dtype=np.int64)
        AUX = np.full((4, 3, 4), -1.0)
        CS = np.zeros(C.C_N)
        for k in (C.C_T_LAST, C.C_MIS_T0, C.C_FS_EST_T0, C.C_FS_GPS_T0, C.C_FS_TILT_T0, C.C_SEL_T0,
                  C.C_T_LAND0):
            CS[k] = -1.0
        CS[C.C_GNSS_H_T] = -1e30
        CS[C.C_MODE] = C.MODE_WAIT
        EV = np.zeros((event_capacity, 5))
        EQ = np.zeros(2, dtype=np.int64)
        U = np.zeros(self.n_act + 1)
        self._a = (PRM, ROT, MIX, MIS, X, PC, IB, MB, BB, GB, QI, AUX, CS, EV, EQ, U,
                   np.zeros((3, 3)), np.zeros((15, 15)), np.zeros(32))
        self._PRM, self._X, self._PC, self._QI, self._CS, self._EV, self._EQ, self._U = PRM, X, PC, QI, CS, EV, EQ, U
        self._IB, self._MB, self._BB, self._GB = IB, MB, BB, GB
        self._t_ns = -1
        self._row7 = np.empty((1, 7))
        self._row4 = np.empty((1, 4))
        self._row3 = np.empty((1, 3))
        self._rowg = np.empty((1, C.G_N))

    # ------------------------------------------------------------------ state for compiled callers
    @property
    def arrays(self) -> tuple[NDArray[Any], ...]:
        """The arguments of ``core.step`` after ``t_ns`` (live arrays, not copies)."""
        return self._a

    # ------------------------------------------------------------------ inputs
    @staticmethod
    def _check(kind: str, i: int, n: int) -> None:
        if not isinstance(i, (int, np.integer)) or not 0 <= i < n:
            raise AutopilotError(f"{kind} instance: {i!r} outside [0, {n - 1}] ({n} configured)")

    def push_imu(self, i: int, t_ns: ArrayLike, gyro_frd_radps: ArrayLike, accel_frd_mps2: ArrayLike) -> int:
        """IMU sample(s): ``t_ns`` scalar or (N,), gyro and specific force (3,) or (N, 3); NaN rows are absent."""
        self._check("imu", i, self.n_imu)
        if np.ndim(t_ns) == 0:
            row = self._row7
            row[0, 0] = float(t_ns)  # type: ignore[arg-type]
            row[0, 1:4] = gyro_frd_radps
            row[0, 4:7] = accel_frd_mps2
            return int(C.push_rows(self._IB[i], self._QI[C.S_IMU, i], row))
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        g = np.asarray(gyro_frd_radps, dtype=float)
        a = np.asarray(accel_frd_mps2, dtype=float)
        if g.shape != (t.shape[0], 3) or a.shape != (t.shape[0], 3):
            raise AutopilotError(f"push_imu: gyro {g.shape} and accel {a.shape} must be ({t.shape[0]}, 3)")
        return int(C.push_imu_block(self._IB[i], self._QI[C.S_IMU, i], t, g, a))

    def push_mag(self, i: int, t_ns: ArrayLike, mag_frd_gauss: ArrayLike) -> int:
        """Magnetometer sample(s) [gauss], FRD."""
        self._check("mag", i, self.n_mag)
        if np.ndim(t_ns) == 0:
            row = self._row4
            row[0, 0] = float(t_ns)  # type: ignore[arg-type]
            row[0, 1:4] = mag_frd_gauss
        else:
            t = np.asarray(t_ns, dtype=float).reshape(-1)
            m = np.asarray(mag_frd_gauss, dtype=float)
            if m.shape != (t.shape[0], 3):
                raise AutopilotError(f"push_mag: mag {m.shape} must be ({t.shape[0]}, 3)")
            row = np.column_stack([t, m])
        return int(C.push_rows(self._MB[i], self._QI[C.S_MAG, i], row))

    def push_baro(self, i: int, t_ns: ArrayLike, pressure_pa: ArrayLike, temp_degc: ArrayLike) -> int:
        """Barometer sample(s): static pressure [Pa] and temperature [degC]."""
        self._check("baro", i, self.n_baro)
        if np.ndim(t_ns) == 0:
            row = self._row3
            row[0, 0] = float(t_ns)  # type: ignore[arg-type]
            row[0, 1] = pressure_pa
            row[0, 2] = temp_degc
        else:
            t = np.asarray(t_ns, dtype=float).reshape(-1)
            row = np.column_stack([t, np.broadcast_to(np.asarray(pressure_pa, dtype=float), t.shape),
                                   np.broadcast_to(np.asarray(temp_degc, dtype=float), t.shape)])
        return int(C.push_rows(self._BB[i], self._QI[C.S_BARO, i], row))

    def push_gnss(self, i: int, t_ns: int, fix_type: int, lat_deg: float, lon_deg: float, alt_m: float,
                  vel_ned_mps: ArrayLike, eph_m: float, epv_m: float, sacc_mps: float, num_sats: int) -> int:
        """One GNSS epoch: fix type (3 = 3D), WGS84 lat/lon, ellipsoidal height [m], NED velocity,
        accuracies (1 sigma) and satellites used."""
        self._check("gnss", i, self.n_gnss)
        r = self._rowg[0]
        r[C.G_T] = float(t_ns)
        r[C.G_FIX] = float(fix_type)
        r[C.G_LAT] = lat_deg
        r[C.G_LON] = lon_deg
        r[C.G_ALT] = alt_m
        r[C.G_VN : C.G_VD + 1] = vel_ned_mps
        r[C.G_EPH] = eph_m
        r[C.G_EPV] = epv_m
        r[C.G_SACC] = sacc_mps
        r[C.G_NSAT] = float(num_sats)
        return int(C.push_rows(self._GB[i], self._QI[C.S_GNSS, i], self._rowg))

    # ------------------------------------------------------------------ the period
    def update(self, t_ns: int) -> NDArray[np.float64]:
        """Run one control period at ``t_ns`` (the inputs stamped before it); returns the motor commands (n_act,)."""
        if t_ns <= self._t_ns:
            raise AutopilotError(f"update: t_ns {t_ns} must increase (last {self._t_ns})")
        self._t_ns = t_ns
        C.step(t_ns, *self._a)
        return self._U[:-1].copy()

    @property
    def armed(self) -> bool:
        return bool(self._U[-1] > 0.5)

    @property
    def mode(self) -> str:
        return MODE_NAMES[int(self._CS[C.C_MODE])]

    @property
    def selected_instance(self) -> int:
        return int(self._CS[C.C_SEL])

    def airborne_start(self, t_ns: int, pos_ned_m: ArrayLike, vel_ned_mps: ArrayLike, quat_wxyz: ArrayLike) -> None:
        """Start in the air (the simulator's "airborne start", the campaign's start condition): every EKF
        instance takes this state with the initial covariance, the controller arms in mission mode with
        the hover thrust as the integrator's starting point."""
        pos = np.asarray(pos_ned_m, dtype=float).reshape(-1)
        vel = np.asarray(vel_ned_mps, dtype=float).reshape(-1)
        q = np.asarray(quat_wxyz, dtype=float).reshape(-1)
        if pos.shape != (3,) or vel.shape != (3,) or q.shape != (4,) or not np.all(np.isfinite(np.r_[pos, vel, q])):
            raise AutopilotError("airborne_start: pos_ned_m (3,), vel_ned_mps (3,), quat_wxyz (4,) finite")
        nq = float(np.linalg.norm(q))
        if nq == 0.0:
            raise AutopilotError("airborne_start: quat_wxyz is zero")
        q = q / nq
        t = float(t_ns)
        for i in range(self.n_imu):
            C.ekf_airborne_start(self._X[i], self._PC[i], self._PRM, t, pos, vel, q, math.nan)
            self._X[i, C.X_TLAST] = -1.0
        cs = self._CS
        cs[C.C_ARMED] = 1.0
        cs[C.C_MODE] = C.MODE_MISSION
        cs[C.C_MIS_IDX] = 0.0
        cs[C.C_MIS_T0] = -1.0
        cs[C.C_YAW_SP] = float(quat_to_yaw(q))
        cs[C.C_PSP : C.C_PSP + 3] = pos
        cs[C.C_VPREV : C.C_VPREV + 3] = vel
        cs[C.C_LAST_FLAGS] = 0.0
        C.emit(self._EV, self._EQ, t, C.EV_ARMED, 1, 0, 0.0)

    # ------------------------------------------------------------------ outputs
    def estimate(self, instance: int | None = None) -> Estimate:
        i = self.selected_instance if instance is None else instance
        self._check("imu", i, self.n_imu)
        x = self._X[i]
        return Estimate(self._t_ns, i, x[C.X_P : C.X_P + 3].copy(), x[C.X_V : C.X_V + 3].copy(),
                        x[C.X_Q : C.X_Q + 4].copy(), x[C.X_BG : C.X_BG + 3].copy(), x[C.X_BA : C.X_BA + 3].copy(),
                        np.diag(self._PC[i]).copy())

    def status(self, instance: int | None = None) -> EstimatorStatus:
        i = self.selected_instance if instance is None else instance
        self._check("imu", i, self.n_imu)
        x = self._X[i]
        return EstimatorStatus(
            self._t_ns, i, self.selected_instance, x[C.X_IN_VEL : C.X_IN_VEL + 3].copy(),
            x[C.X_IN_POS : C.X_IN_POS + 2].copy(), float(x[C.X_IN_HGT]), float(x[C.X_IN_HDG]),
            float(x[C.X_TR_VEL]), float(x[C.X_TR_POS]), float(x[C.X_TR_HGT]), float(x[C.X_TR_HDG]),
            int(x[C.X_FLAGS]), int(x[C.X_CTRL]), int(x[C.X_SOL]), float(x[C.X_CONS_G]), float(x[C.X_CONS_A]),
            float(x[C.X_COMB]), self.mode, self.armed)

    @property
    def dropped_samples(self) -> dict[str, list[int]]:
        """Samples dropped per sensor instance (out of order, or a full input ring)."""
        names = ("imu", "mag", "baro", "gnss")
        counts = (self.n_imu, self.n_mag, self.n_baro, self.n_gnss)
        return {n: [int(self._QI[k, i, 2]) for i in range(c)] for k, (n, c) in enumerate(zip(names, counts, strict=True))}

    def drain_events(self) -> list[Event]:
        """Events since the last drain, oldest first (the ring keeps the newest ``event_capacity``)."""
        w, r = int(self._EQ[0]), int(self._EQ[1])
        cap = self._EV.shape[0]
        r = max(r, w - cap)
        out = [Event.from_row(self._EV[k % cap]) for k in range(r, w)]
        self._EQ[1] = w
        return out
