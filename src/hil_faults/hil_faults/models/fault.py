"""FaultCase: one scheduled fault as data (the dataclass twin of ``hil_msgs/FaultCase``).

Same fields as the message, with ``params: Mapping[str, float]`` in place of the two key/value
arrays. The instance is frozen and hashable; ``validate()`` checks it against the catalogue and
raises ``FaultError`` naming the field and the allowed values. Window, intermittency and magnitude
profile are in ``hil_faults.models.profile`` and exposed here as methods.

Validation is by range, not only finiteness, so every consumer can convert what it accepts: times
(``onset_s``, ``duration_s``, ``profile_time_s``, ``period_s``) lie in ``[0, MAX_TIME_S]``, a period
is at least ``MIN_PERIOD_S`` (one sample at the highest physics rate, 100 kHz), ``rate_hz`` at most
``MAX_RATE_HZ``; ``fault_id`` is at most ``MAX_ID_BYTES`` UTF-8 bytes (the FPGA link's limit) and
the other strings at most ``MAX_NAME_BYTES``, none with control characters. A message that echoes
a value shortens it (``shown``), so a 1 MB string never comes back as a 1 MB reason. The time
properties (``onset_ns``, ``end_ns``) clamp whatever slipped through to ``NS_NEVER`` instead of
raising, so a consumer of an unvalidated fault never dies on a conversion.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.errors import FaultError
from hil_faults.models import catalog, profile
from hil_faults.models.profile import MAX_RATE_HZ, NS_NEVER, s_to_ns

__all__ = [
    "AXIS_NAMES",
    "MAX_ID_BYTES",
    "MAX_NAME_BYTES",
    "MAX_PARAMS",
    "MAX_RATE_HZ",
    "MAX_TIME_S",
    "MIN_PERIOD_S",
    "NS_NEVER",
    "STR_FIELDS",
    "FaultCase",
    "Params",
    "axes_mask_from",
    "axes_names",
    "cut",
    "s_to_ns",
    "shown",
    "string_problem",
]

AXIS_NAMES = ("x", "y", "z")
_MAX_U64 = (1 << 64) - 1
MAX_TIME_S = 1.0e7  # largest onset/duration/period/profile time [s] (115 days; 1e16 ns fits int64)
MIN_PERIOD_S = 1.0e-5  # shortest periodic-intermittency period [s]: one sample at 100 kHz physics
MAX_ID_BYTES = 255  # fault_id: the FPGA link's length byte
MAX_NAME_BYTES = 64  # target, quantity, layer, mode, profile, intermittency, param keys
MAX_PARAMS = 32  # entries of params (every mode has fewer)
_AXES_HELP = "x=1 y=2 z=4, 0 = all axes"
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def cut(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters, ending in ``...`` when cut."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` shortened to ``limit`` characters (``...`` marks the cut)."""
    return cut(repr(value), limit)


def string_problem(value: str, max_bytes: int) -> str | None:
    """Why ``value`` is not an acceptable name (too long in UTF-8, control characters), else None."""
    try:
        n = len(value.encode("utf-8"))
    except UnicodeEncodeError:
        return "is not valid UTF-8 (lone surrogates)"
    if n > max_bytes:
        return f"{n} UTF-8 bytes; allowed: at most {max_bytes}"
    m = _CONTROL.search(value)
    if m is not None:
        return f"contains the control character {m.group()!r} at {m.start()}; allowed: printable text"
    return None


