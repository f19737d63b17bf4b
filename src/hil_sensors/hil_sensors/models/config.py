"""Chip files (``config/sensors/<chip>.yaml``): one pure loader into frozen dataclasses.

A chip file names its ``chip`` and ``kind`` (imu | mag | baro | gnss) and gives every number as
``{value: ..., unit: ..., source: ...}``: the unit is checked against the key's dimension (a
datasheet unit such as ``deg/s/sqrt(Hz)``, ``mg/K`` or ``gauss`` is converted to SI here, once),
the source (datasheet section, driver file, paper equation) is kept in ``sources``. Strings
(``dynamics.model``, ``fidelity``) are plain. The text is read with ``hil_common.config`` (YAML
1.2 scalars, size budgets); unknown keys, wrong units, wrong shapes and values out of range raise
:class:`SensorError` naming ``file:line``, the field (``gyro.noise_density.unit``) and the allowed
values. Keys that are absent take the neutral default (no error of that kind), so a minimal file is
an ideal sensor. A GNSS chip keeps the lines of its ``constellation:`` block for that reader.

The measurement chain of each quantity (``accel``, ``gyro``, ``mag``, ``pressure``) has the same
keys (:data:`CHAIN_KEYS`), in the order of the ADAHRS paper's Fig. 4. A user adds a chip by adding a
file; :func:`find_chip_file` looks it up by name.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from hil_common.config import Ctx, Doc, FieldPath, Fields, allowed
from hil_sensors.errors import SensorError

__all__ = [
    "CHAIN_KEYS",
    "KINDS",
    "ArConfig",
    "BaroConfig",
    "ChainConfig",
    "DynamicsConfig",
    "GnssConfig",
    "ImuConfig",
    "MagConfig",
    "QuantityConfig",
    "SensorConfig",
    "TemperatureConfig",
    "chip_search_path",
    "field_path",
    "find_chip_file",
    "ideal_config",
    "load_chip",
    "load_sensor_config",
    "parse_sensor_config",
]

KINDS = ("imu", "mag", "baro", "gnss")
DYNAMICS_MODELS = ("static", "second_order", "hysteretic")
GNSS_FIDELITIES = ("simple", "constellation")

# Base unit -> accepted spellings and their factor to the base unit.
_FAMILIES: dict[str, dict[str, float]] = {
    "m/s^2": {"m/s^2": 1.0, "g": 9.80665, "mg": 9.80665e-3, "ug": 9.80665e-6},
    "rad/s": {"rad/s": 1.0, "mrad/s": 1e-3, "deg/s": math.pi / 180.0, "dps": math.pi / 180.0},
    "T": {"T": 1.0, "mT": 1e-3, "uT": 1e-6, "nT": 1e-9, "gauss": 1e-4, "G": 1e-4, "mgauss": 1e-7, "mG": 1e-7},
    "Pa": {"Pa": 1.0, "hPa": 100.0, "mbar": 100.0, "kPa": 1000.0},
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "m/s": {"m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3},
    "s": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0},
    "Hz": {"Hz": 1.0, "kHz": 1000.0},
    "rad": {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180.0},
    "deg": {"deg": 1.0},
    "1": {"1": 1.0, "%": 0.01, "ppm": 1e-6},
    "degC": {"degC": 1.0},
    "K": {"K": 1.0},
    "dB": {"dB": 1.0},
}
_SU = {"accel": "m/s^2", "gyro": "rad/s", "mag": "T", "pressure": "Pa"}
_AXES = {"accel": 3, "gyro": 3, "mag": 3, "pressure": 1}


def _units(template: str, su: str | None = None) -> dict[str, float]:
    """Accepted unit strings of a dimension template (``{SU}/sqrt(Hz)``, ``%/K``, ``s``) -> factor."""
    if "{SU}" in template:
        if su is None:
            raise AssertionError(template)
        return {template.replace("{SU}", k): v for k, v in _FAMILIES[su].items()}
    if template in _FAMILIES:
        return dict(_FAMILIES[template])
    if template == "1/K":
        return {"1/K": 1.0, "%/K": 0.01, "ppm/K": 1e-6}
    raise AssertionError(template)


def field_path(key: str) -> FieldPath:
    """``('errors', 'orbit', 'sigma_rac_m', 0)`` of ``'errors.orbit.sigma_rac_m[0]'``: the inverse of
    ``hil_common.config.fmt_path`` (keys hold no dots or brackets; ``''`` is the document, ``()``)."""
    out: list[str | int] = []
    for part in key.split(".") if key else ():
        name, _, idx = part.partition("[")
        out.append(name)
        if idx:
            out.append(int(idx.rstrip("]")))
    return tuple(out)


class _Reader:
    """Walks one parsed file, checking keys, units and shapes; collects the sources. Errors go
    through ``hil_common.config.Ctx`` (``file:line: field 'gyro.noise_density': ...``)."""

    def __init__(self, ctx: Ctx) -> None:
        self.ctx = ctx
        self.path = ctx.source
        self.sources: dict[str, str] = {}

    def fail(self, key: str, msg: str) -> SensorError:
        return cast(SensorError, self.ctx.fail(field_path(key), msg))

    def mapping(self, node: Any, key: str, allowed: tuple[str, ...]) -> dict[str, Any]:
        return dict(Fields.at(self.ctx, node, field_path(key), allowed).d)

    def text(self, node: Mapping[str, Any], name: str, key: str, allowed: tuple[str, ...] | None = None,
             default: str | None = None) -> str:
        f = Fields(self.ctx, node, field_path(key)[:-1])
        return f.choice(name, default, allowed) if allowed is not None else f.str(name, default)

    def number(
        self,
        node: Mapping[str, Any],
        name: str,
        key: str,
        template: str,
        su: str | None = None,
        shape: tuple[int, ...] | str = (),
        default: Any = None,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
    ) -> Any:
        """``{value, unit, source}`` -> SI float or array; broadcast a scalar to ``shape``."""
        raw = node.get(name)
        if raw is None:
            if default is None:
                raise self.fail(key, f"required: give {{value: ..., unit: {template.replace('{SU}', su or '')}, "
                                     "source: ...}}")
            return default
        if not isinstance(raw, Mapping):
            raise self.fail(key, "expected {value: ..., unit: ..., source: ...}, every number needs a unit "
                                 "and a source")
        extra = [k for k in raw if k not in ("value", "unit", "source")]
        if extra:
            raise self.fail(f"{key}.{extra[0]}", f"unknown key {extra[0]!r}; allowed: value, unit, source")
        for part in ("value", "unit", "source"):
            if part not in raw or raw[part] is None or raw[part] == "":
                raise self.fail(f"{key}.{part}", "required (every number has a value, a unit and a source)")
        units = _units(template, su)
        unit = str(raw["unit"]).strip()
        if unit not in units:
            raise self.fail(f"{key}.unit", f"unit {unit!r} not allowed; allowed: {allowed(units)}")
        try:
            value = np.asarray(raw["value"], dtype=float) * units[unit]
        except (TypeError, ValueError):
            raise self.fail(f"{key}.value", f"expected a number or a list of numbers, got {raw['value']!r}") from None
        if not np.all(np.isfinite(value)):
            raise self.fail(f"{key}.value", "must be finite")
        if isinstance(shape, tuple):
            if value.shape != shape:
                if value.ndim == 0 and len(shape) == 1:
                    value = np.full(shape, float(value))
                else:
                    raise self.fail(f"{key}.value", f"expected shape {shape or 'scalar'}"
                                    + (" (or one value for all axes)" if len(shape) == 1 else "")
                                    + f", got {value.shape or 'scalar'}")
        if lo is not None and (np.any(value <= lo) if lo_open else np.any(value < lo)):
            raise self.fail(f"{key}.value", f"must be {'>' if lo_open else '>='} {lo} {unit_base(template, su)}")
        if hi is not None and np.any(value > hi):
            raise self.fail(f"{key}.value", f"must be <= {hi} {unit_base(template, su)}")
        self.sources[key] = str(raw["source"])
        if isinstance(shape, tuple) and shape == ():
            return float(value)
        return value


def unit_base(template: str, su: str | None) -> str:
    """The SI unit a template resolves to (for messages)."""
    return template.replace("{SU}", su or "") if "{SU}" in template else template


def _t(a: Any) -> tuple:
    """A numpy array as nested tuples (hashable, frozen)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:
        return (float(arr),)
    if arr.ndim == 1:
        return tuple(float(v) for v in arr)
    return tuple(tuple(float(v) for v in row) for row in arr)


