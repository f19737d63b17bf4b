"""The measurement chain of one sensor quantity, with the faults where FPGA paper eq. 26 puts them.

    truth -> dynamics (static | 2nd order eq. 12 | hysteretic ADAHRS eq. 1)
          -> C(T) (scale factor, misalignment, soft iron; eq. 6-7, 13)
          -> u* = pre.scale x C x + b(T) + pre.bias + pre.noise_gain x n + pre.extra_noise   (eq. 26)
          -> u, valid = post(t, u*)                 (drift, stuck, spike, ... of hil_faults)
          -> dead zone -> saturation -> quantisation (ADAHRS Fig. 4)

``b(T)`` is fixed + turn-on + Gauss-Markov + temperature bias, ``n`` the chain's own noise (white,
random walk, bias instability, AR). The clean twin is the same chain without faults and with the
same draws, so ``clean`` and ``faulted`` differ only where a fault acts. ``pre.temp_offset_degc``
(a temperature fault) acts through the temperature coefficients of scale and bias.

The chain runs on a fixed sample grid (``fs_hz``); every stage keeps its state, so calling
``run`` batch by batch gives the numbers of one call over the whole flight. ``faults`` is a
``hil_faults.models.measurement.MeasurementFaults`` (or anything with its ``pre``/``post``/
``labels``), or ``None``. A chain built with ``input_is_temperature=True`` reads a temperature: a
temperature fault's offset is added to its faulted input.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.models.fault import FaultCase
from hil_faults.models.measurement import MeasurementFaults, PreEffects
from hil_sensors.errors import SensorError
from hil_sensors.models.config import ChainConfig, TemperatureConfig
from hil_sensors.models.stages import (
    Bias,
    DeadZone,
    Hysteresis,
    Noise,
    Quantiser,
    Saturation,
    ScaleMisalignment,
    SecondOrderDynamics,
    chain_loop,
    fault_chain_loop,
    fault_sums_loop,
    interp_sorted,
    lag_loop,
    misalignment_matrix,
    output_stages,
    readonly_input,
)

__all__ = ["ChainOutput", "DieTemperature", "FaultsLike", "Labels", "MeasurementChain", "attach_faults",
           "measurement_faults"]

FloatArray = NDArray[np.float64]

# Placeholders for the compiled pass's unused inputs (fixed dtypes and ranks: one compiled version).
_NO_STATE = np.zeros((0, 0))
_ONE = np.ones(1)
_ZERO = np.zeros(0)
_NO_TIMES = np.zeros(1, dtype=np.int64)
_NO_TIMES.flags.writeable = False  # inputs of the pass are read-only (one compiled version)
_NO_TEMPS = np.zeros(0)
_NO_TEMPS.flags.writeable = False
_NO_ROWS = {k: np.zeros((0, k)) for k in (1, 3)}  # the fused pass's pre effects of no sample (read-only, as rows())
for _a in _NO_ROWS.values():
    _a.flags.writeable = False


class FaultsLike(Protocol):
    """What the chain needs of ``hil_faults.models.measurement.MeasurementFaults``."""

    @property
    def faults(self) -> tuple[FaultCase, ...]: ...

    def pre(self, t_ns: ArrayLike) -> PreEffects: ...

    def post(self, t_ns: ArrayLike, u_star: ArrayLike) -> tuple[FloatArray, NDArray[np.bool_]]: ...

    def labels(self, t_ns: ArrayLike) -> tuple[list[str], NDArray[np.bool_]]: ...


@dataclass(frozen=True)
class Labels:
    """Which faults act on which samples: ``active (F, N)`` for ``fault_ids (F,)`` / ``modes (F,)``."""

    fault_ids: tuple[str, ...]
    modes: tuple[str, ...]
    active: NDArray[np.bool_]

    @classmethod
    def none(cls, n: int) -> Labels:
        return cls((), (), np.zeros((0, n), dtype=bool))

    def __len__(self) -> int:
        return int(self.active.shape[1])

    def at(self, i: int) -> tuple[list[str], list[str]]:
        """``(fault_ids, modes)`` acting on sample ``i``."""
        on = self.active[:, i]
        return ([f for f, a in zip(self.fault_ids, on, strict=True) if a],
                [m for m, a in zip(self.modes, on, strict=True) if a])

    def take(self, index: Any) -> Labels:
        """The labels of a subset of samples (``index`` into the sample axis)."""
        return Labels(self.fault_ids, self.modes, self.active[:, index])

    @classmethod
    def merge(cls, parts: list[Labels]) -> Labels:
        """Union over quantities on the same samples (a fault listed once)."""
        n = len(parts[0]) if parts else 0
        ids: list[str] = []
        modes: list[str] = []
        rows: list[NDArray[np.bool_]] = []
        if not any(p.active.any() for p in parts):  # no fault acts on these samples (the usual batch)
            for p in parts:
                for fid, mode in zip(p.fault_ids, p.modes, strict=True):
                    if fid not in ids:
                        ids.append(fid)
                        modes.append(mode)
            return cls(tuple(ids), tuple(modes), np.zeros((len(ids), n), dtype=bool))
        for p in parts:
            for fid, mode, row in zip(p.fault_ids, p.modes, p.active, strict=True):
                if fid in ids:
                    j = ids.index(fid)
                    rows[j] = rows[j] | row
                else:
                    ids.append(fid)
                    modes.append(mode)
                    rows.append(row.copy())
        active = np.array(rows, dtype=bool).reshape(len(ids), n)
        return cls(tuple(ids), tuple(modes), active)

    @classmethod
    def concat(cls, parts: list[Labels]) -> Labels:
        """Join labels of consecutive batches (fault lists may differ between batches)."""
        ids: list[str] = []
        modes: list[str] = []
        for p in parts:
            for fid, mode in zip(p.fault_ids, p.modes, strict=True):
                if fid not in ids:
                    ids.append(fid)
                    modes.append(mode)
        total = sum(len(p) for p in parts)
        active = np.zeros((len(ids), total), dtype=bool)
        col = 0
        for p in parts:
            for fid, row in zip(p.fault_ids, p.active, strict=True):
                active[ids.index(fid), col:col + len(p)] = row
            col += len(p)
        return cls(tuple(ids), tuple(modes), active)

    def equals(self, other: Labels) -> bool:
        """Same faults acting on the same samples (rows for faults that never act are ignored)."""
        def act(lab: Labels) -> dict[str, bytes]:
            return {f: np.packbits(r).tobytes() for f, r in zip(lab.fault_ids, lab.active, strict=True) if r.any()}
        return len(self) == len(other) and act(self) == act(other)


@dataclass(frozen=True)
class ChainOutput:
    """One batch through the chain: ``clean``/``faulted`` ``(N, k)``, ``valid (N,)``, labels."""

    clean: FloatArray
    faulted: FloatArray
    valid: NDArray[np.bool_]
    temp_offset_degc: FloatArray
    labels: Labels


def fault_labels(faults: FaultsLike | None, t_ns: NDArray[np.int64]) -> Labels:
    """Labels of a fault set at ``t_ns`` (modes looked up from the fault list)."""
    if faults is None:
        return Labels.none(t_ns.shape[0])
    ids, active = faults.labels(t_ns)
    modes = getattr(faults, "label_modes", None)  # MeasurementFaults: the modes in the ids' order, kept
    if modes is None or len(modes) != len(ids):
        by_id = {f.label(): f.mode for f in getattr(faults, "faults", ())}
        modes = tuple(by_id.get(i, "") for i in ids)
    a = np.asarray(active, dtype=bool)
    return Labels(tuple(ids), modes, a if a.shape == (len(ids), t_ns.shape[0]) else a.reshape(len(ids), t_ns.shape[0]))


# Full scale handed to MeasurementFaults (short/open/garbage) when the chain itself does not saturate.
_FALLBACK_FULL_SCALE = {"accel": 16 * 9.80665, "gyro": 2000 * math.pi / 180, "mag": 1.6e-3, "pressure": 1.2e5,
                        "temperature": 150.0, "position": 1.0e7, "velocity": 1000.0}


def measurement_faults(faults: Iterable[FaultCase], target: str, quantity: str, n_axes: int,
                       full_scale: ArrayLike | None = None) -> FaultsLike | None:
    """A ``MeasurementFaults`` for (target, quantity), or None when no fault in ``faults`` aims at it."""
    mine = [f for f in faults if f.applies_to(target, quantity)]
    if not mine:
        return None
    fs = np.broadcast_to(np.asarray(_FALLBACK_FULL_SCALE[quantity] if full_scale is None else full_scale, float),
                         (n_axes,)).copy()
    fs[~np.isfinite(fs)] = _FALLBACK_FULL_SCALE[quantity]
    return MeasurementFaults(mine, target, quantity, n_axes, fs)


def attach_faults(chain: MeasurementChain, faults: Iterable[FaultCase], target: str) -> None:
    """Give ``chain`` the faults in ``faults`` aimed at (target, its quantity); swap live if it has some."""
    cur = chain.faults
    if cur is not None and hasattr(cur, "set_faults"):
        cur.set_faults(faults)
        return
    span = np.maximum(np.abs(chain.cfg.full_scale_low), np.abs(chain.cfg.full_scale_high))
    chain.set_faults(measurement_faults(faults, target, chain.cfg.quantity, chain.n_axes, span))


class MeasurementChain:
    """The chain of one quantity on a fixed sample grid (see the module docstring).

    ``rng`` seeds the chain's random stages (one spawned stream per stage), so two chains built
    from equal generators produce equal numbers.
    """

    def __init__(
        self,
        cfg: ChainConfig,
        fs_hz: float,
        rng: np.random.Generator,
        faults: FaultsLike | None = None,
        input_is_temperature: bool = False,
    ) -> None:
        if not (fs_hz > 0 and math.isfinite(fs_hz)):
            raise SensorError(f"fs_hz: must be > 0, got {fs_hz}")
        self.cfg = cfg
        self.fs_hz = float(fs_hz)
        k = cfg.n_axes
        self.n_axes = k
        dyn = cfg.dynamics
        self._dynamics: SecondOrderDynamics | Hysteresis
        self._delay: SecondOrderDynamics | None = None
        if dyn.model == "hysteretic":
            self._dynamics = Hysteresis(fs_hz, k, dyn.mass, dyn.damping, dyn.stiffness_linear,
                                        dyn.stiffness_cubic, dyn.stiffness_quintic, dyn.input_gain)
            if dyn.delay_s > 0:
                self._delay = SecondOrderDynamics(fs_hz, k, None, 1.0, dyn.delay_s)
        elif dyn.model == "second_order":
            self._dynamics = SecondOrderDynamics(fs_hz, k, dyn.natural_frequency_hz, dyn.damping_ratio, dyn.delay_s)
        elif dyn.model == "static":
            self._dynamics = SecondOrderDynamics(fs_hz, k, None, 1.0, dyn.delay_s)
        else:
            raise SensorError(f"dynamics.model: unknown {dyn.model!r}; allowed: ['static', 'second_order', 'hysteretic']")
        c = misalignment_matrix(cfg.scale_factor, cfg.misalignment_rad if k == 3 else None)
        if cfg.soft_iron is not None:
            c = c @ np.asarray(cfg.soft_iron, dtype=float)
        self._scale = ScaleMisalignment(c, cfg.scale_temp_coeff_per_k, cfg.scale_reference_temp_degc)
        bias_rng, noise_rng = rng.spawn(2)
        self._bias = Bias(fs_hz, k, bias_rng, cfg.bias_fixed, cfg.bias_turn_on_sigma, cfg.bias_gm_sigma,
                          cfg.bias_gm_tau_s, cfg.bias_temp_coeff_per_k, cfg.bias_reference_temp_degc)
        self._noise = Noise(fs_hz, k, noise_rng, cfg.noise_density, cfg.random_walk, cfg.bias_instability,
                            cfg.bias_instability_tau_min_s, cfg.bias_instability_tau_max_s,
                            ar=None if cfg.ar is None else cfg.ar.as_kwargs())
        self._dead = DeadZone(cfg.threshold, k)
        self._sat = Saturation(cfg.full_scale_low, cfg.full_scale_high, k)
        self._quant = Quantiser(cfg.lsb, k)
        self._pass_lsb = self._quant.lsb if self._quant.enabled else np.ones_like(self._quant.lsb)  # the pass's LSB
        self.faults = faults
        self.input_is_temperature = bool(input_is_temperature)
        if self.input_is_temperature and not (getattr(self._dynamics, "passthrough", False) and self._delay is None):
            raise SensorError("a temperature-reading chain must have static dynamics without delay")
        self._last_t: int | None = None

    @property
    def turn_on_bias(self) -> FloatArray:
        """The run-to-run bias drawn for this instance ``(k,)`` [SU]."""
        return self._bias.turn_on.copy()

    @property
    def uses_temperature(self) -> bool:
        return self._scale.temperature_dependent or self._bias.temperature_dependent

    def set_faults(self, faults: FaultsLike | None) -> None:
        self.faults = faults

    def _front(self, t: NDArray[np.int64], ts: NDArray[np.int64], xs: FloatArray, resample: bool,
               tt: NDArray[np.int64] | None, temps: FloatArray | None, resample_t: bool,
               nz: FloatArray, keep: bool, fault: _FusedFaults | None = None, clean_buf: FloatArray | None = None
               ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Dynamics, ``C(T)``, bias, noise and the tail in one compiled pass (:func:`stages.chain_loop`):
        ``(clean (n, k), y (n, k), temp (n,), b (n, k))``; ``y``, ``temp``, ``b`` (``Bias.random_part``)
        only with ``keep`` (else empty). With ``fault`` the pass also writes the faulted ``u*`` (or its
        tail) into ``fault.faulted`` (see :class:`_FusedFaults`). ``clean`` is written into ``clean_buf`` when
        given (C-contiguous ``(n, k)``), else into a new array. The bias stage moves on by ``n`` samples."""
        n, k = t.shape[0], self.n_axes
        if k not in (1, 3):
            raise SensorError(f"n_axes: the compiled chain takes 1 or 3 axes, got {k}")
        sc, bi = self._scale, self._bias
        filt: SecondOrderDynamics | None = None
        if isinstance(self._dynamics, SecondOrderDynamics) and self._delay is None:
            filt = None if self._dynamics.passthrough else self._dynamics
        else:  # the hysteretic transducer (and its delay stage) runs on its own, the rest in the pass
            y = self._dynamics.apply(interp_sorted(t, ts, xs) if resample else xs)
            if self._delay is not None:
                y = self._delay.apply(y)
            ts, xs, resample = t, np.ascontiguousarray(y), False
        zi, fb, fa = _NO_STATE, _ONE, _ONE
        if filt is not None and n:
            x0 = None if filt.has_state else (interp_sorted(t[:1], ts, xs)[0] if resample else xs[0])
            zi = filt.filter_state(x0)
            fb, fa = filt.taps_b, filt.taps_a
        use_temp = temps is not None and self.uses_temperature
        if temps is None or tt is None:
            tt, temps, resample_t = _NO_TIMES, _NO_TEMPS, False
        y_out = np.empty((n, k)) if keep else _NO_STATE
        b_out = np.empty((n, k)) if keep else _NO_STATE
        temp_out = np.empty(n) if keep and use_temp else _ZERO
        win = bi.gm_window(n) if n else None
        bbuf, bd, bn0, bj0 = win if win is not None else (_NO_STATE, 1, 0, 0)
        dead, sat, quant = self._dead, self._sat, self._quant
        lsb = self._pass_lsb
        fz = fault if fault is not None else _NO_FAULTS
        clean = chain_loop(readonly_input(t, np.int64), readonly_input(ts, np.int64), readonly_input(xs), resample,
                           readonly_input(tt, np.int64), readonly_input(temps), resample_t, use_temp, fb, fa, zi,
                           filt is not None,
                           not (sc.identity and not sc.temperature_dependent), sc.matrix, sc.temp_coeff,
                           sc.reference_temp_degc, sc.temperature_dependent, bi.constant, win is not None, bbuf,
                           bd, bn0, bj0, bi.temp_coeff, bi.reference_temp_degc, bi.temperature_dependent, nz,
                           dead.threshold, sat.low, sat.high, lsb, dead.enabled, quant.enabled, y_out, temp_out,
                           b_out, keep, fault is not None, fz.p0, fz.p1, fz.scale, fz.bias, fz.gain, fz.extra,
                           fz.faulted, fz.tail, fz.last, fz.apart, np.empty((n, k)) if clean_buf is None else clean_buf)
        bi.skip(n)
        return clean, y_out, temp_out, b_out

    def _fault_chain(self, y: FloatArray, temp: FloatArray | None, b: FloatArray, pre: PreEffects,
                     nz: FloatArray) -> FloatArray:
        """``u*`` of :meth:`_fault_sums` with ``yf = scale.apply(y, temp)``, ``bf = b + bias.temperature_part(temp)``
        (no temperature offset), the scale and bias stages included in the same compiled pass."""
        sc, bi = self._scale, self._bias
        zero = np.zeros(0)
        use_ts = sc.temperature_dependent
        use_tb = bi.temperature_dependent
        use_c = not (sc.identity and not use_ts)
        dts = temp - sc.reference_temp_degc if use_ts and temp is not None else zero
        dtb = temp - bi.reference_temp_degc if use_tb and temp is not None else zero
        shape = nz.shape

        def full(a: Any) -> FloatArray:
            return np.broadcast_to(np.asarray(a, dtype=np.float64), shape)

        return fault_chain_loop(np.ascontiguousarray(y), use_c, sc.matrix, sc.temp_coeff, dts, use_ts, full(b),
                                bi.temp_coeff, dtb, use_tb, full(pre.scale), full(pre.bias), full(pre.noise_gain),
                                full(nz), full(pre.extra_noise))

    def _fault_sums(self, yf: FloatArray, bf: FloatArray, pre: PreEffects, nz: FloatArray) -> FloatArray:
        """``pre.scale * yf + bf + pre.bias + pre.noise_gain * nz + pre.extra_noise`` in one compiled pass,
        element by element the same operations as that numpy expression."""
        shape = nz.shape

        def full(a: Any) -> FloatArray:
            return np.broadcast_to(np.asarray(a, dtype=np.float64), shape)

        return fault_sums_loop(full(yf), full(bf), full(pre.scale), full(pre.bias), full(pre.noise_gain), full(nz),
                               full(pre.extra_noise))

    def _output(self, u: FloatArray) -> FloatArray:
        return output_stages(u, self._dead, self._sat, self._quant)

    def _check_times(self, t_ns: ArrayLike) -> NDArray[np.int64]:
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t_ns, dtype=np.int64)))
        if t.shape[0] and self._last_t is not None and t[0] <= self._last_t:
            raise SensorError(f"t_ns: must keep increasing across calls, got {int(t[0])} after {self._last_t}")
        if t.shape[0]:
            self._last_t = int(t[-1])
        return t

    def run(self, x: ArrayLike, t_ns: ArrayLike, temp_degc: ArrayLike | None = None) -> ChainOutput:
        """Push ``x (N, k)`` sampled at ``t_ns (N,)`` (on the chain's grid) through the chain.

        ``temp_degc (N,)`` is the die temperature (needed when a temperature coefficient is set).
        """
        x = np.asarray(x, dtype=float)
        n = np.atleast_1d(np.asarray(t_ns)).shape[0]
        if x.ndim != 2 or x.shape != (n, self.n_axes):
            raise SensorError(f"x: expected shape ({n}, {self.n_axes}) for {n} times, got {x.shape}")
        temp = None if temp_degc is None else np.ascontiguousarray(np.asarray(temp_degc, dtype=float).reshape(n))
        t = self._check_times(t_ns)
        return self._run(t, t, np.ascontiguousarray(x), False, None if temp is None else t, temp, False)

    def run_resampled(self, t_src: ArrayLike, x_src: ArrayLike, t_ns: ArrayLike, temp_t_ns: ArrayLike | None = None,
                      temp_src: ArrayLike | None = None, clean_out: FloatArray | None = None) -> ChainOutput:
        """:meth:`run` of ``x_src (M, k)`` at sorted ``t_src (M,)`` linearly interpolated to ``t_ns (N,)``, with the
        die temperature ``temp_src`` at sorted ``temp_t_ns`` likewise (:func:`stages.interp_sorted`: ends held, a
        source time returned exactly), the interpolation inside the chain's compiled pass: the numbers of
        ``run(interp_sorted(t_ns, t_src, x_src), t_ns, interp_sorted(t_ns, temp_t_ns, temp_src))``.

        ``clean_out``: a C-contiguous float64 ``(N, k)`` array the clean output is written into (and handed
        back as ``clean``), e.g. a view of one block holding several outputs (see ``ImuModel.measure``)."""
        ts = np.ascontiguousarray(np.asarray(t_src, dtype=np.int64)).reshape(-1)
        xs = np.ascontiguousarray(np.asarray(x_src, dtype=np.float64))
        if xs.ndim != 2 or xs.shape != (ts.shape[0], self.n_axes) or ts.shape[0] == 0:
            raise SensorError(f"x_src: expected shape (M, {self.n_axes}) with M = len(t_src) > 0, got {xs.shape} "
                              f"for {ts.shape[0]} source times")
        tt = temps = None
        if temp_src is not None:
            if temp_t_ns is None:
                raise SensorError("temp_t_ns: give the times of temp_src")
            tt = np.ascontiguousarray(np.asarray(temp_t_ns, dtype=np.int64)).reshape(-1)
            temps = np.ascontiguousarray(np.asarray(temp_src, dtype=np.float64)).reshape(-1)
            if tt.shape != temps.shape or tt.shape[0] == 0:
                raise SensorError(f"temp_src: expected one value per temp_t_ns time (> 0), got {temps.shape} "
                                  f"for {tt.shape}")
        n = np.atleast_1d(np.asarray(t_ns)).shape[0]
        if clean_out is not None and not (isinstance(clean_out, np.ndarray) and clean_out.dtype == np.float64
                                          and clean_out.shape == (n, self.n_axes) and clean_out.flags.c_contiguous
                                          and clean_out.flags.writeable):
            raise SensorError(f"clean_out: expected a writeable C-contiguous float64 ({n}, {self.n_axes}) array")
        t = self._check_times(t_ns)
        return self._run(t, ts, xs, True, tt, temps, True, clean_out)

    def _run(self, t: NDArray[np.int64], ts: NDArray[np.int64], xs: FloatArray, resample: bool,
             tt: NDArray[np.int64] | None, temps: FloatArray | None, resample_t: bool,
             clean_buf: FloatArray | None = None) -> ChainOutput:
        n = t.shape[0]
        if temps is None and self.uses_temperature:
            raise SensorError(f"temp_degc: the {self.cfg.quantity} chain has temperature coefficients, give the die temperature")
        nz = self._noise.draw(n)
        if self.faults is None:
            clean, _, _, _ = self._front(t, ts, xs, resample, tt, temps, resample_t, nz, keep=False, clean_buf=clean_buf)
            return ChainOutput(clean, clean, np.ones(n, dtype=bool), np.zeros(n), Labels.none(n))
        untouched = getattr(self.faults, "untouched", None)
        if untouched is not None and n and untouched(int(t[0]), int(t[-1])):  # no fault near the batch
            return self._run_fused(t, ts, xs, resample, tt, temps, resample_t, nz, 0, 0, None, True, clean_buf)
        window = getattr(self.faults, "pre_window", None)
        quiet = getattr(self.faults, "quiet", None)
        if window is not None and quiet is not None:
            p0, p1, part = window(t)
            if not np.asarray(part.temp_offset_degc).any():  # (NaN counts as non-zero, as != 0.0)
                return self._run_fused(t, ts, xs, resample, tt, temps, resample_t, nz, p0, p1, part, bool(quiet(t)),
                                       clean_buf)
        clean_out, y, temp_kept, b = self._front(t, ts, xs, resample, tt, temps, resample_t, nz, keep=True,
                                                 clean_buf=clean_buf)
        temp = temp_kept if self.uses_temperature else None  # only the temperature coefficients read it
        pre = self.faults.pre(t)  # with a temperature offset (rare): the whole batch's effects
        offset = np.asarray(pre.temp_offset_degc, dtype=float).reshape(n)
        if not np.any(offset != 0.0):
            u_star = self._fault_chain(y, temp, b, pre, nz)
        else:
            yf = self._scale.apply(y, temp)
            bf = b + self._bias.temperature_part(temp) if self._bias.temperature_dependent else b  # type: ignore[operator, arg-type]
            tf = None if temp is None else temp + offset
            y_in = y + offset[:, None] if self.input_is_temperature else y
            if self.input_is_temperature or (tf is not None and self._scale.temperature_dependent):
                yf = self._scale.apply(y_in, tf)
            if tf is not None and self._bias.temperature_dependent:
                bf = b + self._bias.temperature_part(tf)
            # u* = pre.scale yf + bf + pre.bias + pre.noise_gain nz + pre.extra_noise
            u_star = self._fault_sums(yf, bf, pre, nz)
        u, valid = self.faults.post(t, u_star)
        return ChainOutput(clean_out, self._output(np.asarray(u, dtype=float)),
                           np.asarray(valid, dtype=bool).reshape(n), offset, fault_labels(self.faults, t))

    def _run_fused(self, t: NDArray[np.int64], ts: NDArray[np.int64], xs: FloatArray, resample: bool,
                   tt: NDArray[np.int64] | None, temps: FloatArray | None, resample_t: bool, nz: FloatArray,
                   p0: int, p1: int, part: Any, quiet: bool, clean_buf: FloatArray | None = None) -> ChainOutput:
        """The faulted chain without a temperature offset: ``u*`` in the clean chain's pass with the pre
        effects of samples ``[p0, p1)`` only (neutral elsewhere), and with no post-stage fault acting
        (``quiet``) the tail in that pass too and no post pass over the batch."""
        assert self.faults is not None
        n, k = t.shape[0], self.n_axes

        def rows(a: Any) -> FloatArray:
            return readonly_input(np.broadcast_to(np.asarray(a, dtype=np.float64), (p1 - p0, k)))

        if p1 == p0:  # no pre-stage fault in the batch: no rows (the read-only empties of _NO_ROWS)
            sc = bi = ga = ex = _NO_ROWS[k]
        else:
            sc, bi, ga, ex = rows(part.scale), rows(part.bias), rows(part.noise_gain), rows(part.extra_noise)
        fused = _FusedFaults(p0, p1, sc, bi, ga, ex, np.empty((n, k)), quiet, np.empty(k), np.zeros(1, dtype=np.int64))
        clean_out, _, _, _ = self._front(t, ts, xs, resample, tt, temps, resample_t, nz, keep=False, fault=fused,
                                         clean_buf=clean_buf)
        if quiet:
            self.faults.skip_post(t, fused.last)  # type: ignore[attr-defined]
            # no fault touched the batch and no value was computed apart: the clean batch itself
            same = p0 == p1 and int(fused.apart[0]) == 0
            out, valid = (clean_out if same else fused.faulted), np.ones(n, dtype=bool)
        else:
            u, valid = self.faults.post(t, fused.faulted)
            out = self._output(np.asarray(u, dtype=float))
        return ChainOutput(clean_out, out, np.asarray(valid, dtype=bool).reshape(n), np.zeros(n),
                           fault_labels(self.faults, t))


