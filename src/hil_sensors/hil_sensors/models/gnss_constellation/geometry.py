"""Receiver-satellite geometry: WGS 84 conversions, azimuth/elevation, masks, DOP.

Geodetic -> ECEF uses pymap3d; ECEF -> geodetic is Bowring's method here (the hot path of every
solution; checked against pymap3d). The local frame here is ENU because DOPs are
defined on east/north/up; callers that need NED swap once. ``dops`` takes unit line-of-sight
vectors in ENU with a boolean ``used`` mask ``(T, S)`` and returns the five DOPs ``(T,)``
(NaN where fewer than 4 satellites are used), from ``Q = (G^T G)^-1`` with rows
``G_i = [-e_i, -n_i, -u_i, 1]``. Masks are either a constant elevation or a function of azimuth
(piecewise linear in azimuth over breakpoints, periodic over 360 deg).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray

from hil_sensors.errors import SensorError

__all__ = [
    "DOPS",
    "ElevationMask",
    "Dops",
    "az_el",
    "dops",
    "ecef_to_enu_matrix",
    "ecef_to_lla",
    "lla_to_ecef",
]


def lla_to_ecef(lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike) -> NDArray[np.float64]:
    """WGS 84 geodetic -> ECEF, ``(N,)`` each -> ``(N, 3)`` metres."""
    x, y, z = pymap3d.geodetic2ecef(np.asarray(lat_deg, float), np.asarray(lon_deg, float),
                                    np.asarray(alt_m, float))
    return np.stack([np.asarray(x), np.asarray(y), np.asarray(z)], axis=-1)


_A_M = 6378137.0
_F = 1.0 / 298.257223563
_B_M = _A_M * (1.0 - _F)
_E2 = _F * (2.0 - _F)
_EP2 = _E2 / (1.0 - _E2)


def ecef_to_lla(ecef_m: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """ECEF ``(N, 3)`` -> WGS 84 ``(lat_deg, lon_deg, alt_m)``, each ``(N,)``.

    Bowring's method with two refinements of the parametric latitude (sub-millimetre from the
    ground to GPS altitude; a test compares with pymap3d), a handful of numpy operations.
    """
    q = np.asarray(ecef_m, dtype=np.float64)
    x, y, z = q[..., 0], q[..., 1], q[..., 2]
    p = np.hypot(x, y)
    beta = np.arctan2(z * _A_M, p * _B_M)
    for _ in range(2):
        lat = np.arctan2(z + _EP2 * _B_M * np.sin(beta) ** 3, p - _E2 * _A_M * np.cos(beta) ** 3)
        beta = np.arctan2((1.0 - _F) * np.sin(lat), np.cos(lat))
    lat = np.arctan2(z + _EP2 * _B_M * np.sin(beta) ** 3, p - _E2 * _A_M * np.cos(beta) ** 3)
    sl, cl = np.sin(lat), np.cos(lat)
    n = _A_M / np.sqrt(1.0 - _E2 * sl * sl)
    # height without the 1/cos singularity at the poles
    alt = p * cl + z * sl - _A_M * _A_M / n
    return np.degrees(lat), np.degrees(np.arctan2(y, x)), alt


def ecef_to_enu_matrix(lat_deg: ArrayLike, lon_deg: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``(N, 3, 3)`` taking ECEF vectors to local ENU (rows e, n, u)."""
    lat = np.radians(np.atleast_1d(np.asarray(lat_deg, float)))
    lon = np.radians(np.atleast_1d(np.asarray(lon_deg, float)))
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    zero = np.zeros_like(lat)
    east = np.stack([-so, co, zero], axis=-1)
    north = np.stack([-sl * co, -sl * so, cl], axis=-1)
    up = np.stack([cl * co, cl * so, sl], axis=-1)
    return np.stack([east, north, up], axis=-2)


