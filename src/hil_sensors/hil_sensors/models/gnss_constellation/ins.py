"""Loosely coupled GNSS/INS: a 15-state error-state Kalman filter (ADAHRS paper, section III.C).

The inertial navigation runs in a flat-earth NED frame about a reference point (the frame of the
dynamics' ``pos_ned_m``; Earth rotation and transport rate are ignored, as in the simulated
dynamics). Mechanisation at ``ins_rate_hz`` from block means of the IMU samples (specific force
and angular rate, body FRD), the covariance at ``cov_rate_hz`` and at every fix:

    q <- q * exp((w - b_g) dt / 2);  v <- v + (C_nb (f - b_a) + [0, 0, g]) dt;  p <- p + v dt

Error state ``dx = [dp, dv, eps, db_a, db_g]`` (estimate minus truth; ``eps`` the attitude error in
NED, ``C_est = (I + [eps x]) C``): ``dp' = dv``, ``dv' = -[(C f) x] eps - C db_a``,
``eps' = -C db_g``, biases first-order Gauss-Markov. Measurements: the receiver's position and
velocity in NED with the covariances it reports (``h_acc``, ``v_acc``, ``s_acc``), used when its fix
type is at least ``min_fix_type``, optionally gated at ``gate_sigma`` (normalised innovation); the
error estimate is fed back into the state after each update (reset). Alignment (initial attitude,
position, velocity) is given by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_sensors.errors import SensorError

__all__ = ["GnssFixes", "InsParams", "InsResult", "LooselyCoupledIns"]


@dataclass(frozen=True)
class InsParams:
    """IMU error model and filter settings (defaults: a consumer MEMS IMU, ICM-20689 class)."""

    ins_rate_hz: float = 100.0
    cov_rate_hz: float = 10.0  # covariance propagation (and at every fix)
    accel_noise_mps2_rthz: float = 2.0e-3  # velocity random walk
    gyro_noise_radps_rthz: float = 3.0e-4  # angle random walk
    accel_bias_sigma_mps2: float = 0.05
    accel_bias_tau_s: float = 300.0
    gyro_bias_sigma_radps: float = 2.0e-3
    gyro_bias_tau_s: float = 300.0
    init_pos_sigma_m: float = 5.0
    init_vel_sigma_mps: float = 0.5
    init_att_sigma_rad: float = 0.02
    min_fix_type: int = 2
    gate_sigma: float = 0.0  # 0 = every fix accepted
    min_pos_sigma_m: float = 0.1  # floor on the reported accuracies
    min_vel_sigma_mps: float = 0.02

    def __post_init__(self) -> None:
        if not self.ins_rate_hz > 0 or not self.cov_rate_hz > 0:
            raise SensorError(f"ins_rate_hz {self.ins_rate_hz}, cov_rate_hz {self.cov_rate_hz}: must be > 0")
        if self.min_fix_type not in (0, 1, 2, 3):
            raise SensorError(f"min_fix_type: {self.min_fix_type}; allowed 0 (any), 1 (dead reckoning), 2, 3")
        for name in ("accel_noise_mps2_rthz", "gyro_noise_radps_rthz", "accel_bias_sigma_mps2",
                     "gyro_bias_sigma_radps", "gate_sigma"):
            if getattr(self, name) < 0:
                raise SensorError(f"{name}: {getattr(self, name)} must be >= 0")


@dataclass(frozen=True, eq=False)
class GnssFixes:
    """Receiver output as the integration sees it: times, NED position/velocity, 1-sigma, fix type."""

    t_ns: NDArray[np.int64]  # (M,)
    pos_ned_m: NDArray[np.float64]  # (M, 3) NaN without a fix
    vel_ned_mps: NDArray[np.float64]  # (M, 3)
    pos_sigma_m: NDArray[np.float64]  # (M, 3) north, east, down
    vel_sigma_mps: NDArray[np.float64]  # (M, 3)
    fix_type: NDArray[np.int64]  # (M,)


@dataclass(frozen=True, eq=False)
class InsResult:
    """Integrated solution at the INS epochs."""

    t_ns: NDArray[np.int64]  # (K,)
    pos_ned_m: NDArray[np.float64]  # (K, 3)
    vel_ned_mps: NDArray[np.float64]  # (K, 3)
    quat_wxyz: NDArray[np.float64]  # (K, 4) q_ned_frd
    accel_bias_mps2: NDArray[np.float64]  # (K, 3)
    gyro_bias_radps: NDArray[np.float64]  # (K, 3)
    pos_sigma_m: NDArray[np.float64]  # (K, 3)
    fixes_used: NDArray[np.bool_]  # (M,) which receiver fixes updated the filter


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _quat_mul(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array([pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw])


def _rotvec_quat(r: NDArray[np.float64]) -> NDArray[np.float64]:
    ang = float(np.sqrt(r @ r))
    if ang < 1e-12:
        return np.array([1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]])
    s = np.sin(0.5 * ang) / ang
    return np.array([np.cos(0.5 * ang), s * r[0], s * r[1], s * r[2]])


def _dcm(q: NDArray[np.float64]) -> NDArray[np.float64]:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class LooselyCoupledIns:
    """The GNSS/INS integration filter (see the module docstring)."""

    def __init__(self, params: InsParams, gravity_mps2: float, pos0_ned_m: ArrayLike, vel0_ned_mps: ArrayLike,
                 quat0_wxyz: ArrayLike) -> None:
        self.p = params
        self.g = float(gravity_mps2)
        self.pos = np.asarray(pos0_ned_m, float).copy()
        self.vel = np.asarray(vel0_ned_mps, float).copy()
        q = np.asarray(quat0_wxyz, float)
        self.q = q / np.linalg.norm(q)
        self.ba = np.zeros(3)
        self.bg = np.zeros(3)
        pr = params
        self.cov = np.diag(np.concatenate([
            np.full(3, pr.init_pos_sigma_m**2), np.full(3, pr.init_vel_sigma_mps**2),
            np.full(3, pr.init_att_sigma_rad**2), np.full(3, pr.accel_bias_sigma_mps2**2),
            np.full(3, pr.gyro_bias_sigma_radps**2)]))

    def _mechanise(self, st: list[float], f: list[float], w: list[float], dt: float) -> tuple[float, float, float]:
        """One strapdown step on the scalar state ``st = q(4) v(3) p(3) ba(3) bg(3)`` (Python floats:
        3-vectors are too small for numpy to pay off); returns ``C (f - b_a)``."""
        qw, qx, qy, qz, v0, v1, v2, p0, p1, p2, ba0, ba1, ba2, bg0, bg1, bg2 = st
        rx, ry, rz = (w[0] - bg0) * dt, (w[1] - bg1) * dt, (w[2] - bg2) * dt
        ang = math.sqrt(rx * rx + ry * ry + rz * rz)
        if ang < 1e-12:
            dw, sx = 1.0, 0.5
        else:
            dw, sx = math.cos(0.5 * ang), math.sin(0.5 * ang) / ang
        dx, dy, dz = sx * rx, sx * ry, sx * rz
        qw, qx, qy, qz = (qw * dw - qx * dx - qy * dy - qz * dz, qw * dx + qx * dw + qy * dz - qz * dy,
                          qw * dy - qx * dz + qy * dw + qz * dx, qw * dz + qx * dy - qy * dx + qz * dw)
        nrm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw / nrm, qx / nrm, qy / nrm, qz / nrm
        fx, fy, fz = f[0] - ba0, f[1] - ba1, f[2] - ba2
        n0 = (1 - 2 * (qy * qy + qz * qz)) * fx + 2 * (qx * qy - qw * qz) * fy + 2 * (qx * qz + qw * qy) * fz
        n1 = 2 * (qx * qy + qw * qz) * fx + (1 - 2 * (qx * qx + qz * qz)) * fy + 2 * (qy * qz - qw * qx) * fz
        n2 = 2 * (qx * qz - qw * qy) * fx + 2 * (qy * qz + qw * qx) * fy + (1 - 2 * (qx * qx + qy * qy)) * fz
        w0, w1, w2 = v0 + n0 * dt, v1 + n1 * dt, v2 + (n2 + self.g) * dt
        st[0:10] = [qw, qx, qy, qz, w0, w1, w2, p0 + 0.5 * (v0 + w0) * dt, p1 + 0.5 * (v1 + w1) * dt,
                    p2 + 0.5 * (v2 + w2) * dt]
        return n0, n1, n2

    def _load(self) -> list[float]:
        return [*self.q.tolist(), *self.vel.tolist(), *self.pos.tolist(), *self.ba.tolist(), *self.bg.tolist()]

    def _store(self, st: list[float]) -> None:
        self.q = np.array(st[0:4])
        self.vel = np.array(st[4:7])
        self.pos = np.array(st[7:10])
        self.ba = np.array(st[10:13])
        self.bg = np.array(st[13:16])

    def _propagate_cov(self, fn: NDArray[np.float64], dt: float) -> None:
        """Covariance over ``dt`` with the error dynamics at the current state (first order)."""
        p = self.p
        c = _dcm(self.q)
        phi = np.eye(15)
        phi[0:3, 3:6] += np.eye(3) * dt
        phi[3:6, 6:9] = -_skew(fn) * dt
        phi[3:6, 9:12] = -c * dt
        phi[6:9, 12:15] = -c * dt
        phi[9:12, 9:12] *= math.exp(-dt / p.accel_bias_tau_s)
        phi[12:15, 12:15] *= math.exp(-dt / p.gyro_bias_tau_s)
        q = np.zeros(15)
        q[0:3] = p.accel_noise_mps2_rthz**2 * dt**3 / 3.0
        q[3:6] = p.accel_noise_mps2_rthz**2 * dt
        q[6:9] = p.gyro_noise_radps_rthz**2 * dt
        q[9:12] = 2.0 * p.accel_bias_sigma_mps2**2 / p.accel_bias_tau_s * dt
        q[12:15] = 2.0 * p.gyro_bias_sigma_radps**2 / p.gyro_bias_tau_s * dt
        self.cov = phi @ self.cov @ phi.T
        self.cov[np.diag_indices(15)] += q

    def _update(self, pos: NDArray[np.float64], vel: NDArray[np.float64], pos_sig: NDArray[np.float64],
                vel_sig: NDArray[np.float64]) -> bool:
        p = self.p
        z = np.concatenate([self.pos - pos, self.vel - vel])  # estimate minus measurement = dp, dv + noise
        r = np.concatenate([np.maximum(pos_sig, p.min_pos_sigma_m), np.maximum(vel_sig, p.min_vel_sigma_mps)]) ** 2
        s = self.cov[:6, :6] + np.diag(r)
        if p.gate_sigma > 0:
            nis = float(z @ np.linalg.solve(s, z))
            if nis > p.gate_sigma**2 * 6:
                return False
        gain = np.linalg.solve(s, self.cov[:6, :]).T  # (15, 6)
        dx = gain @ z
        ikh = np.eye(15)
        ikh[:, :6] -= gain
        self.cov = ikh @ self.cov @ ikh.T + (gain * r) @ gain.T
        self.pos = self.pos - dx[0:3]
        self.vel = self.vel - dx[3:6]
        self.q = _quat_mul(_rotvec_quat(-dx[6:9]), self.q)
        self.q /= np.sqrt(self.q @ self.q)
        self.ba = self.ba - dx[9:12]  # db = b_est - b_true
        self.bg = self.bg - dx[12:15]
        return True

    def run(self, imu_t_ns: ArrayLike, f_frd_mps2: ArrayLike, w_frd_radps: ArrayLike, fixes: GnssFixes) -> InsResult:
        """Integrate IMU samples ``(N,)``/``(N, 3)`` with the receiver fixes; NaN IMU rows are skipped."""
        t = np.asarray(imu_t_ns, np.int64)
        f = np.asarray(f_frd_mps2, float)
        w = np.asarray(w_frd_radps, float)
        if t.ndim != 1 or f.shape != (t.size, 3) or w.shape != (t.size, 3):
            raise SensorError(f"imu: t_ns (N,), f and w (N, 3) expected, got {t.shape}, {f.shape}, {w.shape}")
        if t.size < 2:
            raise SensorError("imu: at least two samples are needed")
        step_ns = int(round(1e9 / self.p.ins_rate_hz))
        edges = np.arange(t[0], t[-1] + 1, step_ns, dtype=np.int64)
        block = np.searchsorted(edges, t, side="right") - 1
        ok = np.all(np.isfinite(f), axis=1) & np.all(np.isfinite(w), axis=1)
        nb = edges.size
        cnt = np.bincount(block[ok], minlength=nb).astype(float)
        fm = np.stack([np.bincount(block[ok], f[ok, i], minlength=nb) for i in range(3)], axis=-1)
        wm = np.stack([np.bincount(block[ok], w[ok, i], minlength=nb) for i in range(3)], axis=-1)
        have = cnt > 0
        fm[have] /= cnt[have, None]
        wm[have] /= cnt[have, None]
        fix_t = np.asarray(fixes.t_ns, np.int64)
        usable = (fixes.fix_type >= self.p.min_fix_type) & np.all(np.isfinite(fixes.pos_ned_m), axis=1)
        usable &= np.all(np.isfinite(fixes.pos_sigma_m), axis=1)
        used = np.zeros(fix_t.size, bool)
        out_t = edges[1:] if nb > 1 else edges
        k_out = out_t.size
        sig_o = np.empty((k_out, 3))
        fl, wl = fm.tolist(), wm.tolist()
        last_f = fl[0] if have[0] else [0.0, 0.0, -self.g]
        last_w = wl[0] if have[0] else [0.0, 0.0, 0.0]
        j = int(np.searchsorted(fix_t, edges[0], side="right"))  # next fix to consider
        dt = step_ns * 1e-9
        cov_dt = 0.0
        fn_sum = [0.0, 0.0, 0.0]
        cov_step = 1.0 / self.p.cov_rate_hz
        st = self._load()
        rows = np.empty((k_out, 16))
        for k in range(k_out):
            if have[k]:
                last_f, last_w = fl[k], wl[k]
            n0, n1, n2 = self._mechanise(st, last_f, last_w, dt)
            fn_sum[0] += n0 * dt
            fn_sum[1] += n1 * dt
            fn_sum[2] += n2 * dt
            cov_dt += dt
            t_end = out_t[k]
            fix_due = j < fix_t.size and fix_t[j] <= t_end
            cov_now = cov_dt >= cov_step - 1e-12 or fix_due
            if cov_now:
                self._store(st)
                self._propagate_cov(np.array(fn_sum) / cov_dt, cov_dt)
                cov_dt, fn_sum = 0.0, [0.0, 0.0, 0.0]
            if fix_due:
                while j < fix_t.size and fix_t[j] <= t_end:
                    if usable[j]:
                        used[j] = self._update(fixes.pos_ned_m[j], fixes.vel_ned_mps[j], fixes.pos_sigma_m[j],
                                               np.where(np.isfinite(fixes.vel_sigma_mps[j]), fixes.vel_sigma_mps[j],
                                                        1e3))
                    j += 1
                st = self._load()
            rows[k] = st
            sig_o[k] = np.sqrt(np.diagonal(self.cov)[0:3]) if cov_now or k == 0 else sig_o[k - 1]
        self._store(st)
        q_o, vel_o, pos_o, ba_o, bg_o = rows[:, 0:4], rows[:, 4:7], rows[:, 7:10], rows[:, 10:13], rows[:, 13:16]
        return InsResult(out_t, pos_o, vel_o, q_o, ba_o, bg_o, sig_o, used)
