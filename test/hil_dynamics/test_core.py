"""The 6DOF derivative of core.py against hand values: hover balance, free fall, torques, Euler's
equation, quaternion kinematics, drag, wind, ground contact, eq. 1, and the environment at the vehicle."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from hil_dynamics.models import core as C
from hil_dynamics.models import environment as env
from hil_dynamics.models.airframe import Airframe, load_airframe
from hil_dynamics.models.sim import simulate

LAT0_DEG, H0_M = 47.397742, 488.0
# WGS84 radii of curvature at the home latitude (meridian, prime vertical), by hand
_S2 = math.sin(math.radians(LAT0_DEG)) ** 2
RN_M = 6378137.0 / math.sqrt(1.0 - 0.00669437999014 * _S2)
RM_M = RN_M * (1.0 - 0.00669437999014) / (1.0 - 0.00669437999014 * _S2)

# quad_x_f450.yaml
KT, KQ, ARM_M, ROTOR_Z_M = 1.105e-5, 1.489e-7, 0.1591, -0.03
MASS_KG, JXX, JYY, JZZ = 1.5, 1.745e-2, 1.745e-2, 3.175e-2
ACC_TOL = 1e-12  # m/s^2, rad/s^2: one evaluation, rounding only


def packed(af: Airframe, *, pressure_offset_pa: float = 0.0, temp_offset_k: float = 0.0) -> np.ndarray:
    """``P`` with the home point filled in (what ``Simulator`` does)."""
    P = af.P.copy()
    P[C.P_LAT0] = math.radians(LAT0_DEG)
    P[C.P_LON0] = math.radians(8.545594)
    P[C.P_H0] = H0_M
    P[C.P_RM] = RM_M
    P[C.P_RN] = RN_M
    P[C.P_P_OFF] = pressure_offset_pa
    P[C.P_T_OFF] = temp_offset_k
    return P


def state(af: Airframe, *, pos: Any = (0.0, 0.0, -10.0), vel: Any = (0.0, 0.0, 0.0), quat: Any = (1.0, 0, 0, 0),
          omega: Any = (0.0, 0.0, 0.0), act: Any = None) -> np.ndarray:
    x = np.zeros(C.X_ACT + af.n_act)
    x[C.X_POS : C.X_POS + 3] = pos
    x[C.X_VEL : C.X_VEL + 3] = vel
    x[C.X_Q : C.X_Q + 4] = quat
    x[C.X_W : C.X_W + 3] = omega
    if act is not None:
        x[C.X_ACT :] = act
    return x


def deriv(af: Airframe, x: np.ndarray, u: Any = None, *, armed: bool = True, wind: Any = (0.0, 0.0, 0.0),
          rho: float = 1.2) -> tuple[np.ndarray, np.ndarray]:
    dx = np.zeros_like(x)
    aux = np.zeros(16)
    uu = np.zeros(af.n_act) if u is None else np.asarray(u, dtype=float)
    C.deriv(x, uu, armed, np.asarray(wind, dtype=float), rho, packed(af), af.ACT, af.CP, dx, aux)
    return dx, aux


def gravity_at(x: np.ndarray) -> float:
    return env.gravity_wgs84_mps2(LAT0_DEG, H0_M - x[2])


@pytest.fixture
def bare(bare_quad: dict[str, Any]) -> Airframe:
    return load_airframe(bare_quad)


def test_hover_thrust_balances_the_weight() -> None:
    af = load_airframe("quad_x_f450")
    x = state(af)
    g = gravity_at(x)
    w = math.sqrt(MASS_KG * g / (4.0 * KT))  # four equal rotors carry m g
    x[C.X_ACT :] = w
    u = (w - af.ACT[:, C.A_WB]) / af.ACT[:, C.A_CR]  # the command that holds that speed
    dx, aux = deriv(af, x, u)
    np.testing.assert_allclose(dx[C.X_VEL : C.X_VEL + 3], 0.0, atol=ACC_TOL)
    np.testing.assert_allclose(dx[C.X_W : C.X_W + 3], 0.0, atol=ACC_TOL)  # two ccw, two cw: no yaw
    np.testing.assert_allclose(dx[C.X_ACT :], 0.0, atol=1e-9)  # eq. 1 at its set point
    np.testing.assert_allclose(aux[0:3], [0.0, 0.0, -g], atol=ACC_TOL)  # the accelerometer reads 1 g up
    assert aux[12] == pytest.approx(MASS_KG * g, rel=1e-14)
    assert aux[3] == 0.0  # not on the ground at 10 m


def test_free_fall_accelerates_at_g_and_the_accelerometer_reads_zero(bare: Airframe) -> None:
    x = state(bare, vel=(1.0, -2.0, 3.0), act=np.zeros(4))
    dx, aux = deriv(bare, x, armed=False)
    np.testing.assert_array_equal(dx[C.X_POS : C.X_POS + 3], [1.0, -2.0, 3.0])  # p' = v
    np.testing.assert_array_equal(dx[C.X_VEL : C.X_VEL + 3], [0.0, 0.0, gravity_at(x)])
    np.testing.assert_array_equal(aux[0:3], 0.0)
    assert aux[7] == gravity_at(x)


def test_one_rotor_gives_the_torque_of_its_lever_arm_and_its_reaction(bare: Airframe) -> None:
    w = 500.0
    x = state(bare, act=[w, 0.0, 0.0, 0.0])  # m1: front right, ccw
    dx, aux = deriv(bare, x, armed=False)
    thrust = KT * w * w
    # r x F with r = (a, a, z_rotor), F = (0, 0, -T); reaction torque -s kQ w^2 axis, s = +1 (ccw), axis -z
    moment = np.array([-ARM_M * thrust, ARM_M * thrust, KQ * w * w])
    np.testing.assert_allclose(dx[C.X_W : C.X_W + 3], moment / [JXX, JYY, JZZ], rtol=1e-12)
    np.testing.assert_allclose(aux[0:3], [0.0, 0.0, -thrust / MASS_KG], rtol=1e-12)


def test_eulers_equation_couples_the_axes_of_an_asymmetric_body(bare_quad: dict[str, Any]) -> None:
    body = dict(bare_quad, inertia_kgm2=[0.05, 0.08, 0.12])
    af = load_airframe(body)
    p, q = 1.0, 2.0
    dx, _ = deriv(af, state(af, omega=(p, q, 0.0), act=np.zeros(4)), armed=False)
    # J w' = -w x J w: w'_z = -p q (Jyy - Jxx) / Jzz
    np.testing.assert_allclose(dx[C.X_W : C.X_W + 3], [0.0, 0.0, -p * q * (0.08 - 0.05) / 0.12], atol=ACC_TOL)


def test_quaternion_rate_is_half_q_times_omega(bare: Airframe) -> None:
    yaw = math.radians(30.0)
    q = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    omega = (0.2, -0.4, 0.6)
    dx, _ = deriv(bare, state(bare, quat=q, omega=omega, act=np.zeros(4)), armed=False)
    # q' = q (x) [0, w] / 2 with q = [c, 0, 0, s]
    c, s = q[0], q[3]
    p_, q_, r_ = omega
    expected = 0.5 * np.array([-s * r_, c * p_ - s * q_, c * q_ + s * p_, c * r_])
    np.testing.assert_allclose(dx[C.X_Q : C.X_Q + 4], expected, atol=1e-15)


def test_body_drag_opposes_the_airspeed_quadratically() -> None:
    af = load_airframe("quad_x_f450")
    x = state(af, vel=(2.0, 0.0, 0.0), act=np.zeros(4))
    dx, aux = deriv(af, x, armed=False)
    assert dx[C.X_VEL] == pytest.approx(-6.579e-2 * 2.0 * 2.0 / MASS_KG, rel=1e-12)  # F = -c |v| v
    # the same airspeed from a wind blowing at the hovering body gives the same force, opposite sign
    still = state(af, act=np.zeros(4))
    dx_w, aux_w = deriv(af, still, armed=False, wind=(-2.0, 0.0, 0.0))
    np.testing.assert_array_equal(aux_w[4:7], [2.0, 0.0, 0.0])  # airspeed = R^T (v - wind)
    assert dx_w[C.X_VEL] == dx[C.X_VEL]


def test_airspeed_is_in_body_axes() -> None:
    af = load_airframe("quad_x_f450")
    yaw = math.radians(90.0)  # nose east
    x = state(af, vel=(0.0, 3.0, 0.0), quat=(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)), act=np.zeros(4))
    _, aux = deriv(af, x, armed=False, wind=(1.0, 0.0, 0.0))
    # v - wind = (-1, 3, 0) NED: 3 m/s forward, 1 m/s to the left (west of an east-facing body is left)
    np.testing.assert_allclose(aux[4:7], [3.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(aux[9:12], [3.0, 0.0, 0.0], atol=1e-15)  # ground velocity FRD


def test_gear_springs_push_back_in_proportion_to_the_penetration(bare: Airframe) -> None:
    pen = 0.002
    x = state(bare, pos=(0.0, 0.0, pen - 0.12), act=np.zeros(4))  # feet 0.12 m below the CG, 2 mm in
    dx, aux = deriv(bare, x, armed=False)
    k = bare.CP[:, C.C_K]
    assert aux[3] == 1.0
    assert dx[C.X_VEL + 2] == pytest.approx(gravity_at(x) - float(np.sum(k)) * pen / MASS_KG, rel=1e-12)
    np.testing.assert_allclose(dx[C.X_W : C.X_W + 3], 0.0, atol=1e-12)  # symmetric feet: no moment


def test_motor_and_servo_lags_follow_eq_1() -> None:
    af = load_airframe("quad_x_f450")
    a = af.ACT[0]
    x = state(af, act=[100.0, 100.0, 100.0, 100.0])
    dx, _ = deriv(af, x, [0.5, 0.0, 1.5, -1.0])
    target = [a[C.A_CR] * 0.5 + a[C.A_WB], a[C.A_WB], a[C.A_CR] + a[C.A_WB], a[C.A_WB]]  # sigma clipped to [0, 1]
    np.testing.assert_allclose(dx[C.X_ACT :], (np.array(target) - 100.0) / a[C.A_TAU], rtol=1e-12)
    dx_off, _ = deriv(af, x, [0.5] * 4, armed=False)  # disarmed: the target is 0
    np.testing.assert_allclose(dx_off[C.X_ACT :], -100.0 / a[C.A_TAU], rtol=1e-12)
    fw = load_airframe("fixed_wing")
    ie = int(fw.P[C.P_IDX_ELE])
    xf = state(fw)
    u = np.zeros(fw.n_act)
    u[ie] = 0.5
    dxf, _ = deriv(fw, xf, u)
    s = fw.ACT[ie]
    assert dxf[C.X_ACT + ie] == pytest.approx(0.5 * s[C.A_DMAX] / s[C.A_TAU], rel=1e-12)


def test_actuator_rates_equal_the_actuator_part_of_the_derivative() -> None:
    af = load_airframe("quad_x_f450")
    x = state(af, act=[400.0, 500.0, 600.0, 700.0])
    u = np.array([0.1, 0.4, 0.7, 1.2])
    dx, _ = deriv(af, x, u)
    rates = np.zeros_like(x)
    C.actuator_rates(x, u, True, af.ACT, rates)
    np.testing.assert_array_equal(rates[C.X_ACT :], dx[C.X_ACT :])


# --------------------------------------------------------------------------------------- environment
def test_the_core_takes_gravity_and_isa_from_the_environment_kernels() -> None:
    af = load_airframe("quad_x_f450")
    P = packed(af, pressure_offset_pa=150.0, temp_offset_k=-10.0)
    for h in (-300.0, 0.0, 488.0, 1234.5, 10999.0, 11050.0, 30000.0):
        p, temp, rho = C.atmosphere(h, 2.5, P)
        p_isa, t_isa, _ = env.isa(env.geopotential_altitude_m(h))
        assert p == p_isa + 150.0
        assert temp == t_isa - 10.0 + 2.5
        assert rho == p / (env.R_AIR_JPKGK * temp)
    for north, down in ((0.0, -10.0), (5000.0, -2000.0), (-3000.0, 1.0)):
        x = state(af, pos=(north, 0.0, down))
        lat = math.radians(LAT0_DEG) + north / (RM_M + H0_M)
        assert C.gravity_mps2(x, P) == env.gravity_kernel(lat, H0_M - down)


def test_truth_environment_fields_equal_the_environment_functions() -> None:
    """The core fills LLA, pressure, temperature and density itself; they must be the contract functions'."""
    amb = {"sea_level_temp_degc": 5.0, "pressure_offset_pa": 150.0, "schedule": [[0.5, 0.0], [2.5, -12.0]]}
    task = {"type": "waypoints", "alt_m": 30.0, "waypoints": [[40.0, -30.0, 60.0]], "speed_mps": 8.0}
    tb = simulate("quad_x_f450", task, 3.0, seed=0, ambient=amb, home_lla=(-33.9, 151.2, 40.0))
    lla = env.ned_to_lla(tb.pos_ned_m, (-33.9, 151.2, 40.0))
    np.testing.assert_allclose(tb.lat_deg, lla[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tb.lon_deg, lla[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tb.alt_m, lla[:, 2], rtol=0, atol=1e-9)
    h = env.geopotential_altitude_m(tb.alt_m)
    p, _, _ = env.isa(h)
    temp = env.AmbientTemperature({"sea_level_temp_degc": 5.0, "schedule": [[0.5, 0.0], [2.5, -12.0]]})
    np.testing.assert_array_equal(tb.ambient_pressure_pa, p + 150.0)  # one ISA implementation
    np.testing.assert_allclose(tb.ambient_temp_degc, temp.temp_degc(tb.t_ns, h), rtol=0, atol=1e-9)
    np.testing.assert_allclose(tb.air_density_kgpm3, (p + 150.0) / (287.05287 * (tb.ambient_temp_degc + 273.15)),
                               rtol=1e-12)
    np.testing.assert_allclose(tb.gravity_ned_mps2[:, 2], env.gravity_wgs84_mps2(tb.lat_deg, tb.alt_m),
                               rtol=1e-15)
    from hil_dynamics.models.sim import DEFAULT_EPOCH_UTC

    mag = env.MagneticField(env.decimal_year_from_utc(DEFAULT_EPOCH_UTC)).field_ned_t(tb.lat_deg, tb.lon_deg, tb.alt_m)
    np.testing.assert_allclose(tb.mag_field_ned_t, mag, rtol=0, atol=1e-15)
