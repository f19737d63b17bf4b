"""GNSS simple fidelity (eq. 16-17): latency, rate, fix acquisition, Gauss-Markov error,
receiver faults, one interface for both fidelities, batch == per-solution."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hil_dynamics.models.environment import lla_to_ned
from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.config import ideal_config, load_chip
from hil_sensors.models.gnss import (
    FIX_3D,
    FIX_NONE,
    GnssReceiver,
    GnssSample,
    SimpleGnssReceiver,
)
from hil_sensors.models.gnss_receivers import make_gnss_receiver
from hil_sensors.models.synthetic import circle_truth, static_truth


@pytest.fixture(scope="module")
def chip():
    return load_chip("ublox_m8n")


def _times(rx, t_end_ns, t0=0):
    return np.arange(t0, t_end_ns + 1, rx.period_ns)


def test_simple_receiver_implements_the_receiver_interface(chip):
    rx = make_gnss_receiver(chip)
    assert isinstance(rx, GnssReceiver) and isinstance(rx, SimpleGnssReceiver)
    assert rx.fidelity == "simple"


def test_constellation_fidelity_is_built_by_the_constellation_package(chip, monkeypatch):
    from hil_sensors.models import gnss_receivers

    made = {}

    def make_receiver(cfg, instance, faults):
        made["args"] = (cfg.fidelity, instance, tuple(faults))
        return SimpleGnssReceiver(cfg, instance, faults)

    monkeypatch.setattr(gnss_receivers, "make_receiver", make_receiver)
    make_gnss_receiver(replace(chip, fidelity="constellation"), "gnss1")
    assert made["args"] == ("constellation", "gnss1", ())


def test_noiseless_twin_reproduces_truth_position_and_velocity(chip):
    truth = circle_truth(4.0)
    rx = SimpleGnssReceiver(ideal_config(chip))
    t = _times(rx, truth.t_ns[-1])
    s = rx.measure(truth, t, np.random.default_rng(0))
    tr = truth.interp(t)
    assert np.allclose(s.clean.lat_deg, tr.lat_deg, atol=1e-12)
    assert np.allclose(s.clean.lon_deg, tr.lon_deg, atol=1e-12)
    assert np.allclose(s.clean.alt_m, tr.alt_m, atol=1e-9)
    assert np.allclose(s.clean.vel_ned_mps, tr.vel_ned_mps, atol=1e-12)
    assert np.all(s.clean.fix_type == FIX_3D)


def test_latency_reports_the_truth_of_latency_seconds_ago(chip):
    truth = circle_truth(4.0)
    cfg = replace(ideal_config(chip), latency_s=0.2)
    rx = SimpleGnssReceiver(cfg)
    t = _times(rx, truth.t_ns[-1], t0=1_000_000_000)
    s = rx.measure(truth, t, np.random.default_rng(0))
    tr = truth.interp(t - 200_000_000)
    assert np.allclose(s.clean.vel_ned_mps, tr.vel_ned_mps, atol=1e-12)


def test_no_fix_until_the_acquisition_time_after_power_on(chip):
    truth = static_truth(5.0, rate_hz=100.0)
    cfg = replace(ideal_config(chip), acquisition_time_s=2.0)
    rx = SimpleGnssReceiver(cfg)
    t = _times(rx, truth.t_ns[-1])
    s = rx.measure(truth, t, np.random.default_rng(0))
    before = t < 2_000_000_000
    assert np.all(s.clean.fix_type[before] == FIX_NONE) and np.all(np.isnan(s.clean.lat_deg[before]))
    assert np.all(s.clean.fix_type[~before] == FIX_3D)


def test_position_error_is_gauss_markov_with_the_configured_sigma_and_time_constant(chip):
    truth = static_truth(4000.0, rate_hz=10.0)
    cfg = replace(ideal_config(chip), position_gm_sigma_m=(2.0, 2.0, 3.0), position_gm_tau_s=20.0)
    rx = SimpleGnssReceiver(cfg)
    t = _times(rx, truth.t_ns[-1])
    s = rx.measure(truth, t, np.random.default_rng(5))
    lla = np.stack([s.clean.lat_deg, s.clean.lon_deg, s.clean.alt_m], axis=1)
    home = (truth.lat_deg[0], truth.lon_deg[0], truth.alt_m[0])
    err = lla_to_ned(lla, home)
    assert err.std(axis=0) == pytest.approx([2.0, 2.0, 3.0], rel=0.1)
    lag = int(20.0 * rx.rate_hz)
    x = err[:, 0] - err[:, 0].mean()
    assert np.dot(x[:-lag], x[lag:]) / np.dot(x, x) == pytest.approx(np.exp(-1), abs=0.1)


def test_rate_is_enforced_by_the_solution_grid(chip):
    truth = static_truth(2.0)
    rx = SimpleGnssReceiver(chip)
    with pytest.raises(SensorError, match="200000000 ns apart"):
        rx.measure(truth, [0, 100_000_000], np.random.default_rng(0))


def _faults():
    return [
        FaultCase(fault_id="freeze", target="gnss0", layer="receiver", mode="filter_freeze", onset_s=3.0, duration_s=1.0),
        FaultCase(fault_id="sats", target="gnss0", layer="receiver", mode="sat_loss", magnitude=12, onset_s=5.0, duration_s=1.0),
        FaultCase(fault_id="pos", target="gnss0", quantity="position", mode="bias", magnitude=15.0, onset_s=7.0, duration_s=1.0),
    ]


def test_receiver_and_measurement_faults_act_only_in_their_windows(chip):
    truth = circle_truth(9.0)
    cfg = replace(chip, acquisition_time_s=0.0)
    rx = SimpleGnssReceiver(cfg, "gnss0", _faults())
    t = _times(rx, truth.t_ns[-1])
    s = rx.measure(truth, t, np.random.default_rng(1))
    ts = t * 1e-9
    frozen = (ts >= 3.0) & (ts < 4.0)
    held = int(np.flatnonzero(frozen)[0]) - 1
    assert np.all(s.faulted.lat_deg[frozen] == s.faulted.lat_deg[held])
    assert not np.all(s.clean.lat_deg[frozen] == s.clean.lat_deg[held])
    lost = (ts >= 5.0) & (ts < 6.0)
    assert np.all(s.faulted.satellites_visible[lost] == chip.satellites_visible - 12)
    assert np.all(s.faulted.fix_type[lost] == FIX_3D)  # 4 left: still 3D
    biased = (ts >= 7.0) & (ts < 8.0)
    home = (s.clean.lat_deg[biased][0], s.clean.lon_deg[biased][0], s.clean.alt_m[biased][0])
    shift = lla_to_ned([s.faulted.lat_deg[biased][0], s.faulted.lon_deg[biased][0], s.faulted.alt_m[biased][0]], home)
    assert np.allclose(shift, 15.0, atol=0.01)
    quiet = ~(frozen | lost | biased)
    assert np.array_equal(s.faulted.lat_deg[quiet], s.clean.lat_deg[quiet])
    assert set(s.labels.fault_ids) == {"freeze", "sats", "pos"}


def test_pll_loss_drops_the_fix(chip):
    truth = static_truth(3.0)
    faults = [FaultCase(fault_id="pll", target="gnss0", layer="receiver", mode="pll_loss", onset_s=1.0, duration_s=1.0)]
    rx = SimpleGnssReceiver(replace(chip, acquisition_time_s=0.0), "gnss0", faults)
    t = _times(rx, truth.t_ns[-1])
    s = rx.measure(truth, t, np.random.default_rng(1))
    ts = t * 1e-9
    lost = (ts >= 1.0) & (ts < 2.0)
    assert np.all(s.faulted.fix_type[lost] == FIX_NONE) and np.all(s.faulted.satellites_used[lost] == 0)
    assert np.all(s.faulted.fix_type[~lost] == FIX_3D)


def test_solution_by_solution_equals_whole_flight(chip):
    truth = circle_truth(9.0)
    rx = SimpleGnssReceiver(chip, "gnss0", _faults())
    t = _times(rx, truth.t_ns[-1])
    whole = rx.measure(truth, t, np.random.default_rng(2))
    rx2 = SimpleGnssReceiver(chip, "gnss0", _faults())
    rng = np.random.default_rng(2)
    parts = []
    for tk in t:
        i = int(np.searchsorted(truth.t_ns, tk))
        parts.append(rx2.measure(truth.slice(max(0, i - 200), i + 1), [tk], rng))
    each = GnssSample.concat(parts)
    for which in ("clean", "faulted"):
        for name in ("lat_deg", "lon_deg", "alt_m", "vel_ned_mps", "fix_type", "satellites_used", "h_acc_m"):
            assert np.array_equal(getattr(getattr(whole, which), name), getattr(getattr(each, which), name),
                                  equal_nan=name not in ("fix_type", "satellites_used")), (which, name)
    assert whole.labels.equals(each.labels)


def test_reported_outputs_are_quantised_to_nav_pvt_units(chip):
    truth = circle_truth(3.0)
    rx = SimpleGnssReceiver(replace(chip, acquisition_time_s=0.0))
    s = rx.measure(truth, _times(rx, truth.t_ns[-1]), np.random.default_rng(3))
    assert np.allclose(s.faulted.lat_deg * 1e7, np.rint(s.faulted.lat_deg * 1e7), atol=1e-3)
    assert np.allclose(s.faulted.vel_ned_mps * 1e3, np.rint(s.faulted.vel_ned_mps * 1e3), atol=1e-6)
