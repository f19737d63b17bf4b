"""Airframe files (config/vehicles/*.yaml) -> a validated ``Airframe`` with packed arrays for the kernels.

One loader for the four vehicle kinds of the FPGA paper (multirotor, fixed wing, ground vehicle,
surface vessel). The file lists the actuators in ActuatorCommand channel order; each is a motor
(eq. 1: ``omega = (C_R sigma + omega_b) / (T_m s + 1)``, thrust ``k_T omega^2``, reaction torque
``k_Q omega^2``) or a servo (first-order lag to ``sigma * max_deflection``). From the motor geometry
the control-effectiveness matrix E of eq. 2 is built (rows: thrust, roll, pitch, yaw moment per
unit ``omega^2``); the multirotor mixer is its pseudo-inverse. The numeric content is packed into
float64 arrays (``P``, ``ACT``, ``CP``, ``G``) indexed by the constants in ``hil_dynamics.models.core``
so the numba kernels take plain arrays.

The file is read with the project's one YAML reader (``hil_common.config``: YAML 1.2 scalars, size
budgets); a bad value raises ``DynamicsError`` naming ``file:line``, the field
(``actuators[2].t_m_s``) and the allowed values or range. A null value means the default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_common.config import Ctx, Doc, Fields, allowed
from hil_dynamics.errors import DynamicsError
from hil_dynamics.models import core as L

__all__ = [
    "KINDS",
    "Airframe",
    "list_vehicles",
    "load_airframe",
    "rotors_with_effectiveness",
    "vehicles_dir",
]

KINDS = ("multirotor", "fixed_wing", "rover", "boat")
_KIND_ID = {"multirotor": L.KIND_MULTIROTOR, "fixed_wing": L.KIND_FIXED_WING, "rover": L.KIND_ROVER,
            "boat": L.KIND_BOAT}
_ROLES: dict[str, dict[str, tuple[str, ...]]] = {
    "multirotor": {"motor": ("rotor",), "servo": ()},
    "fixed_wing": {"motor": ("propeller",), "servo": ("aileron", "elevator", "rudder")},
    "rover": {"motor": ("drive",), "servo": ("steering",)},
    "boat": {"motor": ("propeller",), "servo": ("rudder",)},
}
_ROLE_ID = {"rotor": L.ROLE_ROTOR, "propeller": L.ROLE_PROPELLER, "drive": L.ROLE_DRIVE,
            "aileron": L.ROLE_AILERON, "elevator": L.ROLE_ELEVATOR, "rudder": L.ROLE_RUDDER,
            "steering": L.ROLE_STEERING}


def vehicles_dir() -> Path:
    """``config/vehicles`` of the workspace (env ``HIL_ROOT`` or the source tree)."""
    import os

    root = os.environ.get("HIL_ROOT")
    candidates = [Path(root)] if root else []
    here = Path(__file__).resolve()
    candidates += [p for p in here.parents]
    for c in candidates:
        d = c / "config" / "vehicles"
        if d.is_dir():
            return d
    raise DynamicsError("vehicle: cannot find config/vehicles (set HIL_ROOT to the workspace root)")


def list_vehicles() -> list[str]:
    """Names of the airframe files in ``config/vehicles``."""
    return sorted(p.stem for p in vehicles_dir().glob("*.yaml"))


# --------------------------------------------------------------------------- the dataclass
@dataclass(frozen=True, eq=False)
class Airframe:
    """A validated vehicle: physical parameters, actuators, contacts, controller gains, packed arrays."""

    name: str
    kind: str
    mass_kg: float
    inertia_kgm2: NDArray[np.float64]
    actuator_names: tuple[str, ...]
    actuator_roles: tuple[str, ...]
    P: NDArray[np.float64]  # scalar parameters (core.P_*)
    ACT: NDArray[np.float64]  # (n_act, core.A_N)
    CP: NDArray[np.float64]  # (n_contacts, core.C_N)
    G: NDArray[np.float64]  # controller gains (core.G_*)
    E: NDArray[np.float64]  # (4, n_act) control effectiveness of the motors: thrust, Mx, My, Mz per omega^2
    MIX: NDArray[np.float64]  # (n_act, 4) pseudo-inverse of E (zeros for non-multirotors)
    source: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n_act(self) -> int:
        return int(self.ACT.shape[0])

    @property
    def kind_id(self) -> int:
        return _KIND_ID[self.kind]

    def motor_indices(self) -> list[int]:
        return [i for i, r in enumerate(self.actuator_roles) if r in ("rotor", "propeller", "drive")]

    def hover_omega_radps(self, g_mps2: float) -> NDArray[np.float64]:
        """Motor speeds [rad/s] that hold the multirotor's weight with zero moments."""
        if self.kind != "multirotor":
            raise DynamicsError(f"hover_omega_radps: vehicle {self.name} is a {self.kind}, not a multirotor")
        w2 = self.MIX @ np.array([self.mass_kg * g_mps2, 0.0, 0.0, 0.0])
        return np.sqrt(np.maximum(w2, 0.0))


