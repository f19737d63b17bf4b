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


def _key(f: FaultCase, use: str) -> int:
    return profile.stream_key(f.seed, use, f.layer, f.mode, f.target, f.quantity, f.onset_ns)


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
        self._last_t: int | None = None
        self._stage_last_in: dict[str, FloatArray] = {}
        self._hist_t = np.zeros(0, dtype=np.int64)
        self._hist_u = np.zeros((0, n_axes))
        self._fstate: dict[FaultCase, dict[str, object]] = {}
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
        self._faults = tuple(mine)
        self._fstate = {f: self._fstate.get(f, {}) for f in mine}

    def reset(self) -> None:
        """Forget the carried state (a new run)."""
        self._last_t = None
        self._stage_last_in.clear()
        self._hist_t = np.zeros(0, dtype=np.int64)
        self._hist_u = np.zeros((0, self.n_axes))
        self._fstate = {f: {} for f in self._faults}

    def _of(self, *modes: str) -> list[FaultCase]:
        return [f for f in self._faults if f.mode in modes]

    # -- pre stage (stateless) -------------------------------------------------------------
    def pre(self, t_ns: ArrayLike) -> PreEffects:
        """Pre-stage effects at the sample times t_ns (N,)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        n, k = t.shape[0], self.n_axes
        scale = np.ones((n, k))
        bias = np.zeros((n, k))
        gain = np.ones((n, k))
        extra = np.zeros((n, k))
        temp = np.zeros(n)
        for f in self._of(*PRE_MODES):
            env = f.envelope(t)
            if not env.any():
                continue
            ax = f.axes(k)
            if f.mode == "scale":
                scale[:, ax] *= (1.0 + (f.magnitude - 1.0) * env)[:, None]
            elif f.mode == "bias":
                bias[:, ax] += (f.magnitude * env)[:, None]
            elif f.mode == "noise":
                gain[:, ax] *= (1.0 + (f.magnitude - 1.0) * env)[:, None]
                std = f.param("std")
                if std > 0.0:
                    z = profile.standard_normal(_key(f, "noise"), t, k)
                    extra[:, ax] += (std * env)[:, None] * z[:, ax]
            elif f.mode == "vibration":
                freq = f.param("freq_hz")
                phase = 2.0 * np.pi * profile.uniform01(_key(f, "vib"), [0], k)[0]
                t_s = t.astype(np.float64) * 1e-9
                wave = np.sin(2.0 * np.pi * freq * t_s[:, None] + phase[None, :])
                extra[:, ax] += (f.magnitude * env)[:, None] * wave[:, ax]
            else:  # temperature ramp from onset
                since_s = (t - f.onset_ns).astype(np.float64) * 1e-9
                rise = f.magnitude * env * since_s
                cap = f.param("max_delta_degc")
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
        if np.any(np.diff(t) < 0):
            raise FaultError("field 't_ns': sample times must be non-decreasing", field="t_ns")
        if self._last_t is not None and t[0] < self._last_t:
            raise FaultError(f"field 't_ns': batch starts at {int(t[0])} ns, before the previous batch "
                             f"ended ({self._last_t} ns); call reset() for a new run", field="t_ns")
        self._delay_line(t, u)
        acts = {f: f.active(t) for f in self._faults}
        for mode in POST_ORDER:
            faults = self._of(mode)
            last_in = self._stage_last_in.get(mode, u[0])
            self._stage_last_in[mode] = u[-1].copy()
            if mode == "delayed" or not faults:
                continue  # delayed is applied by _delay_line
            x_in = u.copy()
            for f in faults:
                a = acts[f]
                if not a.any() and mode not in ("spike", "stuck"):
                    continue
                ax = f.axes(k)
                if mode == "drift":
                    since_s = (t - f.onset_ns).astype(np.float64) * 1e-9
                    u[:, ax] += (f.magnitude * f.envelope(t) * since_s)[:, None]
                elif mode == "wrong":
                    since_s = (t - f.onset_ns).astype(np.float64) * 1e-9
                    env = f.envelope(t)
                    u[:, ax] += ((f.magnitude + f.param("rate_per_s") * since_s) * env)[:, None]
                elif mode == "spike":
                    pulse = self._spike_pulses(f, t, a)
                    u[np.ix_(pulse, ax)] += (f.magnitude * f.envelope(t)[pulse])[:, None]
                elif mode == "garbage":
                    r = 2.0 * profile.uniform01(_key(f, "garbage"), t, k) - 1.0
                    g = r * (f.param("range_fs") * self.full_scale)[None, :]
                    u[np.ix_(a, ax)] = g[np.ix_(a, ax)]
                elif mode == "stuck":
                    held = self._stuck_values(f, a, x_in, last_in)
                    u[np.ix_(a, ax)] = held[np.ix_(a, ax)]
                elif mode == "null":
                    u[np.ix_(a, ax)] = 0.0
                else:  # short, open: element at a rail / at the open level
                    level = f.param("rail") if mode == "short" else f.param("level_fs")
                    u[np.ix_(a, ax)] = (level * self.full_scale)[None, ax]
        for f in self._of(*VALID_MODES):
            a = acts[f]
            if f.mode == "slow":
                valid &= self._slow_keep(f, t, a)
            else:
                valid &= ~a
        self._last_t = int(t[-1])
        return u, valid

    def _delay_line(self, t: NDArray[np.int64], u: FloatArray) -> None:
        """Apply 'delayed' in place on u and keep the history the delays need."""
        delayed = self._of("delayed")
        if not delayed:
            self._hist_t = np.zeros(0, dtype=np.int64)
            self._hist_u = np.zeros((0, self.n_axes))
            return
        ht = np.concatenate([self._hist_t, t])
        hu = np.concatenate([self._hist_u, u])
        for f in delayed:
            a = f.active(t)
            if not a.any():
                continue
            d_ns = np.rint(f.value(t) * 1e9).astype(np.int64)
            idx = np.searchsorted(ht, t - d_ns, side="right") - 1
            idx = np.clip(idx, 0, None)  # before any history: the oldest sample known
            ax = f.axes(self.n_axes)
            u[np.ix_(a, ax)] = hu[idx][np.ix_(a, ax)]
        max_d = max(abs(f.magnitude) for f in delayed)
        keep_from = int(t[-1]) - int(np.ceil(max_d * 1e9))
        i0 = max(int(np.searchsorted(ht, keep_from, side="right")) - 1, 0)
        self._hist_t, self._hist_u = ht[i0:].copy(), hu[i0:].copy()

    def _spike_pulses(self, f: FaultCase, t: NDArray[np.int64], a: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Samples carrying a spike: ``samples`` samples from each activation (and train period)."""
        st = self._fstate[f]
        n = t.shape[0]
        width = int(f.param("samples"))
        period_ns = int(round(f.param("train_period_s") * 1e9))
        prev_a = np.concatenate([[bool(st.get("prev_active", False))], a[:-1]])
        start = a & ~prev_a
        if period_ns > 0:
            pidx = np.maximum(t - f.onset_ns, 0) // period_ns
            prev_p = np.concatenate([[int(st.get("prev_period", -1))], pidx[:-1]])
            start |= a & (pidx != prev_p)
            st["prev_period"] = int(pidx[-1])
        pulse = np.zeros(n, dtype=bool)
        remaining = int(st.get("remaining", 0))
        if remaining > 0:
            pulse[:remaining] = True
        carry = max(remaining - n, 0)
        for s in np.flatnonzero(start):
            pulse[s:s + width] = True
            carry = max(carry, s + width - n)
        pulse &= a
        st["remaining"] = carry
        st["prev_active"] = bool(a[-1])
        return pulse

    def _stuck_values(self, f: FaultCase, a: NDArray[np.bool_], x: FloatArray,
                      last_in: FloatArray) -> FloatArray:
        """Held values (N, k): the stage input of the sample before each activation."""
        st = self._fstate[f]
        n = x.shape[0]
        prev_x = np.concatenate([last_in[None, :], x[:-1]])
        prev_a = np.concatenate([[bool(st.get("prev_active", False))], a[:-1]])
        start = a & ~prev_a
        idx = np.maximum.accumulate(np.where(start, np.arange(n), -1))
        held = prev_x[np.clip(idx, 0, None)]
        carried = st.get("held")
        if carried is not None:
            held[idx < 0] = carried
        if a[-1]:
            st["held"] = held[-1].copy()
        else:
            st["held"] = None
        st["prev_active"] = bool(a[-1])
        return held

    def _slow_keep(self, f: FaultCase, t: NDArray[np.int64], a: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Keep one sample in `divisor` while active, counting from each activation."""
        st = self._fstate[f]
        n = t.shape[0]
        prev_a = np.concatenate([[bool(st.get("prev_active", False))], a[:-1]])
        start = a & ~prev_a
        # running count of active samples since the last activation start
        cum = np.cumsum(a)
        base_idx = np.maximum.accumulate(np.where(start, np.arange(n), -1))
        cum_before = np.where(base_idx >= 0, cum[np.clip(base_idx, 0, None)] - 1, 0)
        offset = np.where(base_idx >= 0, 0, int(st.get("count", 0)))
        c = cum - cum_before - 1 + offset  # 0-based index of the sample in its activation
        d = np.maximum(f.value(t, neutral=1.0), 1.0)
        keep = (c == 0) | (np.floor(c / d) > np.floor((c - 1) / d))
        if a[-1]:
            st["count"] = int(c[-1]) + 1
        else:
            st["count"] = 0
        st["prev_active"] = bool(a[-1])
        return np.where(a, keep, True)

    # -- labels ---------------------------------------------------------------------------
    def labels(self, t_ns: ArrayLike) -> tuple[list[str], NDArray[np.bool_]]:
        """(fault ids, active (F, N) bool): which faults act on each sample time."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        ids = [f.label() for f in self._faults]
        if not self._faults:
            return ids, np.zeros((0, t.shape[0]), dtype=bool)
        return ids, np.stack([f.active(t) for f in self._faults])
