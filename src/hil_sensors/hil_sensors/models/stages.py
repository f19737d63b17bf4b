"""Composable stages of the sensor measurement chain (ADAHRS paper Fig. 4, FPGA paper eq. 6-12).

Every stage works on a batch ``x (N, k)`` (N samples in time, k axes) on the stage's fixed sample
grid (rate ``fs_hz``) and carries its state from one batch to the next: filter memories (the
``zi`` of :func:`scipy.signal.lfilter` / :func:`scipy.signal.sosfilt`), Gauss-Markov states and a
random stream of its own (one ``numpy.random.Generator`` per random stage). Random numbers are drawn
in bulk per batch, in the same order whatever the batching, so a stage fed sample by sample gives
the same numbers as the same stage fed the whole flight at once.

Slow random processes (Gauss-Markov bias, bias instability, rate random walk, AR noise fitted at a
lower rate) run on a decimated grid of their own and are linearly interpolated to the stage grid
(:class:`SlowGrid`), so their cost does not grow with the chip rate.

Stages: :class:`SecondOrderDynamics` (eq. 12 with delay), :class:`Hysteresis` (Wang-Willatzen,
ADAHRS eq. 1), :class:`ScaleMisalignment` (C matrix of eq. 6-7, 13 with a temperature coefficient
of scale), :class:`Bias` (fixed, turn-on, Gauss-Markov eq. 9-10, temperature coefficient),
:class:`Noise` (white eq. 8, random walk, bias instability, AR background noise ADAHRS eq. 7 with
its high-pass filter, Table 2), :class:`DeadZone`, :class:`Saturation`, :class:`Quantiser`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from hil_sensors.errors import SensorError
from hil_sensors.models.normal import NormalStream

__all__ = [
    "ArNoise",
    "Bias",
    "DeadZone",
    "Hysteresis",
    "Noise",
    "Quantiser",
    "Saturation",
    "ScaleMisalignment",
    "SecondOrderDynamics",
    "SlowGrid",
    "flicker_gm_bank",
    "interp_sorted",
    "readonly_input",
    "chain_loop",
    "fault_chain_loop",
    "fault_sums_loop",
    "lag_loop",
    "misalignment_matrix",
    "output_stages",
    "slow_decimation",
]

FloatArray = NDArray[np.float64]

# Rate at which a slow process is evaluated, in samples per correlation time of its fastest part.
SLOW_SAMPLES_PER_TAU = 50.0
# Poles per decade of the Gauss-Markov bank that approximates flicker (bias instability) noise.
FLICKER_POLES_PER_DECADE = 2.0


def _axes(value: ArrayLike, n_axes: int, name: str) -> FloatArray:
    """Broadcast a scalar or a ``(k,)`` parameter to ``(k,)`` floats, naming the field on error."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n_axes, float(arr))
    if arr.shape != (n_axes,):
        raise SensorError(f"{name}: expected a scalar or {n_axes} values, got shape {arr.shape}")
    return arr.copy()


def _check_batch(x: ArrayLike, n_axes: int, name: str = "x") -> FloatArray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != n_axes:
        raise SensorError(f"{name}: expected an (N, {n_axes}) batch, got shape {arr.shape}")
    return arr


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (value > 0.0 and math.isfinite(value)):
        raise SensorError(f"{name}: must be a finite number > 0, got {value}")
    return value


def slow_decimation(fs_hz: float, tau_min_s: float) -> int:
    """Decimation factor of the slow grid for a process whose fastest time constant is ``tau_min_s``."""
    slow_rate_hz = SLOW_SAMPLES_PER_TAU / tau_min_s
    return max(1, int(math.floor(fs_hz / slow_rate_hz)))


class SlowGrid:
    """A random process on a decimated grid, read on the fast grid by linear interpolation.

    ``advance(m)`` returns the next ``m`` samples ``(m, k)`` of the slow process (its own state and
    stream). The fast sample ``i`` reads ``slow[i // D]`` and ``slow[i // D + 1]``; the grid only
    ever asks ``advance`` for samples in order, so the result does not depend on the batching.
    """

    def __init__(self, decimation: int, advance: Callable[[int], FloatArray]) -> None:
        if decimation < 1:
            raise SensorError(f"decimation: must be >= 1, got {decimation}")
        self.decimation = int(decimation)
        self._advance = advance
        self._buf = np.asarray(advance(1), dtype=float)
        self._j0 = 0
        self._n = 0

    def take(self, n: int) -> FloatArray:
        """The next ``n`` fast-grid samples ``(n, k)``."""
        if n <= 0:
            return np.zeros((0, self._buf.shape[1]))
        out = np.empty((n, self._buf.shape[1]))
        self._read(n, out, _EMPTY, 0)
        return out

    def add_to(self, out: FloatArray) -> None:
        """``out += take(len(out))`` in one pass, without the temporary (the same numbers)."""
        if out.shape[0] > 0:
            self._read(out.shape[0], out, _EMPTY, 1)

    def take_plus(self, n: int, constant: FloatArray) -> FloatArray:
        """``take(n) + constant`` (``(k,)``) in one pass (the same numbers as ``out = take(n); out += c``)."""
        if n <= 0:
            return np.zeros((0, self._buf.shape[1]))
        out = np.empty((n, self._buf.shape[1]))
        self._read(n, out, np.ascontiguousarray(constant, dtype=np.float64), 2)
        return out

    def window(self, n: int) -> tuple[FloatArray, int, int]:
        """``(buf, n0, j0)`` for the next ``n > 0`` fast samples: the slow samples ``buf (J, k)``
        (C-contiguous, slow index ``j0`` first) they read, and the fast index ``n0`` of the first.
        A compiled pass reads them as :func:`_slow_read_kernel` does; :meth:`skip` then moves on."""
        d = self.decimation
        j_last = (self._n + n - 1) // d
        lookahead = 1 if d > 1 else 0
        need = j_last + lookahead + 1 - (self._j0 + self._buf.shape[0])
        if need > 0:
            self._buf = np.vstack([self._buf, self._advance(need)])
        self._buf = np.ascontiguousarray(self._buf)
        return self._buf, self._n, self._j0

    def skip(self, n: int) -> None:
        """Move past ``n > 0`` fast samples read through :meth:`window`."""
        j_last = (self._n + n - 1) // self.decimation
        self._buf = self._buf[j_last - self._j0:]
        self._j0 = j_last
        self._n += n

    def _read(self, n: int, out: FloatArray, constant: FloatArray, mode: int) -> None:
        # slow[j] + ((i - j D) / D) (slow[j+1] - slow[j]) with j = i // D: integer positions, so each
        # sample's arithmetic is the same whatever the batching
        buf, n0, j0 = self.window(n)
        _slow_read_loop(n0, n, self.decimation, j0, buf, out, constant, mode)
        self.skip(n)


class _GaussMarkovBank:
    """Independent first-order Gauss-Markov processes, exact discretisation (eq. 9-10).

    ``x[j+1] = phi x[j] + sigma sqrt(1 - phi^2) w[j]`` with ``phi = exp(-dt / tau)``; the first
    sample is drawn from the stationary distribution, so the variance is ``sigma^2`` from the start.
    Columns are processes; ``advance(m)`` draws ``(m, n_proc)`` normals in one call.
    """

    def __init__(self, sigma: FloatArray, tau_s: FloatArray, dt_s: float, rng: np.random.Generator) -> None:
        self._sigma = np.asarray(sigma, dtype=float)
        self._phi = np.exp(-dt_s / np.asarray(tau_s, dtype=float))
        self._gain = self._sigma * np.sqrt(1.0 - self._phi**2)
        self._rng = rng
        self._x: FloatArray | None = None

    def advance(self, m: int) -> FloatArray:
        out = np.empty((m, self._sigma.size))
        start = 0
        if self._x is None:
            self._x = self._sigma * self._rng.standard_normal(self._sigma.size)
            out[0] = self._x
            start = 1
        if m > start:
            w = self._rng.standard_normal((m - start, self._sigma.size)) * self._gain
            for c in range(self._sigma.size):
                y, _ = signal.lfilter([1.0], [1.0, -self._phi[c]], w[:, c], zi=[self._phi[c] * self._x[c]])
                out[start:, c] = y
            self._x = out[-1].copy()
        return out