class Params(Mapping[str, float]):
    """Read-only, hashable, picklable mapping of mode parameters (keys sorted)."""

    __slots__ = ("_d", "_items")
    _d: dict[str, float]
    _items: tuple[tuple[str, float], ...]

    def __init__(self, items: Mapping[str, float] | Iterable[tuple[str, float]] = ()) -> None:
        pairs = items.items() if isinstance(items, Mapping) else items
        d: dict[str, float] = {}
        for k, v in pairs:
            if not isinstance(k, str):
                raise FaultError(f"field 'params': keys must be strings, got {shown(k)}", field="params")
            problem = string_problem(k, MAX_NAME_BYTES)
            if problem:
                raise FaultError(f"field 'params': key {shown(k)} {problem}", field="params")
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
                raise FaultError(f"field 'params.{k}': value must be a number, got {shown(v)}",
                                 field=f"params.{k}")
            try:
                d[k] = float(v)
            except OverflowError:  # a huge int
                raise FaultError(f"field 'params.{k}': {shown(v)} out of range", field=f"params.{k}") from None
            if len(d) > MAX_PARAMS:
                raise FaultError(f"field 'params': more than {MAX_PARAMS} entries", field="params")
        object.__setattr__(self, "_items", tuple(sorted(d.items())))
        object.__setattr__(self, "_d", dict(self._items))

    def __getitem__(self, key: str) -> float:
        return self._d[key]

    def __contains__(self, key: object) -> bool:
        return key in self._d

    def get(self, key: str, default: Any = None) -> Any:
        return self._d.get(key, default)

    def __iter__(self) -> Iterator[str]:
        return (k for k, _ in self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(self._items)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Mapping):
            return self._d == dict(other)
        return NotImplemented

    def __repr__(self) -> str:
        return repr(self._d)

    def __reduce__(self) -> tuple[Any, ...]:
        return (Params, (self._items,))


def axes_mask_from(axes: str | int | Iterable[str]) -> int:
    """axes_mask from 'x', 'xz', ['x', 'z'], 'all' or an int (bit0 x, bit1 y, bit2 z; 0 = all)."""
    if isinstance(axes, bool):
        raise FaultError(f"field 'axes': expected x/y/z letters or a mask, got {shown(axes)}", field="axes")
    if isinstance(axes, int):
        problem = axes_mask_problem(axes)
        if problem:
            raise FaultError(f"field 'axes_mask': {problem}", field="axes_mask")
        return axes
    letters = list(axes) if isinstance(axes, str) else [str(a) for a in axes]
    if isinstance(axes, str) and axes in ("", "all"):
        return 0
    mask = 0
    for a in letters:
        if a not in AXIS_NAMES:
            raise FaultError(f"field 'axes': unknown axis {shown(a)}; allowed: x, y, z, all", field="axes")
        mask |= 1 << AXIS_NAMES.index(a)
    return mask


def axes_mask_problem(mask: int) -> str | None:
    """Why ``mask`` is not an axes mask (0..7), in words a ros2cli user understands, else None."""
    if 0 <= mask <= 7:
        return None
    if 0 <= mask <= 255:
        return (f"{mask} has bits outside {_AXES_HELP}; allowed: 0..7 (a uint8 field: values above 255 "
                f"wrap, so {mask + 256} sent from ros2cli arrives as {mask})")
    return f"{shown(mask)} out of range for a uint8 field (0..255); allowed: 0..7 (bits {_AXES_HELP})"


def axes_names(mask: int) -> str:
    """'xyz' style name of an axes mask ('all' for 0)."""
    return "all" if mask == 0 else "".join(a for i, a in enumerate(AXIS_NAMES) if mask >> i & 1)


STR_FIELDS = ("fault_id", "target", "quantity", "layer", "mode", "profile", "intermittency")  # the text fields
_FLOAT_FIELDS = ("magnitude", "profile_time_s", "onset_s", "duration_s", "period_s", "duty", "rate_hz")
_TIME_FIELDS = ("onset_s", "duration_s", "profile_time_s", "period_s")
_RANGES: dict[str, tuple[float, float, str]] = {  # field -> (lo, hi, unit): read by validate and range_problem
    **{f: (0.0, MAX_TIME_S, "s") for f in _TIME_FIELDS},
    "duty": (0.0, 1.0, ""),
    "rate_hz": (0.0, MAX_RATE_HZ, "1/s"),
}


