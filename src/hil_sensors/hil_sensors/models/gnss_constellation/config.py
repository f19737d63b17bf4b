"""The constellation receiver's parameters: one pure loader into frozen dataclasses.

The ``constellation:`` block of a GNSS chip file (or a file of its own, ``config/gnss/*.yaml``) is
parsed by :func:`parse_constellation_config`. Numbers are plain (the unit is in the key name:
``mask_deg``, ``tau_s``) or ``{value: ..., unit: ..., source: ...}`` with the key's unit spelled
exactly. Absent keys take the defaults below (a u-blox M8-class receiver, ADAHRS Table 7 for the
clock and Doppler accuracy); unknown keys, wrong types and out-of-range values raise
:class:`SensorError` naming ``file:line`` (``hil_common.config`` marks: of the chip file or of the
file of its own), the field (``constellation.errors.multipath.tau_s``) and the allowed values.
Each error source has ``enabled`` so a campaign can switch it off; ``errors: none`` switches them
all off.

The almanac's reference epoch (GPS time) is taken from ``almanac.reference_epoch`` when given and
must then equal ``toa_week * 604800 + toa`` for a whole week; otherwise ``almanac.toa_week`` (full
week) is used; otherwise the file's 10-bit week is resolved to the week nearest the start epoch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from hil_common.config import Ctx, Doc, FieldPath, Fields
from hil_sensors.errors import SensorError
from hil_sensors.models.config import field_path
from hil_sensors.models.gnss_constellation.almanac import Almanac, load_almanac
from hil_sensors.models.gnss_constellation.atmosphere import KLOBUCHAR_DEFAULT_ALPHA, KLOBUCHAR_DEFAULT_BETA
from hil_sensors.models.gnss_constellation.geometry import ElevationMask
from hil_sensors.models.gnss_constellation.solvers import FILTERS, FilterParams
from hil_sensors.models.gnss_constellation.timebase import C_MPS, SECONDS_PER_WEEK, gps_seconds

__all__ = [
    "DEFAULT_ALMANAC",
    "ClockConfig",
    "CodeNoiseConfig",
    "ConstellationConfig",
    "DopplerConfig",
    "GaussMarkovConfig",
    "IonoConfig",
    "MultipathConfig",
    "OrbitConfig",
    "TropoConfig",
    "WeightingConfig",
    "config_search_dirs",
    "load_constellation_config",
    "parse_constellation_config",
]

_WORKSPACE = Path(__file__).resolve().parents[5]
DEFAULT_ALMANAC = "gps_almanac_2018-02.yuma"


def config_search_dirs(base_dir: str | Path | None = None) -> list[Path]:
    """Where a relative almanac path is looked up: ``base_dir``, then ``<workspace>/config/gnss``."""
    dirs = [Path(base_dir)] if base_dir is not None else []
    dirs.append(_WORKSPACE / "config" / "gnss")
    return dirs


@dataclass(frozen=True)
class ClockConfig:
    enabled: bool = True
    h0: float = 2e-19  # white frequency noise (TCXO, Brown & Hwang Table 9.2)
    h_2: float = 2e-20  # random-walk frequency noise
    bias0_sigma_s: float = 500e-9  # ADAHRS Table 7 "clock accuracy 500 ns RMS"
    drift0_sigma_sps: float = 1e-8


@dataclass(frozen=True)
class GaussMarkovConfig:
    enabled: bool = True
    sigma_m: float = 1.0
    tau_s: float = 3600.0


@dataclass(frozen=True)
class OrbitConfig:
    enabled: bool = True
    sigma_rac_m: tuple[float, float, float] = (0.6, 1.5, 0.8)  # radial, along-track, cross-track
    tau_s: float = 1800.0


@dataclass(frozen=True)
class TropoConfig:
    enabled: bool = True
    relative_humidity: float = 0.6  # of the real air (truth)
    model_relative_humidity: float = 0.5  # the receiver's correction model


@dataclass(frozen=True)
class IonoConfig:
    enabled: bool = True
    alpha: tuple[float, float, float, float] = KLOBUCHAR_DEFAULT_ALPHA
    beta: tuple[float, float, float, float] = KLOBUCHAR_DEFAULT_BETA
    truth_scale: float = 1.5  # real delay / broadcast model: the correction removes 1 / 1.5 of it


@dataclass(frozen=True)
class MultipathConfig:
    enabled: bool = True
    zenith_m: float = 0.2
    low_m: float = 2.5
    scale_deg: float = 12.0
    tau_s: float = 15.0


@dataclass(frozen=True)
class CodeNoiseConfig:
    enabled: bool = True
    dll_bandwidth_hz: float = 1.0
    correlator_spacing_chips: float = 0.5
    integration_s: float = 0.02
    cn0_zenith_dbhz: float = 47.0
    cn0_horizon_dbhz: float = 35.0


@dataclass(frozen=True)
class DopplerConfig:
    enabled: bool = True
    sigma_hz: float = 0.3  # ADAHRS Table 7 "frequency accuracy 0.3 Hz", at ref_cn0_dbhz
    ref_cn0_dbhz: float = 45.0


@dataclass(frozen=True)
class WeightingConfig:
    """The receiver's own error model: ``sigma^2 = zenith^2 + (elevation / sin el)^2``."""

    sigma_zenith_m: float = 0.8
    sigma_elevation_m: float = 0.6
    sigma_rr_mps: float = 0.1


