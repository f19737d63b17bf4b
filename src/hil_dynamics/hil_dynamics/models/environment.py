"""Environment models of Algorithm 1 lines 5-8 (FPGA paper): geodesy, gravity, atmosphere, magnetism.

- ``ned_to_lla`` / ``lla_to_ned``: flat earth about a home point, the model of MATLAB's flat2lla
  (meridian and prime-vertical radii of curvature of WGS84 at the home latitude), with the home
  height added to both radii. Valid for a few km; the error grows with distance squared (see the
  README table against pymap3d).
- ``gravity_wgs84_mps2``: WGS84 normal gravity, Somigliana's closed form on the ellipsoid plus the
  second-order free-air correction in height (NIMA TR8350.2 eq. 4-1 and 4-3).
- ``isa``: the International Standard Atmosphere (ICAO / US Standard Atmosphere 1976 layers) from
  -610 m to 84 852 m geopotential altitude; ``geopotential_altitude_m`` converts geometric heights.
- Gravity, ISA and the geopotential altitude are written once, as scalar numba kernels
  (``gravity_kernel``, ``isa_kernel``, ``geopotential_kernel``): the array functions here loop over
  them and the 6DOF core (``core.gravity_mps2``, ``core.atmosphere``) calls them per step, so the
  truth rows and these functions agree bit for bit.
- ``MagneticField``: World Magnetic Model 2025 through pygeomag (its shipped WMM.COF), evaluated on
  a coarse lazily-filled grid and interpolated trilinearly, because one pygeomag call costs ~1 ms.
- ``AmbientTemperature``: ISA temperature shifted to a configured sea-level temperature, plus an
  optional piecewise-linear schedule of offsets over sim time (for temperature fault cases).

All functions take scalars or arrays and broadcast; shapes are stated per function.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models import jit
from hil_dynamics.models.jit import NO_NRT

jit.install()  # before the first @njit(cache=True) of this module

__all__ = [
    "ISA_P0_PA",
    "ISA_T0_K",
    "R_AIR_JPKGK",
    "WGS84_A_M",
    "WGS84_E2",
    "WGS84_F",
    "AmbientTemperature",
    "MagneticField",
    "decimal_year_from_utc",
    "geopotential_altitude_m",
    "geopotential_kernel",
    "gravity_kernel",
    "gravity_wgs84_mps2",
    "isa",
    "isa_kernel",
    "lla_to_ned",
    "ned_to_lla",
]

FloatArray = NDArray[np.float64]

# ---------------------------------------------------------------------------------- WGS84
WGS84_A_M = 6378137.0  # semi-major axis
WGS84_F = 1.0 / 298.257223563  # flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
WGS84_GM_M3PS2 = 3.986004418e14
WGS84_OMEGA_RADPS = 7.292115e-5
WGS84_GAMMA_E_MPS2 = 9.7803253359  # normal gravity at the equator
WGS84_GAMMA_P_MPS2 = 9.8321849378  # normal gravity at the poles
WGS84_B_M = WGS84_A_M * (1.0 - WGS84_F)
_SOMIGLIANA_K = (WGS84_B_M * WGS84_GAMMA_P_MPS2) / (WGS84_A_M * WGS84_GAMMA_E_MPS2) - 1.0
_WGS84_M = WGS84_OMEGA_RADPS**2 * WGS84_A_M**2 * WGS84_B_M / WGS84_GM_M3PS2


def _check_lat(lat_deg: FloatArray, name: str = "lat_deg") -> None:
    if not bool((np.abs(lat_deg) <= 90.0).all()):  # NaN and inf fail the comparison
        raise DynamicsError(f"{name}: must be finite and within [-90, 90] deg")


# free-air factors of ``gravity_kernel``: 2/a (1 + f + m), 4 f / a, 3 / a^2
_G_FA1 = 2.0 / WGS84_A_M * (1.0 + WGS84_F + _WGS84_M)
_G_FA2 = 4.0 * WGS84_F / WGS84_A_M
_G_FA3 = 3.0 / WGS84_A_M**2


@njit(cache=True, **NO_NRT)
def gravity_kernel(lat_rad: float, h_m: float) -> float:
    """WGS84 normal gravity [m/s^2] at geodetic latitude ``lat_rad`` [rad], ellipsoidal height ``h_m``:
    the one implementation (``gravity_wgs84_mps2`` and the 6DOF core call it)."""
    s2 = math.sin(lat_rad) ** 2
    g0 = WGS84_GAMMA_E_MPS2 * (1.0 + _SOMIGLIANA_K * s2) / math.sqrt(1.0 - WGS84_E2 * s2)
    return g0 * (1.0 - (_G_FA1 - _G_FA2 * s2) * h_m + _G_FA3 * h_m * h_m)


@njit(cache=True)
def _gravity_array(lat_deg, h_m):  # noqa: ANN001, ANN202
    out = np.empty(lat_deg.shape[0])
    for i in range(lat_deg.shape[0]):
        out[i] = gravity_kernel(math.radians(lat_deg[i]), h_m[i])
    return out


def gravity_wgs84_mps2(lat_deg: ArrayLike, alt_m: ArrayLike = 0.0) -> FloatArray | float:
    """Magnitude of WGS84 normal gravity [m/s^2] at geodetic latitude and ellipsoidal height.

    Somigliana: ``g0 = g_e (1 + k sin^2 phi) / sqrt(1 - e^2 sin^2 phi)``; free air:
    ``g = g0 (1 - 2/a (1 + f + m - 2 f sin^2 phi) h + 3 h^2 / a^2)``. Shapes broadcast; a scalar
    input gives a float. In NED the vector is ``[0, 0, g]`` (deflection from the normal ignored).
    """
    lat, h = np.broadcast_arrays(np.asarray(lat_deg, dtype=float), np.asarray(alt_m, dtype=float))
    _check_lat(lat)
    if lat.ndim == 0:
        return float(gravity_kernel(math.radians(float(lat)), float(h)))
    g = _gravity_array(np.ascontiguousarray(lat).ravel(), np.ascontiguousarray(h).ravel())
    return np.asarray(g.reshape(lat.shape))


# ---------------------------------------------------------------------------------- flat earth
def _radii(lat0_deg: float) -> tuple[float, float]:
    """Meridian (north) and prime-vertical (east) radii of curvature [m] at ``lat0_deg``."""
    s2 = math.sin(math.radians(lat0_deg)) ** 2
    rn = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * s2)
    rm = rn * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s2)
    return rm, rn


def _home(home_lla: ArrayLike) -> tuple[float, float, float]:
    h = np.asarray(home_lla, dtype=float).reshape(-1)
    if h.shape != (3,) or not np.all(np.isfinite(h)):
        raise DynamicsError("home_lla: must be three finite numbers (lat_deg, lon_deg, alt_m)")
    if abs(h[0]) >= 90.0:
        raise DynamicsError("home_lla: latitude must be within (-90, 90) deg for the flat-earth model")
    if abs(h[1]) > 180.0:
        raise DynamicsError("home_lla: longitude must be within [-180, 180] deg")
    return float(h[0]), float(h[1]), float(h[2])


def ned_to_lla(pos_ned_m: ArrayLike, home_lla: ArrayLike) -> FloatArray:
    """Flat-earth NED position(s) ``(3,)``/``(N, 3)`` about ``home_lla`` to ``[lat_deg, lon_deg, alt_m]``.

    ``lat = lat0 + dN / (R_M + h0)``, ``lon = lon0 + dE / ((R_N + h0) cos lat0)``, ``h = h0 - dD``;
    longitude wrapped to [-180, 180).
    """
    lat0, lon0, h0 = _home(home_lla)
    p = np.asarray(pos_ned_m, dtype=float)
    if p.shape[-1:] != (3,):
        raise DynamicsError(f"pos_ned_m: shape {p.shape}, expected (3,) or (N, 3)")
    rm, rn = _radii(lat0)
    lat = lat0 + np.degrees(p[..., 0] / (rm + h0))
    lon = lon0 + np.degrees(p[..., 1] / ((rn + h0) * math.cos(math.radians(lat0))))
    lon = (lon + 180.0) % 360.0 - 180.0
    alt = h0 - p[..., 2]
    return np.stack([lat, lon, alt], axis=-1)


def lla_to_ned(lla: ArrayLike, home_lla: ArrayLike) -> FloatArray:
    """Inverse of ``ned_to_lla``: ``[lat_deg, lon_deg, alt_m]`` ``(3,)``/``(N, 3)`` to flat-earth NED [m]."""
    lat0, lon0, h0 = _home(home_lla)
    g = np.asarray(lla, dtype=float)
    if g.shape[-1:] != (3,):
        raise DynamicsError(f"lla: shape {g.shape}, expected (3,) or (N, 3)")
    _check_lat(g[..., 0], "lla latitude")
    rm, rn = _radii(lat0)
    dlon = (g[..., 1] - lon0 + 180.0) % 360.0 - 180.0
    north = np.radians(g[..., 0] - lat0) * (rm + h0)
    east = np.radians(dlon) * (rn + h0) * math.cos(math.radians(lat0))
    down = h0 - g[..., 2]
    return np.stack([north, east, down], axis=-1)


# ---------------------------------------------------------------------------------- ISA
ISA_T0_K = 288.15
ISA_P0_PA = 101325.0
R_AIR_JPKGK = 287.05287  # specific gas constant of dry air (ISA)
ISA_G0_MPS2 = 9.80665
EARTH_RADIUS_GEOPOTENTIAL_M = 6356766.0
# layer base geopotential altitude [m], lapse rate [K/m]
_ISA_H = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0])
_ISA_L = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002])
_ISA_MIN_M = -610.0


def _isa_bases() -> tuple[FloatArray, FloatArray]:
    t = [ISA_T0_K]
    p = [ISA_P0_PA]
    for i, lapse in enumerate(_ISA_L[:-1]):
        dh = _ISA_H[i + 1] - _ISA_H[i]
        t1 = t[i] + lapse * dh
        if lapse == 0.0:
            p1 = p[i] * math.exp(-ISA_G0_MPS2 * dh / (R_AIR_JPKGK * t[i]))
        else:
            p1 = p[i] * (t1 / t[i]) ** (-ISA_G0_MPS2 / (lapse * R_AIR_JPKGK))
        t.append(t1)
        p.append(p1)
    return np.array(t), np.array(p)


_ISA_TB, _ISA_PB = _isa_bases()


@njit(cache=True, **NO_NRT)
def geopotential_kernel(h_m: float) -> float:
    """Geopotential altitude ``H = r h / (r + h)`` [m] of geometric height ``h_m`` (r = 6 356 766 m)."""
    r = EARTH_RADIUS_GEOPOTENTIAL_M
    return r * h_m / (r + h_m)


@njit(cache=True, **NO_NRT)
def isa_kernel(alt_m: float) -> tuple[float, float]:
    """ISA ``(pressure_pa, temp_k)`` at geopotential altitude ``alt_m``: the one implementation (``isa``
    and the 6DOF core call it). No range check: below -610 m the first layer, above 84 852 m the last
    one is extrapolated."""
    i = 0
    while i < _ISA_L.shape[0] - 1 and alt_m >= _ISA_H[i + 1]:
        i += 1
    hb = _ISA_H[i]
    lapse = _ISA_L[i]
    tb = _ISA_TB[i]
    pb = _ISA_PB[i]
    temp = tb + lapse * (alt_m - hb)
    if lapse == 0.0:
        p = pb * math.exp(-ISA_G0_MPS2 * (alt_m - hb) / (R_AIR_JPKGK * tb))
    else:
        p = pb * (temp / tb) ** (-ISA_G0_MPS2 / (lapse * R_AIR_JPKGK))
    return p, temp


@njit(cache=True)
def _isa_array(alt_m):  # noqa: ANN001, ANN202
    n = alt_m.shape[0]
    p = np.empty(n)
    temp = np.empty(n)
    rho = np.empty(n)
    for k in range(n):
        pk, tk = isa_kernel(alt_m[k])
        p[k] = pk
        temp[k] = tk
        rho[k] = pk / (R_AIR_JPKGK * tk)
    return p, temp, rho


@njit(cache=True)
def _geopotential_array(h_m):  # noqa: ANN001, ANN202
    out = np.empty(h_m.shape[0])
    for k in range(h_m.shape[0]):
        out[k] = geopotential_kernel(h_m[k])
    return out


def geopotential_altitude_m(h_geometric_m: ArrayLike) -> FloatArray | float:
    """Geopotential altitude ``H = r h / (r + h)`` [m] of geometric height ``h`` (r = 6 356 766 m)."""
    h = np.asarray(h_geometric_m, dtype=float)
    if h.ndim == 0:
        return float(geopotential_kernel(float(h)))
    return np.asarray(_geopotential_array(np.ascontiguousarray(h).ravel()).reshape(h.shape))


def isa(alt_m: ArrayLike) -> tuple[Any, Any, Any]:
    """ISA ``(pressure_pa, temp_k, density_kgpm3)`` at geopotential altitude ``alt_m`` (any shape).

    Valid from -610 m to 84 852 m (the 1976 layers up to the mesopause base); outside raises
    ``DynamicsError``. At the vehicle heights of this project (< 10 km) geometric and geopotential
    altitude differ by < 16 m; ``geopotential_altitude_m`` converts where it matters.
    """
    h = np.asarray(alt_m, dtype=float)
    if np.any(~np.isfinite(h)) or np.any(h < _ISA_MIN_M) or np.any(h > _ISA_H[-1]):
        raise DynamicsError(f"alt_m: ISA is defined from {_ISA_MIN_M} m to {_ISA_H[-1]} m geopotential")
    if h.ndim == 0:
        p, temp = isa_kernel(float(h))
        return float(p), float(temp), float(p / (R_AIR_JPKGK * temp))
    p, temp, rho = _isa_array(np.ascontiguousarray(h).ravel())
    return p.reshape(h.shape), temp.reshape(h.shape), rho.reshape(h.shape)


# ---------------------------------------------------------------------------------- time
def decimal_year_from_utc(epoch_utc: str | _dt.datetime) -> float:
    """Decimal year of an ISO-8601 UTC time (``'2025-06-01T12:00:00Z'``), counting seconds exactly."""
    if isinstance(epoch_utc, str):
        try:
            t = _dt.datetime.fromisoformat(epoch_utc.replace("Z", "+00:00"))
        except ValueError:
            raise DynamicsError(
                f"start_epoch_utc: {epoch_utc!r} is not ISO-8601 (e.g. '2025-06-01T12:00:00Z')"
            ) from None
    else:
        t = epoch_utc
    if t.tzinfo is None:
        t = t.replace(tzinfo=_dt.UTC)
    t = t.astimezone(_dt.UTC)
    y0 = _dt.datetime(t.year, 1, 1, tzinfo=_dt.UTC)
    y1 = _dt.datetime(t.year + 1, 1, 1, tzinfo=_dt.UTC)
    return t.year + (t - y0).total_seconds() / (y1 - y0).total_seconds()


# ---------------------------------------------------------------------------------- WMM
# The WMM releases pygeomag ships, newest first: a run uses the release whose life span covers its
# epoch (the current WMM-2025 by default; the older ones let a campaign replay a past date, e.g. the
# February 2018 GPS almanac, with the field model of that time).
WMM_RELEASES: tuple[tuple[str, str], ...] = (
    ("WMM-2025", "wmm/WMM_2025.COF"),
    ("WMM-2020", "wmm/WMM_2020.COF"),
    ("WMM-2015v2", "wmm/WMM_2015v2.COF"),
    ("WMM-2010", "wmm/WMM_2010.COF"),
)


@lru_cache(maxsize=len(WMM_RELEASES))
def _geomag(release: str = "WMM-2025") -> Any:
    try:
        from pygeomag import GeoMag
    except ImportError:  # pragma: no cover - pinned dependency
        raise DynamicsError("MagneticField: pygeomag (>= 1.1, ships WMM2025) is not installed") from None
    files = dict(WMM_RELEASES)
    if release not in files:
        raise DynamicsError(f"MagneticField: unknown WMM release {release!r}; allowed: {', '.join(files)}")
    gm = GeoMag(coefficients_file=files[release])
    if not str(gm.model).startswith(release):
        raise DynamicsError(f"MagneticField: pygeomag loaded {gm.model}, expected {release} (pygeomag >= 1.1)")
    return gm


def wmm_release_for(decimal_year: float) -> str:
    """The newest shipped WMM release whose life span covers ``decimal_year`` (WMM-2025 if none does)."""
    for release, _ in WMM_RELEASES:
        y0, y1 = _geomag(release).life_span
        if y0 <= decimal_year < y1 or (release == WMM_RELEASES[0][0] and decimal_year == y1):
            return release
    return WMM_RELEASES[0][0]


_NODE_CACHE: dict[tuple[str, float, float, float, bool], dict[tuple[int, int, int], FloatArray]] = {}
_NODE_CACHE_FIELDS = 16  # distinct (model, year, grid) kept
_NODE_CACHE_NODES = 200_000  # nodes kept per field kind (~40 MB)


class MagneticField:
    """World Magnetic Model at a fixed decimal year; field in NED tesla.

    The release is the one whose life span covers the year (``wmm_release_for``: WMM-2025 for
    2025-2030, WMM-2020, WMM-2015v2, WMM-2010 before); ``release`` forces one.

    ``grid_deg`` / ``grid_alt_m`` set the interpolation grid (default 0.05 deg ~ 5.5 km and 500 m:
    the interpolation error is below 1 nT for mid-latitude gradients); ``grid_deg=0`` evaluates
    pygeomag at every point (slow, exact). Grid nodes are computed on first use and cached per
    process for every field of the same release, year and grid.
    """

    def __init__(
        self,
        decimal_year: float,
        *,
        grid_deg: float = 0.05,
        grid_alt_m: float = 500.0,
        allow_outside_lifespan: bool = False,
        release: str | None = None,
    ) -> None:
        if not np.isfinite(decimal_year):
            raise DynamicsError(f"decimal_year: {decimal_year} is not a finite number")
        self.release = wmm_release_for(decimal_year) if release is None else release
        gm = _geomag(self.release)
        y0, y1 = gm.life_span
        if not allow_outside_lifespan and not y0 <= decimal_year <= y1:
            raise DynamicsError(
                f"decimal_year: {decimal_year} outside the {self.release} life span [{y0}, {y1}] and of every "
                f"shipped release ({', '.join(r for r, _ in WMM_RELEASES)}); pass allow_outside_lifespan=True "
                "to extrapolate"
            )
        if grid_deg < 0 or grid_alt_m <= 0:
            raise DynamicsError("MagneticField: grid_deg must be >= 0 and grid_alt_m > 0")
        self.decimal_year = float(decimal_year)
        self.grid_deg = float(grid_deg)
        self.grid_alt_m = float(grid_alt_m)
        self._allow = bool(allow_outside_lifespan)
        # grid nodes are a pure function of the model, the year and the grid, so every field of the
        # same kind shares them (each Simulator makes its own MagneticField; a sweep flies many)
        key = (self.release, self.decimal_year, self.grid_deg, self.grid_alt_m, self._allow)
        if key not in _NODE_CACHE and len(_NODE_CACHE) >= _NODE_CACHE_FIELDS:
            _NODE_CACHE.clear()
        self._nodes: dict[tuple[int, int, int], FloatArray] = _NODE_CACHE.setdefault(key, {})
        self._last_cell: tuple[int, int, int] | None = None
        self._last_corners: list[tuple[float, ...]] = []
        self._block_cell: tuple[int, int, int] | None = None  # the batch path's last cell and its corners
        self._block_corners = np.empty((1, 8, 3))

    @property
    def model(self) -> str:
        """The coefficient set in use (e.g. ``'WMM-2025'``)."""
        return str(_geomag(self.release).model)

    def _exact_nt(self, lat_deg: float, lon_deg: float, alt_m: float) -> FloatArray:
        r = _geomag(self.release).calculate(
            glat=float(lat_deg), glon=float(lon_deg), alt=float(alt_m) / 1000.0, time=self.decimal_year,
            allow_date_outside_lifespan=self._allow,
        )
        return np.array([r.x, r.y, r.z], dtype=float)

    def _node(self, i: int, j: int, k: int) -> FloatArray:
        key = (i, j, k)
        v = self._nodes.get(key)
        if v is None:
            lat = max(-90.0, min(90.0, i * self.grid_deg))
            lon = (j * self.grid_deg + 180.0) % 360.0 - 180.0
            v = self._exact_nt(lat, lon, k * self.grid_alt_m)
            v.flags.writeable = False  # shared by every field with the same model, year and grid
            if len(self._nodes) >= _NODE_CACHE_NODES:
                self._nodes.clear()
            self._nodes[key] = v
        return v

    def _one_nt(self, lat: float, lon: float, alt: float) -> FloatArray:
        """Scalar path (one point per call, e.g. the live node): the last cell's corners are cached."""
        fi, fj, fk = lat / self.grid_deg, lon / self.grid_deg, alt / self.grid_alt_m
        i, j, k = math.floor(fi), math.floor(fj), math.floor(fk)
        if self._last_cell != (i, j, k):
            self._last_corners = [tuple(float(c) for c in self._node(i + di, j + dj, k + dk))
                                  for di in (0, 1) for dj in (0, 1) for dk in (0, 1)]
            self._last_cell = (i, j, k)
        a, b, c = fi - i, fj - j, fk - k
        x = y = z = 0.0
        n = 0
        for wi in (1.0 - a, a):
            for wj in (1.0 - b, b):
                for wk in (1.0 - c, c):
                    w = wi * wj * wk
                    cx, cy, cz = self._last_corners[n]
                    x += w * cx
                    y += w * cy
                    z += w * cz
                    n += 1
        return np.array([x, y, z])

    def _cells_nt(self, lat: FloatArray, lon: FloatArray, alt: FloatArray) -> FloatArray:
        """Trilinear interpolation on the grid, compiled: the distinct cells are looked up once.

        ``_grid_cells`` finds each row's cell and the distinct cells (a vehicle crosses few), the
        corner nodes of those come from ``_node``, ``_grid_interp`` weights them; the products and the
        sum run in the order of ``_one_nt``, element by element, so the result is bit-identical
        whatever the batching.
        """
        if lat.size == 1:
            return self._one_nt(float(lat[0]), float(lon[0]), float(alt[0])).reshape(1, 3)
        cell, cells, frac = _grid_cells(lat, lon, alt, self.grid_deg, self.grid_alt_m)
        listed = cells.tolist()
        if len(listed) == 1 and tuple(listed[0]) == self._block_cell:  # a short batch in the last cell
            return _grid_interp(frac, cell, self._block_corners)
        corners = np.empty((cells.shape[0], 8, 3))
        for c, (i, j, k) in enumerate(listed):
            for n, (di, dj, dk) in enumerate(_CORNERS):
                corners[c, n] = self._node(i + di, j + dj, k + dk)
        if len(listed) == 1:
            self._block_cell, self._block_corners = tuple(listed[0]), corners
        return _grid_interp(frac, cell, corners)

    def field_ned_t(self, lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike) -> FloatArray:
        """Field ``[north, east, down]`` [T], shape ``(3,)`` for scalars or ``(N, 3)`` (inputs broadcast).

        ``alt_m`` is height above the WGS84 ellipsoid, valid -1 km to 850 km.
        """
        if self.grid_deg > 0.0 and isinstance(lat_deg, np.ndarray) and lat_deg.shape == (1,) \
                and isinstance(lon_deg, np.ndarray) and lon_deg.shape == (1,) \
                and isinstance(alt_m, np.ndarray) and alt_m.shape == (1,):
            # fast path for one sample (the live node builds one truth row per physics step)
            la, lo, al = float(lat_deg[0]), float(lon_deg[0]), float(alt_m[0])
            if not (abs(la) <= 90.0 and math.isfinite(lo) and -1000.0 <= al <= 850e3):
                raise DynamicsError("MagneticField: lat_deg within [-90, 90], lon_deg finite, alt_m within "
                                    "[-1000, 850000] m")
            return (self._one_nt(la, (lo + 180.0) % 360.0 - 180.0, al) * 1e-9).reshape(1, 3)
        lat, lon, alt = np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float), np.asarray(alt_m, dtype=float)
        if not lat.shape == lon.shape == alt.shape:
            lat, lon, alt = np.broadcast_arrays(lat, lon, alt)
        _check_lat(lat)
        bad_alt = not bool(((alt >= -1000.0) & (alt <= 850e3)).all())  # NaN fails the comparisons
        if not bool(np.isfinite(lon).all()) or bad_alt:
            raise DynamicsError("MagneticField: lon_deg must be finite and alt_m within [-1000, 850000] m")
        shape = lat.shape
        lat, lon, alt = lat.ravel(), _wrap_lon_deg(np.ascontiguousarray(lon.ravel())), alt.ravel()
        if self.grid_deg == 0.0:
            flat = np.array([self._exact_nt(a, b, c) for a, b, c in zip(lat, lon, alt, strict=True)]).reshape(-1, 3)
        else:
            flat = self._cells_nt(lat, lon, alt)
        return flat.reshape(shape + (3,)) * 1e-9