# --------------------------------------------------------------------------- loader
_TOP_KEYS = ("name", "kind", "description", "sources", "mass_kg", "inertia_kgm2", "drag", "actuators",
             "contacts", "aero", "ground", "hydro", "controller")


def load_airframe(vehicle: str | Path | Mapping[str, Any]) -> Airframe:
    """Load an airframe from a name in config/vehicles, a YAML path, or an already parsed mapping.

    Files are parsed once per (path, modification time); the returned Airframe is shared, so its
    arrays must not be modified (Simulator copies what it changes).
    """
    if not isinstance(vehicle, Mapping):
        path = Path(vehicle)
        if not path.suffix:
            path = vehicles_dir() / f"{vehicle}.yaml"
            if not path.is_file():
                raise DynamicsError(f"vehicle: {vehicle!r} unknown; available {list_vehicles()}")
        if not path.is_file():
            raise DynamicsError(f"vehicle: file {str(path)!r} not found")
        return _load_file(str(path.resolve()), path.stat().st_mtime_ns)
    return _load(vehicle)


def rotors_with_effectiveness(act: NDArray[np.float64], effectiveness: ArrayLike) -> NDArray[np.float64]:
    """A copy of the actuator table ``act`` (``(n_act, core.A_N)``) with each rotor's thrust
    coefficients (``A_KT``, ``A_KTV``) and drag-torque coefficient (``A_KQ``) times its factor of
    ``effectiveness`` (``(n_act,)``, each in [0, 1]: a motor or propeller loss of effectiveness)."""
    eff = np.asarray(effectiveness, dtype=np.float64).reshape(-1)
    if eff.shape != (act.shape[0],) or not np.all((eff >= 0.0) & (eff <= 1.0)):
        raise DynamicsError(f"effectiveness: expected {act.shape[0]} factors in [0, 1], got {eff.tolist()}")
    out = act.copy()
    for col in (L.A_KT, L.A_KTV, L.A_KQ):
        out[:, col] *= eff
    return out


@lru_cache(maxsize=32)
def _load_file(path: str, _mtime_ns: int) -> Airframe:
    return _load(Path(path))