@dataclass(frozen=True)
class ConstellationConfig:
    """Everything the constellation receiver needs; build with :func:`parse_constellation_config`."""

    almanac: Almanac
    almanac_path: str
    start_epoch_gps_s: float
    max_almanac_age_days: float = 5.0
    filter: str = "ekf"
    mask: ElevationMask = field(default_factory=lambda: ElevationMask.constant(5.0))
    use_unhealthy: bool = False
    time_to_first_fix_s: float = 4.0
    reacquisition_s: float = 1.0
    correct_troposphere: bool = True
    correct_ionosphere: bool = True
    receiver_clock: ClockConfig = ClockConfig()
    satellite_clock: GaussMarkovConfig = GaussMarkovConfig(sigma_m=1.0, tau_s=3600.0)
    orbit: OrbitConfig = OrbitConfig()
    troposphere: TropoConfig = TropoConfig()
    ionosphere: IonoConfig = IonoConfig()
    multipath: MultipathConfig = MultipathConfig()
    code_noise: CodeNoiseConfig = CodeNoiseConfig()
    doppler: DopplerConfig = DopplerConfig()
    weighting: WeightingConfig = WeightingConfig()
    filter_params: FilterParams = FilterParams()

    def with_start_epoch(self, epoch: str | float) -> ConstellationConfig:
        """A copy starting at ``epoch`` (GPS-time string or GPS seconds); checks the almanac age."""
        t = float(epoch) if isinstance(epoch, int | float) else gps_seconds(epoch)
        self.almanac.check_age(t, self.max_almanac_age_days)
        return _replace(self, start_epoch_gps_s=t)

    def with_filter(self, name: str) -> ConstellationConfig:
        if name not in FILTERS:
            raise SensorError(f"filter: {name!r}; allowed {FILTERS}")
        return _replace(self, filter=name)

    def without_errors(self) -> ConstellationConfig:
        """Every error source off (the clean twin's configuration)."""
        return _replace(
            self,
            receiver_clock=_replace(self.receiver_clock, enabled=False),
            satellite_clock=_replace(self.satellite_clock, enabled=False),
            orbit=_replace(self.orbit, enabled=False),
            troposphere=_replace(self.troposphere, enabled=False),
            ionosphere=_replace(self.ionosphere, enabled=False),
            multipath=_replace(self.multipath, enabled=False),
            code_noise=_replace(self.code_noise, enabled=False),
            doppler=_replace(self.doppler, enabled=False),
        )


def _replace(obj: Any, **changes: Any) -> Any:
    return dataclasses.replace(obj, **changes)


def _path(key: str) -> FieldPath:
    """``('constellation', 'errors', 'orbit', 'sigma_rac_m', 0)`` of ``'errors.orbit.sigma_rac_m[0]'``
    (a key of the block: its path in a chip file)."""
    return ("constellation", *field_path(key))


