"""The compiled core of the reference autopilot: array layouts and the one per-period ``step``.

Constants and kernels share this one file on purpose (as in hil_dynamics' core): numba's on-disk
cache is keyed on the source file of a kernel, so constants or callees kept in another module could
go stale in a cached ``step``. Numba treats the module-level ints below as compile-time constants.

Arrays (all float64 unless noted; the Python side, ``hil_autopilot.models.autopilot``, owns them):

- ``PRM (P_N,)``: scalar parameters (``P_*``), packed by ``params.pack``.
- ``ROT (n_act, R_N)``: one row per rotor (position FRD, spin sign, k_T, k_Q, c_r, omega_b).
- ``MIX (n_act, 4)``: pseudo-inverse of the control-effectiveness matrix E (rows T, Mx, My, Mz per
  unit omega^2): omega^2 = MIX @ [T, Mx, My, Mz].
- ``MIS (n_items, M_N)``: the compiled mission (``mission.compile_mission``).
- ``X (n_imu, X_N)``: one EKF instance per IMU (nominal state, accumulators, status); ``PC (n_imu,
  15, 15)`` its error-state covariance (order dtheta_ned, dv_ned, dp_ned, dbg_frd, dba_frd).
- input rings ``IB (n_imu, cap, 7)`` [t, gyro3, accel3], ``MB (n_mag, cap, 4)`` [t, mag3 gauss],
  ``BB (n_baro, cap, 3)`` [t, p_pa, temp], ``GB (n_gnss, cap, G_N)``; ``QI (4, 3, 3) int64``
  [sensor type, instance, (written, read, overflowed)]; ``AUX (4, 3, 4)`` [last valid t, last
  mag vector (mag rows)].
- ``CS (C_N,)``: controller, mission, failsafe and selector state; ``EV (cap, 5)`` event ring
  [t, kind, reason, instance, value] with ``EQ (2,) int64`` [written, read].
- ``U (n_act + 1,)``: output, normalised motor commands 0..1 and the armed flag last.

Times inside the arrays are float64 nanoseconds (exact below 2^53 ns, 104 days).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---------------------------------------------------------------- parameters (PRM)
(P_MASS, P_JX, P_JY, P_JZ, P_G, P_NACT, P_DT, P_HOVER_THR,
 P_POS_P, P_POS_P1, P_POS_P2, P_VEL_P, P_VEL_P1, P_VEL_P2, P_VEL_I, P_VEL_I1, P_VEL_I2,
 P_VEL_D, P_VEL_D1, P_VEL_D2, P_ATT_P, P_ATT_P1, P_ATT_P2, P_YAW_W,
 P_RATE_P, P_RATE_P1, P_RATE_P2, P_RATE_I, P_RATE_I1, P_RATE_I2, P_RATE_D, P_RATE_D1, P_RATE_D2,
 P_RATE_IMAX, P_TILT_MAX, P_VXY_MAX, P_VUP_MAX, P_VDN_MAX, P_AXY_MAX, P_RATE_MAX_RP, P_RATE_MAX_Y,
 P_THR_MIN, P_THR_MAX, P_AIRMODE, P_LAND_SPEED, P_TKO_SPEED, P_D_TAU, P_LAND_T, P_AUTO_ARM,
 P_GYR_N, P_ACC_N, P_GYRB_N, P_ACCB_N, P_GPS_PN, P_GPS_VN, P_BARO_N, P_HDG_N,
 P_GATE_POS, P_GATE_VEL, P_GATE_HGT, P_GATE_HDG, P_GPS_DELAY, P_DECL, P_MAG_STR, P_MAG_STR_TOL,
 P_GPS_TOUT, P_BARO_TOUT, P_MAG_TOUT, P_IMU_TOUT, P_ALIGN_T, P_GPS_MAXEPH, P_GPS_MINSAT, P_RESET_TOUT,
 P_BARO_OFF_TAU, P_INIT_TILT, P_INIT_YAW, P_INIT_VEL, P_INIT_POS, P_INIT_HGT, P_INIT_BG, P_INIT_BA,
 P_STUCK_T, P_CONS_GYR, P_CONS_ACC, P_CONS_T, P_FAKE_POS_N, P_NOAID_N, P_BG_LIM, P_BA_LIM, P_RATIO_TAU,
 P_BADACC_N,
 P_LAT0, P_LON0, P_H0, P_RM, P_RN,
 P_FS_EST_ACT, P_FS_EST_RATIO, P_FS_EST_T, P_FS_GPS_ACT, P_FS_GPS_T, P_FS_TILT, P_FS_TILT_T,
 P_FS_IMPACT_MPS2, P_FS_IMPACT_V, P_FS_DESC_RATE, P_FS_DESC_THR, P_SEL_MARGIN, P_SEL_T,
 P_N) = range(110)

# rotor rows (ROT)
R_PX, R_PY, R_PZ, R_SPIN, R_KT, R_KQ, R_CR, R_WB, R_N = range(9)

# mission items (MIS)
ITEM_HOLD, ITEM_GOTO, ITEM_ORBIT, ITEM_TAKEOFF, ITEM_LAND = range(5)
M_KIND, M_X, M_Y, M_Z, M_SPEED, M_ACCEPT, M_DURATION, M_YAW, M_RADIUS, M_DIR, M_RATE, M_N = range(12)

# GNSS ring columns
(G_T, G_FIX, G_LAT, G_LON, G_ALT, G_VN, G_VE, G_VD, G_EPH, G_EPV, G_SACC, G_NSAT, G_N) = range(13)

# sensor types (QI, AUX)
S_IMU, S_MAG, S_BARO, S_GNSS = range(4)

# EKF instance row (X)
X_Q = 0  # quaternion body FRD -> NED, w x y z
X_V = 4  # velocity NED [m/s]
X_P = 7  # position NED about home [m]
X_BG = 10  # gyro bias FRD [rad/s]
X_BA = 13  # accel bias FRD [m/s^2]
X_DANG = 16  # delta angle accumulated since the last prediction [rad]
X_DVEL = 19  # delta velocity [m/s]
X_DT = 22  # accumulated time [s]
X_TLAST = 23  # time of the last IMU sample [ns] (-1: none)
X_ALIGNED = 24  # 0 aligning, 1 tilt+yaw aligned
X_ALN_N = 25  # alignment sample count
X_ALN_A = 26  # accel sum (3)
X_GMEAN = 29  # mean gyro of the last period (3)
X_AMEAN = 32  # mean accel of the last period (3)
X_STUCK_T0 = 35  # since when the IMU sample repeats exactly [ns]
X_LASTG = 36  # last gyro sample (3)
X_LASTA = 39  # last accel sample (3)
X_BARO_OFF = 42  # baro height of home [m]
X_BARO_OK = 43
X_T_GPS = 44  # last GNSS fusion attempt with a usable fix [ns]
X_T_BARO = 45
X_T_MAG = 46
X_IN_VEL = 47  # GNSS velocity innovations N E D (3)
X_IN_POS = 50  # GNSS position innovations N E (2)
X_IN_HGT = 52
X_IN_HDG = 53
X_TR_VEL = 54  # test ratios (last)
X_TR_POS = 55
X_TR_HGT = 56
X_TR_HDG = 57
X_FLAGS = 58  # fault flags (F_*)
X_CTRL = 59  # sensors in use (CM_*)
X_SOL = 60  # solution status (SOL_*)
X_T_POS_OK = 61  # last accepted GNSS position [ns]
X_T_VEL_OK = 62
X_T_HGT_OK = 63
X_GPS_ORIGIN = 64  # horizontal position initialised from GNSS
X_TR_VEL_LP = 65  # low-passed test ratios
X_TR_POS_LP = 66
X_TR_HGT_LP = 67
X_CONS_G = 68  # IMU-to-IMU consistency error, gyro [rad/s] (low-passed)
X_CONS_A = 69  # accel [m/s^2]
X_T_CONS0 = 70  # since when inconsistent [ns] (-1: consistent)
X_T_IMU_OK = 71  # last good IMU sample [ns]
X_T_START = 72  # first IMU sample [ns]
X_COMB = 73  # combined test ratio (selector)
X_T_REJ0 = 74  # since when GNSS position is rejected [ns] (-1)
X_NRESET = 75  # resets to GNSS
X_DX = 76  # error-state accumulator (15)
X_STUCK_A0 = 91  # since when the accel sample repeats exactly [ns] (X_STUCK_T0: the gyro)
X_LAST_PN = 92  # last accepted GNSS position N, E [m] (the no-aiding fake position)
X_LAST_PE = 93
X_ZV = 94  # last GNSS vertical velocity innovation over its SD (EKF2's bad_acc_vertical check)
X_T_BADACC = 95  # last bad_acc_vertical detection [ns]
X_N = 96
_BADACC_PROBATION_S = 10.0  # the flag holds this long after the last detection (EKF2 BADACC_PROBATION)

# fault / innovation-check flags (X_FLAGS), PX4 estimator_status meaning
F_REJ_VEL = 1
F_REJ_POS = 2
F_REJ_HGT = 4
F_REJ_HDG = 8
F_IMU_TIMEOUT = 16
F_IMU_STUCK = 32
F_IMU_INCONS = 64
F_GPS_TIMEOUT = 128
F_BARO_TIMEOUT = 256
F_MAG_TIMEOUT = 512
F_NUMERICAL = 1024
F_MAG_FIELD = 2048
F_BAD_ACC_VERT = 4096
F_NOT_ALIGNED = 8192
# sensors in use (X_CTRL), PX4 control_mode_flags meaning
CM_TILT = 1
CM_YAW = 2
CM_GPS = 4
CM_BARO = 8
CM_MAG = 16
CM_IN_AIR = 32
CM_FAKE_POS = 64
# solution status (X_SOL), PX4 solution_status_flags meaning
SOL_ATT = 1
SOL_VEL_H = 2
SOL_VEL_V = 4
SOL_POS_H_REL = 8
SOL_POS_H_ABS = 16
SOL_POS_V_ABS = 32
SOL_GPS_GLITCH = 64

# modes (CS[C_MODE])
MODE_WAIT, MODE_MISSION, MODE_LAND, MODE_DESCEND, MODE_ALTHOLD, MODE_CUT, MODE_LANDED = range(7)

# controller / global state (CS)
(C_ARMED, C_MODE, C_SEL, C_MIS_IDX, C_MIS_T0, C_MIS_P0, C_MIS_P01, C_MIS_P02, C_YAW_SP,
 C_PSP, C_PSP1, C_PSP2, C_VFF, C_VFF1, C_VFF2, C_AFF, C_AFF1, C_AFF2, C_VLIM, C_VZ_ONLY, C_VZ_SP,
 C_IV, C_IV1, C_IV2, C_IR, C_IR1, C_IR2, C_VPREV, C_VPREV1, C_VPREV2, C_DV, C_DV1, C_DV2,
 C_RPREV, C_RPREV1, C_RPREV2, C_DR, C_DR1, C_DR2, C_THR, C_T_LAST, C_T_LAND0,
 C_FS_EST_T0, C_FS_GPS_T0, C_FS_TILT_T0, C_SEL_MAG, C_SEL_BARO, C_SEL_GNSS, C_TKO_Z, C_STARTED,
 C_SEL_T0, C_RSP, C_RSP1, C_RSP2, C_QSP, C_QSP1, C_QSP2, C_QSP3, C_FS_CAUSE, C_LAST_FLAGS, C_IMPACT_N,
 C_GNSS_H, C_GNSS_H_T, C_BARO_H, C_BARO_VZ, C_BARO_T, C_N) = range(67)

# events (EV kind); the reason codes are per kind (texts in hil_autopilot.models.events)
EV_ARMED, EV_DISARMED, EV_ALIGNED, EV_GPS_AID, EV_EKF_FLAG, EV_EKF_RESET, EV_IMU_FAILOVER, \
    EV_SENSOR_SWITCH, EV_FS_ESTIMATOR, EV_FS_GNSS, EV_FS_CRASH, EV_MISSION_ITEM, EV_LANDED, EV_MODE = range(14)

_PI = math.pi
_TWO_PI = 2.0 * math.pi
ISA_T0_K = 288.15
ISA_L_KPM = 0.0065
ISA_P0_PA = 101325.0
ISA_R = 287.05287
ISA_G0 = 9.80665


# ---------------------------------------------------------------- scalar helpers (inlined)
@njit(inline="always", cache=True)
def wrap_pi(a: float) -> float:
    return (a + _PI) % _TWO_PI - _PI


@njit(inline="always", cache=True)
def clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else (hi if v > hi else v)


@njit(inline="always", cache=True)
def baro_height_m(p_pa: float) -> float:
    """ISA troposphere pressure altitude [m] of a static pressure [Pa]."""
    return ISA_T0_K / ISA_L_KPM * (1.0 - (p_pa / ISA_P0_PA) ** (ISA_R * ISA_L_KPM / ISA_G0))


# ---------------------------------------------------------------- quaternion scalars (inlined)
@njit(inline="always", cache=True)
def qmul(aw: float, ax: float, ay: float, az: float, bw: float, bx: float, by: float, bz: float
         ) -> tuple[float, float, float, float]:
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@njit(inline="always", cache=True)
def store_unit_quat(x, i: int, w: float, qx: float, qy: float, qz: float) -> None:  # noqa: ANN001
    """x[i:i+4] <- (w, qx, qy, qz) / |(w, qx, qy, qz)|."""
    n = math.sqrt(w * w + qx * qx + qy * qy + qz * qz)
    x[i] = w / n
    x[i + 1] = qx / n
    x[i + 2] = qy / n
    x[i + 3] = qz / n


@njit(cache=True)
def quat_to_dcm(q, R) -> None:  # noqa: ANN001
    """Rotation matrix body -> NED of quaternion ``q`` (w, x, y, z) into ``R (3, 3)``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True)
