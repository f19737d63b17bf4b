"""The constellation receiver: error budget, filters, fix logic, receiver faults, the GNSS interface."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.config import load_sensor_config
from hil_sensors.models.gnss import GnssReceiver, GnssSample
from hil_sensors.models.gnss_constellation.config import parse_constellation_config
from hil_sensors.models.gnss_constellation.error_sources import dll_sigma_m
from hil_sensors.models.gnss_constellation.geometry import ecef_to_enu_matrix, lla_to_ecef
from hil_sensors.models.gnss_constellation.receiver import ConstellationReceiver
from hil_sensors.models.gnss_constellation.scenario import level_flight_truth
from hil_sensors.models.gnss_receivers import make_gnss_receiver

ROOT = Path(__file__).resolve().parents[2]
EPOCH = "2018-02-11T09:00:00"
S = 1_000_000_000

UERE_RATIO_TOL = 0.15  # 600 independent epochs: the mean squared ratio is within ~6 % (1 sigma)


@pytest.fixture(scope="module")
def truth():
    return level_flight_truth(620.0, 10.0, speed_mps=40.0, turn_rate_dps=1.5)


def _cfg(**block):
    block.setdefault("start_epoch", EPOCH)
    return parse_constellation_config(block)


def _run(cfg, truth, t_ns, faults=(), seed=1):
    rx = ConstellationReceiver(cfg, "gnss0", faults)
    return rx, rx.process(truth, t_ns, np.random.default_rng(seed))


def _enu_error(sol, truth, t_ns):
    tr = truth.interp(t_ns)
    d = lla_to_ecef(sol.lat_deg, sol.lon_deg, sol.alt_m) - lla_to_ecef(tr.lat_deg, tr.lon_deg, tr.alt_m)
    return np.einsum("tij,tj->ti", ecef_to_enu_matrix(tr.lat_deg, tr.lon_deg), d)


def _fault(mode, onset, duration, **kw):
    return FaultCase(fault_id=f"f-{mode}", target="gnss0", layer="receiver", mode=mode, onset_s=onset,
                     duration_s=duration, **kw).validate()


# ----------------------------------------------------------------------------- error budget
def test_without_errors_every_filter_recovers_the_true_position(truth):
    t = np.arange(0, 30) * S
    for filt in ("wls", "ekf", "ukf"):
        _, out = _run(_cfg(errors="none", filter=filt), truth, t)
        assert np.all(out.pseudorange_error_m == 0.0)
        ok = out.faulted.fix_type == 3
        assert ok.sum() >= 25
        err = np.linalg.norm(_enu_error(out.faulted, truth, t)[ok], axis=1)
        # snapshot: exact; Kalman: the constant-velocity model lags a 1 m/s^2 turn by millimetres
        assert err.max() < (1e-3 if filt == "wls" else 0.05), filt


@pytest.mark.parametrize("source", ["satellite_clock", "orbit", "troposphere", "ionosphere", "multipath",
                                    "code_noise"])
def test_each_error_source_alone_perturbs_the_pseudoranges(truth, source):
    errors = {name: {"enabled": name == source} for name in
              ("receiver_clock", "satellite_clock", "orbit", "troposphere", "ionosphere", "multipath",
               "code_noise", "doppler")}
    _, out = _run(_cfg(errors=errors, filter="wls"), truth, np.arange(0, 10) * S)
    up = out.sv_elevation_deg > 5.0
    assert np.abs(out.pseudorange_error_m[up]).max() > 0.05


def test_clean_wls_error_is_consistent_with_uere_times_dop(truth):
    cn0 = 40.0
    sigma = float(dll_sigma_m(cn0, 1.0, 0.5, 0.02))
    errors = {name: {"enabled": False} for name in
              ("receiver_clock", "satellite_clock", "orbit", "troposphere", "ionosphere", "multipath", "doppler")}
    errors["code_noise"] = {"cn0_zenith_dbhz": cn0, "cn0_horizon_dbhz": cn0}
    cfg = _cfg(errors=errors, filter="wls", weighting={"sigma_zenith_m": 1e-6, "sigma_elevation_m": 0.0},
               time_to_first_fix_s=0.0, reacquisition_s=0.0)
    t = np.arange(0, 600) * S
    _, out = _run(cfg, truth, t, seed=11)
    sol = out.faulted
    assert np.all(sol.fix_type == 3)
    e = _enu_error(sol, truth, t)
    ratio_3d = np.mean(np.sum(e**2, axis=1) / (sigma * sol.pdop) ** 2)
    ratio_h = np.mean(np.sum(e[:, :2] ** 2, axis=1) / (sigma * sol.hdop) ** 2)
    assert ratio_3d == pytest.approx(1.0, abs=UERE_RATIO_TOL)
    assert ratio_h == pytest.approx(1.0, abs=UERE_RATIO_TOL)
    # with equal weights the reported accuracy is exactly UERE x DOP
    np.testing.assert_allclose(sol.h_acc_m, sigma * sol.hdop, rtol=1e-5)
    np.testing.assert_allclose(sol.v_acc_m, sigma * sol.vdop, rtol=1e-5)


def test_with_all_error_sources_the_errors_match_the_reported_accuracy(truth):
    t = np.arange(0, 300) * S
    for filt in ("wls", "ekf"):
        _, out = _run(_cfg(filter=filt), truth, t, seed=4)
        sol = out.faulted
        ok = sol.fix_type == 3
        e = _enu_error(sol, truth, t)[ok]
        eh = np.linalg.norm(e[:, :2], axis=1)
        assert np.mean(np.linalg.norm(e, axis=1)) < 8.0, filt
        assert np.mean(eh < 2.5 * sol.h_acc_m[ok]) > 0.8, filt
        assert np.all(sol.h_acc_m[ok] < 10.0)


def test_kalman_receivers_average_white_code_noise_better_than_wls(truth):
    errors = {name: {"enabled": False} for name in
              ("receiver_clock", "satellite_clock", "orbit", "troposphere", "ionosphere", "multipath")}
    t = np.arange(0, 200) * S
    rms = {}
    for filt in ("wls", "ekf", "ukf"):
        _, out = _run(_cfg(errors=errors, filter=filt), truth, t, seed=2)
        ok = out.faulted.fix_type == 3
        rms[filt] = np.sqrt(np.mean(np.sum(_enu_error(out.faulted, truth, t)[ok] ** 2, axis=1)))
    assert rms["ekf"] < 0.7 * rms["wls"] and rms["ukf"] < 0.7 * rms["wls"]
    assert rms["ukf"] == pytest.approx(rms["ekf"], rel=0.2)


def test_doppler_velocity_is_accurate_to_centimetres_per_second(truth):
    t = np.arange(0, 60) * S
    _, out = _run(_cfg(filter="wls"), truth, t)
    ok = out.faulted.fix_type == 3
    dv = out.faulted.vel_ned_mps[ok] - truth.interp(t).vel_ned_mps[ok]
    assert np.sqrt(np.mean(dv**2)) < 0.3


# ----------------------------------------------------------------------------- fix logic
def test_first_fix_comes_after_the_time_to_first_fix(truth):
    t = np.arange(0, 100) * S // 10
    rx, out = _run(_cfg(time_to_first_fix_s=4.0), truth, t)
    fix = out.faulted.fix_type
    before = t < 4 * S
    assert np.all(fix[before] == 0) and np.all(np.isnan(out.faulted.lat_deg[before]))
    assert np.all(np.isinf(out.faulted.h_acc_m[before]))
    assert np.all(fix[~before] == 3)
    assert rx.ttff_s == pytest.approx(4.0)


def test_no_3d_fix_under_four_satellites(truth):
    t = np.arange(0, 40) * S
    cfg = _cfg(filter="wls", reacquisition_s=0.0)
    _, clean = _run(cfg, truth, t)
    n_vis = clean.faulted.satellites_visible
    window = (t >= 20 * S) & (t < 30 * S)
    assert np.ptp(n_vis[window]) == 0, "pick a window with a constant sky"
    keep3 = [_fault("sat_loss", 20.0, 10.0, magnitude=float(n_vis[window][0] - 3), seed=3)]
    keep2 = [_fault("sat_loss", 20.0, 10.0, magnitude=float(n_vis[window][0] - 2), seed=3)]
    for filt in ("wls", "ekf", "ukf"):
        c = cfg.with_filter(filt)
        _, o3 = _run(c, truth, t, keep3)
        _, o2 = _run(c, truth, t, keep2)
        assert np.all(o3.faulted.satellites_used[window] == 3)
        assert np.all(o3.faulted.fix_type[window] == 2), filt
        assert np.all(o2.faulted.fix_type[window] == (1 if filt != "wls" else 0)), filt
        assert np.all(np.isnan(o2.faulted.pdop[window]))
        assert np.all(o3.faulted.fix_type[~window & (t >= 4 * S)] == 3)
    # the WLS 2D fix holds the height of the last 3D fix
    _, o3 = _run(cfg, truth, t, keep3)
    alt_err = o3.faulted.alt_m[window] - truth.interp(t[window]).alt_m
    assert np.abs(alt_err).max() < 30.0


# ----------------------------------------------------------------------------- receiver faults
WINDOWS = {"pll_loss": (10.0, 10.0), "sat_loss": (30.0, 10.0), "filter_freeze": (50.0, 10.0),
           "mask_angle": (70.0, 10.0)}


def _table3_faults():
    return [
        _fault("pll_loss", *WINDOWS["pll_loss"]),
        _fault("sat_loss", *WINDOWS["sat_loss"], magnitude=4.0, seed=7),
        _fault("filter_freeze", *WINDOWS["filter_freeze"]),
        _fault("mask_angle", *WINDOWS["mask_angle"], magnitude=35.0),
    ]


def _in(t_ns, mode):
    onset, dur = WINDOWS[mode]
    return (t_ns >= onset * S) & (t_ns < (onset + dur) * S)


@pytest.mark.parametrize("filt", ["wls", "ekf", "ukf"])
def test_each_receiver_fault_is_visible_exactly_in_its_window(truth, filt):
    t = np.arange(0, 90 * 5) * S // 5
    _, out = _run(_cfg(filter=filt, reacquisition_s=0.0), truth, t, _table3_faults())
    f, c = out.faulted, out.clean
    # labels
    assert out.fault_ids == ("f-pll_loss", "f-sat_loss", "f-filter_freeze", "f-mask_angle")
    for row, mode in zip(out.fault_active, WINDOWS, strict=True):
        assert np.array_equal(row, _in(t, mode)), mode
    # PLL loss: zero satellites in view, exactly in the window
    assert np.array_equal(f.satellites_visible == 0, _in(t, "pll_loss"))
    # satellite loss: four fewer in view, exactly in the window
    assert np.array_equal(f.satellites_visible == c.satellites_visible - 4, _in(t, "sat_loss"))
    # filter freeze: satellites still tracked but none used, dead reckoning, exactly in the window
    frozen = (f.satellites_used == 0) & (f.satellites_visible > 0) & (f.fix_type == 1)
    assert np.array_equal(frozen, _in(t, "filter_freeze"))
    # mask change: in view exactly the clean twin's satellites at 35 deg or higher, in the window
    w = _in(t, "mask_angle")
    high = c.sv_visible & (out.sv_elevation_deg >= 35.0)
    assert np.array_equal(f.sv_visible[w], high[w])
    assert np.all((c.sv_visible & ~high)[w].any(axis=1))  # the change had satellites to remove
    # outside the PLL, satellite and mask windows the faulted receiver sees the clean twin's sky
    quiet = ~(_in(t, "pll_loss") | _in(t, "sat_loss") | w)
    assert np.array_equal(f.sv_visible[quiet], c.sv_visible[quiet])
    assert not np.any(f.sv_visible & ~c.sv_visible)
    # the clean twin never sees a fault
    assert np.all(c.fix_type[t >= 4 * S] == 3)
    # consistency of the report
    assert np.array_equal(f.satellites_used, f.sv_used.sum(axis=1))
    assert np.array_equal(f.satellites_visible, f.sv_visible.sum(axis=1))
    assert np.array_equal(np.isfinite(f.pdop), f.satellites_used >= 4)
    assert np.array_equal(f.fix_type == 3, f.satellites_used >= 4)


def test_snapshot_receiver_equals_its_clean_twin_outside_the_fault_windows(truth):
    t = np.arange(0, 90 * 5) * S // 5
    _, out = _run(_cfg(filter="wls", reacquisition_s=0.0), truth, t, _table3_faults())
    outside = ~np.any(out.fault_active, axis=0)
    np.testing.assert_array_equal(out.faulted.lat_deg[outside], out.clean.lat_deg[outside])
    np.testing.assert_array_equal(out.faulted.pdop[outside], out.clean.pdop[outside])


def test_faults_act_through_geometry_dop_and_accuracy_grow(truth):
    t = np.arange(0, 90) * S
    _, out = _run(_cfg(filter="ekf"), truth, t, _table3_faults())
    f, c = out.faulted, out.clean
    for mode in ("sat_loss", "mask_angle"):
        w = _in(t, mode) & (f.satellites_used >= 4)
        assert w.sum() >= 5
        assert np.all(f.pdop[w] > c.pdop[w]), mode
        assert np.mean(f.h_acc_m[w]) > np.mean(c.h_acc_m[w]), mode
    # during PLL loss and freeze the Kalman receiver propagates and its accuracy estimate grows
    for mode in ("pll_loss", "filter_freeze"):
        w = np.flatnonzero(_in(t, mode))
        assert np.all(np.diff(f.h_acc_m[w]) > 0), mode


def test_after_the_window_satellites_are_used_again_after_reacquisition(truth):
    t = np.arange(0, 90 * 10) * S // 10
    _, out = _run(_cfg(filter="ekf", reacquisition_s=1.0), truth, t, _table3_faults())
    end = (WINDOWS["pll_loss"][0] + WINDOWS["pll_loss"][1]) * S
    f = out.faulted
    assert np.all(f.satellites_visible[t == end] > 0)
    assert np.all(f.satellites_used[(t >= end) & (t < end + S)] == 0)
    assert np.all(f.fix_type[(t >= end + S) & (t < end + 5 * S)] == 3)


def test_batch_by_batch_equals_one_call(truth):
    t = np.arange(0, 60) * S
    faults = _table3_faults()[:2]
    for filt in ("wls", "ekf"):
        cfg = _cfg(filter=filt)
        _, whole = _run(cfg, truth, t, faults, seed=5)
        rx = ConstellationReceiver(cfg, "gnss0", faults)
        rng = np.random.default_rng(5)
        parts = [rx.process(truth, t[i:i + 7], rng) for i in range(0, t.size, 7)]
        lat = np.concatenate([p.faulted.lat_deg for p in parts])
        np.testing.assert_allclose(lat, whole.faulted.lat_deg, rtol=0, atol=1e-10, equal_nan=True)
        assert np.array_equal(np.concatenate([p.faulted.fix_type for p in parts]), whole.faulted.fix_type)
        pr = np.concatenate([p.pseudorange_error_m for p in parts])
        np.testing.assert_allclose(pr, whole.pseudorange_error_m, rtol=0, atol=1e-9)


def test_same_seed_same_numbers_other_seed_other_numbers(truth):
    t = np.arange(0, 20) * S
    _, a = _run(_cfg(), truth, t, seed=3)
    _, b = _run(_cfg(), truth, t, seed=3)
    _, c = _run(_cfg(), truth, t, seed=4)
    np.testing.assert_array_equal(a.faulted.lat_deg, b.faulted.lat_deg)
    assert not np.allclose(a.pseudorange_error_m, c.pseudorange_error_m)


def test_bad_sample_times_are_refused(truth):
    rx = ConstellationReceiver(_cfg(), "gnss0")
    rng = np.random.default_rng(0)
    with pytest.raises(SensorError, match="increase strictly"):
        rx.process(truth, [2 * S, S], rng)
    rx.process(truth, [S, 2 * S], rng)
    with pytest.raises(SensorError, match="not after the previous batch"):
        rx.process(truth, [2 * S], rng)
    with pytest.raises(SensorError, match="same Generator"):
        rx.process(truth, [3 * S], np.random.default_rng(0))


# ----------------------------------------------------------------------------- GNSS interface
@pytest.fixture()
def chip():
    cfg = load_sensor_config(ROOT / "config" / "sensors" / "ublox_m8n.yaml")
    return dataclasses.replace(cfg, fidelity="constellation", rate_hz=5.0,
                               constellation={"start_epoch": EPOCH, "filter": "ukf"})


def test_fidelity_constellation_selects_this_receiver_behind_the_one_interface(chip, truth):
    rx = make_gnss_receiver(chip, "gnss0", [])
    assert isinstance(rx, GnssReceiver)
    assert rx.fidelity == "constellation" and rx.receiver_filter == "ukf" and rx.rate_hz == 5.0
    rng = np.random.default_rng(1)
    t = (np.arange(1, 51) * 200_000_000).astype(np.int64)
    s = GnssSample.concat([rx.measure(truth, t[:25], rng), rx.measure(truth, t[25:], rng)])
    f = s.faulted
    assert s.fidelity == "constellation" and s.receiver_filter == "ukf" and np.all(s.valid)
    n_alm = 31
    assert f.sv_prn.shape == (50, n_alm) and f.sv_prn.dtype == np.uint8
    assert f.satellites_visible.dtype == np.uint8
    # slots: the satellites in view first, by PRN, then empty (PRN 0)
    for k in (0, 30, 49):
        row = f.sv_prn[k]
        nv = int(f.satellites_visible[k])
        assert np.all(row[:nv] > 0) and np.all(np.diff(row[:nv].astype(int)) > 0) and np.all(row[nv:] == 0)
        assert f.sv_used[k].sum() == f.satellites_used[k]
    nofix = f.fix_type == 0
    assert nofix.any() and (~nofix).any()  # acquisition_time of the chip file (1 s) is the TTFF
    assert np.all(np.isnan(f.lat_deg[nofix])) and np.all(f.pdop[nofix] == 99.99)
    assert np.all(np.isinf(f.h_acc_m[nofix]))
    assert np.all(f.fix_type[t >= 1.2 * S] == 3)


def test_measurement_faults_on_position_shift_the_faulted_solution(chip, truth):
    jump = FaultCase(fault_id="jump", target="gnss0", quantity="position", mode="bias", magnitude=100.0,
                     axes_mask=1, onset_s=4.0, duration_s=2.0).validate()
    pll = _fault("pll_loss", 7.0, 1.0)
    rx = make_gnss_receiver(chip, "gnss0", [jump, pll])
    t = (np.arange(5, 50) * 200_000_000).astype(np.int64)
    s = rx.measure(truth, t, np.random.default_rng(2))
    on = (t >= 4 * S) & (t < 6 * S)
    dlat_m = (s.faulted.lat_deg - s.clean.lat_deg) * 111_132.0
    np.testing.assert_allclose(dlat_m[on], 100.0, atol=1.0)
    off = ((t < 4 * S) | ((t >= 6 * S) & (t < 7 * S))) & (s.faulted.fix_type == 3)
    assert off.sum() > 5 and np.all(np.abs(dlat_m[off]) < 1e-6)
    assert set(s.labels.fault_ids) == {"jump", "f-pll_loss"}
    k = int(np.flatnonzero(t == 7 * S)[0])
    assert s.labels.at(k) == (["f-pll_loss"], ["pll_loss"])


def test_start_epoch_is_a_campaign_parameter_set_before_the_first_call(chip, truth):
    rx = make_gnss_receiver(chip, "gnss0", [])
    rx.set_start_epoch("2018-02-12T06:00:00Z")  # type: ignore[attr-defined]
    rx.measure(truth, np.array([200_000_000]), np.random.default_rng(0))
    assert rx.last_output.t_gps_s[0] == pytest.approx(  # type: ignore[attr-defined]
        parse_constellation_config({}, start_epoch="2018-02-12T06:00:18").start_epoch_gps_s + 0.2)
    with pytest.raises(SensorError, match="before the first measure"):
        rx.set_start_epoch("2018-02-12T07:00:00")  # type: ignore[attr-defined]
    with pytest.raises(SensorError, match="200000000 ns apart"):
        rx.measure(truth, np.array([700_000_000]), np.random.default_rng(0))


def test_the_campaign_start_epoch_reaches_the_receiver_and_moves_the_sky(chip, truth):
    from hil_sensors.models.gnss_constellation.timebase import gps_seconds

    default = make_gnss_receiver(chip, "gnss0", [])
    later = make_gnss_receiver(chip, "gnss0", [], start_epoch_utc="2018-02-12T03:00:00Z")
    assert later.constellation.start_epoch_gps_s == pytest.approx(gps_seconds("2018-02-12T03:00:00Z"))
    assert later.constellation.start_epoch_gps_s != default.constellation.start_epoch_gps_s
    t = (np.arange(1, 11) * 200_000_000).astype(np.int64) + 2 * S
    a = default.measure(truth, t, np.random.default_rng(1)).faulted
    b = later.measure(truth, t, np.random.default_rng(1)).faulted
    assert not np.array_equal(a.sv_prn, b.sv_prn) or not np.allclose(a.sv_elevation_deg, b.sv_elevation_deg)
    with pytest.raises(SensorError, match="almanac"):
        make_gnss_receiver(chip, "gnss0", [], start_epoch_utc="2026-01-01T00:00:00Z")