class _Reader:
    """Typed access to the block; errors through ``hil_common.config.Ctx`` name ``file:line`` and the
    key path (``field 'constellation.errors.orbit.tau_s'``)."""

    def __init__(self, ctx: Ctx) -> None:
        self.ctx = ctx
        self.source = ctx.source

    def fail(self, key: str, msg: str) -> SensorError:
        return cast(SensorError, self.ctx.fail(_path(key), msg))

    def failer(self, key: str) -> Callable[[str], SensorError]:
        """``fail`` at ``key``, for a check that builds its own error (``gps_seconds``, ``check_age``)."""
        return lambda msg: self.fail(key, msg)

    def mapping(self, data: Any, key: str, allowed: tuple[str, ...]) -> Mapping[str, Any]:
        return Fields.at(self.ctx, data, _path(key), allowed).d

    def number(self, d: Mapping[str, Any], key: str, path: str, default: float, lo: float = -math.inf,
               hi: float = math.inf, lo_open: bool = False) -> float:
        """A plain number or ``{value, unit, source}`` with the key's unit; null means the default."""
        raw = d.get(key)
        if raw is None:
            raw = default
        if isinstance(raw, Mapping):
            extra = [k for k in raw if k not in ("value", "unit", "source")]
            if extra:
                raise self.fail(f"{path}.{extra[0]}", f"unknown key {extra[0]!r}; allowed: value, unit, source")
            if raw.get("value") is None:
                raise self.fail(path, "a mapping must hold 'value' (and optionally 'unit', 'source')")
            unit = raw.get("unit")
            want = _unit_of(key)
            if unit is not None and want is not None and str(unit) != want:
                raise self.fail(f"{path}.unit", f"unit {unit!r}; this key takes {want!r}")
            raw = raw["value"]
            path = f"{path}.value"
        *parent, last = _path(path)
        return Fields(self.ctx, {}, tuple(parent)).number(last, raw, lo=lo, hi=hi, lo_open=lo_open)

    def vector(self, d: Mapping[str, Any], key: str, path: str, default: tuple[float, ...],
               lo: float = -math.inf) -> tuple[float, ...]:
        raw = d.get(key)
        if raw is None:
            raw = default
        if not isinstance(raw, list | tuple) or len(raw) != len(default):
            raise self.fail(path, f"must be a list of {len(default)} numbers, got {raw!r}")
        return tuple(self.number({key: v}, key, f"{path}[{i}]", 0.0, lo=lo) for i, v in enumerate(raw))

    def flag(self, d: Mapping[str, Any], key: str, path: str, default: bool) -> bool:
        return Fields(self.ctx, d, _path(path)[:-1]).bool(key, default)

    def text(self, d: Mapping[str, Any], key: str, path: str, default: str, allowed: tuple[str, ...] | None = None
             ) -> str:
        return Fields(self.ctx, d, _path(path)[:-1]).str(key, default, allowed)


def _unit_of(key: str) -> str | None:
    for suffix, unit in (("_deg", "deg"), ("_s", "s"), ("_m", "m"), ("_hz", "Hz"), ("_dbhz", "dB-Hz"),
                         ("_mps", "m/s"), ("_sps", "s/s"), ("_m2ps3", "m^2/s^3"), ("_chips", "chips")):
        if key.endswith(suffix):
            return unit
    return None


_TOP = ("almanac", "start_epoch", "filter", "mask_deg", "use_unhealthy", "time_to_first_fix_s",
        "reacquisition_s", "corrections", "errors", "weighting", "filter_tuning")
_ERRORS = ("receiver_clock", "satellite_clock", "orbit", "troposphere", "ionosphere", "multipath",
           "code_noise", "doppler")