def quat_from_euler(roll: float, pitch: float, yaw: float, q) -> None:  # noqa: ANN001
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    q[0] = cr * cp * cy + sr * sp * sy
    q[1] = sr * cp * cy - cr * sp * sy
    q[2] = cr * sp * cy + sr * cp * sy
    q[3] = cr * cp * sy - sr * sp * cy


# ---------------------------------------------------------------- events
@njit(cache=True)
def emit(EV, EQ, t: float, kind: int, reason: int, inst: int, value: float) -> None:  # noqa: ANN001
    """Append an event; the ring keeps the newest ``cap`` (the reader sees the loss in EQ)."""
    cap = EV.shape[0]
    k = EQ[0] % cap
    EV[k, 0] = t
    EV[k, 1] = kind
    EV[k, 2] = reason
    EV[k, 3] = inst
    EV[k, 4] = value
    EQ[0] += 1


# ---------------------------------------------------------------- EKF
@njit(cache=True)
def ekf_reset_cov(x, Pc, PRM, tilt_sd: float, yaw_sd: float, vel_sd: float, pos_sd: float,  # noqa: ANN001
                  hgt_sd: float) -> None:
    for i in range(15):
        for j in range(15):
            Pc[i, j] = 0.0
    Pc[0, 0] = tilt_sd * tilt_sd
    Pc[1, 1] = tilt_sd * tilt_sd
    Pc[2, 2] = yaw_sd * yaw_sd
    for i in range(3):
        Pc[3 + i, 3 + i] = vel_sd * vel_sd
        Pc[9 + i, 9 + i] = PRM[P_INIT_BG] ** 2
        Pc[12 + i, 12 + i] = PRM[P_INIT_BA] ** 2
    Pc[6, 6] = pos_sd * pos_sd
    Pc[7, 7] = pos_sd * pos_sd
    Pc[8, 8] = hgt_sd * hgt_sd


@njit(cache=True)
def ekf_predict(x, Pc, PRM, R, M) -> None:  # noqa: ANN001
    """Propagate nominal state and covariance with the accumulated delta angle / velocity."""
    dt = x[X_DT]
    if dt <= 0.0:
        return
    quat_to_dcm(x[X_Q:X_Q + 4], R)
    dax = x[X_DANG] - x[X_BG] * dt
    day = x[X_DANG + 1] - x[X_BG + 1] * dt
    daz = x[X_DANG + 2] - x[X_BG + 2] * dt
    dvx = x[X_DVEL] - x[X_BA] * dt
    dvy = x[X_DVEL + 1] - x[X_BA + 1] * dt
    dvz = x[X_DVEL + 2] - x[X_BA + 2] * dt
    # velocity and position (trapezoid)
    fn = R[0, 0] * dvx + R[0, 1] * dvy + R[0, 2] * dvz
    fe = R[1, 0] * dvx + R[1, 1] * dvy + R[1, 2] * dvz
    fd = R[2, 0] * dvx + R[2, 1] * dvy + R[2, 2] * dvz
    v0n, v0e, v0d = x[X_V], x[X_V + 1], x[X_V + 2]
    x[X_V] = v0n + fn
    x[X_V + 1] = v0e + fe
    x[X_V + 2] = v0d + fd + PRM[P_G] * dt
    x[X_P] += 0.5 * (v0n + x[X_V]) * dt
    x[X_P + 1] += 0.5 * (v0e + x[X_V + 1]) * dt
    x[X_P + 2] += 0.5 * (v0d + x[X_V + 2]) * dt
    # attitude q <- q * exp(dtheta)
    ang = math.sqrt(dax * dax + day * day + daz * daz)
    if ang > 1e-12:
        s = math.sin(0.5 * ang) / ang
        c = math.cos(0.5 * ang)
    else:
        s = 0.5
        c = 1.0
    nw, nx, ny, nz = qmul(x[X_Q], x[X_Q + 1], x[X_Q + 2], x[X_Q + 3], c, dax * s, day * s, daz * s)
    store_unit_quat(x, X_Q, nw, nx, ny, nz)
    # covariance: F = I + G, G blocks A1 = -R dt (theta<-bg), A2 = -[f]x (v<-theta), A3 = -R dt (v<-ba),
    # dt I (p<-v); P' = P + GP + (GP)^T + GP G^T + Q. M = G P (rows 0..8).
    for j in range(15):
        for i in range(3):
            M[i, j] = -dt * (R[i, 0] * Pc[9, j] + R[i, 1] * Pc[10, j] + R[i, 2] * Pc[11, j])
        # -[f]x @ P[0:3]
        p0, p1, p2 = Pc[0, j], Pc[1, j], Pc[2, j]
        M[3, j] = -(-fd * p1 + fe * p2) - dt * (R[0, 0] * Pc[12, j] + R[0, 1] * Pc[13, j] + R[0, 2] * Pc[14, j])
        M[4, j] = -(fd * p0 - fn * p2) - dt * (R[1, 0] * Pc[12, j] + R[1, 1] * Pc[13, j] + R[1, 2] * Pc[14, j])
        M[5, j] = -(-fe * p0 + fn * p1) - dt * (R[2, 0] * Pc[12, j] + R[2, 1] * Pc[13, j] + R[2, 2] * Pc[14, j])
        M[6, j] = dt * Pc[3, j]
        M[7, j] = dt * Pc[4, j]
        M[8, j] = dt * Pc[5, j]
    # W = M G^T (rows 0..8, cols 0..8) stored in M[9:15] region? use R-free loop into Pc directly.
    for i in range(9):
        for j in range(i, 15):
            v = Pc[i, j] + M[i, j] + (M[j, i] if j < 9 else 0.0)
            if j < 9:
                # (M G^T)[i, j] = sum_k M[i, k] G[j, k]
                if j < 3:
                    g = -dt * (M[i, 9] * R[j, 0] + M[i, 10] * R[j, 1] + M[i, 11] * R[j, 2])
                elif j < 6:
                    jj = j - 3
                    if jj == 0:
                        g = -(-fd * M[i, 1] + fe * M[i, 2])
                    elif jj == 1:
                        g = -(fd * M[i, 0] - fn * M[i, 2])
                    else:
                        g = -(-fe * M[i, 0] + fn * M[i, 1])
                    g -= dt * (M[i, 12] * R[jj, 0] + M[i, 13] * R[jj, 1] + M[i, 14] * R[jj, 2])
                else:
                    g = dt * M[i, j - 3]
                v += g
            Pc[i, j] = v
            Pc[j, i] = v
    # the bias block (rows 9..14, cols 9..14) gets no G terms
    qa = (PRM[P_GYR_N] * dt) ** 2
    # while the vertical accel is known bad, its noise is raised (EKF2's BADACC_BIAS_PNOISE) so that the
    # height and velocity aiding are trusted over the accel instead of being explained by a false tilt
    qv = ((PRM[P_BADACC_N] if int(x[X_FLAGS]) & F_BAD_ACC_VERT else PRM[P_ACC_N]) * dt) ** 2
    qbg = (PRM[P_GYRB_N] * dt) ** 2
    qba = (PRM[P_ACCB_N] * dt) ** 2
    for i in range(3):
        Pc[i, i] += qa
        Pc[3 + i, 3 + i] += qv
        Pc[9 + i, 9 + i] += qbg
        Pc[12 + i, 12 + i] += qba
    # keep the variances within sane bounds (numerical guard)
    for i in range(15):
        if Pc[i, i] < 1e-12:
            Pc[i, i] = 1e-12
    bgl = PRM[P_BG_LIM] ** 2
    bal = PRM[P_BA_LIM] ** 2
    for i in range(9, 12):
        if Pc[i, i] > bgl:
            Pc[i, i] = bgl
    for i in range(12, 15):
        if Pc[i, i] > bal:
            Pc[i, i] = bal
    x[X_DANG] = 0.0
    x[X_DANG + 1] = 0.0
    x[X_DANG + 2] = 0.0
    x[X_DVEL] = 0.0
    x[X_DVEL + 1] = 0.0
    x[X_DVEL + 2] = 0.0
    x[X_DT] = 0.0


@njit(cache=True)
def ekf_fuse(x, Pc, j: int, innov: float, r: float) -> None:  # noqa: ANN001
    """Scalar fusion of an observation of error state ``j``: innovation ``innov``, variance ``r``.

    The accumulated error state ``x[X_DX:]`` already holds earlier fusions of this batch, so the
    innovation is corrected by it.
    """
    y = innov - x[X_DX + j]
    s = Pc[j, j] + r
    if not s > 0.0:
        return
    inv = 1.0 / s
    for a in range(15):
        x[X_DX + a] += Pc[a, j] * inv * y
    for a in range(15):
        ka = Pc[a, j] * inv
        if ka == 0.0:
            continue
        for b in range(15):
            Pc[a, b] -= ka * Pc[j, b]
    for a in range(15):
        if Pc[a, a] < 1e-12:
            Pc[a, a] = 1e-12


