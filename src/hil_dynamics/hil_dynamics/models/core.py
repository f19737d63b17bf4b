"""The 6DOF core: the layout of the packed arrays, the state derivative (numba kernels).

``P``: scalar vehicle parameters; ``ACT`` (n_act, A_N): one row per actuator; ``CP`` (n_cp, C_N): one row
per contact / buoyancy point; ``G``: controller gains; ``X``: the state vector; ``LEGS`` (n_legs, L_N):
the compiled flight task; ``CS``: controller state; ``OUT`` (n, O_N): one row per physics step.
Numba treats these module-level ints as compile-time constants.

The kernels are split by concern, each module importing only those above it in this list:
``environment`` (gravity, ISA: one scalar kernel each), ``core`` (this file: the layout, the scalar
helpers, the derivative with actuators, contacts and aerodynamics, and the environment at the vehicle),
``guidance`` (flight-task legs, profiles, path following), ``control`` (the built-in controllers and
the multirotor mixer), ``integrator`` (the RK4 loop ``run``, ``observe``, the output rows). A kernel
holds the compiled code of the kernels it calls and the constants it reads from other modules, so
the whole group shares one on-disk cache stamp (``jit``): an edit of any of these files recompiles
them all. Calls between the modules cost what calls inside one file cost (numba links the callee
into the caller either way); the loop ``run`` keeps the hot path in one compiled function.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hil_dynamics.models import jit
from hil_dynamics.models.environment import R_AIR_JPKGK, geopotential_kernel, gravity_kernel, isa_kernel
from hil_dynamics.models.jit import NO_NRT

jit.install()  # before the first @njit(cache=True) of this module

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

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@njit(cache=True, **NO_NRT)
def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + _PI) % _TWO_PI - _PI


@njit(cache=True, **NO_NRT)
def clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, **NO_NRT)
def quat_yaw(x) -> float:  # noqa: ANN001
    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


@njit(cache=True, **NO_NRT)
def quat_euler(x):  # noqa: ANN001, ANN201
    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = math.asin(clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


@njit(cache=True, **NO_NRT)
def gravity_mps2(x, P) -> float:  # noqa: ANN001
    """WGS84 normal gravity at the vehicle (latitude from the flat-earth north offset)."""
    return gravity_kernel(P[P_LAT0] + x[X_POS] / (P[P_RM] + P[P_H0]), P[P_H0] - x[X_POS + 2])


@njit(cache=True, **NO_NRT)
def atmosphere(h_m: float, temp_off_k: float, P):  # noqa: ANN001, ANN201
    """(pressure_pa, temp_k, density) at ellipsoidal height ``h_m``: ``environment.isa_kernel`` at the
    geopotential altitude, plus the pressure / sea-level temperature offsets and ``temp_off_k``, the
    scheduled temperature offset of ``environment.AmbientTemperature`` (``schedule_offset``; 0 without
    a schedule)."""
    p, temp = isa_kernel(geopotential_kernel(h_m))
    p += P[P_P_OFF]
    temp += P[P_T_OFF]
    temp += temp_off_k  # exact no-op when 0 (temp > 0 K)
    rho = p / (R_AIR_JPKGK * max(temp, 100.0)) if p > 0.0 else 0.0
    return p, temp, rho


@njit(cache=True)
def schedule_offset(t_s: float, SCHT, SCHV) -> float:  # noqa: ANN001
    """The scheduled temperature offset [K] at sim time ``t_s`` (0 without a schedule)."""
    if SCHT.shape[0] > 0:
        return np.interp(t_s, SCHT, SCHV)
    return 0.0


@njit(cache=True, **NO_NRT)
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


@njit(cache=True, **NO_NRT)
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
