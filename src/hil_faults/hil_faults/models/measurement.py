"""Measurement faults of one sensor quantity (FPGA paper eq. 18-22 and 26, ADAHRS Table 3).

The sensor chain (hil_sensors) calls ``pre`` and ``post`` around its noise sum, eq. 26:

    u*(t) = pre.scale x (S u(t)) + b + pre.bias + pre.noise_gain x n(t) + pre.extra_noise
    u(t), valid = post(t, u*(t))          then saturation and quantisation

Composition when several faults overlap on one axis and sample:

- ``pre``: scale factors multiply (eq. 18), biases add (eq. 19), noise gains multiply and added
  noise processes add (eq. 21), temperature offsets add (they act through the temperature
  coefficients of the chain).
- ``post``: stages run in this fixed order, each on the output of the previous one, so a later
  stage overrides an earlier one on the axes it touches:
  ``delayed -> drift -> wrong -> spike -> garbage -> stuck -> null -> short -> open``
  (time shift first, then additive faults, then replacements from the mildest to the physical
  element faults). Within one stage, faults run in (onset, id) order.
- validity: ``off`` and ``intermittent`` drop every sample in their active time, ``slow`` keeps one
  sample in ``magnitude``; several validity faults AND together.

State carried between batches (so a split batch gives the same result as one): the last stage
inputs (stuck value), the delay line, spike and slow counters. Times must not go backwards between
calls. Random values (added noise, garbage, vibration phase) are pure functions of
``(seed, t_ns, axis)`` (``hil_faults.models.profile``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.errors import FaultError
from hil_faults.models import catalog, profile
from hil_faults.models.fault import FaultCase

__all__ = ["POST_ORDER", "PRE_MODES", "VALID_MODES", "MeasurementFaults", "PreEffects"]

FloatArray = NDArray[np.float64]

PRE_MODES: tuple[str, ...] = ("scale", "bias", "noise", "vibration", "temperature")
POST_ORDER: tuple[str, ...] = ("delayed", "drift", "wrong", "spike", "garbage", "stuck", "null", "short",
                               "open")
VALID_MODES: tuple[str, ...] = ("off", "intermittent", "slow")


@dataclass(frozen=True)
class PreEffects:
    """Pre-stage effects for N samples of a k-axis quantity (neutral values when no fault)."""

    scale: FloatArray  # (N, k) multiplies the scaled truth; 1 = none
    bias: FloatArray  # (N, k) added [quantity unit]
    noise_gain: FloatArray  # (N, k) multiplies the chain's own noise; 1 = none
    extra_noise: FloatArray  # (N, k) added noise process [quantity unit]
    temp_offset_degc: FloatArray  # (N,) added to the die temperature [degC]


def _frozen(a: FloatArray) -> FloatArray:
    a.flags.writeable = False
    return a


def _key(f: FaultCase, use: str) -> int:
    return profile.stream_key(f.seed, use, f.layer, f.mode, f.target, f.quantity, f.onset_ns)


_NO_END = np.iinfo(np.int64).max
_STAGE = {m: i for i, m in enumerate(POST_ORDER)}


def _times(t_ns: ArrayLike) -> NDArray[np.int64]:
    """``t_ns`` as a 1-D int64 array (itself when it is one: the chain hands its times over so, per call)."""
    if type(t_ns) is np.ndarray and t_ns.dtype == np.int64 and t_ns.ndim == 1:
        return t_ns
    return np.atleast_1d(np.asarray(t_ns, dtype=np.int64))


def _unsorted(t: NDArray[np.int64]) -> bool:
    """True when the times ``t (N,)`` go backwards somewhere."""
    return t.shape[0] > 1 and bool((t[1:] < t[:-1]).any())


@dataclass(slots=True, eq=False)
class _Prep:
    """A fault with everything the hot path needs precomputed, and its carried state."""

    f: FaultCase
    mode: str
    onset: int
    end: int
    simple: bool  # step profile, no intermittency: active is the window alone
    ax: NDArray[np.bool_]  # (k,)
    mag: float
    p: dict[str, float]  # every parameter, defaults filled in
    st: dict[str, object]
    key: int  # counter-based random stream of this fault (noise, garbage, vibration phase)

    @classmethod
    def of(cls, f: FaultCase, n_axes: int, st: dict[str, object] | None) -> _Prep:
        spec = catalog.MODES["measurement"][f.mode]
        params = {k: (f.params[k] if k in f.params else v.default) for k, v in spec.params.items()}
        end = f.end_ns
        simple = (f.profile or "step") == "step" and (f.intermittency or "none") == "none"
        return cls(f, f.mode, f.onset_ns, _NO_END if end is None else end, simple, f.axes(n_axes),
                   float(f.magnitude), params, st if st is not None else {}, _key(f, f.mode))

    def outside(self, t: NDArray[np.int64]) -> bool:
        """True when the whole batch lies outside the window (nothing to compute)."""
        return bool(t[-1] < self.onset or t[0] >= self.end)

    def idle(self) -> None:
        """Carried state after a batch with the fault inactive throughout."""
        self.st["prev_active"] = False
        self.st["remaining"] = 0
        self.st["held"] = None
        self.st["count"] = 0
        self.st.pop("prev_period", None)

    def active(self, t: NDArray[np.int64]) -> NDArray[np.bool_]:
        if self.simple:
            return (t >= self.onset) & (t < self.end)
        return self.f.active(t)

    def env(self, t: NDArray[np.int64], a: NDArray[np.bool_]) -> NDArray[np.float64]:
        return a.astype(np.float64) if self.simple else self.f.envelope(t)


class MeasurementFaults:
    """The measurement faults acting on one quantity of one sensor instance.

    faults: any FaultCase list (those not aimed at (target, quantity) are ignored); n_axes: k;
    full_scale: scalar or (k,) full-scale value [quantity unit] for short, open and garbage.
    """

    def __init__(self, faults: Iterable[FaultCase], target: str, quantity: str, n_axes: int,
                 full_scale: float | ArrayLike) -> None:
        if quantity not in catalog.QUANTITIES:
            raise FaultError(f"field 'quantity': unknown quantity {quantity!r}; allowed: "
                             f"{catalog.allowed(catalog.QUANTITIES)}", field="quantity")
        if not isinstance(n_axes, int) or n_axes < 1:
            raise FaultError(f"field 'n_axes': must be a positive integer, got {n_axes!r}", field="n_axes")
        fs = np.broadcast_to(np.asarray(full_scale, dtype=np.float64), (n_axes,)).copy()
        if not np.all(np.isfinite(fs)) or np.any(fs <= 0.0):
            raise FaultError(f"field 'full_scale': must be finite and > 0, got {full_scale!r}",
                             field="full_scale")
        self.target = target
        self.quantity = quantity
        self.n_axes = n_axes
        self.full_scale = fs
        self._faults: tuple[FaultCase, ...] = ()
        self._preps: list[_Prep] = []
        self._pre: list[_Prep] = []
        self._post: list[tuple[str, list[_Prep]]] = []
        self._valid: list[_Prep] = []
        self._delayed: list[_Prep] = []
        self._ids: tuple[str, ...] = ()
        self._modes: tuple[str, ...] = ()
        k = n_axes
        self._neutral = PreEffects(_frozen(np.ones((0, k))), _frozen(np.zeros((0, k))), _frozen(np.ones((0, k))),
                                   _frozen(np.zeros((0, k))), _frozen(np.zeros(0)))
        self._last_t: int | None = None
        self._stuck_last_in: FloatArray | None = None
        self._hist_t = np.zeros(0, dtype=np.int64)
        self._hist_u = np.zeros((0, n_axes))
        self.set_faults(faults)

    # -- fault list ----------------------------------------------------------------------
    @property
    def faults(self) -> tuple[FaultCase, ...]:
        """The faults acting on this quantity, in (onset, id) order."""
        return self._faults

    def set_faults(self, faults: Iterable[FaultCase]) -> None:
        """Swap the fault list live; per-fault state survives for faults still in the list."""
        mine = [f for f in faults if f.applies_to(self.target, self.quantity)
                and f.mode in catalog.MODES["measurement"]]
        mine.sort(key=lambda f: (f.onset_ns, f.label()))
        old = {p.f: p.st for p in self._preps}
        self._faults = tuple(mine)
        self._preps = [_Prep.of(f, self.n_axes, old.get(f)) for f in mine]
        self._pre = [p for p in self._preps if p.mode in PRE_MODES]
        self._post = [(m, [p for p in self._preps if p.mode == m]) for m in POST_ORDER]
        self._post = [(m, ps) for m, ps in self._post if ps and m != "delayed"]
        self._delayed = [p for p in self._preps if p.mode == "delayed"]
        self._valid = [p for p in self._preps if p.mode in VALID_MODES]
        self._ids = tuple(f.label() for f in mine)
        self._modes = tuple(f.mode for f in mine)
        self._spans = tuple((p.onset, p.end) for p in self._preps)

    def _meets(self, t0: int, t1: int) -> bool:
        """True when some fault's window ``[onset, end)`` meets the span ``[t0, t1]`` (Python ints)."""
        return any(t1 >= on and t0 < end for on, end in self._spans)

    def untouched(self, t0: int, t1: int) -> bool:
        """True when no fault's window meets a batch spanning ``[t0, t1]`` ns and no delay line runs: then
        :meth:`pre_window` is ``(0, 0, neutral)``, :meth:`quiet` holds and :meth:`labels` are all False
        (the chain's fast path for the batches between faults, most of a flight)."""
        return not self._delayed and not self._meets(t0, t1)

    @property
    def label_modes(self) -> tuple[str, ...]:
        """The mode of each fault id :meth:`labels` returns, in its order."""
        return self._modes

    def reset(self) -> None:
        """Forget the carried state (a new run)."""
        self._last_t = None
        self._stuck_last_in = None
        self._hist_t = np.zeros(0, dtype=np.int64)
        self._hist_u = np.zeros((0, self.n_axes))
        for p in self._preps:
            p.st.clear()

    # -- pre stage (stateless) -------------------------------------------------------------
    def pre(self, t_ns: ArrayLike) -> PreEffects:
        """Pre-stage effects at the sample times t_ns (N,)."""
        t = _times(t_ns)
        n, k = t.shape[0], self.n_axes
        if _unsorted(t):  # the window search needs sorted times
            return self._pre_effects(t)
        i0, i1, part = self.pre_window(t)
        if i0 == 0 and i1 == n:
            return part
        scale = np.ones((n, k))
        bias = np.zeros((n, k))
        gain = np.ones((n, k))
        extra = np.zeros((n, k))
        temp = np.zeros(n)
        scale[i0:i1] = part.scale
        bias[i0:i1] = part.bias
        gain[i0:i1] = part.noise_gain
        extra[i0:i1] = part.extra_noise
        temp[i0:i1] = part.temp_offset_degc
        return PreEffects(scale, bias, gain, extra, temp)

    def pre_window(self, t_ns: ArrayLike) -> tuple[int, int, PreEffects]:
        """``(i0, i1, effects of t_ns[i0:i1])`` for sorted t_ns (N,): outside ``[i0, i1)`` no pre-stage
        fault is in its window, so the effects there are the neutral values (scale and gain 1, the rest 0).
        ``pre(t)`` is these effects with the neutral values around them (the same numbers: every effect
        is a function of the sample time alone). With no pre-stage fault in the span: ``(0, 0, e)``, ``e``
        the neutral effects of no sample (shared, read-only)."""
        t = _times(t_ns)
        n = t.shape[0]
        if _unsorted(t):
            raise FaultError("field 't_ns': sample times must be non-decreasing", field="t_ns")
        lo, hi = n, 0
        for p in self._pre:
            if n and not p.outside(t):
                lo = min(lo, int(np.searchsorted(t, p.onset, side="left")))
                hi = max(hi, n if p.end == _NO_END else int(np.searchsorted(t, p.end, side="left")))
        if lo >= hi:
            return 0, 0, self._neutral
        return lo, hi, self._pre_effects(t[lo:hi])

    def _pre_effects(self, t: NDArray[np.int64]) -> PreEffects:
        n, k = t.shape[0], self.n_axes
        scale = np.ones((n, k))
        bias = np.zeros((n, k))
        gain = np.ones((n, k))
        extra = np.zeros((n, k))
        temp = np.zeros(n)
        if n == 0:
            return PreEffects(scale, bias, gain, extra, temp)
        for p in self._pre:
            if p.outside(t):
                continue
            a = p.active(t)
            if not a.any():
                continue
            env = p.env(t, a)
            ax = p.ax
            if p.mode == "scale":
                scale[:, ax] *= (1.0 + (p.mag - 1.0) * env)[:, None]
            elif p.mode == "bias":
                bias[:, ax] += (p.mag * env)[:, None]
            elif p.mode == "noise":
                gain[:, ax] *= (1.0 + (p.mag - 1.0) * env)[:, None]
                std = p.p["std"]
                if std > 0.0:
                    z = profile.standard_normal(p.key, t, k)
                    extra[:, ax] += (std * env)[:, None] * z[:, ax]
            elif p.mode == "vibration":
                phase = 2.0 * np.pi * profile.uniform01(p.key, [0], k)[0]
                t_s = t.astype(np.float64) * 1e-9
                wave = np.sin(2.0 * np.pi * p.p["freq_hz"] * t_s[:, None] + phase[None, :])
                extra[:, ax] += (p.mag * env)[:, None] * wave[:, ax]
            else:  # temperature ramp from onset
                since_s = (t - p.onset).astype(np.float64) * 1e-9
                rise = p.mag * env * since_s
                cap = p.p["max_delta_degc"]
                if cap > 0.0:
                    rise = np.clip(rise, -cap, cap)
                temp += rise
        return PreEffects(scale, bias, gain, extra, temp)

    # -- post stage (stateful) -------------------------------------------------------------
    def post(self, t_ns: ArrayLike, u_star: ArrayLike) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Post-stage faults on u* (N, k) at t_ns (N,): returns (u (N, k), valid (N,) bool)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        n, k = t.shape[0], self.n_axes
        u = np.array(u_star, dtype=np.float64, copy=True).reshape(n, k)
        valid = np.ones(n, dtype=bool)
        if n == 0:
            return u, valid
        if n > 1 and np.any(t[1:] < t[:-1]):
            raise FaultError("field 't_ns': sample times must be non-decreasing", field="t_ns")
        if self._last_t is not None and t[0] < self._last_t:
            raise FaultError(f"field 't_ns': batch starts at {int(t[0])} ns, before the previous batch "
                             f"ended ({self._last_t} ns); call reset() for a new run", field="t_ns")
        self._last_t = int(t[-1])
        if self._delayed:
            self._delay_line(t, u)
        fs = self.full_scale
        recorded = False  # the stuck stage's input of the last sample, kept even without stuck faults
        for mode, preps in self._post:
            if not recorded and _STAGE[mode] >= _STAGE["stuck"]:
                x_in = u.copy()
                last_in = self._stuck_last_in if self._stuck_last_in is not None else x_in[0]
                self._stuck_last_in = x_in[-1].copy()
                recorded = True
            for p in preps:
                if p.outside(t):
                    p.idle()
                    continue
                a = p.active(t)
                if mode == "stuck":
                    held = self._stuck_values(p, a, x_in, last_in)
                    np.copyto(u, held, where=a[:, None] & p.ax[None, :])
                    continue
                if mode == "spike":
                    pulse = self._spike_pulses(p, t, a)
                    if pulse.any():
                        val = (p.mag * p.env(t, a))[:, None]
                        np.add(u, val, out=u, where=pulse[:, None] & p.ax[None, :])
                    continue
                if not a.any():
                    continue
                sel = a[:, None] & p.ax[None, :]
                if mode == "drift":
                    since_s = (t - p.onset).astype(np.float64) * 1e-9
                    np.add(u, (p.mag * p.env(t, a) * since_s)[:, None], out=u, where=sel)
                elif mode == "wrong":
                    since_s = (t - p.onset).astype(np.float64) * 1e-9
                    val = (p.mag + p.p["rate_per_s"] * since_s) * p.env(t, a)
                    np.add(u, val[:, None], out=u, where=sel)
                elif mode == "garbage":
                    r = 2.0 * profile.uniform01(p.key, t, k) - 1.0
                    np.copyto(u, r * (p.p["range_fs"] * fs)[None, :], where=sel)
                elif mode == "null":
                    np.copyto(u, 0.0, where=sel)
                else:  # short, open: element at a rail / at the open level
                    level = p.p["rail"] if mode == "short" else p.p["level_fs"]
                    np.copyto(u, (level * fs)[None, :], where=sel)
        if not recorded:
            self._stuck_last_in = u[-1].copy()
        for p in self._valid:
            if p.outside(t):
                p.idle()
                continue
            a = p.active(t)
            if p.mode == "slow":
                valid &= self._slow_keep(p, t, a)
            else:
                valid &= ~a
        return u, valid

    def quiet(self, t_ns: ArrayLike) -> bool:
        """True when ``post(t_ns, u)`` returns ``u`` unchanged with every sample valid, whatever ``u``: no
        delay line and no post-stage or validity fault in its window during the batch."""
        t = _times(t_ns)
        if self._delayed or t.shape[0] == 0:
            return not self._delayed
        return all(p.outside(t) for _, ps in self._post for p in ps) and all(p.outside(t) for p in self._valid)

    def skip_post(self, t_ns: ArrayLike, u_last: ArrayLike) -> None:
        """For a :meth:`quiet` batch: the checks of :meth:`post` and the state it carries on, given only the
        last row ``u_last (k,)`` of ``u*`` (``post`` would return ``u*`` itself and all valid)."""
        t = _times(t_ns)
        if t.shape[0] == 0:
            return
        if _unsorted(t):
            raise FaultError("field 't_ns': sample times must be non-decreasing", field="t_ns")
        if self._last_t is not None and t[0] < self._last_t:
            raise FaultError(f"field 't_ns': batch starts at {int(t[0])} ns, before the previous batch "
                             f"ended ({self._last_t} ns); call reset() for a new run", field="t_ns")
        if (self._delayed or self._meets(int(t[0]), int(t[-1]))) and not self.quiet(t):
            raise FaultError("skip_post: a post-stage fault acts in this batch; call post()", field="t_ns")
        self._last_t = int(t[-1])
        for _, preps in self._post:
            for p in preps:
                p.idle()
        for p in self._valid:
            p.idle()
        last = np.array(u_last, dtype=np.float64)
        if last.shape != (self.n_axes,):
            last = last.reshape(self.n_axes)
        self._stuck_last_in = last

    def _delay_line(self, t: NDArray[np.int64], u: FloatArray) -> None:
        """Apply 'delayed' in place on u and keep the history the delays need."""
        ht = np.concatenate([self._hist_t, t])
        hu = np.concatenate([self._hist_u, u])
        for p in self._delayed:
            if p.outside(t):
                continue
            a = p.active(t)
            if not a.any():
                continue
            d_ns = np.rint(p.mag * p.env(t, a) * 1e9).astype(np.int64)
            idx = np.searchsorted(ht, t - d_ns, side="right") - 1
            idx = np.clip(idx, 0, None)  # before any history: the oldest sample known
            np.copyto(u, hu[idx], where=a[:, None] & p.ax[None, :])
        max_d = max(abs(p.mag) for p in self._delayed)
        keep_from = int(t[-1]) - int(np.ceil(max_d * 1e9))
        i0 = max(int(np.searchsorted(ht, keep_from, side="right")) - 1, 0)
        self._hist_t, self._hist_u = ht[i0:].copy(), hu[i0:].copy()

    @staticmethod
    def _spike_pulses(p: _Prep, t: NDArray[np.int64], a: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Samples carrying a spike: ``samples`` samples from each activation (and train period)."""
        st = p.st
        n = t.shape[0]
        width = int(p.p["samples"])
        period_ns = int(round(p.p["train_period_s"] * 1e9))
        prev_a = np.empty(n, dtype=bool)
        prev_a[0] = bool(st.get("prev_active", False))
        prev_a[1:] = a[:-1]
        start = a & ~prev_a
        if period_ns > 0:
            pidx = np.maximum(t - p.onset, 0) // period_ns
            prev_p = np.empty(n, dtype=np.int64)
            prev_p[0] = int(st.get("prev_period", -1))  # type: ignore[call-overload]
            prev_p[1:] = pidx[:-1]
            start |= a & (pidx != prev_p)
            st["prev_period"] = int(pidx[-1])
        remaining = int(st.get("remaining", 0))  # type: ignore[call-overload]
        st["prev_active"] = bool(a[-1])
        if remaining == 0 and not start.any():
            st["remaining"] = 0
            return np.zeros(n, dtype=bool)
        # a spike lasts `samples` consecutive active samples and ends early when the fault switches off
        run_end = np.empty(n, dtype=np.int64)  # index of the first inactive sample at or after i
        inactive = np.flatnonzero(~a)
        run_end[:] = n
        if inactive.size:
            run_end = inactive[np.minimum(np.searchsorted(inactive, np.arange(n)), inactive.size - 1)]
            run_end = np.where(np.arange(n) > inactive[-1], n, run_end)
        pulse = np.zeros(n, dtype=bool)
        carry = 0
        if remaining > 0:
            stop = min(remaining, int(run_end[0]))
            pulse[:stop] = True
            if run_end[0] == n:
                carry = max(remaining - n, 0)
        for s0 in np.flatnonzero(start):
            stop = min(s0 + width, int(run_end[s0]))
            pulse[s0:stop] = True
            carry = max(carry, s0 + width - n) if run_end[s0] == n else carry
        st["remaining"] = carry
        return pulse

    @staticmethod
    def _stuck_values(p: _Prep, a: NDArray[np.bool_], x: FloatArray, last_in: FloatArray) -> FloatArray:
        """Held values (N, k): the stage input of the sample before each activation."""
        st = p.st
        n = x.shape[0]
        was = bool(st.get("prev_active", False))
        st["prev_active"] = bool(a[-1])
        if not a.any():
            st["held"] = None
            return x
        prev_x = np.concatenate([last_in[None, :], x[:-1]])
        prev_a = np.concatenate([[was], a[:-1]])
        start = a & ~prev_a
        idx = np.maximum.accumulate(np.where(start, np.arange(n), -1))
        held = prev_x[np.clip(idx, 0, None)]
        carried = st.get("held")
        if carried is not None:
            held[idx < 0] = carried
        st["held"] = held[-1].copy() if a[-1] else None
        return held

    @staticmethod
    def _slow_keep(p: _Prep, t: NDArray[np.int64], a: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Keep one sample in `divisor` while active, counting from each activation."""
        st = p.st
        n = t.shape[0]
        was = bool(st.get("prev_active", False))
        st["prev_active"] = bool(a[-1])
        if not a.any():
            st["count"] = 0
            return np.ones(n, dtype=bool)
        prev_a = np.concatenate([[was], a[:-1]])
        start = a & ~prev_a
        # running count of active samples since the last activation start
        cum = np.cumsum(a)
        base_idx = np.maximum.accumulate(np.where(start, np.arange(n), -1))
        cum_before = np.where(base_idx >= 0, cum[np.clip(base_idx, 0, None)] - 1, 0)
        offset = np.where(base_idx >= 0, 0, int(st.get("count", 0)))  # type: ignore[call-overload]
        c = cum - cum_before - 1 + offset  # 0-based index of the sample in its activation
        d = np.maximum(1.0 + (p.mag - 1.0) * p.env(t, a), 1.0)
        keep = (c == 0) | (np.floor(c / d) > np.floor((c - 1) / d))
        st["count"] = int(c[-1]) + 1 if a[-1] else 0
        return np.where(a, keep, True)

    # -- labels ---------------------------------------------------------------------------
    def labels(self, t_ns: ArrayLike) -> tuple[list[str], NDArray[np.bool_]]:
        """(fault ids, active (F, N) bool): which faults act on each sample time (ids: the
        :attr:`label_modes` order)."""
        t = _times(t_ns)
        n = t.shape[0]
        ids = list(self._ids)
        active = np.zeros((len(self._preps), n), dtype=bool)
        ordered = not _unsorted(t)
        if n == 0 or (ordered and not self._meets(int(t[0]), int(t[-1]))):
            return ids, active
        for row, p in zip(active, self._preps, strict=True):
            if n == 0 or (ordered and p.outside(t)):
                continue
            if p.simple and ordered:  # the window is one run of samples
                row[np.searchsorted(t, p.onset, side="left"):np.searchsorted(t, p.end, side="left")] = True
            else:
                row[:] = p.f.active(t)
        return ids, active
