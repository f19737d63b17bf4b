"""Synthetic truth trajectories (real ``TruthBatch`` objects) for tests, tools and the benchmark.

Kinematically consistent: attitude, body rates and accelerations are analytic; the specific force
is ``R_frd_ned (a_ned - g_ned)``; gravity, ISA pressure and density, the flat-earth LLA and the
magnetic field come from ``hil_dynamics.models.environment`` (the field of one WMM evaluation at
home, constant over the small area flown).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

import hil_dynamics.models.environment as env
from hil_dynamics.models.frames import euler_to_quat, quat_conj, quat_rotate, quat_to_euler
from hil_dynamics.models.state import TruthBatch

__all__ = ["DEFAULT_HOME_LLA", "circle_truth", "static_truth", "truth_from_kinematics"]

DEFAULT_HOME_LLA = (47.397742, 8.545594, 488.0)  # PX4 SITL default home (Zurich)
_DEFAULT_FIELD_NED_T = (2.15e-5, 0.17e-5, 4.31e-5)  # close to WMM at the default home

FloatArray = NDArray[np.float64]


def truth_from_kinematics(
    t_ns: ArrayLike,
    pos_ned_m: ArrayLike,
    vel_ned_mps: ArrayLike,
    accel_ned_mps2: ArrayLike,
    quat_wxyz: ArrayLike,
    omega_frd_radps: ArrayLike,
    alpha_frd_radps2: ArrayLike,
    home_lla: ArrayLike = DEFAULT_HOME_LLA,
    ambient_temp_degc: ArrayLike | None = None,
    wind_ned_mps: ArrayLike | None = None,
    mag_field_ned_t: ArrayLike | None = None,
) -> TruthBatch:
    """Fill every TruthBatch field from the kinematics (arrays with the time axis first)."""
    t = np.asarray(t_ns, dtype=np.int64)
    n = t.shape[0]
    pos = np.asarray(pos_ned_m, dtype=float)
    vel = np.asarray(vel_ned_mps, dtype=float)
    acc = np.asarray(accel_ned_mps2, dtype=float)
    q = np.asarray(quat_wxyz, dtype=float)
    lla = env.ned_to_lla(pos, home_lla)
    g = env.gravity_wgs84_mps2(lla[:, 0], lla[:, 2])
    g_ned = np.zeros((n, 3))
    g_ned[:, 2] = g
    q_inv = quat_conj(q)
    wind = np.zeros((n, 3)) if wind_ned_mps is None else np.broadcast_to(np.asarray(wind_ned_mps, float), (n, 3))
    p, temp_k, rho = env.isa(lla[:, 2])
    amb = temp_k - 273.15 if ambient_temp_degc is None else np.broadcast_to(np.asarray(ambient_temp_degc, float), (n,))
    field = np.broadcast_to(np.asarray(_DEFAULT_FIELD_NED_T if mag_field_ned_t is None else mag_field_ned_t, float), (n, 3))
    return TruthBatch(
        t_ns=t, pos_ned_m=pos, lat_deg=lla[:, 0], lon_deg=lla[:, 1], alt_m=lla[:, 2], vel_ned_mps=vel,
        vel_frd_mps=quat_rotate(q_inv, vel), quat_wxyz=q, euler_rpy_rad=quat_to_euler(q),
        omega_frd_radps=np.broadcast_to(np.asarray(omega_frd_radps, float), (n, 3)),
        alpha_frd_radps2=np.broadcast_to(np.asarray(alpha_frd_radps2, float), (n, 3)),
        accel_ned_mps2=acc, specific_force_frd_mps2=quat_rotate(q_inv, acc - g_ned), gravity_ned_mps2=g_ned,
        wind_ned_mps=wind, airspeed_frd_mps=quat_rotate(q_inv, vel - wind), ambient_temp_degc=amb,
        ambient_pressure_pa=np.broadcast_to(p, (n,)), air_density_kgpm3=np.broadcast_to(rho, (n,)),
        mag_field_ned_t=field, on_ground=np.zeros(n, dtype=bool),
    )


def static_truth(
    duration_s: float,
    rate_hz: float = 1000.0,
    home_lla: ArrayLike = DEFAULT_HOME_LLA,
    rpy_rad: ArrayLike = (0.0, 0.0, 0.0),
    ambient_temp_degc: float | Callable[[FloatArray], FloatArray] | None = None,
    t0_ns: int = 0,
) -> TruthBatch:
    """A vehicle at rest at home for ``duration_s``; ``ambient_temp_degc`` may be ``f(t_s)``."""
    n = int(round(duration_s * rate_hz)) + 1
    t = t0_ns + np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)
    q = np.broadcast_to(euler_to_quat(*np.asarray(rpy_rad, dtype=float)), (n, 4))
    z = np.zeros((n, 3))
    amb = ambient_temp_degc(t * 1e-9) if callable(ambient_temp_degc) else ambient_temp_degc  # type: ignore[arg-type]
    return truth_from_kinematics(t, z, z, z, q, z, z, home_lla, amb)


def circle_truth(
    duration_s: float,
    rate_hz: float = 1000.0,
    radius_m: float = 20.0,
    speed_mps: float = 5.0,
    climb_mps: float = 0.5,
    home_lla: ArrayLike = DEFAULT_HOME_LLA,
    wind_ned_mps: ArrayLike = (2.0, -1.0, 0.0),
) -> TruthBatch:
    """A climbing circle flown nose-forward (constant yaw rate), level attitude."""
    n = int(round(duration_s * rate_hz)) + 1
    t = np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)
    ts = t * 1e-9
    w = speed_mps / radius_m
    ph = w * ts
    pos = np.stack([radius_m * np.sin(ph), radius_m * (1 - np.cos(ph)), -climb_mps * ts - 5.0], axis=1)
    vel = np.stack([speed_mps * np.cos(ph), speed_mps * np.sin(ph), np.full(n, -climb_mps)], axis=1)
    acc = np.stack([-speed_mps * w * np.sin(ph), speed_mps * w * np.cos(ph), np.zeros(n)], axis=1)
    q = euler_to_quat(np.zeros(n), np.zeros(n), ph)
    omega = np.tile([0.0, 0.0, w], (n, 1))
    return truth_from_kinematics(t, pos, vel, acc, q, omega, np.zeros((n, 3)), home_lla, None, wind_ned_mps)
