"""The numba core: index constants of the packed arrays, the 6DOF derivative, RK4, controllers, tasks.

Constants and kernels share this one file on purpose: numba's on-disk cache (``cache=True``) is keyed
on the source file of a kernel, so constants kept in another module could go stale in the cache.

``P``: scalar vehicle parameters; ``ACT`` (n_act, A_N): one row per actuator; ``CP`` (n_cp, C_N): one row
per contact / buoyancy point; ``G``: controller gains; ``X``: the state vector; ``LEGS`` (n_legs, L_N):
the compiled flight task; ``CS``: controller state; ``OUT`` (n, O_N): one row per physics step.
Numba treats these module-level ints as compile-time constants.
"""

from __future__ import annotations

# vehicle kinds
KIND_MULTIROTOR = 0
KIND_FIXED_WING = 1
KIND_ROVER = 2
KIND_BOAT = 3

# actuator types and roles
ACT_MOTOR = 0
ACT_SERVO = 1
ROLE_ROTOR = 0
ROLE_PROPELLER = 1
ROLE_DRIVE = 2
ROLE_AILERON = 3
ROLE_ELEVATOR = 4
ROLE_RUDDER = 5
ROLE_STEERING = 6
MAX_ACT = 16
MAX_CONTACTS = 16

# ---- P: vehicle parameters
P_KIND = 0
P_MASS = 1
P_J = 2  # 9, row-major
P_JINV = 11  # 9
P_DRAG = 20  # 3: F_i = -c_i |v_air| v_air_i (body axes)
P_DAMPQ = 23  # 3: M_i = -c_i |w_i| w_i
P_DAMPL = 26  # 3: M_i = -c_i w_i
P_LAT0 = 29  # home latitude [rad]
P_H0 = 30  # home ellipsoidal height [m]
P_RM = 31  # meridian radius of curvature at home [m]
P_T_OFF = 32  # sea-level temperature offset from ISA [K]
P_P_OFF = 33  # pressure offset [Pa]
P_IDX_AIL = 34
P_IDX_ELE = 35
P_IDX_RUD = 36
P_IDX_THR = 37
P_IDX_STEER = 38
# fixed wing aerodynamics (Beard & McLain notation)
P_S = 40
P_B = 41
P_C = 42
P_OSWALD = 43
P_ALPHA0 = 44
P_STALL_M = 45
P_CL0 = 46
P_CLA = 47
P_CLQ = 48
P_CLDE = 49
P_CDP = 50
P_CDQ = 51
P_CDDE = 52
P_CM0 = 53
P_CMA = 54
P_CMQ = 55
P_CMDE = 56
P_CY0 = 57
P_CYB = 58
P_CYP = 59
P_CYR = 60
P_CYDA = 61
P_CYDR = 62
P_CR0 = 63  # rolling moment Cl
P_CRB = 64
P_CRP = 65
P_CRR = 66
P_CRDA = 67
P_CRDR = 68
P_CN0 = 69
P_CNB = 70
P_CNP = 71
P_CNR = 72
P_CNDA = 73
P_CNDR = 74
# rover
P_TYRE_CA = 80
P_TYRE_CX = 81
P_TYRE_RR = 82
P_WHEELBASE = 83
# boat
P_RHO_W = 90
P_HYD_LIN = 91  # 6: surge, sway, heave, roll, pitch, yaw
P_HYD_QUAD = 97  # 6
P_RUD_K = 103
P_RUD_WASH = 104
P_RUD_X = 105
# WGS84 normal gravity (Somigliana + free air), filled from hil_dynamics.models.environment
P_G_E = 106  # equatorial normal gravity
P_G_K = 107  # Somigliana k
P_G_E2 = 108  # e^2
P_G_FA1 = 109  # 2/a (1 + f + m)
P_G_FA2 = 110  # 4 f / a
P_G_FA3 = 111  # 3 / a^2
P_ATM_R = 112  # gas constant of air
P_ATM_G0 = 113  # ISA g0
P_ATM_RGEO = 114  # radius for geopotential altitude
P_LON0 = 115  # home longitude [rad]
P_RN = 116  # prime-vertical radius of curvature at home [m]
P_N = 120

# ---- ACT rows
A_TYPE = 0
A_ROLE = 1
A_TAU = 2
A_CR = 3
A_WB = 4
A_WMAX = 5
A_DMAX = 6
A_PX = 7  # 3
A_AX = 10  # 3
A_YAWSIGN = 13
A_KT = 14
A_KQ = 15
A_KTV = 16
A_WHEELV = 17
A_N = 18

# ---- CP rows
C_PX = 0  # 3
C_K = 3
C_C = 4
C_MU = 5
C_WHEEL = 6
C_STEER = 7
C_DRIVE = 8
C_AREA = 9
C_MAXD = 10
C_N = 11

# ---- G: controller gains
# multirotor
G_POS_P = 0
G_VEL_P = 1
G_VEL_I = 2
G_ATT_P = 3
G_YAW_P = 4
G_RATE_P = 5
G_RATE_I = 6
G_MAX_TILT = 7
G_VMAX_XY = 8
G_VMAX_Z = 9
G_AMAX = 10
G_RMAX = 11
# fixed wing
G_FW_VCRUISE = 20
G_FW_KPATH = 21
G_FW_CHIINF = 22
G_FW_KORBIT = 23
G_FW_CHI_P = 24
G_FW_CHI_I = 25
G_FW_PHIMAX = 26
G_FW_PHI_P = 27
G_FW_PHI_D = 28
G_FW_YD = 29
G_FW_H_P = 30
G_FW_H_I = 31
G_FW_THMAX = 32
G_FW_TH_P = 33
G_FW_TH_D = 34
G_FW_V_P = 35
G_FW_V_I = 36
G_FW_RLOITER = 37
# ground / surface vehicles
G_GV_VCRUISE = 40
G_GV_KPATH = 41
G_GV_CHIINF = 42
G_GV_KORBIT = 43
G_GV_PSI_P = 44
G_GV_V_P = 45
G_GV_V_I = 46
G_GV_R_P = 47
G_GV_R_I = 48
G_GV_RMAX = 49
G_N = 60

# ---- X: state vector
X_POS = 0  # 3, NED [m]
X_VEL = 3  # 3, NED [m/s]
X_Q = 6  # 4, wxyz, FRD -> NED
X_W = 10  # 3, FRD [rad/s]
X_ACT = 13  # n_act actuator states: motor speed [rad/s] or deflection [rad]

# ---- LEGS rows (compiled flight task)
LEG_HOLD = 0
LEG_GOTO = 1
LEG_ORBIT = 2
LEG_TAKEOFF = 3
LEG_LAND = 4
L_TYPE = 0
L_X = 1  # 3 target / centre NED (NaN = where the leg starts)
L_SPEED = 4  # m/s (goto / orbit), climb or sink rate (takeoff / land)
L_DURATION = 5  # s, < 0 = until done (goto/takeoff) or forever
L_RADIUS = 6  # orbit radius or goto acceptance radius [m]
L_YAW = 7  # rad, NaN = keep the heading the leg starts with
L_DIR = 8  # orbit direction: +1 clockwise seen from above, -1 counter-clockwise
L_ACCEL = 9  # m/s^2 profile limit
L_VZ = 10  # fixed wing: altitude reference rate [m/s], 0 = step
L_N = 11

