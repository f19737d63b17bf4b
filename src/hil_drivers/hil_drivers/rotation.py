"""PX4 board rotations: a driver started with rotation ``R`` publishes ``body = R @ sensor_frd``.

The chip emulators (hil_adapter_bridge.chips) invert the same matrix to fill their registers, so the
one definition lives here, below both.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_drivers.errors import DriverError

__all__ = ["PX4_ROTATIONS", "rotation_matrix"]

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
            raise DriverError(f'rotation: PX4 rotation id {rotation} unknown, allowed 0..15 or a 3x3 matrix')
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
            raise DriverError('rotation: expected a PX4 rotation id 0..15 or a proper 3x3 rotation matrix')
    snapped = np.round(m)
    m = np.where(np.abs(m - snapped) < 1e-12, snapped, m)
    return m
