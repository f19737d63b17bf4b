"""GNSS receiver: the one interface of both fidelities, and the simple fidelity (FPGA eq. 16-17).

Interface (:class:`GnssReceiver`): ``measure(truth, t_ns, rng) -> GnssSample`` for solution
times ``t_ns (N,)`` (the receiver's own grid, ``1 / rate_hz`` apart) and ``set_faults(faults)``.
A :class:`GnssSample` carries a ``clean`` and a ``faulted`` :class:`GnssSolution` (position,
velocity, fix type, satellite counts, DOPs, accuracies, clock bias, per-satellite arrays
``(N, S)``, ``S = 0`` for the simple fidelity), a ``valid`` mask (a solution is delivered) and the
fault labels. ``gnss_receivers.make_gnss_receiver`` picks the fidelity from the chip file: ``simple`` is
:class:`SimpleGnssReceiver`; ``constellation`` is built by
``hil_sensors.models.gnss_constellation.make_receiver(cfg, instance, faults)`` (imported lazily).

Simple fidelity:
- position ``u = f_LLA(p(t - latency)) + e`` (eq. 16): ``e`` is a NED error, Gauss-Markov
  (``position_gm_sigma``, ``position_gm_tau``) plus white noise (``position_white_sigma``),
  applied as a flat-earth offset about the true position (``hil_dynamics.models.environment``);
- velocity ``v = R_b^e v_b(t - latency) + e_v`` (eq. 17): white + Gauss-Markov, NED;
- both run through a :class:`MeasurementChain` on the solution grid, so the measurement faults of
  the ``position`` (NED offset) and ``velocity`` quantities act where eq. 26 puts them;
- no fix until ``acquisition_time`` after the first solution (power on), then 3D; receiver faults
  (``hil_faults.models.receiver.receiver_effects``) freeze the solution, drop the fix (PLL loss) or
  remove satellites (fewer than ``min_satellites`` -> no fix, 3 -> 2D; DOPs and accuracies grow
  with ``sqrt(used_nominal / used)``). A mask-angle fault has no geometry to act on here and is
  ignored (the constellation fidelity implements it).
- without a fix the position and velocity are NaN; quantisation to the NAV-PVT LSBs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_dynamics.models.environment import ned_to_lla
from hil_faults.models.fault import FaultCase
from hil_faults.models.receiver import ReceiverEffects, receiver_effects
from hil_sensors.errors import SensorError
from hil_sensors.models.chain import Labels, MeasurementChain, attach_faults
from hil_sensors.models.config import ChainConfig, GnssConfig
from hil_sensors.models.stream import StreamBinder

__all__ = [
    "FIX_2D",
    "FIX_3D",
    "FIX_DEAD_RECKONING",
    "FIX_NONE",
    "GnssReceiver",
    "GnssSample",
    "GnssSolution",
    "SimpleGnssReceiver",
]

FIX_NONE, FIX_DEAD_RECKONING, FIX_2D, FIX_3D = 0, 1, 2, 3
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class GnssSolution:
    """N receiver solutions. Shapes ``(N,)`` unless noted; ``sv_*`` are ``(N, S)`` (slot PRN 0 = empty)."""

    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_m: FloatArray  # height above the WGS84 ellipsoid
    vel_ned_mps: FloatArray  # (N, 3)
    fix_type: NDArray[np.uint8]  # FIX_NONE | FIX_DEAD_RECKONING | FIX_2D | FIX_3D
    satellites_used: NDArray[np.uint8]
    satellites_visible: NDArray[np.uint8]
    gdop: FloatArray
    pdop: FloatArray
    hdop: FloatArray
    vdop: FloatArray
    tdop: FloatArray
    h_acc_m: FloatArray  # 1 sigma
    v_acc_m: FloatArray
    s_acc_mps: FloatArray
    clock_bias_s: FloatArray
    sv_prn: NDArray[np.uint8]
    sv_elevation_deg: FloatArray
    sv_azimuth_deg: FloatArray
    sv_cn0_dbhz: FloatArray
    sv_used: NDArray[np.bool_]
    sv_healthy: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.lat_deg.shape[0])

    def take(self, index: Any) -> GnssSolution:
        return GnssSolution(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    @classmethod
    def concat(cls, parts: Sequence[GnssSolution]) -> GnssSolution:
        width = max((p.sv_prn.shape[1] for p in parts), default=0)

        def pad(a: NDArray[Any]) -> NDArray[Any]:
            if a.ndim == 2 and a.shape[1] < width and a is not None:
                out = np.zeros((a.shape[0], width), dtype=a.dtype)
                out[:, :a.shape[1]] = a
                return out
            return a

        out = {}
        for f in fields(cls):
            arrs = [getattr(p, f.name) for p in parts]
            if f.name.startswith("sv_"):
                arrs = [pad(a) for a in arrs]
            out[f.name] = np.concatenate(arrs)
        return cls(**out)


@dataclass(frozen=True, eq=False)
class GnssSample:
    """A batch of receiver output: clean and faulted solutions, delivery mask, fault labels."""

    t_ns: NDArray[np.int64]
    clean: GnssSolution
    faulted: GnssSolution
    valid: NDArray[np.bool_]
    labels: Labels
    fidelity: str
    receiver_filter: str = "none"

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @classmethod
    def concat(cls, parts: Sequence[GnssSample]) -> GnssSample:
        return cls(np.concatenate([p.t_ns for p in parts]), GnssSolution.concat([p.clean for p in parts]),
                   GnssSolution.concat([p.faulted for p in parts]), np.concatenate([p.valid for p in parts]),
                   Labels.concat([p.labels for p in parts]), parts[0].fidelity, parts[0].receiver_filter)


@runtime_checkable
class GnssReceiver(Protocol):
    """The one receiver interface (simple and constellation fidelity)."""

    fidelity: str  # "simple" | "constellation"
    rate_hz: float

    @property
    def receiver_filter(self) -> str:
        """``none`` | ``wls`` | ``ekf`` | ``ukf`` (read-only: the constellation receiver derives it)."""
        ...

    def measure(self, truth: Any, t_ns: ArrayLike, rng: np.random.Generator) -> GnssSample:
        """Solutions at ``t_ns (N,)`` from a TruthBatch covering ``[t_ns[0] - latency, t_ns[-1]]``."""
        ...

    def set_faults(self, faults: Sequence[FaultCase]) -> None:
        """Replace the fault list (FaultCase objects; those not aimed at this instance are ignored)."""
        ...


def _receiver_effects(faults: Sequence[FaultCase], target: str,
                      t: NDArray[np.int64]) -> ReceiverEffects | None:
    mine = [f for f in faults if getattr(f, "layer", "") == "receiver" and f.target == target]
    if not mine:
        return None
    return receiver_effects(mine, target, t)


class SimpleGnssReceiver:
    """Simple fidelity (eq. 16-17), see the module docstring. One instance per receiver."""

    fidelity = "simple"
    receiver_filter = "none"

    def __init__(self, cfg: GnssConfig, instance: str = "gnss0", faults: Sequence[FaultCase] = ()) -> None:
        self.cfg = cfg
        self.instance = instance
        self.rate_hz = cfg.rate_hz
        self.period_ns = int(round(1e9 / cfg.rate_hz))
        self._faults: list[FaultCase] = list(faults)
        self._binder = StreamBinder("SimpleGnssReceiver")
        self._pos: MeasurementChain | None = None
        self._vel: MeasurementChain | None = None
        self._t_on: int | None = None
        self._last_t: int | None = None
        self._hold: dict[str, Any] | None = None
        fs = cfg.rate_hz
        sq = np.sqrt(fs)
        self._pos_cfg = ChainConfig.ideal(
            "position", 3,
            bias_gm_sigma=cfg.position_gm_sigma_m, bias_gm_tau_s=(cfg.position_gm_tau_s,) * 3,
            noise_density=tuple(np.asarray(cfg.position_white_sigma_m) / sq),
        )
        self._vel_cfg = ChainConfig.ideal(
            "velocity", 3,
            bias_gm_sigma=cfg.velocity_gm_sigma_mps, bias_gm_tau_s=(cfg.velocity_gm_tau_s,) * 3,
            noise_density=tuple(np.asarray(cfg.velocity_white_sigma_mps) / sq),
        )

    def set_faults(self, faults: Sequence[FaultCase]) -> None:
        self._faults = list(faults)
        if self._pos is not None and self._vel is not None:
            self._update_chain_faults()

    def _update_chain_faults(self) -> None:
        assert self._pos is not None and self._vel is not None
        for chain in (self._pos, self._vel):
            attach_faults(chain, self._faults, self.instance)

    def _bind(self, rng: np.random.Generator) -> None:
        if self._binder.bind(rng):
            pos_rng, vel_rng = rng.spawn(2)
            self._pos = MeasurementChain(self._pos_cfg, self.rate_hz, pos_rng)
            self._vel = MeasurementChain(self._vel_cfg, self.rate_hz, vel_rng)
            self._update_chain_faults()

    def measure(self, truth: Any, t_ns: ArrayLike, rng: np.random.Generator) -> GnssSample:
        self._bind(rng)
        assert self._pos is not None and self._vel is not None
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        n = t.shape[0]
        if n == 0:
            raise SensorError("t_ns: give at least one solution time")
        if np.any(np.diff(t) != self.period_ns) or (self._last_t is not None and t[0] - self._last_t != self.period_ns):
            raise SensorError(f"t_ns: solution times must be {self.period_ns} ns apart (rate {self.rate_hz} Hz)")
        self._last_t = int(t[-1])
        if self._t_on is None:
            self._t_on = int(t[0])
        cfg = self.cfg
        lat_ns = int(round(cfg.latency_s * 1e9))
        td = np.maximum(t - lat_ns, truth.t_ns[0])
        tr = truth.interp(td)
        pos = self._pos.run(tr.pos_ned_m, t)
        vel = self._vel.run(tr.vel_ned_mps, t)
        eff = _receiver_effects(self._faults, self.instance, t)
        acquired = t >= self._t_on + int(round(cfg.acquisition_time_s * 1e9))
        lla_clean = self._lla(tr, pos.clean - tr.pos_ned_m)
        # without position faults the faulted chain output is the clean array: its LLA too
        lla_faulted = lla_clean.copy() if pos.faulted is pos.clean else self._lla(tr, pos.faulted - tr.pos_ned_m)
        clean = self._solution(lla_clean, vel.clean, acquired, None, track=False)
        faulted = self._solution(lla_faulted, vel.faulted, acquired, eff, track=True)
        valid = pos.valid & vel.valid
        labels = Labels.merge([pos.labels, vel.labels, self._receiver_labels(t)])
        return GnssSample(t, clean, faulted, valid, labels, self.fidelity, self.receiver_filter)

    def _receiver_labels(self, t: NDArray[np.int64]) -> Labels:
        mine = [f for f in self._faults if getattr(f, "layer", "") == "receiver" and f.target == self.instance]
        if not mine:
            return Labels.none(t.shape[0])
        return Labels(tuple(f.label() for f in mine), tuple(f.mode for f in mine),
                      np.array([f.active(t) for f in mine], dtype=bool))

    @staticmethod
    def _lla(tr: Any, err_ned: FloatArray) -> FloatArray:
        """The true position offset by ``err_ned (N, 3)`` (flat earth about each true position) ``(N, 3)``."""
        lla = np.empty((err_ned.shape[0], 3))
        for i in range(err_ned.shape[0]):
            lla[i] = ned_to_lla(err_ned[i], (tr.lat_deg[i], tr.lon_deg[i], tr.alt_m[i]))
        return lla

    def _solution(self, lla: FloatArray, vel: FloatArray, acquired: NDArray[np.bool_],
                  eff: ReceiverEffects | None, track: bool) -> GnssSolution:
        """The solution from its LLA ``(N, 3)`` (changed in place: LSBs, NaN without a fix) and velocity."""
        cfg = self.cfg
        n = lla.shape[0]
        used = np.full(n, cfg.satellites_used, dtype=float)
        visible = np.full(n, cfg.satellites_visible, dtype=float)
        frozen = np.zeros(n, dtype=bool)
        if eff is not None:
            # satellites dropped by sat_loss (count or fraction) or all of them in a PLL loss
            visible = np.asarray(eff.n_visible_after(np.full(n, cfg.satellites_visible)), dtype=float).reshape(n)
            used = np.minimum(used, visible)
            frozen = np.asarray(eff.frozen, dtype=bool).reshape(n)
        min_sats = max(cfg.min_satellites, 4)
        fix = np.where(used >= min_sats, FIX_3D, np.where(used >= 3, FIX_2D, FIX_NONE)).astype(np.uint8)
        fix = np.where(acquired, fix, FIX_NONE).astype(np.uint8)
        used = np.where(acquired, used, 0.0)
        grow = np.sqrt(cfg.satellites_used / np.maximum(used, 1.0)) if cfg.satellites_used > 0 else np.ones(n)
        nofix = fix == FIX_NONE
        vel = vel.copy()
        if cfg.lat_lon_lsb_deg > 0:
            lla[:, :2] = np.rint(lla[:, :2] / cfg.lat_lon_lsb_deg) * cfg.lat_lon_lsb_deg
        if cfg.alt_lsb_m > 0:
            lla[:, 2] = np.rint(lla[:, 2] / cfg.alt_lsb_m) * cfg.alt_lsb_m
        if cfg.vel_lsb_mps > 0:
            vel = np.rint(vel / cfg.vel_lsb_mps) * cfg.vel_lsb_mps
        lla[nofix] = np.nan
        vel[nofix] = np.nan
        h_acc = np.where(nofix, np.inf, cfg.h_acc_m * grow)
        v_acc = np.where(nofix, np.inf, cfg.v_acc_m * grow)
        s_acc = np.where(nofix, np.inf, cfg.s_acc_mps * grow)
        dops = {name: np.where(nofix, 99.99, getattr(cfg, name) * grow) for name in ("gdop", "pdop", "hdop", "vdop", "tdop")}
        empty_f = np.zeros((n, 0))
        sol = GnssSolution(
            lat_deg=lla[:, 0], lon_deg=lla[:, 1], alt_m=lla[:, 2], vel_ned_mps=vel, fix_type=fix,
            satellites_used=used.astype(np.uint8), satellites_visible=visible.astype(np.uint8),
            h_acc_m=h_acc, v_acc_m=v_acc, s_acc_mps=s_acc, clock_bias_s=np.zeros(n),
            sv_prn=np.zeros((n, 0), dtype=np.uint8), sv_elevation_deg=empty_f, sv_azimuth_deg=empty_f.copy(),
            sv_cn0_dbhz=empty_f.copy(), sv_used=np.zeros((n, 0), dtype=bool), sv_healthy=np.zeros((n, 0), dtype=bool),
            **dops,
        )
        if not track:
            return sol
        if frozen.any():
            sol = self._freeze(sol, frozen)
        elif n:
            self._hold = {f.name: getattr(sol, f.name)[-1].copy() for f in fields(sol)}
        return sol

    def _freeze(self, sol: GnssSolution, frozen: NDArray[np.bool_]) -> GnssSolution:
        """Repeat the last unfrozen solution over frozen samples (state carried across batches)."""
        out = {f.name: getattr(sol, f.name).copy() for f in fields(sol)}
        hold = self._hold
        for i in range(len(sol)):
            if frozen[i] and hold is not None:
                for name, v in hold.items():
                    out[name][i] = v
            else:
                hold = {name: out[name][i].copy() for name in out}
        self._hold = hold
        return GnssSolution(**out)
