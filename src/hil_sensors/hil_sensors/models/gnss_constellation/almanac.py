"""GPS almanacs: the YUMA and SEM text formats parsed into one array-of-satellites dataclass.

``Almanac`` holds one row per satellite (arrays of shape ``(S,)``) in SI units and radians (SEM's
semicircles and inclination offset are converted on parsing). The time of applicability ``toa_s``
is counted from the start of the full GPS week ``toa_week``; the reference epoch of the orbit
propagation is ``toa_week * 604800 + toa_s`` in GPS seconds. Which week that is cannot always be
read from the file: the 10-bit week label may name the week *after* the one the toa counts from
(the shipped February 2018 YUMA file says week 963 = 1987, its toa counts from week 1986;
config/gnss/README.md). So the loaders take the week explicitly (``toa_week``) or resolve the
10-bit label to the full week nearest a hint (``near_gps_s``, the campaign start), and
:meth:`Almanac.check_age` refuses a campaign epoch too far from the reference epoch.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hil_sensors.errors import SensorError
from hil_sensors.models.gnss_constellation.timebase import SECONDS_PER_WEEK, field_error

__all__ = ["Almanac", "format_sem", "load_almanac", "parse_sem", "parse_yuma", "resolve_week"]

_SEM_I_REF_SEMI = 0.30  # SEM inclination is an offset from 0.30 semicircles (54 deg)

# YUMA label prefix (lower case) -> field
_YUMA_KEYS: tuple[tuple[str, str], ...] = (
    ("id", "prn"),
    ("health", "health"),
    ("eccentricity", "e"),
    ("time of applicability", "toa_s"),
    ("orbital inclination", "i0_rad"),
    ("rate of right ascen", "omegadot_radps"),
    ("sqrt(a)", "sqrt_a_sqrtm"),
    ("right ascen at week", "omega0_rad"),
    ("argument of perigee", "argp_rad"),
    ("mean anom", "m0_rad"),
    ("af0", "af0_s"),
    ("af1", "af1_sps"),
    ("week", "week10"),
)


@dataclass(frozen=True, eq=False)
class Almanac:
    """S almanac records, arrays ``(S,)`` sorted by PRN.

    ``health`` is the 8-bit (YUMA) or 6-bit (SEM) health word, 0 = healthy; ``week10`` is the
    week label of the file (10-bit, as written); ``toa_week`` the full week ``toa_s`` counts from.
    """

    prn: NDArray[np.int64]
    health: NDArray[np.int64]
    e: NDArray[np.float64]
    toa_s: NDArray[np.float64]
    i0_rad: NDArray[np.float64]
    omegadot_radps: NDArray[np.float64]
    sqrt_a_sqrtm: NDArray[np.float64]
    omega0_rad: NDArray[np.float64]
    argp_rad: NDArray[np.float64]
    m0_rad: NDArray[np.float64]
    af0_s: NDArray[np.float64]
    af1_sps: NDArray[np.float64]
    week10: NDArray[np.int64]
    toa_week: NDArray[np.int64]

    def __post_init__(self) -> None:
        n = None
        for f in fields(self):
            dtype = np.int64 if f.name in ("prn", "health", "week10", "toa_week") else np.float64
            arr = np.atleast_1d(np.asarray(getattr(self, f.name), dtype=dtype)).copy()
            if arr.ndim != 1:
                raise SensorError(f"Almanac.{f.name}: shape {arr.shape}, expected (S,)")
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise SensorError(f"Almanac.{f.name}: {arr.shape[0]} entries, prn has {n}")
            arr.flags.writeable = False
            object.__setattr__(self, f.name, arr)
        if n == 0:
            raise SensorError("Almanac: no satellite records")
        if len(set(self.prn.tolist())) != n:
            raise SensorError(f"Almanac.prn: duplicate PRNs in {sorted(self.prn.tolist())}")
        if np.any((self.prn < 1) | (self.prn > 63)):
            raise SensorError(f"Almanac.prn: {self.prn.tolist()} outside 1..63")
        if np.any((self.e < 0.0) | (self.e >= 1.0)):
            raise SensorError("Almanac.e: eccentricity must be in [0, 1)")
        if np.any(self.sqrt_a_sqrtm <= 0.0):
            raise SensorError("Almanac.sqrt_a_sqrtm: must be > 0")
        if np.any((self.toa_s < 0.0) | (self.toa_s >= SECONDS_PER_WEEK)):
            raise SensorError("Almanac.toa_s: must be in [0, 604800) s")

    def __len__(self) -> int:
        return int(self.prn.shape[0])

    @property
    def healthy(self) -> NDArray[np.bool_]:
        """``(S,)`` True where the health word is 0."""
        return np.asarray(self.health == 0)

    @property
    def ref_gps_s(self) -> NDArray[np.float64]:
        """``(S,)`` reference epoch of each record, GPS seconds (``toa_week * 604800 + toa_s``)."""
        return np.asarray(self.toa_week * SECONDS_PER_WEEK + self.toa_s, dtype=np.float64)

    def with_toa_week(self, toa_week: int) -> Almanac:
        """The same records with ``toa_s`` counted from full GPS week ``toa_week``."""
        if int(toa_week) < 0:
            raise SensorError(f"toa_week: {toa_week} must be a full GPS week >= 0")
        return replace(self, toa_week=np.full(len(self), int(toa_week), dtype=np.int64))

    def select(self, prns: list[int] | NDArray[np.int64]) -> Almanac:
        """The records of the given PRNs (each must be present)."""
        want = [int(p) for p in prns]
        missing = sorted(set(want) - set(self.prn.tolist()))
        if missing:
            raise SensorError(f"prns: {missing} not in the almanac (has {self.prn.tolist()})")
        idx = np.array([int(np.flatnonzero(self.prn == p)[0]) for p in want], dtype=np.intp)
        return Almanac(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def check_age(self, t_gps_s: float, max_age_days: float, field: str = "start_epoch",
                  fail: Callable[[str], Exception] | None = None) -> float:
        """Age of the almanac at ``t_gps_s`` in days (signed); beyond ``max_age_days`` raises
        ``fail(reason)``, by default a :class:`SensorError` ``'<field>: <reason>'``."""
        age_d = float((t_gps_s - float(np.median(self.ref_gps_s))) / 86400.0)
        if abs(age_d) > max_age_days:
            raise (fail or field_error(field))(
                f"{age_d:+.2f} days from the almanac reference epoch; allowed within "
                f"+-{max_age_days:g} days (a wrong toa week shows up here as about 7 days)"
            )
        return age_d


def resolve_week(week10: int, near_gps_s: float) -> int:
    """The full GPS week whose value modulo 1024 is ``week10``, nearest the time ``near_gps_s``."""
    if not 0 <= int(week10) < 4096:
        raise SensorError(f"week: {week10} outside 0..4095")
    near_week = near_gps_s / SECONDS_PER_WEEK
    base = int(week10) % 1024
    k = round((near_week - base) / 1024.0)
    return base + 1024 * max(k, 0)


def _finish(records: list[dict[str, float]], toa_week: int | None, near_gps_s: float | None,
            source: str) -> Almanac:
    if not records:
        raise SensorError(f"{source}: no satellite records found")
    records = sorted(records, key=lambda r: r["prn"])
    cols = {name: np.array([r[name] for r in records]) for name in records[0]}
    week10 = int(cols["week10"][0])
    if toa_week is None:
        if near_gps_s is None:
            raise SensorError(
                f"{source}: give toa_week (full GPS week the toa counts from) or near_gps_s to resolve "
                f"the 10-bit week {week10}"
            )
        toa_week = resolve_week(week10, near_gps_s)
    cols["toa_week"] = np.full(len(records), int(toa_week))
    try:
        return Almanac(**cols)
    except SensorError as exc:
        raise SensorError(f"{source}: {exc}") from None


def parse_yuma(text: str, toa_week: int | None = None, near_gps_s: float | None = None,
               source: str = "yuma") -> Almanac:
    """Parse a YUMA almanac (blocks of ``Label: value`` lines, one block per satellite).

    ``toa_week`` (full week) or ``near_gps_s`` (to resolve the file's 10-bit week) sets the
    reference week; ``source`` names the file in errors.
    """
    records: list[dict[str, float]] = []
    current: dict[str, float] | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("*"):
            if current is not None:
                records.append(_check_yuma_record(current, source, lineno))
            current = {}
            continue
        if ":" not in line:
            raise SensorError(f"{source}:{lineno}: expected 'Label: value', got {line!r}")
        if current is None:
            raise SensorError(f"{source}:{lineno}: data before the first '****' record header")
        label, value = (s.strip() for s in line.split(":", 1))
        key = next((f for prefix, f in _YUMA_KEYS if label.lower().startswith(prefix)), None)
        if key is None:
            raise SensorError(f"{source}:{lineno}: unknown YUMA label {label!r}")
        try:
            current[key] = float(value)
        except ValueError:
            raise SensorError(f"{source}:{lineno}: {label}: {value!r} is not a number") from None
    if current is not None:
        records.append(_check_yuma_record(current, source, len(text.splitlines())))
    return _finish(records, toa_week, near_gps_s, source)


def _check_yuma_record(rec: dict[str, float], source: str, lineno: int) -> dict[str, float]:
    missing = [f for _, f in _YUMA_KEYS if f not in rec]
    if missing:
        raise SensorError(f"{source}: record ending near line {lineno} lacks {missing}")
    return rec


def parse_sem(text: str, toa_week: int | None = None, near_gps_s: float | None = None,
              source: str = "sem") -> Almanac:
    """Parse a SEM almanac (header: count + name, week + toa; then 14 numbers per satellite).

    Record: PRN, SVN, URA, e, inclination offset [semicircles], rate of right ascension
    [semicircles/s], sqrt(A) [m^0.5], right ascension at week [semicircles], argument of perigee
    [semicircles], mean anomaly [semicircles], af0 [s], af1 [s/s], health, configuration.
    """
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if len(lines) < 2:
        raise SensorError(f"{source}: a SEM file starts with 'count name' and 'week toa' lines")
    try:
        count = int(lines[0].split()[0])
        week10_s, toa_s = lines[1].split()[:2]
        week10, toa = int(week10_s), float(toa_s)
    except (ValueError, IndexError):
        raise SensorError(f"{source}: bad SEM header {lines[:2]!r}; expected 'count name' / 'week toa'") from None
    tokens: list[str] = " ".join(lines[2:]).split()
    if len(tokens) != 14 * count:
        raise SensorError(f"{source}: header says {count} records, found {len(tokens)} numbers (need 14 each)")
    try:
        values = np.array([float(t) for t in tokens]).reshape(count, 14)
    except ValueError as exc:
        raise SensorError(f"{source}: non-numeric SEM field: {exc}") from None
    pi = math.pi
    records = [
        {
            "prn": v[0], "health": v[12], "e": v[3], "toa_s": toa,
            "i0_rad": (_SEM_I_REF_SEMI + v[4]) * pi, "omegadot_radps": v[5] * pi,
            "sqrt_a_sqrtm": v[6], "omega0_rad": v[7] * pi, "argp_rad": v[8] * pi, "m0_rad": v[9] * pi,
            "af0_s": v[10], "af1_sps": v[11], "week10": week10,
        }
        for v in values
    ]
    return _finish(records, toa_week, near_gps_s, source)


def format_sem(alm: Almanac, name: str = "HILFAULTLAB.ALM") -> str:
    """The almanac as SEM text (SVN and URA written as 0, configuration as 0)."""
    pi = math.pi
    out = [f"{len(alm)} {name}", f"{int(alm.week10[0])} {int(round(float(alm.toa_s[0])))}", ""]
    for k in range(len(alm)):
        out += [
            f"{int(alm.prn[k])}", "0", "0",
            f"{alm.e[k]: .14E} {alm.i0_rad[k] / pi - _SEM_I_REF_SEMI: .14E} {alm.omegadot_radps[k] / pi: .14E}",
            f"{alm.sqrt_a_sqrtm[k]: .14E} {alm.omega0_rad[k] / pi: .14E} {alm.argp_rad[k] / pi: .14E}",
            f"{alm.m0_rad[k] / pi: .14E} {alm.af0_s[k]: .14E} {alm.af1_sps[k]: .14E}",
            f"{int(alm.health[k])}", "0", "",
        ]
    return "\n".join(out)


_FORMATS = ("yuma", "sem")


def load_almanac(path: str | Path, fmt: str | None = None, toa_week: int | None = None,
                 near_gps_s: float | None = None) -> Almanac:
    """Read a YUMA or SEM file (``fmt`` from the suffix ``.yuma``/``.alm``/``.txt`` when None)."""
    p = Path(path)
    if fmt is None:
        suffix = p.suffix.lower()
        fmt = "sem" if suffix in (".al3", ".sem") else "yuma" if suffix in (".yuma", ".alm", ".txt") else None
        if fmt is None:
            raise SensorError(f"almanac format: cannot tell from {p.name!r}; give format: one of {_FORMATS}")
    if fmt not in _FORMATS:
        raise SensorError(f"almanac format: {fmt!r}; allowed {_FORMATS}")
    try:
        text = p.read_text(encoding="ascii", errors="replace")
    except OSError as exc:
        raise SensorError(f"almanac file: {p}: {exc.strerror}") from None
    parser = parse_yuma if fmt == "yuma" else parse_sem
    return parser(text, toa_week=toa_week, near_gps_s=near_gps_s, source=str(p))

