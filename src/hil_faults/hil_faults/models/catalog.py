"""The fault catalogue: the single source of truth for layers, modes, quantities, units and ranges.

Everything that validates or documents a fault reads this module: ``FaultCase.validate``, the
campaign loader, the injector's service replies, the CLI and the README tables. Four layers:

- ``measurement`` (FPGA paper eq. 18-22, 26; ADAHRS Table 3 "ADAHRS faults"; PX4 and ArduPilot
  names): applied inside a sensor's measurement chain by ``MeasurementFaults``. ``stage`` says where:
  ``pre`` (before the noise sum of eq. 26), ``post`` (on u* after it), ``valid`` (sample delivery).
- ``communication`` (eq. 23-25, 27): bit-level faults on one bus transfer (``apply_bus_faults``).
- ``receiver`` (ADAHRS Table 3 "GNSS receiver faults"): read by both GNSS fidelities.
- ``actuator``: motor / propeller loss of effectiveness (RflyMAD's motor and propeller faults) on a
  rotor (``motor<i>``: the airframe's actuator i, or ``motors``: every rotor), applied by the
  dynamics' rotor model in the closed loop (``hil_faults.models.actuator``).

Magnitude and parameter ranges are given per quantity through a ``kind`` (``span``: +-the quantity's
generous physical span; ``factor``, ``gain``, ``prob``...), so one table covers every quantity.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from hil_common.config import allowed  # re-exported: the allowed values of a field, for messages
from hil_faults.errors import FaultError

__all__ = [
    "ACTUATOR_TARGETS",
    "INTERMITTENCIES",
    "LAYERS",
    "LINES",
    "MAIN_QUANTITIES",
    "MAIN_QUANTITY",
    "MODES",
    "PROFILES",
    "QUANTITIES",
    "SENSOR_KINDS",
    "ModeSpec",
    "ParamSpec",
    "QuantitySpec",
    "actuator_index",
    "allowed",
    "kind_of_target",
    "line_code",
    "line_name",
    "magnitude_range",
    "magnitude_unit",
    "mode_spec",
    "modes",
    "param_range",
    "quantities_of_kind",
]

LAYERS: tuple[str, ...] = ("measurement", "communication", "receiver", "actuator")
PROFILES: tuple[str, ...] = ("step", "ramp", "sine")
INTERMITTENCIES: tuple[str, ...] = ("none", "periodic", "random")
# Bus lines of the communication layer; the ``line`` param holds 1 + the index (0 = every line).
LINES: tuple[str, ...] = ("miso", "mosi", "sda", "tx", "rx", "udp")


@dataclass(frozen=True)
class QuantitySpec:
    """One measured quantity: SI unit, axis count and a generous span used for range checks."""

    name: str
    unit: str
    n_axes: int
    span: float
    description: str


QUANTITIES: Mapping[str, QuantitySpec] = MappingProxyType({
    "accel": QuantitySpec("accel", "m/s^2", 3, 2000.0, "specific force, sensor FRD axes"),
    "gyro": QuantitySpec("gyro", "rad/s", 3, 200.0, "angular rate, sensor FRD axes"),
    "mag": QuantitySpec("mag", "T", 3, 0.01, "magnetic flux density, sensor FRD axes"),
    "pressure": QuantitySpec("pressure", "Pa", 1, 2.0e5, "static pressure"),
    "temperature": QuantitySpec("temperature", "degC", 1, 300.0, "die temperature reading"),
    "position": QuantitySpec("position", "m", 3, 1.0e7, "fix position as a NED offset (x=N, y=E, z=D)"),
    "velocity": QuantitySpec("velocity", "m/s", 3, 1000.0, "fix velocity, NED"),
})

# Sensor kinds and the quantities each one measures; instances are named <kind><n> (imu0, gnss1).
SENSOR_KINDS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "imu": ("accel", "gyro", "temperature"),
    "mag": ("mag", "temperature"),
    "baro": ("pressure", "temperature"),
    "gnss": ("position", "velocity"),
})
# The quantity an empty FaultCase.quantity means, per kind.
MAIN_QUANTITY: Mapping[str, str] = MappingProxyType(
    {"imu": "accel", "mag": "mag", "baro": "pressure", "gnss": "position"})
MAIN_QUANTITIES: frozenset[str] = frozenset(MAIN_QUANTITY.values())

# Range kinds: (lo, hi) multiplied by the quantity span when ``per_span``.
_RANGE_KINDS: Mapping[str, tuple[float, float, bool, str]] = MappingProxyType({
    # kind: (lo, hi, per_span, unit template)
    "span": (-1.0, 1.0, True, "{u}"),
    "span_per_s": (-1.0, 1.0, True, "{u}/s"),
    "span_pos": (0.0, 1.0, True, "{u}"),
    "factor": (-100.0, 100.0, False, "1"),
    "gain": (0.0, 1.0e4, False, "1"),
    "prob": (0.0, 1.0, False, "1"),
    "fraction_fs": (-1.0, 1.0, False, "full scale"),
    "fraction_fs_pos": (0.0, 1.0, False, "full scale"),
    "delay_s": (0.0, 60.0, False, "s"),
    "time_s": (0.0, 1.0e6, False, "s"),
    "divisor": (1.0, 1.0e4, False, "1"),
    "slope_degc_per_s": (-100.0, 100.0, False, "degC/s"),
    "delta_degc": (0.0, 300.0, False, "degC"),
    "freq_hz": (0.0, 1.0e5, False, "Hz"),
    "count": (0.0, 256.0, False, "satellites"),
    "elev_deg": (-10.0, 90.0, False, "deg"),
    "az_deg": (0.0, 360.0, False, "deg"),
    "samples": (1.0, 1.0e4, False, "samples"),
    "byte": (0.0, 65535.0, False, "byte"),
    "bits": (0.0, 255.0, False, "bit mask"),
    "line": (0.0, float(len(LINES)), False, "line code"),
    "effectiveness": (0.0, 1.0, False, "1"),
    "ignored": (-math.inf, math.inf, False, "-"),
})


@dataclass(frozen=True)
class ParamSpec:
    """An extra mode parameter (a FaultCase.params entry)."""

    kind: str
    default: float
    description: str
    integer: bool = False


@dataclass(frozen=True)
class ModeSpec:
    """One fault mode of one layer."""

    layer: str
    mode: str
    stage: str  # measurement: pre | post | valid; communication: bus; receiver: receiver; actuator: rotor
    magnitude_kind: str
    neutral: float  # the magnitude that means "no fault" (profiles move from it to the magnitude)
    description: str
    source: str
    quantities: tuple[str, ...] = ()
    params: Mapping[str, ParamSpec] = field(default_factory=dict)
    needs_intermittency: bool = False


_ALL_Q = tuple(QUANTITIES)
_BUS_PARAMS = {
    "byte_offset": ParamSpec("byte", 0.0, "first byte of the transfer affected", integer=True),
    "byte_count": ParamSpec("byte", 0.0, "number of bytes affected (0 = to the end)", integer=True),
    "bit_mask": ParamSpec("bits", 255.0, "bits of each affected byte (bit 0 = LSB)", integer=True),
    "line": ParamSpec("line", 0.0, "bus line: 0 = all, else 1 + index in " + "/".join(LINES),
                      integer=True),
}


def _m(mode: str, stage: str, kind: str, neutral: float, description: str, source: str,
       params: Mapping[str, ParamSpec] | None = None, needs_intermittency: bool = False) -> ModeSpec:
    return ModeSpec("measurement", mode, stage, kind, neutral, description, source, _ALL_Q,
                    MappingProxyType(dict(params or {})), needs_intermittency)


_MEASUREMENT = [
    _m("scale", "pre", "factor", 1.0, "scale factor on the scaled truth, eq. 18 (1 = healthy)",
       "FPGA eq. 18; ArduPilot SIM_ACC1_SCAL, mag scaling"),
    _m("bias", "pre", "span", 0.0, "constant offset added to the bias term, eq. 19",
       "FPGA eq. 19; ArduPilot SIM_ACCn_BIAS/SIM_GYRn_BIAS, mag offsets"),
    _m("noise", "pre", "gain", 1.0,
       "gain on the chain's own noise, eq. 21 (1 = healthy); param std adds white Gaussian noise",
       "FPGA eq. 21; ArduPilot baro/mag/GPS noise",
       {"std": ParamSpec("span_pos", 0.0, "std of an added white Gaussian process [quantity unit]")}),
    _m("vibration", "pre", "span_pos", 0.0, "added sinusoid of amplitude magnitude [quantity unit]",
       "ArduPilot SIM_VIB_FREQ",
       {"freq_hz": ParamSpec("freq_hz", 100.0, "vibration frequency [Hz]")}),
    _m("temperature", "pre", "slope_degc_per_s", 0.0,
       "die temperature ramp [degC/s] from onset, acting through the temperature coefficients",
       "ADAHRS Table 3 temperature fault; FPGA Fig. 8; ArduPilot SIM_IMUT_*",
       {"max_delta_degc": ParamSpec("delta_degc", 0.0, "cap on the temperature rise (0 = none)")}),
    _m("delayed", "post", "delay_s", 0.0, "output delayed by magnitude seconds (zero-order hold)",
       "PX4 delayed; ArduPilot baro delay, SIM_GPS_LAG"),
    _m("drift", "post", "span_per_s", 0.0, "ramp u + k (t - t_s), eq. 20 [quantity unit/s]",
       "FPGA eq. 20; ArduPilot SIM_DRIFT_SPEED, baro drift"),
    _m("wrong", "post", "span", 0.0,
       "plausible wrong value: jump of magnitude plus optional smooth drift rate_per_s",
       "PX4 wrong (GPS jump/drift); ArduPilot GPS glitch, baro glitch",
       {"rate_per_s": ParamSpec("span_per_s", 0.0, "added drift rate [quantity unit/s]")}),
    _m("spike", "post", "span", 0.0,
       "additive pulse of magnitude on a few samples, eq. 22; a train with train_period_s",
       "FPGA eq. 22, Fig. 9e",
       {"samples": ParamSpec("samples", 1.0, "samples per spike", integer=True),
        "train_period_s": ParamSpec("time_s", 0.0, "spike repetition period (0 = once per activation)")}),
    _m("garbage", "post", "ignored", 0.0, "uniform random values in +-range_fs x full scale",
       "PX4 garbage",
       {"range_fs": ParamSpec("fraction_fs_pos", 1.0, "half range as a fraction of full scale")}),
    _m("stuck", "post", "ignored", 0.0, "the last value before the activation is held",
       "PX4 stuck; ArduPilot baro freeze"),
    _m("null", "post", "ignored", 0.0, "output forced to 0", "ADAHRS Table 3 null output"),
    _m("short", "post", "ignored", 0.0, "sensitive element shorted: output at the rail",
       "FPGA Fig. 9g",
       {"rail": ParamSpec("fraction_fs", 1.0, "rail as a signed fraction of full scale")}),
    _m("open", "post", "ignored", 0.0, "sensitive element open: output at level_fs (0)",
       "FPGA Fig. 9f",
       {"level_fs": ParamSpec("fraction_fs", 0.0, "open-circuit level as a fraction of full scale")}),
    _m("slow", "valid", "divisor", 1.0, "output rate divided by magnitude (1 sample in magnitude)",
       "PX4 slow; ArduPilot SIM_GPS_RATE"),
    _m("off", "valid", "ignored", 0.0, "no samples delivered", "PX4 off; ArduPilot failure masks, disable"),
    _m("intermittent", "valid", "ignored", 0.0,
       "samples dropped while the intermittency schedule is on (needs periodic or random)",
       "PX4 intermittent", needs_intermittency=True),
]

_COMMUNICATION = [
    ModeSpec("communication", "noise", "bus", "prob", 0.0,
             "each selected bit flips with the bit-error rate (param ber, else magnitude), eq. 23",
             "FPGA eq. 23; ArduPilot GPS byte loss (approximately)", (),
             MappingProxyType({"ber": ParamSpec("prob", 0.0, "bit-error rate (overrides magnitude)"),
                               **_BUS_PARAMS})),
    ModeSpec("communication", "open", "bus", "ignored", 0.0,
             "open circuit: selected bits AND 0, eq. 24", "FPGA eq. 24, Fig. 9h, Fig. 10", (),
             MappingProxyType(dict(_BUS_PARAMS))),
    ModeSpec("communication", "short", "bus", "ignored", 0.0,
             "short circuit: selected bits OR 1, eq. 25", "FPGA eq. 25, Fig. 9h", (),
             MappingProxyType(dict(_BUS_PARAMS))),
]

_RECEIVER = [
    ModeSpec("receiver", "filter_freeze", "receiver", "ignored", 0.0,
             "the receiver's navigation filter stops updating (output frozen)", "ADAHRS Table 3 KF fault"),
    ModeSpec("receiver", "pll_loss", "receiver", "ignored", 0.0,
             "tracking loops lose lock: zero satellites in view", "ADAHRS Table 3 PLL fault; PX4 GPS off"),
    ModeSpec("receiver", "sat_loss", "receiver", "count", 0.0,
             "magnitude visible satellites (or param fraction of them) dropped, chosen by the seed",
             "ADAHRS Table 3 satellite fault; ArduPilot SIM_GPS_NUMSATS", (),
             MappingProxyType({
                 "fraction": ParamSpec("prob", 0.0, "fraction of visible satellites dropped (overrides)"),
                 "reshuffle_s": ParamSpec("time_s", 0.0, "re-draw the dropped set every (0 = never)")})),
    ModeSpec("receiver", "mask_angle", "receiver", "elev_deg", math.nan,
             "elevation mask set to magnitude [deg], optionally only in an azimuth sector",
             "ADAHRS Table 3 mask angle change", (),
             MappingProxyType({
                 "az_min_deg": ParamSpec("az_deg", 0.0, "sector start azimuth [deg]"),
                 "az_max_deg": ParamSpec("az_deg", 360.0, "sector end azimuth [deg] (wraps)")})),
]

_ACTUATOR = [
    ModeSpec("actuator", "loe", "rotor", "effectiveness", 1.0,
             "rotor loss of effectiveness: thrust and drag torque of the rotor times magnitude "
             "(1 = healthy, 0.7 = 30 % loss, 0 = rotor lost)",
             "RflyMAD motor and propeller faults; PX4 SIM motor failure, ArduPilot SIM_ENGINE_MUL"),
]
# Targets of the actuator layer: ``motors`` (every rotor) or ``motor<i>`` (the airframe's actuator i).
ACTUATOR_TARGETS = "motors, motor<i> (i: the airframe's actuator index, from 0)"


def actuator_index(target: str) -> int | None:
    """``motor<i>`` -> i, ``motors`` -> -1 (every rotor), None when ``target`` is no actuator target."""
    if target == "motors":
        return -1
    rest = target.removeprefix("motor")
    return int(rest) if rest != target and rest.isdigit() and len(rest) <= 3 else None


MODES: Mapping[str, Mapping[str, ModeSpec]] = MappingProxyType({
    "measurement": MappingProxyType({s.mode: s for s in _MEASUREMENT}),
    "communication": MappingProxyType({s.mode: s for s in _COMMUNICATION}),
    "receiver": MappingProxyType({s.mode: s for s in _RECEIVER}),
    "actuator": MappingProxyType({s.mode: s for s in _ACTUATOR}),
})


def modes(layer: str) -> tuple[str, ...]:
    """Mode names of one layer."""
    if layer not in MODES:
        raise FaultError(f"field 'layer': unknown layer {layer!r}; allowed: {allowed(LAYERS)}",
                         field="layer")
    return tuple(MODES[layer])


def mode_spec(layer: str, mode: str) -> ModeSpec:
    """The ModeSpec of (layer, mode); FaultError naming the allowed modes otherwise."""
    names = modes(layer)
    if mode not in MODES[layer]:
        raise FaultError(f"field 'mode': unknown fault mode {mode!r} for layer {layer!r}; "
                         f"allowed: {allowed(names)}", field="mode")
    return MODES[layer][mode]


def kind_of_target(target: str) -> str | None:
    """Sensor kind from an instance name ``<kind><digits>`` (``imu0`` -> ``imu``); None if unknown."""
    for kind in SENSOR_KINDS:
        rest = target[len(kind):]
        if target.startswith(kind) and (rest == "" or rest.isdigit() or rest.startswith("_")):
            return kind
    return None


def quantities_of_kind(kind: str) -> tuple[str, ...]:
    """Quantities a sensor kind measures."""
    if kind not in SENSOR_KINDS:
        raise FaultError(f"field 'kind': unknown sensor kind {kind!r}; allowed: {allowed(SENSOR_KINDS)}",
                         field="kind")
    return SENSOR_KINDS[kind]


def _range(kind: str, quantity: str) -> tuple[float, float, str]:
    lo, hi, per_span, unit = _RANGE_KINDS[kind]
    q = QUANTITIES.get(quantity)
    if per_span:
        span = q.span if q is not None else 1.0
        return lo * span, hi * span, unit.format(u=q.unit if q is not None else "unit")
    return lo, hi, unit


def magnitude_range(layer: str, mode: str, quantity: str = "") -> tuple[float, float]:
    """Closed range of FaultCase.magnitude for (layer, mode, quantity)."""
    lo, hi, _ = _range(mode_spec(layer, mode).magnitude_kind, quantity)
    return lo, hi


def magnitude_unit(layer: str, mode: str, quantity: str = "") -> str:
    """Unit of FaultCase.magnitude for (layer, mode, quantity); '-' when the magnitude is ignored."""
    return _range(mode_spec(layer, mode).magnitude_kind, quantity)[2]


def param_range(layer: str, mode: str, key: str, quantity: str = "") -> tuple[float, float, str]:
    """(lo, hi, unit) of one mode parameter; FaultError naming the allowed keys otherwise."""
    spec = mode_spec(layer, mode)
    if key not in spec.params:
        names = allowed(spec.params) if spec.params else "(none)"
        raise FaultError(f"field 'params.{key}': unknown parameter {key!r} for mode {mode!r}; "
                         f"allowed: {names}", field=f"params.{key}")
    return _range(spec.params[key].kind, quantity)


def line_code(name: str | float | int) -> int:
    """The ``line`` param value of a bus line name (``miso`` -> 1); '' or 'all' -> 0."""
    if isinstance(name, int | float) and not isinstance(name, bool):
        code = int(name) if -1 <= name <= len(LINES) + 1 else -1  # also NaN, inf, 1e300: no int()
        if code != name or not 0 <= code <= len(LINES):
            raise FaultError(f"field 'params.line': line code {repr(name)[:40]} out of range; allowed: "
                             f"0..{len(LINES)} or one of all, {allowed(LINES)}", field="params.line")
        return code
    if name in ("", "all"):
        return 0
    if name not in LINES:
        raise FaultError(f"field 'params.line': unknown bus line {repr(name)[:40]}; allowed: all, {allowed(LINES)}",
                         field="params.line")
    return LINES.index(str(name)) + 1


def line_name(code: int) -> str:
    """Inverse of line_code ('all' for 0)."""
    return "all" if code == 0 else LINES[code - 1]
