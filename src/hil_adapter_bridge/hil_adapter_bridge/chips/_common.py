"""Helpers shared by the chip models: board rotations, quantisation, sample buffers.

Board rotation follows PX4's convention: a driver started with rotation ``R`` publishes
``body = R @ sensor_frd``, where ``sensor_frd`` is the chip output after the driver's own axis
flips. The emulator inverts that: ``sensor_frd = R.T @ body_frd``, then applies the chip's axis
convention (e.g. ICM-20689 +y left/+z up, IST8310 +z up) to get the raw register axes.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import BridgeError
from ._kernels import fill_uniform

__all__ = ['PX4_ROTATIONS', 'rotation_matrix', 'quantize_int16', 'is_scalar', 'SampleBuffer', 'ScalarSeries']

# PX4 enum Rotation -> (roll, pitch, yaw) in degrees (subset 0..15, the ones boards use).
PX4_ROTATIONS: dict[int, tuple[float, float, float]] = {
    0: (0, 0, 0), 1: (0, 0, 45), 2: (0, 0, 90), 3: (0, 0, 135), 4: (0, 0, 180), 5: (0, 0, 225),
    6: (0, 0, 270), 7: (0, 0, 315), 8: (180, 0, 0), 9: (180, 0, 45), 10: (180, 0, 90),
    11: (180, 0, 135), 12: (0, 180, 0), 13: (180, 0, 225), 14: (180, 0, 270), 15: (180, 0, 315),
}


def rotation_matrix(rotation: int | ArrayLike) -> NDArray[np.float64]:
    """Board rotation as a (3, 3) DCM ``R`` with ``body = R @ sensor``.

    ``rotation`` is a PX4 rotation id (0..15, see :data:`PX4_ROTATIONS`) or a (3, 3) orthonormal
    matrix. Entries that are within 1e-12 of an integer are snapped so 90-degree rotations are exact.
    """
    if isinstance(rotation, (int, np.integer)):
        if int(rotation) not in PX4_ROTATIONS:
            raise BridgeError(f'rotation: PX4 rotation id {rotation} unknown, allowed 0..15 or a 3x3 matrix')
        r, p, y = np.radians(PX4_ROTATIONS[int(rotation)])
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        m = np.array([
            [cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
            [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
            [-sp, sr * cp, cr * cp],
        ])
    else:
        m = np.asarray(rotation, dtype=np.float64)
        if m.shape != (3, 3) or not np.allclose(m @ m.T, np.eye(3), atol=1e-9) or np.linalg.det(m) < 0:
            raise BridgeError('rotation: expected a PX4 rotation id 0..15 or a proper 3x3 rotation matrix')
    snapped = np.round(m)
    m = np.where(np.abs(m - snapped) < 1e-12, snapped, m)
    return m


def is_scalar(x: ArrayLike) -> bool:
    """``np.ndim(x) == 0`` for numbers and arrays, without its per-call dispatch cost."""
    if isinstance(x, (int, float, np.generic)):
        return True
    return bool(np.ndim(x) == 0)


def quantize_int16(x: NDArray[np.float64]) -> NDArray[np.int16]:
    """Round to nearest and saturate to the int16 range (what a 16-bit ADC register holds)."""
    return np.clip(np.rint(x), -32768, 32767).astype(np.int16)


class SampleBuffer:
    """Time-stamped samples (time axis first) with zero-order-hold look-up, in preallocated arrays.

    The live samples are ``_t[lo:hi]`` / ``_v[lo:hi]``; ``push`` writes behind them (growing or
    compacting the arrays when full), ``trim`` moves ``lo``. ``value_at(t)`` returns the last sample
    at or before each ``t`` (zeros before the first sample). A batch starting before the newest
    buffered sample replaces the overlapped part (a re-sent batch).
    """

    def __init__(self, width: int, capacity: int = 1024) -> None:
        self.width = width
        self._t = np.zeros(capacity, dtype=np.int64)
        self._v = np.zeros((capacity, width), dtype=np.float64)
        self.lo = 0
        self.hi = 0

    @property
    def t_ns(self) -> np.ndarray:
        return self._t[self.lo:self.hi]

    @property
    def values(self) -> np.ndarray:
        return self._v[self.lo:self.hi]

    def push(self, t_ns: ArrayLike, values: ArrayLike, field: str, sorted_times: bool = False) -> None:
        """Queue samples ``values`` (N, width) at ``t_ns`` (N,); ``sorted_times`` skips that check."""
        t = t_ns if isinstance(t_ns, np.ndarray) and t_ns.dtype == np.int64 else \
            np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        v = np.asarray(values, dtype=np.float64)
        if v.ndim == 1 and len(t) == 1 and v.size == self.width:
            v = v.reshape(1, self.width)
        n = len(t)
        if v.shape != (n, self.width):
            raise BridgeError(f'{field}: expected shape ({n}, {self.width}), got {np.shape(values)}')
        if n == 0:
            return
        if not math.isfinite(float(v.sum())):
            raise BridgeError(f'{field}: samples must be finite')
        if not sorted_times and n > 1 and np.any(t[1:] < t[:-1]):
            raise BridgeError(f'{field}: sample times must be non-decreasing')
        if self.hi > self.lo and int(t[0]) < int(self._t[self.hi - 1]):
            self.hi = self.lo + int(np.searchsorted(self._t[self.lo:self.hi], t[0], side='left'))
        if self.hi + n > len(self._t):
            self._grow(n)
        self._t[self.hi:self.hi + n] = t
        self._v[self.hi:self.hi + n] = v
        self.hi += n

    def push_uniform(self, t0_ns: int, dt_ns: int, v: np.ndarray, field: str) -> None:
        """Fast path: ``v`` (N, width) float64 at ``t0_ns + i * dt_ns`` (one compiled call)."""
        n = v.shape[0]
        if n == 0:
            return
        keep = self.hi - self.lo                     # live samples before t0_ns (a re-sent batch replaces)
        if keep and t0_ns < int(self._t[self.hi - 1]):
            keep = int(np.searchsorted(self._t[self.lo:self.hi], t0_ns, side='left'))
        if self.lo + keep + n > len(self._t):
            self._grow(n)
        if not fill_uniform(self._t, self._v, self.lo + keep, t0_ns, dt_ns, v):
            raise BridgeError(f'{field}: samples must be finite')
        self.hi = self.lo + keep + n

    def _grow(self, n: int) -> None:
        live = self.hi - self.lo
        cap = max(len(self._t), 2 * (live + n))
        t_new = np.zeros(cap, dtype=np.int64)
        v_new = np.zeros((cap, self.width), dtype=np.float64)
        t_new[:live] = self._t[self.lo:self.hi]
        v_new[:live] = self._v[self.lo:self.hi]
        self._t, self._v, self.lo, self.hi = t_new, v_new, 0, live

    def index_at(self, t_ns: ArrayLike) -> np.ndarray:
        """Index (relative to ``lo``) of the last sample at or before each time (-1 when none)."""
        return np.searchsorted(self.t_ns, t_ns, side='right') - 1

    def has_before(self, t_ns: int) -> bool:
        return self.hi > self.lo and int(self._t[self.lo]) <= t_ns

    def value_at(self, t_ns: ArrayLike) -> np.ndarray:
        idx = self.index_at(t_ns)
        if self.hi == self.lo:
            return np.zeros((np.size(idx), self.width))
        out = self.values[np.maximum(idx, 0)]
        if np.size(idx) and idx.flat[0] < 0:
            out[idx < 0] = 0.0
        return out

    def trim(self, t_ns: int) -> None:
        i = int(np.searchsorted(self.t_ns, t_ns, side='right')) - 1
        if i > 0:
            self.lo += i


class ScalarSeries:
    """Few-per-second samples (tuples) with zero-order hold, in plain Python (bisect)."""

    def __init__(self, default: tuple[float, ...]) -> None:
        self.default = default
        self.t_ns: list[int] = []
        self.values: list[tuple[float, ...]] = []

    def push(self, t_ns: ArrayLike, columns: list[tuple[ArrayLike, int]], field: str) -> None:
        """Queue samples: ``columns`` = [(values, width)], values (N, width), (width,) for N = 1,
        (N,) for width 1, or a scalar broadcast to all times."""
        if is_scalar(t_ns) and all(is_scalar(c) and w == 1 for c, w in columns):
            row = tuple(float(c) for c, _ in columns)  # type: ignore[arg-type]  # fast path: one scalar sample
            if not all(math.isfinite(x) for x in row):
                raise BridgeError(f'{field}: samples must be finite')
            t0 = int(t_ns)  # type: ignore[arg-type]
            if self.t_ns and t0 < self.t_ns[-1]:
                k = bisect.bisect_left(self.t_ns, t0)
                del self.t_ns[k:], self.values[k:]
            self.t_ns.append(t0)
            self.values.append(row)
            return
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        n = len(t)
        parts = []
        for c, width in columns:
            a = np.asarray(c, dtype=np.float64)
            if a.ndim == 0:
                a = np.full((n, width), float(a))
            elif a.ndim == 1 and a.shape[0] == width and n == 1:
                a = a.reshape(1, width)
            elif a.ndim == 1 and width == 1 and a.shape[0] == n:
                a = a.reshape(n, 1)
            if a.shape != (n, width):
                raise BridgeError(f'{field}: expected shape ({n}, {width}), got {np.shape(c)}')
            parts.append(a)
        flat = np.hstack(parts) if parts else np.zeros((n, 0))
        if not np.isfinite(flat).all():
            raise BridgeError(f'{field}: samples must be finite')
        if n > 1 and np.any(t[1:] < t[:-1]):
            raise BridgeError(f'{field}: sample times must be non-decreasing')
        if self.t_ns and n and int(t[0]) < self.t_ns[-1]:
            k = bisect.bisect_left(self.t_ns, int(t[0]))
            del self.t_ns[k:], self.values[k:]
        self.t_ns.extend(int(x) for x in t)
        self.values.extend(tuple(float(x) for x in row) for row in flat)

    def push_scalar(self, t_ns: int, value: float, field: str) -> None:
        """Fast path: one sample of a width-1 series."""
        if not math.isfinite(value):
            raise BridgeError(f'{field}: samples must be finite')
        if self.t_ns and t_ns < self.t_ns[-1]:
            k = bisect.bisect_left(self.t_ns, t_ns)
            del self.t_ns[k:], self.values[k:]
        self.t_ns.append(t_ns)
        self.values.append((value,))

    def push_row(self, t_ns: int, row: tuple[float, ...], field: str) -> None:
        """Fast path: one sample given as a tuple of floats."""
        if not all(map(math.isfinite, row)):
            raise BridgeError(f'{field}: samples must be finite')
        if self.t_ns and t_ns < self.t_ns[-1]:
            k = bisect.bisect_left(self.t_ns, t_ns)
            del self.t_ns[k:], self.values[k:]
        self.t_ns.append(t_ns)
        self.values.append(row)

    def value_at(self, t_ns: int) -> tuple[float, ...]:
        k = bisect.bisect_right(self.t_ns, int(t_ns)) - 1
        if k < 0:
            return self.default
        if k > 8:                                   # keep the list short
            del self.t_ns[:k], self.values[:k]
            k = 0
        return self.values[k]