@dataclass(frozen=True)
class DynamicsConfig:
    """Probe/transducer dynamics: static, second order (eq. 12) or hysteretic (ADAHRS eq. 1)."""

    model: str = "static"
    natural_frequency_hz: float | None = None
    damping_ratio: float = 1.0
    delay_s: float = 0.0
    mass: float = 1.0
    damping: float = 0.0
    stiffness_linear: float = 1.0
    stiffness_cubic: float = 0.0
    stiffness_quintic: float = 0.0
    input_gain: float | None = None


@dataclass(frozen=True)
class ArConfig:
    """AR background noise (ADAHRS eq. 7) and its high-pass filter (Table 2), SI units."""

    coefficients: tuple[tuple[float, ...], ...]  # (k, n) rho_1..rho_n per axis
    sigma: tuple[float, ...]  # (k,) innovation standard deviation [SU]
    constant: tuple[float, ...]  # (k,) c [SU]
    fit_rate_hz: float
    highpass_order: int = 4
    highpass_hz: float = 0.1
    highpass_ripple_db: float = 1.0

    def as_kwargs(self) -> dict[str, Any]:
        return {
            "coefficients": np.asarray(self.coefficients), "sigma": np.asarray(self.sigma),
            "constant": np.asarray(self.constant), "fit_rate_hz": self.fit_rate_hz,
            "highpass_order": self.highpass_order, "highpass_hz": self.highpass_hz,
            "highpass_ripple_db": self.highpass_ripple_db,
        }