def flicker_gm_bank(b: float, tau_min_s: float, tau_max_s: float) -> tuple[FloatArray, FloatArray]:
    """Gauss-Markov bank ``(sigma (M,), tau_s (M,))`` approximating flicker noise of instability ``b``.

    Target: two-sided PSD ``b^2 / (2 pi f)`` between ``1 / (2 pi tau_max)`` and ``1 / (2 pi tau_min)``
    (IEEE Std 952 convention, Allan deviation floor ``sqrt(2 ln 2 / pi) b = 0.664 b``). With time
    constants spaced ``Delta = ln(10) / FLICKER_POLES_PER_DECADE`` apart in ``ln tau``, the sum of
    Lorentzians ``2 q tau / (1 + (2 pi f tau)^2)`` integrates to ``q / (2 Delta f)``; so each
    process gets variance ``q = Delta b^2 / pi``.
    """
    if not 0.0 < tau_min_s < tau_max_s:
        raise SensorError(f"bias instability band: need 0 < tau_min_s < tau_max_s, got {tau_min_s}, {tau_max_s}")
    decades = math.log10(tau_max_s / tau_min_s)
    m = max(2, int(math.ceil(decades * FLICKER_POLES_PER_DECADE)) + 1)
    tau = np.logspace(math.log10(tau_min_s), math.log10(tau_max_s), m)
    delta = math.log(tau[1] / tau[0])
    q = delta * b * b / math.pi
    return np.full(m, math.sqrt(q)), tau


@functools.lru_cache(maxsize=256)
def _zoh_cached(wn: float, xi: float, fs_hz: float) -> tuple[FloatArray, FloatArray]:
    num, den, _ = signal.cont2discrete(([wn * wn], [1.0, 2.0 * xi * wn, wn * wn]), 1.0 / fs_hz, "zoh")
    num, den = np.array(num, dtype=float), np.array(den, dtype=float)
    num.setflags(write=False)
    den.setflags(write=False)
    return num, den


def _zoh_second_order(wn: float, xi: float, fs_hz: float) -> tuple[FloatArray, FloatArray]:
    """ZOH discretisation of ``wn^2 / (s^2 + 2 xi wn s + wn^2)`` (``num, den``), cached per (wn, xi, fs).

    ``cont2discrete`` goes through a matrix exponential whose LAPACK/BLAS call wakes OpenBLAS's
    worker threads, which then spin for ~0.1 s of CPU: every chain with 2nd-order dynamics paid it.
    """
    num, den = _zoh_cached(float(wn), float(xi), float(fs_hz))
    return num.copy(), den.copy()


class SecondOrderDynamics:
    """Probe/transducer dynamics of eq. 12: ``wn^2 / (s^2 + 2 xi wn s + wn^2) e^(-tau s)``.

    Discretised by zero-order hold at ``fs_hz`` (unit DC gain); the delay is an integer number of
    samples plus a linear-interpolation fractional part, folded into the same ``lfilter``. With
    ``natural_frequency_hz=None`` the stage is static (delay only; a pure pass-through at zero
    delay). The filter starts in steady state at the first input sample (no start-up transient).
    """

    def __init__(
        self,
        fs_hz: float,
        n_axes: int,
        natural_frequency_hz: float | None = None,
        damping_ratio: float = 1.0,
        delay_s: float = 0.0,
    ) -> None:
        self.fs_hz = _positive(fs_hz, "fs_hz")
        self.n_axes = int(n_axes)
        if delay_s < 0.0 or not math.isfinite(delay_s):
            raise SensorError(f"delay_s: must be >= 0, got {delay_s}")
        d = delay_s * self.fs_hz
        m = int(math.floor(d + 1e-9))
        f = max(0.0, d - m)
        b_delay = np.zeros(m + 2)
        b_delay[m] = 1.0 - f
        b_delay[m + 1] = f
        b_delay = np.trim_zeros(b_delay, "b")
        if natural_frequency_hz is None:
            b, a = b_delay, np.array([1.0])
        else:
            wn = 2.0 * math.pi * _positive(natural_frequency_hz, "natural_frequency_hz")
            xi = _positive(damping_ratio, "damping_ratio")
            num, den = _zoh_second_order(wn, xi, self.fs_hz)
            b = np.convolve(np.atleast_1d(np.squeeze(num)), b_delay)
            a = np.array(den, dtype=float)
            b = b / a[0]
            a = a / a[0]
        self.passthrough = len(a) == 1 and len(b) == 1 and b[0] == 1.0
        self._b = b
        self._a = a
        n_taps = max(len(a), len(b))
        self.taps_b = np.zeros(n_taps)
        self.taps_b[:len(b)] = b
        self.taps_a = np.zeros(n_taps)
        self.taps_a[:len(a)] = a
        self._zi: FloatArray | None = None

    @property
    def has_state(self) -> bool:
        """True once the filter memory is set up (by the first input)."""
        return self._zi is not None

    def filter_state(self, x0: ArrayLike | None) -> FloatArray:
        """The filter memory ``(L - 1, k)`` (``L`` = len(taps_b) = len(taps_a)), C-contiguous, which
        the chain's compiled pass (the same direct form II transposed recursion as ``lfilter``,
        bit for bit) updates in place; set up in steady state at ``x0 (k,)`` on first use."""
        if self._zi is None:
            if x0 is None:
                raise SensorError("x0: the first input is needed to set up the filter memory")
            zi_unit = signal.lfilter_zi(self._b, self._a)
            self._zi = zi_unit[:, None] * np.asarray(x0, dtype=float)[None, :]
        self._zi = np.ascontiguousarray(self._zi, dtype=np.float64)
        return self._zi

    def apply(self, x: ArrayLike) -> FloatArray:
        x = _check_batch(x, self.n_axes)
        if self.passthrough or x.shape[0] == 0:
            return x.copy()
        zi = self.filter_state(x[0])
        y, self._zi = signal.lfilter(self._b, self._a, x, axis=0, zi=zi)
        return y


def _hysteresis_kernel(
    x: FloatArray, u: FloatArray, v: FloatArray, dt: float, n_sub: int,
    m: float, c: float, alpha: float, beta: float, gamma: float, k_in: float,
) -> FloatArray:  # pragma: no cover - compiled by numba; the pure-Python fallback runs the same code
    n, k = x.shape
    out = np.empty((n, k))
    h = dt / n_sub
    for j in range(k):
        uj = u[j]
        vj = v[j]
        for i in range(n):
            f = k_in * x[i, j]
            for _ in range(n_sub):
                # RK4 on (u, v): u' = v, v' = (F - c v - alpha u - beta u^3 - gamma u^5) / m
                a1 = (f - c * vj - alpha * uj - beta * uj**3 - gamma * uj**5) / m
                u2 = uj + 0.5 * h * vj
                v2 = vj + 0.5 * h * a1
                a2 = (f - c * v2 - alpha * u2 - beta * u2**3 - gamma * u2**5) / m
                u3 = uj + 0.5 * h * v2
                v3 = vj + 0.5 * h * a2
                a3 = (f - c * v3 - alpha * u3 - beta * u3**3 - gamma * u3**5) / m
                u4 = uj + h * v3
                v4 = vj + h * a3
                a4 = (f - c * v4 - alpha * u4 - beta * u4**3 - gamma * u4**5) / m
                uj = uj + h / 6.0 * (vj + 2.0 * v2 + 2.0 * v3 + v4)
                vj = vj + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            out[i, j] = uj
        u[j] = uj
        v[j] = vj
    return out


def _scale_kernel(x: FloatArray, c: FloatArray, kt: FloatArray, dtemp: FloatArray, use_t: bool) -> FloatArray:
    """``y_i = (sum_j C_ij x_j) (1 + kt_i dT)`` per sample, one pass (summation order fixed)."""
    n, k = x.shape
    y = np.empty((n, k))
    for i in range(n):
        for r in range(k):
            acc = 0.0
            for j in range(k):
                acc += c[r, j] * x[i, j]
            if use_t:
                acc *= 1.0 + kt[r] * dtemp[i]
            y[i, r] = acc
    return y


