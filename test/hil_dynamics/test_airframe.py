"""Airframe files: the shipped vehicles load; a bad file names file:line, the field and the allowed values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models import core as L
from hil_dynamics.models.airframe import list_vehicles, load_airframe, vehicles_dir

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