@dataclass(frozen=True)
class ChainConfig:
    """The measurement chain of one quantity, SI units (``unit`` is the quantity's SU)."""

    quantity: str
    unit: str
    n_axes: int
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    scale_factor: tuple[float, ...] = ()
    misalignment_rad: tuple[float, ...] | None = None
    soft_iron: tuple[tuple[float, ...], ...] | None = None
    scale_temp_coeff_per_k: tuple[float, ...] = ()
    scale_reference_temp_degc: float = 25.0
    bias_fixed: tuple[float, ...] = ()
    bias_turn_on_sigma: tuple[float, ...] = ()
    bias_gm_sigma: tuple[float, ...] = ()
    bias_gm_tau_s: tuple[float, ...] = ()
    bias_temp_coeff_per_k: tuple[float, ...] = ()
    bias_reference_temp_degc: float = 25.0
    noise_density: tuple[float, ...] = ()
    random_walk: tuple[float, ...] = ()
    bias_instability: tuple[float, ...] = ()
    bias_instability_tau_min_s: float = 0.1
    bias_instability_tau_max_s: float = 1000.0
    ar: ArConfig | None = None
    threshold: tuple[float, ...] = ()
    full_scale_low: tuple[float, ...] = ()
    full_scale_high: tuple[float, ...] = ()
    lsb: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        k = self.n_axes
        for name, neutral in (("scale_factor", 1.0), ("scale_temp_coeff_per_k", 0.0), ("bias_fixed", 0.0),
                              ("bias_turn_on_sigma", 0.0), ("bias_gm_sigma", 0.0), ("bias_gm_tau_s", 1.0),
                              ("bias_temp_coeff_per_k", 0.0), ("noise_density", 0.0), ("random_walk", 0.0),
                              ("bias_instability", 0.0), ("threshold", 0.0), ("lsb", 0.0),
                              ("full_scale_low", -math.inf), ("full_scale_high", math.inf)):
            v = getattr(self, name)
            if len(v) == 0:
                object.__setattr__(self, name, (neutral,) * k)
            elif len(v) == 1 and k > 1:
                object.__setattr__(self, name, tuple(v) * k)
            elif len(v) != k:
                raise SensorError(f"ChainConfig.{name}: expected {k} values, got {len(v)}")

    @classmethod
    def ideal(cls, quantity: str, n_axes: int | None = None, **changes: Any) -> ChainConfig:
        """An error-free chain (every stage neutral) for ``quantity``, with optional changes."""
        unit = _SU.get(quantity, "1")
        k = n_axes if n_axes is not None else _AXES.get(quantity, 3)
        return cls(quantity=quantity, unit=unit, n_axes=k, **changes)

    def white_variance(self, rate_hz: float) -> np.ndarray:
        """Per-sample variance ``(k,)`` of the chain's noise at ``rate_hz`` (for ROS covariances).

        White noise ``density^2 rate`` + Gauss-Markov bias ``sigma^2`` + bias instability floor
        ``(0.664 B)^2`` + quantisation ``lsb^2 / 12`` (turn-on and fixed bias are not noise).
        """
        nd = np.asarray(self.noise_density)
        var = nd * nd * rate_hz + np.asarray(self.bias_gm_sigma) ** 2
        var = var + (0.664 * np.asarray(self.bias_instability)) ** 2 + np.asarray(self.lsb) ** 2 / 12.0
        if self.ar is not None:
            var = var + np.asarray(self.ar.sigma) ** 2
        return var


@dataclass(frozen=True)
class QuantityConfig:
    """One quantity of a chip: its output data rate and its chain."""

    odr_hz: float
    chain: ChainConfig


@dataclass(frozen=True)
class TemperatureConfig:
    """Die temperature: first-order lag to ambient + self-heating, then noise and LSB."""

    self_heating_k: float = 0.0
    time_constant_s: float = 0.0
    noise_degc: float = 0.0
    lsb_degc: float = 0.0