def az_el(rx_ecef_m: ArrayLike, sat_ecef_m: ArrayLike, r_ecef_to_enu: ArrayLike
          ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Azimuth, elevation (rad), range (m) and ENU unit line of sight of each satellite.

    ``rx_ecef_m (T, 3)``, ``sat_ecef_m (T, S, 3)``, ``r_ecef_to_enu (T, 3, 3)``. Azimuth in
    ``[0, 2 pi)`` clockwise from north; results ``(T, S)`` and ``(T, S, 3)``.
    """
    rx = np.asarray(rx_ecef_m, float)
    d = np.asarray(sat_ecef_m, float) - rx[:, None, :]
    rng = np.linalg.norm(d, axis=-1)
    los_ecef = d / rng[..., None]
    los_enu = np.einsum("tij,tsj->tsi", np.asarray(r_ecef_to_enu, float), los_ecef)
    el = np.arcsin(np.clip(los_enu[..., 2], -1.0, 1.0))
    az = np.mod(np.arctan2(los_enu[..., 0], los_enu[..., 1]), 2.0 * np.pi)
    return az, el, rng, los_enu


@dataclass(frozen=True)
class ElevationMask:
    """Minimum elevation, constant or piecewise linear in azimuth (periodic).

    ``azimuth_deg``: increasing breakpoints in [0, 360); ``elevation_deg``: the mask at each. One
    breakpoint (or ``constant(x)``) is a constant mask.
    """

    azimuth_deg: tuple[float, ...]
    elevation_deg: tuple[float, ...]

    def __post_init__(self) -> None:
        az, el = tuple(float(a) for a in self.azimuth_deg), tuple(float(e) for e in self.elevation_deg)
        if len(az) == 0 or len(az) != len(el):
            raise SensorError(
                f"mask: azimuth_deg ({len(az)}) and elevation_deg ({len(el)}) need the same length >= 1"
            )
        if any(not 0.0 <= a < 360.0 for a in az) or any(b <= a for a, b in zip(az, az[1:], strict=False)):
            raise SensorError(f"mask.azimuth_deg: {az} must increase strictly within [0, 360)")
        if any(not -10.0 <= e <= 90.0 for e in el):
            raise SensorError(f"mask.elevation_deg: {el} must lie in [-10, 90] deg")
        object.__setattr__(self, "azimuth_deg", az)
        object.__setattr__(self, "elevation_deg", el)

    @classmethod
    def constant(cls, elevation_deg: float) -> ElevationMask:
        return cls((0.0,), (float(elevation_deg),))

    @classmethod
    def from_config(cls, value: float | Sequence[Sequence[float]] | dict[str, Sequence[float]]) -> ElevationMask:
        """A number (constant), ``[[az, el], ...]`` pairs or ``{azimuth_deg: [...], elevation_deg: [...]}``."""
        if isinstance(value, int | float):
            return cls.constant(float(value))
        if isinstance(value, dict):
            try:
                return cls(tuple(value["azimuth_deg"]), tuple(value["elevation_deg"]))
            except KeyError as exc:
                raise SensorError(f"mask: missing key {exc}; give azimuth_deg and elevation_deg lists") from None
        try:
            pairs = [(float(a), float(e)) for a, e in value]
        except (TypeError, ValueError):
            raise SensorError(
                f"mask: {value!r}; allowed: a number (deg), [[az_deg, el_deg], ...] or "
                "{azimuth_deg: [...], elevation_deg: [...]}"
            ) from None
        return cls(tuple(p[0] for p in pairs), tuple(p[1] for p in pairs))

    @property
    def is_constant(self) -> bool:
        return len(set(self.elevation_deg)) == 1

    def elevation_rad(self, az_rad: ArrayLike) -> NDArray[np.float64]:
        """The mask elevation (rad) at each azimuth (rad), same shape."""
        az = np.asarray(az_rad, float)
        if self.is_constant:
            return np.full(az.shape, np.radians(self.elevation_deg[0]))
        xp = np.array(self.azimuth_deg + (self.azimuth_deg[0] + 360.0,))
        fp = np.array(self.elevation_deg + (self.elevation_deg[0],))
        return np.radians(np.interp(np.degrees(az), xp, fp, period=360.0))


DOPS = ("gdop", "pdop", "hdop", "vdop", "tdop")


@dataclass(frozen=True, eq=False)
class Dops:
    """Dilutions of precision, each ``(T,)``; NaN where the geometry is not solvable."""

    gdop: NDArray[np.float64]
    pdop: NDArray[np.float64]
    hdop: NDArray[np.float64]
    vdop: NDArray[np.float64]
    tdop: NDArray[np.float64]


def dops(los_enu: ArrayLike, used: ArrayLike) -> Dops:
    """DOPs of the used satellites: ``los_enu (T, S, 3)`` unit vectors, ``used (T, S)`` bool."""
    los = np.asarray(los_enu, float)
    w = np.asarray(used, bool).astype(float)
    t = los.shape[0]
    g = np.concatenate([-los, np.ones(los.shape[:-1] + (1,))], axis=-1)  # (T, S, 4)
    normal = np.einsum("tsi,ts,tsj->tij", g, w, g)
    ok = w.sum(axis=1) >= 4
    ok &= np.abs(np.linalg.det(np.where(ok[:, None, None], normal, np.eye(4)))) > 1e-9
    q = np.full((t, 4, 4), np.nan)
    if np.any(ok):
        q[ok] = np.linalg.inv(normal[ok])
    d = np.diagonal(q, axis1=1, axis2=2)
    return Dops(
        gdop=np.sqrt(d.sum(axis=1)),
        pdop=np.sqrt(d[:, :3].sum(axis=1)),
        hdop=np.sqrt(d[:, :2].sum(axis=1)),
        vdop=np.sqrt(d[:, 2]),
        tdop=np.sqrt(d[:, 3]),
    )