def _load(vehicle: Path | Mapping[str, Any]) -> Airframe:
    if isinstance(vehicle, Mapping):
        data: Any = dict(vehicle)
        source = "<dict>"
        ctx = Ctx({}, f"vehicle {data.get('name', '<dict>')}", DynamicsError)
    else:
        source = str(vehicle)
        try:
            text = vehicle.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise DynamicsError(f"{source}: cannot read the vehicle file: "
                                f"{getattr(exc, 'strerror', None) or exc}") from None
        doc = Doc(text, source, DynamicsError)
        data = {} if doc.data is None else doc.data
        ctx = Ctx(doc.marks, source, DynamicsError)
    if not isinstance(data, Mapping):
        raise ctx.fail((), f"a vehicle file must be a mapping with keys {allowed(_TOP_KEYS)}")
    top = Fields(ctx, data).only(_TOP_KEYS)
    kind = top.choice("kind", None, KINDS)
    name = str(data.get("name", Path(source).stem if source != "<dict>" else "vehicle"))
    mass = top.num("mass_kg", None, lo=0.0, hi=10000.0, lo_open=True)
    inertia = _inertia(top, "inertia_kgm2")

    P = np.zeros(L.P_N)
    P[L.P_KIND] = _KIND_ID[kind]
    P[L.P_MASS] = mass
    P[L.P_J : L.P_J + 9] = inertia.ravel()
    P[L.P_JINV : L.P_JINV + 9] = np.linalg.inv(inertia).ravel()

    drag = top.sub("drag", ("force_n_per_mps2", "moment_nm_per_radps2", "moment_nm_per_radps"))
    P[L.P_DRAG : L.P_DRAG + 3] = drag.vec("force_n_per_mps2", 3, _Z3, lo=0.0)
    P[L.P_DAMPQ : L.P_DAMPQ + 3] = drag.vec("moment_nm_per_radps2", 3, _Z3, lo=0.0)
    P[L.P_DAMPL : L.P_DAMPL + 3] = drag.vec("moment_nm_per_radps", 3, _Z3, lo=0.0)

    names, roles, ACT = _actuators(top, kind)
    CP = _contacts(top, kind, mass)
    _kind_params(top, kind, P, ACT, roles)

    E = np.zeros((4, len(names)))
    for i, role in enumerate(roles):
        if role != "rotor":
            continue
        a = ACT[i]
        axis = a[L.A_AX : L.A_AX + 3]
        pos = a[L.A_PX : L.A_PX + 3]
        f = a[L.A_KT] * axis
        m = np.cross(pos, f) - a[L.A_YAWSIGN] * a[L.A_KQ] * axis
        E[:, i] = [-f[2], m[0], m[1], m[2]]
    if kind == "multirotor":
        MIX = np.linalg.pinv(E)
        if np.linalg.matrix_rank(E) < 4:
            raise top.fail("actuators", "the rotor layout cannot control thrust, roll, pitch and yaw "
                           "(control-effectiveness matrix E has rank < 4)")
    else:
        MIX = np.zeros((len(names), 4))

    G = _controller(top, kind)
    return Airframe(name=name, kind=kind, mass_kg=mass, inertia_kgm2=inertia, actuator_names=tuple(names),
                    actuator_roles=tuple(roles), P=P, ACT=ACT, CP=CP, G=G, E=E, MIX=MIX, source=source,
                    raw=data)


_Z3 = (0.0, 0.0, 0.0)
_INERTIA_SHAPES = "[Ixx, Iyy, Izz], [Ixx, Iyy, Izz, Ixz] or a 3x3 matrix [kg m^2]"


def _inertia(top: Fields, key: str) -> NDArray[np.float64]:
    v = top.d.get(key)
    if v is None:
        raise top.fail(key, f"required ({_INERTIA_SHAPES})")
    if isinstance(v, list) and len(v) == 3 and all(isinstance(row, list) for row in v):
        rows = Fields(top.ctx, dict(enumerate(v)), top.path + (key,))
        arr = np.array([rows.vec(i, 3, None) for i in range(3)])
    elif isinstance(v, list) and len(v) in (3, 4):
        arr = np.asarray(top.vec(key, len(v), None))
        if arr.shape == (3,):
            arr = np.diag(arr)
        else:
            ixx, iyy, izz, ixz = arr
            arr = np.array([[ixx, 0.0, -ixz], [0.0, iyy, 0.0], [-ixz, 0.0, izz]])
    else:
        raise top.fail(key, f"must be {_INERTIA_SHAPES}, got {v!r}")
    if not np.allclose(arr, arr.T) or np.any(np.linalg.eigvalsh(arr) <= 0):
        raise top.fail(key, "must be symmetric positive definite [kg m^2]")
    return arr