# corner order of the trilinear weights: (di, dj, dk) = 000, 001, 010, ..., 111
_CORNERS = tuple((di, dj, dk) for di in (0, 1) for dj in (0, 1) for dk in (0, 1))


@njit(cache=True)
def _wrap_lon_deg(lon):  # noqa: ANN001, ANN202
    """``(lon + 180) % 360 - 180`` element by element (numba's float ``%`` is Python's, as numpy's)."""
    out = np.empty_like(lon)
    for r in range(lon.shape[0]):
        out[r] = (lon[r] + 180.0) % 360.0 - 180.0
    return out


@njit(cache=True)
def _grid_cells(lat, lon, alt, grid_deg, grid_alt_m):  # noqa: ANN001, ANN202
    """Per row the index of its grid cell in ``cells`` (the distinct cells' (i, j, k), in order of
    first visit) and its position inside the cell (``frac``, (N, 3), each in [0, 1))."""
    n = lat.shape[0]
    cell = np.empty(n, np.int64)
    frac = np.empty((n, 3))
    cells = np.empty((16, 3), np.int64)
    nc = 0
    last = -1
    for r in range(n):
        fi = lat[r] / grid_deg
        fj = lon[r] / grid_deg
        fk = alt[r] / grid_alt_m
        i = math.floor(fi)
        j = math.floor(fj)
        k = math.floor(fk)
        frac[r, 0] = fi - i
        frac[r, 1] = fj - j
        frac[r, 2] = fk - k
        if last >= 0 and cells[last, 0] == i and cells[last, 1] == j and cells[last, 2] == k:
            cell[r] = last
            continue
        found = -1
        for c in range(nc):
            if cells[c, 0] == i and cells[c, 1] == j and cells[c, 2] == k:
                found = c
                break
        if found < 0:
            if nc == cells.shape[0]:
                grown = np.empty((2 * nc, 3), np.int64)
                grown[:nc] = cells
                cells = grown
            cells[nc, 0] = i
            cells[nc, 1] = j
            cells[nc, 2] = k
            found = nc
            nc += 1
        cell[r] = found
        last = found
    return cell, cells[:nc].copy(), frac