try:  # numba turns the per-sample loops into machine code; the same functions run without it
    import numba

    def _jit(fn):  # type: ignore[no-untyped-def]
        return numba.njit(cache=True)(fn)

    def _jit_inline(fn):  # type: ignore[no-untyped-def]
        """For a scalar helper the kernels share: inlined into each caller at numba IR level (a call
        between compiled functions is not inlined by LLVM here and costs the kernels 2-6x). Helpers
        take scalars only: an inlined helper indexing arrays still runs 3x slower than the loop
        written out, so C(T)x stays written out in each kernel."""
        return numba.njit(inline="always")(fn)
except ImportError:  # pragma: no cover
    def _jit(fn):  # type: ignore[no-untyped-def]
        return fn

    _jit_inline = _jit


def _tail_value(v: float, thr: float, lo: float, hi: float, lsb: float, dead: bool, quant: bool) -> float:
    """Dead zone, saturation and quantisation of one value (NaN stays NaN): the chain's tail, shared
    by every kernel below so the three stages exist once."""
    if dead and abs(v) < thr:
        v = 0.0
    if v > hi:
        v = hi
    elif v < lo:
        v = lo
    if quant:
        v = np.rint(v / lsb) * lsb
    return v


_tail = _jit_inline(_tail_value)


def _tail_kernel(u: FloatArray, thr: FloatArray, lo: FloatArray, hi: FloatArray, lsb: FloatArray,
                 dead: bool, quant: bool) -> FloatArray:
    """Dead zone, saturation and quantisation in one pass (NaN stays NaN)."""
    n, k = u.shape
    out = np.empty((n, k))
    for i in range(n):
        for j in range(k):
            out[i, j] = _tail(u[i, j], thr[j], lo[j], hi[j], lsb[j], dead, quant)
    return out


_hysteresis_loop = _jit(_hysteresis_kernel)
_scale_loop = _jit(_scale_kernel)
_tail_loop = _jit(_tail_kernel)


def readonly_input(a: ArrayLike, dtype: type = np.float64) -> NDArray[Any]:
    """``a`` as a C-contiguous array of ``dtype`` seen through a read-only view (no copy when it is one).

    A compiled kernel is compiled once per argument type, and numba types a read-only array (truth
    arrays are read-only) apart from a writeable one; handing every input over read-only keeps one
    compiled version of each kernel (a fresh cache compiles the chain's pass once, not three times)."""
    if isinstance(a, np.ndarray) and a.dtype == dtype:
        flags = a.flags  # (one flags object: each .flags makes a new one)
        if flags.c_contiguous:
            if not flags.writeable:
                return a
            v: NDArray[Any] = a.view()
            v.setflags(write=False)
            return v
    v = np.ascontiguousarray(a, dtype=dtype).view()
    v.setflags(write=False)
    return v


def interp_sorted(t_query: ArrayLike, t_src: ArrayLike, values: ArrayLike) -> FloatArray:
    """:func:`_interp_kernel` for ``values (M,)`` or ``(M, k)`` (returns the same rank)."""
    v = np.asarray(values, dtype=np.float64)
    flat = v.ndim == 1
    v2 = readonly_input(v.reshape(-1, 1) if flat else v)
    tq = readonly_input(t_query, np.int64)
    ts = readonly_input(t_src, np.int64)
    if ts.shape[0] == 0:
        raise SensorError("interpolation: no source samples")
    out = _interp_loop(tq.reshape(-1), ts.reshape(-1), v2)
    return out[:, 0] if flat else out


def _interp_kernel(tq: NDArray[np.int64], ts: NDArray[np.int64], v: FloatArray) -> FloatArray:
    """Linear interpolation of the columns of ``v (M, k)`` at sorted ``tq`` from sorted ``ts``.

    Ends are held; a query on a source time returns that sample exactly. Each result depends only
    on its two neighbours, so it does not depend on how the queries were batched.
    """
    n = tq.shape[0]
    m, k = v.shape
    out = np.empty((n, k))
    j = 0
    for i in range(n):
        t = tq[i]
        if t <= ts[0]:
            for c in range(k):
                out[i, c] = v[0, c]
            continue
        if t >= ts[m - 1]:
            for c in range(k):
                out[i, c] = v[m - 1, c]
            continue
        while ts[j + 1] <= t:
            j += 1
        if t == ts[j]:
            for c in range(k):
                out[i, c] = v[j, c]
        else:
            w = (t - ts[j]) / (ts[j + 1] - ts[j])
            for c in range(k):
                out[i, c] = v[j, c] + w * (v[j + 1, c] - v[j, c])
    return out


def _slow_read_kernel(n0: int, n: int, d: int, j0: int, buf: FloatArray, out: FloatArray, constant: FloatArray,
                      mode: int) -> None:
    """Slow-grid value ``v`` of fast samples ``n0 .. n0+n-1`` into ``out``: mode 0 ``out = v``,
    1 ``out = out + v``, 2 ``out = v + constant`` (each the single rounding numpy would do).

    Fast sample ``i`` reads slow samples ``j = i // D`` and ``j + 1`` at ``frac = (i - j D) / D``;
    ``j`` and the remainder are stepped, not divided out, per sample (the same integers)."""
    k = buf.shape[1]
    j = n0 // d
    rem = n0 - j * d
    for r in range(n):
        rel = j - j0
        if d == 1:
            for c in range(k):
                v = buf[rel, c]
                if mode == 1:
                    v = out[r, c] + v
                elif mode == 2:
                    v = v + constant[c]
                out[r, c] = v
        else:
            frac = rem / d
            for c in range(k):
                lo = buf[rel, c]
                v = lo + frac * (buf[rel + 1, c] - lo)
                if mode == 1:
                    v = out[r, c] + v
                elif mode == 2:
                    v = v + constant[c]
                out[r, c] = v
        rem += 1
        if rem == d:
            rem = 0
            j += 1


def _lerp_value(lo: float, hi: float, w: float, exact: bool) -> float:
    """``lo`` on a source time, else ``lo + w (hi - lo)`` (the arithmetic of :func:`_interp_kernel`)."""
    return lo if exact else lo + w * (hi - lo)


def _df2t_value(x: float, z0: float, z1: float, z2: float, z3: float, z4: float, b0: float, b1: float, b2: float,
                b3: float, b4: float, a1: float, a2: float, a3: float, a4: float, n_taps: int
                ) -> tuple[float, float, float, float, float]:
    """One step of ``lfilter``'s direct form II transposed recursion for the first four memories:
    ``(y, z0', z1', z2', z3')`` from ``z0 .. z3`` and ``z4`` (the fifth memory, read only when ``n_taps > 5``);
    the memories a filter of ``n_taps`` does not have come back 0."""
    y = z0 + b0 * x
    if n_taps == 2:
        return y, x * b1 - y * a1, 0.0, 0.0, 0.0
    if n_taps == 3:
        return y, z1 + x * b1 - y * a1, x * b2 - y * a2, 0.0, 0.0
    if n_taps == 4:
        return y, z1 + x * b1 - y * a1, z2 + x * b2 - y * a2, x * b3 - y * a3, 0.0
    if n_taps == 5:
        return y, z1 + x * b1 - y * a1, z2 + x * b2 - y * a2, z3 + x * b3 - y * a3, x * b4 - y * a4
    return y, z1 + x * b1 - y * a1, z2 + x * b2 - y * a2, z3 + x * b3 - y * a3, z4 + x * b4 - y * a4


def _c_row_value(c0: float, c1: float, c2: float, y0: float, y1: float, y2: float, k: int) -> float:
    """Row of ``C y`` summed left to right from 0 (the order of :func:`_scale_kernel`), ``k`` = 1 or 3."""
    if k == 1:
        return 0.0 + c0 * y0
    return ((0.0 + c0 * y0) + c1 * y1) + c2 * y2


def _sum_value(y0: float, y1: float, y2: float, c0: float, c1: float, c2: float, kt: float, dts: float, b: float,
               kb: float, dtb: float, use_c: bool, use_ts: bool, use_tb: bool, k: int, y_own: float
               ) -> tuple[float, float]:
    """One axis of ``(C(T) y)_r`` and of the bias ``b + dtb kb`` (see :func:`_chain_kernel`)."""
    if use_c:
        acc = _c_row(c0, c1, c2, y0, y1, y2, k)
        if use_ts:
            acc *= 1.0 + kt * dts
    else:
        acc = y_own
    bb = b
    if use_tb:
        bb = bb + dtb * kb
    return acc, bb