@dataclass(frozen=True)
class ImuConfig:
    chip: str
    path: str
    rate_hz: float
    lever_arm_frd_m: tuple[float, float, float]
    temperature: TemperatureConfig
    accel: QuantityConfig
    gyro: QuantityConfig
    description: str = ""
    sources: Mapping[str, str] = field(default_factory=dict, compare=False)
    kind: str = "imu"


@dataclass(frozen=True)
class MagConfig:
    chip: str
    path: str
    rate_hz: float
    temperature: TemperatureConfig
    mag: ChainConfig
    description: str = ""
    sources: Mapping[str, str] = field(default_factory=dict, compare=False)
    kind: str = "mag"


@dataclass(frozen=True)
class BaroConfig:
    chip: str
    path: str
    rate_hz: float
    dynamic_pressure_coefficient: float
    temperature: TemperatureConfig
    pressure: ChainConfig
    description: str = ""
    sources: Mapping[str, str] = field(default_factory=dict, compare=False)
    kind: str = "baro"


@dataclass(frozen=True)
class GnssConfig:
    """Simple-fidelity receiver (eq. 16-17) + the raw ``constellation`` block for the other fidelity."""

    chip: str
    path: str
    fidelity: str
    rate_hz: float
    latency_s: float
    acquisition_time_s: float
    position_gm_sigma_m: tuple[float, float, float]  # N, E, D stationary std
    position_gm_tau_s: float
    position_white_sigma_m: tuple[float, float, float]  # eq. 16 white part
    velocity_white_sigma_mps: tuple[float, float, float]  # eq. 17
    velocity_gm_sigma_mps: tuple[float, float, float]
    velocity_gm_tau_s: float
    satellites_visible: int
    satellites_used: int
    min_satellites: int
    gdop: float
    pdop: float
    hdop: float
    vdop: float
    tdop: float
    lat_lon_lsb_deg: float
    alt_lsb_m: float
    vel_lsb_mps: float
    constellation: Mapping[str, Any] = field(default_factory=dict, compare=False)
    # (file, line) of each value of the constellation block by its path in the chip file
    # (('constellation', 'errors', ...)), for the errors of that block's reader
    constellation_marks: Mapping[FieldPath, tuple[str, int]] = field(default_factory=dict, compare=False,
                                                                      repr=False)
    description: str = ""
    sources: Mapping[str, str] = field(default_factory=dict, compare=False)
    kind: str = "gnss"

    @property
    def h_acc_m(self) -> float:
        """Horizontal 1-sigma accuracy of the configured errors [m]."""
        s = np.asarray(self.position_gm_sigma_m) ** 2 + np.asarray(self.position_white_sigma_m) ** 2
        return float(math.sqrt(s[0] + s[1]))

    @property
    def v_acc_m(self) -> float:
        s = np.asarray(self.position_gm_sigma_m) ** 2 + np.asarray(self.position_white_sigma_m) ** 2
        return float(math.sqrt(s[2]))

    @property
    def s_acc_mps(self) -> float:
        s = np.asarray(self.velocity_white_sigma_mps) ** 2 + np.asarray(self.velocity_gm_sigma_mps) ** 2
        return float(math.sqrt(s.sum()))


SensorConfig = ImuConfig | MagConfig | BaroConfig | GnssConfig

DYNAMICS_KEYS = ("model", "natural_frequency", "damping_ratio", "delay", "mass", "damping",
                 "stiffness_linear", "stiffness_cubic", "stiffness_quintic", "input_gain")
AR_KEYS = ("coefficients", "sigma", "constant", "fit_rate", "highpass_order", "highpass_passband",
           "highpass_ripple")
CHAIN_KEYS = ("dynamics", "scale_factor", "misalignment", "soft_iron", "scale_temp_coeff",
              "scale_reference_temp", "bias_fixed", "bias_turn_on_sigma", "bias_gm_sigma", "bias_gm_tau",
              "bias_temp_coeff", "bias_reference_temp", "noise_density", "random_walk", "bias_instability",
              "bias_instability_tau_min", "bias_instability_tau_max", "ar", "threshold", "full_scale", "lsb")
TEMPERATURE_KEYS = ("self_heating", "time_constant", "noise", "lsb")