@njit(cache=True)
def _grid_interp(frac, cell, corners):  # noqa: ANN001, ANN202
    """Trilinear field [nT] of every row from its cell's 8 corner nodes (``_CORNERS`` order)."""
    n = frac.shape[0]
    out = np.empty((n, 3))
    wi = np.empty(2)
    wj = np.empty(2)
    wk = np.empty(2)
    for r in range(n):
        a = frac[r, 0]
        b = frac[r, 1]
        c = frac[r, 2]
        wi[0] = 1.0 - a
        wi[1] = a
        wj[0] = 1.0 - b
        wj[1] = b
        wk[0] = 1.0 - c
        wk[1] = c
        cr = corners[cell[r]]
        x = 0.0
        y = 0.0
        z = 0.0
        m = 0
        for di in range(2):
            for dj in range(2):
                for dk in range(2):
                    w = wi[di] * wj[dj] * wk[dk]
                    x += w * cr[m, 0]
                    y += w * cr[m, 1]
                    z += w * cr[m, 2]
                    m += 1
        out[r, 0] = x
        out[r, 1] = y
        out[r, 2] = z
    return out


# ---------------------------------------------------------------------------------- temperature
_TEMP_KEYS = ("sea_level_temp_degc", "schedule")


class AmbientTemperature:
    """Outside air temperature: ISA shifted to ``sea_level_temp_degc`` plus a scheduled offset.

    ``profile`` (a mapping, all keys optional):
    - ``sea_level_temp_degc`` (float, default 15.0, within [-90, 60]): ISA + (value - 15) K at all heights.
    - ``schedule``: list of ``[t_s, offset_degc]`` pairs, ``t_s`` strictly increasing; the offset
      is interpolated linearly in sim time and held before the first and after the last point.
    Unknown keys raise ``DynamicsError``.
    """

    def __init__(self, profile: Mapping[str, Any] | None = None) -> None:
        profile = dict(profile or {})
        unknown = [k for k in profile if k not in _TEMP_KEYS]
        if unknown:
            raise DynamicsError(
                f"ambient temperature profile: unknown keys {unknown}; allowed {list(_TEMP_KEYS)}"
            )
        t0 = profile.get("sea_level_temp_degc", 15.0)
        try:
            t0 = float(t0)
        except (TypeError, ValueError):
            raise DynamicsError("sea_level_temp_degc: must be a number in degC within [-90, 60]") from None
        if not -90.0 <= t0 <= 60.0:
            raise DynamicsError(f"sea_level_temp_degc: {t0} outside [-90, 60] degC")
        self.sea_level_temp_degc = t0
        sched = profile.get("schedule") or []
        try:
            arr = np.asarray(sched, dtype=float).reshape(-1, 2) if len(sched) else np.zeros((0, 2))
        except (TypeError, ValueError):
            raise DynamicsError("schedule: must be a list of [t_s, offset_degc] pairs") from None
        if arr.shape[0] > 1 and np.any(np.diff(arr[:, 0]) <= 0):
            raise DynamicsError("schedule: t_s must be strictly increasing")
        if not np.all(np.isfinite(arr)):
            raise DynamicsError("schedule: values must be finite")
        self._sched_t_s = arr[:, 0].copy()
        self._sched_off = arr[:, 1].copy()

    def offset_degc(self, t_ns: ArrayLike) -> FloatArray | float:
        """Scheduled offset [degC] at sim time(s) ``t_ns`` (0 without a schedule)."""
        t_s = np.asarray(t_ns, dtype=float) * 1e-9
        if self._sched_t_s.size == 0:
            out = np.zeros_like(t_s)
        else:
            out = np.interp(t_s, self._sched_t_s, self._sched_off)
        return float(out) if np.ndim(out) == 0 else out

    def temp_degc(self, t_ns: ArrayLike, alt_m: ArrayLike) -> FloatArray | float:
        """Air temperature [degC] at sim time(s) ``t_ns`` and geopotential altitude(s) ``alt_m``."""
        _, temp_k, _ = isa(alt_m)
        out = (np.asarray(temp_k) - 273.15 + (self.sea_level_temp_degc - 15.0)
               + np.asarray(self.offset_degc(t_ns)))
        return float(out) if np.ndim(out) == 0 else out
