"""Guidance and mission logic of the built-in controller (numba kernels, see ``core`` for the layout).

- ``mission_update``: which leg of the compiled flight task (``LEGS``, from ``tasks``) is flown; a leg
  starts where the vehicle is when it begins (``leg_begin``: start point, heading, orbit phase in
  ``CS``) and ends on its own condition (``leg_done``: duration, profile finished and inside the
  acceptance radius, or past the end of the line).
- ``trapezoid``: the rest-to-rest trapezoidal profile the multirotor legs follow.
- ``path_course``: vector-field line and orbit following (Beard & McLain ch. 10) for the fixed wing,
  the rover and the boat.
"""

from __future__ import annotations

import math

from numba import njit

from hil_dynamics.models import jit
from hil_dynamics.models.core import (
    CS_INIT,
    CS_LEG,
    CS_START,
    CS_T_LEG,
    CS_THETA,
    CS_THETA_DOT,
    CS_YAW0,
    KIND_FIXED_WING,
    KIND_MULTIROTOR,
    L_ACCEL,
    L_DIR,
    L_DURATION,
    L_RADIUS,
    L_SPEED,
    L_TYPE,
    L_X,
    LEG_GOTO,
    LEG_HOLD,
    LEG_LAND,
    LEG_ORBIT,
    LEG_TAKEOFF,
    clip,
    quat_yaw,
)
from hil_dynamics.models.jit import NO_NRT

jit.install()  # before the first @njit(cache=True) of this module

_PI = math.pi


@njit(cache=True, **NO_NRT)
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


@njit(cache=True, **NO_NRT)
def leg_target(LEGS, leg, cs, k: int) -> float:  # noqa: ANN001
    v = LEGS[leg, L_X + k]
    return cs[CS_START + k] if math.isnan(v) else v


@njit(cache=True, **NO_NRT)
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
        cn = leg_target(LEGS, leg, cs, 0)
        ce = leg_target(LEGS, leg, cs, 1)
        cs[CS_THETA] = math.atan2(x[1] - ce, x[0] - cn)
        cs[CS_THETA_DOT] = 0.0


@njit(cache=True, **NO_NRT)
def leg_done(x, t, cs, LEGS, leg, kind) -> bool:  # noqa: ANN001
    typ = int(LEGS[leg, L_TYPE])
    el = t - cs[CS_T_LEG]
    dur = LEGS[leg, L_DURATION]
    if typ == LEG_HOLD or typ == LEG_ORBIT:
        return dur >= 0.0 and el >= dur
    if typ == LEG_LAND:
        return False
    tn = leg_target(LEGS, leg, cs, 0)
    te = leg_target(LEGS, leg, cs, 1)
    td = leg_target(LEGS, leg, cs, 2)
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


@njit(cache=True, **NO_NRT)
def mission_update(x, t, cs, LEGS, kind) -> int:  # noqa: ANN001
    n = LEGS.shape[0]
    if cs[CS_INIT] < 0.5:
        leg_begin(x, t, cs, LEGS, 0, kind)
    leg = int(cs[CS_LEG])
    while leg < n - 1 and leg_done(x, t, cs, LEGS, leg, kind):
        leg += 1
        leg_begin(x, t, cs, LEGS, leg, kind)
    return leg


@njit(cache=True, **NO_NRT)
def path_course(x, t, cs, LEGS, leg, kind, k_path, chi_inf, k_orbit, r_loiter, speed):  # noqa: ANN001, ANN201
    """Vector-field guidance (Beard & McLain ch. 10): course command, track error, feed-forward turn rate."""
    typ = int(LEGS[leg, L_TYPE])
    if typ == LEG_GOTO:
        tn = leg_target(LEGS, leg, cs, 0)
        te = leg_target(LEGS, leg, cs, 1)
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
    cn = leg_target(LEGS, leg, cs, 0)
    ce = leg_target(LEGS, leg, cs, 1)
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
