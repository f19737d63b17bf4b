"""The constellation receiver behind the one GNSS receiver interface (``hil_sensors.models.gnss``).

:func:`make_receiver` is what ``make_gnss_receiver`` calls for ``fidelity: constellation``: it
parses the chip file's ``constellation:`` mapping (:mod:`.config`; a relative almanac path is
looked up next to the chip file, then in ``config/gnss``) and wraps :class:`ConstellationReceiver`
as a ``GnssReceiver``. The chip file's common keys apply: ``rate`` (the solution grid),
``latency`` (truth is sampled ``latency`` before each solution time), ``acquisition_time`` (the
time to first fix when the block does not set ``time_to_first_fix_s``) and the NAV-PVT LSBs.

Conventions shared with the simple fidelity: without a fix the position and velocity are NaN and
the accuracies infinite; a DOP without a solution geometry is 99.99. The per-satellite arrays
have one slot per almanac satellite, the satellites in view first (by PRN), empty slots PRN 0.
Measurement faults on the ``position`` (NED offset) and ``velocity`` quantities act on the
faulted solution as eq. 26 puts them: ``u* = scale * truth + noise_gain * (solution - truth) +
bias + extra_noise``, then ``post``. The campaign's start epoch is set with
:meth:`ConstellationGnssReceiver.set_start_epoch` before the first call (or given as
``constellation.start_epoch``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.chain import FaultsLike, Labels, fault_labels, measurement_faults
from hil_sensors.models.config import GnssConfig
from hil_sensors.models.gnss import GnssSample, GnssSolution
from hil_sensors.models.gnss_constellation.config import ConstellationConfig, parse_constellation_config
from hil_sensors.models.gnss_constellation.geometry import ecef_to_enu_matrix, ecef_to_lla, lla_to_ecef
from hil_sensors.models.gnss_constellation.receiver import (
    ConstellationOutput,
    ConstellationReceiver,
    ReceiverSolution,
)

__all__ = ["DOP_UNDEFINED", "ConstellationGnssReceiver", "make_receiver"]

DOP_UNDEFINED = 99.99


class ConstellationGnssReceiver:
    """``GnssReceiver`` of the constellation fidelity (see the module docstring)."""

    fidelity = "constellation"

    def __init__(self, gnss_cfg: GnssConfig, constellation: ConstellationConfig, instance: str = "gnss0",
                 faults: Sequence[FaultCase] = ()) -> None:
        self.gnss_cfg = gnss_cfg
        self.constellation = constellation
        self.instance = instance
        self.rate_hz = float(gnss_cfg.rate_hz)
        self.period_ns = int(round(1e9 / self.rate_hz))
        self._faults: list[FaultCase] = list(faults)
        self._core: ConstellationReceiver | None = None
        self._last_t: int | None = None
        self._pos_faults: FaultsLike | None = None
        self._vel_faults: FaultsLike | None = None
        self.last_output: ConstellationOutput | None = None
        self._refresh_measurement_faults()

    @property
    def receiver_filter(self) -> str:
        return self.constellation.filter

    @property
    def ttff_s(self) -> float:
        return np.nan if self._core is None else self._core.ttff_s

    def set_start_epoch(self, epoch: str | float) -> None:
        """Start epoch of the campaign (GPS-time string, ``...Z`` for UTC, or GPS seconds)."""
        if self._core is not None:
            raise SensorError("start_epoch: can only be set before the first measure() call")
        self.constellation = self.constellation.with_start_epoch(epoch)

    def set_faults(self, faults: Sequence[FaultCase]) -> None:
        self._faults = list(faults)
        if self._core is not None:
            self._core.set_faults(self._faults)
        self._refresh_measurement_faults()

    def _refresh_measurement_faults(self) -> None:
        for attr, quantity in (("_pos_faults", "position"), ("_vel_faults", "velocity")):
            cur = getattr(self, attr)
            if cur is not None and hasattr(cur, "set_faults"):
                cur.set_faults(self._faults)
            else:
                setattr(self, attr, measurement_faults(self._faults, self.instance, quantity, 3))

    def measure(self, truth: Any, t_ns: ArrayLike, rng: np.random.Generator) -> GnssSample:
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        if t.shape[0] == 0:
            raise SensorError("t_ns: give at least one solution time")
        if np.any(np.diff(t) != self.period_ns) or (self._last_t is not None and t[0] - self._last_t != self.period_ns):
            raise SensorError(f"t_ns: solution times must be {self.period_ns} ns apart (rate {self.rate_hz} Hz)")
        if self._core is None:
            self._core = ConstellationReceiver(self.constellation, self.instance, self._faults)
        lat_ns = int(round(float(self.gnss_cfg.latency_s) * 1e9))
        td = np.maximum(t - lat_ns, truth.t_ns[0])
        out = self._core.process(truth, t, rng, truth_t_ns=td)
        self._last_t = int(t[-1])
        self.last_output = out
        clean = self._solution(out, out.clean)
        faulted = self._solution(out, out.faulted)
        valid = np.ones(t.shape[0], dtype=bool)
        parts = [self._receiver_labels(out)]
        if self._pos_faults is not None or self._vel_faults is not None:
            faulted, valid, meas_labels = self._measurement_faults(t, truth.interp(td), faulted)
            parts = meas_labels + parts
        labels = Labels.merge(parts)
        return GnssSample(t, clean, faulted, valid, labels, self.fidelity, self.receiver_filter)

    # ------------------------------------------------------------------ conversion
    def _solution(self, out: ConstellationOutput, sol: ReceiverSolution) -> GnssSolution:
        g = self.gnss_cfg
        n, s = sol.sv_visible.shape
        order = np.argsort(~sol.sv_visible, axis=1, kind="stable")  # visible first, PRN order kept
        rows = np.arange(n)[:, None]
        vis_sorted = sol.sv_visible[rows, order]
        prn = np.where(vis_sorted, out.prn[order], 0).astype(np.uint8)

        def slot(a: NDArray[Any], fill: Any) -> NDArray[Any]:
            return np.where(vis_sorted, a[rows, order], fill)

        lat, lon, alt = sol.lat_deg.copy(), sol.lon_deg.copy(), sol.alt_m.copy()
        vel = sol.vel_ned_mps.copy()
        if g.lat_lon_lsb_deg > 0:
            lat = np.rint(lat / g.lat_lon_lsb_deg) * g.lat_lon_lsb_deg
            lon = np.rint(lon / g.lat_lon_lsb_deg) * g.lat_lon_lsb_deg
        if g.alt_lsb_m > 0:
            alt = np.rint(alt / g.alt_lsb_m) * g.alt_lsb_m
        if g.vel_lsb_mps > 0:
            vel = np.rint(vel / g.vel_lsb_mps) * g.vel_lsb_mps
        dops = {k: np.where(np.isfinite(getattr(sol, k)), getattr(sol, k), DOP_UNDEFINED)
                for k in ("gdop", "pdop", "hdop", "vdop", "tdop")}
        return GnssSolution(
            lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned_mps=vel, fix_type=sol.fix_type.astype(np.uint8),
            satellites_used=np.minimum(sol.satellites_used, 255).astype(np.uint8),
            satellites_visible=np.minimum(sol.satellites_visible, 255).astype(np.uint8),
            h_acc_m=sol.h_acc_m, v_acc_m=sol.v_acc_m, s_acc_mps=sol.s_acc_mps,
            clock_bias_s=np.where(np.isfinite(sol.clock_bias_s), sol.clock_bias_s, 0.0),
            sv_prn=prn,
            sv_elevation_deg=slot(out.sv_elevation_deg, 0.0),
            sv_azimuth_deg=slot(out.sv_azimuth_deg, 0.0),
            sv_cn0_dbhz=slot(out.sv_cn0_dbhz, 0.0),
            sv_used=slot(sol.sv_used, False).astype(bool),
            sv_healthy=slot(np.broadcast_to(out.healthy, (n, s)), False).astype(bool),
            **dops,
        )

    def _receiver_labels(self, out: ConstellationOutput) -> Labels:
        if not out.fault_ids:
            return Labels.none(len(out))
        by_id = {f.label(): f.mode for f in self._faults if getattr(f, "layer", "") == "receiver"}
        return Labels(out.fault_ids, tuple(by_id.get(i, "") for i in out.fault_ids), out.fault_active)

    def _measurement_faults(self, t: NDArray[np.int64], tr: Any, sol: GnssSolution
                            ) -> tuple[GnssSolution, NDArray[np.bool_], list[Labels]]:
        """Eq. 26 on the faulted solution: position as a NED offset, velocity in NED."""
        n = t.shape[0]
        truth_ecef = lla_to_ecef(tr.lat_deg, tr.lon_deg, tr.alt_m)
        r_enu = ecef_to_enu_matrix(tr.lat_deg, tr.lon_deg)
        sol_ecef = lla_to_ecef(sol.lat_deg, sol.lon_deg, sol.alt_m)
        e_enu = np.einsum("tij,tj->ti", r_enu, sol_ecef - truth_ecef)
        e_ned = np.stack([e_enu[:, 1], e_enu[:, 0], -e_enu[:, 2]], axis=-1)
        valid = np.ones(n, dtype=bool)
        labels: list[Labels] = []
        lat, lon, alt, vel = sol.lat_deg, sol.lon_deg, sol.alt_m, sol.vel_ned_mps
        if self._pos_faults is not None:
            x = np.asarray(tr.pos_ned_m, float)
            pre = self._pos_faults.pre(t)
            u_star = pre.scale * x + pre.noise_gain * e_ned + pre.bias + pre.extra_noise
            u, v = self._pos_faults.post(t, u_star)
            off_ned = np.asarray(u, float) - x
            off_enu = np.stack([off_ned[:, 1], off_ned[:, 0], -off_ned[:, 2]], axis=-1)
            lat, lon, alt = ecef_to_lla(truth_ecef + np.einsum("tji,tj->ti", r_enu, off_enu))
            valid &= np.asarray(v, bool).reshape(n)
            labels.append(fault_labels(self._pos_faults, t))
        if self._vel_faults is not None:
            x = np.asarray(tr.vel_ned_mps, float)
            pre = self._vel_faults.pre(t)
            u_star = pre.scale * x + pre.noise_gain * (sol.vel_ned_mps - x) + pre.bias + pre.extra_noise
            u, v = self._vel_faults.post(t, u_star)
            vel = np.asarray(u, float)
            valid &= np.asarray(v, bool).reshape(n)
            labels.append(fault_labels(self._vel_faults, t))
        nofix = sol.fix_type == 0
        lat, lon, alt = (np.where(nofix, np.nan, a) for a in (lat, lon, alt))
        vel = np.where(nofix[:, None], np.nan, vel)
        return dataclasses.replace(sol, lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned_mps=vel), valid, labels


def make_receiver(cfg: GnssConfig, instance: str = "gnss0",
                  faults: Sequence[FaultCase] = ()) -> ConstellationGnssReceiver:
    """The constellation receiver of a GNSS chip config (``hil_sensors.models.config.GnssConfig``)."""
    block = dict(getattr(cfg, "constellation", {}) or {})
    if "time_to_first_fix_s" not in block and float(getattr(cfg, "acquisition_time_s", 0.0)) > 0:
        block["time_to_first_fix_s"] = float(cfg.acquisition_time_s)
    path = str(getattr(cfg, "path", "<memory>"))
    base = Path(path).parent if path and not path.startswith("<") else None
    const = parse_constellation_config(block, source=path, base_dir=base,
                                       marks=getattr(cfg, "constellation_marks", None))
    return ConstellationGnssReceiver(cfg, const, instance, faults)