@njit(cache=True)
def ekf_inject(x, PRM) -> None:  # noqa: ANN001
    """Add the error state to the nominal state and zero it (q <- exp(dtheta) * q, world frame)."""
    ax, ay, az = x[X_DX], x[X_DX + 1], x[X_DX + 2]
    ang = math.sqrt(ax * ax + ay * ay + az * az)
    if ang > 0.0:
        s = math.sin(0.5 * ang) / ang
        nw, nx, ny, nz = qmul(math.cos(0.5 * ang), ax * s, ay * s, az * s, x[X_Q], x[X_Q + 1], x[X_Q + 2], x[X_Q + 3])
        store_unit_quat(x, X_Q, nw, nx, ny, nz)
    for i in range(3):
        x[X_V + i] += x[X_DX + 3 + i]
        x[X_P + i] += x[X_DX + 6 + i]
        x[X_BG + i] = clip(x[X_BG + i] + x[X_DX + 9 + i], -PRM[P_BG_LIM], PRM[P_BG_LIM])
        x[X_BA + i] = clip(x[X_BA + i] + x[X_DX + 12 + i], -PRM[P_BA_LIM], PRM[P_BA_LIM])
    for i in range(15):
        x[X_DX + i] = 0.0


@njit(cache=True)
def ekf_ratio_lp(x, PRM, idx: int, lp: int, ratio: float, dt: float) -> None:  # noqa: ANN001
    x[idx] = ratio
    a = dt / (PRM[P_RATIO_TAU] + dt)
    r = ratio if ratio < 10.0 else 10.0
    x[lp] += a * (r - x[lp])


@njit(cache=True)
def gnss_local_ned(PRM, lat_deg: float, lon_deg: float, alt_m: float, out) -> None:  # noqa: ANN001
    """Small-distance geodetic -> NED about home: meridian / prime-vertical radii at the home latitude."""
    dlat = math.radians(lat_deg) - PRM[P_LAT0]
    dlon = math.radians(lon_deg) - PRM[P_LON0]
    if dlon > _PI:
        dlon -= _TWO_PI
    elif dlon < -_PI:
        dlon += _TWO_PI
    out[0] = dlat * (PRM[P_RM] + PRM[P_H0])
    out[1] = dlon * (PRM[P_RN] + PRM[P_H0]) * math.cos(PRM[P_LAT0])
    out[2] = PRM[P_H0] - alt_m


@njit(cache=True)
def ekf_fuse_gnss(x, Pc, PRM, g, ned, t: float, EV, EQ, inst: int) -> None:  # noqa: ANN001
    """Fuse one GNSS epoch ``g`` (a GB row): horizontal position and 3D velocity, gated per group."""
    gnss_local_ned(PRM, g[G_LAT], g[G_LON], g[G_ALT], ned)
    delay = PRM[P_GPS_DELAY]
    # the solution is ``delay`` old: bring it to now with the estimated velocity
    pn = ned[0] + x[X_V] * delay
    pe = ned[1] + x[X_V + 1] * delay
    if x[X_GPS_ORIGIN] < 0.5:
        x[X_P] = pn
        x[X_P + 1] = pe
        x[X_V] = g[G_VN]
        x[X_V + 1] = g[G_VE]
        x[X_V + 2] = g[G_VD]
        for i in range(3, 9):
            if i == 8:
                continue
            for j in range(15):
                Pc[i, j] = 0.0
                Pc[j, i] = 0.0
        for i in range(3):
            Pc[3 + i, 3 + i] = max(PRM[P_GPS_VN], g[G_SACC]) ** 2
        Pc[6, 6] = max(PRM[P_GPS_PN], g[G_EPH]) ** 2
        Pc[7, 7] = Pc[6, 6]
        x[X_GPS_ORIGIN] = 1.0
        x[X_T_POS_OK] = t
        x[X_T_VEL_OK] = t
        x[X_T_GPS] = t
        emit(EV, EQ, t, EV_GPS_AID, 0, inst, g[G_EPH])
        return
    x[X_T_GPS] = t
    rv = max(PRM[P_GPS_VN], g[G_SACC]) ** 2
    rp = max(PRM[P_GPS_PN], g[G_EPH]) ** 2
    gv = PRM[P_GATE_VEL] ** 2
    gp = PRM[P_GATE_POS] ** 2
    tr_v = 0.0  # horizontal velocity (one group) and vertical velocity are gated apart, so a vertical
    tr_vd = 0.0  # inconsistency (an accel z fault) does not take the tilt-observing horizontal aiding away
    for i in range(3):
        inn = (x[X_V + i] + x[X_DX + 3 + i]) - g[G_VN + i]
        x[X_IN_VEL + i] = inn
        r = inn * inn / (gv * (Pc[3 + i, 3 + i] + rv))
        if i == 2:
            tr_vd = r
            x[X_ZV] = inn / math.sqrt(Pc[5, 5] + rv)
        elif r > tr_v:
            tr_v = r
    tr_p = 0.0
    for i in range(2):
        inn = (x[X_P + i] + x[X_DX + 6 + i]) - (pn if i == 0 else pe)
        x[X_IN_POS + i] = inn
        r = inn * inn / (gp * (Pc[6 + i, 6 + i] + rp))
        if r > tr_p:
            tr_p = r
    dtf = PRM[P_DT] * 50.0  # ~5 Hz epochs
    ekf_ratio_lp(x, PRM, X_TR_VEL, X_TR_VEL_LP, max(tr_v, tr_vd), dtf)
    ekf_ratio_lp(x, PRM, X_TR_POS, X_TR_POS_LP, tr_p, dtf)
    flags = int(x[X_FLAGS])
    if tr_v <= 1.0:
        for i in range(2):
            ekf_fuse(x, Pc, 3 + i, g[G_VN + i] - x[X_V + i], rv)
        x[X_T_VEL_OK] = t
    # with the vertical accel known bad the aiding is the witness: fuse it ungated
    if tr_vd <= 1.0 or flags & F_BAD_ACC_VERT:
        ekf_fuse(x, Pc, 5, g[G_VD] - x[X_V + 2], rv)
    if tr_v <= 1.0 and tr_vd <= 1.0:
        flags &= ~F_REJ_VEL
    else:
        flags |= F_REJ_VEL
    if tr_p <= 1.0:
        ekf_fuse(x, Pc, 6, pn - x[X_P], rp)
        ekf_fuse(x, Pc, 7, pe - x[X_P + 1], rp)
        x[X_T_POS_OK] = t
        x[X_LAST_PN] = pn
        x[X_LAST_PE] = pe
        x[X_T_REJ0] = -1.0
        flags &= ~F_REJ_POS
    else:
        flags |= F_REJ_POS
        if x[X_T_REJ0] < 0.0:
            x[X_T_REJ0] = t
        elif (t - x[X_T_REJ0]) * 1e-9 > PRM[P_RESET_TOUT]:
            # rejected for too long while the receiver reports a good fix: reset to it (EKF2 does so)
            ekf_inject(x, PRM)
            x[X_P] = pn
            x[X_P + 1] = pe
            x[X_V] = g[G_VN]
            x[X_V + 1] = g[G_VE]
            x[X_V + 2] = g[G_VD]
            for i in range(3, 8):
                for j in range(15):
                    Pc[i, j] = 0.0
                    Pc[j, i] = 0.0
            for i in range(3):
                Pc[3 + i, 3 + i] = rv
            Pc[6, 6] = rp
            Pc[7, 7] = rp
            x[X_T_REJ0] = -1.0
            x[X_NRESET] += 1.0
            x[X_T_POS_OK] = t
            emit(EV, EQ, t, EV_EKF_RESET, 0, inst, tr_p)
    x[X_FLAGS] = flags
    ekf_inject(x, PRM)


@njit(cache=True)
def ekf_fuse_baro(x, Pc, PRM, p_pa: float, t: float, gnss_h: float) -> None:  # noqa: ANN001
    h = baro_height_m(p_pa)
    if x[X_BARO_OK] < 0.5:
        x[X_BARO_OFF] = h + x[X_P + 2]  # baro height of home: now the estimate's height
        x[X_BARO_OK] = 1.0
    if not math.isnan(gnss_h) and PRM[P_BARO_OFF_TAU] > 0.0:
        a = PRM[P_DT] * 2.5 / PRM[P_BARO_OFF_TAU]  # ~100 Hz baro against a 250 Hz filter period
        x[X_BARO_OFF] += a * ((h - gnss_h) - x[X_BARO_OFF])
    z = -(h - x[X_BARO_OFF])
    r = PRM[P_BARO_N] ** 2
    inn = (x[X_P + 2] + x[X_DX + 8]) - z
    x[X_IN_HGT] = inn
    ratio = inn * inn / (PRM[P_GATE_HGT] ** 2 * (Pc[8, 8] + r))
    ekf_ratio_lp(x, PRM, X_TR_HGT, X_TR_HGT_LP, ratio, PRM[P_DT] * 2.5)
    x[X_T_BARO] = t
    flags = int(x[X_FLAGS])
    if ratio <= 1.0 or flags & F_BAD_ACC_VERT:
        ekf_fuse(x, Pc, 8, z - x[X_P + 2], r)
        x[X_T_HGT_OK] = t
        flags &= ~F_REJ_HGT
    else:
        flags |= F_REJ_HGT
    # vertical accel fault signature (EKF2's bad_acc_vertical): the normalised height and vertical
    # velocity innovations of one sign, their product above 3 (EKF2's vertical innovation test limit)
    prod = inn / math.sqrt(Pc[8, 8] + r) * x[X_ZV]
    if prod > 3.0:
        flags |= F_BAD_ACC_VERT
        x[X_T_BADACC] = t
    elif (t - x[X_T_BADACC]) * 1e-9 > _BADACC_PROBATION_S:
        flags &= ~F_BAD_ACC_VERT
    x[X_FLAGS] = flags
    ekf_inject(x, PRM)


@njit(cache=True)
def ekf_fuse_mag(x, Pc, PRM, mx: float, my: float, mz: float, t: float, R) -> None:  # noqa: ANN001
    """Heading fusion: the measured field rotated to NED by the estimate; yaw error = declination - its
    bearing (world-frame error state, so H picks dtheta_z)."""
    x[X_T_MAG] = t
    flags = int(x[X_FLAGS])
    strength = math.sqrt(mx * mx + my * my + mz * mz)
    if abs(strength - PRM[P_MAG_STR]) > PRM[P_MAG_STR_TOL] * PRM[P_MAG_STR]:
        x[X_FLAGS] = flags | F_MAG_FIELD
        return
    flags &= ~F_MAG_FIELD
    quat_to_dcm(x[X_Q:X_Q + 4], R)
    mn = R[0, 0] * mx + R[0, 1] * my + R[0, 2] * mz
    me = R[1, 0] * mx + R[1, 1] * my + R[1, 2] * mz
    if mn * mn + me * me < 1e-6:
        x[X_FLAGS] = flags
        return
    z = wrap_pi(PRM[P_DECL] - math.atan2(me, mn))
    r = PRM[P_HDG_N] ** 2
    inn = x[X_DX + 2] - z
    x[X_IN_HDG] = inn
    ratio = inn * inn / (PRM[P_GATE_HDG] ** 2 * (Pc[2, 2] + r))
    x[X_TR_HDG] = ratio
    if ratio <= 1.0:
        ekf_fuse(x, Pc, 2, z, r)
        flags &= ~F_REJ_HDG
        ekf_inject(x, PRM)
    else:
        flags |= F_REJ_HDG
    x[X_FLAGS] = flags