def _faulted_value(acc: float, bb: float, nz: float, scale: float, bias: float, gain: float, extra: float,
                   thr: float, lo: float, hi: float, lsb: float, dead: bool, quant: bool, tail: bool) -> float:
    """One axis of ``u* = (((scale acc + bb) + bias) + gain nz) + extra`` (:func:`_fault_sums_kernel`'s
    order), through the tail when ``tail`` (no post-stage fault acts)."""
    u = (((scale * acc + bb) + bias) + gain * nz) + extra
    return _tail(u, thr, lo, hi, lsb, dead, quant) if tail else u


def _store_memories_kernel(zi: FloatArray, r: int, n_taps: int, z0: float, z1: float, z2: float, z3: float) -> None:
    """The register memories ``z0 .. z3`` of axis ``r`` back into ``zi`` (those a filter of ``n_taps`` has)."""
    regs = (z0, z1, z2, z3)
    for q in range(min(n_taps - 1, 4)):
        zi[q, r] = regs[q]


_store_memories = _jit(_store_memories_kernel)
_lerp = _jit_inline(_lerp_value)
_df2t = _jit_inline(_df2t_value)
_c_row = _jit_inline(_c_row_value)
_sum = _jit_inline(_sum_value)
_faulted = _jit_inline(_faulted_value)


