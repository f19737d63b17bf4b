"""Autopilot parameter files (config/autopilot/<vehicle>.yaml) -> frozen dataclasses -> packed arrays.

The file is the DUT's own copy of what a PX4 airframe file and parameter set would say: airframe
(mass, inertia, rotor geometry and the motor thrust curve ``omega = c_r u + omega_b``,
``thrust = k_T omega^2``), control gains and limits, EKF noises and gates, failsafe settings and
the home position. ``load_params`` is the one loader (hil_common.config's YAML 1.2 reader and
field readers): unknown keys, wrong types and values out of range raise ``AutopilotError`` naming
``file:line``, the field and the allowed values. ``pack`` turns a
``Params`` into the arrays of ``hil_autopilot.models.core`` (PRM, ROT, MIX).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from hil_autopilot.errors import AutopilotError
from hil_autopilot.models import core as C
from hil_common.config import Ctx, Doc, Fields, allowed, config_dir

__all__ = [
    "AirframeParams",
    "ControlParams",
    "EkfParams",
    "FailsafeParams",
    "HomeParams",
    "Params",
    "Rotor",
    "effectiveness_matrix",
    "find_params",
    "load_params",
    "pack",
    "params_dir",
    "params_names",
    "resolve_params",
]

_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3
_GAMMA_E = 9.7803253359  # normal gravity on the equator [m/s^2]
_SOMIGLIANA_K = 1.931852652458e-3
_FREE_AIR_PER_M = 3.086e-6  # first-order free-air gradient [1/m] relative


def params_dir() -> Path:
    """The workspace's config/autopilot (hil_common.config.config_dir: env HIL_ROOT, else the source tree)."""
    cfg = config_dir()
    if cfg is None:
        raise AutopilotError("no config/ directory found (set HIL_ROOT to the workspace)")
    return cfg / "autopilot"


def params_names() -> list[str]:
    """The vehicles with a parameter file in config/autopilot, sorted."""
    cfg = config_dir()
    return sorted(p.stem for p in (cfg / "autopilot").glob("*.yaml")) if cfg is not None else []


