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
from hil_dynamics.models import core as L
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
        (_with({"wings": 2}), r"field 'wings': unknown key 'wings'; allowed: name, kind"),
        (_with({"kind": "blimp"}), r"field 'kind': unknown value 'blimp'; allowed: multirotor, fixed_wing"),
        (_with({"mass_kg": -1.0}), r"field 'mass_kg': -1 out of range; allowed: \(0, 10000\]"),
        (_with({"inertia_kgm2": [0.01, 0.02]}), r"field 'inertia_kgm2': must be \[Ixx, Iyy, Izz\]"),
        (_with({"inertia_kgm2": [0.01, -0.02, 0.03]}), "symmetric positive definite"),
        (_with({"drag": {"force_n_per_mps2": [-1.0, 0.0, 0.0]}}), r"field 'drag.force_n_per_mps2\[0\]': -1 out of range"),
        (_with({"contacts": []}), "needs ground contact points"),
        (_with({"actuators": []}), "field 'actuators': must not be empty"),
    ],
)
def test_a_bad_vehicle_names_the_key_and_the_allowed_values(vehicle: Any, match: str) -> None:
    with pytest.raises(DynamicsError, match=match):
        load_airframe(vehicle)


def test_a_multirotor_with_a_servo_or_too_few_rotors_is_refused() -> None:
    v = vehicle_dict("quad_x_f450")
    v["actuators"].append({"name": "flap", "type": "servo", "role": "aileron"})
    with pytest.raises(DynamicsError, match=r"field 'actuators\[4\].type': a multirotor has no servo actuators"):
        load_airframe(v)
    v = vehicle_dict("quad_x_f450")
    v["actuators"] = v["actuators"][:3]
    with pytest.raises(DynamicsError, match="at least 4 rotors|cannot control"):
        load_airframe(v)


# ---- the file reader (hil_common.config): file:line and field of every error
QUAD = vehicles_dir() / "quad_x_f450.yaml"


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = QUAD.read_text()
    assert old in text
    p = tmp_path / "quad.yaml"
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize("name", list_vehicles())
def test_each_shipped_vehicle_loads_with_its_actuators_in_channel_order(name: str) -> None:
    af = load_airframe(name)
    assert af.n_act == len(af.actuator_names) == len(set(af.actuator_names))
    assert af.mass_kg > 0 and np.all(np.linalg.eigvalsh(af.inertia_kgm2) > 0)


def test_the_quad_file_reads_into_the_packed_arrays() -> None:
    af = load_airframe("quad_x_f450")
    assert af.kind == "multirotor" and af.actuator_roles == ("rotor",) * 4
    np.testing.assert_array_equal(np.diag(af.inertia_kgm2), [1.745e-2, 1.745e-2, 3.175e-2])
    assert af.ACT[2, L.A_YAWSIGN] == -1.0  # m3 spins cw
    assert af.ACT[0, L.A_WMAX] == pytest.approx(646.53 + 324.68)
    np.testing.assert_array_equal(af.P[L.P_DAMPL : L.P_DAMPL + 3], 0.0)  # absent drag entry: zeros
    w = af.hover_omega_radps(9.81)
    assert np.all(w > 0) and np.allclose(w, w[0])