def _chain_kernel(tq: NDArray[np.int64], ts: NDArray[np.int64], xs: FloatArray, resample: bool,
                  tt: NDArray[np.int64], temps: FloatArray, resample_t: bool, use_temp: bool,
                  fb: FloatArray, fa: FloatArray, zi: FloatArray, use_filt: bool,
                  use_c: bool, c: FloatArray, kt: FloatArray, ref_s: float, use_ts: bool,
                  bconst: FloatArray, use_gm: bool, bbuf: FloatArray, bd: int, bn0: int, bj0: int,
                  kb: FloatArray, ref_b: float, use_tb: bool, nz: FloatArray,
                  thr: FloatArray, lo: FloatArray, hi: FloatArray, lsb: FloatArray, dead: bool, quant: bool,
                  y_out: FloatArray, temp_out: FloatArray, b_out: FloatArray, keep: bool,
                  fault: bool, p0: int, p1: int, pscale: FloatArray, pbias: FloatArray, pgain: FloatArray,
                  pextra: FloatArray, faulted: FloatArray, tail_f: bool, last: FloatArray,
                  count: NDArray[np.int64], clean: FloatArray) -> FloatArray:
    """The clean chain of a 1- or 3-axis quantity in one pass, per sample ``i`` at time ``tq[i]``:

    - input ``x``: ``xs[i]``, or with ``resample`` ``xs (M, k)`` at sorted source times ``ts`` linearly
      interpolated to ``tq[i]`` (the arithmetic of :func:`_interp_kernel`: ends held, a source time
      returned exactly); the die temperature ``T`` likewise from ``temps`` / ``tt`` (``resample_t``);
    - dynamics ``y``: the direct form II transposed recursion of ``scipy.signal.lfilter`` with taps
      ``fb``/``fa`` (``fa[0] = 1``, same length ``L``, ``fa`` zero beyond index 2 as for eq. 12 with a
      delay) and memory ``zi (L-1, k)`` updated in place, the same operations in the same order (so the
      same numbers), or ``y = x`` (``use_filt`` off);
    - ``C(T) y`` (:func:`_scale_kernel`, skipped when ``use_c`` is off: the identity stage copies),
      ``+ (b + (T - ref_b) kb) + nz``, then dead zone, saturation and quantisation (:func:`_tail_value`);
      the bias ``b = bconst``, plus with ``use_gm`` the Gauss-Markov slow grid read from its window
      ``bbuf`` (:meth:`SlowGrid.window`: decimation ``bd``, first fast index ``bn0``, slow index ``bj0``
      of ``bbuf[0]``) as :func:`_slow_read_kernel` does in mode 2.

    The axes are written out (``x0..x2``) and the first four filter memories of each axis live in
    registers: the recursion through memory ran 2-3x slower. With ``keep`` the dynamics output and the
    temperature go to ``y_out (n, k)``/``temp_out (n,)`` and the bias to ``b_out (n, k)`` for the fault path.

    With ``fault`` the same pass writes the faulted ``u*`` of eq. 26 (:func:`_fault_chain_kernel`'s
    operations, no temperature offset) to ``faulted (n, k)``: the pre-stage effects ``pscale``, ``pbias``,
    ``pgain``, ``pextra`` ``(p1 - p0, k)`` hold for samples ``p0 <= i < p1``, the neutral values (1, 0, 1,
    0) elsewhere; with ``tail_f`` (no post-stage fault acts) through the tail, and ``last (k,)`` gets
    the last row of ``u*`` (the post stage's carried input). Outside ``[p0, p1)`` with ``tail_f`` the
    faulted value is the clean one (``((w + 0) + nz) + 0`` with ``w`` the scaled input plus bias) unless a
    zero's sign could flip (``w`` or ``w + nz`` zero): those samples are computed in full and counted
    in ``count[0]``, so with ``p0 == p1`` and ``count[0] == 0`` the faulted batch equals the clean one.

    The clean output goes to ``clean (n, k)`` (returned): allocated by numpy, which asks for huge pages
    for a large array, where an array allocated here is faulted in 4 KiB page by page (~2 ms per 10 MB).
    """
    n = tq.shape[0]
    k = xs.shape[1]
    m = ts.shape[0]
    mt = tt.shape[0]
    n_taps = fb.shape[0] if use_filt else 1
    has1 = k > 1
    b0 = fb[0]
    b1 = fb[1] if n_taps > 1 else 0.0
    b2 = fb[2] if n_taps > 2 else 0.0
    b3 = fb[3] if n_taps > 3 else 0.0
    b4 = fb[4] if n_taps > 4 else 0.0
    a1 = fa[1] if n_taps > 1 else 0.0
    a2 = fa[2] if n_taps > 2 else 0.0
    a3 = fa[3] if n_taps > 3 else 0.0
    a4 = fa[4] if n_taps > 4 else 0.0
    z00 = zi[0, 0] if n_taps > 1 else 0.0
    z10 = zi[1, 0] if n_taps > 2 else 0.0
    z20 = zi[2, 0] if n_taps > 3 else 0.0
    z30 = zi[3, 0] if n_taps > 4 else 0.0
    z01 = zi[0, 1] if n_taps > 1 and has1 else 0.0
    z11 = zi[1, 1] if n_taps > 2 and has1 else 0.0
    z21 = zi[2, 1] if n_taps > 3 and has1 else 0.0
    z31 = zi[3, 1] if n_taps > 4 and has1 else 0.0
    z02 = zi[0, 2] if n_taps > 1 and has1 else 0.0
    z12 = zi[1, 2] if n_taps > 2 and has1 else 0.0
    z22 = zi[2, 2] if n_taps > 3 and has1 else 0.0
    z32 = zi[3, 2] if n_taps > 4 and has1 else 0.0
    x1 = x2 = y1 = y2 = 0.0
    s1 = s2 = q1 = q2 = w1 = w2 = v1 = v2 = o1 = o2 = 0.0
    apart = 0
    c00, kt0, kb0, thr0, lo0, hi0, lsb0 = c[0, 0], kt[0], kb[0], thr[0], lo[0], hi[0], lsb[0]
    c01 = c02 = c10 = c11 = c12 = c20 = c21 = c22 = 0.0
    kt1 = kb1 = thr1 = lo1 = hi1 = lsb1 = kt2 = kb2 = thr2 = lo2 = hi2 = lsb2 = 0.0
    if has1:
        c01, c02, c10, c11, c12, c20, c21, c22 = c[0, 1], c[0, 2], c[1, 0], c[1, 1], c[1, 2], c[2, 0], c[2, 1], c[2, 2]
        kt1, kb1, thr1, lo1, hi1, lsb1 = kt[1], kb[1], thr[1], lo[1], hi[1], lsb[1]
        kt2, kb2, thr2, lo2, hi2, lsb2 = kt[2], kb[2], thr[2], lo[2], hi[2], lsb[2]
    bc0 = bconst[0]
    bc1 = bconst[1] if has1 else 0.0
    bc2 = bconst[2] if has1 else 0.0
    bj = bn0 // bd if use_gm else 0
    brem = bn0 - bj * bd if use_gm else 0
    flat = bd == 1
    j = 0
    jt = 0
    for i in range(n):
        t = tq[i]
        bb0, bb1, bb2 = bc0, bc1, bc2
        if use_gm:
            rel = bj - bj0
            nb = rel if flat else rel + 1
            frac = brem / bd
            bb0 = _lerp(bbuf[rel, 0], bbuf[nb, 0], frac, flat) + bc0
            if has1:
                bb1 = _lerp(bbuf[rel, 1], bbuf[nb, 1], frac, flat) + bc1
                bb2 = _lerp(bbuf[rel, 2], bbuf[nb, 2], frac, flat) + bc2
            brem += 1
            if brem == bd:
                brem = 0
                bj += 1
        row, w, exact = i, 0.0, True
        if resample:
            if t <= ts[0]:
                row = 0
            elif t >= ts[m - 1]:
                row = m - 1
            else:
                while ts[j + 1] <= t:
                    j += 1
                row = j
                if t != ts[j]:
                    w = (t - ts[j]) / (ts[j + 1] - ts[j])
                    exact = False
        nxt = row + 1 if not exact else row
        x0 = _lerp(xs[row, 0], xs[nxt, 0], w, exact)
        if has1:
            x1 = _lerp(xs[row, 1], xs[nxt, 1], w, exact)
            x2 = _lerp(xs[row, 2], xs[nxt, 2], w, exact)
        temp = 0.0
        if use_temp:
            if not resample_t:
                temp = temps[i]
            elif t <= tt[0]:
                temp = temps[0]
            elif t >= tt[mt - 1]:
                temp = temps[mt - 1]
            else:
                while tt[jt + 1] <= t:
                    jt += 1
                temp = _lerp(temps[jt], temps[jt + 1], (t - tt[jt]) / (tt[jt + 1] - tt[jt]), t == tt[jt])
            if keep:
                temp_out[i] = temp
        if n_taps == 1:
            y0, y1, y2 = x0 * b0, x1 * b0, x2 * b0
            if not use_filt:
                y0, y1, y2 = x0, x1, x2
        else:
            z40 = zi[4, 0] if n_taps > 5 else 0.0
            y0, z00, z10, z20, z30 = _df2t(x0, z00, z10, z20, z30, z40, b0, b1, b2, b3, b4, a1, a2, a3, a4, n_taps)
            if has1:
                z41 = zi[4, 1] if n_taps > 5 else 0.0
                z42 = zi[4, 2] if n_taps > 5 else 0.0
                y1, z01, z11, z21, z31 = _df2t(x1, z01, z11, z21, z31, z41, b0, b1, b2, b3, b4, a1, a2, a3, a4, n_taps)
                y2, z02, z12, z22, z32 = _df2t(x2, z02, z12, z22, z32, z42, b0, b1, b2, b3, b4, a1, a2, a3, a4, n_taps)
            for r in range(k if n_taps > 5 else 0):  # the memories past the fourth (a long delay's FIR part)
                xr = x0 if r == 0 else (x1 if r == 1 else x2)
                yr = y0 if r == 0 else (y1 if r == 1 else y2)
                for q in range(4, n_taps - 2):
                    zi[q, r] = zi[q + 1, r] + xr * fb[q + 1] - yr * fa[q + 1]
                zi[n_taps - 2, r] = xr * fb[n_taps - 1] - yr * fa[n_taps - 1]
        if keep:
            y_out[i, 0] = y0
            b_out[i, 0] = bb0
            if has1:
                y_out[i, 1] = y1
                y_out[i, 2] = y2
                b_out[i, 1] = bb1
                b_out[i, 2] = bb2
        dts = temp - ref_s
        dtb = temp - ref_b
        s0, q0 = _sum(y0, y1, y2, c00, c01, c02, kt0, dts, bb0, kb0, dtb, use_c, use_ts, use_tb, k, y0)
        w0 = s0 + q0
        v0 = w0 + nz[i, 0]
        o0 = _tail(v0, thr0, lo0, hi0, lsb0, dead, quant)
        clean[i, 0] = o0
        if has1:
            s1, q1 = _sum(y0, y1, y2, c10, c11, c12, kt1, dts, bb1, kb1, dtb, use_c, use_ts, use_tb, k, y1)
            s2, q2 = _sum(y0, y1, y2, c20, c21, c22, kt2, dts, bb2, kb2, dtb, use_c, use_ts, use_tb, k, y2)
            w1 = s1 + q1
            w2 = s2 + q2
            v1 = w1 + nz[i, 1]
            v2 = w2 + nz[i, 2]
            o1 = _tail(v1, thr1, lo1, hi1, lsb1, dead, quant)
            o2 = _tail(v2, thr2, lo2, hi2, lsb2, dead, quant)
            clean[i, 1] = o1
            clean[i, 2] = o2
        if not fault:
            continue
        inside = p0 <= i < p1
        if not inside and tail_f and w0 != 0.0 and v0 != 0.0 and (not has1 or (w1 != 0.0 and v1 != 0.0
                                                                               and w2 != 0.0 and v2 != 0.0)):
            # neutral effects: (((1 x w) + 0) + 1 x nz) + 0 is the clean value unless a zero's sign flips
            faulted[i, 0] = o0
            if has1:
                faulted[i, 1] = o1
                faulted[i, 2] = o2
        else:
            sc0, bi0, g0, ex0 = 1.0, 0.0, 1.0, 0.0
            sc1, bi1, g1, ex1 = 1.0, 0.0, 1.0, 0.0
            sc2, bi2, g2, ex2 = 1.0, 0.0, 1.0, 0.0
            if inside:
                e = i - p0
                sc0, bi0, g0, ex0 = pscale[e, 0], pbias[e, 0], pgain[e, 0], pextra[e, 0]
                if has1:
                    sc1, bi1, g1, ex1 = pscale[e, 1], pbias[e, 1], pgain[e, 1], pextra[e, 1]
                    sc2, bi2, g2, ex2 = pscale[e, 2], pbias[e, 2], pgain[e, 2], pextra[e, 2]
            else:
                apart += 1
            faulted[i, 0] = _faulted(s0, q0, nz[i, 0], sc0, bi0, g0, ex0, thr0, lo0, hi0, lsb0, dead, quant, tail_f)
            if has1:
                faulted[i, 1] = _faulted(s1, q1, nz[i, 1], sc1, bi1, g1, ex1, thr1, lo1, hi1, lsb1, dead, quant, tail_f)
                faulted[i, 2] = _faulted(s2, q2, nz[i, 2], sc2, bi2, g2, ex2, thr2, lo2, hi2, lsb2, dead, quant, tail_f)
        if i == n - 1:  # the post stage's carried input: u* of the last sample
            e = i - p0
            for r in range(k):
                sr = s0 if r == 0 else (s1 if r == 1 else s2)
                qr = q0 if r == 0 else (q1 if r == 1 else q2)
                if inside:
                    last[r] = _faulted(sr, qr, nz[i, r], pscale[e, r], pbias[e, r], pgain[e, r], pextra[e, r],
                                       0.0, 0.0, 0.0, 1.0, False, False, False)
                else:
                    last[r] = _faulted(sr, qr, nz[i, r], 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, False, False, False)
    _store_memories(zi, 0, n_taps, z00, z10, z20, z30)
    if has1:
        _store_memories(zi, 1, n_taps, z01, z11, z21, z31)
        _store_memories(zi, 2, n_taps, z02, z12, z22, z32)
    if fault:
        count[0] = apart
    return clean


def _fault_sums_kernel(yf: FloatArray, bf: FloatArray, scale: FloatArray, bias: FloatArray, gain: FloatArray,
                       nz: FloatArray, extra: FloatArray) -> FloatArray:
    """The fault path's sum per sample, the operations numpy does, in its order:
    ``u* = (((scale yf + bf) + bias) + gain nz) + extra``."""
    n, k = yf.shape
    u_star = np.empty((n, k))
    for i in range(n):
        for r in range(k):
            u_star[i, r] = (((scale[i, r] * yf[i, r] + bf[i, r]) + bias[i, r]) + gain[i, r] * nz[i, r]) + extra[i, r]
    return u_star