def _dynamics(r: _Reader, node: Any, key: str) -> DynamicsConfig:
    d = r.mapping(node, key, DYNAMICS_KEYS)
    model = r.text(d, "model", f"{key}.model", DYNAMICS_MODELS, default="static")
    if model == "static":
        for extra in d:
            if extra not in ("model", "delay"):
                raise r.fail(f"{key}.{extra}", "not used by model 'static'; allowed: model, delay")
        return DynamicsConfig(model="static", delay_s=r.number(d, "delay", f"{key}.delay", "s", default=0.0, lo=0))
    if model == "second_order":
        for extra in d:
            if extra not in ("model", "delay", "natural_frequency", "damping_ratio"):
                raise r.fail(f"{key}.{extra}", "not used by model 'second_order'; allowed: "
                             "model, natural_frequency, damping_ratio, delay")
        return DynamicsConfig(
            model=model,
            natural_frequency_hz=r.number(d, "natural_frequency", f"{key}.natural_frequency", "Hz", lo=0, lo_open=True),
            damping_ratio=r.number(d, "damping_ratio", f"{key}.damping_ratio", "1", lo=0, lo_open=True),
            delay_s=r.number(d, "delay", f"{key}.delay", "s", default=0.0, lo=0),
        )
    for extra in d:
        if extra in ("natural_frequency", "damping_ratio"):
            raise r.fail(f"{key}.{extra}", "not used by model 'hysteretic' (it takes mass, damping, "
                         "stiffness_linear/cubic/quintic, input_gain, delay)")
    gain = r.number(d, "input_gain", f"{key}.input_gain", "1", default=math.nan)
    return DynamicsConfig(
        model=model,
        mass=r.number(d, "mass", f"{key}.mass", "1", lo=0, lo_open=True),
        damping=r.number(d, "damping", f"{key}.damping", "1", lo=0),
        stiffness_linear=r.number(d, "stiffness_linear", f"{key}.stiffness_linear", "1"),
        stiffness_cubic=r.number(d, "stiffness_cubic", f"{key}.stiffness_cubic", "1", default=0.0),
        stiffness_quintic=r.number(d, "stiffness_quintic", f"{key}.stiffness_quintic", "1", default=0.0),
        input_gain=None if math.isnan(gain) else gain,
        delay_s=r.number(d, "delay", f"{key}.delay", "s", default=0.0, lo=0),
    )


def _ar(r: _Reader, node: Any, key: str, su: str, k: int) -> ArConfig | None:
    if node is None:
        return None
    d = r.mapping(node, key, AR_KEYS)
    coeffs = r.number(d, "coefficients", f"{key}.coefficients", "1", shape="any")
    coeffs = np.atleast_1d(coeffs)
    if coeffs.ndim == 1:
        coeffs = np.broadcast_to(coeffs, (k, coeffs.size))
    if coeffs.ndim != 2 or coeffs.shape[0] != k:
        raise r.fail(f"{key}.coefficients.value", f"expected a list of n coefficients or {k} such lists, "
                     f"got shape {coeffs.shape}")
    order = r.number(d, "highpass_order", f"{key}.highpass_order", "1", default=4.0, lo=0, hi=12)
    if order != int(order):
        raise r.fail(f"{key}.highpass_order.value", "must be an integer in [0, 12]")
    return ArConfig(
        coefficients=_t(coeffs),
        sigma=_t(r.number(d, "sigma", f"{key}.sigma", "{SU}", su, shape=(k,), lo=0)),
        constant=_t(r.number(d, "constant", f"{key}.constant", "{SU}", su, shape=(k,), default=np.zeros(k))),
        fit_rate_hz=r.number(d, "fit_rate", f"{key}.fit_rate", "Hz", lo=0, lo_open=True),
        highpass_order=int(order),
        highpass_hz=r.number(d, "highpass_passband", f"{key}.highpass_passband", "Hz", default=0.1, lo=0,
                             lo_open=True),
        highpass_ripple_db=r.number(d, "highpass_ripple", f"{key}.highpass_ripple", "dB", default=1.0, lo=0,
                                    lo_open=True),
    )


