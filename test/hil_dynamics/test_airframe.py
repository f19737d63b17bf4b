"""Airframe files -> Airframe (airframe.py): the shipped vehicles, the packed arrays, the control-effectiveness
matrix and mixer, defaults derived from the file, and bad files named by file, key and allowed values."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models import core as C
from hil_dynamics.models.airframe import KINDS, list_vehicles, load_airframe, vehicles_dir


def vehicle_dict(name: str) -> dict[str, Any]:
    """A fresh parsed copy of ``config/vehicles/<name>.yaml`` to modify."""
    return dict(yaml.safe_load((vehicles_dir() / f"{name}.yaml").read_text()))


def test_the_five_shipped_vehicles_load_with_their_kind() -> None:
    assert set(list_vehicles()) >= {"quad_x_f450", "hexa_x", "fixed_wing", "rover", "boat"}
    kinds = {name: load_airframe(name).kind for name in ("quad_x_f450", "hexa_x", "fixed_wing", "rover", "boat")}
    assert kinds == {"quad_x_f450": "multirotor", "hexa_x": "multirotor", "fixed_wing": "fixed_wing",
                     "rover": "rover", "boat": "boat"}
    assert set(kinds.values()) == set(KINDS)


def test_a_name_a_path_and_a_parsed_mapping_give_the_same_arrays() -> None:
    by_name = load_airframe("quad_x_f450")
    by_path = load_airframe(vehicles_dir() / "quad_x_f450.yaml")
    by_map = load_airframe(vehicle_dict("quad_x_f450"))
    for af in (by_path, by_map):
        for arr in ("P", "ACT", "CP", "G", "E", "MIX"):
            np.testing.assert_array_equal(getattr(af, arr), getattr(by_name, arr), err_msg=arr)
    assert by_name.actuator_names == ("m1_front_right", "m2_rear_left", "m3_front_left", "m4_rear_right")
    assert by_name.P[C.P_MASS] == 1.5
    np.testing.assert_array_equal(by_name.ACT[:, C.A_KT], 1.105e-5)
    np.testing.assert_array_equal(by_name.ACT[:, C.A_YAWSIGN], [1.0, 1.0, -1.0, -1.0])  # ccw, ccw, cw, cw


def test_control_effectiveness_matrix_of_the_quad_x() -> None:
    af = load_airframe("quad_x_f450")
    kt, kq, arm = 1.105e-5, 1.489e-7, 0.1591
    expected = np.array([
        [kt, kt, kt, kt],
        [-arm * kt, arm * kt, arm * kt, -arm * kt],
        [arm * kt, -arm * kt, arm * kt, -arm * kt],
        [kq, kq, -kq, -kq],
    ])
    np.testing.assert_allclose(af.E, expected, rtol=1e-12)
    np.testing.assert_allclose(af.E @ af.MIX, np.eye(4), atol=1e-9)


@pytest.mark.parametrize("name", ["quad_x_f450", "hexa_x"])
def test_hover_speeds_carry_the_weight_with_zero_moments(name: str) -> None:
    af = load_airframe(name)
    g = 9.80665
    w = af.hover_omega_radps(g)
    np.testing.assert_allclose(af.E @ w**2, [af.mass_kg * g, 0.0, 0.0, 0.0], atol=1e-9)
    with pytest.raises(DynamicsError, match="not a multirotor"):
        load_airframe("rover").hover_omega_radps(g)


def test_inertia_forms_and_their_inverse() -> None:
    v = vehicle_dict("quad_x_f450")
    v["inertia_kgm2"] = [0.02, 0.03, 0.04, 0.005]  # Ixx, Iyy, Izz, Ixz: the product enters with a minus sign
    af = load_airframe(v)
    J = np.array([[0.02, 0.0, -0.005], [0.0, 0.03, 0.0], [-0.005, 0.0, 0.04]])
    np.testing.assert_array_equal(af.inertia_kgm2, J)
    np.testing.assert_allclose(af.P[C.P_JINV : C.P_JINV + 9].reshape(3, 3) @ J, np.eye(3), atol=1e-12)
    v["inertia_kgm2"] = [[0.02, 0.0, 0.0], [0.0, 0.03, 0.0], [0.0, 0.0, 0.04]]
    np.testing.assert_array_equal(load_airframe(v).inertia_kgm2, np.diag([0.02, 0.03, 0.04]))


def test_default_gear_stiffness_gives_5_mm_static_deflection() -> None:
    af = load_airframe("quad_x_f450")  # the file gives no stiffness
    assert float(np.sum(af.CP[:, C.C_K])) * 0.005 == pytest.approx(af.mass_kg * 9.81, rel=1e-12)
    np.testing.assert_array_equal(af.CP[:, C.C_MU], 0.6)


def test_a_yaml_file_is_reloaded_when_it_changes(tmp_path: Path) -> None:
    v = vehicle_dict("quad_x_f450")
    path = tmp_path / "quad.yaml"
    path.write_text(yaml.safe_dump(v))
    assert load_airframe(path).mass_kg == 1.5
    v["mass_kg"] = 1.75
    path.write_text(yaml.safe_dump(v))
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert load_airframe(path).mass_kg == 1.75


def _with(change: dict[str, Any], base: str = "quad_x_f450") -> dict[str, Any]:
    v = vehicle_dict(base)
    v.update(change)
    return v


@pytest.mark.parametrize(
    ("vehicle", "match"),
    [
        ("no_such_vehicle", r"unknown; available \[.*quad_x_f450"),
        (_with({"wings": 2}), r"unknown keys \['wings'\]; allowed"),
        (_with({"kind": "blimp"}), r"kind: 'blimp' not allowed; allowed \['multirotor', 'fixed_wing'"),
        (_with({"mass_kg": -1.0}), r"mass_kg: -1.0 outside \(0.0, 10000.0\]"),
        (_with({"inertia_kgm2": [0.01, 0.02]}), r"inertia_kgm2: must be \[Ixx, Iyy, Izz\]"),
        (_with({"inertia_kgm2": [0.01, -0.02, 0.03]}), "symmetric positive definite"),
        (_with({"drag": {"force_n_per_mps2": [-1.0, 0.0, 0.0]}}), "drag: coefficients must be >= 0"),
        (_with({"contacts": []}), "needs ground contact points"),
        (_with({"actuators": []}), "actuators: required, a non-empty list"),
    ],
)
def test_a_bad_vehicle_names_the_key_and_the_allowed_values(vehicle: Any, match: str) -> None:
    with pytest.raises(DynamicsError, match=match):
        load_airframe(vehicle)


def test_a_multirotor_with_a_servo_or_too_few_rotors_is_refused() -> None:
    v = vehicle_dict("quad_x_f450")
    v["actuators"].append({"name": "flap", "type": "servo", "role": "aileron"})
    with pytest.raises(DynamicsError, match=r"actuators\[4\].type: a multirotor has no servo actuators"):
        load_airframe(v)
    v = vehicle_dict("quad_x_f450")
    v["actuators"] = v["actuators"][:3]
    with pytest.raises(DynamicsError, match="at least 4 rotors|cannot control"):
        load_airframe(v)