@njit(cache=True)
def ekf_align(x, Pc, PRM, mag, has_mag: int, t: float) -> bool:  # noqa: ANN001
    """On-ground alignment: tilt from the mean accel, yaw from the magnetometer; True when done.

    ``has_mag``: 1 a field sample is there, 0 wait for one, -1 no magnetometer configured (yaw 0 with a
    1 rad standard deviation)."""
    n = x[X_ALN_N]
    if n < 1.0 or has_mag == 0:
        return False
    if (t - x[X_T_START]) * 1e-9 < PRM[P_ALIGN_T]:
        return False
    ax, ay, az = x[X_ALN_A] / n, x[X_ALN_A + 1] / n, x[X_ALN_A + 2] / n
    roll = math.atan2(-ay, -az)
    pitch = math.atan2(ax, math.sqrt(ay * ay + az * az))
    quat_from_euler(roll, pitch, 0.0, x[X_Q:X_Q + 4])
    R = np.empty((3, 3))
    quat_to_dcm(x[X_Q:X_Q + 4], R)
    yaw = 0.0
    if has_mag > 0:
        mn = R[0, 0] * mag[0] + R[0, 1] * mag[1] + R[0, 2] * mag[2]
        me = R[1, 0] * mag[0] + R[1, 1] * mag[1] + R[1, 2] * mag[2]
        yaw = wrap_pi(PRM[P_DECL] - math.atan2(me, mn))
    quat_from_euler(roll, pitch, yaw, x[X_Q:X_Q + 4])
    for i in range(3):
        x[X_V + i] = 0.0
        x[X_P + i] = 0.0
        x[X_BG + i] = 0.0
        x[X_BA + i] = 0.0
        x[X_DX + i] = 0.0
    ekf_reset_cov(x, Pc, PRM, PRM[P_INIT_TILT], PRM[P_INIT_YAW] if has_mag > 0 else 1.0, PRM[P_INIT_VEL],
                  PRM[P_INIT_POS], PRM[P_INIT_HGT])
    x[X_ALIGNED] = 1.0
    x[X_T_MAG] = t
    x[X_T_BARO] = t
    x[X_T_GPS] = t
    x[X_T_POS_OK] = t
    x[X_T_VEL_OK] = t
    x[X_T_HGT_OK] = t
    return True


@njit(cache=True)
def imu_ingest(x, IB, q, PRM, t: float) -> int:  # noqa: ANN001
    """Accumulate the IMU samples of ``IB`` (one instance's ring) stamped before ``t``; returns the count used.

    NaN rows are absent samples. Delta velocity is rotated into the body frame at the start of the
    accumulation interval (first-order coning/sculling correction omitted).
    """
    cap = IB.shape[0]
    used = 0
    sg0 = 0.0
    sg1 = 0.0
    sg2 = 0.0
    sa0 = 0.0
    sa1 = 0.0
    sa2 = 0.0
    sdt = 0.0
    while q[1] < q[0]:
        row = IB[q[1] % cap]
        ts = row[0]
        if ts >= t:  # the rule of step(): only samples stamped before the period
            break
        q[1] += 1
        g0, g1, g2, a0, a1, a2 = row[1], row[2], row[3], row[4], row[5], row[6]
        if (math.isnan(g0) or math.isnan(g1) or math.isnan(g2) or math.isnan(a0) or math.isnan(a1)
                or math.isnan(a2)):
            continue
        if x[X_T_START] < 0.0:
            x[X_T_START] = ts
        # a real sensor's noise never repeats a 3-axis sample exactly: repetition = stuck data
        if not (g0 == x[X_LASTG] and g1 == x[X_LASTG + 1] and g2 == x[X_LASTG + 2]) or x[X_STUCK_T0] < 0.0:
            x[X_STUCK_T0] = ts
        if not (a0 == x[X_LASTA] and a1 == x[X_LASTA + 1] and a2 == x[X_LASTA + 2]) or x[X_STUCK_A0] < 0.0:
            x[X_STUCK_A0] = ts
        x[X_LASTG] = g0
        x[X_LASTG + 1] = g1
        x[X_LASTG + 2] = g2
        x[X_LASTA] = a0
        x[X_LASTA + 1] = a1
        x[X_LASTA + 2] = a2
        if (ts - min(x[X_STUCK_T0], x[X_STUCK_A0])) * 1e-9 <= PRM[P_STUCK_T]:
            x[X_T_IMU_OK] = ts
        if x[X_ALIGNED] < 0.5:
            x[X_ALN_N] += 1.0
            x[X_ALN_A] += a0
            x[X_ALN_A + 1] += a1
            x[X_ALN_A + 2] += a2
        tl = x[X_TLAST]
        x[X_TLAST] = ts
        if tl < 0.0:
            continue
        dt = (ts - tl) * 1e-9
        if dt <= 0.0 or dt > 0.1:
            continue
        ddx, ddy, ddz = a0 * dt, a1 * dt, a2 * dt
        dax, day, daz = x[X_DANG], x[X_DANG + 1], x[X_DANG + 2]
        # dv in the start frame: dv + dang x dv
        x[X_DVEL] += ddx + (day * ddz - daz * ddy)
        x[X_DVEL + 1] += ddy + (daz * ddx - dax * ddz)
        x[X_DVEL + 2] += ddz + (dax * ddy - day * ddx)
        x[X_DANG] += g0 * dt
        x[X_DANG + 1] += g1 * dt
        x[X_DANG + 2] += g2 * dt
        x[X_DT] += dt
        sg0 += g0 * dt
        sg1 += g1 * dt
        sg2 += g2 * dt
        sa0 += a0 * dt
        sa1 += a1 * dt
        sa2 += a2 * dt
        sdt += dt
        used += 1
    if sdt > 0.0:
        x[X_GMEAN] = sg0 / sdt
        x[X_GMEAN + 1] = sg1 / sdt
        x[X_GMEAN + 2] = sg2 / sdt
        x[X_AMEAN] = sa0 / sdt
        x[X_AMEAN + 1] = sa1 / sdt
        x[X_AMEAN + 2] = sa2 / sdt
    return used


@njit(cache=True)
def gnss_usable(g, PRM) -> bool:  # noqa: ANN001
    if g[G_FIX] < 3.0:
        return False
    for c in range(G_LAT, G_VD + 1):
        if math.isnan(g[c]):
            return False
    return g[G_EPH] <= PRM[P_GPS_MAXEPH] and g[G_NSAT] >= PRM[P_GPS_MINSAT]


@njit(cache=True)
def ekf_status(x, PRM, t: float, armed: bool, landed: bool) -> None:  # noqa: ANN001
    """Timeout flags, sensors in use and solution status of one instance at ``t``."""
    flags = int(x[X_FLAGS])
    started = x[X_T_START] >= 0.0
    tout = PRM[P_IMU_TOUT]
    if started and (t - x[X_T_IMU_OK]) * 1e-9 > tout:
        flags |= F_IMU_TIMEOUT
    else:
        flags &= ~F_IMU_TIMEOUT
    if started and (x[X_TLAST] - min(x[X_STUCK_T0], x[X_STUCK_A0])) * 1e-9 > PRM[P_STUCK_T]:
        flags |= F_IMU_STUCK
    else:
        flags &= ~F_IMU_STUCK
    aligned = x[X_ALIGNED] > 0.5
    if aligned:
        flags &= ~F_NOT_ALIGNED
    else:
        flags |= F_NOT_ALIGNED
    gps_ok = aligned and x[X_GPS_ORIGIN] > 0.5 and (t - x[X_T_POS_OK]) * 1e-9 <= PRM[P_GPS_TOUT]
    if aligned and x[X_GPS_ORIGIN] > 0.5 and not gps_ok:
        flags |= F_GPS_TIMEOUT
    else:
        flags &= ~F_GPS_TIMEOUT
    baro_ok = aligned and (t - x[X_T_HGT_OK]) * 1e-9 <= PRM[P_BARO_TOUT]
    if aligned and (t - x[X_T_BARO]) * 1e-9 > PRM[P_BARO_TOUT]:
        flags |= F_BARO_TIMEOUT
    else:
        flags &= ~F_BARO_TIMEOUT
    mag_ok = aligned and (t - x[X_T_MAG]) * 1e-9 <= PRM[P_MAG_TOUT] and (flags & (F_MAG_FIELD | F_REJ_HDG)) == 0
    if aligned and (t - x[X_T_MAG]) * 1e-9 > PRM[P_MAG_TOUT]:
        flags |= F_MAG_TIMEOUT
    else:
        flags &= ~F_MAG_TIMEOUT
    x[X_FLAGS] = flags
    cm = 0
    if aligned:
        cm |= CM_TILT | CM_YAW
    if gps_ok:
        cm |= CM_GPS
    if baro_ok:
        cm |= CM_BARO
    if mag_ok:
        cm |= CM_MAG
    if armed and not landed:
        cm |= CM_IN_AIR
    if aligned and x[X_GPS_ORIGIN] < 0.5:
        cm |= CM_FAKE_POS
    x[X_CTRL] = cm
    sol = 0
    hard = (flags & (F_IMU_TIMEOUT | F_IMU_STUCK | F_NUMERICAL)) != 0
    if aligned and not hard:
        sol |= SOL_ATT
        if gps_ok:
            sol |= SOL_VEL_H | SOL_POS_H_REL | SOL_POS_H_ABS
        if gps_ok or baro_ok:
            sol |= SOL_VEL_V
        if baro_ok:
            sol |= SOL_POS_V_ABS
    if flags & F_REJ_POS:
        sol |= SOL_GPS_GLITCH
    x[X_SOL] = sol
    comb = x[X_TR_VEL_LP]
    if x[X_TR_POS_LP] > comb:
        comb = x[X_TR_POS_LP]
    if x[X_TR_HGT_LP] > comb:
        comb = x[X_TR_HGT_LP]
    if flags & F_IMU_INCONS:
        comb += 1.0
    if hard or not aligned:
        comb = 1e9
    x[X_COMB] = comb


@njit(cache=True)
def ekf_check_numerics(x, Pc) -> bool:  # noqa: ANN001
    for i in range(X_BA + 3):
        if not math.isfinite(x[i]):
            return False
    for i in range(15):
        if not math.isfinite(Pc[i, i]) or Pc[i, i] <= 0.0:
            return False
    return True