def find_params(name: str | Path) -> Path | None:
    """The parameter file ``name`` means: a .yaml/.yml path that exists, else
    config/autopilot/<name>.yaml if it exists; None when there is none (the one lookup: the node,
    ``load_params`` and hil_campaigns' ``dut.params`` use it)."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml"):
        return p if p.is_file() else None
    cfg = config_dir()
    cand = cfg / "autopilot" / f"{name}.yaml" if cfg is not None and str(name) else None
    return cand if cand is not None and cand.is_file() else None


def resolve_params(name: str | Path) -> Path:
    """:func:`find_params`, or an ``AutopilotError`` naming the files there are."""
    found = find_params(name)
    if found is not None:
        return found
    if Path(name).suffix in (".yaml", ".yml"):
        raise AutopilotError(f"file {str(name)!r} not found")
    raise AutopilotError(f"no autopilot parameter file {str(name)!r}; allowed: {allowed(params_names())} "
                         f"(config/autopilot) or a .yaml path")


@dataclass(frozen=True)
class Rotor:
    pos_frd_m: tuple[float, float, float]
    spin: str  # "ccw" (reaction torque +z FRD) | "cw"
    k_thrust_n_per_radps2: float
    k_torque_nm_per_radps2: float
    c_r_radps: float
    omega_b_radps: float


@dataclass(frozen=True)
class AirframeParams:
    mass_kg: float
    inertia_kgm2: tuple[float, float, float]
    hover_throttle: float
    rotors: tuple[Rotor, ...]


@dataclass(frozen=True)
class HomeParams:
    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0  # WGS84 ellipsoidal height (what the GNSS reports)


@dataclass(frozen=True)
class ControlParams:
    rate_hz: float = 250.0
    pos_p: tuple[float, float, float] = (0.95, 0.95, 1.0)
    vel_p: tuple[float, float, float] = (1.8, 1.8, 4.0)
    vel_i: tuple[float, float, float] = (0.4, 0.4, 2.0)
    vel_d: tuple[float, float, float] = (0.2, 0.2, 0.0)
    att_p: tuple[float, float, float] = (6.5, 6.5, 2.8)
    yaw_weight: float = 0.4
    rate_p: tuple[float, float, float] = (20.0, 20.0, 8.0)
    rate_i: tuple[float, float, float] = (10.0, 10.0, 4.0)
    rate_d: tuple[float, float, float] = (0.3, 0.3, 0.0)
    rate_i_limit_radps2: float = 10.0
    tilt_max_deg: float = 35.0
    vel_xy_max_mps: float = 8.0
    vel_up_max_mps: float = 3.0
    vel_down_max_mps: float = 1.5
    acc_xy_max_mps2: float = 5.0
    rate_max_rp_degps: float = 220.0
    rate_max_yaw_degps: float = 200.0
    thrust_min: float = 0.08
    thrust_max: float = 0.95
    airmode: bool = False
    land_speed_mps: float = 0.7
    d_filter_tau_s: float = 0.01
    land_detect_time_s: float = 1.0
    auto_arm: bool = True


@dataclass(frozen=True)
class EkfParams:
    gyro_noise_radps: float = 0.015
    accel_noise_mps2: float = 0.35
    gyro_bias_noise_radps2: float = 0.001
    accel_bias_noise_mps3: float = 0.003
    bad_accel_noise_mps2: float = 4.9
    gnss_pos_noise_m: float = 0.5
    gnss_vel_noise_mps: float = 0.3
    baro_noise_m: float = 3.5
    heading_noise_rad: float = 0.3
    gnss_pos_gate: float = 5.0
    gnss_vel_gate: float = 5.0
    baro_gate: float = 5.0
    heading_gate: float = 2.6
    gnss_delay_s: float = 0.11
    mag_declination_deg: float = 3.0
    mag_strength_gauss: float = 0.48
    mag_strength_tolerance: float = 0.3
    gnss_timeout_s: float = 2.0
    baro_timeout_s: float = 1.0
    mag_timeout_s: float = 2.0
    imu_timeout_s: float = 0.1
    align_time_s: float = 1.0
    gnss_max_eph_m: float = 5.0
    gnss_min_sats: int = 6
    gnss_reset_timeout_s: float = 5.0
    baro_offset_tau_s: float = 100.0
    init_tilt_rad: float = 0.1
    init_yaw_rad: float = 0.2
    init_vel_mps: float = 0.5
    init_pos_m: float = 0.5
    init_hgt_m: float = 1.0
    init_gyro_bias_radps: float = 0.1
    init_accel_bias_mps2: float = 0.2
    imu_stuck_time_s: float = 0.1
    imu_consistency_gyro_radps: float = 0.09
    imu_consistency_accel_mps2: float = 0.75
    imu_consistency_time_s: float = 0.5
    fake_pos_noise_m: float = 0.5
    noaid_pos_noise_m: float = 10.0
    gyro_bias_limit_radps: float = 0.4
    accel_bias_limit_mps2: float = 0.4
    test_ratio_tau_s: float = 1.0
    selector_margin: float = 0.5
    selector_time_s: float = 1.0


@dataclass(frozen=True)
class FailsafeParams:
    estimator_action: str = "land"  # none | land | descend
    estimator_test_ratio: float = 1.0
    estimator_time_s: float = 1.0
    gnss_loss_action: str = "altitude_hold"  # none | altitude_hold | land
    gnss_rejection_time_s: float = 3.0
    tilt_max_deg: float = 60.0
    tilt_time_s: float = 0.5
    impact_accel_mps2: float = 40.0
    impact_speed_mps: float = 2.0  # descent speed before the spike (a landing is slower)
    descend_rate_mps: float = 1.0
    descend_thrust: float = 0.9  # fraction of the weight, fixed-thrust descent


@dataclass(frozen=True)
class Params:
    vehicle: str
    airframe: AirframeParams
    home: HomeParams = field(default_factory=HomeParams)
    control: ControlParams = field(default_factory=ControlParams)
    ekf: EkfParams = field(default_factory=EkfParams)
    failsafe: FailsafeParams = field(default_factory=FailsafeParams)
    source: str = "<mapping>"

    @property
    def n_act(self) -> int:
        return len(self.airframe.rotors)

    def replace(self, section: str, **changes: Any) -> Params:
        """A copy with ``changes`` in one section (``control``, ``ekf``, ``failsafe``, ``home``),
        validated like the file."""
        if section not in _SECTIONS:
            raise AutopilotError(f"section: {section!r}; allowed {list(_SECTIONS)}")
        cur = dataclasses.asdict(getattr(self, section))
        cur.update(changes)
        new = _section(Fields(Ctx({}, self.source, AutopilotError), cur, (section,)), section)
        return dataclasses.replace(self, **{section: new})


# value ranges per key (lo, hi); vectors apply them per element
_RANGES: dict[str, tuple[float, float]] = {
    "rate_hz": (50.0, 2000.0), "yaw_weight": (0.0, 1.0), "tilt_max_deg": (5.0, 89.0),
    "thrust_min": (0.0, 0.5), "thrust_max": (0.5, 1.0), "descend_thrust": (0.3, 1.2),
    "mag_strength_tolerance": (0.01, 10.0), "gnss_min_sats": (0.0, 64.0), "lat_deg": (-89.9, 89.9),
    "lon_deg": (-180.0, 180.0), "alt_m": (-500.0, 10000.0), "mag_declination_deg": (-180.0, 180.0),
    "gnss_delay_s": (0.0, 1.0), "selector_margin": (0.0, 100.0),
}
_CHOICES = {"estimator_action": ("none", "land", "descend"),
            "gnss_loss_action": ("none", "altitude_hold", "land")}
_SECTIONS = {"home": HomeParams, "control": ControlParams, "ekf": EkfParams, "failsafe": FailsafeParams}
_TOP_KEYS = ("vehicle", "description", "home", "airframe", "control", "ekf", "failsafe")
_ROTOR_KEYS = ("name", "pos_frd_m", "spin", "k_thrust_n_per_radps2", "k_torque_nm_per_radps2", "c_r_radps",
               "omega_b_radps")


def _section(f: Fields, name: str) -> Any:
    """The dataclass of section ``name`` from the mapping of ``f`` (absent keys: the defaults)."""
    cls = _SECTIONS[name]
    fs = dataclasses.fields(cls)
    f.only([x.name for x in fs])
    out: dict[str, Any] = {}
    for x in fs:
        key, default = x.name, cast(Any, x.default)  # every section field has a default
        lo, hi = _RANGES.get(key, (0.0, 1e6))
        if key in _CHOICES:
            out[key] = f.choice(key, default, _CHOICES[key])
        elif isinstance(default, bool):
            out[key] = f.bool(key, default)
        elif isinstance(default, tuple):
            out[key] = f.vec(key, len(default), default, lo=lo, hi=hi)
        elif isinstance(default, int):
            out[key] = f.int(key, default, lo=int(lo), hi=int(hi))
        else:
            out[key] = f.num(key, default, lo=lo, hi=hi)
    return cls(**out)


_AIRFRAME_KEYS = ("mass_kg", "inertia_kgm2", "hover_throttle", "rotors")


def _airframe(top: Fields) -> AirframeParams:
    if not top.has("airframe"):
        raise top.fail("airframe", f"required, a mapping with {allowed(_AIRFRAME_KEYS)}")
    af = top.sub("airframe", _AIRFRAME_KEYS)
    mass = af.num("mass_kg", None, lo=0.01, hi=1000.0)
    j = af.vec("inertia_kgm2", 3, None, lo=1e-6, hi=1e3)
    hover = af.num("hover_throttle", None, lo=0.05, hi=0.95)
    items = af.seq("rotors", None, what="rotors (multirotors only)", min_len=4)
    rotors = []
    for i, r in enumerate(items):
        rf = Fields.at(af.ctx, r, af.path + ("rotors", i), _ROTOR_KEYS)
        rf.str("name", "")
        rotors.append(Rotor(
            rf.vec("pos_frd_m", 3, None, lo=-10.0, hi=10.0),  # type: ignore[arg-type]
            rf.choice("spin", None, ("ccw", "cw")),
            rf.num("k_thrust_n_per_radps2", None, lo=1e-9, hi=10.0),
            rf.num("k_torque_nm_per_radps2", 0.0, lo=0.0, hi=10.0),
            rf.num("c_r_radps", None, lo=1.0, hi=1e5),
            rf.num("omega_b_radps", None, lo=0.0, hi=1e5),
        ))
    return AirframeParams(mass, j, hover, tuple(rotors))  # type: ignore[arg-type]


def load_params(source: str | Path | Mapping[str, Any]) -> Params:
    """Parameters from a vehicle name (``config/autopilot/<name>.yaml``), a file path or a mapping.

    Files are read by hil_common.config (YAML 1.2 scalars: ``1e-3`` is a number); errors are
    ``AutopilotError`` naming ``file:line``, the field and the allowed values."""
    if isinstance(source, Mapping):
        where = "<mapping>"
        ctx = Ctx({}, where, AutopilotError)
        data: Any = source
    else:
        try:
            path = resolve_params(source)
        except AutopilotError as exc:
            raise AutopilotError(f"params: {exc}") from None
        where = str(path)
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise AutopilotError(f"{where}: {getattr(exc, 'strerror', None) or exc}") from None
        doc = Doc(text, where, AutopilotError)
        ctx = Ctx(doc.marks, where, AutopilotError)
        data = doc.data
    if not isinstance(data, Mapping):
        raise ctx.fail((), f"must be a mapping with keys {allowed(_TOP_KEYS)}")
    top = Fields(ctx, data).only(_TOP_KEYS)
    vehicle = top.str("vehicle", None)
    if not vehicle:
        raise top.fail("vehicle", "required, the airframe name")
    top.str("description", "")
    return Params(vehicle=vehicle, airframe=_airframe(top),
                  home=_section(top.sub("home"), "home"), control=_section(top.sub("control"), "control"),
                  ekf=_section(top.sub("ekf"), "ekf"), failsafe=_section(top.sub("failsafe"), "failsafe"),
                  source=where)


def effectiveness_matrix(af: AirframeParams) -> NDArray[np.float64]:
    """E (4, n): rows collective thrust [N], roll, pitch, yaw moment [N m] per unit omega^2 of each rotor.

    Thrust along -z FRD at ``pos``: moment ``pos x (0, 0, -T)`` = ``(-y T, x T, 0)``; reaction torque
    ``+k_Q omega^2`` about +z for a ccw rotor (seen from above), ``-k_Q omega^2`` for cw.
    """
    n = len(af.rotors)
    E = np.zeros((4, n))
    for i, r in enumerate(af.rotors):
        E[0, i] = r.k_thrust_n_per_radps2
        E[1, i] = -r.pos_frd_m[1] * r.k_thrust_n_per_radps2
        E[2, i] = r.pos_frd_m[0] * r.k_thrust_n_per_radps2
        E[3, i] = (1.0 if r.spin == "ccw" else -1.0) * r.k_torque_nm_per_radps2
    return E


def gravity_mps2(lat_deg: float, h_m: float) -> float:
    """WGS84 normal gravity (Somigliana) with the first-order free-air reduction."""
    s2 = math.sin(math.radians(lat_deg)) ** 2
    g0 = _GAMMA_E * (1.0 + _SOMIGLIANA_K * s2) / math.sqrt(1.0 - _WGS84_E2 * s2)
    return g0 * (1.0 - _FREE_AIR_PER_M * h_m)


def pack(p: Params) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(PRM, ROT, MIX) for the core."""
    af, c, e, f, h = p.airframe, p.control, p.ekf, p.failsafe, p.home
    P = np.zeros(C.P_N)
    P[C.P_MASS] = af.mass_kg
    P[C.P_JX : C.P_JZ + 1] = af.inertia_kgm2
    P[C.P_G] = gravity_mps2(h.lat_deg, h.alt_m)
    P[C.P_NACT] = len(af.rotors)
    P[C.P_DT] = 1.0 / c.rate_hz
    P[C.P_HOVER_THR] = af.hover_throttle
    P[C.P_POS_P : C.P_POS_P + 3] = c.pos_p
    P[C.P_VEL_P : C.P_VEL_P + 3] = c.vel_p
    P[C.P_VEL_I : C.P_VEL_I + 3] = c.vel_i
    P[C.P_VEL_D : C.P_VEL_D + 3] = c.vel_d
    P[C.P_ATT_P : C.P_ATT_P + 3] = c.att_p
    P[C.P_YAW_W] = c.yaw_weight
    P[C.P_RATE_P : C.P_RATE_P + 3] = c.rate_p
    P[C.P_RATE_I : C.P_RATE_I + 3] = c.rate_i
    P[C.P_RATE_D : C.P_RATE_D + 3] = c.rate_d
    P[C.P_RATE_IMAX] = c.rate_i_limit_radps2
    P[C.P_TILT_MAX] = math.radians(c.tilt_max_deg)
    P[C.P_VXY_MAX] = c.vel_xy_max_mps
    P[C.P_VUP_MAX] = c.vel_up_max_mps
    P[C.P_VDN_MAX] = c.vel_down_max_mps
    P[C.P_AXY_MAX] = c.acc_xy_max_mps2
    P[C.P_RATE_MAX_RP] = math.radians(c.rate_max_rp_degps)
    P[C.P_RATE_MAX_Y] = math.radians(c.rate_max_yaw_degps)
    P[C.P_THR_MIN] = c.thrust_min
    P[C.P_THR_MAX] = c.thrust_max
    P[C.P_AIRMODE] = float(c.airmode)
    P[C.P_LAND_SPEED] = c.land_speed_mps
    P[C.P_D_TAU] = c.d_filter_tau_s
    P[C.P_LAND_T] = c.land_detect_time_s
    P[C.P_AUTO_ARM] = float(c.auto_arm)
    P[C.P_GYR_N] = e.gyro_noise_radps
    P[C.P_ACC_N] = e.accel_noise_mps2
    P[C.P_GYRB_N] = e.gyro_bias_noise_radps2
    P[C.P_ACCB_N] = e.accel_bias_noise_mps3
    P[C.P_BADACC_N] = e.bad_accel_noise_mps2
    P[C.P_GPS_PN] = e.gnss_pos_noise_m
    P[C.P_GPS_VN] = e.gnss_vel_noise_mps
    P[C.P_BARO_N] = e.baro_noise_m
    P[C.P_HDG_N] = e.heading_noise_rad
    P[C.P_GATE_POS] = e.gnss_pos_gate
    P[C.P_GATE_VEL] = e.gnss_vel_gate
    P[C.P_GATE_HGT] = e.baro_gate
    P[C.P_GATE_HDG] = e.heading_gate
    P[C.P_GPS_DELAY] = e.gnss_delay_s
    P[C.P_DECL] = math.radians(e.mag_declination_deg)
    P[C.P_MAG_STR] = e.mag_strength_gauss
    P[C.P_MAG_STR_TOL] = e.mag_strength_tolerance
    P[C.P_GPS_TOUT] = e.gnss_timeout_s
    P[C.P_BARO_TOUT] = e.baro_timeout_s
    P[C.P_MAG_TOUT] = e.mag_timeout_s
    P[C.P_IMU_TOUT] = e.imu_timeout_s
    P[C.P_ALIGN_T] = e.align_time_s
    P[C.P_GPS_MAXEPH] = e.gnss_max_eph_m
    P[C.P_GPS_MINSAT] = e.gnss_min_sats
    P[C.P_RESET_TOUT] = e.gnss_reset_timeout_s
    P[C.P_BARO_OFF_TAU] = e.baro_offset_tau_s
    P[C.P_INIT_TILT] = e.init_tilt_rad
    P[C.P_INIT_YAW] = e.init_yaw_rad
    P[C.P_INIT_VEL] = e.init_vel_mps
    P[C.P_INIT_POS] = e.init_pos_m
    P[C.P_INIT_HGT] = e.init_hgt_m
    P[C.P_INIT_BG] = e.init_gyro_bias_radps
    P[C.P_INIT_BA] = e.init_accel_bias_mps2
    P[C.P_STUCK_T] = e.imu_stuck_time_s
    P[C.P_CONS_GYR] = e.imu_consistency_gyro_radps
    P[C.P_CONS_ACC] = e.imu_consistency_accel_mps2
    P[C.P_CONS_T] = e.imu_consistency_time_s
    P[C.P_FAKE_POS_N] = e.fake_pos_noise_m
    P[C.P_NOAID_N] = e.noaid_pos_noise_m
    P[C.P_BG_LIM] = e.gyro_bias_limit_radps
    P[C.P_BA_LIM] = e.accel_bias_limit_mps2
    P[C.P_RATIO_TAU] = e.test_ratio_tau_s
    P[C.P_SEL_MARGIN] = e.selector_margin
    P[C.P_SEL_T] = e.selector_time_s
    lat0 = math.radians(h.lat_deg)
    s2 = math.sin(lat0) ** 2
    rn = _WGS84_A_M / math.sqrt(1.0 - _WGS84_E2 * s2)
    P[C.P_LAT0] = lat0
    P[C.P_LON0] = math.radians(h.lon_deg)
    P[C.P_H0] = h.alt_m
    P[C.P_RM] = rn * (1.0 - _WGS84_E2) / (1.0 - _WGS84_E2 * s2)
    P[C.P_RN] = rn
    P[C.P_FS_EST_ACT] = {"none": 0.0, "land": 1.0, "descend": 2.0}[f.estimator_action]
    P[C.P_FS_EST_RATIO] = f.estimator_test_ratio
    P[C.P_FS_EST_T] = f.estimator_time_s
    P[C.P_FS_GPS_ACT] = {"none": 0.0, "altitude_hold": 1.0, "land": 2.0}[f.gnss_loss_action]
    P[C.P_FS_GPS_T] = f.gnss_rejection_time_s
    P[C.P_FS_TILT] = math.radians(f.tilt_max_deg)
    P[C.P_FS_TILT_T] = f.tilt_time_s
    P[C.P_FS_IMPACT_MPS2] = f.impact_accel_mps2
    P[C.P_FS_IMPACT_V] = f.impact_speed_mps
    P[C.P_FS_DESC_RATE] = f.descend_rate_mps
    P[C.P_FS_DESC_THR] = f.descend_thrust
    n = len(af.rotors)
    R = np.zeros((n, C.R_N))
    for i, r in enumerate(af.rotors):
        R[i, C.R_PX : C.R_PZ + 1] = r.pos_frd_m
        R[i, C.R_SPIN] = 1.0 if r.spin == "ccw" else -1.0
        R[i, C.R_KT] = r.k_thrust_n_per_radps2
        R[i, C.R_KQ] = r.k_torque_nm_per_radps2
        R[i, C.R_CR] = r.c_r_radps
        R[i, C.R_WB] = r.omega_b_radps
    E = effectiveness_matrix(af)
    if np.linalg.matrix_rank(E) < 4:
        raise AutopilotError(f"{p.source}: airframe.rotors: the geometry cannot produce thrust and three "
                             f"independent moments (control-effectiveness rank < 4)")
    MIX = np.ascontiguousarray(np.linalg.pinv(E))
    return P, R, MIX