_ACT_KEYS = ("name", "type", "role", "pos_frd_m", "axis_frd", "spin", "k_thrust_n_per_radps2",
             "k_torque_nm_per_radps2", "k_thrust_airspeed_n_per_radps_mps", "c_r_radps", "omega_b_radps",
             "t_m_s", "max_deflection_deg", "tau_s", "wheel_speed_mps_per_radps")


def _actuators(top: Fields, kind: str) -> tuple[list[str], list[str], NDArray[np.float64]]:
    key = "actuators"
    items = top.seq(key, what="actuators (in ActuatorCommand channel order)", min_len=1, max_len=L.MAX_ACT)
    names: list[str] = []
    roles: list[str] = []
    ACT = np.zeros((len(items), L.A_N))
    for i, it in enumerate(items):
        r = Fields.at(top.ctx, it, top.path + (key, i), _ACT_KEYS)
        typ = r.choice("type", None, ("motor", "servo"))
        allowed_roles = _ROLES[kind][typ]
        if not allowed_roles:
            raise r.fail("type", f"a {kind} has no {typ} actuators")
        role = r.choice("role", allowed_roles[0], allowed_roles)
        a = ACT[i]
        a[L.A_ROLE] = _ROLE_ID[role]
        if typ == "motor":
            a[L.A_TYPE] = L.ACT_MOTOR
            a[L.A_TAU] = r.num("t_m_s", None, lo=0.0, hi=5.0, lo_open=True)
            a[L.A_CR] = r.num("c_r_radps", None, lo=0.0, hi=1e5, lo_open=True)
            a[L.A_WB] = r.num("omega_b_radps", 0.0, lo=-1e5, hi=1e5)
            a[L.A_WMAX] = a[L.A_CR] + a[L.A_WB]
            if a[L.A_WMAX] <= 0:
                raise r.fail("omega_b_radps", "c_r_radps + omega_b_radps (full-throttle speed) must be > 0")
            a[L.A_PX : L.A_PX + 3] = r.vec("pos_frd_m", 3, _Z3)
            axis_default = (0.0, 0.0, -1.0) if role == "rotor" else (1.0, 0.0, 0.0)
            axis = np.asarray(r.vec("axis_frd", 3, axis_default))
            if np.linalg.norm(axis) == 0:
                raise r.fail("axis_frd", "must be a non-zero vector")
            a[L.A_AX : L.A_AX + 3] = axis / np.linalg.norm(axis)
            spin = r.choice("spin", "ccw", ("ccw", "cw"))
            # a rotor turning counter-clockwise seen from its thrust side pushes the body clockwise:
            # reaction torque -yaw_sign * k_Q omega^2 * axis with yaw_sign = +1 for ccw
            a[L.A_YAWSIGN] = 1.0 if spin == "ccw" else -1.0
            if role == "drive":
                a[L.A_WHEELV] = r.num("wheel_speed_mps_per_radps", None, lo=0.0, hi=10.0, lo_open=True)
            else:
                a[L.A_KT] = r.num("k_thrust_n_per_radps2", None, lo=0.0, hi=10.0, lo_open=True)
                a[L.A_KQ] = r.num("k_torque_nm_per_radps2", 0.0, lo=0.0, hi=10.0)
                a[L.A_KTV] = r.num("k_thrust_airspeed_n_per_radps_mps", 0.0, lo=0.0, hi=10.0)
        else:
            a[L.A_TYPE] = L.ACT_SERVO
            a[L.A_TAU] = r.num("tau_s", None, lo=0.0, hi=5.0, lo_open=True)
            a[L.A_DMAX] = math.radians(r.num("max_deflection_deg", None, lo=0.0, hi=90.0, lo_open=True))
        name = str(r.d.get("name", f"{role}{i}"))
        if name in names:
            raise r.fail("name", f"actuator names must be unique; {name!r} is also "
                         f"actuators[{names.index(name)}]")
        names.append(name)
        roles.append(role)
    return names, roles, ACT


