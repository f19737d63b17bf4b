"""Fast standard normal draws for the chains' white noise: SFC64 bits, ziggurat transform, in numba.

The white noise of a chain is most of its random numbers (2.16 M a simulated minute for an IMU at
8 kHz gyro / 4 kHz accel), and ``Generator.standard_normal`` costs ~15 ns a draw on this machine.
:class:`NormalStream` draws the same distribution in ~3.5 ns:

- bits: SFC64 (Chris Doty-Humphrey's small fast chaotic generator, the one numpy ships as
  ``numpy.random.SFC64``), its state ``(a, b, c, counter)`` carried in a ``(4,) uint64`` array;
  the stream is seeded once by ``numpy.random.SFC64(seed_sequence)`` (numpy's seeding and warm-up),
  so the raw 64-bit words are exactly those of ``numpy.random.SFC64(seed_sequence).random_raw()``;
- transform: the Marsaglia-Tsang ziggurat with 256 layers (``r = 3.6541528853610088``, layer area
  ``v = 4.92867323399e-3``). One word gives the layer (bits 0-7), the sign (bit 8) and a 53-bit
  uniform (bits 11-63); ~1.2 % of the draws take a second word (wedge test) and ~0.03 % the tail
  (Marsaglia's exponential rejection beyond ``r``).

Deterministic: a stream is a pure function of its seed sequence, and it is consumed in row-major
order of the requested ``(n, k)`` block, so drawing ``n1`` then ``n2`` rows gives the rows of one
draw of ``n1 + n2``. The numbers differ from ``Generator.standard_normal`` (another generator and
transform); the distribution is the same (the tests check moments, tails and a KS test).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hil_sensors.errors import SensorError

__all__ = ["ZIGGURAT_R", "ZIGGURAT_V", "NormalStream", "sfc64_raw", "ziggurat_tables"]

FloatArray = NDArray[np.float64]

ZIGGURAT_LAYERS = 256
ZIGGURAT_R = 3.6541528853610088  # x of the base layer's edge (start of the tail)
ZIGGURAT_V = 4.92867323399e-3  # area of each layer (unnormalised density exp(-x^2 / 2))
_U53 = 1.0 / 9007199254740992.0  # 2^-53


def ziggurat_tables() -> tuple[FloatArray, FloatArray]:
    """Layer edges ``x (257,)`` (``x[0] = v / f(r)``, ``x[1] = r``, decreasing to ``x[256] = 0``) and
    ``f(x) = exp(-x^2 / 2)`` at them: layer ``i`` is the box ``[0, x[i]) x [f(x[i]), f(x[i+1]))``."""
    def f(x: float) -> float:
        return math.exp(-0.5 * x * x)

    x = np.zeros(ZIGGURAT_LAYERS + 1)
    x[0] = ZIGGURAT_V / f(ZIGGURAT_R)
    x[1] = ZIGGURAT_R
    for i in range(1, ZIGGURAT_LAYERS - 1):
        x[i + 1] = math.sqrt(-2.0 * math.log(ZIGGURAT_V / x[i] + f(x[i])))
    x[ZIGGURAT_LAYERS] = 0.0
    return x, np.exp(-0.5 * x * x)


_ZX, _ZF = ziggurat_tables()


def _sfc64_step(a: np.uint64, b: np.uint64, c: np.uint64, w: np.uint64
                ) -> tuple[np.uint64, np.uint64, np.uint64, np.uint64, np.uint64]:
    """One SFC64 output and the next state ``(out, a, b, c, counter)`` (scalars only)."""
    out = a + b + w
    return (out, b ^ (b >> np.uint64(11)), c + (c << np.uint64(3)),
            ((c << np.uint64(24)) | (c >> np.uint64(40))) + out, w + np.uint64(1))


def _raw_kernel(state: NDArray[np.uint64], n: int) -> NDArray[np.uint64]:
    out = np.empty(n, dtype=np.uint64)
    a, b, c, w = state[0], state[1], state[2], state[3]
    for i in range(n):
        out[i], a, b, c, w = _sfc64_step(a, b, c, w)
    state[0], state[1], state[2], state[3] = a, b, c, w
    return out


def _normal_slow(bits: np.uint64, x: float, j: np.int64, a: np.uint64, b: np.uint64, c: np.uint64, w: np.uint64
                 ) -> tuple[float, np.uint64, np.uint64, np.uint64, np.uint64]:
    """The rest of a ziggurat draw whose box test failed (~1.2 %): the tail (layer 0, Marsaglia's
    exponential rejection beyond r) or the wedge test, drawing new words until one is accepted; the
    signed draw and the state. A function of its own (not inlined): the callers inline only the box test."""
    while True:
        if j == 0:
            while True:
                r1, a, b, c, w = _sfc64_step(a, b, c, w)
                r2, a, b, c, w = _sfc64_step(a, b, c, w)
                e = -math.log1p(-np.float64(r1 >> np.uint64(11)) * _U53) / ZIGGURAT_R
                if -2.0 * math.log1p(-np.float64(r2 >> np.uint64(11)) * _U53) > e * e:
                    break
            x = ZIGGURAT_R + e
            break
        r1, a, b, c, w = _sfc64_step(a, b, c, w)  # the wedge: accept under the curve
        if _ZF[j] + np.float64(r1 >> np.uint64(11)) * _U53 * (_ZF[j + 1] - _ZF[j]) < math.exp(-0.5 * x * x):
            break
        bits, a, b, c, w = _sfc64_step(a, b, c, w)  # rejected: a new draw
        j = np.int64(bits & np.uint64(0xFF))
        x = np.float64(bits >> np.uint64(11)) * _U53 * _ZX[j]
        if x < _ZX[j + 1]:
            break
    if (bits >> np.uint64(8)) & np.uint64(1):
        x = -x
    return x, a, b, c, w


def _normal_value(a: np.uint64, b: np.uint64, c: np.uint64, w: np.uint64
                  ) -> tuple[float, np.uint64, np.uint64, np.uint64, np.uint64]:
    """One standard normal and the next SFC64 state: one word gives the layer (bits 0-7), the sign
    (bit 8) and a 53-bit uniform (bits 11-63); inside the layer's box under the curve (~98.8 %) the
    draw is done here, else :func:`_normal_slow` finishes it. Scalars only and loop-free, so it inlines
    well (the whole ziggurat as an inlined helper, loops included, ran ~60 % slower than written out;
    this split runs ~25 % faster than written out)."""
    bits, a, b, c, w = _sfc64_step(a, b, c, w)
    j = np.int64(bits & np.uint64(0xFF))
    x = np.float64(bits >> np.uint64(11)) * _U53 * _ZX[j]
    if x < _ZX[j + 1]:
        if (bits >> np.uint64(8)) & np.uint64(1):
            x = -x
        return x, a, b, c, w
    return _normal_slow(bits, x, j, a, b, c, w)


def _fill_kernel(state: NDArray[np.uint64], out: FloatArray, sigma: FloatArray) -> None:
    """``out[i, c] = sigma[c] N(0, 1)`` in row-major order."""
    n, k = out.shape
    a, b, c, w = state[0], state[1], state[2], state[3]
    for i in range(n):
        for col in range(k):
            x, a, b, c, w = _normal(a, b, c, w)
            out[i, col] = x * sigma[col]
    state[0], state[1], state[2], state[3] = a, b, c, w


try:  # compiled when numba is there; the same functions run as Python without it (slowly)
    import numba

    def _jit(fn):  # type: ignore[no-untyped-def]
        return numba.njit(cache=True)(fn)

    def _jit_inline(fn):  # type: ignore[no-untyped-def]
        return numba.njit(inline="always")(fn)
except ImportError:  # pragma: no cover
    def _jit(fn):  # type: ignore[no-untyped-def]
        return fn

    _jit_inline = _jit

_sfc64_step = _jit_inline(_sfc64_step)
_normal_slow = _jit(_normal_slow)
_normal = _jit_inline(_normal_value)
_raw_loop = _jit(_raw_kernel)
_fill_loop = _jit(_fill_kernel)


def sfc64_raw(state: NDArray[np.uint64], n: int) -> NDArray[np.uint64]:
    """The next ``n`` raw SFC64 words of ``state`` (advanced in place); for tests against numpy."""
    return _raw_loop(state, int(n))


class NormalStream:
    """A stream of standard normals (see the module docstring), seeded from a ``SeedSequence``."""

    def __init__(self, seed: np.random.SeedSequence) -> None:
        if not isinstance(seed, np.random.SeedSequence):
            raise SensorError(f"seed: must be a numpy.random.SeedSequence, got {type(seed).__name__}")
        words = np.random.SFC64(seed).state["state"]["state"]
        self.state = np.array(words, dtype=np.uint64)

    @classmethod
    def from_generator(cls, rng: np.random.Generator) -> NormalStream:
        """The stream of a (spawned) generator's seed sequence; ``rng`` itself is not advanced."""
        seq = getattr(rng.bit_generator, "seed_seq", None)
        if not isinstance(seq, np.random.SeedSequence):
            raise SensorError("rng: needs a Generator built from a SeedSequence (numpy.random.default_rng(seed) "
                              "or Generator.spawn)")
        return cls(seq)

    def fill(self, out: FloatArray, sigma: FloatArray) -> FloatArray:
        """``out (n, k) = sigma (k,) x N(0, 1)``, drawn row by row; returns ``out``."""
        if out.ndim != 2 or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise SensorError(f"out: expected a C-contiguous float64 (n, k) array, got {out.dtype} {out.shape}")
        s = np.ascontiguousarray(sigma, dtype=np.float64)
        if s.shape != (out.shape[1],):
            raise SensorError(f"sigma: expected {out.shape[1]} values, got shape {s.shape}")
        if out.shape[0]:
            _fill_loop(self.state, out, s)
        return out

    def standard_normal(self, n: int, k: int = 1) -> FloatArray:
        """The next ``n x k`` draws as ``(n, k)``."""
        return self.fill(np.empty((int(n), int(k))), np.ones(int(k)))