def _fault_chain_kernel(x: FloatArray, use_c: bool, c: FloatArray, kt: FloatArray, dts: FloatArray, use_ts: bool,
                        b: FloatArray, kb: FloatArray, dtb: FloatArray, use_tb: bool, scale: FloatArray,
                        bias: FloatArray, gain: FloatArray, nz: FloatArray, extra: FloatArray) -> FloatArray:
    """The fault path without a temperature offset in one pass: ``yf = C(T) x`` (:func:`_scale_kernel`,
    or ``x`` itself when ``use_c`` is false: the identity stage copies), ``bf = b + dT kb``, then
    :func:`_fault_sums_kernel`. The same operations in the same order."""
    n, k = x.shape
    u_star = np.empty((n, k))
    for i in range(n):
        for r in range(k):
            if use_c:
                acc = 0.0
                for j in range(k):
                    acc += c[r, j] * x[i, j]
                if use_ts:
                    acc *= 1.0 + kt[r] * dts[i]
            else:
                acc = x[i, r]
            bb = b[i, r]
            if use_tb:
                bb = bb + dtb[i] * kb[r]
            u_star[i, r] = (((scale[i, r] * acc + bb) + bias[i, r]) + gain[i, r] * nz[i, r]) + extra[i, r]
    return u_star


def _lag_kernel(u: FloatArray, t_ns: NDArray[np.int64], tau_s: float, y0: float, t0: int) -> FloatArray:
    """First-order lag with the exact step ``y += (1 - exp(-dt / tau)) (u - y)`` for any spacing."""
    n = u.shape[0]
    out = np.empty(n)
    y = y0
    tp = t0
    for i in range(n):
        dt = (t_ns[i] - tp) * 1e-9
        y = y + (1.0 - np.exp(-dt / tau_s)) * (u[i] - y)
        tp = t_ns[i]
        out[i] = y
    return out


_interp_loop = _jit(_interp_kernel)
lag_loop = _jit(_lag_kernel)
_slow_read_loop = _jit(_slow_read_kernel)
_EMPTY = np.zeros(0)
chain_loop = _jit(_chain_kernel)
fault_sums_loop = _jit(_fault_sums_kernel)
fault_chain_loop = _jit(_fault_chain_kernel)


def output_stages(u: FloatArray, dead: DeadZone, sat: Saturation, quant: Quantiser) -> FloatArray:
    """Dead zone -> saturation -> quantisation of ``u (N, k)`` in one compiled pass."""
    if not dead.enabled and sat.unbounded and not quant.enabled:
        return u
    lsb = quant.lsb if quant.enabled else np.ones_like(quant.lsb)
    return _tail_loop(np.ascontiguousarray(u, dtype=np.float64), dead.threshold, sat.low, sat.high, lsb,
                      dead.enabled, quant.enabled)


class Hysteresis:
    """Wang-Willatzen hysteretic transducer (ADAHRS eq. 1): ``m u'' + c u' + a u + b u^3 + g u^5 = F``.

    The input ``x`` (sensor units) drives the force ``F = input_gain * x`` (``input_gain`` defaults
    to ``alpha``, so with ``beta = gamma = 0`` the static gain is 1 and the stage is a mass-spring-
    damper). A non-convex potential (e.g. ``alpha > 0, beta < 0, gamma > 0``) makes the path jump
    and the descending branch differ from the rising one. Integrated by RK4 with ``n_sub`` substeps
    per sample (input held over the sample); the state ``(u, u')`` is carried across batches and
    starts at the static equilibrium nearest the first input.
    """

    def __init__(
        self,
        fs_hz: float,
        n_axes: int,
        mass: float,
        damping: float,
        alpha: float,
        beta: float = 0.0,
        gamma: float = 0.0,
        input_gain: float | None = None,
    ) -> None:
        self.fs_hz = _positive(fs_hz, "fs_hz")
        self.n_axes = int(n_axes)
        self.mass = _positive(mass, "mass")
        if damping < 0.0:
            raise SensorError(f"damping: must be >= 0, got {damping}")
        self.damping = float(damping)
        self.alpha, self.beta, self.gamma = float(alpha), float(beta), float(gamma)
        self.input_gain = float(alpha if input_gain is None else input_gain)
        if self.input_gain == 0.0:
            raise SensorError("input_gain: must be non-zero (defaults to alpha, which is 0 here)")
        omega = max(math.sqrt(abs(self.alpha) / self.mass), self.damping / self.mass, 1e-12)
        dt = 1.0 / self.fs_hz
        self.n_sub = max(1, int(math.ceil(dt * omega / 0.2)))
        self._u: FloatArray | None = None
        self._v = np.zeros(self.n_axes)

    def _equilibrium(self, x0: FloatArray) -> FloatArray:
        f = self.input_gain * x0
        u = x0.copy()
        for _ in range(60):
            g = self.alpha * u + self.beta * u**3 + self.gamma * u**5 - f
            dg = self.alpha + 3 * self.beta * u**2 + 5 * self.gamma * u**4
            dg = np.where(np.abs(dg) < 1e-12, 1e-12, dg)
            u = u - g / dg
        return u

    def apply(self, x: ArrayLike) -> FloatArray:
        x = _check_batch(x, self.n_axes)
        if x.shape[0] == 0:
            return x.copy()
        if self._u is None:
            self._u = self._equilibrium(x[0])
        return _hysteresis_loop(
            np.ascontiguousarray(x), self._u, self._v, 1.0 / self.fs_hz, self.n_sub,
            self.mass, self.damping, self.alpha, self.beta, self.gamma, self.input_gain,
        )


def misalignment_matrix(scale_factor: ArrayLike, misalignment_rad: Sequence[float] | None = None) -> FloatArray:
    """``C`` of eq. 6-7 / 13 from scale factors ``(3,)`` and angles ``[xy, xz, yx, yz, zx, zy]`` (rad).

    ``C = [[s_x, mu_xz, -mu_xy], [-mu_yz, s_y, mu_yx], [mu_zy, -mu_zx, s_z]]``. For a one-axis
    sensor pass one scale factor and no angles: ``C = [[s]]``.
    """
    s = np.atleast_1d(np.asarray(scale_factor, dtype=float))
    if s.size == 1:
        if misalignment_rad is not None and any(misalignment_rad):
            raise SensorError("misalignment_rad: a one-axis sensor has no misalignment angles")
        return s.reshape(1, 1)
    if s.size != 3:
        raise SensorError(f"scale_factor: expected 1 or 3 values, got {s.size}")
    mu = np.zeros(6) if misalignment_rad is None else np.asarray(misalignment_rad, dtype=float)
    if mu.shape != (6,):
        raise SensorError(f"misalignment_rad: expected 6 angles [xy, xz, yx, yz, zx, zy], got shape {mu.shape}")
    xy, xz, yx, yz, zx, zy = mu
    return np.array([[s[0], xz, -xy], [-yz, s[1], yx], [zy, -zx, s[2]]])


class ScaleMisalignment:
    """``y = C(T) x`` with ``C`` of eq. 6-7 / 13 (times an optional soft-iron matrix for a magnetometer).

    The temperature coefficient of scale (ADAHRS Table 1, %/K) scales row ``i`` of ``C`` by
    ``1 + k_i (T - T_ref)`` (``k_i`` as a fraction per kelvin; the chip file takes %/K). Stateless.
    """

    def __init__(
        self,
        matrix: ArrayLike,
        scale_temp_coeff_per_k: ArrayLike = 0.0,
        reference_temp_degc: float = 25.0,
    ) -> None:
        c = np.asarray(matrix, dtype=float)
        if c.ndim != 2 or c.shape[0] != c.shape[1]:
            raise SensorError(f"matrix: expected a square (k, k) matrix, got shape {c.shape}")
        self.matrix = c
        self.n_axes = c.shape[0]
        self.temp_coeff = _axes(scale_temp_coeff_per_k, self.n_axes, "scale_temp_coeff_per_k")
        self.reference_temp_degc = float(reference_temp_degc)
        self.identity = bool(np.array_equal(c, np.eye(self.n_axes)))
        self.temperature_dependent = bool(np.any(self.temp_coeff != 0.0))

    def apply(self, x: ArrayLike, temp_degc: ArrayLike | None = None) -> FloatArray:
        x = _check_batch(x, self.n_axes)
        if self.temperature_dependent and temp_degc is None:
            raise SensorError("temp_degc: needed, the scale factor has a temperature coefficient")
        if self.identity and not self.temperature_dependent:
            return x.copy()
        dt = (np.zeros(0) if temp_degc is None
              else np.asarray(temp_degc, dtype=float).reshape(-1) - self.reference_temp_degc)
        return _scale_loop(np.ascontiguousarray(x), self.matrix, self.temp_coeff, dt, self.temperature_dependent)