_CONTACT_KEYS = ("pos_frd_m", "stiffness_npm", "damping_nspm", "friction", "wheel", "steer", "drive",
                 "area_m2", "max_depth_m")


def _contacts(top: Fields, kind: str, mass: float) -> NDArray[np.float64]:
    key = "contacts"
    items = top.seq(key, (), what="contact points", max_len=L.MAX_CONTACTS)
    if kind in ("multirotor", "rover") and not items:
        raise top.fail(key, f"a {kind} needs ground contact points (landing gear or wheels)")
    if kind == "boat" and not items:
        raise top.fail(key, "a boat needs buoyancy points (area_m2)")
    CP = np.zeros((len(items), L.C_N))
    n = max(len(items), 1)
    for i, it in enumerate(items):
        r = Fields.at(top.ctx, it, top.path + (key, i), _CONTACT_KEYS)
        c = CP[i]
        c[L.C_PX : L.C_PX + 3] = r.vec("pos_frd_m", 3, None)
        if kind == "boat":
            c[L.C_AREA] = r.num("area_m2", None, lo=0.0, hi=1e3, lo_open=True)
            c[L.C_MAXD] = r.num("max_depth_m", 1.0, lo=0.0, hi=100.0, lo_open=True)
            c[L.C_C] = r.num("damping_nspm", None, lo=0.0, hi=1e7)
            continue
        # default: 5 mm static deflection, damping ratio 0.8 per contact point
        k_default = mass * 9.81 / (n * 0.005)
        c[L.C_K] = r.num("stiffness_npm", k_default, lo=0.0, hi=1e8, lo_open=True)
        c[L.C_C] = r.num("damping_nspm", 1.6 * math.sqrt(c[L.C_K] * mass / n), lo=0.0, hi=1e7)
        c[L.C_MU] = r.num("friction", 0.6, lo=0.0, hi=3.0)
        c[L.C_WHEEL] = 1.0 if r.bool("wheel", False) else 0.0
        c[L.C_STEER] = 1.0 if r.bool("steer", False) else 0.0
        c[L.C_DRIVE] = 1.0 if r.bool("drive", False) else 0.0
        if kind == "rover" and not c[L.C_WHEEL]:
            raise r.fail("wheel", "rover contact points must be wheels (wheel: true)")
    return CP


