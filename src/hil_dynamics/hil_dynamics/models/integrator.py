"""The integrator (numba kernels, see ``core`` for the layout): fixed-step RK4 with the built-in
controller or external commands, and the output rows.

``run`` advances ``n`` steps: per step one derivative at the state serves the output row, the
controller's view of the truth and the first RK4 stage (the forces depend on the state only: every
actuator is lagged); the command, the wind and the air density are held over the step; the
quaternion is normalised after it; the gust process advances. ``observe`` writes the row of the
current state without stepping; ``write_row`` fills a row (state, accelerations, environment).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hil_dynamics.models import jit
from hil_dynamics.models.control import controller
from hil_dynamics.models.core import (
    CS_ARMED,
    CS_ONGROUND,
    G_MAX_TILT,
    O_ACC,
    O_ALPHA,
    O_ALTERR,
    O_ARMED,
    O_EULER,
    O_G,
    O_GROUND,
    O_LEG,
    O_LLA,
    O_PRES,
    O_RHO,
    O_SF,
    O_SP,
    O_SPDERR,
    O_TEMP,
    O_TRACK,
    O_VA,
    O_VFRD,
    O_WIND,
    P_H0,
    P_LAT0,
    P_LON0,
    P_RM,
    P_RN,
    X_ACT,
    X_VEL,
    X_W,
    actuator_rates,
    atmosphere,
    deriv,
    quat_euler,
    schedule_offset,
)
from hil_dynamics.models.jit import NO_NRT

jit.install()  # before the first @njit(cache=True) of this module


@njit(cache=True, **NO_NRT)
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


@njit(cache=True)
def run(x, cs, u, gust, n, k0, dt, P, ACT, CP, SCHT, SCHV, LEGS, G, MIX,  # noqa: ANN001, PLR0913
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
        pres, temp, rho = atmosphere(P[P_H0] - x[2], schedule_offset(t, SCHT, SCHV), P)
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
def observe(x, u, armed, wind, t, P, ACT, CP, SCHT, SCHV, out) -> None:  # noqa: ANN001
    """One output row of the current state (no stepping), as ``run`` writes it."""
    nx = x.shape[0]
    k1 = np.zeros(nx)
    aux = np.zeros(16)
    pres, temp, rho = atmosphere(P[P_H0] - x[2], schedule_offset(t, SCHT, SCHV), P)
    deriv(x, u, armed, wind, rho, P, ACT, CP, k1, aux)
    write_row(x, k1, aux, wind, pres, temp, rho, (P[P_RN] + P[P_H0]) * math.cos(P[P_LAT0]), P, out, 0)
    out[0, O_ARMED] = 1.0 if armed else 0.0