def _chain(r: _Reader, node: Any, key: str, quantity: str) -> ChainConfig:
    su, k = _SU[quantity], _AXES[quantity]
    d = r.mapping(node, key, CHAIN_KEYS)
    shp = (k,)

    def num(name: str, template: str, default: Any, **kw: Any) -> Any:
        return r.number(d, name, f"{key}.{name}", template, su, default=default, **kw)

    zeros = np.zeros(k)
    if k == 1 and ("misalignment" in d or "soft_iron" in d):
        bad = "misalignment" if "misalignment" in d else "soft_iron"
        raise r.fail(f"{key}.{bad}", "a one-axis quantity has no misalignment or soft iron")
    if quantity != "mag" and "soft_iron" in d:
        raise r.fail(f"{key}.soft_iron", "soft iron applies to a magnetometer only")
    mis = num("misalignment", "rad", None if "misalignment" in d else zeros.repeat(2), shape=(6,)) if k == 3 else None
    soft = num("soft_iron", "1", None, shape=(3, 3)) if "soft_iron" in d else None
    fs = np.atleast_1d(num("full_scale", "{SU}", np.array([-math.inf, math.inf]), shape="any"))
    if fs.shape == (1,):
        if fs[0] <= 0:
            raise r.fail(f"{key}.full_scale.value", "a single full-scale value must be > 0 (it means +-value)")
        fs = np.array([-fs[0], fs[0]])
    if fs.shape == (2,):
        fs = np.broadcast_to(fs, (k, 2))
    if fs.shape != (k, 2) or not np.all(fs[:, 0] < fs[:, 1]):
        raise r.fail(f"{key}.full_scale.value", f"expected one value (+-), [min, max] or {k} such pairs, with min < max")
    return ChainConfig(
        quantity=quantity,
        unit=su,
        n_axes=k,
        dynamics=_dynamics(r, d.get("dynamics"), f"{key}.dynamics"),
        scale_factor=_t(num("scale_factor", "1", np.ones(k), shape=shp, lo=0, lo_open=True)),
        misalignment_rad=None if mis is None else _t(mis),
        soft_iron=None if soft is None else _t(soft),
        scale_temp_coeff_per_k=_t(num("scale_temp_coeff", "1/K", zeros, shape=shp)),
        scale_reference_temp_degc=num("scale_reference_temp", "degC", 25.0),
        bias_fixed=_t(num("bias_fixed", "{SU}", zeros, shape=shp)),
        bias_turn_on_sigma=_t(num("bias_turn_on_sigma", "{SU}", zeros, shape=shp, lo=0)),
        bias_gm_sigma=_t(num("bias_gm_sigma", "{SU}", zeros, shape=shp, lo=0)),
        bias_gm_tau_s=_t(num("bias_gm_tau", "s", np.ones(k), shape=shp, lo=0, lo_open=True)),
        bias_temp_coeff_per_k=_t(num("bias_temp_coeff", "{SU}/K", zeros, shape=shp)),
        bias_reference_temp_degc=num("bias_reference_temp", "degC", 25.0),
        noise_density=_t(num("noise_density", "{SU}/sqrt(Hz)", zeros, shape=shp, lo=0)),
        random_walk=_t(num("random_walk", "{SU}/sqrt(s)", zeros, shape=shp, lo=0)),
        bias_instability=_t(num("bias_instability", "{SU}", zeros, shape=shp, lo=0)),
        bias_instability_tau_min_s=num("bias_instability_tau_min", "s", 0.1, lo=0, lo_open=True),
        bias_instability_tau_max_s=num("bias_instability_tau_max", "s", 1000.0, lo=0, lo_open=True),
        ar=_ar(r, d.get("ar"), f"{key}.ar", su, k),
        threshold=_t(num("threshold", "{SU}", zeros, shape=shp, lo=0)),
        full_scale_low=_t(fs[:, 0]),
        full_scale_high=_t(fs[:, 1]),
        lsb=_t(num("lsb", "{SU}", zeros, shape=shp, lo=0)),
    )


def _temperature(r: _Reader, node: Any, key: str) -> TemperatureConfig:
    d = r.mapping(node, key, TEMPERATURE_KEYS)
    return TemperatureConfig(
        self_heating_k=r.number(d, "self_heating", f"{key}.self_heating", "K", default=0.0),
        time_constant_s=r.number(d, "time_constant", f"{key}.time_constant", "s", default=0.0, lo=0),
        noise_degc=r.number(d, "noise", f"{key}.noise", "K", default=0.0, lo=0),
        lsb_degc=r.number(d, "lsb", f"{key}.lsb", "K", default=0.0, lo=0),
    )


def _quantity(r: _Reader, node: Any, key: str, quantity: str) -> QuantityConfig:
    d = r.mapping(node, key, ("odr",) + CHAIN_KEYS)
    odr = r.number(d, "odr", f"{key}.odr", "Hz", lo=0, lo_open=True)
    d.pop("odr", None)
    return QuantityConfig(odr_hz=odr, chain=_chain(r, d, key, quantity))


_TOP = {
    "imu": ("chip", "kind", "description", "rate", "lever_arm", "temperature", "accel", "gyro"),
    "mag": ("chip", "kind", "description", "rate", "temperature", "mag"),
    "baro": ("chip", "kind", "description", "rate", "dynamic_pressure_coefficient", "temperature", "pressure"),
    "gnss": ("chip", "kind", "description", "fidelity", "rate", "latency", "acquisition_time", "position_gm_sigma",
             "position_gm_tau", "position_white_sigma", "velocity_white_sigma", "velocity_gm_sigma",
             "velocity_gm_tau", "satellites_visible", "satellites_used", "min_satellites", "gdop", "pdop",
             "hdop", "vdop", "tdop", "lat_lon_lsb", "alt_lsb", "vel_lsb", "constellation"),
}


