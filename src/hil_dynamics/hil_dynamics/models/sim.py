"""Offline simulation and the stepping simulator the ROS node wraps.

``simulate(vehicle, task, duration_s, ...)`` runs the numba core (RK4 rigid body, actuators,
contacts, built-in controller flying the task on TRUE state) for ``round(duration_s * rate_hz)``
physics steps and returns a ``TruthBatch`` with one row per step: row k is the state at
``t_ns = round(k * 1e9 / rate_hz)``. ``Simulator`` is the same machine one step at a time, with
external actuator commands able to take over (``step(actuators)``). Both draw the gust noise from
counter-based generators keyed by ``(seed, block index)``, so any stepping gives the same numbers.

The core also fills the environment fields of every row (flat earth -> LLA, ISA + offsets, ambient
temperature with its schedule: the formulas and constants of ``hil_dynamics.models.environment``,
checked equal by the tests); the WMM2025 field is added here from ``environment.MagneticField``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models import core as C
from hil_dynamics.models import environment as env
from hil_dynamics.models import integrator
from hil_dynamics.models.airframe import Airframe, load_airframe, rotors_with_effectiveness
from hil_dynamics.models.frames import euler_to_quat, quat_rotate
from hil_dynamics.models.state import TruthBatch
from hil_dynamics.models.tasks import CompiledTask, compile_task

__all__ = ["DEFAULT_EPOCH_UTC", "DEFAULT_HOME_LLA", "FlightLog", "Simulator", "WindModel", "simulate"]

DEFAULT_HOME_LLA = (47.397742, 8.545594, 488.0)  # PX4's default SITL home (Zurich)
DEFAULT_EPOCH_UTC = "2026-01-01T00:00:00Z"
RATE_RANGE_HZ = (250.0, 20000.0)
_NOISE_BLOCK = 4096
_WIND_KEYS = ("vel_ned_mps", "speed_mps", "from_deg", "gust_std_mps", "gust_tau_s")
_WIND_RENAMED = {"steady_ned_mps": "vel_ned_mps", "gust_sigma_mps": "gust_std_mps"}  # before the one schema
_AMBIENT_KEYS = ("sea_level_temp_degc", "schedule", "pressure_offset_pa")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


@dataclass(frozen=True)
class WindModel:
    """Steady wind plus a first-order Gauss-Markov gust per NED axis (Dryden's low-frequency form).

    The ``wind`` mapping is the campaign's block (hil_faults README, "Campaign files"), passed through
    as it is: ``vel_ned_mps`` [n, e, d] or ``speed_mps`` + ``from_deg`` (the direction the wind blows
    from, meteorological); ``gust_std_mps`` the gust standard deviation, one number for every axis or
    [n, e, d] (default 0); ``gust_tau_s`` the correlation time(s), a number or [n, e, d] (Dryden
    ``L / V``; default 3, 3, 1 s). The fields hold the per-axis values.
    """

    vel_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_tau_s: tuple[float, float, float] = (3.0, 3.0, 1.0)

    @classmethod
    def from_mapping(cls, wind: Mapping[str, Any] | None) -> WindModel:
        if wind is None:
            return cls()
        if not isinstance(wind, Mapping):
            raise DynamicsError(f"wind: must be a mapping with keys {list(_WIND_KEYS)}")
        for old, new in _WIND_RENAMED.items():
            if old in wind:
                raise DynamicsError(f"wind.{old}: renamed to {new} (the campaign's wind schema); allowed keys "
                                    f"{list(_WIND_KEYS)}")
        unknown = [k for k in wind if k not in _WIND_KEYS]
        if unknown:
            raise DynamicsError(f"wind: unknown keys {unknown}; allowed {list(_WIND_KEYS)}")

        def vec(key: str, default: tuple[float, float, float], scalar: bool) -> tuple[float, float, float]:
            v = wind.get(key, default)
            if scalar and _is_number(v):
                a = np.full(3, float(v))
            elif isinstance(v, (list, tuple, np.ndarray)) and len(v) == 3 and all(_is_number(e) for e in v):
                a = np.asarray(v, dtype=float)
            else:
                what = "a number or three numbers [n, e, d]" if scalar else "three numbers [n, e, d]"
                raise DynamicsError(f"wind.{key}: must be {what}, got {v!r}")
            if not np.all(np.isfinite(a)):
                raise DynamicsError(f"wind.{key}: must be finite, got {v!r}")
            return (float(a[0]), float(a[1]), float(a[2]))

        if "vel_ned_mps" in wind and ("speed_mps" in wind or "from_deg" in wind):
            raise DynamicsError("wind: give vel_ned_mps or speed_mps + from_deg, not both")
        if "speed_mps" in wind or "from_deg" in wind:
            try:
                spd = float(wind.get("speed_mps", 0.0))
                frm = math.radians(float(wind.get("from_deg", 0.0)))
            except (TypeError, ValueError):
                raise DynamicsError("wind.speed_mps / wind.from_deg: must be numbers") from None
            if not 0.0 <= spd <= 60.0:
                raise DynamicsError(f"wind.speed_mps: {spd} outside [0, 60] m/s")
            steady = (-spd * math.cos(frm), -spd * math.sin(frm), 0.0)
        else:
            steady = vec("vel_ned_mps", (0.0, 0.0, 0.0), scalar=False)
        std = vec("gust_std_mps", (0.0, 0.0, 0.0), scalar=True)
        tau = vec("gust_tau_s", (3.0, 3.0, 1.0), scalar=True)
        if min(std) < 0.0 or max(std) > 30.0:
            raise DynamicsError(f"wind.gust_std_mps: each within [0, 30] m/s, got {list(std)}")
        if min(tau) <= 0.0:
            raise DynamicsError(f"wind.gust_tau_s: each must be > 0 s, got {list(tau)}")
        return cls(steady, std, tau)


@dataclass(frozen=True, eq=False)
class FlightLog:
    """What the built-in controller did, one row per physics step (NaN rows under external command)."""

    t_ns: NDArray[np.int64]
    leg: NDArray[np.float64]
    ref_ned_m: NDArray[np.float64]  # position setpoint / nearest path point
    track_err_m: NDArray[np.float64]  # horizontal distance to the reference
    alt_err_m: NDArray[np.float64]  # altitude above the reference altitude
    speed_err_mps: NDArray[np.float64]  # multirotor: |v - v_ff|; others: speed - commanded speed
    actuators: NDArray[np.float64]  # (N, n_act) normalised commands
    actuator_states: NDArray[np.float64]  # (N, n_act) motor speed [rad/s] / deflection [rad]
    armed: NDArray[np.bool_]


def _ambient_split(ambient: Mapping[str, Any] | None) -> tuple[dict[str, Any], float]:
    if ambient is None:
        return {}, 0.0
    if not isinstance(ambient, Mapping):
        raise DynamicsError(f"ambient: must be a mapping with keys {list(_AMBIENT_KEYS)}")
    unknown = [k for k in ambient if k not in _AMBIENT_KEYS]
    if unknown:
        raise DynamicsError(f"ambient: unknown keys {unknown}; allowed {list(_AMBIENT_KEYS)}")
    temp = {k: v for k, v in ambient.items() if k != "pressure_offset_pa"}
    try:
        p_off = float(ambient.get("pressure_offset_pa", 0.0))
    except (TypeError, ValueError):
        raise DynamicsError("ambient.pressure_offset_pa: must be a number in Pa") from None
    if not -20000.0 <= p_off <= 20000.0:
        raise DynamicsError(f"ambient.pressure_offset_pa: {p_off} outside [-20000, 20000] Pa")
    return temp, p_off


class Simulator:
    """One vehicle, stepped at ``rate_hz``; the built-in controller flies ``task`` unless commanded.

    ``state_row()`` is the truth at the current time; ``step(actuators)`` advances one physics step
    (``actuators``: normalised commands in the airframe's channel order, or None for the built-in
    controller) and returns the truth at the new time; ``run(n)`` returns the rows of the next ``n``
    steps (the current state first) and leaves the simulator ``n`` steps later.
    """

    def __init__(
        self,
        vehicle: str | Mapping[str, Any] | Airframe,
        task: str | Mapping[str, Any],
        *,
        rate_hz: float = 1000.0,
        seed: int = 0,
        home_lla: ArrayLike = DEFAULT_HOME_LLA,
        wind: Mapping[str, Any] | None = None,
        ambient: Mapping[str, Any] | None = None,
        start_epoch_utc: str | None = None,
    ) -> None:
        if not isinstance(rate_hz, (int, float)) or not RATE_RANGE_HZ[0] <= rate_hz <= RATE_RANGE_HZ[1]:
            raise DynamicsError(f"rate_hz: {rate_hz!r} outside [{RATE_RANGE_HZ[0]:g}, {RATE_RANGE_HZ[1]:g}] Hz")
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
            raise DynamicsError(f"seed: {seed!r} must be a non-negative integer")
        self.airframe = vehicle if isinstance(vehicle, Airframe) else load_airframe(vehicle)
        af = self.airframe
        self.rate_hz = float(rate_hz)
        self.dt_s = 1.0 / self.rate_hz
        taus = af.ACT[:, C.A_TAU]
        if np.any(taus < 2.0 * self.dt_s):
            raise DynamicsError(f"rate_hz: {rate_hz} too low for actuator time constants {taus.min():.4f} s "
                                f"(need tau >= 2 / rate_hz)")
        self.seed = int(seed)
        lat0, lon0, h0 = env._home(home_lla)
        self.home_lla = (lat0, lon0, h0)
        self.wind_model = WindModel.from_mapping(wind)
        temp_profile, p_off = _ambient_split(ambient)
        self.ambient_temperature = env.AmbientTemperature(temp_profile)
        self.pressure_offset_pa = p_off
        self.start_epoch_utc = start_epoch_utc or DEFAULT_EPOCH_UTC
        self.magnetic_field = env.MagneticField(env.decimal_year_from_utc(self.start_epoch_utc))
        cruise = af.G[C.G_FW_VCRUISE] if af.kind == "fixed_wing" else af.G[C.G_GV_VCRUISE]
        self.task: CompiledTask = compile_task(task, af.kind, float(cruise))
        # ---- packed arrays
        P = af.P.copy()
        rm, rn = env._radii(lat0)
        P[C.P_LAT0] = math.radians(lat0)
        P[C.P_LON0] = math.radians(lon0)
        P[C.P_H0] = h0
        P[C.P_RM] = rm
        P[C.P_RN] = rn
        P[C.P_T_OFF] = self.ambient_temperature.sea_level_temp_degc - 15.0
        P[C.P_P_OFF] = p_off
        self._P = P
        self._SCHT = self.ambient_temperature._sched_t_s.copy()
        self._SCHV = self.ambient_temperature._sched_off.copy()
        wm = self.wind_model
        self._wind_steady = np.array(wm.vel_ned_mps)
        tau = np.array(wm.gust_tau_s)
        self._gust_a = np.exp(-self.dt_s / tau)
        self._gust_b = np.array(wm.gust_std_mps) * np.sqrt(1.0 - self._gust_a**2)
        self._noise_cache: dict[int, NDArray[np.float64]] = {}
        # ---- state
        self._k = 0
        self._x, self._cs, self._u = self._initial_state()
        self._gust = np.array(wm.gust_std_mps) * self._block_rng(-1).standard_normal(3)
        self._armed_ext = True

    # ------------------------------------------------------------------ initial condition
    def _initial_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        af = self.airframe
        st = self.task.start
        n_act = af.n_act
        x = np.zeros(C.X_ACT + n_act)
        cs = np.zeros(C.CS_N)
        u = np.zeros(n_act)
        cs[C.CS_ARMED] = 1.0
        cs[C.CS_T_GROUND] = -1.0
        yaw = st.yaw_rad
        pitch = 0.0
        lat0, _, h0 = self.home_lla
        g = float(env.gravity_wgs84_mps2(lat0, h0 - st.pos_ned_m[2]))
        x[0:3] = st.pos_ned_m
        if af.kind == "fixed_wing":
            alpha, de, omega, sigma_t = self._trim_fixed_wing(st.speed_mps, -st.pos_ned_m[2], g)
            pitch = alpha
            ie = int(af.P[C.P_IDX_ELE])
            it = int(af.P[C.P_IDX_THR])
            x[C.X_ACT + ie] = de
            x[C.X_ACT + it] = omega
            u[ie] = de / af.ACT[ie, C.A_DMAX]
            u[it] = sigma_t
            cs[C.CS_INT_C] = sigma_t / max(af.G[C.G_FW_V_I], 1e-6)
            cs[C.CS_INT_B] = alpha / max(af.G[C.G_FW_H_I], 1e-6)
            body_v = np.array([st.speed_mps * math.cos(alpha), 0.0, st.speed_mps * math.sin(alpha)])
        else:
            body_v = np.array([st.speed_mps, 0.0, 0.0])
        q = euler_to_quat(0.0, pitch, yaw)
        x[C.X_Q : C.X_Q + 4] = q
        x[C.X_VEL : C.X_VEL + 3] = quat_rotate(q, body_v)
        if af.kind == "multirotor":
            if st.on_ground:
                x[2] = self._rest_height(g)
                cs[C.CS_ONGROUND] = 1.0
                x[C.X_ACT : C.X_ACT + n_act] = 0.0
            else:
                w = af.hover_omega_radps(g)
                x[C.X_ACT : C.X_ACT + n_act] = w
                u[:] = np.clip((w - af.ACT[:, C.A_WB]) / af.ACT[:, C.A_CR], 0.0, 1.0)
        elif af.kind == "rover":
            x[2] = self._rest_height(g)
            cs[C.CS_ONGROUND] = 1.0
        elif af.kind == "boat":
            area = af.CP[:, C.C_AREA].sum()
            draft = af.mass_kg / (af.P[C.P_RHO_W] * area)
            x[2] = draft - float(np.mean(af.CP[:, C.C_PX + 2]))
        return x, cs, u

    def _rest_height(self, g: float) -> float:
        """CG height (NED z) at which the contact springs carry the weight with the body level."""
        cp = self.airframe.CP
        k_sum = cp[:, C.C_K].sum()
        pen = self.airframe.mass_kg * g / k_sum
        return float(pen - np.mean(cp[:, C.C_PX + 2]))

    def _trim_fixed_wing(self, speed: float, alt_m: float, g: float) -> tuple[float, float, float, float]:
        """Level-flight trim: angle of attack, elevator [rad], motor speed [rad/s], throttle."""
        af = self.airframe
        P = af.P
        if speed <= 5.0:
            raise DynamicsError(f"task.start.speed_mps: {speed} too low for a fixed wing (> 5 m/s)")
        _, _, rho = env.isa(float(env.geopotential_altitude_m(self.home_lla[2] + alt_m)))
        qs = 0.5 * rho * speed**2 * P[C.P_S]
        cl_req = af.mass_kg * g / qs
        # CL0 + CLa a + CLde de = cl_req ; Cm0 + Cma a + Cmde de = 0
        A = np.array([[P[C.P_CLA], P[C.P_CLDE]], [P[C.P_CMA], P[C.P_CMDE]]])
        b = np.array([cl_req - P[C.P_CL0], -P[C.P_CM0]])
        alpha, de = np.linalg.solve(A, b)
        ar = P[C.P_B] ** 2 / P[C.P_S]
        cl_lin = P[C.P_CL0] + P[C.P_CLA] * alpha
        cd = P[C.P_CDP] + cl_lin**2 / (math.pi * P[C.P_OSWALD] * ar) + P[C.P_CDDE] * abs(de)
        drag = qs * cd + P[C.P_DRAG] * speed**2
        it = int(P[C.P_IDX_THR])
        a = af.ACT[it]
        # k_T w^2 - k_TV w V = D (thrust along x; small alpha)
        kt, ktv = a[C.A_KT], a[C.A_KTV]
        w = (ktv * speed + math.sqrt((ktv * speed) ** 2 + 4.0 * kt * drag)) / (2.0 * kt)
        sigma = (w - a[C.A_WB]) / a[C.A_CR]
        if not 0.0 <= sigma <= 1.0:
            raise DynamicsError(f"task.start.speed_mps: {speed} m/s cannot be trimmed (throttle {sigma:.2f})")
        return float(alpha), float(de), float(w), float(sigma)

    # ------------------------------------------------------------------ noise
    def _block_rng(self, block: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence([self.seed, 0x57ED, block + 1]))

    def _noise(self, k0: int, n: int) -> NDArray[np.float64]:
        """Gust white noise for steps k0 .. k0+n-1, a pure function of (seed, step index)."""
        if not self._gust_b.any():
            return np.zeros((n, 3))
        out = np.empty((n, 3))
        b0, b1 = k0 // _NOISE_BLOCK, (k0 + n - 1) // _NOISE_BLOCK
        for b in range(b0, b1 + 1):
            blk = self._noise_cache.get(b)
            if blk is None:
                blk = self._block_rng(b).standard_normal((_NOISE_BLOCK, 3))
                self._noise_cache = {b: blk}  # keep only the block in use
            lo = max(k0, b * _NOISE_BLOCK)
            hi = min(k0 + n, (b + 1) * _NOISE_BLOCK)
            out[lo - k0 : hi - k0] = blk[lo - b * _NOISE_BLOCK : hi - b * _NOISE_BLOCK]
        return out

    # ------------------------------------------------------------------ stepping
    @property
    def step_index(self) -> int:
        return self._k

    @property
    def t_ns(self) -> int:
        """Sim time of the current state [ns]."""
        return self._t_ns(self._k)

    def _t_ns(self, k: int) -> int:
        return int(round(k * 1e9 / self.rate_hz))

    def _advance(self, n: int, external: bool, act: NDArray[np.float64] | None = None
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        af = self.airframe
        out = np.empty((n, C.O_N))  # the core writes every column of every row
        uout = np.empty((n, af.n_act))
        aout = np.empty((n, af.n_act))
        integrator.run(self._x, self._cs, self._u, self._gust, n, self._k, self.dt_s, self._P,
                       af.ACT if act is None else act, af.CP,
                       self._SCHT, self._SCHV, self.task.legs, af.G, af.MIX, self._wind_steady, self._gust_a,
                       self._gust_b, self._noise(self._k, n), external, self._armed_ext, out, uout, aout)
        self._k += n
        return out, uout, aout

    def advance(self, n_steps: int) -> None:
        """Step ``n_steps`` under the built-in controller without building truth rows (fast-forward)."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise DynamicsError(f"n_steps: {n_steps!r} must be a positive integer")
        self._advance(int(n_steps), external=False)

    def run(self, n_steps: int) -> TruthBatch:
        """Rows of the next ``n_steps`` states under the built-in controller (current state first)."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise DynamicsError(f"n_steps: {n_steps!r} must be a positive integer")
        k0 = self._k
        out = self._advance(int(n_steps), external=False)[0]  # the log columns stay unread
        return self._truth(out, self._times(k0, int(n_steps)))

    def run_detailed(self, n_steps: int) -> tuple[TruthBatch, FlightLog]:
        """``run`` plus the controller's log (references and tracking errors)."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise DynamicsError(f"n_steps: {n_steps!r} must be a positive integer")
        k0 = self._k
        out, uout, aout = self._advance(int(n_steps), external=False)
        t_ns = self._times(k0, int(n_steps))
        log = FlightLog(t_ns=t_ns, leg=out[:, C.O_LEG].copy(), ref_ned_m=out[:, C.O_SP : C.O_SP + 3].copy(),
                        track_err_m=out[:, C.O_TRACK].copy(), alt_err_m=out[:, C.O_ALTERR].copy(),
                        speed_err_mps=out[:, C.O_SPDERR].copy(), actuators=uout, actuator_states=aout,
                        armed=out[:, C.O_ARMED] > 0.5)
        return self._truth(out, t_ns), log

    def run_commanded(self, n_steps: int, actuators: ArrayLike, *, armed: bool = True,
                      effectiveness: ArrayLike | None = None) -> TruthBatch:
        """Rows of the next ``n_steps`` states with ``actuators`` held (an external DUT's command for
        one control period): the current state first, the simulator ``n_steps`` later, one compiled
        call (the same numbers as ``n_steps`` calls of ``step`` with the same command).
        ``effectiveness`` (``(n_act,)`` in [0, 1], None = all 1): each rotor's thrust and drag torque
        times its factor over these steps (a motor/propeller loss of effectiveness,
        ``airframe.rotors_with_effectiveness``)."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise DynamicsError(f"n_steps: {n_steps!r} must be a positive integer")
        u = np.asarray(actuators, dtype=float).reshape(-1)
        if u.shape != (self.airframe.n_act,) or not np.all(np.isfinite(u)):
            raise DynamicsError(
                f"actuators: expected {self.airframe.n_act} finite values in the order "
                f"{list(self.airframe.actuator_names)}, got {u.shape[0]}"
            )
        k0 = self._k
        self._u[:] = u
        self._armed_ext = bool(armed)
        act = None if effectiveness is None else rotors_with_effectiveness(self.airframe.ACT, effectiveness)
        out = self._advance(int(n_steps), external=True, act=act)[0]
        return self._truth(out, self._times(k0, int(n_steps)))

    def step(self, actuators: ArrayLike | None = None, *, armed: bool = True) -> TruthBatch:
        """Advance one step with ``actuators`` (None: built-in controller); return the new state's row."""
        if actuators is None:
            self._advance(1, external=False)
        else:
            u = np.asarray(actuators, dtype=float).reshape(-1)
            if u.shape != (self.airframe.n_act,) or not np.all(np.isfinite(u)):
                raise DynamicsError(
                    f"actuators: expected {self.airframe.n_act} finite values in the order "
                    f"{list(self.airframe.actuator_names)}, got {u.shape[0]}"
                )
            self._u[:] = u
            self._armed_ext = bool(armed)
            self._advance(1, external=True)
        return self.state_row()

    def state_row(self) -> TruthBatch:
        """The truth at the current time (one row)."""
        row = np.zeros((1, C.O_N))
        wind = self._wind_steady + self._gust
        integrator.observe(self._x, self._u, self._cs[C.CS_ARMED] > 0.5, wind, self._k * self.dt_s, self._P,
                           self.airframe.ACT, self.airframe.CP, self._SCHT, self._SCHV, row)
        return self._truth(row, self._times(self._k, 1))

    def set_state(
        self,
        *,
        pos_ned_m: ArrayLike | None = None,
        vel_ned_mps: ArrayLike | None = None,
        quat_wxyz: ArrayLike | None = None,
        omega_frd_radps: ArrayLike | None = None,
        actuator_states: ArrayLike | None = None,
    ) -> None:
        """Overwrite parts of the current state (tests, resets); the time and the controller state stay."""
        parts = (("pos_ned_m", pos_ned_m, C.X_POS, 3), ("vel_ned_mps", vel_ned_mps, C.X_VEL, 3),
                 ("quat_wxyz", quat_wxyz, C.X_Q, 4), ("omega_frd_radps", omega_frd_radps, C.X_W, 3),
                 ("actuator_states", actuator_states, C.X_ACT, self.airframe.n_act))
        new = self._x.copy()
        for name, value, i0, n in parts:
            if value is None:
                continue
            v = np.asarray(value, dtype=float).reshape(-1)
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise DynamicsError(f"set_state.{name}: expected {n} finite numbers")
            if name == "quat_wxyz":
                nv = float(np.linalg.norm(v))
                if nv == 0.0:
                    raise DynamicsError("set_state.quat_wxyz: zero quaternion")
                v = v / nv
            new[i0 : i0 + n] = v
        self._x[:] = new

    @property
    def actuator_states(self) -> NDArray[np.float64]:
        """Current motor speeds [rad/s] / deflections [rad], channel order."""
        return self._x[C.X_ACT :].copy()

    @property
    def controls(self) -> NDArray[np.float64]:
        """The normalised actuator commands in force (last controller output or external command)."""
        return self._u.copy()

    # ------------------------------------------------------------------ output
    def _times(self, k0: int, n: int) -> NDArray[np.int64]:
        k = np.arange(k0, k0 + n, dtype=np.float64)
        return np.round(k * (1e9 / self.rate_hz)).astype(np.int64)

    def _truth(self, out: NDArray[np.float64], t_ns: NDArray[np.int64]) -> TruthBatch:
        """TruthBatch from core output rows; only the magnetic field is added here (WMM on the grid)."""
        out.setflags(write=False)  # every view below inherits it
        lla = out[:, C.O_LLA : C.O_LLA + 3]
        grav = np.zeros((out.shape[0], 3))
        grav[:, 2] = out[:, C.O_G]
        mag = self.magnetic_field.field_ned_t(lla[:, 0], lla[:, 1], lla[:, 2]).reshape(-1, 3)
        return TruthBatch._trusted(
            t_ns=t_ns,
            pos_ned_m=out[:, C.O_POS : C.O_POS + 3],
            lat_deg=out[:, C.O_LLA],
            lon_deg=out[:, C.O_LLA + 1],
            alt_m=out[:, C.O_LLA + 2],
            vel_ned_mps=out[:, C.O_VEL : C.O_VEL + 3],
            vel_frd_mps=out[:, C.O_VFRD : C.O_VFRD + 3],
            quat_wxyz=out[:, C.O_Q : C.O_Q + 4],
            euler_rpy_rad=out[:, C.O_EULER : C.O_EULER + 3],
            omega_frd_radps=out[:, C.O_W : C.O_W + 3],
            alpha_frd_radps2=out[:, C.O_ALPHA : C.O_ALPHA + 3],
            accel_ned_mps2=out[:, C.O_ACC : C.O_ACC + 3],
            specific_force_frd_mps2=out[:, C.O_SF : C.O_SF + 3],
            gravity_ned_mps2=grav,
            wind_ned_mps=out[:, C.O_WIND : C.O_WIND + 3],
            airspeed_frd_mps=out[:, C.O_VA : C.O_VA + 3],
            ambient_temp_degc=out[:, C.O_TEMP],
            ambient_pressure_pa=out[:, C.O_PRES],
            air_density_kgpm3=out[:, C.O_RHO],
            mag_field_ned_t=mag,
            on_ground=out[:, C.O_GROUND] > 0.5,
        )


def simulate(
    vehicle: str | Mapping[str, Any],
    task: str | Mapping[str, Any],
    duration_s: float,
    *,
    rate_hz: float = 1000.0,
    seed: int,
    home_lla: ArrayLike = DEFAULT_HOME_LLA,
    wind: Mapping[str, Any] | None = None,
    ambient: Mapping[str, Any] | None = None,
    start_epoch_utc: str | None = None,
) -> TruthBatch:
    """Fly ``task`` with ``vehicle`` for ``duration_s``; one truth row per physics step (t = 0 first)."""
    if not isinstance(duration_s, (int, float)) or not 0.0 < duration_s <= 86400.0:
        raise DynamicsError(f"duration_s: {duration_s!r} outside (0, 86400] s")
    sim = Simulator(vehicle, task, rate_hz=rate_hz, seed=seed, home_lla=home_lla, wind=wind, ambient=ambient,
                    start_epoch_utc=start_epoch_utc)
    n = max(1, int(round(duration_s * sim.rate_hz)))
    return sim.run(n)
