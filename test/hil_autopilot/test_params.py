"""Parameter files, mission items and the mixer: what a user editing a file or a mission would notice."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_autopilot.errors import AutopilotError
from hil_autopilot.models import core as C
from hil_autopilot.models.mission import MissionItem, compile_mission
from hil_autopilot.models.params import effectiveness_matrix, find_params, load_params, pack, params_dir
from hil_common.errors import HilError


@pytest.mark.parametrize(("vehicle", "n"), [("quad_x_f450", 4), ("hexa_x", 6)])
def test_shipped_files_load_with_their_rotor_count(vehicle: str, n: int) -> None:
    p = load_params(vehicle)
    assert p.vehicle == vehicle and p.n_act == n
    PRM, ROT, MIX = pack(p)
    assert PRM.shape == (C.P_N,) and ROT.shape == (n, C.R_N) and MIX.shape == (n, 4)
    # the hover throttle written in the file agrees with the thrust curve (within 0.01)
    af = p.airframe
    r = af.rotors[0]
    w = math.sqrt(af.mass_kg * PRM[C.P_G] / n / r.k_thrust_n_per_radps2)
    assert abs((w - r.omega_b_radps) / r.c_r_radps - af.hover_throttle) < 0.01


def test_unknown_key_names_the_key_and_the_allowed_ones(tmp_path) -> None:  # noqa: ANN001
    f = tmp_path / "bad.yaml"
    f.write_text((params_dir() / "quad_x_f450.yaml").read_text().replace("pos_p:", "pos_gain:"))
    line = 1 + next(i for i, t in enumerate((params_dir() / "quad_x_f450.yaml").read_text().splitlines())
                    if t.startswith("  pos_p:"))
    with pytest.raises(AutopilotError, match=rf"bad.yaml:{line}: field 'control.pos_gain': unknown key 'pos_gain'; "
                                             r"allowed: .*pos_p") as exc:
        load_params(f)
    assert isinstance(exc.value, HilError) and exc.value.field == "control.pos_gain"


def test_numbers_are_read_as_yaml_1_2_writes_them_and_a_bad_one_names_its_line(tmp_path) -> None:  # noqa: ANN001
    text = (params_dir() / "quad_x_f450.yaml").read_text()
    assert "gyro_bias_noise_radps2: 0.001 " in text
    f = tmp_path / "sci.yaml"
    f.write_text(text.replace("gyro_bias_noise_radps2: 0.001 ", "gyro_bias_noise_radps2: 1e-3 "))
    assert load_params(f).ekf.gyro_bias_noise_radps2 == 0.001  # YAML 1.1 would read the string '1e-3'
    line = 1 + next(i for i, t in enumerate(text.splitlines()) if t.lstrip().startswith("gyro_bias_noise_radps2:"))
    f.write_text(text.replace("gyro_bias_noise_radps2: 0.001 ", "gyro_bias_noise_radps2: fast "))
    with pytest.raises(AutopilotError, match=rf"sci.yaml:{line}: field 'ekf.gyro_bias_noise_radps2': must be a "
                                             r"number, got 'fast'"):
        load_params(f)


def test_bad_choice_and_range_are_named() -> None:
    base = {"vehicle": "q", "airframe": {"mass_kg": 1.0, "inertia_kgm2": [0.01, 0.01, 0.02], "hover_throttle": 0.4,
                                         "rotors": [{"pos_frd_m": [0.1 * math.cos(a), 0.1 * math.sin(a), 0], "spin": s,
                                                     "k_thrust_n_per_radps2": 1e-5, "c_r_radps": 600,
                                                     "omega_b_radps": 300, "k_torque_nm_per_radps2": 1e-7}
                                                    for a, s in ((0.8, "ccw"), (3.9, "ccw"), (-0.8, "cw"), (2.4, "cw"))]}}
    assert load_params(base).n_act == 4
    with pytest.raises(AutopilotError, match=r"<mapping>: field 'failsafe.gnss_loss_action': unknown value 'rtl'; "
                                             r"allowed: none, altitude_hold, land$"):
        load_params({**base, "failsafe": {"gnss_loss_action": "rtl"}})
    with pytest.raises(AutopilotError, match=r"field 'control.tilt_max_deg': 95 out of range; allowed: \[5, 89\]"):
        load_params({**base, "control": {"tilt_max_deg": 95}})
    with pytest.raises(AutopilotError, match=r"field 'airframe.rotors\[1\].spin': unknown value 'left'; allowed: ccw, cw"):
        bad = {**base, "airframe": {**base["airframe"], "rotors": [dict(r) for r in base["airframe"]["rotors"]]}}
        bad["airframe"]["rotors"][1]["spin"] = "left"
        load_params(bad)
    with pytest.raises(AutopilotError, match=r"^params: no autopilot parameter file 'no_such_vehicle'; allowed: "
                                             r"hexa_x, quad_x_f450 \(config/autopilot\) or a .yaml path$"):
        load_params("no_such_vehicle")


def test_the_one_lookup_follows_hil_root(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    (tmp_path / "config" / "campaigns").mkdir(parents=True)
    (tmp_path / "config" / "autopilot").mkdir()
    own = tmp_path / "config" / "autopilot" / "quad_x_f450.yaml"
    own.write_text((params_dir() / "quad_x_f450.yaml").read_text().replace("vehicle: quad_x_f450", "vehicle: mine"))
    monkeypatch.setenv("HIL_ROOT", str(tmp_path))
    assert params_dir() == tmp_path / "config" / "autopilot" and find_params("quad_x_f450") == own
    assert load_params("quad_x_f450").vehicle == "mine" and find_params("hexa_x") is None
    assert find_params(own) == own and find_params(tmp_path / "none.yaml") is None


def test_mixer_reproduces_the_demand_when_unsaturated() -> None:
    for vehicle in ("quad_x_f450", "hexa_x"):
        p = load_params(vehicle)
        PRM, ROT, MIX = pack(p)
        E = effectiveness_matrix(p.airframe)
        U = np.zeros(p.n_act + 1)
        demand = np.array([p.airframe.mass_kg * 9.8, 0.05, -0.08, 0.01])
        C.mix(PRM, ROT, MIX, *demand, U, True)
        w = ROT[:, C.R_CR] * U[:-1] + ROT[:, C.R_WB]
        np.testing.assert_allclose(E @ w**2, demand, rtol=1e-9, atol=1e-9)
        assert U[-1] == 1.0


def test_mixer_keeps_roll_and_gives_up_yaw_when_saturated() -> None:
    p = load_params("quad_x_f450")
    PRM, ROT, MIX = pack(p)
    E = effectiveness_matrix(p.airframe)
    U = np.zeros(5)
    demand = np.array([14.7, 0.8, 0.0, 0.3])  # roll 0.8 N m needs nearly the whole range; yaw cannot fit
    C.mix(PRM, ROT, MIX, *demand, U, True)
    assert np.all((U[:-1] >= 0.0) & (U[:-1] <= 1.0))
    got = E @ (ROT[:, C.R_CR] * U[:-1] + ROT[:, C.R_WB]) ** 2
    assert got[1] == pytest.approx(0.8, rel=0.02)  # roll kept
    assert abs(got[3]) < 0.3  # yaw reduced
    C.mix(PRM, ROT, MIX, *demand, U, False)
    assert np.all(U == 0.0)  # disarmed: zero commands and armed flag


def test_mission_items_compile_and_bad_ones_are_named() -> None:
    mis = compile_mission([MissionItem("takeoff", (math.nan, math.nan, -5.0), rate_mps=1.0),
                           MissionItem("goto", (10.0, 0.0, -5.0), speed_mps=2.0, acceptance_m=1.0),
                           MissionItem("orbit", (0.0, 0.0, -5.0), radius_m=5.0, speed_mps=2.0, direction=-1.0),
                           MissionItem("land")])
    assert mis.shape == (4, C.M_N)
    assert list(mis[:, C.M_KIND]) == [C.ITEM_TAKEOFF, C.ITEM_GOTO, C.ITEM_ORBIT, C.ITEM_LAND]
    with pytest.raises(AutopilotError, match=r"mission\[0\].kind: 'rtl' unknown; allowed \['hold', 'goto'"):
        compile_mission([MissionItem("rtl")])
    with pytest.raises(AutopilotError, match=r"mission\[1\]: a goto needs pos_ned_m"):
        compile_mission([MissionItem("hold"), MissionItem("goto")])
    with pytest.raises(AutopilotError, match=r"mission\[0\].direction"):
        compile_mission([MissionItem("orbit", (0.0, 0.0, -5.0), radius_m=5.0, direction=2.0)])