def parse_sensor_config(data: Any, path: str = "<memory>",
                        marks: Mapping[FieldPath, tuple[str, int]] | None = None) -> SensorConfig:
    """Parse an already loaded chip mapping (``path`` names it in messages; ``marks``, the
    ``Doc.marks`` of its text, add the line)."""
    marks = {} if marks is None else marks
    r = _Reader(Ctx(marks, path, SensorError))
    if not isinstance(data, Mapping):
        raise r.ctx.fail((), "expected a mapping at the top level with keys 'chip' and 'kind'")
    kind = r.text(data, "kind", "kind", KINDS)
    top = r.mapping(data, "", _TOP[kind])
    chip = r.text(top, "chip", "chip")
    desc = str(top.get("description", ""))
    rate = r.number(top, "rate", "rate", "Hz", lo=0, lo_open=True)
    if kind == "imu":
        cfg: SensorConfig = ImuConfig(
            chip=chip, path=path, rate_hz=rate, description=desc,
            lever_arm_frd_m=tuple(r.number(top, "lever_arm", "lever_arm", "m", shape=(3,), default=np.zeros(3))),
            temperature=_temperature(r, top.get("temperature"), "temperature"),
            accel=_quantity(r, top.get("accel"), "accel", "accel"),
            gyro=_quantity(r, top.get("gyro"), "gyro", "gyro"),
            sources=r.sources,
        )
        assert isinstance(cfg, ImuConfig)
        for q in (cfg.accel, cfg.gyro):
            if q.odr_hz < rate:
                raise r.fail("rate", f"the publish rate {rate} Hz must not exceed the chip ODR {q.odr_hz} Hz")
        return cfg
    if kind == "mag":
        return MagConfig(chip=chip, path=path, rate_hz=rate, description=desc,
                         temperature=_temperature(r, top.get("temperature"), "temperature"),
                         mag=_chain(r, top.get("mag"), "mag", "mag"), sources=r.sources)
    if kind == "baro":
        return BaroConfig(
            chip=chip, path=path, rate_hz=rate, description=desc,
            dynamic_pressure_coefficient=r.number(top, "dynamic_pressure_coefficient",
                                                  "dynamic_pressure_coefficient", "1", default=0.0, lo=0),
            temperature=_temperature(r, top.get("temperature"), "temperature"),
            pressure=_chain(r, top.get("pressure"), "pressure", "pressure"), sources=r.sources,
        )
    fidelity = r.text(top, "fidelity", "fidelity", GNSS_FIDELITIES, default="simple")
    z3 = np.zeros(3)

    def count(name: str, default: float) -> int:
        v = r.number(top, name, name, "1", default=default, lo=0, hi=255)
        if v != int(v):
            raise r.fail(f"{name}.value", "must be a whole number in [0, 255]")
        return int(v)

    const = top.get("constellation") or {}
    if not isinstance(const, Mapping):
        raise r.fail("constellation", "expected a mapping (the constellation fidelity's settings)")
    cfg_g = GnssConfig(
        chip=chip, path=path, fidelity=fidelity, rate_hz=rate, description=desc,
        latency_s=r.number(top, "latency", "latency", "s", default=0.0, lo=0),
        acquisition_time_s=r.number(top, "acquisition_time", "acquisition_time", "s", default=0.0, lo=0),
        position_gm_sigma_m=tuple(r.number(top, "position_gm_sigma", "position_gm_sigma", "m", shape=(3,),
                                           default=z3, lo=0)),
        position_gm_tau_s=r.number(top, "position_gm_tau", "position_gm_tau", "s", default=1.0, lo=0, lo_open=True),
        position_white_sigma_m=tuple(r.number(top, "position_white_sigma", "position_white_sigma", "m",
                                              shape=(3,), default=z3, lo=0)),
        velocity_white_sigma_mps=tuple(r.number(top, "velocity_white_sigma", "velocity_white_sigma", "m/s",
                                                shape=(3,), default=z3, lo=0)),
        velocity_gm_sigma_mps=tuple(r.number(top, "velocity_gm_sigma", "velocity_gm_sigma", "m/s", shape=(3,),
                                             default=z3, lo=0)),
        velocity_gm_tau_s=r.number(top, "velocity_gm_tau", "velocity_gm_tau", "s", default=1.0, lo=0, lo_open=True),
        satellites_visible=count("satellites_visible", 12),
        satellites_used=count("satellites_used", 10),
        min_satellites=count("min_satellites", 4),
        gdop=r.number(top, "gdop", "gdop", "1", default=1.5, lo=0, lo_open=True),
        pdop=r.number(top, "pdop", "pdop", "1", default=1.3, lo=0, lo_open=True),
        hdop=r.number(top, "hdop", "hdop", "1", default=0.8, lo=0, lo_open=True),
        vdop=r.number(top, "vdop", "vdop", "1", default=1.0, lo=0, lo_open=True),
        tdop=r.number(top, "tdop", "tdop", "1", default=0.7, lo=0, lo_open=True),
        lat_lon_lsb_deg=r.number(top, "lat_lon_lsb", "lat_lon_lsb", "deg", default=0.0, lo=0),
        alt_lsb_m=r.number(top, "alt_lsb", "alt_lsb", "m", default=0.0, lo=0),
        vel_lsb_mps=r.number(top, "vel_lsb", "vel_lsb", "m/s", default=0.0, lo=0),
        constellation=dict(const),
        constellation_marks={p: m for p, m in marks.items() if p[:1] == ("constellation",)},
        sources=r.sources,
    )
    if cfg_g.satellites_used > cfg_g.satellites_visible:
        raise r.fail("satellites_used", f"must not exceed satellites_visible ({cfg_g.satellites_visible})")
    return cfg_g