# ---- CS: controller state
CS_LEG = 0
CS_T_LEG = 1  # sim time the current leg started [s]
CS_START = 2  # 3, position where the leg started
CS_YAW0 = 5  # yaw where the leg started
CS_VI = 6  # 3 velocity integrator (multirotor)
CS_WI = 9  # 3 rate integrator (multirotor)
CS_ARMED = 12
CS_ONGROUND = 13
CS_T_GROUND = 14  # time on ground during landing
CS_THETA = 15  # orbit phase [rad]
CS_THETA_DOT = 16
CS_INT_A = 17  # fixed wing: course integrator; ground: speed integrator
CS_INT_B = 18  # fixed wing: altitude integrator; boat: yaw-rate integrator
CS_INT_C = 19  # fixed wing: speed (throttle) integrator
CS_PREV = 20  # 3 spare (previous leg target)
CS_INIT = 23  # 1 once the current leg was initialised
CS_N = 24

# ---- OUT: one row per physics step
O_POS = 0
O_VEL = 3
O_Q = 6
O_W = 10
O_ALPHA = 13
O_ACC = 16
O_SF = 19
O_G = 22  # gravity magnitude (down)
O_WIND = 23
O_VA = 26  # airspeed body
O_VFRD = 29
O_GROUND = 32
O_LEG = 33
O_SP = 34  # 3 position setpoint / path reference point NED
O_TRACK = 37  # horizontal tracking error [m]
O_ALTERR = 38  # altitude error [m] (positive: above the reference)
O_SPDERR = 39  # speed error [m/s]
O_RHO = 40
O_ARMED = 41
O_LLA = 42  # 3: lat_deg, lon_deg, alt_m (flat earth about home)
O_PRES = 45  # ambient static pressure [Pa]
O_TEMP = 46  # ambient temperature [degC]
O_EULER = 47  # 3: roll, pitch, yaw [rad]
O_N = 50


# =====================================================================================================
# kernels
# =====================================================================================================
import math  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

_PI = math.pi
_TWO_PI = 2.0 * math.pi
# Every helper the step loop calls is compiled without numba's reference counting (they allocate
# nothing): each array argument otherwise costs an atomic incref + decref per call, and perf put ~55 %
# of a quadrotor step in those atomics. Only ``run``, ``observe`` and ``schedule_offset`` (np.interp)
# keep the NRT. (``_nrt`` is numba's internal flag; passed by keyword so the stubs type-check.)
_NO_NRT: dict[str, Any] = {"_nrt": False}


@njit(cache=True, **_NO_NRT)
def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + _PI) % _TWO_PI - _PI


@njit(cache=True, **_NO_NRT)
def clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, **_NO_NRT)
def gravity_mps2(x, P) -> float:  # noqa: ANN001
    """WGS84 normal gravity at the vehicle (latitude from the flat-earth north offset)."""
    lat = P[P_LAT0] + x[X_POS] / (P[P_RM] + P[P_H0])
    h = P[P_H0] - x[X_POS + 2]
    s2 = math.sin(lat) ** 2
    g0 = P[P_G_E] * (1.0 + P[P_G_K] * s2) / math.sqrt(1.0 - P[P_G_E2] * s2)
    return g0 * (1.0 - (P[P_G_FA1] - P[P_G_FA2] * s2) * h + P[P_G_FA3] * h * h)


@njit(cache=True, **_NO_NRT)
def atmosphere(h_m: float, temp_off_k: float, P, ATM):  # noqa: ANN001, ANN201
    """(pressure_pa, temp_k, density) at ellipsoidal height ``h_m``: the ISA layers of
    ``environment.isa`` at geopotential altitude, plus the pressure / sea-level temperature offsets
    and ``temp_off_k``, the scheduled temperature offset of ``environment.AmbientTemperature``
    (``schedule_offset``; 0 without a schedule)."""
    r = P[P_ATM_RGEO]
    hg = r * h_m / (r + h_m)
    nl = ATM.shape[1]
    i = 0
    while i < nl - 1 and hg >= ATM[0, i + 1]:
        i += 1
    hb = ATM[0, i]
    lapse = ATM[1, i]
    tb = ATM[2, i]
    pb = ATM[3, i]
    temp = tb + lapse * (hg - hb)
    if lapse == 0.0:
        p = pb * math.exp(-P[P_ATM_G0] * (hg - hb) / (P[P_ATM_R] * tb))
    else:
        p = pb * (temp / tb) ** (-P[P_ATM_G0] / (lapse * P[P_ATM_R]))
    p += P[P_P_OFF]
    temp += P[P_T_OFF]
    temp += temp_off_k  # exact no-op when 0 (temp > 0 K)
    rho = p / (P[P_ATM_R] * max(temp, 100.0)) if p > 0.0 else 0.0
    return p, temp, rho


@njit(cache=True)
def schedule_offset(t_s: float, SCHT, SCHV) -> float:  # noqa: ANN001
    """The scheduled temperature offset [K] at sim time ``t_s`` (0 without a schedule)."""
    if SCHT.shape[0] > 0:
        return np.interp(t_s, SCHT, SCHV)
    return 0.0


@njit(cache=True, **_NO_NRT)
def write_row(x, k1, aux, wind, p, temp, rho, lon_den, P, out, i) -> None:  # noqa: ANN001, PLR0913
    """Fill OUT row ``i`` (state, accelerations, environment) from the state and its derivative.

    ``p, temp, rho``: ``atmosphere`` at the vehicle (the step computed it already); ``lon_den``:
    ``(R_N + h0) cos(lat0)``, the east-to-longitude divisor of the flat earth.
    """
    o = out[i]
    for k in range(13):
        o[k] = x[k]
    for k in range(3):
        o[O_ALPHA + k] = k1[X_W + k]
        o[O_ACC + k] = k1[X_VEL + k]
        o[O_SF + k] = aux[k]
        o[O_WIND + k] = wind[k]
        o[O_VA + k] = aux[4 + k]
        o[O_VFRD + k] = aux[9 + k]
    o[O_G] = aux[7]
    o[O_GROUND] = aux[3]
    h0 = P[P_H0]
    lat = P[P_LAT0] + x[0] / (P[P_RM] + h0)
    lon = P[P_LON0] + x[1] / lon_den
    lon_deg = (math.degrees(lon) + 180.0) % 360.0 - 180.0
    alt = h0 - x[2]
    o[O_LLA] = math.degrees(lat)
    o[O_LLA + 1] = lon_deg
    o[O_LLA + 2] = alt
    o[O_PRES] = p
    o[O_TEMP] = temp - 273.15
    o[O_RHO] = rho
    roll, pitch, yaw = quat_euler(x)
    o[O_EULER] = roll
    o[O_EULER + 1] = pitch
    o[O_EULER + 2] = yaw


