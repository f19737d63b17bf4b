"""Navigation solvers of the receiver: weighted least squares, EKF and UKF (selectable).

All three take the same per-epoch measurement set (``Epochs``: corrected pseudoranges and range
rates of the satellites the receiver uses, with their 1-sigma) and return the same ``Solution``
(ECEF position/velocity, clock bias/drift in metres, covariances, satellites used, fix mode).

- ``WlsSolver``: snapshot Gauss-Newton on pseudoranges for position + clock bias, then linear
  WLS on range rates for velocity + drift; vectorised over all epochs of a batch (masked normal
  equations, batched solves). Three satellites give a 2D fix with the height of the last 3D fix
  (and a zero vertical speed) held as pseudo-measurements. When frozen (``update=False``) it propagates its last fix at
  constant velocity.
- ``EkfSolver``: 8 states ``[r_ecef(3), v_ecef(3), b_m, d_mps]``, constant-velocity motion with
  white acceleration (PSD ``accel_psd_m2ps3``) and the two-state clock model; joint update with
  pseudoranges and range rates (Joseph form). Initialised from the first WLS fix.
- ``UkfSolver``: the same states and process model; the measurement update uses the scaled
  unscented transform (2n+1 sigma points through the nonlinear range / range-rate model). The
  process model is linear, so its prediction is the Kalman prediction for both filters.

Fix modes: 3 = 3D (>= 4 satellites), 2 = 2D (3 satellites), 1 = dead reckoning (the filter
propagates without enough measurements, or is frozen), 0 = none. A filter that has propagated
longer than ``max_dead_reckoning_s`` without a fix reports 0.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hil_sensors.errors import SensorError
from hil_sensors.models.gnss_constellation.geometry import ecef_to_enu_matrix, ecef_to_lla

__all__ = [
    "FILTERS",
    "FIX_2D",
    "FIX_3D",
    "FIX_DEAD_RECKONING",
    "FIX_NONE",
    "EkfSolver",
    "Epochs",
    "FilterParams",
    "Solution",
    "UkfSolver",
    "WlsSolver",
    "make_solver",
]

FIX_NONE, FIX_DEAD_RECKONING, FIX_2D, FIX_3D = 0, 1, 2, 3
FILTERS = ("wls", "ekf", "ukf")


@dataclass(frozen=True)
class FilterParams:
    """Tuning shared by the solvers (the receiver's own model of its errors)."""

    accel_psd_m2ps3: float = 1.0  # white acceleration PSD of the motion model, per axis
    clock_q_bias_m2ps: float = 2e-19 / 2.0 * 2.99792458e8**2  # S_f c^2 (h0 / 2)
    clock_q_drift_m2ps3: float = 2.0 * np.pi**2 * 2e-20 * 2.99792458e8**2  # S_g c^2
    init_drift_sigma_mps: float = 10.0
    altitude_hold_sigma_m: float = 5.0
    vertical_hold_sigma_mps: float = 0.5
    max_dead_reckoning_s: float = 60.0
    wls_iterations: int = 10


@dataclass(frozen=True, eq=False)
class Epochs:
    """Measurements of T epochs over S satellite slots (unused slots masked by ``used``)."""

    t_s: NDArray[np.float64]  # (T,) receiver time of each epoch [s], any origin
    sat_pos_m: NDArray[np.float64]  # (T, S, 3) ECEF at transmission, frame of reception
    sat_vel_mps: NDArray[np.float64]  # (T, S, 3)
    pr_m: NDArray[np.float64]  # (T, S) corrected pseudoranges
    rr_mps: NDArray[np.float64]  # (T, S) corrected range rates
    sigma_pr_m: NDArray[np.float64]  # (T, S)
    sigma_rr_mps: NDArray[np.float64]  # (T, S)
    used: NDArray[np.bool_]  # (T, S)
    update: NDArray[np.bool_]  # (T,) False: the filter is frozen (no measurement update)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


@dataclass(frozen=True, eq=False)
class Solution:
    """Solver output for T epochs."""

    pos_ecef_m: NDArray[np.float64]  # (T, 3)
    vel_ecef_mps: NDArray[np.float64]  # (T, 3)
    clock_bias_m: NDArray[np.float64]  # (T,)
    clock_drift_mps: NDArray[np.float64]  # (T,)
    cov_pos_m2: NDArray[np.float64]  # (T, 3, 3) ECEF
    cov_vel_m2ps2: NDArray[np.float64]  # (T, 3, 3) ECEF
    var_clock_m2: NDArray[np.float64]  # (T,)
    n_used: NDArray[np.int64]  # (T,) satellites in the solution (0 when not updated)
    fix_mode: NDArray[np.int64]  # (T,) FIX_*


def _nan_solution(n: int) -> dict[str, NDArray[np.float64] | NDArray[np.int64]]:
    return {
        "pos_ecef_m": np.full((n, 3), np.nan), "vel_ecef_mps": np.full((n, 3), np.nan),
        "clock_bias_m": np.full(n, np.nan), "clock_drift_mps": np.full(n, np.nan),
        "cov_pos_m2": np.full((n, 3, 3), np.nan), "cov_vel_m2ps2": np.full((n, 3, 3), np.nan),
        "var_clock_m2": np.full(n, np.nan), "n_used": np.zeros(n, np.int64), "fix_mode": np.zeros(n, np.int64),
    }


def _up_ecef(pos: NDArray[np.float64]) -> NDArray[np.float64]:
    lat, lon, _ = ecef_to_lla(pos)
    return ecef_to_enu_matrix(lat, lon)[:, 2, :]


def _wls_position(ep: Epochs, idx: NDArray[np.intp], x0: NDArray[np.float64], iterations: int,
                  hold_alt_m: NDArray[np.float64] | None, hold_sigma_m: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Gauss-Newton for ``[x, y, z, b]`` at epochs ``idx``; returns state, covariance, converged."""
    sat = ep.sat_pos_m[idx]
    pr = ep.pr_m[idx]
    w = np.where(ep.used[idx], 1.0 / np.square(ep.sigma_pr_m[idx]), 0.0)
    x = x0.copy()
    cov = np.full((idx.size, 4, 4), np.nan)
    eye = np.eye(4)
    for _ in range(iterations):
        d = sat - x[:, None, :3]
        rng = np.linalg.norm(d, axis=-1)
        u = d / rng[..., None]
        h = np.concatenate([-u, np.ones(rng.shape + (1,))], axis=-1)
        res = np.where(ep.used[idx], pr - (rng + x[:, None, 3]), 0.0)
        normal = np.einsum("tsi,ts,tsj->tij", h, w, h)
        rhs = np.einsum("tsi,ts,ts->ti", h, w, res)
        if hold_alt_m is not None:
            up = _up_ecef(x[:, :3])
            _, _, alt = ecef_to_lla(x[:, :3])
            hrow = np.concatenate([up, np.zeros((idx.size, 1))], axis=-1)
            wa = 1.0 / hold_sigma_m**2
            normal = normal + wa * np.einsum("ti,tj->tij", hrow, hrow)
            rhs = rhs + wa * hrow * (hold_alt_m - alt)[:, None]
        good = _well_posed(normal)
        dx = np.zeros_like(x)
        if np.any(good):
            dx[good] = np.linalg.solve(normal[good], rhs[good][..., None])[..., 0]
            cov[good] = np.linalg.solve(normal[good], np.broadcast_to(eye, normal[good].shape))
        x = x + dx
        if np.all(np.abs(dx[:, :3]) < 1e-4):
            break
    converged = np.isfinite(x).all(axis=1) & np.isfinite(cov[:, 0, 0])
    return x, cov, converged


def _well_posed(normal: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(T,) normal matrices that are finite and numerically invertible."""
    finite = np.all(np.isfinite(normal), axis=(1, 2))
    cond = np.full(normal.shape[0], np.inf)
    if np.any(finite):
        cond[finite] = np.linalg.cond(normal[finite])
    return np.asarray(finite & (cond < 1e12))


def _wls_velocity(ep: Epochs, idx: NDArray[np.intp], pos: NDArray[np.float64], hold_vertical: NDArray[np.bool_],
                  hold_sigma_mps: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Linear WLS on range rates for ``[vx, vy, vz, drift]``; 2D epochs hold the vertical speed at 0."""
    d = ep.sat_pos_m[idx] - pos[:, None, :]
    u = d / np.linalg.norm(d, axis=-1)[..., None]
    h = np.concatenate([-u, np.ones(u.shape[:-1] + (1,))], axis=-1)
    y = ep.rr_mps[idx] - np.einsum("tsi,tsi->ts", u, ep.sat_vel_mps[idx])
    w = np.where(ep.used[idx], 1.0 / np.square(ep.sigma_rr_mps[idx]), 0.0)
    normal = np.einsum("tsi,ts,tsj->tij", h, w, h)
    rhs = np.einsum("tsi,ts,ts->ti", h, w, np.where(ep.used[idx], y, 0.0))
    if np.any(hold_vertical):
        up = np.concatenate([_up_ecef(pos), np.zeros((idx.size, 1))], axis=-1)
        wv = np.where(hold_vertical, 1.0 / hold_sigma_mps**2, 0.0)
        normal = normal + wv[:, None, None] * np.einsum("ti,tj->tij", up, up)
    sol = np.full((idx.size, 4), np.nan)
    cov = np.full((idx.size, 4, 4), np.nan)
    good = _well_posed(normal)
    if np.any(good):
        sol[good] = np.linalg.solve(normal[good], rhs[good][..., None])[..., 0]
        cov[good] = np.linalg.inv(normal[good])
    return sol, cov


class WlsSolver:
    """Snapshot weighted least squares (vectorised over the epochs of a batch)."""

    name = "wls"

    def __init__(self, params: FilterParams) -> None:
        self.p = params
        self.last: dict[str, NDArray[np.float64]] | None = None  # last solved epoch
        self.last_t_s = np.nan
        self.last_alt_m = np.nan

    def solve(self, ep: Epochs) -> Solution:
        n = len(ep)
        out = _nan_solution(n)
        n_used = ep.used.sum(axis=1)
        can = ep.update & (n_used >= 3)
        x0 = np.zeros((n, 4))
        if self.last is not None:
            x0[:, :3] = self.last["pos"]
            x0[:, 3] = self.last["bias"]
        solved = np.zeros(n, bool)
        state = np.full((n, 4), np.nan)
        cov = np.full((n, 4, 4), np.nan)
        idx3 = np.flatnonzero(can & (n_used >= 4))
        if idx3.size:
            x, c, ok = _wls_position(ep, idx3, x0[idx3], self.p.wls_iterations, None, 0.0)
            state[idx3], cov[idx3], solved[idx3] = x, c, ok
        # 2D epochs: hold the height of the most recent 3D fix (in this batch or before it)
        idx2 = np.flatnonzero(can & (n_used == 3))
        if idx2.size:
            alt3 = np.full(n, np.nan)
            if idx3.size:
                good3 = idx3[solved[idx3]]
                if good3.size:
                    alt3[good3] = ecef_to_lla(state[good3, :3])[2]
            alt_ref = _ffill(alt3, self.last_alt_m)[idx2]
            have = np.isfinite(alt_ref)
            idx2, alt_ref = idx2[have], alt_ref[have]
            if idx2.size:
                guess = _ffill_rows(state[:, :4], x0[0])[idx2]
                x, c, ok = _wls_position(ep, idx2, guess, self.p.wls_iterations, alt_ref,
                                         self.p.altitude_hold_sigma_m)
                state[idx2], cov[idx2], solved[idx2] = x, c, ok
        vel = np.full((n, 4), np.nan)
        vcov = np.full((n, 4, 4), np.nan)
        sidx = np.flatnonzero(solved)
        if sidx.size:
            vel[sidx], vcov[sidx] = _wls_velocity(ep, sidx, state[sidx, :3], n_used[sidx] == 3,
                                                  self.p.vertical_hold_sigma_mps)
        # walk the epochs in order for the propagated (frozen / lost) ones
        last = self.last
        last_t, last_alt = self.last_t_s, self.last_alt_m
        for k in range(n):
            if solved[k] and np.all(np.isfinite(vel[k])):
                last = {"pos": state[k, :3], "bias": state[k, 3], "vel": vel[k, :3], "drift": vel[k, 3],
                        "cov_pos": cov[k, :3, :3], "cov_vel": vcov[k, :3, :3], "var_b": cov[k, 3, 3]}
                last_t = ep.t_s[k]
                out["fix_mode"][k] = FIX_3D if n_used[k] >= 4 else FIX_2D
                out["n_used"][k] = n_used[k]
                if n_used[k] >= 4:
                    last_alt = float(ecef_to_lla(state[k:k + 1, :3])[2][0])
                self._fill(out, k, last, 0.0, True)
            elif last is not None and not ep.update[k] and ep.t_s[k] - last_t <= self.p.max_dead_reckoning_s:
                out["fix_mode"][k] = FIX_DEAD_RECKONING  # frozen: the last fix propagated
                self._fill(out, k, last, ep.t_s[k] - last_t, True)
            elif last is not None:
                self._fill(out, k, last, ep.t_s[k] - last_t, False)  # no fix: last position held
        self.last, self.last_t_s, self.last_alt_m = last, last_t, last_alt
        return Solution(**out)  # type: ignore[arg-type]

    @staticmethod
    def _fill(out: dict[str, NDArray[np.float64] | NDArray[np.int64]], k: int,
              last: dict[str, NDArray[np.float64]], dt: float, move: bool) -> None:
        """Epoch ``k`` from the last fix ``dt`` seconds ago: propagated (``move``) or held."""
        out["pos_ecef_m"][k] = last["pos"] + last["vel"] * (dt if move else 0.0)
        out["vel_ecef_mps"][k] = last["vel"]
        out["clock_bias_m"][k] = last["bias"] + last["drift"] * dt
        out["clock_drift_mps"][k] = last["drift"]
        out["cov_pos_m2"][k] = last["cov_pos"] + last["cov_vel"] * dt * dt
        out["cov_vel_m2ps2"][k] = last["cov_vel"]
        out["var_clock_m2"][k] = last["var_b"]


def _ffill(values: NDArray[np.float64], before: float) -> NDArray[np.float64]:
    """Forward fill NaNs along axis 0, starting from ``before``."""
    out = values.copy()
    prev = before
    for k in range(out.shape[0]):
        if np.isfinite(out[k]):
            prev = out[k]
        else:
            out[k] = prev
    return out


def _ffill_rows(values: NDArray[np.float64], before: NDArray[np.float64]) -> NDArray[np.float64]:
    out = values.copy()
    prev = before
    for k in range(out.shape[0]):
        if np.all(np.isfinite(out[k])):
            prev = out[k]
        else:
            out[k] = prev
    return out


class _KalmanBase(ABC):
    """Shared predict / bookkeeping of the two Kalman receivers."""

    name = "kf"

    def __init__(self, params: FilterParams) -> None:
        self.p = params
        self.x: NDArray[np.float64] | None = None
        self.cov: NDArray[np.float64] | None = None
        self.t_s = np.nan
        self.last_fix_t_s = np.nan
        self._wls = WlsSolver(params)
        self._fq_cache: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def _transition(self, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``F`` and ``Q`` over ``dt`` (cached: the solution grid has one step)."""
        key = round(dt, 12)
        hit = self._fq_cache.get(key)
        if hit is not None:
            return hit
        f = np.eye(8)
        f[0:3, 3:6] = np.eye(3) * dt
        f[6, 7] = dt
        q = np.zeros((8, 8))
        qa = self.p.accel_psd_m2ps3
        q[0:3, 0:3] = np.eye(3) * qa * dt**3 / 3.0
        q[0:3, 3:6] = q[3:6, 0:3] = np.eye(3) * qa * dt**2 / 2.0
        q[3:6, 3:6] = np.eye(3) * qa * dt
        sf, sg = self.p.clock_q_bias_m2ps, self.p.clock_q_drift_m2ps3
        q[6, 6] = sf * dt + sg * dt**3 / 3.0
        q[6, 7] = q[7, 6] = sg * dt**2 / 2.0
        q[7, 7] = sg * dt
        if len(self._fq_cache) < 64:
            self._fq_cache[key] = (f, q)
        return f, q

    def _predict(self, dt: float) -> None:
        assert self.x is not None and self.cov is not None
        f, q = self._transition(dt)
        self.x = f @ self.x
        self.cov = f @ self.cov @ f.T + q

    def _init_from_wls(self, ep: Epochs, k: int) -> bool:
        sub = Epochs(*(getattr(ep, name)[k:k + 1] for name in
                       ("t_s", "sat_pos_m", "sat_vel_mps", "pr_m", "rr_mps", "sigma_pr_m", "sigma_rr_mps",
                        "used", "update")))
        sol = self._wls.solve(sub)
        if sol.fix_mode[0] != FIX_3D:
            return False
        self.x = np.concatenate([sol.pos_ecef_m[0], sol.vel_ecef_mps[0], [sol.clock_bias_m[0]],
                                 [sol.clock_drift_mps[0]]])
        cov = np.zeros((8, 8))
        cov[0:3, 0:3] = sol.cov_pos_m2[0]
        cov[3:6, 3:6] = sol.cov_vel_m2ps2[0] + np.eye(3) * 1e-2
        cov[6, 6] = sol.var_clock_m2[0]
        cov[7, 7] = self.p.init_drift_sigma_mps**2
        self.cov = cov
        return True

    @abstractmethod
    def _update(self, ep: Epochs, k: int, sel: NDArray[np.intp]) -> None:
        """Measurement update at epoch ``k`` with the satellite slots ``sel``."""

    def solve(self, ep: Epochs) -> Solution:
        n = len(ep)
        out = _nan_solution(n)
        n_used = ep.used.sum(axis=1)
        for k in range(n):
            t = float(ep.t_s[k])
            updated = False
            if self.x is None:
                if ep.update[k] and n_used[k] >= 4 and self._init_from_wls(ep, k):
                    self.t_s = t
                    updated = True
                else:
                    continue
            else:
                dt = t - self.t_s
                if dt > 0.0:
                    self._predict(dt)
                self.t_s = t
                if ep.update[k] and n_used[k] >= 1:
                    self._update(ep, k, np.flatnonzero(ep.used[k]))
                    updated = True
            assert self.x is not None and self.cov is not None
            if updated and n_used[k] >= 3:
                self.last_fix_t_s = t
                out["fix_mode"][k] = FIX_3D if n_used[k] >= 4 else FIX_2D
            elif t - self.last_fix_t_s <= self.p.max_dead_reckoning_s:
                out["fix_mode"][k] = FIX_DEAD_RECKONING
            out["n_used"][k] = n_used[k] if updated else 0
            out["pos_ecef_m"][k] = self.x[0:3]
            out["vel_ecef_mps"][k] = self.x[3:6]
            out["clock_bias_m"][k] = self.x[6]
            out["clock_drift_mps"][k] = self.x[7]
            out["cov_pos_m2"][k] = self.cov[0:3, 0:3]
            out["cov_vel_m2ps2"][k] = self.cov[3:6, 3:6]
            out["var_clock_m2"][k] = self.cov[6, 6]
        return Solution(**out)  # type: ignore[arg-type]


def _meas_model(x: NDArray[np.float64], sat: NDArray[np.float64], vs: NDArray[np.float64]
                ) -> NDArray[np.float64]:
    """Predicted ``[pr..., rr...]`` for state(s) ``x (..., 8)``; satellites ``(m, 3)``."""
    d = sat - x[..., None, 0:3]
    rng = np.linalg.norm(d, axis=-1)
    u = d / rng[..., None]
    rr = np.einsum("...si,...si->...s", u, vs - x[..., None, 3:6]) + x[..., 7:8]
    return np.concatenate([rng + x[..., 6:7], rr], axis=-1)


class EkfSolver(_KalmanBase):
    """Extended Kalman filter on pseudoranges and range rates."""

    name = "ekf"

    def _update(self, ep: Epochs, k: int, sel: NDArray[np.intp]) -> None:
        assert self.x is not None and self.cov is not None
        x, cov = self.x, self.cov
        sat, vs = ep.sat_pos_m[k, sel], ep.sat_vel_mps[k, sel]
        m = sel.size
        d = sat - x[0:3]
        rng = np.sqrt(np.einsum("si,si->s", d, d))
        u = d / rng[:, None]
        z_hat = np.empty(2 * m)
        z_hat[:m] = rng + x[6]
        z_hat[m:] = np.einsum("si,si->s", u, vs - x[3:6]) + x[7]
        innov = np.empty(2 * m)
        innov[:m] = ep.pr_m[k, sel]
        innov[m:] = ep.rr_mps[k, sel]
        innov -= z_hat
        r_diag = np.empty(2 * m)
        r_diag[:m] = ep.sigma_pr_m[k, sel]
        r_diag[m:] = ep.sigma_rr_mps[k, sel]
        r_diag *= r_diag
        h = np.zeros((2 * m, 8))
        h[:m, 0:3] = -u
        h[:m, 6] = 1.0
        h[m:, 3:6] = -u
        h[m:, 7] = 1.0
        ph = cov @ h.T
        s_mat = h @ ph
        s_mat[np.diag_indices(2 * m)] += r_diag
        gain = np.linalg.solve(s_mat, ph.T).T
        self.x = x + gain @ innov
        ikh = np.eye(8) - gain @ h
        self.cov = ikh @ cov @ ikh.T + (gain * r_diag) @ gain.T  # Joseph form


class UkfSolver(_KalmanBase):
    """Unscented Kalman filter (scaled UT, alpha=0.5, beta=2, kappa=0) on the same measurements."""

    name = "ukf"
    alpha, beta, kappa = 0.5, 2.0, 0.0

    def _update(self, ep: Epochs, k: int, sel: NDArray[np.intp]) -> None:
        assert self.x is not None and self.cov is not None
        nx = 8
        lam = self.alpha**2 * (nx + self.kappa) - nx
        wm = np.full(2 * nx + 1, 1.0 / (2.0 * (nx + lam)))
        wc = wm.copy()
        wm[0] = lam / (nx + lam)
        wc[0] = wm[0] + (1.0 - self.alpha**2 + self.beta)
        sym = 0.5 * (self.cov + self.cov.T)
        root = np.linalg.cholesky((nx + lam) * sym + 1e-9 * np.eye(nx))
        sigma = np.concatenate([self.x[None], self.x + root.T, self.x - root.T])
        sat, vs = ep.sat_pos_m[k, sel], ep.sat_vel_mps[k, sel]
        zs = _meas_model(sigma, sat, vs)  # (2n+1, 2m)
        z_hat = wm @ zs
        dz = zs - z_hat
        dx = sigma - self.x
        r_diag = np.concatenate([ep.sigma_pr_m[k, sel], ep.sigma_rr_mps[k, sel]]) ** 2
        s = (dz * wc[:, None]).T @ dz + np.diag(r_diag)
        pxz = (dx * wc[:, None]).T @ dz
        gain = np.linalg.solve(s, pxz.T).T
        z = np.concatenate([ep.pr_m[k, sel], ep.rr_mps[k, sel]])
        self.x = self.x + gain @ (z - z_hat)
        self.cov = self.cov - gain @ s @ gain.T
        self.cov = 0.5 * (self.cov + self.cov.T)


def make_solver(name: str, params: FilterParams) -> WlsSolver | EkfSolver | UkfSolver:
    """The solver called ``name`` (one of ``FILTERS``)."""
    if name == "wls":
        return WlsSolver(params)
    if name == "ekf":
        return EkfSolver(params)
    if name == "ukf":
        return UkfSolver(params)
    raise SensorError(f"filter: {name!r}; allowed {FILTERS}")