@njit(cache=True)
def ekf_airborne_start(x, Pc, PRM, t: float, pos, vel, q, baro_h: float) -> None:  # noqa: ANN001
    """Start an instance in the air from a given state (the campaign's start condition)."""
    for i in range(4):
        x[X_Q + i] = q[i]
    for i in range(3):
        x[X_V + i] = vel[i]
        x[X_P + i] = pos[i]
        x[X_BG + i] = 0.0
        x[X_BA + i] = 0.0
        x[X_DX + i] = 0.0
        x[X_DANG + i] = 0.0
        x[X_DVEL + i] = 0.0
    x[X_DT] = 0.0
    ekf_reset_cov(x, Pc, PRM, PRM[P_INIT_TILT], PRM[P_INIT_YAW], PRM[P_INIT_VEL], PRM[P_INIT_POS],
                  PRM[P_INIT_HGT])
    x[X_ALIGNED] = 1.0
    x[X_GPS_ORIGIN] = 1.0
    if not math.isnan(baro_h):
        x[X_BARO_OFF] = baro_h + pos[2]
        x[X_BARO_OK] = 1.0
    x[X_T_START] = t
    x[X_T_IMU_OK] = t
    for k in (X_T_GPS, X_T_BARO, X_T_MAG, X_T_POS_OK, X_T_VEL_OK, X_T_HGT_OK):
        x[k] = t


# ---------------------------------------------------------------- mixer
@njit(cache=True)
def mix(PRM, ROT, MIX, thrust: float, tx: float, ty: float, tz: float, U, armed: bool) -> None:  # noqa: ANN001
    """Thrust/torque demand -> normalised motor commands (airmode-lite saturation, inverse thrust curve).

    omega^2 = MIX @ [T, Mx, My, Mz]; roll/pitch keep priority: their spread is scaled into the range
    first, the collective is shifted to fit (down only without airmode), yaw gets what is left.
    """
    n = ROT.shape[0]
    if not armed:
        for i in range(n + 1):
            U[i] = 0.0
        return
    lo = 0.0  # the tightest range every motor can reach [omega^2]
    hi = 1e300
    for i in range(n):
        lo = max(lo, max(ROT[i, R_WB], 0.0) ** 2)
        hi = min(hi, (ROT[i, R_WB] + ROT[i, R_CR]) ** 2)
    span = hi - lo
    # roll / pitch part and its spread
    rp_min = 1e300
    rp_max = -1e300
    for i in range(n):
        b = MIX[i, 1] * tx + MIX[i, 2] * ty
        rp_min = min(rp_min, b)
        rp_max = max(rp_max, b)
    k_rp = 1.0
    if rp_max - rp_min > span:
        k_rp = span / (rp_max - rp_min)
    vmin = 1e300
    vmax = -1e300
    for i in range(n):
        v = MIX[i, 0] * thrust + k_rp * (MIX[i, 1] * tx + MIX[i, 2] * ty)
        U[i] = v
        vmin = min(vmin, v)
        vmax = max(vmax, v)
    shift = 0.0
    if vmax > hi:
        shift = hi - vmax
    elif vmin < lo and PRM[P_AIRMODE] > 0.5:
        shift = lo - vmin
    for i in range(n):
        U[i] += shift
    # yaw within the headroom left
    k_y = 1.0
    for i in range(n):
        b = MIX[i, 3] * tz
        if b > 0.0 and U[i] + b > hi:
            k_y = min(k_y, max(0.0, (hi - U[i]) / b))
        elif b < 0.0 and U[i] + b < lo:
            k_y = min(k_y, max(0.0, (lo - U[i]) / b))
    for i in range(n):
        w2 = U[i] + k_y * MIX[i, 3] * tz
        w2 = clip(w2, lo, hi)
        w = math.sqrt(w2)
        U[i] = clip((w - ROT[i, R_WB]) / ROT[i, R_CR], 0.0, 1.0)
    U[n] = 1.0


