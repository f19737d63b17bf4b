"""Frame conventions and the one place where they are converted (pure numpy; no ROS, no numba).

Every package that converts frames uses this module: the platform (hil_dynamics re-exports it as
``hil_dynamics.models.frames``) and the device under test (hil_autopilot, which may import only
hil_common and hil_msgs). Inside models: NED world, FRD body (the papers' equations and PX4). On ROS topics: REP-103
(ENU world, FLU body). Quaternions are Hamilton, scalar first (``wxyz``), and ``q_ned_frd``
rotates a body FRD vector into NED: ``v_ned = quat_rotate(q_ned_frd, v_frd)``.

Every function takes a single vector/quaternion or a stack of them: shapes ``(3,)`` / ``(N, 3)``
for vectors, ``(4,)`` / ``(N, 4)`` for quaternions, and returns the same leading shape.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Q_ENU_NED",
    "Q_FLU_FRD",
    "dcm_to_quat",
    "enu_to_ned",
    "euler_to_quat",
    "flu_to_frd",
    "frd_to_flu",
    "ned_to_enu",
    "quat_conj",
    "quat_mul",
    "quat_ned_frd_to_enu_flu",
    "quat_normalize",
    "quat_rotate",
    "quat_to_dcm",
    "quat_to_euler",
    "quat_to_yaw",
]

FloatArray = NDArray[np.float64]

# Rotation taking NED coordinates to ENU: x_enu = y_ned, y_enu = x_ned, z_enu = -z_ned.
# As a quaternion (ENU <- NED): 180 deg about the axis (1, 1, 0)/sqrt(2).
Q_ENU_NED: FloatArray = np.array([0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0])
# Rotation taking FRD coordinates to FLU: 180 deg about x.
Q_FLU_FRD: FloatArray = np.array([0.0, 1.0, 0.0, 0.0])


def ned_to_enu(v_ned: ArrayLike) -> FloatArray:
    """NED vector(s) ``(3,)``/``(N, 3)`` to ENU."""
    v = np.asarray(v_ned, dtype=float)
    out = np.negative(v)  # then x and y swapped in (no np.stack: 5x the cost on a few rows); same bits
    out[..., 0] = v[..., 1]
    out[..., 1] = v[..., 0]
    return out


def enu_to_ned(v_enu: ArrayLike) -> FloatArray:
    """ENU vector(s) to NED (the map is its own inverse)."""
    return ned_to_enu(v_enu)


def frd_to_flu(v_frd: ArrayLike) -> FloatArray:
    """Body FRD vector(s) ``(3,)``/``(N, 3)`` to FLU."""
    v = np.asarray(v_frd, dtype=float)
    out = np.negative(v)  # negation (not * -1: the same bits, NaN signs included), x copied back
    out[..., 0] = v[..., 0]
    return out


def flu_to_frd(v_flu: ArrayLike) -> FloatArray:
    """Body FLU vector(s) to FRD (the map is its own inverse)."""
    return frd_to_flu(v_flu)


def quat_normalize(q: ArrayLike) -> FloatArray:
    """Unit quaternion(s) ``(4,)``/``(N, 4)`` with a non-negative scalar part."""
    qa = np.asarray(q, dtype=float)
    n = np.linalg.norm(qa, axis=-1, keepdims=True)
    if np.any(n == 0.0):
        raise ValueError("quaternion of zero norm cannot be normalised")
    qa = qa / n
    return np.where(qa[..., :1] < 0.0, -qa, qa)


def quat_conj(q: ArrayLike) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_mul(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product ``p * q`` (apply ``q`` first, then ``p``)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quat_to_dcm(q: ArrayLike) -> FloatArray:
    """Rotation matrix ``(3, 3)``/``(N, 3, 3)`` of unit quaternion(s): ``v_a = R @ v_b`` for ``q_a_b``."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def dcm_to_quat(r: ArrayLike) -> FloatArray:
    """Unit quaternion(s) of rotation matrix(es) ``(3, 3)``/``(N, 3, 3)`` (Shepperd's method)."""
    r = np.asarray(r, dtype=float)
    flat = r.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for i, m in enumerate(flat):
        tr = m[0, 0] + m[1, 1] + m[2, 2]
        k = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + tr)
            out[i] = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            out[i] = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
            out[i] = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
            out[i] = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return quat_normalize(out.reshape(r.shape[:-2] + (4,)))


def quat_rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vector(s) ``v`` by unit quaternion(s) ``q`` (``q_a_b``, ``v`` in b -> result in a)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    u = q[..., 1:]
    w = q[..., :1]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.cross(a, b)`` of float vectors ``(..., 3)``, element for element the same operations
    (``a1 b2 - a2 b1``, ...), without its axis moves (5x faster on a few rows)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def euler_to_quat(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike) -> FloatArray:
    """``q_ned_frd`` from ZYX Euler angles (yaw, then pitch, then roll)."""
    cr, sr = np.cos(np.asarray(roll_rad) / 2), np.sin(np.asarray(roll_rad) / 2)
    cp, sp = np.cos(np.asarray(pitch_rad) / 2), np.sin(np.asarray(pitch_rad) / 2)
    cy, sy = np.cos(np.asarray(yaw_rad) / 2), np.sin(np.asarray(yaw_rad) / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def quat_to_euler(q: ArrayLike) -> FloatArray:
    """ZYX Euler angles ``[roll, pitch, yaw]`` in rad, shape ``(3,)``/``(N, 3)``.

    Pitch is clipped to +-90 deg at the singularity; the quaternion itself has none.
    """
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def quat_to_yaw(q: ArrayLike) -> FloatArray:
    """ZYX yaw (heading) in rad of quaternion(s) ``(4,)``/``(N, 4)``: the yaw of :func:`quat_to_euler`."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def quat_ned_frd_to_enu_flu(q_ned_frd: ArrayLike) -> FloatArray:
    """Attitude for ROS topics: ``q_enu_flu = Q_ENU_NED * q_ned_frd * Q_FLU_FRD^-1`` (wxyz)."""
    q = quat_mul(Q_ENU_NED, quat_mul(q_ned_frd, quat_conj(Q_FLU_FRD)))
    return quat_normalize(q)
