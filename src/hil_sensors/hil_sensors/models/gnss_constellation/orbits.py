"""Satellite positions, velocities and clocks from an almanac (IS-GPS-200 Table 20-IV).

Vectorised over satellites and time: times broadcast against the ``(S,)`` almanac arrays, so
``t_gps_s`` of shape ``(T, 1)`` or ``(T, S)`` gives ``(T, S)`` results. Kepler's equation is solved
by Newton iteration (GPS eccentricities are < 0.03; six steps reach 1e-15 rad). The longitude of
the ascending node carries the Earth rotation correction of the ICD,
``Omega = Omega0 + (Omegadot - Omega_e) tk - Omega_e toa``, which is where the week that ``toa``
counts from matters. Time from the reference epoch is continuous (no +-302400 s week wrap is
needed because GPS time is kept as continuous seconds). Velocities are the analytic time
derivatives. ``transmit_states`` solves the signal transit time and applies the Earth rotation
during transit (Sagnac), giving each satellite where it was at transmission, in the ECEF frame of
the reception instant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_sensors.models.gnss_constellation.almanac import Almanac
from hil_sensors.models.gnss_constellation.timebase import (
    C_MPS,
    F_REL_S_PER_SQRTM,
    MU_M3PS2,
    OMEGA_E_RADPS,
)

__all__ = ["SatStates", "satellite_states", "transmit_states"]

_KEPLER_ITERATIONS = 6


@dataclass(frozen=True, eq=False)
class SatStates:
    """Satellite states, shapes ``(..., S, 3)`` and ``(..., S)``; ``tau_s`` is the transit time."""

    pos_ecef_m: NDArray[np.float64]
    vel_ecef_mps: NDArray[np.float64]
    clock_s: NDArray[np.float64]  # af0 + af1 tk + relativistic term (the broadcast clock)
    clock_drift_sps: NDArray[np.float64]
    tau_s: NDArray[np.float64] | None = None


def satellite_states(alm: Almanac, t_gps_s: ArrayLike) -> SatStates:
    """ECEF position/velocity and clock of every almanac satellite at GPS time(s) ``t_gps_s``.

    ``t_gps_s``: scalar, ``(T, 1)`` or ``(T, S)`` GPS seconds. Returns arrays ``(..., S, 3)``.
    """
    t = np.asarray(t_gps_s, dtype=np.float64)
    tk = t - alm.ref_gps_s  # broadcasts (S,) against (..., S) or (..., 1)
    a = alm.sqrt_a_sqrtm**2
    n0 = np.sqrt(MU_M3PS2 / a**3)
    e = alm.e
    m = alm.m0_rad + n0 * tk
    ecc = m.copy()
    for _ in range(_KEPLER_ITERATIONS):
        ecc = ecc - (ecc - e * np.sin(ecc) - m) / (1.0 - e * np.cos(ecc))
    sin_e, cos_e = np.sin(ecc), np.cos(ecc)
    one_m_ecos = 1.0 - e * cos_e
    sq = np.sqrt(1.0 - e * e)
    nu = np.arctan2(sq * sin_e, cos_e - e)
    u = nu + alm.argp_rad
    r = a * one_m_ecos
    omega_dot = alm.omegadot_radps - OMEGA_E_RADPS
    om = alm.omega0_rad + omega_dot * tk - OMEGA_E_RADPS * alm.toa_s
    cos_u, sin_u = np.cos(u), np.sin(u)
    cos_o, sin_o = np.cos(om), np.sin(om)
    cos_i, sin_i = np.cos(alm.i0_rad), np.sin(alm.i0_rad)
    xp, yp = r * cos_u, r * sin_u
    x = xp * cos_o - yp * cos_i * sin_o
    y = xp * sin_o + yp * cos_i * cos_o
    z = yp * sin_i
    # derivatives
    e_dot = n0 / one_m_ecos
    u_dot = e_dot * sq / one_m_ecos
    r_dot = a * e * sin_e * e_dot
    xp_dot = r_dot * cos_u - r * sin_u * u_dot
    yp_dot = r_dot * sin_u + r * cos_u * u_dot
    vx = xp_dot * cos_o - yp_dot * cos_i * sin_o - omega_dot * y
    vy = xp_dot * sin_o + yp_dot * cos_i * cos_o + omega_dot * x
    vz = yp_dot * sin_i
    rel = F_REL_S_PER_SQRTM * e * alm.sqrt_a_sqrtm
    clock = alm.af0_s + alm.af1_sps * tk + rel * sin_e
    drift = alm.af1_sps + rel * cos_e * e_dot
    return SatStates(
        pos_ecef_m=np.stack([x, y, z], axis=-1),
        vel_ecef_mps=np.stack([vx, vy, vz], axis=-1),
        clock_s=np.asarray(clock, dtype=np.float64),
        clock_drift_sps=np.asarray(np.broadcast_to(drift, clock.shape), dtype=np.float64),
    )


def _rotate_z(vec: NDArray[np.float64], theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotate ``(..., 3)`` vectors by ``-theta`` about z (the ECEF frame turning by ``theta``)."""
    c, s = np.cos(theta), np.sin(theta)
    x, y = vec[..., 0], vec[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y, vec[..., 2]], axis=-1)


def transmit_states(alm: Almanac, t_rx_gps_s: ArrayLike, rx_ecef_m: ArrayLike,
                    iterations: int = 2) -> SatStates:
    """Satellite states at signal transmission, in the ECEF frame at reception.

    ``t_rx_gps_s (T,)`` reception times, ``rx_ecef_m (T, 3)`` receiver positions. The transit time
    ``tau`` is iterated from 0.075 s (two passes leave picoseconds, i.e. nanometres); positions and velocities are
    rotated by ``Omega_e * tau`` about z. Returns ``(T, S, 3)`` / ``(T, S)`` arrays with ``tau_s``.
    """
    t_rx = np.atleast_1d(np.asarray(t_rx_gps_s, dtype=np.float64))[:, None]
    rx = np.atleast_2d(np.asarray(rx_ecef_m, dtype=np.float64))[:, None, :]
    tau = np.full((t_rx.shape[0], len(alm)), 0.075)
    for _ in range(iterations):
        st = satellite_states(alm, t_rx - tau)
        pos = _rotate_z(st.pos_ecef_m, OMEGA_E_RADPS * tau)
        tau = np.linalg.norm(pos - rx, axis=-1) / C_MPS
    theta = OMEGA_E_RADPS * tau
    st = satellite_states(alm, t_rx - tau)
    return SatStates(
        pos_ecef_m=_rotate_z(st.pos_ecef_m, theta),
        vel_ecef_mps=_rotate_z(st.vel_ecef_mps, theta),
        clock_s=st.clock_s,
        clock_drift_sps=st.clock_drift_sps,
        tau_s=tau,
    )