class Bias:
    """Bias of eq. 6-7: fixed + turn-on (run-to-run) + Gauss-Markov (eq. 9-10) + temperature term.

    - ``fixed``: constant offset ``(k,)``.
    - ``turn_on_sigma``: drawn once per instance from the stage's stream, ``N(0, sigma^2)``.
    - ``gm_sigma``, ``gm_tau_s``: stationary standard deviation and correlation time of the
      first-order Gauss-Markov bias. Eq. 10 writes the variance as ``sigma^2 f_s``; here ``gm_sigma``
      is the stationary standard deviation itself (what Allan variance / autocorrelation give).
      It runs on a slow grid (:class:`SlowGrid`) and is interpolated to the sample grid.
    - ``temp_coeff``: bias change per kelvin around ``reference_temp_degc`` (ADAHRS Table 1).
    """

    def __init__(
        self,
        fs_hz: float,
        n_axes: int,
        rng: np.random.Generator,
        fixed: ArrayLike = 0.0,
        turn_on_sigma: ArrayLike = 0.0,
        gm_sigma: ArrayLike = 0.0,
        gm_tau_s: ArrayLike = 1.0,
        temp_coeff_per_k: ArrayLike = 0.0,
        reference_temp_degc: float = 25.0,
    ) -> None:
        self.fs_hz = _positive(fs_hz, "fs_hz")
        self.n_axes = int(n_axes)
        turn_rng, gm_rng = rng.spawn(2)
        sig = _axes(turn_on_sigma, n_axes, "turn_on_sigma")
        self.turn_on = sig * turn_rng.standard_normal(n_axes)
        self.constant = _axes(fixed, n_axes, "fixed") + self.turn_on
        self.gm_sigma = _axes(gm_sigma, n_axes, "gm_sigma")
        self.gm_tau_s = _axes(gm_tau_s, n_axes, "gm_tau_s")
        if np.any(self.gm_sigma < 0) or np.any(self.gm_tau_s <= 0):
            raise SensorError("gm_sigma must be >= 0 and gm_tau_s > 0")
        self._gm: SlowGrid | None = None
        if np.any(self.gm_sigma > 0):
            d = slow_decimation(self.fs_hz, float(np.min(self.gm_tau_s)))
            bank = _GaussMarkovBank(self.gm_sigma, self.gm_tau_s, d / self.fs_hz, gm_rng)
            self._gm = SlowGrid(d, bank.advance)
        self.temp_coeff = _axes(temp_coeff_per_k, n_axes, "temp_coeff_per_k")
        self.reference_temp_degc = float(reference_temp_degc)
        self.temperature_dependent = bool(np.any(self.temp_coeff != 0.0))

    def gm_window(self, n: int) -> tuple[FloatArray, int, int, int] | None:
        """``(buf, decimation, n0, j0)`` of the Gauss-Markov slow grid for the next ``n > 0`` samples
        (:meth:`SlowGrid.window`), None without one; the chain's compiled pass reads the bias
        ``constant + slow(i)`` from it as :meth:`random_part` computes it, then calls :meth:`skip`."""
        if self._gm is None:
            return None
        buf, n0, j0 = self._gm.window(n)
        return buf, self._gm.decimation, n0, j0

    def skip(self, n: int) -> None:
        """Move past ``n`` samples read through :meth:`gm_window`."""
        if self._gm is not None and n > 0:
            self._gm.skip(n)

    def random_part(self, n: int) -> FloatArray:
        """Constant + Gauss-Markov bias for the next ``n`` samples ``(n, k)`` (stateful)."""
        if self._gm is not None:
            return self._gm.take_plus(n, self.constant)
        out = np.empty((n, self.n_axes))
        out[:] = self.constant
        return out

    def temperature_part(self, temp_degc: ArrayLike) -> FloatArray:
        """Temperature-dependent bias ``(N, k)`` at die temperatures ``(N,)`` (stateless)."""
        t = np.asarray(temp_degc, dtype=float).reshape(-1, 1)
        return (t - self.reference_temp_degc) * self.temp_coeff[None, :]


class ArNoise:
    """AR background noise of ADAHRS eq. 7, ``X_t = c + sum_i rho_i X_{t-i} + eps_t``, then high-pass.

    ``coefficients (k, n)`` per axis (``rho_1..rho_n``), ``constant (k,)``, innovation standard
    deviation ``sigma (k,)``, fitted at ``fit_rate_hz``. The high-pass filter is ADAHRS Table 2: a
    Chebyshev type I IIR high-pass of order 4, 0.1 Hz passband edge, 1 dB ripple, applied at the rate
    of the AR process (the paper's model ran it at 10 f_s because its Simulink block ran at that
    rate). ``highpass_order=0`` disables it. The process starts from a burn-in drawn at construction
    (ten of its slowest pole's time constants), so its variance is stationary from the first sample.
    """

    def __init__(
        self,
        n_axes: int,
        rng: np.random.Generator,
        coefficients: ArrayLike,
        sigma: ArrayLike,
        fit_rate_hz: float,
        constant: ArrayLike = 0.0,
        highpass_order: int = 4,
        highpass_hz: float = 0.1,
        highpass_ripple_db: float = 1.0,
    ) -> None:
        self.n_axes = int(n_axes)
        rho = np.asarray(coefficients, dtype=float)
        if rho.ndim == 1:
            rho = np.broadcast_to(rho, (n_axes, rho.size)).copy()
        if rho.ndim != 2 or rho.shape[0] != n_axes or rho.shape[1] < 1:
            raise SensorError(f"ar.coefficients: expected n or ({n_axes}, n) values, got shape {rho.shape}")
        self.rho = rho
        self.fit_rate_hz = _positive(fit_rate_hz, "ar.fit_rate_hz")
        self._a = [np.concatenate([[1.0], -rho[c]]) for c in range(n_axes)]
        for c, a in enumerate(self._a):
            if np.any(np.abs(np.roots(a)) >= 1.0):
                raise SensorError(f"ar.coefficients: axis {c} is not stationary (a root of the AR polynomial is outside the unit circle)")
        self.sigma = _axes(sigma, n_axes, "ar.sigma")
        self.constant = _axes(constant, n_axes, "ar.constant")
        self._rng = rng
        self._zi = [np.zeros(rho.shape[1]) for _ in range(n_axes)]
        # Start at the process mean c / (1 - sum rho).
        for c in range(n_axes):
            mean = self.constant[c] / (1.0 - rho[c].sum())
            self._zi[c] = signal.lfilter_zi([1.0], self._a[c]) * mean
        self._sos: FloatArray | None = None
        self._sos_zi: list[FloatArray] | None = None
        if highpass_order > 0:
            if not 0.0 < highpass_hz < self.fit_rate_hz / 2:
                raise SensorError(f"ar.highpass_hz: must be in (0, {self.fit_rate_hz / 2}) Hz, got {highpass_hz}")
            self._sos = signal.cheby1(
                int(highpass_order), float(highpass_ripple_db), float(highpass_hz),
                btype="highpass", fs=self.fit_rate_hz, output="sos",
            )
        radius = max(float(np.max(np.abs(np.roots(a)))) if a.size > 1 else 0.0 for a in self._a)
        tau_samples = -1.0 / math.log(radius) if radius > 0 else 1.0
        burn = int(min(200_000, max(10 * rho.shape[1], math.ceil(10 * tau_samples))))
        self._ar_step(burn)

    def _ar_step(self, m: int) -> FloatArray:
        w = self._rng.standard_normal((m, self.n_axes)) * self.sigma + self.constant
        out = np.empty_like(w)
        for c in range(self.n_axes):
            out[:, c], self._zi[c] = signal.lfilter([1.0], self._a[c], w[:, c], zi=self._zi[c])
        return out

    def advance(self, m: int) -> FloatArray:
        """The next ``m`` samples ``(m, k)`` at ``fit_rate_hz`` (AR, then the high-pass filter)."""
        x = self._ar_step(m)
        if self._sos is None:
            return x
        if self._sos_zi is None:
            zi0 = signal.sosfilt_zi(self._sos)
            self._sos_zi = [zi0 * x[0, c] for c in range(self.n_axes)]
        out = np.empty_like(x)
        for c in range(self.n_axes):
            out[:, c], self._sos_zi[c] = signal.sosfilt(self._sos, x[:, c], zi=self._sos_zi[c])
        return out