@njit(cache=True, **_NO_NRT)
def deriv(x, u, armed, wind, rho, P, ACT, CP, dx, aux):  # noqa: ANN001, C901
    """State derivative (FPGA paper eq. 1-5 with a quaternion) and auxiliary outputs.

    ``wind`` and the air density ``rho`` are held over a step (evaluated at its start).

    ``aux``: [0:3] specific force FRD, [3] on_ground, [4:7] airspeed FRD, [7] g, [8] rho,
    [9:12] ground velocity FRD, [12] total propulsive thrust.
    """
    n_act = ACT.shape[0]
    kind = int(P[P_KIND])
    vn = x[3]
    ve = x[4]
    vd = x[5]
    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    p = x[10]
    q = x[11]
    r = x[12]
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qw * qz)
    r02 = 2.0 * (qx * qz + qw * qy)
    r10 = 2.0 * (qx * qy + qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qw * qx)
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    ub = r00 * vn + r10 * ve + r20 * vd
    vb = r01 * vn + r11 * ve + r21 * vd
    wb = r02 * vn + r12 * ve + r22 * vd
    an = vn - wind[0]
    ae = ve - wind[1]
    ad = vd - wind[2]
    uab = r00 * an + r10 * ae + r20 * ad
    vab = r01 * an + r11 * ae + r21 * ad
    wab = r02 * an + r12 * ae + r22 * ad
    va = math.sqrt(uab * uab + vab * vab + wab * wab)
    g = gravity_mps2(x, P)

    fx = 0.0
    fy = 0.0
    fz = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    thrust_total = 0.0
    # ---- actuators (eq. 1, 2)
    for j in range(n_act):
        a = x[X_ACT + j]
        tau = ACT[j, A_TAU]
        if ACT[j, A_TYPE] == ACT_MOTOR:
            if armed:
                s = u[j]
                s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
                tgt = ACT[j, A_CR] * s + ACT[j, A_WB]
                if tgt < 0.0:
                    tgt = 0.0
                if tgt > ACT[j, A_WMAX]:
                    tgt = ACT[j, A_WMAX]
            else:
                tgt = 0.0
            dx[X_ACT + j] = (tgt - a) / tau
            if ACT[j, A_ROLE] == ROLE_DRIVE:
                continue
            aa = a if a > 0.0 else 0.0
            ax = ACT[j, A_AX]
            ay = ACT[j, A_AX + 1]
            az = ACT[j, A_AX + 2]
            if kind == KIND_BOAT:
                inflow = ub * ax + vb * ay + wb * az
            else:
                inflow = uab * ax + vab * ay + wab * az
            thr = ACT[j, A_KT] * aa * aa - ACT[j, A_KTV] * aa * inflow
            if thr < 0.0:
                thr = 0.0
            thrust_total += thr
            tfx = thr * ax
            tfy = thr * ay
            tfz = thr * az
            px_ = ACT[j, A_PX]
            py_ = ACT[j, A_PX + 1]
            pz_ = ACT[j, A_PX + 2]
            fx += tfx
            fy += tfy
            fz += tfz
            tq = -ACT[j, A_YAWSIGN] * ACT[j, A_KQ] * aa * aa
            mx += py_ * tfz - pz_ * tfy + tq * ax
            my += pz_ * tfx - px_ * tfz + tq * ay
            mz += px_ * tfy - py_ * tfx + tq * az
        else:
            s = u[j]
            s = -1.0 if s < -1.0 else (1.0 if s > 1.0 else s)
            dx[X_ACT + j] = (s * ACT[j, A_DMAX] - a) / tau
    # ---- body drag and damping moment (eq. 3: F_D, M_D)
    fx -= P[P_DRAG] * va * uab
    fy -= P[P_DRAG + 1] * va * vab
    fz -= P[P_DRAG + 2] * va * wab
    mx -= P[P_DAMPQ] * abs(p) * p + P[P_DAMPL] * p
    my -= P[P_DAMPQ + 1] * abs(q) * q + P[P_DAMPL + 1] * q
    mz -= P[P_DAMPQ + 2] * abs(r) * r + P[P_DAMPL + 2] * r
    # ---- fixed-wing aerodynamics (Beard & McLain ch. 4, with their stall blend)
    if kind == KIND_FIXED_WING and va > 1.0:
        alpha = math.atan2(wab, uab)
        beta = math.asin(clip(vab / va, -1.0, 1.0))
        qbar = 0.5 * rho * va * va
        da = x[X_ACT + int(P[P_IDX_AIL])]
        de = x[X_ACT + int(P[P_IDX_ELE])]
        dr = x[X_ACT + int(P[P_IDX_RUD])]
        m_ = P[P_STALL_M]
        a0 = P[P_ALPHA0]
        e1 = math.exp(-m_ * (alpha - a0))
        e2 = math.exp(m_ * (alpha + a0))
        sig = (1.0 + e1 + e2) / ((1.0 + e1) * (1.0 + e2))
        cl_lin = P[P_CL0] + P[P_CLA] * alpha
        sa = math.sin(alpha)
        ca = math.cos(alpha)
        cl_fp = 2.0 * (1.0 if alpha >= 0.0 else -1.0) * sa * sa * ca
        ar = P[P_B] * P[P_B] / P[P_S]
        c2v = P[P_C] / (2.0 * va)
        b2v = P[P_B] / (2.0 * va)
        cl = (1.0 - sig) * cl_lin + sig * cl_fp + P[P_CLQ] * q * c2v + P[P_CLDE] * de
        cd = P[P_CDP] + cl_lin * cl_lin / (_PI * P[P_OSWALD] * ar) + P[P_CDQ] * q * c2v + P[P_CDDE] * abs(de)
        qs = qbar * P[P_S]
        fx += qs * (-cd * ca + cl * sa)
        fz += qs * (-cd * sa - cl * ca)
        fy += qs * (P[P_CY0] + P[P_CYB] * beta + P[P_CYP] * p * b2v + P[P_CYR] * r * b2v
                    + P[P_CYDA] * da + P[P_CYDR] * dr)
        mx += qs * P[P_B] * (P[P_CR0] + P[P_CRB] * beta + P[P_CRP] * p * b2v + P[P_CRR] * r * b2v
                             + P[P_CRDA] * da + P[P_CRDR] * dr)
        my += qs * P[P_C] * (P[P_CM0] + P[P_CMA] * alpha + P[P_CMQ] * q * c2v + P[P_CMDE] * de)
        mz += qs * P[P_B] * (P[P_CN0] + P[P_CNB] * beta + P[P_CNP] * p * b2v + P[P_CNR] * r * b2v
                             + P[P_CNDA] * da + P[P_CNDR] * dr)
    # ---- surface vessel: hydrodynamic damping (water at rest) and rudder
    if kind == KIND_BOAT:
        fx -= P[P_HYD_LIN] * ub + P[P_HYD_QUAD] * abs(ub) * ub
        fy -= P[P_HYD_LIN + 1] * vb + P[P_HYD_QUAD + 1] * abs(vb) * vb
        fz -= P[P_HYD_LIN + 2] * wb + P[P_HYD_QUAD + 2] * abs(wb) * wb
        mx -= P[P_HYD_LIN + 3] * p + P[P_HYD_QUAD + 3] * abs(p) * p
        my -= P[P_HYD_LIN + 4] * q + P[P_HYD_QUAD + 4] * abs(q) * q
        mz -= P[P_HYD_LIN + 5] * r + P[P_HYD_QUAD + 5] * abs(r) * r
        dr = x[X_ACT + int(P[P_IDX_RUD])]
        f_rud = -(P[P_RUD_K] * abs(ub) * ub + P[P_RUD_WASH] * thrust_total) * dr
        fy += f_rud
        mz += P[P_RUD_X] * f_rud
    # ---- contact points: ground support (eq. 3: F_G, M_G), wheels, buoyancy
    on_ground = 0.0
    steer = 0.0
    if P[P_IDX_STEER] >= 0.0:
        steer = x[X_ACT + int(P[P_IDX_STEER])]
    drive_v = 0.0
    if kind == KIND_ROVER:
        j = int(P[P_IDX_THR])
        drive_v = x[X_ACT + j] * ACT[j, A_WHEELV]
    for c in range(CP.shape[0]):
        cx = CP[c, C_PX]
        cy = CP[c, C_PX + 1]
        cz = CP[c, C_PX + 2]
        zc = x[2] + r20 * cx + r21 * cy + r22 * cz
        if zc <= 0.0:
            continue
        # velocity of the point: v + R (w x r)
        wxr = q * cz - r * cy
        wyr = r * cx - p * cz
        wzr = p * cy - q * cx
        vcn = vn + r00 * wxr + r01 * wyr + r02 * wzr
        vce = ve + r10 * wxr + r11 * wyr + r12 * wzr
        vcd = vd + r20 * wxr + r21 * wyr + r22 * wzr
        if kind == KIND_BOAT:
            depth = zc if zc < CP[c, C_MAXD] else CP[c, C_MAXD]
            fb = P[P_RHO_W] * g * CP[c, C_AREA] * depth + CP[c, C_C] * vcd
            if fb < 0.0:
                fb = 0.0
            f_n = 0.0
            f_e = 0.0
            f_d = -fb
        else:
            on_ground = 1.0
            fnorm = CP[c, C_K] * zc + CP[c, C_C] * vcd
            if fnorm < 0.0:
                fnorm = 0.0
            f_d = -fnorm
            if CP[c, C_WHEEL] > 0.5:
                dl = steer if CP[c, C_STEER] > 0.5 else 0.0
                cs_ = math.cos(dl)
                sn_ = math.sin(dl)
                hn = r00 * cs_ + r01 * sn_
                he = r10 * cs_ + r11 * sn_
                hl = math.sqrt(hn * hn + he * he)
                if hl < 1e-9:
                    hn = 1.0
                    he = 0.0
                else:
                    hn /= hl
                    he /= hl
                ln_ = -he
                le_ = hn
                v_long = vcn * hn + vce * he
                v_lat = vcn * ln_ + vce * le_
                if CP[c, C_DRIVE] > 0.5:
                    f_long = P[P_TYRE_CX] * (drive_v - v_long)
                else:
                    f_long = -P[P_TYRE_RR] * fnorm * v_long / max(abs(v_long), 0.1)
                f_lat = -P[P_TYRE_CA] * v_lat / max(abs(v_long), 1.0)
                fmax = CP[c, C_MU] * fnorm
                fh = math.sqrt(f_long * f_long + f_lat * f_lat)
                if fh > fmax and fh > 0.0:
                    f_long *= fmax / fh
                    f_lat *= fmax / fh
                f_n = f_long * hn + f_lat * ln_
                f_e = f_long * he + f_lat * le_
            else:
                vt = math.sqrt(vcn * vcn + vce * vce)
                fr = CP[c, C_MU] * fnorm / max(vt, 0.05)
                f_n = -fr * vcn
                f_e = -fr * vce
        bfx = r00 * f_n + r10 * f_e + r20 * f_d
        bfy = r01 * f_n + r11 * f_e + r21 * f_d
        bfz = r02 * f_n + r12 * f_e + r22 * f_d
        fx += bfx
        fy += bfy
        fz += bfz
        mx += cy * bfz - cz * bfy
        my += cz * bfx - cx * bfz
        mz += cx * bfy - cy * bfx
    # ---- rigid body (eq. 4-5): translation in NED, attitude quaternion, Euler's equation
    m = P[P_MASS]
    dx[0] = vn
    dx[1] = ve
    dx[2] = vd
    dx[3] = (r00 * fx + r01 * fy + r02 * fz) / m
    dx[4] = (r10 * fx + r11 * fy + r12 * fz) / m
    dx[5] = (r20 * fx + r21 * fy + r22 * fz) / m + g
    dx[6] = 0.5 * (-qx * p - qy * q - qz * r)
    dx[7] = 0.5 * (qw * p + qy * r - qz * q)
    dx[8] = 0.5 * (qw * q + qz * p - qx * r)
    dx[9] = 0.5 * (qw * r + qx * q - qy * p)
    jx = P[P_J] * p + P[P_J + 1] * q + P[P_J + 2] * r
    jy = P[P_J + 3] * p + P[P_J + 4] * q + P[P_J + 5] * r
    jz = P[P_J + 6] * p + P[P_J + 7] * q + P[P_J + 8] * r
    tx = mx - (q * jz - r * jy)
    ty = my - (r * jx - p * jz)
    tz = mz - (p * jy - q * jx)
    dx[10] = P[P_JINV] * tx + P[P_JINV + 1] * ty + P[P_JINV + 2] * tz
    dx[11] = P[P_JINV + 3] * tx + P[P_JINV + 4] * ty + P[P_JINV + 5] * tz
    dx[12] = P[P_JINV + 6] * tx + P[P_JINV + 7] * ty + P[P_JINV + 8] * tz
    aux[0] = fx / m
    aux[1] = fy / m
    aux[2] = fz / m
    aux[3] = on_ground
    aux[4] = uab
    aux[5] = vab
    aux[6] = wab
    aux[7] = g
    aux[8] = rho
    aux[9] = ub
    aux[10] = vb
    aux[11] = wb
    aux[12] = thrust_total


