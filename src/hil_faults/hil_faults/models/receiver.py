"""GNSS receiver faults (ADAHRS paper Table 3), read by both GNSS fidelities.

``receiver_effects(faults, target, t_ns)`` evaluates the receiver-layer faults of one GNSS instance:

- ``filter_freeze`` (KF fault): the receiver's navigation filter stops updating -> ``frozen``;
- ``pll_loss`` (PLL fault): zero satellites in view -> ``pll_loss``;
- ``sat_loss`` (satellite fault): ``magnitude`` satellites (rounded; or param ``fraction`` of the
  visible ones) dropped -> ``sat_loss_count``/``sat_loss_fraction``; the constellation fidelity asks
  ``dropped_prns(visible_prns, t_ns)`` which ones: visible PRNs ranked by a hash of the earliest
  active sat_loss fault's seed (re-drawn every ``reshuffle_s`` if set), the lowest ranks dropped,
  so the choice is deterministic, stable while the visible set changes and consistent with
  ``n_visible_after``;
- ``mask_angle``: elevation mask set to ``magnitude`` degrees -> ``mask_angle_deg`` (NaN =
  unchanged) when the fault covers every azimuth; a sector (params az_min_deg..az_max_deg, wrapping)
  shows in ``mask_for_azimuth``. Overlapping mask faults: the later onset wins.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.models import profile
from hil_faults.models.fault import FaultCase

__all__ = ["RECEIVER_MODES", "ReceiverEffects", "receiver_effects"]

RECEIVER_MODES: tuple[str, ...] = ("filter_freeze", "pll_loss", "sat_loss", "mask_angle")


def _full_sky(f: FaultCase) -> bool:
    return abs(f.param("az_max_deg") - f.param("az_min_deg")) >= 360.0


@dataclass(frozen=True)
class ReceiverEffects:
    """Receiver fault effects at N sample times."""

    t_ns: NDArray[np.int64]  # (N,)
    frozen: NDArray[np.bool_]  # (N,) navigation filter not updating
    pll_loss: NDArray[np.bool_]  # (N,) no satellite tracked
    sat_loss_count: NDArray[np.int64]  # (N,) satellites dropped by count
    sat_loss_fraction: NDArray[np.float64]  # (N,) fraction dropped, 1 - prod(1 - f_i)
    mask_angle_deg: NDArray[np.float64]  # (N,) full-sky elevation mask, NaN = unchanged
    faults: tuple[FaultCase, ...] = ()  # the receiver faults of the target, onset order

    def n_dropped(self, n_visible: ArrayLike) -> NDArray[np.int64]:
        """Satellites dropped per sample for n_visible (N,) (all of them during PLL loss)."""
        nv = np.broadcast_to(np.asarray(n_visible, dtype=np.int64), self.t_ns.shape)
        by_frac = np.ceil(self.sat_loss_fraction * nv - 1e-9).astype(np.int64)
        d = np.minimum(self.sat_loss_count + by_frac, nv)
        return np.where(self.pll_loss, nv, d)

    def n_visible_after(self, n_visible: ArrayLike) -> NDArray[np.int64]:
        """Satellites left per sample (the simple fidelity's satellite count)."""
        nv = np.broadcast_to(np.asarray(n_visible, dtype=np.int64), self.t_ns.shape)
        return nv - self.n_dropped(nv)

    def dropped_prns(self, visible_prns: ArrayLike, t_ns: int) -> NDArray[np.bool_]:
        """(M,) bool: which of the visible PRNs are dropped at t_ns (one time)."""
        prns = np.asarray(visible_prns, dtype=np.int64).reshape(-1)
        m = prns.shape[0]
        eff = receiver_effects(self.faults, None, [t_ns])
        n_drop = int(eff.n_dropped([m])[0])
        if n_drop == 0 or m == 0:
            return np.zeros(m, dtype=bool)
        if n_drop >= m:
            return np.ones(m, dtype=bool)
        t = np.array([int(t_ns)], dtype=np.int64)
        first = next(f for f in self.faults if f.mode == "sat_loss" and f.active(t)[0])
        period_ns = int(round(first.param("reshuffle_s") * 1e9))
        block = 0 if period_ns == 0 else max(int(t_ns) - first.onset_ns, 0) // period_ns
        key = profile.stream_key(first.seed, "sat_loss", first.target, first.onset_ns)
        rank = profile.hash_u64(key, [block], prns.astype(np.uint64))[0]
        order = np.lexsort((prns, rank))
        out = np.zeros(m, dtype=bool)
        out[order[:n_drop]] = True
        return out

    def mask_for_azimuth(self, azimuth_deg: ArrayLike) -> NDArray[np.float64]:
        """(N, M) elevation mask [deg] for satellites at azimuth_deg (M,) or (N, M); NaN = unchanged."""
        az = np.asarray(azimuth_deg, dtype=np.float64)
        n = self.t_ns.shape[0]
        az2 = np.broadcast_to(az, (n, az.shape[-1])) if az.ndim else np.full((n, 1), float(az))
        out = np.full(az2.shape, np.nan)
        for f in self.faults:
            if f.mode != "mask_angle":
                continue
            a = f.active(self.t_ns)
            if not a.any():
                continue
            val = f.value(self.t_ns)
            if _full_sky(f):
                inside = np.ones(az2.shape, dtype=bool)
            else:
                lo, hi = f.param("az_min_deg") % 360.0, f.param("az_max_deg") % 360.0
                a_w = az2 % 360.0
                inside = (a_w >= lo) & (a_w <= hi) if lo <= hi else (a_w >= lo) | (a_w <= hi)
            hit = inside & a[:, None]
            out = np.where(hit, val[:, None], out)
        return out


def receiver_effects(faults: Iterable[FaultCase], target: str | None, t_ns: ArrayLike) -> ReceiverEffects:
    """Receiver effects of the faults aimed at ``target`` (None = all given) at t_ns (N,)."""
    t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
    mine = sorted((f for f in faults if f.layer == "receiver" and f.mode in RECEIVER_MODES
                   and (target is None or f.target == target)), key=lambda f: (f.onset_ns, f.label()))
    n = t.shape[0]
    frozen = np.zeros(n, dtype=bool)
    pll = np.zeros(n, dtype=bool)
    count = np.zeros(n, dtype=np.int64)
    keep_frac = np.ones(n)
    mask = np.full(n, math.nan)
    for f in mine:
        a = f.active(t)
        if not a.any():
            continue
        if f.mode == "filter_freeze":
            frozen |= a
        elif f.mode == "pll_loss":
            pll |= a
        elif f.mode == "sat_loss":
            if "fraction" in f.params:
                frac = np.clip(f.params["fraction"] * f.envelope(t), 0.0, 1.0)
                keep_frac *= np.where(a, 1.0 - frac, 1.0)
            else:
                count += np.where(a, np.rint(np.abs(f.value(t))).astype(np.int64), 0)
        elif _full_sky(f):
            mask = np.where(a, f.value(t), mask)
    return ReceiverEffects(t, frozen, pll, count, 1.0 - keep_frac, mask, tuple(mine))