@pytest.mark.parametrize(("old", "new", "match"), [
    ("t_m_s: 0.0136}\n  - {name: m2", "t_m_s: -1}\n  - {name: m2",
     r"quad\.yaml:24: field 'actuators\[0\]\.t_m_s': -1 out of range; allowed: \(0, 5\]"),
    ("spin: cw", "spin: left",  # the first cw rotor: m3
     r"quad\.yaml:27: field 'actuators\[2\]\.spin': unknown value 'left'; allowed: ccw, cw"),
    ("mass_kg: 1.5\n", "mass_kg: 1.5\nmass_lb: 3.3\n",
     r"quad\.yaml:16: field 'mass_lb': unknown key 'mass_lb'; allowed: name, kind"),
    ("kind: multirotor", "kind: blimp",
     r"quad\.yaml:6: field 'kind': unknown value 'blimp'; allowed: multirotor, fixed_wing, rover, boat"),
    ("[1.745e-2, 1.745e-2, 3.175e-2]", "[1.745e-2, -1.0, 3.175e-2]",
     r"quad\.yaml:16: field 'inertia_kgm2': must be symmetric positive definite"),
    ("[1.745e-2, 1.745e-2, 3.175e-2]", "[1.745e-2, 1.745e-2]",
     r"quad\.yaml:16: field 'inertia_kgm2': must be \[Ixx, Iyy, Izz\]"),
    ("force_n_per_mps2: [6.579e-2, 6.579e-2, 6.579e-2]", "force_n_per_mps2: [6.579e-2, x, 6.579e-2]",
     r"quad\.yaml:18: field 'drag\.force_n_per_mps2\[1\]': must be a number, got 'x'"),
    ("{pos_frd_m: [0.10, -0.10, 0.12], friction: 0.6}", "{pos_frd_m: [0.10, -0.10, 0.12], wheel: yes}",
     r"quad\.yaml:33: field 'contacts\[1\]\.wheel': must be true or false, got 'yes'"),
    ("controller: {}", "controller: {rate_p: fast}",
     r"quad\.yaml:36: field 'controller\.rate_p': must be a number"),
    ("controller: {}", "controller: {rate_d: 1}",
     r"quad\.yaml:36: field 'controller\.rate_d': unknown key 'rate_d'; allowed: pos_p, vel_p"),
    ("name: m2_rear_left", "name: m1_front_right",
     r"quad\.yaml:25: field 'actuators\[1\]\.name': actuator names must be unique; 'm1_front_right' is also "
     r"actuators\[0\]"),
    ("mass_kg: 1.5", "mass_kg: [1.5", r"quad\.yaml:\d+: not valid YAML"),
])
def test_a_bad_vehicle_file_names_the_line_and_the_field(tmp_path: Path, old: str, new: str,
                                                         match: str) -> None:
    with pytest.raises(DynamicsError, match=match) as exc:
        load_airframe(_edited(tmp_path, old, new))
    assert str(tmp_path) in str(exc.value)


def test_an_inline_vehicle_mapping_is_named_by_its_name() -> None:
    with pytest.raises(DynamicsError, match=r"^vehicle tiny: field 'kind': required; allowed: multirotor"):
        load_airframe({"name": "tiny", "mass_kg": 1.0})
    with pytest.raises(DynamicsError, match=r"^vehicle tiny: field 'actuators': required"):
        load_airframe({"name": "tiny", "kind": "multirotor", "mass_kg": 1.0, "inertia_kgm2": [1, 1, 1]})


def test_a_vehicle_file_that_is_not_a_mapping_and_an_unknown_name_are_refused(tmp_path: Path) -> None:
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(DynamicsError, match=r"list\.yaml:1: a vehicle file must be a mapping with keys name, kind"):
        load_airframe(p)
    with pytest.raises(DynamicsError, match=r"vehicle: 'zeppelin' unknown; available \[.*quad_x_f450"):
        load_airframe("zeppelin")


@pytest.mark.parametrize(("vehicle", "old", "new", "match"), [
    ("fixed_wing", "  wing_area_m2: 0.55\n", "  wing_area_m2: 0.0\n",
     r"fw\.yaml:16: field 'aero\.wing_area_m2': wing_area_m2, span_m and chord_m must be > 0"),
    ("fixed_wing", "  wing_area_m2: 0.55\n", "",
     r"fw\.yaml:16: field 'aero\.wing_area_m2': required \(a number\)"),
    ("rover", "{pos_frd_m: [0.165, 0.14, 0.08], wheel: true,", "{pos_frd_m: [0.165, 0.14, 0.08], wheel: false,",
     r"fw\.yaml:26: field 'contacts\[0\]\.wheel': rover contact points must be wheels"),
])
def test_kind_specific_blocks_name_their_line(tmp_path: Path, vehicle: str, old: str, new: str, match: str) -> None:
    text = (vehicles_dir() / f"{vehicle}.yaml").read_text()
    assert old in text
    p = tmp_path / "fw.yaml"
    p.write_text(text.replace(old, new, 1))
    with pytest.raises(DynamicsError, match=match):
        load_airframe(p)
