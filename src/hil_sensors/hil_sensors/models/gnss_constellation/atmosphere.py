"""Atmospheric delays on L1: troposphere (zenith delays + Niell mapping) and Klobuchar ionosphere.

Troposphere: the zenith hydrostatic delay of Saastamoinen in the form of Davis et al. (1985) from
surface pressure, latitude and height; the zenith wet delay of Saastamoinen from water-vapour
pressure and temperature (or given directly); each mapped to the slant by the Niell (1996)
functions: hydrostatic with the seasonal term and height correction, wet without. Niell's
coefficients are tabulated at latitudes 15..75 deg and interpolated linearly in |latitude|
(clamped outside), the seasonal phase being shifted half a year in the southern hemisphere.
Ionosphere: the single-frequency broadcast model of IS-GPS-200 (20.3.3.5.2.5), inputs and
outputs in the ICD's units internally (semicircles, seconds), returning metres of L1 delay.
All functions are vectorised (numpy broadcasting).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_sensors.models.gnss_constellation.timebase import C_MPS

__all__ = [
    "KLOBUCHAR_DEFAULT_ALPHA",
    "KLOBUCHAR_DEFAULT_BETA",
    "klobuchar_delay_m",
    "niell_dry",
    "niell_wet",
    "saturation_vapour_pressure_hpa",
    "zenith_hydrostatic_delay_m",
    "zenith_wet_delay_m",
]

_NIELL_LAT_DEG = np.array([15.0, 30.0, 45.0, 60.0, 75.0])
_NIELL_DRY_AVG = np.array([
    [1.2769934e-3, 1.2683230e-3, 1.2465397e-3, 1.2196049e-3, 1.2045996e-3],
    [2.9153695e-3, 2.9152299e-3, 2.9288445e-3, 2.9022565e-3, 2.9024912e-3],
    [62.610505e-3, 62.837393e-3, 63.721774e-3, 63.824265e-3, 64.258455e-3],
])
_NIELL_DRY_AMP = np.array([
    [0.0, 1.2709626e-5, 2.6523662e-5, 3.4000452e-5, 4.1202191e-5],
    [0.0, 2.1414979e-5, 3.0160779e-5, 7.2562722e-5, 11.723375e-5],
    [0.0, 9.0128400e-5, 4.3497037e-5, 84.795348e-5, 170.37206e-5],
])
_NIELL_HEIGHT = (2.53e-5, 5.49e-3, 1.14e-3)
_NIELL_WET = np.array([
    [5.8021897e-4, 5.6794847e-4, 5.8118019e-4, 5.9727542e-4, 6.1641693e-4],
    [1.4275268e-3, 1.5138625e-3, 1.4572752e-3, 1.5007428e-3, 1.7599082e-3],
    [4.3472961e-2, 4.6729510e-2, 4.3908931e-2, 4.4626982e-2, 5.4736038e-2],
])
_NIELL_DOY_PHASE = 28.0

# Example broadcast coefficients (the set several tools use as their default, from a 2004 navigation
# message); a campaign should give the day's values from the navigation message.
KLOBUCHAR_DEFAULT_ALPHA = (0.1118e-07, -0.7451e-08, -0.5961e-07, 0.1192e-06)
KLOBUCHAR_DEFAULT_BETA = (0.1167e06, -0.2294e06, -0.1311e06, 0.1049e07)


def _marini(sin_el: NDArray[np.float64], a: ArrayLike, b: ArrayLike, c: ArrayLike) -> NDArray[np.float64]:
    """Marini's continued fraction normalised to 1 at zenith (the form of all Niell functions)."""
    a, b, c = np.asarray(a), np.asarray(b), np.asarray(c)
    top = 1.0 + a / (1.0 + b / (1.0 + c))
    return np.asarray(top / (sin_el + a / (sin_el + b / (sin_el + c))))


