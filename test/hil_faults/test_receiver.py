"""GNSS receiver faults (ADAHRS Table 3)."""

from __future__ import annotations

import numpy as np

from hil_faults.models.fault import FaultCase
from hil_faults.models.receiver import receiver_effects

S = 1_000_000_000
T = np.arange(0, 200, dtype=np.int64) * S


def rx(mode: str, onset: float, duration: float, magnitude: float = 0.0, **kw: object) -> FaultCase:
    return FaultCase(fault_id=mode, target="gnss0", layer="receiver", mode=mode, magnitude=magnitude,
                     onset_s=onset, duration_s=duration, seed=5, **kw).validate()  # type: ignore[arg-type]


def test_table_4_schedule_windows():
    faults = [rx("pll_loss", 16, 30), rx("sat_loss", 60, 30, 4.0), rx("filter_freeze", 100, 30)]
    e = receiver_effects(faults, "gnss0", T)
    assert np.flatnonzero(e.pll_loss).tolist() == list(range(16, 46))
    assert np.flatnonzero(e.sat_loss_count == 4).tolist() == list(range(60, 90))
    assert np.flatnonzero(e.frozen).tolist() == list(range(100, 130))
    assert np.isnan(e.mask_angle_deg).all()


def test_other_targets_are_ignored():
    e = receiver_effects([rx("pll_loss", 0, 0)], "gnss1", T)
    assert not e.pll_loss.any()


def test_pll_loss_leaves_zero_satellites():
    e = receiver_effects([rx("pll_loss", 16, 30)], "gnss0", T)
    assert e.n_visible_after(10)[20] == 0 and e.n_visible_after(10)[50] == 10
    assert e.dropped_prns(np.arange(1, 11), 20 * S).all()


def test_satellite_loss_by_count_and_by_fraction():
    e = receiver_effects([rx("sat_loss", 60, 30, 3.0)], "gnss0", T)
    assert e.n_visible_after(9)[70] == 6
    e = receiver_effects([rx("sat_loss", 60, 30, params={"fraction": 0.5})], "gnss0", T)
    assert e.n_visible_after(9)[70] == 4 and e.n_visible_after(9)[10] == 9


def test_dropped_prns_are_deterministic_and_stable_as_the_visible_set_changes():
    f = rx("sat_loss", 60, 30, 3.0)
    e = receiver_effects([f], "gnss0", T)
    prns = np.array([2, 5, 7, 12, 15, 20, 24, 29])
    d1 = e.dropped_prns(prns, 70 * S)
    assert d1.sum() == 3
    np.testing.assert_array_equal(d1, e.dropped_prns(prns, 80 * S))
    np.testing.assert_array_equal(d1, receiver_effects([f], "gnss0", T[:5]).dropped_prns(prns, 70 * S))
    # a satellite that was kept stays kept when one of the dropped ones sets
    gone = prns[d1][0]
    still = prns[prns != gone]
    d2 = e.dropped_prns(still, 70 * S)
    assert set(still[d2]) >= set(prns[d1]) - {gone}
    other_seed = receiver_effects([f.replace(seed=6)], "gnss0", T).dropped_prns(prns, 70 * S)
    assert d1.sum() == other_seed.sum()
    assert not e.dropped_prns(prns, 50 * S).any()


def test_reshuffle_redraws_the_dropped_set():
    f = rx("sat_loss", 0, 0, 4.0, params={"reshuffle_s": 10.0})
    e = receiver_effects([f], "gnss0", T)
    prns = np.arange(1, 33)
    sets = {tuple(np.flatnonzero(e.dropped_prns(prns, k * 10 * S))) for k in range(10)}
    assert len(sets) > 5


def test_mask_angle_full_sky_and_sector():
    full = rx("mask_angle", 10, 10, 30.0)
    sector = rx("mask_angle", 10, 10, 60.0, params={"az_min_deg": 350.0, "az_max_deg": 20.0})
    e = receiver_effects([full, sector], "gnss0", T)
    assert e.mask_angle_deg[15] == 30.0 and np.isnan(e.mask_angle_deg[5])
    m = e.mask_for_azimuth(np.array([0.0, 10.0, 90.0, 355.0]))
    np.testing.assert_array_equal(m[15], [60.0, 60.0, 30.0, 60.0])
    assert np.isnan(m[25]).all()
