"""Helpers shared by the chip models: board rotations, quantisation, sample buffers.

Board rotation follows PX4's convention: a driver started with rotation ``R`` publishes
``body = R @ sensor_frd``, where ``sensor_frd`` is the chip output after the driver's own axis
flips. The emulator inverts that: ``sensor_frd = R.T @ body_frd``, then applies the chip's axis
convention (e.g. ICM-20689 +y left/+z up, IST8310 +z up) to get the raw register axes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import BridgeError

__all__ = ['PX4_ROTATIONS', 'rotation_matrix', 'quantize_int16', 'SampleBuffer']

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


def quantize_int16(x: NDArray[np.float64]) -> NDArray[np.int16]:
    """Round to nearest and saturate to the int16 range (what a 16-bit ADC register holds)."""
    return np.clip(np.rint(x), -32768, 32767).astype(np.int16)


class SampleBuffer:
    """Time-stamped samples (time axis first) with zero-order-hold look-up.

    Keeps samples sorted by time; ``value_at(t)`` returns the last sample at or before ``t``
    (rows of NaN before the first sample). ``trim(t)`` drops samples no longer needed for look-ups
    at times >= ``t`` (the last sample at or before ``t`` is kept).
    """

    def __init__(self, width: int) -> None:
        self.width = width
        self.t_ns = np.zeros(0, dtype=np.int64)
        self.values = np.zeros((0, width), dtype=np.float64)

    def push(self, t_ns: ArrayLike, values: ArrayLike, field: str) -> None:
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        v = np.asarray(values, dtype=np.float64)
        if v.ndim == 1 and len(t) == 1 and v.size == self.width:
            v = v.reshape(1, self.width)
        if v.shape != (len(t), self.width):
            raise BridgeError(f'{field}: expected shape ({len(t)}, {self.width}), got {np.shape(values)}')
        if len(t) == 0:
            return
        if not np.all(np.isfinite(v)):
            raise BridgeError(f'{field}: samples must be finite')
        if np.any(np.diff(t) < 0):
            raise BridgeError(f'{field}: sample times must be non-decreasing')
        if len(self.t_ns) and t[0] < self.t_ns[-1]:
            # A batch that overlaps the buffer replaces the overlapped part (re-sent batch).
            keep = self.t_ns < t[0]
            self.t_ns, self.values = self.t_ns[keep], self.values[keep]
        self.t_ns = np.concatenate([self.t_ns, t])
        self.values = np.concatenate([self.values, v])

    def index_at(self, t_ns: ArrayLike) -> NDArray[np.int64]:
        """Index of the last sample at or before each time (-1 when none)."""
        return np.searchsorted(self.t_ns, np.asarray(t_ns, dtype=np.int64), side='right') - 1

    def value_at(self, t_ns: ArrayLike) -> NDArray[np.float64]:
        idx = self.index_at(t_ns)
        out = np.full((np.size(idx), self.width), np.nan)
        ok = idx >= 0
        out[ok] = self.values[idx[ok]]
        return out

    def latest(self) -> NDArray[np.float64] | None:
        return self.values[-1] if len(self.t_ns) else None

    def trim(self, t_ns: int) -> None:
        i = int(np.searchsorted(self.t_ns, t_ns, side='right')) - 1
        if i > 0:
            self.t_ns, self.values = self.t_ns[i:], self.values[i:]