@njit(cache=True)
def dcm_to_quat(R) -> tuple[float, float, float, float]:  # noqa: ANN001
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    if R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        return (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    if R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        return (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
    return (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s


@njit(cache=True)
def attitude_control(PRM, q, qd, out) -> None:  # noqa: ANN001
    """PX4's quaternion attitude law: reduced (tilt) attitude first, yaw mixed in with the yaw weight.

    ``q`` the estimate, ``qd`` the setpoint (w x y z, body -> NED); ``out (3,)`` body rate setpoint.
    """
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    dw, dx, dy, dz = qd[0], qd[1], qd[2], qd[3]
    # body z axes in NED
    ezx = 2.0 * (qx * qz + qw * qy)
    ezy = 2.0 * (qy * qz - qw * qx)
    ezz = 1.0 - 2.0 * (qx * qx + qy * qy)
    edx = 2.0 * (dx * dz + dw * dy)
    edy = 2.0 * (dy * dz - dw * dx)
    edz = 1.0 - 2.0 * (dx * dx + dy * dy)
    # shortest arc from ez to ezd (world frame), applied to q
    cw = 1.0 + ezx * edx + ezy * edy + ezz * edz
    cx = ezy * edz - ezz * edy
    cy = ezz * edx - ezx * edz
    cz = ezx * edy - ezy * edx
    if cw < 1e-6:  # 180 deg apart: take the full setpoint
        rw, rx, ry, rz = dw, dx, dy, dz
    else:
        cn = math.sqrt(cw * cw + cx * cx + cy * cy + cz * cz)
        rw, rx, ry, rz = qmul(cw / cn, cx / cn, cy / cn, cz / cn, qw, qx, qy, qz)
    # yaw part left: q_mix = red^-1 * qd, scaled by the yaw weight
    mw, mx, my, mz = qmul(rw, -rx, -ry, -rz, dw, dx, dy, dz)
    if mw < 0.0:
        mw, mz = -mw, -mz
    mw = clip(mw, -1.0, 1.0)
    mz = clip(mz, -1.0, 1.0)
    yw = PRM[P_YAW_W]
    aw = math.cos(yw * math.acos(mw))
    az = math.sin(yw * math.asin(mz))
    fw, fx, fy, fz = qmul(rw, rx, ry, rz, aw, 0.0, 0.0, az)
    ew, ex, ey, ez = qmul(qw, -qx, -qy, -qz, fw, fx, fy, fz)
    sgn = 1.0 if ew >= 0.0 else -1.0
    out[0] = 2.0 * sgn * ex * PRM[P_ATT_P]
    out[1] = 2.0 * sgn * ey * PRM[P_ATT_P1]
    # yaw gain applies to the full yaw error (PX4 divides the weight out again)
    out[2] = 2.0 * sgn * ez * PRM[P_ATT_P2] / max(yw, 1e-3)


_BARO_ALPHA = 0.05  # alpha-beta tracker of the baro height, per sample (~100 Hz), critically damped
_BARO_BETA = 0.0013  # alpha^2 / (2 - alpha)
_BARO_DESC_GAIN = 1.5  # descent-rate loop on the tracker [1/s] (its lag allows no more)
_IV_LIM_XY = 3.0  # velocity integrator authority [m/s^2]
_IV_LIM_Z = 5.0


@njit(cache=True)
def controller(PRM, ROT, MIX, CS, xs, t: float, dtc: float, xy_mode: int, z_mode: int, U, R) -> None:  # noqa: ANN001
    """Position P -> velocity PID -> thrust vector + yaw -> attitude -> rate PID -> mixer.

    ``xy_mode`` 0 position, 1 level attitude; ``z_mode`` 0 position, 1 velocity (``C_VZ_SP``),
    2 fixed collective thrust (``P_FS_DESC_THR`` x weight).
    """
    m = PRM[P_MASS]
    g = PRM[P_G]
    quat_to_dcm(xs[X_Q:X_Q + 4], R)
    pn, pe, pd = xs[X_P], xs[X_P + 1], xs[X_P + 2]
    vn, ve, vd = xs[X_V], xs[X_V + 1], xs[X_V + 2]
    # measured acceleration (velocity derivative, low-passed) for the D term
    a_lp = dtc / (PRM[P_D_TAU] + dtc)
    vel = (vn, ve, vd)
    for i in range(3):
        raw = (vel[i] - CS[C_VPREV + i]) / dtc
        CS[C_DV + i] += a_lp * (raw - CS[C_DV + i])
        CS[C_VPREV + i] = vel[i]
    acc = np.zeros(3)
    integ = CS[C_ARMED] > 0.5
    if xy_mode == 0:
        vsn = PRM[P_POS_P] * (CS[C_PSP] - pn) + CS[C_VFF]
        vse = PRM[P_POS_P1] * (CS[C_PSP1] - pe) + CS[C_VFF1]
        lim = min(CS[C_VLIM], PRM[P_VXY_MAX])
        nv = math.sqrt(vsn * vsn + vse * vse)
        if nv > lim:
            vsn *= lim / nv
            vse *= lim / nv
        en = vsn - vn
        ee = vse - ve
        acc[0] = PRM[P_VEL_P] * en + PRM[P_VEL_I] * CS[C_IV] - PRM[P_VEL_D] * CS[C_DV] + CS[C_AFF]
        acc[1] = PRM[P_VEL_P1] * ee + PRM[P_VEL_I1] * CS[C_IV1] - PRM[P_VEL_D1] * CS[C_DV1] + CS[C_AFF1]
        if integ:
            CS[C_IV] += en * dtc
            CS[C_IV1] += ee * dtc
    if z_mode == 0:
        vsd = PRM[P_POS_P2] * (CS[C_PSP2] - pd) + CS[C_VFF2]
    else:
        vsd = CS[C_VZ_SP]
    vsd = clip(vsd, -PRM[P_VUP_MAX], PRM[P_VDN_MAX])
    ed = vsd - vd
    acc[2] = PRM[P_VEL_P2] * ed + PRM[P_VEL_I2] * CS[C_IV2] - PRM[P_VEL_D2] * CS[C_DV2] + CS[C_AFF2]
    if integ and z_mode != 2:
        CS[C_IV2] += ed * dtc
    # integrator authority limits
    for i in range(2):
        ki = PRM[P_VEL_I + i]
        if ki > 0.0:
            CS[C_IV + i] = clip(CS[C_IV + i], -_IV_LIM_XY / ki, _IV_LIM_XY / ki)
    if PRM[P_VEL_I2] > 0.0:
        CS[C_IV2] = clip(CS[C_IV2], -_IV_LIM_Z / PRM[P_VEL_I2], _IV_LIM_Z / PRM[P_VEL_I2])
    # specific force demand (NED), tilt- and acceleration-limited horizontally
    fzd = acc[2] - g
    if fzd > -0.1 * g:
        fzd = -0.1 * g
    fxy_max = min(PRM[P_AXY_MAX], -fzd * math.tan(PRM[P_TILT_MAX]))
    an = math.sqrt(acc[0] * acc[0] + acc[1] * acc[1])
    if an > fxy_max:
        acc[0] *= fxy_max / an
        acc[1] *= fxy_max / an
    fx = m * acc[0]
    fy = m * acc[1]
    fz = m * fzd
    if z_mode == 2:
        # level, thrust from the baro's climb rate when it is fresh (a P loop on the descent rate), else
        # a fixed fraction of the weight
        fx = 0.0
        fy = 0.0
        if CS[C_BARO_T] > 0.0 and (t - CS[C_BARO_T]) * 1e-9 < 0.5:
            az = _BARO_DESC_GAIN * (PRM[P_FS_DESC_RATE] - CS[C_BARO_VZ])
            fz = -m * clip(g - az, 0.5 * g, 1.3 * g)
        else:
            fz = -PRM[P_FS_DESC_THR] * m * g
    fnorm = math.sqrt(fx * fx + fy * fy + fz * fz)
    zbx, zby, zbz = -fx / fnorm, -fy / fnorm, -fz / fnorm
    # collective thrust along the current body z axis
    t_max = 0.0
    for i in range(ROT.shape[0]):
        t_max += ROT[i, R_KT] * (ROT[i, R_WB] + ROT[i, R_CR]) ** 2
    thrust = -(fx * R[0, 2] + fy * R[1, 2] + fz * R[2, 2])
    if z_mode == 2:
        thrust = fnorm
    thrust = clip(thrust, PRM[P_THR_MIN] * t_max, PRM[P_THR_MAX] * t_max)
    CS[C_THR] = thrust
    # attitude setpoint from the thrust direction and the yaw setpoint
    yaw = CS[C_YAW_SP]
    xcx, xcy = math.cos(yaw), math.sin(yaw)
    ybx = zby * 0.0 - zbz * xcy
    yby = zbz * xcx - zbx * 0.0
    ybz = zbx * xcy - zby * xcx
    yn = math.sqrt(ybx * ybx + yby * yby + ybz * ybz)
    if yn < 1e-6:
        ybx, yby, ybz, yn = -xcy, xcx, 0.0, 1.0
    ybx /= yn
    yby /= yn
    ybz /= yn
    xbx = yby * zbz - ybz * zby
    xby = ybz * zbx - ybx * zbz
    xbz = ybx * zby - yby * zbx
    Rs = np.empty((3, 3))
    Rs[0, 0], Rs[1, 0], Rs[2, 0] = xbx, xby, xbz
    Rs[0, 1], Rs[1, 1], Rs[2, 1] = ybx, yby, ybz
    Rs[0, 2], Rs[1, 2], Rs[2, 2] = zbx, zby, zbz
    qd0, qd1, qd2, qd3 = dcm_to_quat(Rs)
    CS[C_QSP], CS[C_QSP1], CS[C_QSP2], CS[C_QSP3] = qd0, qd1, qd2, qd3
    rsp = np.empty(3)
    attitude_control(PRM, xs[X_Q:X_Q + 4], CS[C_QSP:C_QSP + 4], rsp)
    rsp[0] = clip(rsp[0], -PRM[P_RATE_MAX_RP], PRM[P_RATE_MAX_RP])
    rsp[1] = clip(rsp[1], -PRM[P_RATE_MAX_RP], PRM[P_RATE_MAX_RP])
    rsp[2] = clip(rsp[2], -PRM[P_RATE_MAX_Y], PRM[P_RATE_MAX_Y])
    rate_control(PRM, ROT, MIX, CS, xs, dtc, rsp, thrust, U)


@njit(cache=True)
def rate_control(PRM, ROT, MIX, CS, xs, dtc: float, rsp, thrust: float, U) -> None:  # noqa: ANN001
    """Body-rate PID (D on the measurement) -> torque demand (J alpha + w x J w) -> mixer."""
    w = np.empty(3)
    for i in range(3):
        w[i] = xs[X_GMEAN + i] - xs[X_BG + i]
        CS[C_RSP + i] = rsp[i]
    a_lp = dtc / (PRM[P_D_TAU] + dtc)
    integ = CS[C_ARMED] > 0.5 and thrust > 0.3 * PRM[P_MASS] * PRM[P_G]
    alpha = np.empty(3)
    for i in range(3):
        raw = (w[i] - CS[C_RPREV + i]) / dtc
        CS[C_DR + i] += a_lp * (raw - CS[C_DR + i])
        CS[C_RPREV + i] = w[i]
        e = rsp[i] - w[i]
        alpha[i] = PRM[P_RATE_P + i] * e + PRM[P_RATE_I + i] * CS[C_IR + i] - PRM[P_RATE_D + i] * CS[C_DR + i]
        if integ:
            CS[C_IR + i] += e * dtc
            ki = PRM[P_RATE_I + i]
            if ki > 0.0:
                CS[C_IR + i] = clip(CS[C_IR + i], -PRM[P_RATE_IMAX] / ki, PRM[P_RATE_IMAX] / ki)
    jx, jy, jz = PRM[P_JX], PRM[P_JY], PRM[P_JZ]
    tx = jx * alpha[0] + (w[1] * jz * w[2] - w[2] * jy * w[1])
    ty = jy * alpha[1] + (w[2] * jx * w[0] - w[0] * jz * w[2])
    tz = jz * alpha[2] + (w[0] * jy * w[1] - w[1] * jx * w[0])
    mix(PRM, ROT, MIX, thrust, tx, ty, tz, U, CS[C_ARMED] > 0.5)


# ---------------------------------------------------------------- mission executor
@njit(cache=True)
def _enter_item(CS, MIS, xs, t: float, idx: int, EV, EQ) -> None:  # noqa: ANN001
    CS[C_MIS_IDX] = idx
    CS[C_MIS_T0] = t
    CS[C_MIS_P0] = xs[X_P]
    CS[C_MIS_P01] = xs[X_P + 1]
    CS[C_MIS_P02] = xs[X_P + 2]
    CS[C_TKO_Z] = xs[X_P + 2]
    if idx < MIS.shape[0]:
        emit(EV, EQ, t, EV_MISSION_ITEM, int(MIS[idx, M_KIND]), idx, 0.0)


@njit(cache=True)
def mission_update(PRM, MIS, CS, xs, t: float, dtc: float, EV, EQ) -> tuple[int, int]:  # noqa: ANN001
    """Setpoints of the current mission item; advances items. Returns (xy_mode, z_mode)."""
    n = MIS.shape[0]
    idx = int(CS[C_MIS_IDX])
    if CS[C_MIS_T0] < 0.0:
        _enter_item(CS, MIS, xs, t, idx, EV, EQ)
    for k in range(3):
        CS[C_VFF + k] = 0.0
        CS[C_AFF + k] = 0.0
    CS[C_VLIM] = PRM[P_VXY_MAX]
    if idx >= n:  # mission done: hold the last setpoint
        return 0, 0
    it = MIS[idx]
    kind = int(it[M_KIND])
    if not math.isnan(it[M_YAW]):
        CS[C_YAW_SP] = it[M_YAW]
    tx = it[M_X] if not math.isnan(it[M_X]) else CS[C_MIS_P0]
    ty = it[M_Y] if not math.isnan(it[M_Y]) else CS[C_MIS_P01]
    tz = it[M_Z] if not math.isnan(it[M_Z]) else CS[C_MIS_P02]
    el = (t - CS[C_MIS_T0]) * 1e-9
    done = False
    z_mode = 0
    if kind == ITEM_HOLD:
        CS[C_PSP], CS[C_PSP1], CS[C_PSP2] = tx, ty, tz
        done = it[M_DURATION] >= 0.0 and el >= it[M_DURATION]
    elif kind == ITEM_GOTO:
        CS[C_PSP], CS[C_PSP1], CS[C_PSP2] = tx, ty, tz
        CS[C_VLIM] = it[M_SPEED]
        dn, de, dd = xs[X_P] - tx, xs[X_P + 1] - ty, xs[X_P + 2] - tz
        done = math.sqrt(dn * dn + de * de + dd * dd) <= it[M_ACCEPT]
    elif kind == ITEM_ORBIT:
        r = it[M_RADIUS]
        v = it[M_SPEED]
        lam = it[M_DIR]
        dn, de = xs[X_P] - tx, xs[X_P + 1] - ty
        ang = math.atan2(de, dn) if dn * dn + de * de > 1e-6 else 0.0
        c, s = math.cos(ang), math.sin(ang)
        CS[C_PSP], CS[C_PSP1], CS[C_PSP2] = tx + r * c, ty + r * s, tz
        CS[C_VFF], CS[C_VFF1] = -lam * v * s, lam * v * c
        CS[C_AFF], CS[C_AFF1] = -v * v / r * c, -v * v / r * s
        CS[C_VLIM] = PRM[P_VXY_MAX]
        if math.isnan(it[M_YAW]):
            CS[C_YAW_SP] = math.atan2(CS[C_VFF1], CS[C_VFF])
        done = it[M_DURATION] >= 0.0 and el >= it[M_DURATION]
    elif kind == ITEM_TAKEOFF:
        rate = it[M_RATE]
        CS[C_TKO_Z] = max(tz, CS[C_TKO_Z] - rate * dtc)
        CS[C_PSP], CS[C_PSP1], CS[C_PSP2] = tx, ty, CS[C_TKO_Z]
        if CS[C_TKO_Z] > tz:
            CS[C_VFF2] = -rate
        done = abs(xs[X_P + 2] - tz) <= it[M_ACCEPT]
    elif kind == ITEM_LAND:
        CS[C_PSP], CS[C_PSP1] = tx, ty
        CS[C_VZ_SP] = it[M_RATE]
        z_mode = 1
    if done:
        _enter_item(CS, MIS, xs, t, idx + 1, EV, EQ)
    return 0, z_mode


@njit(cache=True)
def _set_mode(CS, xs, t: float, mode: int, EV, EQ, reason: int) -> None:  # noqa: ANN001
    if int(CS[C_MODE]) == mode:
        return
    CS[C_MODE] = mode
    CS[C_MIS_P0] = xs[X_P]
    CS[C_MIS_P01] = xs[X_P + 1]
    CS[C_MIS_P02] = xs[X_P + 2]
    CS[C_PSP], CS[C_PSP1], CS[C_PSP2] = xs[X_P], xs[X_P + 1], xs[X_P + 2]
    CS[C_T_LAND0] = -1.0
    emit(EV, EQ, t, EV_MODE, mode, int(CS[C_SEL]), float(reason))


@njit(cache=True)
def _disarm(CS, t: float, mode: int, EV, EQ, reason: int, U) -> None:  # noqa: ANN001
    if CS[C_ARMED] > 0.5:
        emit(EV, EQ, t, EV_DISARMED, reason, int(CS[C_SEL]), 0.0)
    CS[C_ARMED] = 0.0
    CS[C_MODE] = mode
    for i in range(U.shape[0]):
        U[i] = 0.0


@njit(cache=True)
def reset_controller(CS) -> None:  # noqa: ANN001
    for k in (C_IV, C_IV1, C_IV2, C_IR, C_IR1, C_IR2, C_DV, C_DV1, C_DV2, C_DR, C_DR1, C_DR2):
        CS[k] = 0.0


# ---------------------------------------------------------------- the per-period step
@njit(cache=True)
def step(t_ns: int, PRM, ROT, MIX, MIS, X, PC, IB, MB, BB, GB, QI, AUX, CS, EV, EQ, U, R, M, W) -> None:  # noqa: ANN001
    """One control period at ``t_ns``: the inputs stamped before ``t_ns`` (``t < t_ns``: later ones wait in
    their rings for a later period; the one place of this rule) -> estimate, selection, failsafes,
    mission, control; writes ``U`` (motor commands and armed flag)."""
    t = float(t_ns)
    n_imu = X.shape[0]
    dtc = PRM[P_DT]
    if CS[C_T_LAST] >= 0.0:
        dtc = clip((t - CS[C_T_LAST]) * 1e-9, 1e-4, 0.1)
    CS[C_T_LAST] = t
    mode = int(CS[C_MODE])
    armed = CS[C_ARMED] > 0.5
    landed = mode == MODE_WAIT or mode == MODE_LANDED or mode == MODE_CUT
    # ---- IMU: accumulate and predict
    for i in range(n_imu):
        x = X[i]
        imu_ingest(x, IB[i], QI[S_IMU, i], PRM, t)
        if x[X_ALIGNED] > 0.5:
            ekf_predict(x, PC[i], PRM, R, M)
        else:
            for k in range(7):
                x[X_DANG + k] = 0.0
    # ---- IMU-to-IMU consistency (median of three, or the pair) among the IMUs that deliver: a timed-out
    # IMU's last means are no reference (PX4's voter drops a stale sensor), and it is not judged itself
    if n_imu >= 2:
        a = dtc / (0.5 + dtc)
        n_live = 0
        for j in range(n_imu):
            if (int(X[j, X_FLAGS]) & F_IMU_TIMEOUT) == 0:
                W[16 + n_live] = j
                n_live += 1
        for i in range(n_imu):
            if n_live < 2 or (int(X[i, X_FLAGS]) & F_IMU_TIMEOUT) != 0:
                X[i, X_T_CONS0] = -1.0
                X[i, X_FLAGS] = int(X[i, X_FLAGS]) & ~F_IMU_INCONS
                continue
            eg = 0.0
            ea = 0.0
            for ax in range(3):
                if n_live == 2:
                    o = int(W[16]) if int(W[17]) == i else int(W[17])
                    rg = X[o, X_GMEAN + ax]
                    ra = X[o, X_AMEAN + ax]
                else:
                    for j in range(n_imu):
                        W[j] = X[j, X_GMEAN + ax]
                        W[8 + j] = X[j, X_AMEAN + ax]
                    W[0:n_imu].sort()
                    W[8:8 + n_imu].sort()
                    rg = W[n_imu // 2]
                    ra = W[8 + n_imu // 2]
                eg += (X[i, X_GMEAN + ax] - rg) ** 2
                ea += (X[i, X_AMEAN + ax] - ra) ** 2
            X[i, X_CONS_G] += a * (math.sqrt(eg) - X[i, X_CONS_G])
            X[i, X_CONS_A] += a * (math.sqrt(ea) - X[i, X_CONS_A])
            bad = X[i, X_CONS_G] > PRM[P_CONS_GYR] or X[i, X_CONS_A] > PRM[P_CONS_ACC]
            fl = int(X[i, X_FLAGS])
            if bad:
                if X[i, X_T_CONS0] < 0.0:
                    X[i, X_T_CONS0] = t
                elif (t - X[i, X_T_CONS0]) * 1e-9 > PRM[P_CONS_T]:
                    fl |= F_IMU_INCONS
            else:
                X[i, X_T_CONS0] = -1.0
                fl &= ~F_IMU_INCONS
            X[i, X_FLAGS] = fl
    # ---- magnetometers
    sel_mag = int(CS[C_SEL_MAG])
    for mi in range(MB.shape[0]):
        q = QI[S_MAG, mi]
        cap = MB.shape[1]
        while q[1] < q[0] and MB[mi, q[1] % cap, 0] < t:
            row = MB[mi, q[1] % cap]
            q[1] += 1
            if math.isnan(row[1]) or math.isnan(row[2]) or math.isnan(row[3]):
                continue
            AUX[S_MAG, mi, 0] = row[0]
            AUX[S_MAG, mi, 1] = row[1]
            AUX[S_MAG, mi, 2] = row[2]
            AUX[S_MAG, mi, 3] = row[3]
            if mi == sel_mag:
                for i in range(n_imu):
                    if X[i, X_ALIGNED] > 0.5:
                        ekf_fuse_mag(X[i], PC[i], PRM, row[1], row[2], row[3], row[0], R)
    _switch_sensor(AUX, CS, S_MAG, C_SEL_MAG, MB.shape[0], PRM[P_MAG_TOUT], t, EV, EQ)
    # ---- on-ground alignment
    if MB.shape[0] == 0:
        has_mag = -1
    else:
        has_mag = 1 if AUX[S_MAG, int(CS[C_SEL_MAG]), 0] >= 0.0 else 0
    for i in range(n_imu):
        if X[i, X_ALIGNED] < 0.5 and not armed:
            if ekf_align(X[i], PC[i], PRM, AUX[S_MAG, int(CS[C_SEL_MAG]), 1:4], has_mag, t):
                emit(EV, EQ, t, EV_ALIGNED, 0 if has_mag > 0 else 1, i, 0.0)
    # ---- barometers
    sel_baro = int(CS[C_SEL_BARO])
    gh = CS[C_GNSS_H] if (t - CS[C_GNSS_H_T]) * 1e-9 < 1.0 else math.nan
    for bi in range(BB.shape[0]):
        q = QI[S_BARO, bi]
        cap = BB.shape[1]
        while q[1] < q[0] and BB[bi, q[1] % cap, 0] < t:
            row = BB[bi, q[1] % cap]
            q[1] += 1
            if math.isnan(row[1]) or not row[1] > 0.0:
                continue
            AUX[S_BARO, bi, 0] = row[0]
            if bi == sel_baro:
                # the baro's own height and descent rate (an alpha-beta tracker: the 0.01 mbar LSB is 8 cm),
                # for the fixed-attitude descent without a trusted vertical estimate
                h = baro_height_m(row[1])
                dtb = (row[0] - CS[C_BARO_T]) * 1e-9
                if CS[C_BARO_T] > 0.0 and 0.0 < dtb < 0.5:
                    hp = CS[C_BARO_H] - CS[C_BARO_VZ] * dtb
                    res = h - hp
                    CS[C_BARO_H] = hp + _BARO_ALPHA * res
                    CS[C_BARO_VZ] -= _BARO_BETA * res / dtb
                else:
                    CS[C_BARO_H] = h
                    CS[C_BARO_VZ] = 0.0
                CS[C_BARO_T] = row[0]
                for i in range(n_imu):
                    # an instance whose IMU data is stuck only propagates (gyro attitude): aiding fused
                    # through a dead accel would be explained by a false tilt
                    if X[i, X_ALIGNED] > 0.5 and not int(X[i, X_FLAGS]) & F_IMU_STUCK:
                        ekf_fuse_baro(X[i], PC[i], PRM, row[1], row[0], gh)
    _switch_sensor(AUX, CS, S_BARO, C_SEL_BARO, BB.shape[0], PRM[P_BARO_TOUT], t, EV, EQ)
    # ---- GNSS
    sel_gnss = int(CS[C_SEL_GNSS])
    for gi in range(GB.shape[0]):
        q = QI[S_GNSS, gi]
        cap = GB.shape[1]
        while q[1] < q[0] and GB[gi, q[1] % cap, 0] < t:
            row = GB[gi, q[1] % cap]
            q[1] += 1
            if not gnss_usable(row, PRM):
                continue
            AUX[S_GNSS, gi, 0] = row[0]
            if gi == sel_gnss:
                CS[C_GNSS_H] = row[G_ALT] - PRM[P_H0]
                CS[C_GNSS_H_T] = row[0]
                for i in range(n_imu):
                    if X[i, X_ALIGNED] > 0.5 and not int(X[i, X_FLAGS]) & F_IMU_STUCK:
                        ekf_fuse_gnss(X[i], PC[i], PRM, row, W[16:19], row[0], EV, EQ, i)
    _switch_sensor(AUX, CS, S_GNSS, C_SEL_GNSS, GB.shape[0], PRM[P_GPS_TOUT], t, EV, EQ)
    # ---- fake position without horizontal aiding (EKF2's no-aiding mode): before the first fix at the
    # alignment point, after a GNSS loss at the last accepted position with a large noise (as if at
    # 5 Hz), which bounds the tilt and velocity drift; then numerics, status
    for i in range(n_imu):
        x = X[i]
        if x[X_ALIGNED] > 0.5 and (x[X_GPS_ORIGIN] < 0.5 or int(x[X_FLAGS]) & F_GPS_TIMEOUT) \
                and not int(x[X_FLAGS]) & F_IMU_STUCK:
            if x[X_GPS_ORIGIN] < 0.5:
                rf = PRM[P_FAKE_POS_N] ** 2
                fn, fe = 0.0, 0.0
            else:
                rf = PRM[P_NOAID_N] ** 2 / (5.0 * PRM[P_DT])
                fn, fe = x[X_LAST_PN], x[X_LAST_PE]
            ekf_fuse(x, PC[i], 6, fn - x[X_P], rf)
            ekf_fuse(x, PC[i], 7, fe - x[X_P + 1], rf)
            ekf_inject(x, PRM)
        if x[X_ALIGNED] > 0.5 and not ekf_check_numerics(x, PC[i]):
            x[X_FLAGS] = int(x[X_FLAGS]) | F_NUMERICAL
            emit(EV, EQ, t, EV_EKF_RESET, 1, i, 0.0)
            # restart from level with the last finite position unknown: back to alignment on the ground,
            # or a large-covariance restart in the air
            quat_from_euler(0.0, 0.0, CS[C_YAW_SP], x[X_Q:X_Q + 4])
            for k in range(X_V, X_BA + 3):
                x[k] = 0.0
            for k in range(15):
                x[X_DX + k] = 0.0
            ekf_reset_cov(x, PC[i], PRM, 0.3, 1.0, 5.0, 50.0, 10.0)
        ekf_status(x, PRM, t, armed, landed)
    # ---- instance selection (EKF2 multi-instance style)
    sel = int(CS[C_SEL])
    best = sel
    for i in range(n_imu):
        if X[i, X_COMB] < X[best, X_COMB]:
            best = i
    if best != sel:
        # a failed instance, or an IMU the others outvote (the flag has its own time filter), goes at once
        hard = X[sel, X_COMB] >= 1e8 or ((int(X[sel, X_FLAGS]) & F_IMU_INCONS) != 0
                                         and (int(X[best, X_FLAGS]) & F_IMU_INCONS) == 0)
        if hard or X[sel, X_COMB] - X[best, X_COMB] > PRM[P_SEL_MARGIN]:
            if CS[C_SEL_T0] < 0.0:
                CS[C_SEL_T0] = t
            if hard or (t - CS[C_SEL_T0]) * 1e-9 >= PRM[P_SEL_T]:
                if int(X[sel, X_FLAGS]) & F_IMU_INCONS:
                    reason = 2
                else:
                    reason = 0 if X[sel, X_COMB] >= 1e8 else 1
                emit(EV, EQ, t, EV_IMU_FAILOVER, reason, best, float(sel))
                CS[C_SEL] = best
                sel = best
                CS[C_SEL_T0] = -1.0
        else:
            CS[C_SEL_T0] = -1.0
    else:
        CS[C_SEL_T0] = -1.0
    xs = X[sel]
    flags = int(xs[X_FLAGS])
    watch = (F_REJ_VEL | F_REJ_POS | F_REJ_HGT | F_REJ_HDG | F_IMU_TIMEOUT | F_IMU_STUCK | F_IMU_INCONS
             | F_GPS_TIMEOUT | F_BARO_TIMEOUT | F_MAG_TIMEOUT | F_NUMERICAL | F_MAG_FIELD | F_BAD_ACC_VERT)
    rising = flags & ~int(CS[C_LAST_FLAGS]) & watch
    if rising and xs[X_ALIGNED] > 0.5:
        for b in range(14):
            if rising & (1 << b):
                emit(EV, EQ, t, EV_EKF_FLAG, b, sel, float(flags))
    CS[C_LAST_FLAGS] = flags
    sol = int(xs[X_SOL])
    # ---- failsafes
    if armed:
        quat_to_dcm(xs[X_Q:X_Q + 4], R)
        tilt = math.acos(clip(R[2, 2], -1.0, 1.0))
        if tilt > PRM[P_FS_TILT]:
            if CS[C_FS_TILT_T0] < 0.0:
                CS[C_FS_TILT_T0] = t
            if (t - CS[C_FS_TILT_T0]) * 1e-9 >= PRM[P_FS_TILT_T]:
                emit(EV, EQ, t, EV_FS_CRASH, 0, sel, math.degrees(tilt))
                _disarm(CS, t, MODE_CUT, EV, EQ, 2, U)
                armed = False
        else:
            CS[C_FS_TILT_T0] = -1.0
        amag = math.sqrt(xs[X_AMEAN] ** 2 + xs[X_AMEAN + 1] ** 2 + xs[X_AMEAN + 2] ** 2)
        # an impact: a deceleration spike right after descending faster than a landing does
        if armed and amag > PRM[P_FS_IMPACT_MPS2] and CS[C_VPREV2] > PRM[P_FS_IMPACT_V] \
                and (flags & (F_IMU_TIMEOUT | F_IMU_STUCK)) == 0:
            CS[C_IMPACT_N] += 1.0
            if CS[C_IMPACT_N] >= 2.0:
                emit(EV, EQ, t, EV_FS_CRASH, 1, sel, amag)
                _disarm(CS, t, MODE_CUT, EV, EQ, 2, U)
                armed = False
        else:
            CS[C_IMPACT_N] = 0.0
    mode = int(CS[C_MODE])
    if armed and mode != MODE_DESCEND and PRM[P_FS_EST_ACT] > 0.0:
        hard = flags & (F_IMU_TIMEOUT | F_IMU_STUCK | F_NUMERICAL)
        ratio = max(xs[X_TR_VEL_LP], xs[X_TR_HGT_LP])
        soft = ratio > PRM[P_FS_EST_RATIO] or (flags & F_BAD_ACC_VERT) != 0
        if hard or soft:
            if CS[C_FS_EST_T0] < 0.0:
                CS[C_FS_EST_T0] = t
            if hard or (t - CS[C_FS_EST_T0]) * 1e-9 >= PRM[P_FS_EST_T]:
                if flags & F_IMU_STUCK:
                    reason = 1
                elif flags & F_IMU_TIMEOUT:
                    reason = 0
                elif flags & F_NUMERICAL:
                    reason = 2
                elif flags & F_BAD_ACC_VERT:
                    reason = 4
                else:
                    reason = 3
                if mode != MODE_LAND or hard:
                    emit(EV, EQ, t, EV_FS_ESTIMATOR, reason, sel, ratio)
                    CS[C_FS_CAUSE] = 1.0
                    if PRM[P_FS_EST_ACT] == 1.0 and (sol & SOL_POS_H_ABS) and not hard:
                        _set_mode(CS, xs, t, MODE_LAND, EV, EQ, 1)
                    else:
                        _set_mode(CS, xs, t, MODE_DESCEND, EV, EQ, 1)
        else:
            CS[C_FS_EST_T0] = -1.0
    mode = int(CS[C_MODE])
    if armed and mode == MODE_MISSION and PRM[P_FS_GPS_ACT] > 0.0:
        lost = (flags & F_GPS_TIMEOUT) != 0
        if flags & F_REJ_POS:
            if CS[C_FS_GPS_T0] < 0.0:
                CS[C_FS_GPS_T0] = t
            if (t - CS[C_FS_GPS_T0]) * 1e-9 >= PRM[P_FS_GPS_T]:
                lost = True
        else:
            CS[C_FS_GPS_T0] = -1.0
        if lost:
            emit(EV, EQ, t, EV_FS_GNSS, 0 if flags & F_GPS_TIMEOUT else 1, sel, xs[X_TR_POS_LP])
            CS[C_FS_CAUSE] = 2.0
            _set_mode(CS, xs, t, MODE_ALTHOLD if PRM[P_FS_GPS_ACT] == 1.0 else MODE_DESCEND, EV, EQ, 2)
    # ---- arming, mission, land detection
    mode = int(CS[C_MODE])
    if mode == MODE_WAIT and PRM[P_AUTO_ARM] > 0.5 and xs[X_ALIGNED] > 0.5 and xs[X_GPS_ORIGIN] > 0.5 \
            and (sol & SOL_POS_H_ABS):
        reset_controller(CS)
        CS[C_ARMED] = 1.0
        armed = True
        CS[C_YAW_SP] = math.atan2(2.0 * (xs[X_Q] * xs[X_Q + 3] + xs[X_Q + 1] * xs[X_Q + 2]),
                                  1.0 - 2.0 * (xs[X_Q + 2] ** 2 + xs[X_Q + 3] ** 2))
        CS[C_MIS_T0] = -1.0
        _set_mode(CS, xs, t, MODE_MISSION, EV, EQ, 0)
        emit(EV, EQ, t, EV_ARMED, 0, sel, 0.0)
        mode = MODE_MISSION
    if not armed:
        for i in range(U.shape[0]):
            U[i] = 0.0
        reset_controller(CS)
        return
    xy_mode = 0
    z_mode = 0
    landing = False
    if mode == MODE_MISSION:
        xy_mode, z_mode = mission_update(PRM, MIS, CS, xs, t, dtc, EV, EQ)
        idx = int(CS[C_MIS_IDX])
        landing = idx < MIS.shape[0] and int(MIS[idx, M_KIND]) == ITEM_LAND
    elif mode == MODE_LAND:
        CS[C_PSP], CS[C_PSP1] = CS[C_MIS_P0], CS[C_MIS_P01]
        for k in range(3):
            CS[C_VFF + k] = 0.0
            CS[C_AFF + k] = 0.0
        CS[C_VLIM] = PRM[P_VXY_MAX]
        CS[C_VZ_SP] = PRM[P_LAND_SPEED]
        z_mode = 1
        landing = True
    elif mode == MODE_ALTHOLD:
        xy_mode = 1
        CS[C_PSP2] = CS[C_MIS_P02]
        for k in range(3):
            CS[C_VFF + k] = 0.0
            CS[C_AFF + k] = 0.0
    elif mode == MODE_DESCEND:
        xy_mode = 1
        for k in range(3):
            CS[C_VFF + k] = 0.0
            CS[C_AFF + k] = 0.0
        vz_ok = (sol & SOL_VEL_V) != 0 and (flags & (F_BAD_ACC_VERT | F_REJ_HGT | F_REJ_VEL)) == 0 \
            and CS[C_FS_CAUSE] != 1.0
        z_mode = 1 if vz_ok else 2
        CS[C_VZ_SP] = PRM[P_FS_DESC_RATE]
        landing = True
    controller(PRM, ROT, MIX, CS, xs, t, dtc, xy_mode, z_mode, U, R)
    if landing:
        vh = math.sqrt(xs[X_V] ** 2 + xs[X_V + 1] ** 2)
        weight = PRM[P_MASS] * PRM[P_G]
        low = CS[C_THR] < 0.75 * weight or z_mode == 2
        # horizontal speed counts only while it is observed (GNSS); without it the estimate drifts
        vz = CS[C_BARO_VZ] if z_mode == 2 else xs[X_V + 2]  # the fixed-attitude descent has only the baro
        moving = abs(vz) >= 0.3 or (vh >= 0.5 and z_mode != 2 and (sol & SOL_VEL_H) != 0)
        # PX4's "maybe landed": the descent controller has wound the thrust down to near its minimum and
        # the body does not rotate, whatever the velocity estimate says
        rate2 = 0.0
        for k in range(3):
            rate2 += (xs[X_GMEAN + k] - xs[X_BG + k]) ** 2
        maybe = z_mode == 1 and CS[C_THR] < 0.3 * weight and rate2 < 0.35 ** 2
        if (low and not moving) or maybe:
            if CS[C_T_LAND0] < 0.0:
                CS[C_T_LAND0] = t
            elif (t - CS[C_T_LAND0]) * 1e-9 >= PRM[P_LAND_T]:
                emit(EV, EQ, t, EV_LANDED, 0, sel, 0.0)
                _disarm(CS, t, MODE_LANDED, EV, EQ, 0, U)
        else:
            CS[C_T_LAND0] = -1.0


@njit(cache=True)
def _switch_sensor(AUX, CS, kind: int, slot: int, n: int, tout: float, t: float, EV, EQ) -> None:  # noqa: ANN001
    """Use the lowest-numbered instance with data newer than ``tout`` (switch with an event)."""
    if n <= 1:
        return
    cur = int(CS[slot])
    if AUX[kind, cur, 0] >= 0.0 and (t - AUX[kind, cur, 0]) * 1e-9 <= tout:
        # prefer a lower-numbered fresh instance again
        for j in range(cur):
            if AUX[kind, j, 0] >= 0.0 and (t - AUX[kind, j, 0]) * 1e-9 <= 0.5 * tout:
                CS[slot] = j
                emit(EV, EQ, t, EV_SENSOR_SWITCH, kind, j, float(cur))
                return
        return
    for j in range(n):
        if j != cur and AUX[kind, j, 0] >= 0.0 and (t - AUX[kind, j, 0]) * 1e-9 <= tout:
            CS[slot] = j
            emit(EV, EQ, t, EV_SENSOR_SWITCH, kind, j, float(cur))
            return


@njit(cache=True)
def push_rows(B, q, rows) -> int:  # noqa: ANN001
    """Append ``rows (n, k)`` (column 0 = t_ns) to the ring ``B (cap, k)`` with counters ``q``
    [written, read, dropped]. Rows older than the newest one in the ring are dropped (counted); a full
    ring drops its oldest unread rows (counted). Returns the rows accepted."""
    cap = B.shape[0]
    k = B.shape[1]
    acc = 0
    for r in range(rows.shape[0]):
        t = rows[r, 0]
        if q[0] > 0 and t < B[(q[0] - 1) % cap, 0]:
            q[2] += 1
            continue
        if q[0] - q[1] >= cap:
            q[1] += 1
            q[2] += 1
        j = q[0] % cap
        for c in range(k):
            B[j, c] = rows[r, c]
        q[0] += 1
        acc += 1
    return acc


@njit(cache=True)
def push_imu_block(B, q, t, g, a) -> int:  # noqa: ANN001
    """``push_rows`` for IMU samples given as ``t (n,)``, ``g (n, 3)``, ``a (n, 3)`` (no row array built)."""
    cap = B.shape[0]
    acc = 0
    for r in range(t.shape[0]):
        tr = float(t[r])
        if q[0] > 0 and tr < B[(q[0] - 1) % cap, 0]:
            q[2] += 1
            continue
        if q[0] - q[1] >= cap:
            q[1] += 1
            q[2] += 1
        j = q[0] % cap
        B[j, 0] = tr
        for c in range(3):
            B[j, 1 + c] = g[r, c]
            B[j, 4 + c] = a[r, c]
        q[0] += 1
        acc += 1
    return acc
