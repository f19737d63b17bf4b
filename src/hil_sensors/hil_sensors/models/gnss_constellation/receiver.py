"""The GNSS receiver at constellation fidelity: truth in, receiver solutions out.

One call of :meth:`ConstellationReceiver.process` handles a batch of T epochs (sample times
``t_ns``, sim ns from the campaign start; GPS time = start epoch + t). The pipeline, vectorised
over satellites and epochs except for the Kalman filters' time recursion:

1. truth interpolated at the epochs -> receiver ECEF position/velocity (WGS 84, ``alt_m`` taken as
   the ellipsoidal height);
2. satellites at transmission (IS-GPS-200 almanac orbit, Sagnac rotation) -> az/el/range, C/N0;
3. error sources, each switchable: receiver clock (oscillator model), satellite clock residual,
   orbit error (radial/along/cross, projected on the line of sight), troposphere (truth: zenith
   delays from the truth pressure/temperature and the configured humidity, Niell-mapped),
   ionosphere (truth: ``truth_scale`` x Klobuchar), multipath (elevation-dependent Gauss-Markov),
   code tracking noise (DLL jitter from C/N0), Doppler noise; the receiver subtracts its own
   troposphere model (ISA pressure/temperature, model humidity) and the broadcast Klobuchar
   (``corrections``; a switched-off effect is neither simulated nor corrected);
4. visibility: elevation above the mask (constant or by azimuth; a ``mask_angle`` fault replaces
   it), minus the satellites a ``sat_loss`` fault drops, none during ``pll_loss``; a satellite is
   used once healthy (unless ``use_unhealthy``) and tracked continuously for ``reacquisition_s``,
   and not before ``time_to_first_fix_s`` after power-on (the first call);
5. the navigation solver (WLS / EKF / UKF); during ``filter_freeze`` it gets no updates and its
   output is propagated (fix type dead reckoning, 0 satellites used, DOP undefined);
6. DOPs of the satellites used, accuracy estimates from the solver covariance (ENU).

Faults act only through what the receiver sees (geometry, tracking, updates), never by adding
noise. The clean twin runs the same measurements (same noise draws) through a second solver
without faults, so ``clean`` and ``faulted`` differ only where a fault acts.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_dynamics.models.environment import isa
from hil_faults.models.fault import FaultCase
from hil_faults.models.receiver import receiver_effects  # the faults package owns the semantics
from hil_sensors.errors import SensorError
from hil_sensors.models.gnss_constellation.atmosphere import (
    klobuchar_delay_m,
    niell_dry,
    niell_wet,
    zenith_hydrostatic_delay_m,
    zenith_wet_delay_m,
)
from hil_sensors.models.gnss_constellation.config import ConstellationConfig
from hil_sensors.models.gnss_constellation.error_sources import (
    GaussMarkov,
    ReceiverClock,
    cn0_dbhz,
    dll_sigma_m,
    doppler_sigma_mps,
    multipath_sigma_m,
)
from hil_sensors.models.gnss_constellation.geometry import (
    Dops,
    az_el,
    dops,
    ecef_to_enu_matrix,
    ecef_to_lla,
    lla_to_ecef,
)
from hil_sensors.models.gnss_constellation.orbits import transmit_states
from hil_sensors.models.gnss_constellation.solvers import Epochs, Solution, make_solver
from hil_sensors.models.gnss_constellation.timebase import C_MPS, gps_seconds_to_datetime
from hil_sensors.models.stream import StreamBinder

__all__ = ["ConstellationOutput", "ConstellationReceiver", "ReceiverSolution"]


@dataclass(frozen=True, eq=False)
class ReceiverSolution:
    """What a receiver reports at T epochs (one of ``clean`` / ``faulted``)."""

    lat_deg: NDArray[np.float64]  # (T,) NaN before the first fix
    lon_deg: NDArray[np.float64]
    alt_m: NDArray[np.float64]
    vel_ned_mps: NDArray[np.float64]  # (T, 3)
    fix_type: NDArray[np.uint8]  # (T,) 0 none, 1 dead reckoning, 2 2D, 3 3D
    satellites_visible: NDArray[np.int64]  # (T,)
    satellites_used: NDArray[np.int64]  # (T,)
    gdop: NDArray[np.float64]  # (T,) NaN when no solution geometry
    pdop: NDArray[np.float64]
    hdop: NDArray[np.float64]
    vdop: NDArray[np.float64]
    tdop: NDArray[np.float64]
    h_acc_m: NDArray[np.float64]  # (T,) 1 sigma
    v_acc_m: NDArray[np.float64]
    s_acc_mps: NDArray[np.float64]
    clock_bias_s: NDArray[np.float64]  # (T,) estimated receiver clock bias
    clock_drift_sps: NDArray[np.float64]
    sv_visible: NDArray[np.bool_]  # (T, S) in view and tracked
    sv_used: NDArray[np.bool_]  # (T, S) in the solution

    @property
    def has_fix(self) -> NDArray[np.bool_]:
        """(T,) a 2D or 3D fix."""
        return np.asarray(self.fix_type >= 2)


@dataclass(frozen=True, eq=False)
class ConstellationOutput:
    """One batch of T epochs over the S almanac satellites."""

    t_ns: NDArray[np.int64]  # (T,)
    t_gps_s: NDArray[np.float64]  # (T,)
    prn: NDArray[np.int64]  # (S,)
    healthy: NDArray[np.bool_]  # (S,)
    sv_elevation_deg: NDArray[np.float64]  # (T, S)
    sv_azimuth_deg: NDArray[np.float64]  # (T, S)
    sv_cn0_dbhz: NDArray[np.float64]  # (T, S)
    tropo_delay_m: NDArray[np.float64]  # (T, S) true slant troposphere delay
    iono_delay_m: NDArray[np.float64]  # (T, S) true slant ionosphere delay
    pseudorange_error_m: NDArray[np.float64]  # (T, S) corrected pseudorange - geometric range - c b
    true_clock_bias_s: NDArray[np.float64]  # (T,)
    clean: ReceiverSolution
    faulted: ReceiverSolution
    fault_ids: tuple[str, ...]  # receiver faults of this target
    fault_active: NDArray[np.bool_]  # (F, T)
    ttff_s: float  # time to first fix of the faulted receiver since power-on, NaN if none yet
    filter: str

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass
class _Tracker:
    """Per-satellite continuous-tracking start times, carried across batches."""

    n_sat: int
    start_s: NDArray[np.float64] = field(init=False)
    prev_visible: NDArray[np.bool_] = field(init=False)

    def __post_init__(self) -> None:
        self.start_s = np.full(self.n_sat, np.nan)
        self.prev_visible = np.zeros(self.n_sat, dtype=bool)

    def lock_age_s(self, t_s: NDArray[np.float64], visible: NDArray[np.bool_]) -> NDArray[np.float64]:
        """(T, S) seconds each satellite has been tracked without a break (-inf when not visible)."""
        prev = np.concatenate([self.prev_visible[None], visible[:-1]], axis=0)
        rising = visible & ~prev
        start = np.where(rising, t_s[:, None], -np.inf)
        start = np.concatenate([np.where(np.isnan(self.start_s), -np.inf, self.start_s)[None], start], axis=0)
        start = np.maximum.accumulate(start, axis=0)[1:]
        age = np.where(visible, t_s[:, None] - start, -np.inf)
        if visible.shape[0]:
            self.start_s = np.where(visible[-1], start[-1], np.nan)
            self.prev_visible = visible[-1].copy()
        return age


class ConstellationReceiver:
    """GNSS receiver simulated from the satellites (see the module doc for the pipeline).

    ``target``: the sensor instance name the receiver faults address (e.g. ``gnss0``).
    State carried between calls: oscillator, error processes, tracking, solver; the first call
    is the power-on.
    """

    def __init__(self, config: ConstellationConfig, target: str = "gnss0",
                 faults: Iterable[FaultCase] = ()) -> None:
        self.cfg = config
        self.target = target
        alm = config.almanac
        self.n_sat = len(alm)
        self._faults: tuple[FaultCase, ...] = tuple(faults)
        self._clock = ReceiverClock(config.receiver_clock.h0, config.receiver_clock.h_2,
                                    config.receiver_clock.bias0_sigma_s, config.receiver_clock.drift0_sigma_sps,
                                    config.receiver_clock.enabled)
        s = self.n_sat
        self._sat_clock = GaussMarkov((s,), config.satellite_clock.sigma_m, config.satellite_clock.tau_s,
                                      config.satellite_clock.enabled)
        self._orbit = GaussMarkov((s, 3), np.asarray(config.orbit.sigma_rac_m), config.orbit.tau_s,
                                  config.orbit.enabled)
        self._multipath = GaussMarkov((s,), 1.0, config.multipath.tau_s, config.multipath.enabled)
        self._solver_faulted = make_solver(config.filter, config.filter_params)
        self._solver_clean = make_solver(config.filter, config.filter_params)
        self._track_faulted = _Tracker(s)
        self._track_clean = _Tracker(s)
        self._t_on_s: float | None = None
        self._last_t_ns: int | None = None
        self._ttff_s = np.nan
        self._doy = _day_of_year(config.start_epoch_gps_s)
        self._floor: dict[str, NDArray[np.float64]] = {}
        self._binder = StreamBinder("ConstellationReceiver")
        self._streams: dict[str, np.random.Generator] = {}

    # ------------------------------------------------------------------ faults
    def set_faults(self, faults: Iterable[FaultCase]) -> None:
        """Swap the fault list live (``hil_faults`` FaultCase objects; others' targets are ignored)."""
        self._faults = tuple(faults)

    @property
    def ttff_s(self) -> float:
        """Time to first fix since power-on [s] (NaN until the first fix)."""
        return float(self._ttff_s)

    @property
    def filter(self) -> str:
        return self.cfg.filter

    # ------------------------------------------------------------------ main entry
    def process(self, truth: Any, t_ns: ArrayLike, rng: np.random.Generator,
                truth_t_ns: ArrayLike | None = None) -> ConstellationOutput:
        """Receiver output at the epochs ``t_ns (T,)`` (strictly increasing, after earlier calls).

        ``rng``: the same Generator on every call; each error source draws from its own stream
        spawned from it on the first call, so batch-by-batch calls equal one call. ``truth_t_ns``:
        where to sample the truth (default ``t_ns``; the receiver latency shifts it).
        """
        if self._binder.bind(rng):
            names = ("clock", "sat_clock", "orbit", "multipath", "code", "doppler")
            self._streams = dict(zip(names, rng.spawn(len(names)), strict=True))
        st = self._streams
        t_ns_arr = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        n = t_ns_arr.shape[0]
        if n == 0:
            raise SensorError("t_ns: at least one sample time is needed")
        if np.any(np.diff(t_ns_arr) <= 0):
            raise SensorError("t_ns: sample times must increase strictly")
        if self._last_t_ns is not None and t_ns_arr[0] <= self._last_t_ns:
            raise SensorError(f"t_ns: {int(t_ns_arr[0])} is not after the previous batch ({self._last_t_ns})")
        cfg = self.cfg
        alm = cfg.almanac
        tr = truth.interp(t_ns_arr if truth_t_ns is None else np.asarray(truth_t_ns, dtype=np.int64))
        t_rel_s = t_ns_arr.astype(np.float64) * 1e-9
        t_gps = cfg.start_epoch_gps_s + t_rel_s
        if self._t_on_s is None:
            self._t_on_s = float(t_rel_s[0])
        prev_s = float(self._last_t_ns) * 1e-9 if self._last_t_ns is not None else t_rel_s[0]
        dt_s = np.diff(np.concatenate([[prev_s], t_rel_s]))
        self._last_t_ns = int(t_ns_arr[-1])

        # 1. receiver truth in ECEF
        lat, lon, alt = np.asarray(tr.lat_deg), np.asarray(tr.lon_deg), np.asarray(tr.alt_m)
        rx = lla_to_ecef(lat, lon, alt)
        r_enu = ecef_to_enu_matrix(lat, lon)  # (T, 3, 3) rows e, n, u
        vel_ned = np.asarray(tr.vel_ned_mps)
        vel_enu = np.stack([vel_ned[:, 1], vel_ned[:, 0], -vel_ned[:, 2]], axis=-1)
        rx_vel = np.einsum("tji,tj->ti", r_enu, vel_enu)

        # 2. satellites and geometry
        sat = transmit_states(alm, t_gps, rx)
        az, el, rng_geo, los_enu = az_el(rx, sat.pos_ecef_m, r_enu)
        los_ecef = (sat.pos_ecef_m - rx[:, None, :]) / rng_geo[..., None]
        cc = cfg.code_noise
        cn0 = cn0_dbhz(el, cc.cn0_zenith_dbhz, cc.cn0_horizon_dbhz)

        # 3. error sources (truth) and the receiver's corrections
        bias_s, drift_sps = self._clock.step(dt_s, st["clock"])
        sat_clk_m = self._sat_clock.step(dt_s, st["sat_clock"])
        orbit_rac = self._orbit.step(dt_s, st["orbit"])  # (T, S, 3)
        orbit_m = _project_rac(orbit_rac, sat.pos_ecef_m, sat.vel_ecef_mps, los_ecef)
        mp_unit = self._multipath.step(dt_s, st["multipath"])
        mp = cfg.multipath
        mp_m = mp_unit * multipath_sigma_m(el, mp.zenith_m, mp.low_m, mp.scale_deg) if mp.enabled else 0.0 * el
        el_c = np.maximum(el, np.radians(0.5))  # below-horizon slots never used; keep the maps finite
        z_code = st["code"].standard_normal(el.shape)
        z_dopp = st["doppler"].standard_normal(el.shape)
        code_sig = dll_sigma_m(cn0, cc.dll_bandwidth_hz, cc.correlator_spacing_chips, cc.integration_s)
        code_m = z_code * code_sig if cc.enabled else 0.0 * el
        dc = cfg.doppler
        dopp_sig = doppler_sigma_mps(cn0, dc.sigma_hz, dc.ref_cn0_dbhz)
        dopp_mps = z_dopp * dopp_sig if dc.enabled else 0.0 * el
        lat_c, alt_c = lat[:, None], alt[:, None]
        m_dry = niell_dry(el_c, lat_c, alt_c, self._doy)
        m_wet = niell_wet(el_c, lat_c)
        tropo_true = np.zeros_like(el)
        tropo_model = np.zeros_like(el)
        tc = cfg.troposphere
        p_isa, t_isa_k = _isa_pressure_temp(alt)
        if tc.enabled:
            zhd = zenith_hydrostatic_delay_m(np.asarray(tr.ambient_pressure_pa), lat, alt)
            zwd = zenith_wet_delay_m(np.asarray(tr.ambient_temp_degc), tc.relative_humidity)
            tropo_true = zhd[:, None] * m_dry + zwd[:, None] * m_wet
        if cfg.correct_troposphere and tc.enabled:  # a switched-off effect is neither simulated nor corrected
            zhd_m = zenith_hydrostatic_delay_m(p_isa, lat, alt)
            zwd_m = zenith_wet_delay_m(t_isa_k - 273.15, tc.model_relative_humidity)
            tropo_model = zhd_m[:, None] * m_dry + zwd_m[:, None] * m_wet
        ic = cfg.ionosphere
        klob = klobuchar_delay_m(lat_c, lon[:, None], az, el_c, t_gps[:, None], ic.alpha, ic.beta)
        iono_true = ic.truth_scale * klob if ic.enabled else np.zeros_like(el)
        iono_model = klob if (cfg.correct_ionosphere and ic.enabled) else np.zeros_like(el)
        clock_m = C_MPS * bias_s
        pr_err = orbit_m - sat_clk_m + tropo_true - tropo_model + iono_true - iono_model + mp_m + code_m
        pr = rng_geo + clock_m[:, None] + pr_err
        rr_geo = np.einsum("tsi,tsi->ts", los_ecef, sat.vel_ecef_mps - rx_vel[:, None, :])
        rr = rr_geo + C_MPS * drift_sps[:, None] + dopp_mps
        wc = cfg.weighting
        sin_el = np.sin(el_c)
        sigma_pr = np.sqrt(wc.sigma_zenith_m**2 + (wc.sigma_elevation_m / sin_el) ** 2
                           + (code_sig if cc.enabled else 0.0) ** 2)
        sigma_rr = np.sqrt(wc.sigma_rr_mps**2 + (dopp_sig if dc.enabled else 0.0) ** 2)
        sigma_corr = np.sqrt(wc.sigma_zenith_m**2 + (wc.sigma_elevation_m / sin_el) ** 2)

        # 4. visibility, faults, tracking
        az_deg, el_deg = np.degrees(az), np.degrees(el)
        mask_nom = cfg.mask.elevation_rad(az)
        healthy = alm.healthy
        ok_health = np.ones_like(healthy) if cfg.use_unhealthy else healthy
        powered_s = t_rel_s - self._t_on_s
        vis_clean = el >= mask_nom
        fault_ids, fault_active, vis_f, frozen = self._apply_faults(t_ns_arr, az_deg, el, mask_nom, vis_clean)
        solutions = []
        for key, vis, tracker, solver, upd in (
                ("clean", vis_clean, self._track_clean, self._solver_clean, np.ones(n, bool)),
                ("faulted", vis_f, self._track_faulted, self._solver_faulted, ~frozen)):
            age = tracker.lock_age_s(t_rel_s, vis)
            used = vis & ok_health[None, :] & (age >= cfg.reacquisition_s - 1e-9)
            used &= (powered_s >= cfg.time_to_first_fix_s - 1e-9)[:, None]
            ep = Epochs(t_s=t_rel_s, sat_pos_m=sat.pos_ecef_m, sat_vel_mps=sat.vel_ecef_mps, pr_m=pr, rr_mps=rr,
                        sigma_pr_m=np.broadcast_to(sigma_pr, pr.shape), sigma_rr_mps=np.broadcast_to(sigma_rr, pr.shape),
                        used=used, update=upd)
            sol = solver.solve(ep)
            solutions.append(self._report(key, sol, vis, used, upd, los_enu, sigma_corr))
        clean, faulted = solutions
        if np.isnan(self._ttff_s):
            first = np.flatnonzero(faulted.has_fix)
            if first.size:
                self._ttff_s = float(t_rel_s[first[0]] - self._t_on_s)
        return ConstellationOutput(
            t_ns=t_ns_arr, t_gps_s=t_gps, prn=alm.prn.copy(), healthy=healthy.copy(),
            sv_elevation_deg=el_deg, sv_azimuth_deg=az_deg, sv_cn0_dbhz=cn0,
            tropo_delay_m=tropo_true, iono_delay_m=iono_true, pseudorange_error_m=pr_err,
            true_clock_bias_s=bias_s, clean=clean, faulted=faulted, fault_ids=fault_ids,
            fault_active=fault_active, ttff_s=self.ttff_s, filter=cfg.filter,
        )

    # ------------------------------------------------------------------ helpers
    def _apply_faults(self, t_ns: NDArray[np.int64], az_deg: NDArray[np.float64], el: NDArray[np.float64],
                      mask_nom: NDArray[np.float64], vis_clean: NDArray[np.bool_]
                      ) -> tuple[tuple[str, ...], NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]:
        n = t_ns.shape[0]
        if not self._faults:
            return (), np.zeros((0, n), bool), vis_clean.copy(), np.zeros(n, bool)
        eff = receiver_effects(self._faults, self.target, t_ns)
        mask_f = eff.mask_for_azimuth(az_deg)  # (T, S) deg, NaN = unchanged
        mask = np.where(np.isnan(mask_f), mask_nom, np.radians(mask_f))
        vis = el >= mask
        need = np.flatnonzero(eff.n_dropped(vis.sum(axis=1)) > 0)
        for k in need:
            cols = np.flatnonzero(vis[k])
            drop = eff.dropped_prns(self.cfg.almanac.prn[cols], int(t_ns[k]))
            vis[k, cols[drop]] = False
        vis &= ~eff.pll_loss[:, None]
        ids = tuple(f.label() for f in eff.faults)
        active = (np.stack([np.asarray(f.active(t_ns), bool) for f in eff.faults])
                  if eff.faults else np.zeros((0, n), bool))
        return ids, active, vis, np.asarray(eff.frozen, bool)

    def _accuracy_floor(self, key: str, los_enu: NDArray[np.float64], in_solution: NDArray[np.bool_],
                        sigma_corr: NDArray[np.float64]) -> NDArray[np.float64]:
        """(T, 3) ENU variances of the time-correlated pseudorange errors a Kalman filter cannot average.

        ``(G^T W G)^-1`` of the satellites in the solution with the receiver's elevation error model;
        held over epochs without a solution geometry (dead reckoning adds its own growth in P).
        """
        n = los_enu.shape[0]
        g = np.concatenate([-los_enu, np.ones(los_enu.shape[:-1] + (1,))], axis=-1)
        w = np.where(in_solution, 1.0 / sigma_corr**2, 0.0)
        normal = np.einsum("tsi,ts,tsj->tij", g, w, g)
        ok = in_solution.sum(axis=1) >= 4
        var = np.full((n, 3), np.nan)
        if np.any(ok):
            var[ok] = np.diagonal(np.linalg.inv(normal[ok]), axis1=1, axis2=2)[:, :3]
        prev = self._floor.get(key, np.zeros(3))
        for k in range(n):
            if ok[k]:
                prev = var[k]
            else:
                var[k] = prev
        self._floor[key] = prev
        return var

    def _report(self, key: str, sol: Solution, vis: NDArray[np.bool_], used: NDArray[np.bool_],
                upd: NDArray[np.bool_], los_enu: NDArray[np.float64], sigma_corr: NDArray[np.float64]
                ) -> ReceiverSolution:
        n = sol.pos_ecef_m.shape[0]
        in_solution = used & upd[:, None] & (sol.n_used > 0)[:, None]
        d: Dops = dops(los_enu, in_solution)
        floor = (self._accuracy_floor(key, los_enu, in_solution, sigma_corr) if self.cfg.filter != "wls"
                 else np.zeros((n, 3)))
        pos = sol.pos_ecef_m
        ok = np.all(np.isfinite(pos), axis=1)
        lat = np.full(n, np.nan)
        lon = np.full(n, np.nan)
        alt = np.full(n, np.nan)
        vel_ned = np.full((n, 3), np.nan)
        h_acc = np.full(n, np.nan)
        v_acc = np.full(n, np.nan)
        if np.any(ok):
            la, lo, al = ecef_to_lla(pos[ok])
            lat[ok], lon[ok], alt[ok] = la, lo, al
            r = ecef_to_enu_matrix(la, lo)
            v_enu = np.einsum("tij,tj->ti", r, sol.vel_ecef_mps[ok])
            vel_ned[ok] = np.stack([v_enu[:, 1], v_enu[:, 0], -v_enu[:, 2]], axis=-1)
            c_enu = np.einsum("tij,tjk,tlk->til", r, sol.cov_pos_m2[ok], r)
            fl = floor[ok]
            h_acc[ok] = np.sqrt(np.maximum(c_enu[:, 0, 0] + c_enu[:, 1, 1] + fl[:, 0] + fl[:, 1], 0.0))
            v_acc[ok] = np.sqrt(np.maximum(c_enu[:, 2, 2] + fl[:, 2], 0.0))
        s_acc = np.sqrt(np.maximum(np.trace(sol.cov_vel_m2ps2, axis1=1, axis2=2), 0.0))
        none = sol.fix_mode == 0  # no fix: no position, unbounded accuracy
        lat[none] = lon[none] = alt[none] = np.nan
        vel_ned[none] = np.nan
        h_acc[none] = v_acc[none] = s_acc[none] = np.inf
        return ReceiverSolution(
            lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned_mps=vel_ned, fix_type=sol.fix_mode.astype(np.uint8),
            satellites_visible=vis.sum(axis=1).astype(np.int64), satellites_used=in_solution.sum(axis=1).astype(np.int64),
            gdop=d.gdop, pdop=d.pdop, hdop=d.hdop, vdop=d.vdop, tdop=d.tdop,
            h_acc_m=h_acc, v_acc_m=v_acc, s_acc_mps=s_acc,
            clock_bias_s=sol.clock_bias_m / C_MPS, clock_drift_sps=sol.clock_drift_mps / C_MPS,
            sv_visible=vis, sv_used=in_solution,
        )


def _project_rac(rac: NDArray[np.float64], pos: NDArray[np.float64], vel: NDArray[np.float64],
                 los_ecef: NDArray[np.float64]) -> NDArray[np.float64]:
    """Range error ``(T, S)`` of orbit errors given in radial/along/cross components."""
    radial = pos / np.linalg.norm(pos, axis=-1, keepdims=True)
    cross = np.cross(pos, vel)
    cross /= np.linalg.norm(cross, axis=-1, keepdims=True)
    along = np.cross(cross, radial)
    err = rac[..., 0:1] * radial + rac[..., 1:2] * along + rac[..., 2:3] * cross
    # the receiver uses the broadcast position; the signal comes from the true one
    return np.asarray(np.einsum("tsi,tsi->ts", err, los_ecef))


def _isa_pressure_temp(alt_m: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ISA pressure [Pa] and temperature [K] (hil_dynamics' model, the receiver's standard atmosphere)."""
    p, t_k, _ = isa(alt_m)
    return np.asarray(p, float), np.asarray(t_k, float)


def _day_of_year(t_gps_s: float) -> float:
    d = gps_seconds_to_datetime(t_gps_s)
    start = d.replace(month=1, day=1, hour=0, minute=0, second=0, microsecond=0)
    return (d - start).total_seconds() / 86400.0 + 1.0

