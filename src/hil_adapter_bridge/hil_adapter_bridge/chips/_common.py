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

from hil_drivers.errors import DriverError
from hil_drivers.rotation import PX4_ROTATIONS
from hil_drivers.rotation import rotation_matrix as _rotation_matrix

from ..errors import BridgeError

__all__ = ['PX4_ROTATIONS', 'rotation_matrix', 'quantize_int16', 'is_scalar', 'SampleStreams', 'ScalarSeries']


def rotation_matrix(rotation: int | ArrayLike) -> NDArray[np.float64]:
    """Board rotation as a (3, 3) DCM ``R`` with ``body = R @ sensor`` (``hil_drivers.rotation``, the
    drivers' definition; a bad rotation raises :class:`BridgeError` here)."""
    try:
        return _rotation_matrix(rotation)
    except DriverError as e:
        raise BridgeError(str(e)) from e


def is_scalar(x: ArrayLike) -> bool:
    """``np.ndim(x) == 0`` for numbers and arrays, without its per-call dispatch cost."""
    if isinstance(x, (int, float, np.generic)):
        return True
    return bool(np.ndim(x) == 0)


def quantize_int16(x: NDArray[np.float64]) -> NDArray[np.int16]:
    """Round to nearest and saturate to the int16 range (what a 16-bit ADC register holds)."""
    return np.clip(np.rint(x), -32768, 32767).astype(np.int16)


class SampleStreams:
    """``S`` time-stamped sample streams of one width in preallocated arrays, shaped for the kernels.

    Stream ``s`` holds its live samples in rows ``bounds[s, 0] <= i < bounds[s, 1]`` of ``t[s]``
    (int64 [ns], non-decreasing) and ``v[s]`` (float64, (width,) per row). The compiled kernels
    write behind the live rows (``_kernels.push_pair``) and move the start when the sampling clock
    has passed a sample (``_kernels.icm_sample_ticks``); :meth:`grow` compacts the streams to row 0
    and enlarges the arrays when a batch does not fit.
    """

    def __init__(self, n_streams: int, width: int, capacity: int = 1024) -> None:
        self.t = np.zeros((n_streams, capacity), dtype=np.int64)
        self.v = np.zeros((n_streams, capacity, width), dtype=np.float64)
        self.bounds = np.zeros((n_streams, 2), dtype=np.int64)

    def grow(self, n: int) -> None:
        """Room for ``n`` more samples behind the live rows of every stream."""
        live = self.bounds[:, 1] - self.bounds[:, 0]
        cap = max(self.t.shape[1], 2 * (int(live.max()) + n))
        t_new = np.zeros((self.t.shape[0], cap), dtype=np.int64)
        v_new = np.zeros((self.v.shape[0], cap, self.v.shape[2]), dtype=np.float64)
        for k, (lo, hi) in enumerate(self.bounds.tolist()):
            t_new[k, :hi - lo] = self.t[k, lo:hi]
            v_new[k, :hi - lo] = self.v[k, lo:hi]
        self.t, self.v = t_new, v_new
        self.bounds[:, 1] = live
        self.bounds[:, 0] = 0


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