class _RandomWalk:
    """Rate random walk: ``x[j+1] = x[j] + K sqrt(dt) w[j]``, starting at 0 (Allan ``K sqrt(tau / 3)``)."""

    def __init__(self, k: FloatArray, dt_s: float, rng: np.random.Generator) -> None:
        self._step = np.asarray(k, dtype=float) * math.sqrt(dt_s)
        self._rng = rng
        self._x = np.zeros(self._step.size)
        self._started = False

    def advance(self, m: int) -> FloatArray:
        out = np.empty((m, self._step.size))
        start = 0
        if not self._started:
            out[0] = self._x
            start = 1
            self._started = True
        if m > start:
            inc = self._rng.standard_normal((m - start, self._step.size)) * self._step
            # Accumulate from the carried state so the sums are the same whatever the batching.
            out[start:] = np.cumsum(np.vstack([self._x[None, :], inc]), axis=0)[1:]
            self._x = out[-1].copy()
        return out


class Noise:
    """Zero-mean noise of the chain: white (eq. 8), random walk, bias instability, AR background.

    - ``white_density``: ``sigma = density sqrt(fs)`` per sample (units SU/sqrt(Hz); the angle /
      velocity random walk N of an Allan plot, ``sigma_A(tau) = N / sqrt(tau)``).
    - ``random_walk``: rate random walk K (SU/sqrt(s)), ``sigma_A(tau) = K sqrt(tau / 3)``.
    - ``bias_instability``: B (SU), flicker approximated by a bank of Gauss-Markov processes with
      time constants in ``[bi_tau_min_s, bi_tau_max_s]`` (:func:`flicker_gm_bank`), Allan floor
      ``0.664 B``.
    - ``ar``: an :class:`ArNoise`; fitted at a rate that divides ``fs`` (interpolated up to it).

    Each component has its own stream (spawned from ``rng``); the white part is drawn at the stage
    rate from a :class:`~hil_sensors.models.normal.NormalStream` (SFC64 + ziggurat, seeded from its
    spawned stream's seed sequence), the others on slow grids from their ``Generator``.
    """

    def __init__(
        self,
        fs_hz: float,
        n_axes: int,
        rng: np.random.Generator,
        white_density: ArrayLike = 0.0,
        random_walk: ArrayLike = 0.0,
        bias_instability: ArrayLike = 0.0,
        bi_tau_min_s: float = 0.1,
        bi_tau_max_s: float = 1000.0,
        random_walk_rate_hz: float = 100.0,
        ar: dict | None = None,
    ) -> None:
        self.fs_hz = _positive(fs_hz, "fs_hz")
        self.n_axes = int(n_axes)
        white_rng, rw_rng, bi_rng, ar_rng = rng.spawn(4)
        self.white_density = _axes(white_density, n_axes, "white_density")
        self.white_sigma = self.white_density * math.sqrt(self.fs_hz)
        self._white = NormalStream.from_generator(white_rng) if np.any(self.white_sigma > 0) else None
        self.random_walk = _axes(random_walk, n_axes, "random_walk")
        self._rw: SlowGrid | None = None
        if np.any(self.random_walk > 0):
            d = max(1, int(self.fs_hz // _positive(random_walk_rate_hz, "random_walk_rate_hz")))
            self._rw = SlowGrid(d, _RandomWalk(self.random_walk, d / self.fs_hz, rw_rng).advance)
        self.bias_instability = _axes(bias_instability, n_axes, "bias_instability")
        self._bi: SlowGrid | None = None
        if np.any(self.bias_instability > 0):
            sig_list, tau = [], None
            for b in self.bias_instability:
                s, tau = flicker_gm_bank(float(b), bi_tau_min_s, bi_tau_max_s)
                sig_list.append(s)
            assert tau is not None
            sig = np.concatenate(sig_list)
            taus = np.tile(tau, n_axes)
            d = slow_decimation(self.fs_hz, bi_tau_min_s)
            bank = _GaussMarkovBank(sig, taus, d / self.fs_hz, bi_rng)
            m = tau.size

            def advance(count: int, _bank: _GaussMarkovBank = bank, _m: int = m) -> FloatArray:
                return _bank.advance(count).reshape(count, n_axes, _m).sum(axis=2)

            self._bi = SlowGrid(d, advance)
        self._ar: SlowGrid | None = None
        if ar is not None:
            proc = ArNoise(n_axes, ar_rng, **ar)
            ratio = self.fs_hz / proc.fit_rate_hz
            d = int(round(ratio))
            if d < 1 or abs(ratio - d) > 1e-9:
                raise SensorError(
                    f"ar.fit_rate_hz: the sample rate {self.fs_hz} Hz must be an integer multiple of "
                    f"the AR fit rate, got {proc.fit_rate_hz} Hz"
                )
            self._ar = SlowGrid(d, proc.advance)

    @property
    def enabled(self) -> bool:
        return any(p is not None for p in (self._white, self._rw, self._bi, self._ar))

    def draw(self, n: int) -> FloatArray:
        """The next ``n`` noise samples ``(n, k)`` (stateful)."""
        if self._white is not None:
            out = self._white.fill(np.empty((n, self.n_axes)), self.white_sigma)
        else:
            out = np.zeros((n, self.n_axes))
        for proc in (self._rw, self._bi, self._ar):
            if proc is not None:
                proc.add_to(out)
        return out


class DeadZone:
    """Threshold / dead zone (ADAHRS Table 1): inputs with ``|x| < threshold`` read 0. Stateless."""

    def __init__(self, threshold: ArrayLike, n_axes: int) -> None:
        self.threshold = _axes(threshold, n_axes, "threshold")
        if np.any(self.threshold < 0):
            raise SensorError("threshold: must be >= 0")
        self.enabled = bool(np.any(self.threshold > 0))

    def apply(self, x: FloatArray) -> FloatArray:
        if not self.enabled:
            return x
        return np.where(np.abs(x) < self.threshold[None, :], 0.0, x)


class Saturation:
    """Full-scale saturation: clip to ``[low, high]`` per axis (NaN stays NaN). Stateless."""

    def __init__(self, low: ArrayLike, high: ArrayLike, n_axes: int) -> None:
        self.low = _axes(low, n_axes, "full_scale low")
        self.high = _axes(high, n_axes, "full_scale high")
        if np.any(self.low >= self.high):
            raise SensorError("full_scale: low must be < high on every axis")
        self.unbounded = bool(np.all(np.isinf(self.low)) and np.all(np.isinf(self.high)))

    def apply(self, x: FloatArray) -> FloatArray:
        if self.unbounded:
            return x
        out = np.minimum(x, self.high[None, :])
        return np.maximum(out, self.low[None, :], out=out)


class Quantiser:
    """ADC quantisation to the chip LSB: ``lsb * rint(x / lsb)``; ``lsb = 0`` disables it. Stateless."""

    def __init__(self, lsb: ArrayLike, n_axes: int) -> None:
        self.lsb = _axes(lsb, n_axes, "lsb")
        if np.any(self.lsb < 0):
            raise SensorError("lsb: must be >= 0")
        self.enabled = bool(np.all(self.lsb > 0))
        if np.any(self.lsb > 0) and not self.enabled:
            raise SensorError("lsb: give every axis an LSB > 0, or 0 on all axes to disable")

    def apply(self, x: FloatArray) -> FloatArray:
        if not self.enabled:
            return x
        return np.rint(x / self.lsb[None, :]) * self.lsb[None, :]