@dataclass(frozen=True)
class FaultCase:
    """One fault: target, layer, mode, magnitude, time window, intermittency, profile, seed.

    ``onset_s`` counts from the campaign start (sim time 0); ``duration_s = 0`` is permanent.
    Empty ``profile``/``intermittency`` mean ``step``/``none``; empty ``quantity`` means the target's
    main quantity (accel, mag, pressure, position), except for the ``temperature`` mode, where it
    means the whole die (every quantity of the target).
    """

    fault_id: str = ""
    target: str = ""
    quantity: str = ""
    axes_mask: int = 0
    layer: str = "measurement"
    mode: str = ""
    magnitude: float = 0.0
    params: Mapping[str, float] = field(default_factory=Params)
    profile: str = "step"
    profile_time_s: float = 0.0
    onset_s: float = 0.0
    duration_s: float = 0.0
    intermittency: str = "none"
    period_s: float = 0.0
    duty: float = 0.0
    rate_hz: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.params, Params):
            object.__setattr__(self, "params", Params(self.params))
        # ints (and numpy scalars) are accepted for the float fields and stored as float
        for f in _FLOAT_FIELDS:
            v = getattr(self, f)
            if isinstance(v, int | np.integer | np.floating) and not isinstance(v, bool):
                try:
                    object.__setattr__(self, f, float(v))
                except OverflowError:  # an int beyond float: refused by validate as not finite
                    object.__setattr__(self, f, math.inf if v > 0 else -math.inf)
        for f in ("axes_mask", "seed"):
            v = getattr(self, f)
            if isinstance(v, np.integer):
                object.__setattr__(self, f, int(v))

    def __hash__(self) -> int:
        h = self.__dict__.get("_hash")
        if h is None:  # computed once: faults are dict keys on hot paths
            h = hash(tuple(getattr(self, f) for f in _FIELD_NAMES))
            object.__setattr__(self, "_hash", h)
        return h

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("_hash", None)  # str hashes differ between processes: never ship a cached one
        return state

    # -- time -------------------------------------------------------------------------------
    @property
    def onset_ns(self) -> int:
        """Onset as integer sim nanoseconds (NS_NEVER for a time beyond range: never raises)."""
        return s_to_ns(self.onset_s)

    @property
    def end_ns(self) -> int | None:
        """End of the window (exclusive) in sim ns; None for a permanent fault."""
        if self.duration_s == 0.0:
            return None
        return min(self.onset_ns + s_to_ns(self.duration_s), NS_NEVER)

    def in_window(self, t_ns: ArrayLike) -> NDArray[np.bool_]:
        """onset <= t < end, ignoring intermittency. Shape (N,)."""
        return profile.window_mask(self, t_ns)

    def active(self, t_ns: ArrayLike) -> NDArray[np.bool_]:
        """Inside the window and the intermittency schedule on. Shape (N,)."""
        return profile.active_mask(self, t_ns)

    def envelope(self, t_ns: ArrayLike) -> NDArray[np.float64]:
        """Magnitude profile factor (step 1, ramp 0..1, sine -1..1) where active, else 0."""
        return profile.envelope(self, t_ns)

    def envelope_at(self, t_ns: int) -> float:
        """envelope at one time, without arrays when the profile is a plain step window."""
        t = int(t_ns)
        if t < self.onset_ns:
            return 0.0
        end = self.end_ns
        if end is not None and t >= end:
            return 0.0
        if (self.profile or "step") == "step" and (self.intermittency or "none") == "none":
            return 1.0
        return float(profile.envelope(self, [t])[0])

    def value(self, t_ns: ArrayLike, neutral: float = 0.0) -> NDArray[np.float64]:
        """neutral + (magnitude - neutral) * envelope, per sample."""
        return profile.effective_value(self, t_ns, neutral)

    def state_at(self, t_ns: int) -> str:
        """'armed' (before onset), 'active', 'inactive' (intermittently off) or 'expired'."""
        if t_ns < self.onset_ns:
            return "armed"
        end = self.end_ns
        if end is not None and t_ns >= end:
            return "expired"
        return "active" if bool(self.active([t_ns])[0]) else "inactive"

    # -- targeting ---------------------------------------------------------------------------
    def axes(self, n_axes: int) -> NDArray[np.bool_]:
        """Boolean (n_axes,) of the axes the fault acts on (axes_mask 0 = all)."""
        if self.axes_mask == 0:
            return np.ones(n_axes, dtype=bool)
        return np.array([(self.axes_mask >> i) & 1 == 1 for i in range(n_axes)], dtype=bool)

    def applies_to(self, target: str, quantity: str) -> bool:
        """True if this measurement fault acts on (target, quantity)."""
        if self.layer != "measurement" or self.target != target:
            return False
        if self.quantity == quantity:
            return True
        if self.quantity == "":
            return self.mode == "temperature" or quantity in catalog.MAIN_QUANTITIES
        return False

    def param(self, key: str) -> float:
        """A parameter with the catalogue default when absent."""
        if key in self.params:
            return self.params[key]
        try:
            return catalog.MODES[self.layer][self.mode].params[key].default
        except KeyError:
            return catalog.mode_spec(self.layer, self.mode).params[key].default  # names what is wrong

    def label(self) -> str:
        """The id, or a readable stand-in for faults without one."""
        return self.fault_id or f"{self.target}.{self.quantity or 'main'}.{self.mode}@{self.onset_s:g}"

    def with_id(self, fault_id: str) -> FaultCase:
        return dataclasses.replace(self, fault_id=fault_id)

    def replace(self, **changes: Any) -> FaultCase:
        return dataclasses.replace(self, **changes)

    # -- validation --------------------------------------------------------------------------
    def range_problem(self) -> str | None:
        """A cheap check for consumers of a fault set (no catalogue): why a field is outside what any
        consumer can convert (id length, times, period, rate, duty, axes_mask), else None."""
        if not isinstance(self.fault_id, str) or string_problem(self.fault_id, MAX_ID_BYTES):
            return f"fault_id {shown(self.fault_id, 40)}: not text of at most {MAX_ID_BYTES} UTF-8 bytes"
        for f, (lo, hi, unit) in _RANGES.items():
            v = getattr(self, f)
            if not (isinstance(v, float) and lo <= v <= hi):
                return f"{f} {shown(v)} outside [{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
        if not isinstance(self.axes_mask, int) or axes_mask_problem(self.axes_mask) is not None:
            return f"axes_mask {shown(self.axes_mask)} out of range 0..7"
        return None

    def _fail(self, fld: str, msg: str) -> FaultError:
        who = f"fault {shown(self.fault_id)}" if self.fault_id and isinstance(self.fault_id, str) else "fault"
        return FaultError(f"{who} field '{fld}': {msg}", field=fld)

    def validate(self, *, targets: Mapping[str, str] | Iterable[str] | None = None,
                 now_s: float | None = None) -> FaultCase:
        """Check every field; return self, or raise FaultError naming the field and allowed values.

        targets: known sensor instances (a mapping instance -> kind, or names whose kind is read
        from the name); None skips the target check. now_s: the current sim time when an onset
        in the past is forbidden.
        """
        for f in STR_FIELDS:
            v = getattr(self, f)
            if not isinstance(v, str):
                raise self._fail(f, f"must be a string, got {shown(v)}")
            problem = string_problem(v, MAX_ID_BYTES if f == "fault_id" else MAX_NAME_BYTES)
            if problem:
                limit = " (the FPGA link's limit)" if f == "fault_id" and "bytes" in problem else ""
                raise self._fail(f, f"{shown(v, 40)}: {problem}{limit}")
        for f in _FLOAT_FIELDS:
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
                raise self._fail(f, f"must be a number, got {shown(v)}")
            if not math.isfinite(v):
                raise self._fail(f, f"must be finite, got {v!r}")
        for f in _TIME_FIELDS:
            v = getattr(self, f)
            if v > _RANGES[f][1]:
                raise self._fail(f, f"{v:g} s out of range; allowed: [0, {_RANGES[f][1]:g}] s")
        for f in ("axes_mask", "seed"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise self._fail(f, f"must be an integer, got {shown(v)}")
        if not 0 <= self.seed <= _MAX_U64:
            raise self._fail("seed", f"{shown(self.seed)} out of range; allowed: 0..2^64-1")
        mask_problem = axes_mask_problem(int(self.axes_mask))
        if mask_problem:
            raise self._fail("axes_mask", mask_problem)
        # target and kind
        if not self.target:
            raise self._fail("target", "must name a sensor instance (e.g. imu0, gnss0)")
        kind: str | None
        if self.layer == "actuator":  # rotors, not sensor instances: checked against the airframe when flown
            if catalog.actuator_index(self.target) is None:
                raise self._fail("target", f"unknown actuator target {shown(self.target)}; allowed: "
                                 f"{catalog.ACTUATOR_TARGETS}")
            kind = None
        elif targets is not None:
            known = dict(targets) if isinstance(targets, Mapping) else {
                t: catalog.kind_of_target(t) for t in targets}
            if self.target not in known:
                raise self._fail("target", f"unknown target {shown(self.target)}; allowed: "
                                 f"{catalog.allowed(sorted(known)) or '(none known)'}")
            kind = known[self.target]
        else:
            kind = catalog.kind_of_target(self.target)
        # layer, mode
        if self.layer not in catalog.LAYERS:
            raise self._fail("layer", f"unknown layer {self.layer!r}; allowed: {catalog.allowed(catalog.LAYERS)}")
        if self.mode not in catalog.MODES[self.layer]:
            raise self._fail("mode", f"unknown fault mode {self.mode!r} for layer {self.layer!r}; "
                             f"allowed: {catalog.allowed(catalog.MODES[self.layer])}")
        spec = catalog.MODES[self.layer][self.mode]
        # quantity
        quantity = self.quantity
        if self.layer == "measurement":
            if kind is not None:
                allowed_q = catalog.SENSOR_KINDS[kind]
                if quantity and quantity not in allowed_q:
                    raise self._fail("quantity", f"quantity {quantity!r} not measured by {self.target!r} "
                                     f"({kind}); allowed: '', {catalog.allowed(allowed_q)}")
                if not quantity and self.mode != "temperature":
                    quantity = catalog.MAIN_QUANTITY[kind]
            elif quantity and quantity not in catalog.QUANTITIES:
                raise self._fail("quantity", f"unknown quantity {quantity!r}; allowed: '', "
                                 f"{catalog.allowed(catalog.QUANTITIES)}")
        else:
            if quantity:
                raise self._fail("quantity", f"must be empty for layer {self.layer!r}, got {quantity!r}")
            if self.layer == "receiver" and kind is not None and kind != "gnss":
                raise self._fail("target", f"receiver faults need a GNSS target, {self.target!r} is {kind}")
        # magnitude
        lo, hi = catalog.magnitude_range(self.layer, self.mode, quantity)
        if not lo <= self.magnitude <= hi:
            unit = catalog.magnitude_unit(self.layer, self.mode, quantity)
            raise self._fail("magnitude", f"{self.magnitude:g} out of range for mode {self.mode!r}"
                             f"{' on ' + repr(quantity) if quantity else ''}; allowed: [{lo:g}, {hi:g}] {unit}")
        # params
        for key, val in self.params.items():
            if key not in spec.params:
                names = catalog.allowed(spec.params) if spec.params else "(none)"  # keys are <= 64 bytes
                raise self._fail(f"params.{key}", f"unknown parameter {key!r} for mode {self.mode!r}; "
                                 f"allowed: {names}")
            if not math.isfinite(val):
                raise self._fail(f"params.{key}", f"must be finite, got {val!r}")
            plo, phi, punit = catalog.param_range(self.layer, self.mode, key, quantity)
            if not plo <= val <= phi:
                raise self._fail(f"params.{key}", f"{val:g} out of range; allowed: [{plo:g}, {phi:g}] {punit}")
            if spec.params[key].integer and val != int(val):
                raise self._fail(f"params.{key}", f"must be an integer, got {val:g}")
        # profile
        prof = self.profile or "step"
        if prof not in catalog.PROFILES:
            raise self._fail("profile", f"unknown profile {self.profile!r}; allowed: {catalog.allowed(catalog.PROFILES)}")
        if prof != "step" and not self.profile_time_s > 0.0:
            raise self._fail("profile_time_s", f"must be > 0 for profile {prof!r} (ramp rise time or sine "
                             f"period [s]), got {self.profile_time_s:g}")
        if self.profile_time_s < _RANGES["profile_time_s"][0]:
            raise self._fail("profile_time_s", f"must be >= 0, got {self.profile_time_s:g}")
        # window
        if self.onset_s < _RANGES["onset_s"][0]:
            raise self._fail("onset_s", f"must be >= 0 (sim time since campaign start), got {self.onset_s:g}")
        if now_s is not None and self.onset_s < now_s:
            raise self._fail("onset_s", f"{self.onset_s:g} s is in the past (now {now_s:g} s); allowed: >= now")
        if self.duration_s < _RANGES["duration_s"][0]:
            raise self._fail("duration_s", f"must be >= 0 (0 = permanent), got {self.duration_s:g}")
        # intermittency
        inter = self.intermittency or "none"
        if inter not in catalog.INTERMITTENCIES:
            raise self._fail("intermittency", f"unknown intermittency {self.intermittency!r}; allowed: "
                             f"{catalog.allowed(catalog.INTERMITTENCIES)}")
        if self.period_s < _RANGES["period_s"][0]:
            raise self._fail("period_s", f"must be >= 0, got {self.period_s:g}")
        lo, hi, _ = _RANGES["duty"]
        if not lo <= self.duty <= hi:
            raise self._fail("duty", f"{self.duty:g} out of range; allowed: ({lo:g}, {hi:g}] (0 = unset)")
        lo, hi, unit = _RANGES["rate_hz"]
        if not lo <= self.rate_hz <= hi:
            raise self._fail("rate_hz", f"{self.rate_hz:g} out of range; allowed: ({lo:g}, {hi:g}] {unit} "
                             "(0 = unset)")
        if inter == "periodic":
            if not self.period_s >= MIN_PERIOD_S:
                raise self._fail("period_s", f"{self.period_s:g} s out of range for periodic intermittency; "
                                 f"allowed: [{MIN_PERIOD_S:g}, {MAX_TIME_S:g}] s (at least one sample)")
            if not 0.0 < self.duty <= 1.0:
                raise self._fail("duty", f"{self.duty:g} out of range; allowed: (0, 1]")
        if inter == "random" and not 0.0 < self.rate_hz <= MAX_RATE_HZ:
            raise self._fail("rate_hz", f"{self.rate_hz:g} out of range for random intermittency; "
                             f"allowed: (0, {MAX_RATE_HZ:g}] 1/s")
        if spec.needs_intermittency and inter == "none":
            raise self._fail("intermittency", f"mode {self.mode!r} needs an intermittency; allowed: periodic, random")
        return self

    # -- dict form (YAML, CLI) ---------------------------------------------------------------
    def to_dict(self, *, compact: bool = True) -> dict[str, Any]:
        """Plain dict (YAML/JSON ready); compact drops fields equal to their defaults."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "params":
                v = dict(v)
            if compact and f.name not in ("target", "mode") and v == _DEFAULTS[f.name]:
                continue
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FaultCase:
        """Build from a dict (YAML mapping); FaultError names the unknown or mistyped key.

        Besides the field names it accepts ``axes`` ('x', 'xz', ['x', 'z'], 'all') for axes_mask
        and a bus line name for ``params.line`` ('miso', 'sda', ...). The result is not validated.
        """
        if not isinstance(data, Mapping):
            raise FaultError(f"fault must be a mapping, got {type(data).__name__}", field="")
        names = {f.name for f in dataclasses.fields(cls)}
        kw: dict[str, Any] = {}
        for key, val in data.items():
            if key == "axes":
                if "axes_mask" in data:
                    raise FaultError("field 'axes': give axes or axes_mask, not both", field="axes")
                kw["axes_mask"] = axes_mask_from(val)
                continue
            if key not in names:
                raise FaultError(f"field {shown(key)}: unknown fault field; allowed: axes, "
                                 f"{catalog.allowed(sorted(names))}", field=str(key)[:64])
            if key == "params":
                if val is None:
                    val = {}
                if not isinstance(val, Mapping):
                    raise FaultError("field 'params': must be a mapping of name: number", field="params")
                p = dict(val)
                if "line" in p and isinstance(p["line"], str):
                    p["line"] = float(catalog.line_code(p["line"]))
                kw["params"] = Params(p)
            elif key in STR_FIELDS:
                if val is None:
                    val = ""
                if not isinstance(val, str):
                    raise FaultError(f"field {key!r}: must be a string, got {shown(val)}", field=key)
                kw[key] = val
            elif key in _FLOAT_FIELDS:
                if isinstance(val, bool) or not isinstance(val, int | float):
                    raise FaultError(f"field {key!r}: must be a number, got {shown(val)}", field=key)
                try:
                    kw[key] = float(val)
                except OverflowError:
                    raise FaultError(f"field {key!r}: {shown(val)} out of range; allowed: finite numbers",
                                     field=key) from None
            else:  # axes_mask, seed
                if isinstance(val, bool) or not isinstance(val, int):
                    raise FaultError(f"field {key!r}: must be an integer, got {shown(val)}", field=key)
                kw[key] = val
        return cls(**kw)


_FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(FaultCase))
_DEFAULTS: dict[str, Any] = {f.name: (f.default if f.default is not dataclasses.MISSING else {})
                             for f in dataclasses.fields(FaultCase)}