def ideal_config(cfg: SensorConfig) -> SensorConfig:
    """The same chip with every error removed: the noiseless, error-free twin (reproduces truth).

    Chains become :meth:`ChainConfig.ideal` (static, no bias, noise, saturation or LSB); the
    temperature reading loses its noise and LSB; a receiver loses its errors, latency and
    acquisition time and its LSBs.
    """
    from dataclasses import replace

    if isinstance(cfg, ImuConfig):
        return replace(cfg, temperature=replace(cfg.temperature, noise_degc=0.0, lsb_degc=0.0),
                       accel=replace(cfg.accel, chain=ChainConfig.ideal("accel")),
                       gyro=replace(cfg.gyro, chain=ChainConfig.ideal("gyro")))
    if isinstance(cfg, MagConfig):
        return replace(cfg, mag=ChainConfig.ideal("mag"))
    if isinstance(cfg, BaroConfig):
        return replace(cfg, dynamic_pressure_coefficient=0.0, pressure=ChainConfig.ideal("pressure"),
                       temperature=replace(cfg.temperature, noise_degc=0.0, lsb_degc=0.0))
    z3 = (0.0, 0.0, 0.0)
    return replace(cfg, latency_s=0.0, acquisition_time_s=0.0, position_gm_sigma_m=z3, position_white_sigma_m=z3,
                   velocity_white_sigma_mps=z3, velocity_gm_sigma_mps=z3, lat_lon_lsb_deg=0.0, alt_lsb_m=0.0,
                   vel_lsb_mps=0.0)


def load_sensor_config(path: str | os.PathLike[str]) -> SensorConfig:
    """Read and check one chip file; errors name the file, the key and the allowed values."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise SensorError(f"{p}: cannot read the chip file: {reason}") from None
    doc = Doc(text, str(p), SensorError)
    return parse_sensor_config(doc.data, str(p), doc.marks)


def chip_search_path() -> list[Path]:
    """Where chip files are looked up: ``$HIL_SENSOR_CONFIG_PATH`` (os.pathsep list), then the
    repository's ``config/sensors`` and an installed ``share/hil_sensors/config/sensors``."""
    dirs: list[Path] = []
    env = os.environ.get("HIL_SENSOR_CONFIG_PATH", "")
    dirs += [Path(d) for d in env.split(os.pathsep) if d]
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "config" / "sensors"
        if cand.is_dir():
            dirs.append(cand)
            break
    for parent in here.parents:
        cand = parent / "share" / "hil_sensors" / "config" / "sensors"
        if cand.is_dir():
            dirs.append(cand)
            break
    return dirs


def find_chip_file(name_or_path: str) -> Path:
    """A path as given if it exists, else ``<name>.yaml`` in :func:`chip_search_path`."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    dirs = chip_search_path()
    for d in dirs:
        cand = d / f"{name_or_path}.yaml"
        if cand.exists():
            return cand
    known = sorted({f.stem for d in dirs for f in d.glob("*.yaml")})
    raise SensorError(f"chip {name_or_path!r}: no such file; known chips: {known} (searched {[str(d) for d in dirs]})")


def load_chip(name_or_path: str) -> SensorConfig:
    """:func:`load_sensor_config` of :func:`find_chip_file`."""
    return load_sensor_config(find_chip_file(name_or_path))