def parse_constellation_config(data: Any, source: str = "<memory>", base_dir: str | Path | None = None,
                               start_epoch: str | float | None = None,
                               marks: Mapping[FieldPath, tuple[str, int]] | None = None
                               ) -> ConstellationConfig:
    """Parse the ``constellation`` mapping (None or ``{}`` gives every default).

    ``base_dir``: where a relative almanac path is looked up first; ``start_epoch`` overrides the
    file's (the campaign parameter); ``marks``: (file, line) of the block's values by their path in
    a chip file, ``('constellation', ...)`` (``GnssConfig.constellation_marks``), so errors name the line.
    """
    r = _Reader(Ctx(marks or {}, source, SensorError))
    top = r.mapping(data or {}, "", _TOP)
    # --- epoch and almanac
    epoch_raw = start_epoch if start_epoch is not None else top.get("start_epoch", "2018-02-10T20:00:00")
    if isinstance(epoch_raw, bool) or not isinstance(epoch_raw, str | int | float):
        raise r.fail("start_epoch", f"expected a GPS-time string 'YYYY-MM-DDTHH:MM:SS', got {epoch_raw!r}")
    t0 = float(epoch_raw) if isinstance(epoch_raw, int | float) else gps_seconds(
        epoch_raw, fail=r.failer("start_epoch"))
    alm_d = r.mapping(top.get("almanac"), "almanac",
                      ("file", "format", "reference_epoch", "toa_week", "max_age_days", "source"))
    alm_file = r.text(alm_d, "file", "almanac.file", DEFAULT_ALMANAC)
    fmt = alm_d.get("format")
    if fmt is not None and fmt not in ("yuma", "sem"):
        raise r.fail("almanac.format", f"{fmt!r}; allowed: yuma, sem")
    path = Path(alm_file)
    if not path.is_absolute():
        found = next((d / path for d in config_search_dirs(base_dir) if (d / path).is_file()), None)
        if found is None:
            raise r.fail("almanac.file", f"{alm_file!r} not found in {[str(d) for d in config_search_dirs(base_dir)]}")
        path = found
    toa_week: int | None = None
    if "toa_week" in alm_d:
        tw = r.number(alm_d, "toa_week", "almanac.toa_week", 0.0, lo=0.0, hi=10000.0)
        if tw != int(tw):
            raise r.fail("almanac.toa_week", "must be a whole full GPS week number")
        toa_week = int(tw)
    alm = load_almanac(path, fmt=fmt, toa_week=toa_week, near_gps_s=t0)
    if "reference_epoch" in alm_d:
        ref = gps_seconds(str(alm_d["reference_epoch"]), fail=r.failer("almanac.reference_epoch"))
        week_f = (ref - float(alm.toa_s[0])) / SECONDS_PER_WEEK
        if abs(week_f - round(week_f)) > 1e-9:
            raise r.fail("almanac.reference_epoch",
                         f"minus the toa {alm.toa_s[0]:.0f} s is not the start of a GPS week")
        week = int(round(week_f))
        if toa_week is not None and week != toa_week:
            raise r.fail("almanac.reference_epoch", f"implies toa week {week}, but toa_week says {toa_week}")
        alm = alm.with_toa_week(week)
    max_age = r.number(alm_d, "max_age_days", "almanac.max_age_days", 5.0, lo=0.0, lo_open=True)
    alm.check_age(t0, max_age, fail=r.failer("start_epoch"))
    # --- receiver
    filt = r.text(top, "filter", "filter", "ekf", FILTERS)
    try:
        mask = ElevationMask.from_config(top.get("mask_deg", 5.0))
    except SensorError as exc:
        raise r.fail("mask_deg", str(exc)) from None
    corr = r.mapping(top.get("corrections"), "corrections", ("troposphere", "ionosphere"))
    # --- errors
    raw_err = top.get("errors")
    all_off = raw_err == "none"
    err = r.mapping(None if all_off else raw_err, "errors", _ERRORS)

    def block(name: str, keys: tuple[str, ...]) -> Mapping[str, Any]:
        return r.mapping(err.get(name), f"errors.{name}", ("enabled", "source") + keys)

    def on(d: Mapping[str, Any], name: str) -> bool:
        return False if all_off else r.flag(d, "enabled", f"errors.{name}.enabled", True)

    d = block("receiver_clock", ("h0", "h_2", "bias0_sigma_s", "drift0_sigma_sps"))
    dc = ClockConfig()
    clock = ClockConfig(on(d, "receiver_clock"),
                        r.number(d, "h0", "errors.receiver_clock.h0", dc.h0, lo=0.0),
                        r.number(d, "h_2", "errors.receiver_clock.h_2", dc.h_2, lo=0.0),
                        r.number(d, "bias0_sigma_s", "errors.receiver_clock.bias0_sigma_s", dc.bias0_sigma_s,
                                 lo=0.0, hi=1e-3),
                        r.number(d, "drift0_sigma_sps", "errors.receiver_clock.drift0_sigma_sps",
                                 dc.drift0_sigma_sps, lo=0.0, hi=1e-5))
    d = block("satellite_clock", ("sigma_m", "tau_s"))
    sat_clock = GaussMarkovConfig(on(d, "satellite_clock"),
                                  r.number(d, "sigma_m", "errors.satellite_clock.sigma_m", 1.0, lo=0.0),
                                  r.number(d, "tau_s", "errors.satellite_clock.tau_s", 3600.0, lo=0.0, lo_open=True))
    d = block("orbit", ("sigma_rac_m", "tau_s"))
    do = OrbitConfig()
    orbit = OrbitConfig(on(d, "orbit"),
                        tuple(r.vector(d, "sigma_rac_m", "errors.orbit.sigma_rac_m", do.sigma_rac_m, lo=0.0)),  # type: ignore[arg-type]
                        r.number(d, "tau_s", "errors.orbit.tau_s", do.tau_s, lo=0.0, lo_open=True))
    d = block("troposphere", ("relative_humidity", "model_relative_humidity"))
    dt_ = TropoConfig()
    tropo = TropoConfig(on(d, "troposphere"),
                        r.number(d, "relative_humidity", "errors.troposphere.relative_humidity",
                                 dt_.relative_humidity, lo=0.0, hi=1.0),
                        r.number(d, "model_relative_humidity", "errors.troposphere.model_relative_humidity",
                                 dt_.model_relative_humidity, lo=0.0, hi=1.0))
    d = block("ionosphere", ("alpha", "beta", "truth_scale"))
    di = IonoConfig()
    iono = IonoConfig(on(d, "ionosphere"),
                      tuple(r.vector(d, "alpha", "errors.ionosphere.alpha", di.alpha)),  # type: ignore[arg-type]
                      tuple(r.vector(d, "beta", "errors.ionosphere.beta", di.beta)),  # type: ignore[arg-type]
                      r.number(d, "truth_scale", "errors.ionosphere.truth_scale", di.truth_scale, lo=0.0, hi=10.0))
    d = block("multipath", ("zenith_m", "low_m", "scale_deg", "tau_s"))
    dm = MultipathConfig()
    mp = MultipathConfig(on(d, "multipath"),
                         r.number(d, "zenith_m", "errors.multipath.zenith_m", dm.zenith_m, lo=0.0),
                         r.number(d, "low_m", "errors.multipath.low_m", dm.low_m, lo=0.0),
                         r.number(d, "scale_deg", "errors.multipath.scale_deg", dm.scale_deg, lo=0.0, lo_open=True),
                         r.number(d, "tau_s", "errors.multipath.tau_s", dm.tau_s, lo=0.0, lo_open=True))
    d = block("code_noise", ("dll_bandwidth_hz", "correlator_spacing_chips", "integration_s", "cn0_zenith_dbhz",
                             "cn0_horizon_dbhz"))
    dn = CodeNoiseConfig()
    code = CodeNoiseConfig(
        on(d, "code_noise"),
        r.number(d, "dll_bandwidth_hz", "errors.code_noise.dll_bandwidth_hz", dn.dll_bandwidth_hz, lo=0.0,
                 hi=50.0, lo_open=True),
        r.number(d, "correlator_spacing_chips", "errors.code_noise.correlator_spacing_chips",
                 dn.correlator_spacing_chips, lo=0.0, hi=1.0, lo_open=True),
        r.number(d, "integration_s", "errors.code_noise.integration_s", dn.integration_s, lo=0.0, hi=0.02,
                 lo_open=True),
        r.number(d, "cn0_zenith_dbhz", "errors.code_noise.cn0_zenith_dbhz", dn.cn0_zenith_dbhz, lo=20.0, hi=60.0),
        r.number(d, "cn0_horizon_dbhz", "errors.code_noise.cn0_horizon_dbhz", dn.cn0_horizon_dbhz, lo=20.0,
                 hi=60.0),
    )
    d = block("doppler", ("sigma_hz", "ref_cn0_dbhz"))
    dd = DopplerConfig()
    dop = DopplerConfig(on(d, "doppler"),
                        r.number(d, "sigma_hz", "errors.doppler.sigma_hz", dd.sigma_hz, lo=0.0),
                        r.number(d, "ref_cn0_dbhz", "errors.doppler.ref_cn0_dbhz", dd.ref_cn0_dbhz, lo=20.0, hi=60.0))
    w = r.mapping(top.get("weighting"), "weighting", ("sigma_zenith_m", "sigma_elevation_m", "sigma_rr_mps"))
    dw = WeightingConfig()
    weighting = WeightingConfig(
        r.number(w, "sigma_zenith_m", "weighting.sigma_zenith_m", dw.sigma_zenith_m, lo=0.0, lo_open=True),
        r.number(w, "sigma_elevation_m", "weighting.sigma_elevation_m", dw.sigma_elevation_m, lo=0.0),
        r.number(w, "sigma_rr_mps", "weighting.sigma_rr_mps", dw.sigma_rr_mps, lo=0.0, lo_open=True),
    )
    ft = r.mapping(top.get("filter_tuning"), "filter_tuning",
                   ("accel_psd_m2ps3", "init_drift_sigma_mps", "altitude_hold_sigma_m", "max_dead_reckoning_s"))
    fp = FilterParams()
    params = FilterParams(
        accel_psd_m2ps3=r.number(ft, "accel_psd_m2ps3", "filter_tuning.accel_psd_m2ps3", fp.accel_psd_m2ps3,
                                 lo=0.0, lo_open=True),
        clock_q_bias_m2ps=clock.h0 / 2.0 * C_MPS**2 if clock.h0 > 0 else fp.clock_q_bias_m2ps,
        clock_q_drift_m2ps3=2.0 * math.pi**2 * clock.h_2 * C_MPS**2 if clock.h_2 > 0 else fp.clock_q_drift_m2ps3,
        init_drift_sigma_mps=r.number(ft, "init_drift_sigma_mps", "filter_tuning.init_drift_sigma_mps",
                                      fp.init_drift_sigma_mps, lo=0.0, lo_open=True),
        altitude_hold_sigma_m=r.number(ft, "altitude_hold_sigma_m", "filter_tuning.altitude_hold_sigma_m",
                                       fp.altitude_hold_sigma_m, lo=0.0, lo_open=True),
        max_dead_reckoning_s=r.number(ft, "max_dead_reckoning_s", "filter_tuning.max_dead_reckoning_s",
                                      fp.max_dead_reckoning_s, lo=0.0),
    )
    return ConstellationConfig(
        almanac=alm, almanac_path=str(path), start_epoch_gps_s=t0, max_almanac_age_days=max_age,
        filter=filt, mask=mask,
        use_unhealthy=r.flag(top, "use_unhealthy", "use_unhealthy", False),
        time_to_first_fix_s=r.number(top, "time_to_first_fix_s", "time_to_first_fix_s", 4.0, lo=0.0),
        reacquisition_s=r.number(top, "reacquisition_s", "reacquisition_s", 1.0, lo=0.0),
        correct_troposphere=r.flag(corr, "troposphere", "corrections.troposphere", True),
        correct_ionosphere=r.flag(corr, "ionosphere", "corrections.ionosphere", True),
        receiver_clock=clock, satellite_clock=sat_clock, orbit=orbit, troposphere=tropo, ionosphere=iono,
        multipath=mp, code_noise=code, doppler=dop, weighting=weighting, filter_params=params,
    )


def load_constellation_config(path: str | Path, start_epoch: str | float | None = None) -> ConstellationConfig:
    """Read a YAML file holding a ``constellation:`` block (or the block's keys at the top level)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SensorError(f"{p}: {getattr(exc, 'strerror', None) or exc}") from None
    doc = Doc(text, str(p), SensorError)
    data, marks = doc.data, doc.marks
    if isinstance(data, Mapping) and "constellation" in data:
        data = data["constellation"]
    else:  # the block's keys at the top level: its values sit where a chip file has constellation.*
        marks = {("constellation", *k): v for k, v in marks.items()}
    return parse_constellation_config(data, source=str(p), base_dir=p.parent, start_epoch=start_epoch,
                                      marks=marks)