def _kind_params(top: Fields, kind: str, P: NDArray[np.float64], ACT: NDArray[np.float64],
                 roles: list[str]) -> None:
    def idx(role: str) -> float:
        return float(roles.index(role)) if role in roles else -1.0

    for key, role in ((L.P_IDX_AIL, "aileron"), (L.P_IDX_ELE, "elevator"), (L.P_IDX_RUD, "rudder"),
                      (L.P_IDX_STEER, "steering")):
        P[key] = idx(role)
    motors = [i for i, r in enumerate(roles) if r in ("rotor", "propeller", "drive")]
    P[L.P_IDX_THR] = float(motors[0]) if motors else -1.0
    if kind == "multirotor" and len(motors) < 4:
        raise top.fail("actuators", "a multirotor needs at least 4 rotors")
    if kind == "fixed_wing":
        for role in ("aileron", "elevator", "rudder", "propeller"):
            if role not in roles:
                raise top.fail("actuators", f"a fixed_wing needs a {role}")
        a = top.sub("aero", tuple(_AERO_KEYS))
        for k, slot in _AERO_KEYS.items():
            default = _AERO_DEFAULTS.get(k)
            P[slot] = a.num(k, default)
        for k in ("wing_area_m2", "span_m", "chord_m"):
            if P[_AERO_KEYS[k]] <= 0:
                raise a.fail(k, "wing_area_m2, span_m and chord_m must be > 0")
    elif kind == "rover":
        for role in ("drive", "steering"):
            if role not in roles:
                raise top.fail("actuators", f"a rover needs a {role} actuator")
        g = top.sub("ground", ("cornering_stiffness_n_per_rad", "longitudinal_stiffness_n_per_mps",
                               "rolling_resistance", "wheelbase_m"))
        P[L.P_TYRE_CA] = g.num("cornering_stiffness_n_per_rad", None, lo=0.0, hi=1e7, lo_open=True)
        P[L.P_TYRE_CX] = g.num("longitudinal_stiffness_n_per_mps", None, lo=0.0, hi=1e7, lo_open=True)
        P[L.P_TYRE_RR] = g.num("rolling_resistance", 0.015, lo=0.0, hi=1.0)
        P[L.P_WHEELBASE] = g.num("wheelbase_m", None, lo=0.0, hi=100.0, lo_open=True)
    elif kind == "boat":
        for role in ("propeller", "rudder"):
            if role not in roles:
                raise top.fail("actuators", f"a boat needs a {role}")
        h = top.sub("hydro", ("water_density_kgpm3", "damping_linear", "damping_quadratic",
                              "rudder_side_force_n_per_mps2_rad", "rudder_wash_per_rad", "rudder_x_m"))
        P[L.P_RHO_W] = h.num("water_density_kgpm3", 1025.0, lo=900.0, hi=1100.0)
        P[L.P_HYD_LIN : L.P_HYD_LIN + 6] = h.vec("damping_linear", 6, None, lo=0.0)
        P[L.P_HYD_QUAD : L.P_HYD_QUAD + 6] = h.vec("damping_quadratic", 6, None, lo=0.0)
        P[L.P_RUD_K] = h.num("rudder_side_force_n_per_mps2_rad", None, lo=0.0, hi=1e6)
        P[L.P_RUD_WASH] = h.num("rudder_wash_per_rad", 0.0, lo=0.0, hi=10.0)
        P[L.P_RUD_X] = h.num("rudder_x_m", None, lo=-100.0, hi=0.0)


_AERO_KEYS = {
    "wing_area_m2": L.P_S, "span_m": L.P_B, "chord_m": L.P_C, "oswald": L.P_OSWALD,
    "alpha_stall_rad": L.P_ALPHA0, "stall_blend": L.P_STALL_M,
    "CL0": L.P_CL0, "CL_alpha": L.P_CLA, "CL_q": L.P_CLQ, "CL_de": L.P_CLDE,
    "CD_p": L.P_CDP, "CD_q": L.P_CDQ, "CD_de": L.P_CDDE,
    "Cm0": L.P_CM0, "Cm_alpha": L.P_CMA, "Cm_q": L.P_CMQ, "Cm_de": L.P_CMDE,
    "CY0": L.P_CY0, "CY_beta": L.P_CYB, "CY_p": L.P_CYP, "CY_r": L.P_CYR, "CY_da": L.P_CYDA, "CY_dr": L.P_CYDR,
    "Cl0": L.P_CR0, "Cl_beta": L.P_CRB, "Cl_p": L.P_CRP, "Cl_r": L.P_CRR, "Cl_da": L.P_CRDA, "Cl_dr": L.P_CRDR,
    "Cn0": L.P_CN0, "Cn_beta": L.P_CNB, "Cn_p": L.P_CNP, "Cn_r": L.P_CNR, "Cn_da": L.P_CNDA, "Cn_dr": L.P_CNDR,
}
_AERO_DEFAULTS = {k: 0.0 for k in _AERO_KEYS if k not in ("wing_area_m2", "span_m", "chord_m", "CL_alpha",
                                                           "Cm_alpha", "Cm_de", "CD_p")}
_AERO_DEFAULTS.update({"oswald": 0.9, "alpha_stall_rad": 0.4712, "stall_blend": 50.0})