def _interp_lat(table: NDArray[np.float64], abs_lat_deg: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    return [np.interp(abs_lat_deg, _NIELL_LAT_DEG, row) for row in table]


def niell_dry(el_rad: ArrayLike, lat_deg: ArrayLike, alt_m: ArrayLike, doy: ArrayLike) -> NDArray[np.float64]:
    """Niell hydrostatic mapping function at elevation ``el_rad`` (broadcast shapes).

    ``doy``: day of year (fractional allowed); ``alt_m``: height above the ellipsoid.
    """
    el = np.asarray(el_rad, float)
    lat = np.asarray(lat_deg, float)
    phase = np.asarray(doy, float) - _NIELL_DOY_PHASE + np.where(lat < 0.0, 365.25 / 2.0, 0.0)
    season = np.cos(2.0 * np.pi * phase / 365.25)
    alat = np.abs(lat)
    avg = _interp_lat(_NIELL_DRY_AVG, alat)
    amp = _interp_lat(_NIELL_DRY_AMP, alat)
    a, b, c = (avg[k] - amp[k] * season for k in range(3))
    sin_el = np.sin(el)
    m = _marini(sin_el, a, b, c)
    dm_dh = 1.0 / sin_el - _marini(sin_el, *_NIELL_HEIGHT)
    return np.asarray(m + dm_dh * np.asarray(alt_m, float) / 1000.0)


def niell_wet(el_rad: ArrayLike, lat_deg: ArrayLike) -> NDArray[np.float64]:
    """Niell wet mapping function at elevation ``el_rad`` and latitude (broadcast shapes)."""
    alat = np.abs(np.asarray(lat_deg, float))
    a, b, c = _interp_lat(_NIELL_WET, alat)
    return _marini(np.sin(np.asarray(el_rad, float)), a, b, c)


def zenith_hydrostatic_delay_m(pressure_pa: ArrayLike, lat_deg: ArrayLike, alt_m: ArrayLike) -> NDArray[np.float64]:
    """Saastamoinen/Davis zenith hydrostatic delay (m) from the surface pressure at the antenna."""
    p_hpa = np.asarray(pressure_pa, float) / 100.0
    f = 1.0 - 0.00266 * np.cos(2.0 * np.radians(np.asarray(lat_deg, float))) - 0.28e-6 * np.asarray(alt_m, float)
    return np.asarray(0.0022768 * p_hpa / f)


def saturation_vapour_pressure_hpa(temp_degc: ArrayLike) -> NDArray[np.float64]:
    """Magnus formula over water, hPa."""
    t = np.asarray(temp_degc, float)
    return np.asarray(6.1078 * np.exp(17.27 * t / (t + 237.3)))


def zenith_wet_delay_m(temp_degc: ArrayLike, relative_humidity: ArrayLike) -> NDArray[np.float64]:
    """Saastamoinen zenith wet delay (m): ``0.002277 (1255 / T + 0.05) e`` with e in hPa, T in K."""
    t_k = np.asarray(temp_degc, float) + 273.15
    e_hpa = np.asarray(relative_humidity, float) * saturation_vapour_pressure_hpa(temp_degc)
    return np.asarray(0.002277 * (1255.0 / t_k + 0.05) * e_hpa)


def klobuchar_delay_m(lat_deg: ArrayLike, lon_deg: ArrayLike, az_rad: ArrayLike, el_rad: ArrayLike,
                      t_gps_s: ArrayLike, alpha: ArrayLike = KLOBUCHAR_DEFAULT_ALPHA,
                      beta: ArrayLike = KLOBUCHAR_DEFAULT_BETA) -> NDArray[np.float64]:
    """IS-GPS-200 broadcast ionospheric delay on L1 (m), broadcast over the inputs.

    ``t_gps_s``: GPS time (only its time of day enters); ``alpha`` [s, s/sc, s/sc^2, s/sc^3],
    ``beta`` [s, s/sc, s/sc^2, s/sc^3] as in the navigation message.
    """
    al = np.asarray(alpha, float)
    be = np.asarray(beta, float)
    phi_u = np.asarray(lat_deg, float) / 180.0
    lam_u = np.asarray(lon_deg, float) / 180.0
    az = np.asarray(az_rad, float)
    e_sc = np.asarray(el_rad, float) / np.pi
    psi = 0.0137 / (e_sc + 0.11) - 0.022
    phi_i = np.clip(phi_u + psi * np.cos(az), -0.416, 0.416)
    lam_i = lam_u + psi * np.sin(az) / np.cos(phi_i * np.pi)
    phi_m = phi_i + 0.064 * np.cos((lam_i - 1.617) * np.pi)
    t_local = np.mod(4.32e4 * lam_i + np.asarray(t_gps_s, float), 86400.0)
    f = 1.0 + 16.0 * (0.53 - e_sc) ** 3
    amp = np.maximum(al[0] + phi_m * (al[1] + phi_m * (al[2] + phi_m * al[3])), 0.0)
    per = np.maximum(be[0] + phi_m * (be[1] + phi_m * (be[2] + phi_m * be[3])), 72000.0)
    x = 2.0 * np.pi * (t_local - 50400.0) / per
    x2 = x * x
    day = 5.0e-9 + amp * (1.0 - x2 / 2.0 + x2 * x2 / 24.0)
    t_iono = f * np.where(np.abs(x) < 1.57, day, 5.0e-9)
    return np.asarray(t_iono * C_MPS)
