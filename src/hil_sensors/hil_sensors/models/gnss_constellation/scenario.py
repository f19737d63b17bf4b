"""Synthetic truth for driving the receiver without the dynamics node: level flight, straight or turning.

``level_flight_truth`` builds a kinematically consistent ``TruthBatch`` (hil_dynamics contract):
constant speed and altitude over a flat-earth NED frame about ``home_lla``, heading changing at a
constant rate (0 = straight), coordinated bank ``tan(phi) = V * psi_dot / g``; specific force and
body rates follow from the motion (Earth rotation ignored, as in the flat-earth dynamics), so an
INS mechanised from them reproduces the trajectory. Ambient air is ISA; the magnetic field is left
at zero (not used by the GNSS models). ``truth_imu`` samples it as an ideal or noisy IMU.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_dynamics.models.environment import gravity_wgs84_mps2, isa, ned_to_lla
from hil_dynamics.models.frames import euler_to_quat, quat_to_dcm
from hil_dynamics.models.state import TruthBatch
from hil_sensors.errors import SensorError

__all__ = ["level_flight_truth", "truth_imu"]


def level_flight_truth(duration_s: float, rate_hz: float = 100.0, speed_mps: float = 50.0,
                       turn_rate_dps: float = 0.0, heading0_deg: float = 0.0,
                       home_lla: ArrayLike = (45.07, 7.65, 300.0), t0_ns: int = 0) -> Any:
    """Truth samples ``t0 .. t0 + duration`` at ``rate_hz`` of a level flight (see module doc)."""
    if duration_s <= 0 or rate_hz <= 0:
        raise SensorError(f"duration_s {duration_s} and rate_hz {rate_hz} must be > 0")
    n = int(round(duration_s * rate_hz)) + 1
    t_s = np.arange(n) / rate_hz
    t_ns = t0_ns + np.round(t_s * 1e9).astype(np.int64)
    home = np.asarray(home_lla, float)
    v = float(speed_mps)
    w = np.radians(turn_rate_dps)
    psi = np.radians(heading0_deg) + w * t_s
    if abs(w) > 0:
        north = v / w * (np.sin(psi) - np.sin(psi[0]))
        east = -v / w * (np.cos(psi) - np.cos(psi[0]))
    else:
        north, east = v * t_s * np.cos(psi), v * t_s * np.sin(psi)
    pos = np.stack([north, east, np.zeros(n)], axis=-1)
    vel = np.stack([v * np.cos(psi), v * np.sin(psi), np.zeros(n)], axis=-1)
    acc = np.stack([-v * w * np.sin(psi), v * w * np.cos(psi), np.zeros(n)], axis=-1)
    lla = ned_to_lla(pos, home)
    g = np.asarray(gravity_wgs84_mps2(lla[:, 0], lla[:, 2]), float)
    phi = np.arctan2(v * w, g)
    zeros = np.zeros(n)
    quat = euler_to_quat(phi, zeros, psi)
    c_nb = quat_to_dcm(quat)  # v_ned = C @ v_frd
    grav = np.stack([zeros, zeros, g], axis=-1)
    f_frd = np.einsum("tji,tj->ti", c_nb, acc - grav)
    vel_frd = np.einsum("tji,tj->ti", c_nb, vel)
    omega = np.stack([zeros, np.sin(phi) * w, np.cos(phi) * w], axis=-1)
    p, t_k, rho = isa(lla[:, 2])
    return TruthBatch(
        t_ns=t_ns, pos_ned_m=pos, lat_deg=lla[:, 0], lon_deg=lla[:, 1], alt_m=lla[:, 2],
        vel_ned_mps=vel, vel_frd_mps=vel_frd, quat_wxyz=quat, euler_rpy_rad=np.stack([phi, zeros, psi], -1),
        omega_frd_radps=omega, alpha_frd_radps2=np.zeros((n, 3)), accel_ned_mps2=acc,
        specific_force_frd_mps2=f_frd, gravity_ned_mps2=grav, wind_ned_mps=np.zeros((n, 3)),
        airspeed_frd_mps=vel_frd, ambient_temp_degc=np.asarray(t_k) - 273.15, ambient_pressure_pa=p,
        air_density_kgpm3=rho, mag_field_ned_t=np.zeros((n, 3)), on_ground=np.zeros(n, bool),
    )


def truth_imu(truth: Any, rng: np.random.Generator | None = None, accel_sigma_mps2: float = 0.0,
              gyro_sigma_radps: float = 0.0, accel_bias_mps2: ArrayLike = (0.0, 0.0, 0.0),
              gyro_bias_radps: ArrayLike = (0.0, 0.0, 0.0)) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """IMU samples at the truth times: ``(specific_force_frd_mps2 (N,3), omega_frd_radps (N,3))``.

    White noise (per-sample sigma) needs ``rng``; constant biases are added as given.
    """
    f = np.array(truth.specific_force_frd_mps2, dtype=float) + np.asarray(accel_bias_mps2, float)
    w = np.array(truth.omega_frd_radps, dtype=float) + np.asarray(gyro_bias_radps, float)
    if accel_sigma_mps2 > 0 or gyro_sigma_radps > 0:
        if rng is None:
            raise SensorError("rng: a numpy Generator is needed for IMU noise")
        f = f + accel_sigma_mps2 * rng.standard_normal(f.shape)
        w = w + gyro_sigma_radps * rng.standard_normal(w.shape)
    return f, w