# --------------------------------------------------------------------------- controller gains
_GAINS: dict[str, dict[str, tuple[int, float]]] = {
    "multirotor": {
        "pos_p": (L.G_POS_P, 1.0), "vel_p": (L.G_VEL_P, 3.0), "vel_i": (L.G_VEL_I, 0.6),
        "att_p": (L.G_ATT_P, 7.0), "yaw_p": (L.G_YAW_P, 3.0), "rate_p": (L.G_RATE_P, 20.0),
        "rate_i": (L.G_RATE_I, 4.0), "max_tilt_deg": (L.G_MAX_TILT, 35.0),
        "max_speed_xy_mps": (L.G_VMAX_XY, 8.0), "max_speed_z_mps": (L.G_VMAX_Z, 3.0),
        "max_accel_mps2": (L.G_AMAX, 3.0), "max_rate_radps": (L.G_RMAX, 4.0),
    },
    "fixed_wing": {
        "cruise_speed_mps": (L.G_FW_VCRUISE, 25.0), "path_k": (L.G_FW_KPATH, 0.025),
        "path_chi_inf_deg": (L.G_FW_CHIINF, 60.0), "orbit_k": (L.G_FW_KORBIT, 2.0),
        "course_p": (L.G_FW_CHI_P, 1.2), "course_i": (L.G_FW_CHI_I, 0.05), "max_roll_deg": (L.G_FW_PHIMAX, 35.0),
        "roll_p": (L.G_FW_PHI_P, 1.2), "roll_d": (L.G_FW_PHI_D, 0.25), "yaw_damper": (L.G_FW_YD, 0.5),
        "alt_p": (L.G_FW_H_P, 0.03), "alt_i": (L.G_FW_H_I, 0.004), "max_pitch_deg": (L.G_FW_THMAX, 15.0),
        "pitch_p": (L.G_FW_TH_P, 2.0), "pitch_d": (L.G_FW_TH_D, 0.4), "speed_p": (L.G_FW_V_P, 0.1),
        "speed_i": (L.G_FW_V_I, 0.03), "loiter_radius_m": (L.G_FW_RLOITER, 120.0),
    },
    "rover": {
        "cruise_speed_mps": (L.G_GV_VCRUISE, 2.0), "path_k": (L.G_GV_KPATH, 0.8),
        "path_chi_inf_deg": (L.G_GV_CHIINF, 60.0), "orbit_k": (L.G_GV_KORBIT, 2.0),
        "heading_p": (L.G_GV_PSI_P, 2.0), "speed_p": (L.G_GV_V_P, 0.4), "speed_i": (L.G_GV_V_I, 0.3),
        "yaw_rate_p": (L.G_GV_R_P, 0.0), "yaw_rate_i": (L.G_GV_R_I, 0.0), "max_yaw_rate_radps": (L.G_GV_RMAX, 1.5),
    },
    "boat": {
        "cruise_speed_mps": (L.G_GV_VCRUISE, 1.5), "path_k": (L.G_GV_KPATH, 0.5),
        "path_chi_inf_deg": (L.G_GV_CHIINF, 60.0), "orbit_k": (L.G_GV_KORBIT, 2.0),
        "heading_p": (L.G_GV_PSI_P, 1.0), "speed_p": (L.G_GV_V_P, 0.5), "speed_i": (L.G_GV_V_I, 0.2),
        "yaw_rate_p": (L.G_GV_R_P, 1.5), "yaw_rate_i": (L.G_GV_R_I, 0.5), "max_yaw_rate_radps": (L.G_GV_RMAX, 0.6),
    },
}
_DEG_GAINS = {"max_tilt_deg", "path_chi_inf_deg", "max_roll_deg", "max_pitch_deg"}


def controller_gain_names(kind: str) -> list[str]:
    """The ``controller:`` keys an airframe of ``kind`` accepts."""
    return sorted(_GAINS[kind])


def _controller(top: Fields, kind: str) -> NDArray[np.float64]:
    spec = _GAINS[kind]
    c = top.sub("controller", tuple(spec))
    G = np.zeros(L.G_N)
    for key, (slot, default) in spec.items():
        v = c.num(key, default, lo=0.0, hi=1e4)
        G[slot] = math.radians(v) if key in _DEG_GAINS else v
    return G
