"""Barometer model: ISA pressure, eq. 15 wind disturbance, temperature reading, faults, batching."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hil_dynamics.models.environment import isa
from hil_faults.models.fault import FaultCase
from hil_sensors.models.baro import BaroModel, BaroSample, pressure_altitude_m, wind_altitude_error_m
from hil_sensors.models.config import ideal_config, load_chip
from hil_sensors.models.synthetic import circle_truth, static_truth


@pytest.fixture(scope="module")
def chip():
    return load_chip("ms5611")


def _times(model, truth):
    return np.arange(0, truth.t_ns[-1] + 1, model.period_ns)


def test_noiseless_twin_reads_the_isa_pressure_of_the_altitude(chip):
    truth = static_truth(0.5)
    m = BaroModel(ideal_config(chip))
    s = m.measure(truth, _times(m, truth), np.random.default_rng(0))
    p, _, _ = isa(truth.alt_m[0])
    assert np.allclose(s.pressure_pa_clean, p, rtol=0, atol=1e-9)


def test_isa_pressure_at_sea_level_and_1000_m_matches_the_table():
    p0, _, _ = isa(0.0)
    p1, _, _ = isa(1000.0)
    assert p0 == pytest.approx(101325.0, abs=0.5)
    assert p1 == pytest.approx(89874.6, abs=5.0)  # ISA table, 1000 m geopotential ~ 1000.16 m geometric


def test_wind_disturbance_in_pressure_equals_eq_15_in_altitude(chip):
    truth = circle_truth(2.0, speed_mps=8.0, wind_ned_mps=(0.0, 0.0, 0.0))
    cfg = replace(ideal_config(chip), dynamic_pressure_coefficient=1.0)
    m = BaroModel(cfg)
    t = _times(m, truth)
    s = m.measure(truth, t, np.random.default_rng(0))
    tr = truth.interp(t)
    v = np.linalg.norm(tr.airspeed_frd_mps, axis=1)
    q = 0.5 * tr.air_density_kgpm3 * v**2
    assert np.allclose(s.pressure_pa_clean, tr.ambient_pressure_pa - q, atol=1e-9)
    # eq. 15 is the same disturbance expressed as a pressure-altitude error
    alt_err = pressure_altitude_m(tr.ambient_pressure_pa) - pressure_altitude_m(s.pressure_pa_clean)
    assert np.allclose(alt_err, wind_altitude_error_m(tr.ambient_pressure_pa, tr.air_density_kgpm3, v), atol=1e-6)
    assert np.all(alt_err < 0)  # the disturbed port reads high


def test_pressure_and_temperature_are_quantised_and_clipped_to_the_chip(chip):
    truth = circle_truth(1.0)
    m = BaroModel(chip)
    s = m.measure(truth, _times(m, truth), np.random.default_rng(2))
    assert np.allclose(s.pressure_pa_faulted, np.rint(s.pressure_pa_faulted))
    assert np.allclose(s.temp_degc_faulted * 100, np.rint(s.temp_degc_faulted * 100), atol=1e-6)
    assert s.pressure_pa_faulted.std() > 1.0  # noise present


def test_sample_by_sample_equals_whole_flight_with_a_drift_fault(chip):
    faults = [FaultCase(fault_id="bd", target="baro0", mode="drift", magnitude=10.0, onset_s=0.3, duration_s=0.0)]
    truth = circle_truth(1.0)
    m = BaroModel(chip, "baro0", faults)
    t = _times(m, truth)
    whole = m.measure(truth, t, np.random.default_rng(9))
    m2 = BaroModel(chip, "baro0", faults)
    rng = np.random.default_rng(9)
    parts = []
    for tk in t:
        i = int(np.searchsorted(truth.t_ns, tk))
        parts.append(m2.measure(truth.slice(max(0, i - 1), i + 1), [tk], rng))
    each = BaroSample.concat(parts)
    for name in ("pressure_pa_clean", "pressure_pa_faulted", "temp_degc_clean", "temp_degc_faulted"):
        assert np.array_equal(getattr(whole, name), getattr(each, name)), name
    d = whole.pressure_pa_faulted - whole.pressure_pa_clean
    ts = t * 1e-9
    assert np.all(d[ts < 0.3] == 0.0)
    assert d[-1] == pytest.approx(10.0 * (ts[-1] - 0.3), abs=1.0)
    assert whole.labels.active[0, ts >= 0.3].all()
