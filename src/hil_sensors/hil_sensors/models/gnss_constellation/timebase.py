"""GPS time and the physical constants of the constellation model.

GPS time is kept as continuous seconds since the GPS epoch (1980-01-06 00:00:00 GPS), a float64:
at 1.2e9 s its resolution is 0.24 us (1 mm of satellite motion). Week/second-of-week pairs are
only used at the boundaries (almanac toa, Klobuchar local time). GPS time has no leap seconds, so a
calendar date "in GPS time" converts by plain day arithmetic; a date marked UTC (``Z`` or
``+00:00``) gets the leap seconds inserted since 1980 (18 s from 2017-01-01 on).
Constants are those of IS-GPS-200 (mu, Earth rotation rate, speed of light, relativistic F).
"""

from __future__ import annotations

import datetime as _dt
import re
from collections.abc import Callable

from hil_sensors.errors import SensorError

__all__ = [
    "C_MPS",
    "F_REL_S_PER_SQRTM",
    "GPS_EPOCH",
    "L1_HZ",
    "L1_WAVELENGTH_M",
    "MU_M3PS2",
    "OMEGA_E_RADPS",
    "SECONDS_PER_WEEK",
    "field_error",
    "gps_seconds",
    "gps_minus_utc_s",
    "gps_seconds_to_datetime",
    "gps_week_seconds",
]

MU_M3PS2 = 3.986005e14  # WGS 84 gravitational parameter as IS-GPS-200 uses it
OMEGA_E_RADPS = 7.2921151467e-5  # WGS 84 Earth rotation rate
C_MPS = 2.99792458e8
F_REL_S_PER_SQRTM = -4.442807633e-10  # relativistic clock term, -2 sqrt(mu) / c^2
L1_HZ = 1575.42e6
L1_WAVELENGTH_M = C_MPS / L1_HZ
SECONDS_PER_WEEK = 604800.0
GPS_EPOCH = _dt.datetime(1980, 1, 6)

_ISO = re.compile(
    r"^\s*(\d{4})-(\d{2})-(\d{2})(?:[T ](\d{2}):(\d{2})(?::(\d{2})(\.\d+)?)?)?\s*(GPS|Z|UTC|\+00:?00)?\s*$"
)
# UTC dates from which GPS - UTC grew by one second (IERS bulletin C), after the GPS epoch
_LEAP_DATES = tuple(_dt.datetime(y, m, 1) for y, m in (
    (1981, 7), (1982, 7), (1983, 7), (1985, 7), (1988, 1), (1990, 1), (1991, 1), (1992, 7), (1993, 7),
    (1994, 7), (1996, 1), (1997, 7), (1999, 1), (2006, 1), (2009, 1), (2012, 7), (2015, 7), (2017, 1)))


def gps_minus_utc_s(utc: _dt.datetime) -> int:
    """GPS - UTC [s] at a UTC instant (leap seconds announced up to 2024: none after 2017-01-01)."""
    return sum(1 for d in _LEAP_DATES if utc >= d)


def field_error(field: str) -> Callable[[str], Exception]:
    """The default ``fail`` of :func:`gps_seconds` and ``Almanac.check_age``: ``SensorError('<field>: <reason>')``."""
    return lambda reason: SensorError(f"{field}: {reason}", field=field)


def gps_seconds(epoch: str | _dt.datetime, field: str = "start_epoch",
                fail: Callable[[str], Exception] | None = None) -> float:
    """Seconds since the GPS epoch of a date, ``'2018-02-10T20:00:00'`` or a naive datetime.

    Without a zone (or followed by ``GPS``) the time is GPS time; ``Z``, ``UTC`` or ``+00:00`` mark
    UTC, converted with the leap seconds. A bad date raises ``fail(reason)``; by default a
    :class:`SensorError` ``'<field>: <reason>'`` (``field`` names the parameter).
    """
    bad = fail or field_error(field)
    utc = False
    if isinstance(epoch, _dt.datetime):
        if epoch.tzinfo is not None:
            if epoch.utcoffset() != _dt.timedelta(0):
                raise bad(f"only UTC-aware or naive (GPS time) datetimes, got {epoch!r}")
            utc = True
            epoch = epoch.replace(tzinfo=None)
        moment = epoch
    else:
        m = _ISO.match(str(epoch))
        if m is None:
            raise bad(f"{epoch!r} is not a date; use 'YYYY-MM-DDTHH:MM:SS[.fff]' (GPS time) or with a "
                      "trailing 'Z' (UTC)")
        y, mo, d, hh, mm, ss, frac, zone = m.groups()
        utc = zone is not None and zone != "GPS"
        try:
            moment = _dt.datetime(int(y), int(mo), int(d), int(hh or 0), int(mm or 0), int(ss or 0))
        except ValueError as exc:
            raise bad(f"{epoch!r}: {exc}") from None
        if frac:
            moment += _dt.timedelta(seconds=float(frac))
    if moment < GPS_EPOCH:
        raise bad(f"{epoch!r} is before the GPS epoch 1980-01-06")
    delta = moment - GPS_EPOCH
    if utc:
        delta += _dt.timedelta(seconds=gps_minus_utc_s(moment))
    return delta.days * 86400.0 + delta.seconds + delta.microseconds * 1e-6


def gps_seconds_to_datetime(t_gps_s: float) -> _dt.datetime:
    """The naive datetime (GPS time scale) of ``t_gps_s`` seconds since the GPS epoch."""
    return GPS_EPOCH + _dt.timedelta(seconds=float(t_gps_s))


def gps_week_seconds(t_gps_s: float) -> tuple[int, float]:
    """``(full GPS week, seconds of week)`` of a GPS time."""
    week = int(t_gps_s // SECONDS_PER_WEEK)
    return week, float(t_gps_s - week * SECONDS_PER_WEEK)