# ----------------------------------------------------------------------------------------- helpers
@njit(cache=True, **_NO_NRT)
def quat_yaw(x) -> float:  # noqa: ANN001
    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


@njit(cache=True, **_NO_NRT)
def quat_euler(x):  # noqa: ANN001, ANN201
    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = math.asin(clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


@njit(cache=True, **_NO_NRT)
def trapezoid(length: float, vmax: float, amax: float, tau: float):  # noqa: ANN201
    """Distance, speed and acceleration of a rest-to-rest trapezoidal profile at time ``tau``."""
    if length <= 0.0 or vmax <= 0.0 or amax <= 0.0:
        return max(length, 0.0), 0.0, 0.0, 0.0
    if length < vmax * vmax / amax:
        vpk = math.sqrt(length * amax)
    else:
        vpk = vmax
    ta = vpk / amax
    tc = (length - vpk * ta) / vpk
    total = 2.0 * ta + tc
    if tau <= 0.0:
        return 0.0, 0.0, amax, total
    if tau < ta:
        return 0.5 * amax * tau * tau, amax * tau, amax, total
    if tau < ta + tc:
        return 0.5 * amax * ta * ta + vpk * (tau - ta), vpk, 0.0, total
    if tau < total:
        td = total - tau
        return length - 0.5 * amax * td * td, amax * td, -amax, total
    return length, 0.0, 0.0, total


@njit(cache=True, **_NO_NRT)
def _leg_target(LEGS, leg, cs, k: int) -> float:  # noqa: ANN001
    v = LEGS[leg, L_X + k]
    return cs[CS_START + k] if math.isnan(v) else v


@njit(cache=True, **_NO_NRT)
def leg_begin(x, t, cs, LEGS, leg, kind) -> None:  # noqa: ANN001
    cs[CS_LEG] = leg
    cs[CS_T_LEG] = t
    cs[CS_START] = x[0]
    cs[CS_START + 1] = x[1]
    cs[CS_START + 2] = x[2]
    cs[CS_YAW0] = quat_yaw(x)
    cs[CS_INIT] = 1.0
    typ = int(LEGS[leg, L_TYPE])
    if typ == LEG_ORBIT or (typ == LEG_HOLD and kind == KIND_FIXED_WING):
        cn = _leg_target(LEGS, leg, cs, 0)
        ce = _leg_target(LEGS, leg, cs, 1)
        cs[CS_THETA] = math.atan2(x[1] - ce, x[0] - cn)
        cs[CS_THETA_DOT] = 0.0


@njit(cache=True, **_NO_NRT)
def leg_done(x, t, cs, LEGS, leg, kind) -> bool:  # noqa: ANN001
    typ = int(LEGS[leg, L_TYPE])
    el = t - cs[CS_T_LEG]
    dur = LEGS[leg, L_DURATION]
    if typ == LEG_HOLD or typ == LEG_ORBIT:
        return dur >= 0.0 and el >= dur
    if typ == LEG_LAND:
        return False
    tn = _leg_target(LEGS, leg, cs, 0)
    te = _leg_target(LEGS, leg, cs, 1)
    td = _leg_target(LEGS, leg, cs, 2)
    if typ == LEG_TAKEOFF:
        _, _, _, total = trapezoid(abs(cs[CS_START + 2] - td), LEGS[leg, L_SPEED], LEGS[leg, L_ACCEL], el)
        return el >= total and abs(x[2] - td) < 0.5
    # goto
    acc = LEGS[leg, L_RADIUS]
    if kind == KIND_MULTIROTOR:
        dn = tn - cs[CS_START]
        de = te - cs[CS_START + 1]
        dd = td - cs[CS_START + 2]
        length = math.sqrt(dn * dn + de * de + dd * dd)
        _, _, _, total = trapezoid(length, LEGS[leg, L_SPEED], LEGS[leg, L_ACCEL], el)
        en = x[0] - tn
        ee = x[1] - te
        ed = x[2] - td
        return el >= total and math.sqrt(en * en + ee * ee + ed * ed) < acc
    dn = tn - cs[CS_START]
    de = te - cs[CS_START + 1]
    length = math.sqrt(dn * dn + de * de)
    en = x[0] - tn
    ee = x[1] - te
    if math.sqrt(en * en + ee * ee) < acc:
        return True
    if length > 0.0:
        along = ((x[0] - cs[CS_START]) * dn + (x[1] - cs[CS_START + 1]) * de) / length
        return along >= length
    return True


@njit(cache=True, **_NO_NRT)
def mission_update(x, t, cs, LEGS, kind) -> int:  # noqa: ANN001
    n = LEGS.shape[0]
    if cs[CS_INIT] < 0.5:
        leg_begin(x, t, cs, LEGS, 0, kind)
    leg = int(cs[CS_LEG])
    while leg < n - 1 and leg_done(x, t, cs, LEGS, leg, kind):
        leg += 1
        leg_begin(x, t, cs, LEGS, leg, kind)
    return leg


# ----------------------------------------------------------------------------------------- multirotor
@njit(cache=True, **_NO_NRT)
def control_multirotor(x, t, dt, cs, P, ACT, LEGS, G, MIX, u, trace, wk, g, tan_tilt):  # noqa: ANN001, C901, PLR0913
    """Cascaded position / velocity / attitude / rate control; ``g``: gravity at ``x`` [m/s^2],
    ``tan_tilt``: tan of the tilt limit ``G[G_MAX_TILT]``."""
    leg = mission_update(x, t, cs, LEGS, KIND_MULTIROTOR)
    typ = int(LEGS[leg, L_TYPE])
    el = t - cs[CS_T_LEG]
    m = P[P_MASS]
    yaw_sp = LEGS[leg, L_YAW]
    if math.isnan(yaw_sp):
        yaw_sp = cs[CS_YAW0]
    spn = cs[CS_START]
    spe = cs[CS_START + 1]
    spd = cs[CS_START + 2]
    vfn = 0.0
    vfe = 0.0
    vfd = 0.0
    afn = 0.0
    afe = 0.0
    afd = 0.0
    vz_mode = False
    amax = LEGS[leg, L_ACCEL]
    if typ == LEG_HOLD:
        spn = _leg_target(LEGS, leg, cs, 0)
        spe = _leg_target(LEGS, leg, cs, 1)
        spd = _leg_target(LEGS, leg, cs, 2)
    elif typ == LEG_GOTO or typ == LEG_TAKEOFF:
        tn = _leg_target(LEGS, leg, cs, 0)
        te = _leg_target(LEGS, leg, cs, 1)
        td = _leg_target(LEGS, leg, cs, 2)
        if typ == LEG_TAKEOFF:
            tn = cs[CS_START]
            te = cs[CS_START + 1]
        dn = tn - cs[CS_START]
        de = te - cs[CS_START + 1]
        dd = td - cs[CS_START + 2]
        length = math.sqrt(dn * dn + de * de + dd * dd)
        s, sd, sdd, _ = trapezoid(length, LEGS[leg, L_SPEED], amax, el)
        if length > 0.0:
            dn /= length
            de /= length
            dd /= length
        spn = cs[CS_START] + s * dn
        spe = cs[CS_START + 1] + s * de
        spd = cs[CS_START + 2] + s * dd
        vfn = sd * dn
        vfe = sd * de
        vfd = sd * dd
        afn = sdd * dn
        afe = sdd * de
        afd = sdd * dd
    elif typ == LEG_ORBIT:
        cn = _leg_target(LEGS, leg, cs, 0)
        ce = _leg_target(LEGS, leg, cs, 1)
        spd = _leg_target(LEGS, leg, cs, 2)
        rad = LEGS[leg, L_RADIUS]
        lam = LEGS[leg, L_DIR]
        vmax = LEGS[leg, L_SPEED]
        ta = vmax / amax
        if el < ta:
            th = cs[CS_THETA] + lam * 0.5 * amax * el * el / rad
            thd = lam * amax * el / rad
            thdd = lam * amax / rad
        else:
            th = cs[CS_THETA] + lam * (0.5 * amax * ta * ta + vmax * (el - ta)) / rad
            thd = lam * vmax / rad
            thdd = 0.0
        c = math.cos(th)
        s_ = math.sin(th)
        spn = cn + rad * c
        spe = ce + rad * s_
        vfn = -rad * thd * s_
        vfe = rad * thd * c
        afn = -rad * thdd * s_ - rad * thd * thd * c
        afe = rad * thdd * c - rad * thd * thd * s_
    elif typ == LEG_LAND:
        vz_mode = True
        rate = LEGS[leg, L_SPEED]
        vfd = min(rate, amax * el)
        spn = _leg_target(LEGS, leg, cs, 0)
        spe = _leg_target(LEGS, leg, cs, 1)
        spd = x[2]
    # ---- landing detection -> disarm
    if typ == LEG_LAND:
        if cs[CS_ONGROUND] > 0.5 and abs(x[5]) < 0.15:
            if cs[CS_T_GROUND] < 0.0:
                cs[CS_T_GROUND] = t
            elif t - cs[CS_T_GROUND] > 1.0:
                cs[CS_ARMED] = 0.0
        else:
            cs[CS_T_GROUND] = -1.0
    # ---- position -> velocity
    kp = G[G_POS_P]
    vsn = vfn + kp * (spn - x[0])
    vse = vfe + kp * (spe - x[1])
    vsd = vfd + (0.0 if vz_mode else kp * (spd - x[2]))
    vh = math.sqrt(vsn * vsn + vse * vse)
    if vh > G[G_VMAX_XY]:
        vsn *= G[G_VMAX_XY] / vh
        vse *= G[G_VMAX_XY] / vh
    vsd = clip(vsd, -G[G_VMAX_Z], G[G_VMAX_Z])
    # ---- velocity -> acceleration (PI + feedforward)
    evn = vsn - x[3]
    eve = vse - x[4]
    evd = vsd - x[5]
    on_ground = cs[CS_ONGROUND] > 0.5
    if not (on_ground and typ == LEG_TAKEOFF and el < 0.5):
        lim = 2.0 * G[G_AMAX] / max(G[G_VEL_I], 1e-6)
        cs[CS_VI] = clip(cs[CS_VI] + evn * dt, -lim, lim)
        cs[CS_VI + 1] = clip(cs[CS_VI + 1] + eve * dt, -lim, lim)
        cs[CS_VI + 2] = clip(cs[CS_VI + 2] + evd * dt, -lim, lim)
    asn = afn + G[G_VEL_P] * evn + G[G_VEL_I] * cs[CS_VI]
    ase = afe + G[G_VEL_P] * eve + G[G_VEL_I] * cs[CS_VI + 1]
    asd = afd + G[G_VEL_P] * evd + G[G_VEL_I] * cs[CS_VI + 2]
    # ---- thrust vector f = m (a - g), tilt limited
    fn_ = m * asn
    fe_ = m * ase
    fd_ = m * (asd - g)
    fd_ = min(fd_, -0.1 * m * g)
    fh = math.sqrt(fn_ * fn_ + fe_ * fe_)
    fh_max = -fd_ * tan_tilt
    if fh > fh_max:
        fn_ *= fh_max / fh
        fe_ *= fh_max / fh
    fnorm = math.sqrt(fn_ * fn_ + fe_ * fe_ + fd_ * fd_)
    zbn = -fn_ / fnorm
    zbe = -fe_ / fnorm
    zbd = -fd_ / fnorm
    # desired attitude from body z and yaw
    xcn = math.cos(yaw_sp)
    xce = math.sin(yaw_sp)
    ybn = zbe * 0.0 - zbd * xce
    ybe = zbd * xcn - zbn * 0.0
    ybd = zbn * xce - zbe * xcn
    yl = math.sqrt(ybn * ybn + ybe * ybe + ybd * ybd)
    ybn /= yl
    ybe /= yl
    ybd /= yl
    xbn = ybe * zbd - ybd * zbe
    xbe = ybd * zbn - ybn * zbd
    xbd = ybn * zbe - ybe * zbn
    # rotation matrix columns x_b, y_b, z_b -> quaternion (Shepperd)
    m00 = xbn
    m10 = xbe
    m20 = xbd
    m01 = ybn
    m11 = ybe
    m21 = ybd
    m02 = zbn
    m12 = zbe
    m22 = zbd
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        dw = 0.25 * s
        dxq = (m21 - m12) / s
        dyq = (m02 - m20) / s
        dzq = (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        dw = (m21 - m12) / s
        dxq = 0.25 * s
        dyq = (m01 + m10) / s
        dzq = (m02 + m20) / s
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        dw = (m02 - m20) / s
        dxq = (m01 + m10) / s
        dyq = 0.25 * s
        dzq = (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        dw = (m10 - m01) / s
        dxq = (m02 + m20) / s
        dyq = (m12 + m21) / s
        dzq = 0.25 * s
    # attitude error q_e = conj(q) * q_des
    qw = x[6]
    qx = -x[7]
    qy = -x[8]
    qz = -x[9]
    ew = qw * dw - qx * dxq - qy * dyq - qz * dzq
    ex = qw * dxq + qx * dw + qy * dzq - qz * dyq
    ey = qw * dyq - qx * dzq + qy * dw + qz * dxq
    ez = qw * dzq + qx * dyq - qy * dxq + qz * dw
    if ew < 0.0:
        ex = -ex
        ey = -ey
        ez = -ez
    rmax = G[G_RMAX]
    wsx = clip(2.0 * G[G_ATT_P] * ex, -rmax, rmax)
    wsy = clip(2.0 * G[G_ATT_P] * ey, -rmax, rmax)
    wsz = clip(2.0 * G[G_YAW_P] * ez, -rmax, rmax)
    # ---- rate loop -> torque demand
    ewx = wsx - x[10]
    ewy = wsy - x[11]
    ewz = wsz - x[12]
    if not on_ground:
        cs[CS_WI] = clip(cs[CS_WI] + ewx * dt, -0.3, 0.3)
        cs[CS_WI + 1] = clip(cs[CS_WI + 1] + ewy * dt, -0.3, 0.3)
        cs[CS_WI + 2] = clip(cs[CS_WI + 2] + ewz * dt, -0.3, 0.3)
    axd = G[G_RATE_P] * ewx + G[G_RATE_I] * cs[CS_WI]
    ayd = G[G_RATE_P] * ewy + G[G_RATE_I] * cs[CS_WI + 1]
    azd = G[G_RATE_P] * ewz + G[G_RATE_I] * cs[CS_WI + 2]
    p = x[10]
    q = x[11]
    r = x[12]
    jx = P[P_J] * p + P[P_J + 1] * q + P[P_J + 2] * r
    jy = P[P_J + 3] * p + P[P_J + 4] * q + P[P_J + 5] * r
    jz = P[P_J + 6] * p + P[P_J + 7] * q + P[P_J + 8] * r
    tqx = P[P_J] * axd + P[P_J + 1] * ayd + P[P_J + 2] * azd + (q * jz - r * jy)
    tqy = P[P_J + 3] * axd + P[P_J + 4] * ayd + P[P_J + 5] * azd + (r * jx - p * jz)
    tqz = P[P_J + 6] * axd + P[P_J + 7] * ayd + P[P_J + 8] * azd + (p * jy - q * jx)
    # collective thrust: projection of f on the current body -z axis
    r02 = 2.0 * (x[7] * x[9] + x[6] * x[8])
    r12 = 2.0 * (x[8] * x[9] - x[6] * x[7])
    r22 = 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8])
    thrust = -(fn_ * r02 + fe_ * r12 + fd_ * r22)
    if thrust < 0.0:
        thrust = 0.0
    if cs[CS_ARMED] < 0.5:
        for j in range(u.shape[0]):
            u[j] = 0.0
    else:
        mix_multirotor(thrust, tqx, tqy, tqz, ACT, MIX, u, wk)
    trace[0] = spn
    trace[1] = spe
    trace[2] = spd
    trace[3] = math.sqrt((x[0] - spn) ** 2 + (x[1] - spe) ** 2)
    trace[4] = spd - x[2]
    trace[5] = math.sqrt((x[3] - vfn) ** 2 + (x[4] - vfe) ** 2 + (x[5] - vfd) ** 2)
    trace[6] = leg


@njit(cache=True, **_NO_NRT)
def mix_multirotor(thrust, tqx, tqy, tqz, ACT, MIX, u, wk) -> None:  # noqa: ANN001
    """omega^2 = pinv(E) [T, Mx, My, Mz] with roll/pitch > thrust > yaw priority, then invert eq. 1."""
    n = MIX.shape[0]
    lo = 1e300
    hi = 1e300
    for j in range(n):
        wb = max(ACT[j, A_WB], 0.0)
        lo = wb * wb if j == 0 else min(lo, wb * wb)
        hi = ACT[j, A_WMAX] ** 2 if j == 0 else min(hi, ACT[j, A_WMAX] ** 2)
    base = wk[0]
    rp = wk[1]
    yw = wk[2]
    for j in range(n):
        base[j] = MIX[j, 0] * thrust
        rp[j] = MIX[j, 1] * tqx + MIX[j, 2] * tqy
        yw[j] = MIX[j, 3] * tqz
    # roll/pitch must fit in the range: scale it down if needed
    rmin = rp[0]
    rmax = rp[0]
    for j in range(1, n):
        rmin = min(rmin, rp[j])
        rmax = max(rmax, rp[j])
    span = rmax - rmin
    avail = hi - lo
    if span > avail and span > 0.0:
        k = avail / span
        for j in range(n):
            rp[j] *= k
    # shift the collective so roll/pitch fits (thrust gives way)
    mmin = 1e300
    mmax = -1e300
    for j in range(n):
        v = base[j] + rp[j]
        mmin = min(mmin, v)
        mmax = max(mmax, v)
    shift = 0.0
    if mmin < lo:
        shift = lo - mmin
    if mmax + shift > hi:
        shift = hi - mmax
    # yaw with the largest scale that keeps every motor in range
    lam = 1.0
    for j in range(n):
        v = base[j] + rp[j] + shift
        if yw[j] > 0.0:
            lam = min(lam, max(hi - v, 0.0) / yw[j])
        elif yw[j] < 0.0:
            lam = min(lam, max(v - lo, 0.0) / -yw[j])
    for j in range(n):
        w2 = base[j] + rp[j] + shift + lam * yw[j]
        w2 = clip(w2, lo, hi)
        s = (math.sqrt(w2) - ACT[j, A_WB]) / ACT[j, A_CR]
        u[j] = clip(s, 0.0, 1.0)


# ----------------------------------------------------------------------------------------- guidance
@njit(cache=True, **_NO_NRT)
def path_course(x, t, cs, LEGS, leg, kind, k_path, chi_inf, k_orbit, r_loiter, speed):  # noqa: ANN001, ANN201
    """Vector-field guidance (Beard & McLain ch. 10): course command, track error, feed-forward turn rate."""
    typ = int(LEGS[leg, L_TYPE])
    if typ == LEG_GOTO:
        tn = _leg_target(LEGS, leg, cs, 0)
        te = _leg_target(LEGS, leg, cs, 1)
        dn = tn - cs[CS_START]
        de = te - cs[CS_START + 1]
        if dn * dn + de * de < 1e-9:
            return cs[CS_YAW0], 0.0, 0.0, tn, te
        chi_q = math.atan2(de, dn)
        e_py = -math.sin(chi_q) * (x[0] - cs[CS_START]) + math.cos(chi_q) * (x[1] - cs[CS_START + 1])
        chi_c = chi_q - chi_inf * 2.0 / _PI * math.atan(k_path * e_py)
        length = math.sqrt(dn * dn + de * de)
        along = ((x[0] - cs[CS_START]) * dn + (x[1] - cs[CS_START + 1]) * de) / length
        along = clip(along, 0.0, length)
        return chi_c, abs(e_py), 0.0, cs[CS_START] + along * dn / length, cs[CS_START + 1] + along * de / length
    # orbit (fixed-wing hold = loiter orbit)
    cn = _leg_target(LEGS, leg, cs, 0)
    ce = _leg_target(LEGS, leg, cs, 1)
    if typ == LEG_ORBIT:
        rad = LEGS[leg, L_RADIUS]
        lam = LEGS[leg, L_DIR]
    else:
        rad = r_loiter
        lam = 1.0
    dn = x[0] - cn
    de = x[1] - ce
    d = math.sqrt(dn * dn + de * de)
    phi = math.atan2(de, dn)
    chi_c = phi + lam * (0.5 * _PI + math.atan(k_orbit * (d - rad) / rad))
    rate_ff = lam * speed / rad if d > 0.5 * rad else 0.0
    return chi_c, abs(d - rad), rate_ff, cn + rad * math.cos(phi), ce + rad * math.sin(phi)


@njit(cache=True, **_NO_NRT)
def control_fixed_wing(x, t, dt, cs, P, ACT, LEGS, G, u, aux, trace):  # noqa: ANN001
    leg = mission_update(x, t, cs, LEGS, KIND_FIXED_WING)
    typ = int(LEGS[leg, L_TYPE])
    el = t - cs[CS_T_LEG]
    g = aux[7]  # gravity at x, from the derivative
    speed_c = LEGS[leg, L_SPEED]
    if not speed_c > 0.0:
        speed_c = G[G_FW_VCRUISE]
    chi_c, track, rate_ff, rn, re = path_course(x, t, cs, LEGS, leg, KIND_FIXED_WING, G[G_FW_KPATH],
                                                G[G_FW_CHIINF], G[G_FW_KORBIT], G[G_FW_RLOITER], speed_c)
    # altitude reference (ramped at L_VZ when given)
    h_t = -_leg_target(LEGS, leg, cs, 2)
    h0 = -cs[CS_START + 2]
    vz = LEGS[leg, L_VZ]
    if vz > 0.0 and typ == LEG_GOTO:
        dh = h_t - h0
        step = vz * el
        h_c = h_t if abs(dh) <= step else h0 + (step if dh > 0 else -step)
    else:
        h_c = h_t
    roll, pitch, yaw = quat_euler(x)
    va = math.sqrt(aux[4] * aux[4] + aux[5] * aux[5] + aux[6] * aux[6])
    vg = math.sqrt(x[3] * x[3] + x[4] * x[4])
    chi = math.atan2(x[4], x[3]) if vg > 1.0 else yaw
    e_chi = wrap_pi(chi_c - chi)
    cs[CS_INT_A] = clip(cs[CS_INT_A] + e_chi * dt, -0.5, 0.5)
    phi_ff = math.atan(rate_ff * vg / g)
    phi_c = clip(phi_ff + G[G_FW_CHI_P] * e_chi + G[G_FW_CHI_I] * cs[CS_INT_A], -G[G_FW_PHIMAX], G[G_FW_PHIMAX])
    ia = int(P[P_IDX_AIL])
    ie = int(P[P_IDX_ELE])
    ir = int(P[P_IDX_RUD])
    it = int(P[P_IDX_THR])
    sgn_a = 1.0 if P[P_CRDA] >= 0.0 else -1.0
    sgn_e = 1.0 if P[P_CMDE] >= 0.0 else -1.0
    sgn_r = 1.0 if P[P_CNDR] >= 0.0 else -1.0
    u[ia] = clip(sgn_a * (G[G_FW_PHI_P] * (phi_c - roll) - G[G_FW_PHI_D] * x[10]), -1.0, 1.0)
    r_c = g * math.tan(roll) * math.cos(pitch) / max(va, 5.0)
    u[ir] = clip(sgn_r * G[G_FW_YD] * (r_c - x[12]), -1.0, 1.0)
    e_h = h_c - (-x[2])
    lim_h = G[G_FW_THMAX] / max(G[G_FW_H_I], 1e-6)
    cs[CS_INT_B] = clip(cs[CS_INT_B] + e_h * dt, -lim_h, lim_h)
    th_c = clip(G[G_FW_H_P] * e_h + G[G_FW_H_I] * cs[CS_INT_B], -G[G_FW_THMAX], G[G_FW_THMAX])
    alpha = math.atan2(aux[6], aux[4]) if va > 1.0 else 0.0
    de_trim = -(P[P_CM0] + P[P_CMA] * alpha) / P[P_CMDE] / ACT[ie, A_DMAX]
    u[ie] = clip(de_trim + sgn_e * (G[G_FW_TH_P] * (th_c - pitch) - G[G_FW_TH_D] * x[11]), -1.0, 1.0)
    e_v = speed_c - va
    lim_v = 1.0 / max(G[G_FW_V_I], 1e-6)
    cs[CS_INT_C] = clip(cs[CS_INT_C] + e_v * dt, 0.0, lim_v)
    u[it] = clip(G[G_FW_V_P] * e_v + G[G_FW_V_I] * cs[CS_INT_C], 0.0, 1.0)
    trace[0] = rn
    trace[1] = re
    trace[2] = -h_c
    trace[3] = track
    trace[4] = -x[2] - h_c
    trace[5] = va - speed_c
    trace[6] = leg


@njit(cache=True, **_NO_NRT)
def control_surface(x, t, dt, cs, P, ACT, LEGS, G, u, aux, trace, kind):  # noqa: ANN001
    """Rover and boat: vector-field guidance, heading -> yaw rate -> steering/rudder, speed PI -> throttle."""
    leg = mission_update(x, t, cs, LEGS, kind)
    typ = int(LEGS[leg, L_TYPE])
    speed_c = LEGS[leg, L_SPEED]
    if not speed_c > 0.0:
        speed_c = G[G_GV_VCRUISE]
    yaw = quat_yaw(x)
    ub = aux[9]
    it = int(P[P_IDX_THR])
    if kind == KIND_ROVER:
        isteer = int(P[P_IDX_STEER])
    else:
        isteer = int(P[P_IDX_RUD])
    if typ == LEG_HOLD:
        u[it] = 0.0
        u[isteer] = 0.0
        cs[CS_INT_A] = 0.0
        cs[CS_INT_B] = 0.0
        hn = _leg_target(LEGS, leg, cs, 0)
        he = _leg_target(LEGS, leg, cs, 1)
        trace[0] = hn
        trace[1] = he
        trace[2] = 0.0
        trace[3] = math.sqrt((x[0] - hn) ** 2 + (x[1] - he) ** 2)
        trace[4] = 0.0
        trace[5] = math.sqrt(x[3] * x[3] + x[4] * x[4])
        trace[6] = leg
        return
    chi_c, track, rate_ff, rn, re = path_course(x, t, cs, LEGS, leg, kind, G[G_GV_KPATH], G[G_GV_CHIINF],
                                                G[G_GV_KORBIT], 1.0, speed_c)
    e_psi = wrap_pi(chi_c - yaw)
    r_c = clip(G[G_GV_PSI_P] * e_psi + rate_ff, -G[G_GV_RMAX], G[G_GV_RMAX])
    if kind == KIND_ROVER:
        delta = math.atan(P[P_WHEELBASE] * r_c / max(ub, 0.5))
        u[isteer] = clip(delta / ACT[isteer, A_DMAX], -1.0, 1.0)
        vmax = ACT[it, A_WMAX] * ACT[it, A_WHEELV]
        ff = speed_c / vmax
    else:
        e_r = r_c - x[12]
        cs[CS_INT_B] = clip(cs[CS_INT_B] + e_r * dt, -1.0, 1.0)
        u[isteer] = clip(G[G_GV_R_P] * e_r + G[G_GV_R_I] * cs[CS_INT_B], -1.0, 1.0)
        ff = 0.0
    e_u = speed_c - ub
    lim = 1.0 / max(G[G_GV_V_I], 1e-6)
    cs[CS_INT_A] = clip(cs[CS_INT_A] + e_u * dt, -lim, lim)
    u[it] = clip(ff + G[G_GV_V_P] * e_u + G[G_GV_V_I] * cs[CS_INT_A], 0.0, 1.0)
    trace[0] = rn
    trace[1] = re
    trace[2] = 0.0
    trace[3] = track
    trace[4] = 0.0
    trace[5] = ub - speed_c
    trace[6] = leg


@njit(cache=True, **_NO_NRT)
def controller(x, t, dt, cs, P, ACT, LEGS, G, MIX, u, aux, trace, wk, tan_tilt) -> None:  # noqa: ANN001, PLR0913
    """The built-in controller of the vehicle kind; ``aux``: ``deriv``'s auxiliary outputs at ``x``."""
    kind = int(P[P_KIND])
    if kind == KIND_MULTIROTOR:
        control_multirotor(x, t, dt, cs, P, ACT, LEGS, G, MIX, u, trace, wk, aux[7], tan_tilt)
    elif kind == KIND_FIXED_WING:
        control_fixed_wing(x, t, dt, cs, P, ACT, LEGS, G, u, aux, trace)
    else:
        control_surface(x, t, dt, cs, P, ACT, LEGS, G, u, aux, trace, kind)


# ----------------------------------------------------------------------------------------- main loop
@njit(cache=True, **_NO_NRT)
def actuator_rates(x, u, armed, ACT, dx) -> None:  # noqa: ANN001
    """The actuator part of the derivative (eq. 1 lag for motors, first-order servos)."""
    for j in range(ACT.shape[0]):
        a = x[X_ACT + j]
        if ACT[j, A_TYPE] == ACT_MOTOR:
            if armed:
                s = clip(u[j], 0.0, 1.0)
                tgt = clip(ACT[j, A_CR] * s + ACT[j, A_WB], 0.0, ACT[j, A_WMAX])
            else:
                tgt = 0.0
        else:
            tgt = clip(u[j], -1.0, 1.0) * ACT[j, A_DMAX]
        dx[X_ACT + j] = (tgt - a) / ACT[j, A_TAU]


@njit(cache=True)
def run(x, cs, u, gust, n, k0, dt, P, ACT, CP, ATM, SCHT, SCHV, LEGS, G, MIX,  # noqa: ANN001, PLR0913
        wind_steady, gust_a, gust_b, noise, external, armed_ext, out, uout, aout) -> None:
    """Advance ``n`` RK4 steps from step index ``k0``; row i of ``out`` is the state *before* step i.

    ``external``: use ``u`` as given (armed = ``armed_ext``) instead of the built-in controller.
    """
    nx = x.shape[0]
    n_act = ACT.shape[0]
    k1 = np.zeros(nx)
    k2 = np.zeros(nx)
    k3 = np.zeros(nx)
    k4 = np.zeros(nx)
    xt = np.zeros(nx)
    aux = np.zeros(16)
    auxt = np.zeros(16)
    wind = np.zeros(3)
    trace = np.zeros(8)
    wk = np.zeros((3, n_act))  # mixer workspace
    lon_den = (P[P_RN] + P[P_H0]) * math.cos(P[P_LAT0])
    tan_tilt = math.tan(G[G_MAX_TILT])
    for i in range(n):
        t = (k0 + i) * dt
        for k in range(3):
            wind[k] = wind_steady[k] + gust[k]
        # forces depend on the state only (every actuator is lagged), so one evaluation serves the
        # outputs, the controller's view of the truth and the first RK4 stage; only the actuator
        # rates are redone once the command is known
        pres, temp, rho = atmosphere(P[P_H0] - x[2], schedule_offset(t, SCHT, SCHV), P, ATM)
        deriv(x, u, cs[CS_ARMED] > 0.5, wind, rho, P, ACT, CP, k1, aux)
        cs[CS_ONGROUND] = aux[3]
        if not external:
            controller(x, t, dt, cs, P, ACT, LEGS, G, MIX, u, aux, trace, wk, tan_tilt)
            armed = cs[CS_ARMED] > 0.5
        else:
            armed = armed_ext
            trace[:] = np.nan
        actuator_rates(x, u, armed, ACT, k1)
        write_row(x, k1, aux, wind, pres, temp, rho, lon_den, P, out, i)
        for k in range(3):
            out[i, O_SP + k] = trace[k]
        out[i, O_LEG] = trace[6]
        out[i, O_TRACK] = trace[3]
        out[i, O_ALTERR] = trace[4]
        out[i, O_SPDERR] = trace[5]
        out[i, O_ARMED] = 1.0 if armed else 0.0
        for j in range(n_act):
            uout[i, j] = u[j]
            aout[i, j] = x[X_ACT + j]
        # RK4 with u and wind held over the step
        for k in range(nx):
            xt[k] = x[k] + 0.5 * dt * k1[k]
        deriv(xt, u, armed, wind, rho, P, ACT, CP, k2, auxt)
        for k in range(nx):
            xt[k] = x[k] + 0.5 * dt * k2[k]
        deriv(xt, u, armed, wind, rho, P, ACT, CP, k3, auxt)
        for k in range(nx):
            xt[k] = x[k] + dt * k3[k]
        deriv(xt, u, armed, wind, rho, P, ACT, CP, k4, auxt)
        for k in range(nx):
            x[k] += dt / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
        qn = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
        for k in range(6, 10):
            x[k] /= qn
        for k in range(3):
            gust[k] = gust_a[k] * gust[k] + gust_b[k] * noise[i, k]


@njit(cache=True)
def observe(x, u, armed, wind, t, P, ACT, CP, ATM, SCHT, SCHV, out) -> None:  # noqa: ANN001
    """One output row of the current state (no stepping), as ``run`` writes it."""
    nx = x.shape[0]
    k1 = np.zeros(nx)
    aux = np.zeros(16)
    pres, temp, rho = atmosphere(P[P_H0] - x[2], schedule_offset(t, SCHT, SCHV), P, ATM)
    deriv(x, u, armed, wind, rho, P, ACT, CP, k1, aux)
    write_row(x, k1, aux, wind, pres, temp, rho, (P[P_RN] + P[P_H0]) * math.cos(P[P_LAT0]), P, out, 0)
    out[0, O_ARMED] = 1.0 if armed else 0.0
