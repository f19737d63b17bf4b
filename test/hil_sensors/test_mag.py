"""Magnetometer model: the field rotated to body (eq. 13), hard/soft iron, faults, batching."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.config import ChainConfig, ideal_config, load_chip
from hil_sensors.models.mag import MagModel, MagSample
from hil_sensors.models.synthetic import circle_truth, static_truth


@pytest.fixture(scope="module")
def chip():
    return load_chip("ist8310")


def _times(model, truth):
    return np.arange(0, truth.t_ns[-1] + 1, model.period_ns)


def test_noiseless_twin_reproduces_the_rotated_field_exactly(chip):
    truth = static_truth(1.0, rpy_rad=(0.0, 0.0, np.pi / 2))  # nose east
    m = MagModel(ideal_config(chip))
    s = m.measure(truth, _times(m, truth), np.random.default_rng(0))
    n, e, d = truth.mag_field_ned_t[0]
    # body x points east, body y points south: m_b = (E, -N, D)
    assert np.allclose(s.clean, [e, -n, d], atol=1e-18)
    assert np.array_equal(s.clean, s.faulted)


def test_hard_and_soft_iron_follow_eq_13(chip):
    truth = static_truth(0.2)
    soft = ((1.1, 0.05, 0.0), (0.05, 0.9, 0.0), (0.0, 0.0, 1.0))
    hard = (1e-6, -2e-6, 3e-6)
    cfg = replace(ideal_config(chip), mag=ChainConfig.ideal("mag", soft_iron=soft, bias_fixed=hard))
    m = MagModel(cfg)
    s = m.measure(truth, _times(m, truth), np.random.default_rng(0))
    expected = np.asarray(soft) @ truth.mag_field_ned_t[0] + np.asarray(hard)
    assert np.allclose(s.clean[0], expected, rtol=1e-12, atol=1e-18)


def test_output_is_quantised_to_the_16_bit_lsb(chip):
    truth = circle_truth(1.0)
    m = MagModel(chip)
    s = m.measure(truth, _times(m, truth), np.random.default_rng(1))
    k = s.faulted / (1e-4 / 1320)
    assert np.allclose(k, np.rint(k), atol=1e-6)


def test_sample_by_sample_equals_whole_flight_and_the_fault_acts_only_in_its_window(chip):
    faults = [FaultCase(fault_id="mb", target="mag0", mode="bias", magnitude=2e-5, onset_s=0.5, duration_s=0.5, axes_mask=1)]
    truth = circle_truth(2.0)
    m = MagModel(chip, "mag0", faults)
    t = _times(m, truth)
    whole = m.measure(truth, t, np.random.default_rng(4))
    m2 = MagModel(chip, "mag0", faults)
    rng = np.random.default_rng(4)
    parts = []
    for tk in t:
        i = int(np.searchsorted(truth.t_ns, tk))
        parts.append(m2.measure(truth.slice(max(0, i - 1), i + 1), [tk], rng))
    each = MagSample.concat(parts)
    assert np.array_equal(whole.clean, each.clean) and np.array_equal(whole.faulted, each.faulted)
    d = whole.faulted - whole.clean
    ts = t * 1e-9
    inside = (ts >= 0.5) & (ts < 1.0)
    assert np.allclose(d[inside, 0], 2e-5, atol=1e-7)
    assert np.all(d[~inside] == 0.0) and np.all(d[:, 1:] == 0.0)
    plain = MagModel(chip).measure(truth, t, np.random.default_rng(4))
    assert np.array_equal(plain.clean, whole.clean)


def test_sample_times_off_the_grid_are_refused(chip):
    truth = static_truth(1.0)
    m = MagModel(chip)
    with pytest.raises(SensorError, match="20000000 ns apart"):
        m.measure(truth, [0, 10_000_000], np.random.default_rng(0))
