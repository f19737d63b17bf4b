"""Frame conventions and quaternion helpers (frames.py) against hand cases and scipy's Rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hil_dynamics.models.frames import (
    dcm_to_quat,
    enu_to_ned,
    euler_to_quat,
    flu_to_frd,
    frd_to_flu,
    ned_to_enu,
    quat_conj,
    quat_mul,
    quat_ned_frd_to_enu_flu,
    quat_normalize,
    quat_rotate,
    quat_to_dcm,
    quat_to_euler,
)

TOL = 1e-12


def random_quats(n: int, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return quat_normalize(q)


def test_ned_enu_and_frd_flu_swap_and_flip_axes() -> None:
    np.testing.assert_array_equal(ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])  # north -> y, down -> -up
    np.testing.assert_array_equal(frd_to_flu([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])  # right -> -left
    v = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(enu_to_ned(ned_to_enu(v)), v)
    np.testing.assert_array_equal(flu_to_frd(frd_to_flu(v)), v)


def test_euler_angles_are_zyx_as_scipy_intrinsic_zyx() -> None:
    rng = np.random.default_rng(1)
    rpy = np.column_stack([rng.uniform(-math.pi, math.pi, 50), rng.uniform(-1.5, 1.5, 50),
                           rng.uniform(-math.pi, math.pi, 50)])
    q = euler_to_quat(rpy[:, 0], rpy[:, 1], rpy[:, 2])
    ref = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_quat()  # x, y, z, w
    ref_wxyz = np.column_stack([ref[:, 3], ref[:, :3]])
    sign = np.sign(np.sum(q * ref_wxyz, axis=1, keepdims=True))  # q and -q are the same rotation
    np.testing.assert_allclose(q, sign * ref_wxyz, atol=TOL)
    np.testing.assert_allclose(quat_to_euler(q), rpy, atol=1e-9)


def test_yaw_90_deg_turns_the_nose_east_and_pitch_up_raises_it() -> None:
    np.testing.assert_allclose(quat_rotate(euler_to_quat(0.0, 0.0, math.pi / 2), [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0],
                               atol=TOL)
    # pitch up: the nose points up, i.e. to -down
    np.testing.assert_allclose(quat_rotate(euler_to_quat(0.0, math.radians(30.0), 0.0), [1.0, 0.0, 0.0]),
                               [math.cos(math.radians(30.0)), 0.0, -0.5], atol=TOL)
    # roll right: the right wing goes down
    np.testing.assert_allclose(quat_rotate(euler_to_quat(math.radians(30.0), 0.0, 0.0), [0.0, 1.0, 0.0]),
                               [0.0, math.cos(math.radians(30.0)), 0.5], atol=TOL)


def test_rotation_matrix_rotate_and_product_agree() -> None:
    q = random_quats(40)
    p = random_quats(40, seed=2)
    v = np.random.default_rng(3).normal(size=(40, 3))
    R = quat_to_dcm(q)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", R, v), quat_rotate(q, v), atol=TOL)
    ref = Rotation.from_quat(np.column_stack([q[:, 1:], q[:, 0]])).as_matrix()
    np.testing.assert_allclose(R, ref, atol=TOL)
    # p * q applies q first
    np.testing.assert_allclose(quat_rotate(quat_mul(p, q), v), quat_rotate(p, quat_rotate(q, v)), atol=TOL)
    np.testing.assert_allclose(quat_rotate(quat_conj(q), quat_rotate(q, v)), v, atol=TOL)


def test_dcm_to_quat_inverts_quat_to_dcm_on_every_branch() -> None:
    # random attitudes plus 180 deg turns about x, y and z (the branches where the trace is small)
    q = np.vstack([random_quats(30, seed=4), [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]])
    back = dcm_to_quat(quat_to_dcm(q))
    np.testing.assert_allclose(back, quat_normalize(q), atol=1e-12)
    assert dcm_to_quat(np.eye(3)).shape == (4,)


def test_normalize_gives_a_unit_quaternion_with_a_non_negative_scalar() -> None:
    q = quat_normalize([-2.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(q, [1.0, 0.0, 0.0, 0.0])
    assert np.all(quat_normalize(random_quats(20) * -3.0)[:, 0] >= 0.0)
    with pytest.raises(ValueError, match="zero norm"):
        quat_normalize([0.0, 0.0, 0.0, 0.0])


def test_pitch_is_clipped_at_the_singularity() -> None:
    rpy = quat_to_euler(euler_to_quat(0.0, math.pi / 2, 0.0) * (1.0 + 1e-12))
    assert rpy[1] == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(
    ("yaw_deg", "forward_enu"),
    [(0.0, [0.0, 1.0, 0.0]), (90.0, [1.0, 0.0, 0.0]), (180.0, [0.0, -1.0, 0.0])],
)
def test_ros_attitude_maps_the_body_axes_to_enu(yaw_deg: float, forward_enu: list[float]) -> None:
    q_ned_frd = euler_to_quat(0.0, 0.0, math.radians(yaw_deg))
    q = quat_ned_frd_to_enu_flu(q_ned_frd)
    # FLU forward = FRD forward; FLU up = -FRD down, expressed in ENU
    np.testing.assert_allclose(quat_rotate(q, [1.0, 0.0, 0.0]), forward_enu, atol=TOL)
    np.testing.assert_allclose(quat_rotate(q, [0.0, 0.0, 1.0]), [0.0, 0.0, 1.0], atol=TOL)
    # and any FLU vector agrees with rotating in NED/FRD and converting
    v_flu = np.array([0.3, -1.2, 0.7])
    np.testing.assert_allclose(quat_rotate(q, v_flu), ned_to_enu(quat_rotate(q_ned_frd, flu_to_frd(v_flu))),
                               atol=TOL)
