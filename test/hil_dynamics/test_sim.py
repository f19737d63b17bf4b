"""Rigid-body physics of the numba core: equilibrium, free fall, torque-free rotation, contact, eq. 1, wind,
determinism and the stepping interface."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models import core as C
from hil_dynamics.models.environment import gravity_wgs84_mps2
from hil_dynamics.models.frames import euler_to_quat, quat_rotate
from hil_dynamics.models.sim import DEFAULT_HOME_LLA, Simulator, WindModel, simulate
from hil_dynamics.models.state import TRUTH_FIELDS, TruthBatch

HOVER = {"type": "hover", "alt_m": 10.0}


def thrust_n(sim: Simulator) -> float:
    af = sim.airframe
    w = sim.actuator_states
    return float(np.sum(af.ACT[:, C.A_KT] * w**2))


# --------------------------------------------------------------------------------------- equilibrium
HOVER_DRIFT_TOL_M = 1e-9
HOVER_THRUST_REL_TOL = 1e-9


def test_hover_is_an_equilibrium_with_thrust_equal_to_weight() -> None:
    sim = Simulator("quad_x_f450", HOVER, seed=0)
    tb = sim.run(10_000)
    assert np.max(np.abs(tb.pos_ned_m - [0.0, 0.0, -10.0])) < HOVER_DRIFT_TOL_M
    assert np.max(np.abs(tb.vel_ned_mps)) < 1e-9
    g = gravity_wgs84_mps2(DEFAULT_HOME_LLA[0], DEFAULT_HOME_LLA[2] + 10.0)
    assert thrust_n(sim) == pytest.approx(1.5 * g, rel=HOVER_THRUST_REL_TOL)
    # an ideal accelerometer at the CG reads -g on the body z axis (thrust per unit mass, up)
    np.testing.assert_allclose(tb.specific_force_frd_mps2[-1], [0.0, 0.0, -g], atol=1e-9)
    assert not tb.on_ground.any()


def test_hover_holds_position_at_2_khz_too() -> None:
    tb = simulate("quad_x_f450", HOVER, 5.0, rate_hz=2000, seed=0)
    assert len(tb) == 10_000
    assert tb.t_ns[1] == 500_000
    assert np.max(np.abs(tb.pos_ned_m - [0.0, 0.0, -10.0])) < HOVER_DRIFT_TOL_M


# --------------------------------------------------------------------------------------- free fall
FREE_FALL_TOL_M = 1e-6  # RK4 is exact for constant acceleration; g varies 3e-6 /m with height


def test_free_fall_follows_half_g_t_squared(bare_quad: dict[str, Any]) -> None:
    sim = Simulator(bare_quad, {"type": "hover", "alt_m": 200.0}, seed=0)
    sim.set_state(actuator_states=np.zeros(4))
    rows = [sim.state_row()] + [sim.step(np.zeros(4), armed=False) for _ in range(3000)]
    t = 3.0
    g0 = gravity_wgs84_mps2(DEFAULT_HOME_LLA[0], DEFAULT_HOME_LLA[2] + 200.0)
    # with constant g: within what the gravity gradient (3.1e-6 /s^2 per m over the 44 m drop) explains
    assert rows[-1].pos_ned_m[0, 2] == pytest.approx(-200.0 + 0.5 * g0 * t * t, abs=5e-4)
    # exactly: integrate the reported gravity (trapezoid) and compare
    g = np.array([r.gravity_ned_mps2[0, 2] for r in rows])
    v_ref = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * 1e-3)])
    z_ref = -200.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v_ref[1:] + v_ref[:-1]) * 1e-3)])
    z = np.array([r.pos_ned_m[0, 2] for r in rows])
    v = np.array([r.vel_ned_mps[0, 2] for r in rows])
    assert np.max(np.abs(v - v_ref)) < FREE_FALL_TOL_M
    assert np.max(np.abs(z - z_ref)) < FREE_FALL_TOL_M
    # free fall: the accelerometer reads zero, the kinematic acceleration is gravity
    np.testing.assert_allclose(rows[-1].specific_force_frd_mps2[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(rows[-1].accel_ned_mps2[0], rows[-1].gravity_ned_mps2[0], atol=1e-12)
    assert g[-1] > g[0]  # gravity grows as the body falls


# --------------------------------------------------------------------------------------- rotation
def asymmetric_body() -> dict[str, Any]:
    """A torque-free test body: distinct principal inertias with a product of inertia, no drag, no contacts."""
    return {
        "name": "tumbler",
        "kind": "multirotor",
        "mass_kg": 2.0,
        "inertia_kgm2": [[0.05, 0.0, -0.01], [0.0, 0.08, 0.0], [-0.01, 0.0, 0.12]],
        "actuators": [
            {"type": "motor", "pos_frd_m": [0.2 * math.cos(a), 0.2 * math.sin(a), 0.0],
             "spin": "ccw" if i < 2 else "cw", "k_thrust_n_per_radps2": 1e-5,
             "k_torque_nm_per_radps2": 1e-7, "c_r_radps": 600.0, "omega_b_radps": 300.0, "t_m_s": 0.02}
            for i, a in enumerate(np.radians([45.0, 225.0, 135.0, 315.0]))
        ],
        "contacts": [{"pos_frd_m": [0.0, 0.0, 0.1]}],
    }


ENERGY_REL_TOL = 1e-9
MOMENTUM_REL_TOL = 1e-9


def test_torque_free_rotation_conserves_angular_momentum_and_energy() -> None:
    sim = Simulator(asymmetric_body(), {"type": "hover", "alt_m": 500.0}, seed=0)
    # spin near the intermediate axis: the body tumbles (Dzhanibekov), pitch passes +-90 deg
    sim.set_state(omega_frd_radps=[0.05, 3.0, 0.05], actuator_states=np.zeros(4))
    J = sim.airframe.inertia_kgm2
    h0 = e0 = None
    pitch = []
    for _ in range(10_000):
        row = sim.step(np.zeros(4), armed=False)
        w = row.omega_frd_radps[0]
        q = row.quat_wxyz[0]
        h = quat_rotate(q, J @ w)  # angular momentum in the inertial frame
        e = 0.5 * w @ J @ w
        if h0 is None:
            h0, e0 = h, e
        assert abs(np.linalg.norm(q) - 1.0) < 1e-12
        pitch.append(row.euler_rpy_rad[0, 1])
    np.testing.assert_allclose(h, h0, rtol=0, atol=MOMENTUM_REL_TOL * np.linalg.norm(h0) * 10)
    assert e == pytest.approx(e0, rel=ENERGY_REL_TOL)
    assert max(np.abs(pitch)) > math.radians(89.0)  # went through the Euler singularity unharmed
    assert np.std(row.omega_frd_radps) > 0  # and is really rotating


# --------------------------------------------------------------------------------------- ground contact
def test_a_dropped_quadrotor_comes_to_rest_on_its_gear() -> None:
    sim = Simulator("quad_x_f450", {"type": "hover", "alt_m": 0.5}, seed=0)
    sim.set_state(actuator_states=np.zeros(4))
    for _ in range(4000):
        row = sim.step(np.zeros(4), armed=False)
    assert row.on_ground[0]
    assert np.max(np.abs(row.vel_ned_mps)) < 1e-4
    g = gravity_wgs84_mps2(DEFAULT_HOME_LLA[0], DEFAULT_HOME_LLA[2])
    k_sum = float(sim.airframe.CP[:, C.C_K].sum())
    rest_z = 1.5 * g / k_sum - 0.12  # springs carry the weight; feet 0.12 m below the CG
    assert row.pos_ned_m[0, 2] == pytest.approx(rest_z, abs=1e-4)
    # at rest the accelerometer reads 1 g upwards
    np.testing.assert_allclose(row.specific_force_frd_mps2[0], [0.0, 0.0, -g], atol=1e-3)


def test_contact_bounces_die_out_quickly() -> None:
    tb = Simulator("quad_x_f450", {"type": "hover", "alt_m": 1.0}, seed=0)
    tb.set_state(actuator_states=np.zeros(4))
    z = np.array([tb.step(np.zeros(4), armed=False).pos_ned_m[0, 2] for _ in range(3000)])
    vz = np.diff(z)
    # count reversals of the vertical motion after touchdown that exceed 1 mm/s
    moving = np.abs(vz) > 1e-6
    reversals = np.sum(np.diff(np.sign(vz[moving])) != 0)
    assert reversals <= 3
    assert np.ptp(z[-500:]) < 1e-6


def test_a_rover_parked_on_the_ground_stays_put() -> None:
    sim = Simulator("rover", {"type": "mission", "legs": [{"leg": "hold"}]}, seed=0)
    tb = sim.run(3000)
    assert tb.on_ground.all()
    assert np.max(np.abs(tb.pos_ned_m - tb.pos_ned_m[0])) < 1e-4
    assert np.max(np.abs(tb.vel_ned_mps[-1])) < 1e-6


# --------------------------------------------------------------------------------------- actuators
def test_motor_speed_follows_the_first_order_lag_of_eq_1() -> None:
    sim = Simulator("quad_x_f450", HOVER, seed=0)
    a = sim.airframe.ACT[0]
    w0 = sim.actuator_states[0]
    sigma = 0.8
    target = a[C.A_CR] * sigma + a[C.A_WB]
    tm = a[C.A_TAU]
    steps = round(tm * 1000)
    for _ in range(steps):
        sim.step(np.full(4, sigma))
    expected = target + (w0 - target) * math.exp(-steps * 1e-3 / tm)
    assert sim.actuator_states[0] == pytest.approx(expected, rel=1e-6)


def test_throttle_saturates_at_full_speed() -> None:
    sim = Simulator("quad_x_f450", HOVER, seed=0)
    for _ in range(300):
        sim.step(np.full(4, 7.0))
    a = sim.airframe.ACT[0]
    assert sim.actuator_states[0] == pytest.approx(a[C.A_CR] + a[C.A_WB], rel=1e-6)


# --------------------------------------------------------------------------------------- wind
def test_airspeed_is_the_ground_velocity_minus_the_wind() -> None:
    wind = {"speed_mps": 5.0, "from_deg": 90.0}  # from the east: blows towards the west
    tb = simulate("quad_x_f450", {"type": "cruise", "alt_m": 10.0, "speed_mps": 3.0}, 10.0, seed=0, wind=wind)
    np.testing.assert_allclose(tb.wind_ned_mps, np.tile([0.0, -5.0, 0.0], (len(tb), 1)), atol=1e-12)
    from hil_dynamics.models.frames import quat_conj

    air_frd = quat_rotate(quat_conj(tb.quat_wxyz), tb.vel_ned_mps - tb.wind_ned_mps)
    np.testing.assert_allclose(tb.airspeed_frd_mps, air_frd, atol=1e-9)
    assert abs(tb.pos_ned_m[-1, 1]) < 0.5  # the controller holds the track against the crosswind


GUST_SIGMA_REL_TOL = 0.25


def test_gusts_have_the_configured_intensity_and_replay_with_the_seed() -> None:
    wind = {"gust_std_mps": [1.0, 1.0, 0.5], "gust_tau_s": [0.5, 0.5, 0.5]}
    a = simulate("quad_x_f450", HOVER, 40.0, seed=11, wind=wind)
    b = simulate("quad_x_f450", HOVER, 40.0, seed=11, wind=wind)
    c = simulate("quad_x_f450", HOVER, 40.0, seed=12, wind=wind)
    np.testing.assert_allclose(np.std(a.wind_ned_mps, axis=0), [1.0, 1.0, 0.5], rtol=GUST_SIGMA_REL_TOL)
    np.testing.assert_array_equal(a.wind_ned_mps, b.wind_ned_mps)
    assert not np.array_equal(a.wind_ned_mps, c.wind_ned_mps)
    assert np.max(np.hypot(a.pos_ned_m[:, 0], a.pos_ned_m[:, 1])) < 1.0  # still hovers in gusts


def test_the_campaign_wind_block_is_taken_as_it_is() -> None:
    # a campaign writes one gust std and one correlation time for every axis
    block = {"vel_ned_mps": [1.0, 0.5, 0.0], "gust_std_mps": 0.3, "gust_tau_s": 2.0}
    per_axis = {"vel_ned_mps": [1.0, 0.5, 0.0], "gust_std_mps": [0.3, 0.3, 0.3], "gust_tau_s": [2.0, 2.0, 2.0]}
    assert WindModel.from_mapping(block) == WindModel((1.0, 0.5, 0.0), (0.3, 0.3, 0.3), (2.0, 2.0, 2.0))
    a = simulate("quad_x_f450", HOVER, 2.0, seed=4, wind=block)
    b = simulate("quad_x_f450", HOVER, 2.0, seed=4, wind=per_axis)
    np.testing.assert_array_equal(a.wind_ned_mps, b.wind_ned_mps)
    assert np.std(a.wind_ned_mps[:, 0]) > 0.0
    assert WindModel.from_mapping({"speed_mps": 2.0, "from_deg": 180.0}).vel_ned_mps == pytest.approx((2.0, 0.0, 0.0))


# --------------------------------------------------------------------------------------- determinism
def test_same_seed_gives_identical_states_and_stepping_equals_batch() -> None:
    task = {"type": "circle", "alt_m": 10.0, "radius_m": 5.0, "speed_mps": 3.0}
    wind = {"vel_ned_mps": [1.0, 0.5, 0.0], "gust_std_mps": [0.8, 0.8, 0.3]}
    a = simulate("quad_x_f450", task, 6.0, seed=3, wind=wind)
    b = simulate("quad_x_f450", task, 6.0, seed=3, wind=wind)
    for name in TRUTH_FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    sim = Simulator("quad_x_f450", task, seed=3, wind=wind)
    rows = [sim.state_row()]
    rows += [sim.step() for _ in range(len(a) - 1)]
    from hil_dynamics.models.state import TruthBatch

    stepped = TruthBatch.concat(rows)
    for name in ("pos_ned_m", "quat_wxyz", "vel_ned_mps", "wind_ned_mps", "specific_force_frd_mps2", "t_ns"):
        np.testing.assert_array_equal(getattr(stepped, name), getattr(a, name), err_msg=name)


def test_every_truth_field_is_the_same_offline_stepped_and_chunked() -> None:
    # the step path (observe + the one-row WMM lookup) and the batch path (run + the compiled WMM
    # grid) fill the same fields bit for bit, with a temperature schedule in force
    task = {"type": "circle", "alt_m": 10.0, "radius_m": 5.0, "speed_mps": 3.0}
    kw: dict[str, Any] = {"seed": 3, "wind": {"vel_ned_mps": [1.0, 0.5, 0.0], "gust_std_mps": [0.8, 0.8, 0.3]},
                          "ambient": {"schedule": [[1.0, 0.0], [4.0, 5.0]], "pressure_offset_pa": 50.0}}
    a = simulate("quad_x_f450", task, 6.0, **kw)
    sim = Simulator("quad_x_f450", task, **kw)
    stepped = TruthBatch.concat([sim.state_row()] + [sim.step() for _ in range(len(a) - 1)])
    sim = Simulator("quad_x_f450", task, **kw)
    chunked = TruthBatch.concat([sim.run(n) for n in (1, 999, 3000, 2000)])
    for name in TRUTH_FIELDS:
        np.testing.assert_array_equal(getattr(stepped, name), getattr(a, name), err_msg=name)
        np.testing.assert_array_equal(getattr(chunked, name), getattr(a, name), err_msg=name)


def test_truth_batch_is_complete_and_consistent() -> None:
    tb = simulate("quad_x_f450", {"type": "takeoff", "alt_m": 5.0}, 8.0, seed=0)
    assert len(tb) == 8000
    np.testing.assert_array_equal(np.diff(tb.t_ns), 1_000_000)
    assert tb.on_ground[0] and not tb.on_ground[-1]
    np.testing.assert_allclose(tb.alt_m, DEFAULT_HOME_LLA[2] - tb.pos_ned_m[:, 2], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(tb.quat_wxyz, axis=1), 1.0, atol=1e-12)
    assert np.all(tb.ambient_pressure_pa < 101325.0) and np.all(tb.ambient_pressure_pa > 94000.0)
    assert np.all(np.abs(tb.ambient_temp_degc - 11.8) < 0.5)  # ISA at ~490 m
    field = np.linalg.norm(tb.mag_field_ned_t, axis=1)
    assert np.all((field > 4.0e-5) & (field < 5.5e-5))
    # specific force = R^T (a - g)
    from hil_dynamics.models.frames import quat_conj

    sf = quat_rotate(quat_conj(tb.quat_wxyz), tb.accel_ned_mps2 - tb.gravity_ned_mps2)
    np.testing.assert_allclose(tb.specific_force_frd_mps2, sf, atol=1e-9)


def test_ambient_schedule_and_offsets_reach_the_truth() -> None:
    amb = {"sea_level_temp_degc": 25.0, "pressure_offset_pa": -300.0, "schedule": [[1.0, 0.0], [2.0, 20.0]]}
    tb = simulate("quad_x_f450", HOVER, 3.0, seed=0, ambient=amb)
    base = simulate("quad_x_f450", HOVER, 3.0, seed=0)
    assert tb.ambient_temp_degc[0] - base.ambient_temp_degc[0] == pytest.approx(10.0)
    assert tb.ambient_temp_degc[-1] - base.ambient_temp_degc[-1] == pytest.approx(30.0)
    np.testing.assert_allclose(tb.ambient_pressure_pa - base.ambient_pressure_pa, -300.0)


# --------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rate_hz": 100}, "rate_hz"),
        ({"seed": -1}, "seed"),
        ({"wind": {"gust": 3}}, "unknown keys"),
        ({"wind": {"steady_ned_mps": [1.0, 0.0, 0.0]}}, "wind.steady_ned_mps: renamed to vel_ned_mps"),
        ({"wind": {"gust_sigma_mps": [1.0, 1.0, 0.5]}}, "wind.gust_sigma_mps: renamed to gust_std_mps"),
        ({"wind": {"vel_ned_mps": 3.0}}, r"wind.vel_ned_mps: must be three numbers \[n, e, d\]"),
        ({"wind": {"gust_std_mps": -0.1}}, r"wind.gust_std_mps: each within \[0, 30\] m/s"),
        ({"wind": {"gust_tau_s": [1.0, 2.0]}}, "wind.gust_tau_s: must be a number or three numbers"),
        ({"wind": {"gust_tau_s": 0.0}}, "wind.gust_tau_s: each must be > 0 s"),
        ({"wind": {"vel_ned_mps": [1.0, 0.0, 0.0], "speed_mps": 2.0}}, "not both"),
        ({"ambient": {"pressure_offset_pa": 1e6}}, "pressure_offset_pa"),
        ({"home_lla": (0.0, 0.0)}, "home_lla"),
        ({"start_epoch_utc": "2005-01-01T00:00:00Z"}, "decimal_year"),  # before every shipped WMM
    ],
)
def test_bad_simulation_arguments_are_named(kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {"seed": 0}
    args.update(kwargs)
    with pytest.raises(DynamicsError, match=match):
        simulate("quad_x_f450", HOVER, 1.0, **args)


def test_external_actuators_must_match_the_channel_count() -> None:
    sim = Simulator("quad_x_f450", HOVER, seed=0)
    with pytest.raises(DynamicsError, match="expected 4 finite values"):
        sim.step(np.zeros(3))


def test_quaternion_attitude_at_90_deg_pitch_is_regular() -> None:
    sim = Simulator(asymmetric_body(), {"type": "hover", "alt_m": 500.0}, seed=0)
    sim.set_state(quat_wxyz=euler_to_quat(0.0, math.radians(90.0), 0.0), omega_frd_radps=[0.3, 0.0, 0.2],
                  actuator_states=np.zeros(4))
    rows = [sim.step(np.zeros(4), armed=False) for _ in range(200)]
    q = np.array([r.quat_wxyz[0] for r in rows])
    assert np.all(np.isfinite(q))
    assert np.max(np.abs(np.diff(q, axis=0))) < 1e-3  # smooth through the singularity of the Euler angles