class _FusedFaults(NamedTuple):
    """The compiled pass's fault inputs: pre effects ``(p1 - p0, k)`` of samples ``[p0, p1)``, the
    output ``faulted (n, k)`` (``u*``, or its tail with ``tail``), ``last (k,)`` (the last ``u*`` row) and
    ``apart (1,)`` (samples outside ``[p0, p1)`` whose faulted value was computed apart from the clean one)."""

    p0: int
    p1: int
    scale: FloatArray
    bias: FloatArray
    gain: FloatArray
    extra: FloatArray
    faulted: FloatArray
    tail: bool
    last: FloatArray
    apart: NDArray[np.int64]


_NO_FAULTS = _FusedFaults(0, 0, _NO_STATE, _NO_STATE, _NO_STATE, _NO_STATE, _NO_STATE, False, _ZERO,
                          np.zeros(1, dtype=np.int64))


class DieTemperature:
    """Die temperature: first-order lag (``time_constant_s``) to ambient + self-heating.

    Exact step for any sample spacing (``y += (1 - exp(-dt / tau)) (u - y)``); starts in
    equilibrium at the first ambient sample. The reading adds white noise (own stream) and the LSB;
    ``true`` (for the temperature coefficients) has neither.
    """

    def __init__(self, cfg: TemperatureConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self._state: tuple[int, float] | None = None
        self._rng = rng

    def true(self, ambient_degc: ArrayLike, t_ns: ArrayLike) -> FloatArray:
        """Die temperature ``(N,)`` for ambient ``(N,)`` at increasing times ``t_ns (N,)`` (stateful)."""
        u = np.asarray(ambient_degc, dtype=float).reshape(-1) + self.cfg.self_heating_k
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        if u.size == 0:
            return u.copy()
        if self.cfg.time_constant_s <= 0:
            return u.copy()
        t0, y0 = self._state if self._state is not None else (int(t[0]), float(u[0]))
        y = lag_loop(np.ascontiguousarray(u), np.ascontiguousarray(t), float(self.cfg.time_constant_s), y0, t0)
        self._state = (int(t[-1]), float(y[-1]))
        return y

    def reading(self, true_degc: FloatArray) -> FloatArray:
        """What the chip reports: noise (drawn for every sample, stateful stream) and LSB."""
        y = true_degc
        if self.cfg.noise_degc > 0:
            y = y + self.cfg.noise_degc * self._rng.standard_normal(y.shape[0])
        if self.cfg.lsb_degc > 0:
            y = np.rint(y / self.cfg.lsb_degc) * self.cfg.lsb_degc
        return y
