"""The built-in controllers on the TRUE state (numba kernels, see ``core`` for the layout).

- ``control_multirotor``: PX4-like cascade, position P -> velocity PI with feed-forward -> thrust
  vector (tilt-limited) -> attitude (quaternion error) -> body-rate PI -> torque -> ``mix_multirotor``
  (``pinv(E)`` with roll/pitch > thrust > yaw priority, eq. 1 inverted for the commands).
- ``control_fixed_wing``: Beard & McLain ch. 6: course PI -> roll PD -> aileron, yaw damper ->
  rudder, altitude PI -> pitch PD -> elevator, airspeed PI -> throttle.
- ``control_surface``: rover and boat: heading -> yaw rate -> steering angle / rudder, speed PI.
- ``controller``: the one of the vehicle kind, called by ``integrator.run`` once per step.
The legs and references come from ``guidance``.
"""

from __future__ import annotations

import math

from numba import njit

from hil_dynamics.models import jit
from hil_dynamics.models.core import (
    A_CR,
    A_DMAX,
    A_WB,
    A_WHEELV,
    A_WMAX,
    CS_ARMED,
    CS_INT_A,
    CS_INT_B,
    CS_INT_C,
    CS_ONGROUND,
    CS_START,
    CS_T_GROUND,
    CS_T_LEG,
    CS_THETA,
    CS_VI,
    CS_WI,
    CS_YAW0,
    G_AMAX,
    G_ATT_P,
    G_FW_CHI_I,
    G_FW_CHI_P,
    G_FW_CHIINF,
    G_FW_H_I,
    G_FW_H_P,
    G_FW_KORBIT,
    G_FW_KPATH,
    G_FW_PHI_D,
    G_FW_PHI_P,
    G_FW_PHIMAX,
    G_FW_RLOITER,
    G_FW_TH_D,
    G_FW_TH_P,
    G_FW_THMAX,
    G_FW_V_I,
    G_FW_V_P,
    G_FW_VCRUISE,
    G_FW_YD,
    G_GV_CHIINF,
    G_GV_KORBIT,
    G_GV_KPATH,
    G_GV_PSI_P,
    G_GV_R_I,
    G_GV_R_P,
    G_GV_RMAX,
    G_GV_V_I,
    G_GV_V_P,
    G_GV_VCRUISE,
    G_POS_P,
    G_RATE_I,
    G_RATE_P,
    G_RMAX,
    G_VEL_I,
    G_VEL_P,
    G_VMAX_XY,
    G_VMAX_Z,
    G_YAW_P,
    KIND_FIXED_WING,
    KIND_MULTIROTOR,
    KIND_ROVER,
    L_ACCEL,
    L_DIR,
    L_RADIUS,
    L_SPEED,
    L_TYPE,
    L_VZ,
    L_YAW,
    LEG_GOTO,
    LEG_HOLD,
    LEG_LAND,
    LEG_ORBIT,
    LEG_TAKEOFF,
    P_CM0,
    P_CMA,
    P_CMDE,
    P_CNDR,
    P_CRDA,
    P_IDX_AIL,
    P_IDX_ELE,
    P_IDX_RUD,
    P_IDX_STEER,
    P_IDX_THR,
    P_J,
    P_KIND,
    P_MASS,
    P_WHEELBASE,
    clip,
    quat_euler,
    quat_yaw,
    wrap_pi,
)
from hil_dynamics.models.guidance import (
    leg_target,
    mission_update,
    path_course,
    trapezoid,
)
from hil_dynamics.models.jit import NO_NRT

jit.install()  # before the first @njit(cache=True) of this module


@njit(cache=True, **NO_NRT)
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
        spn = leg_target(LEGS, leg, cs, 0)
        spe = leg_target(LEGS, leg, cs, 1)
        spd = leg_target(LEGS, leg, cs, 2)
    elif typ == LEG_GOTO or typ == LEG_TAKEOFF:
        tn = leg_target(LEGS, leg, cs, 0)
        te = leg_target(LEGS, leg, cs, 1)
        td = leg_target(LEGS, leg, cs, 2)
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
        cn = leg_target(LEGS, leg, cs, 0)
        ce = leg_target(LEGS, leg, cs, 1)
        spd = leg_target(LEGS, leg, cs, 2)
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
        spn = leg_target(LEGS, leg, cs, 0)
        spe = leg_target(LEGS, leg, cs, 1)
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


@njit(cache=True, **NO_NRT)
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


@njit(cache=True, **NO_NRT)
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
    h_t = -leg_target(LEGS, leg, cs, 2)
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


@njit(cache=True, **NO_NRT)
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
        hn = leg_target(LEGS, leg, cs, 0)
        he = leg_target(LEGS, leg, cs, 1)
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


@njit(cache=True, **NO_NRT)
def controller(x, t, dt, cs, P, ACT, LEGS, G, MIX, u, aux, trace, wk, tan_tilt) -> None:  # noqa: ANN001, PLR0913
    """The built-in controller of the vehicle kind; ``aux``: ``deriv``'s auxiliary outputs at ``x``."""
    kind = int(P[P_KIND])
    if kind == KIND_MULTIROTOR:
        control_multirotor(x, t, dt, cs, P, ACT, LEGS, G, MIX, u, trace, wk, aux[7], tan_tilt)
    elif kind == KIND_FIXED_WING:
        control_fixed_wing(x, t, dt, cs, P, ACT, LEGS, G, u, aux, trace)
    else:
        control_surface(x, t, dt, cs, P, ACT, LEGS, G, u, aux, trace, kind)
