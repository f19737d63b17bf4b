"""Truth at the slow sensors' sample times: only the fields they read, the values of TruthBatch.interp."""

from __future__ import annotations

import numpy as np
import pytest

from hil_sensors.errors import SensorError
from hil_sensors.models.grid import truth_fields
from hil_sensors.models.synthetic import circle_truth

NAMES = ("quat_wxyz", "mag_field_ned_t", "ambient_temp_degc", "ambient_pressure_pa", "airspeed_frd_mps",
         "air_density_kgpm3", "pos_ned_m")


def test_fields_equal_truth_interp_to_rounding_on_and_between_truth_samples():
    truth = circle_truth(2.0)
    t = np.concatenate([truth.t_ns[:50], np.arange(3, int(truth.t_ns[-1]) - 1_000_000, 7_777_777)])
    t = np.unique(t)
    ref = truth.interp(t)
    got = truth_fields(truth, t, NAMES)
    for name in NAMES:
        np.testing.assert_allclose(got[name], getattr(ref, name), rtol=1e-12, atol=1e-15, err_msg=name)
    np.testing.assert_allclose(np.linalg.norm(got["quat_wxyz"], axis=1), 1.0, rtol=1e-14)


def test_a_truth_sample_time_returns_that_sample_whatever_the_window():
    truth = circle_truth(0.5)
    k = 200
    whole = truth_fields(truth, truth.t_ns[k:k + 1], ("ambient_pressure_pa", "mag_field_ned_t"))
    window = truth_fields(truth.slice(k - 1, k + 1), truth.t_ns[k:k + 1], ("ambient_pressure_pa", "mag_field_ned_t"))
    for name, v in whole.items():
        assert np.array_equal(v, window[name])
        assert np.array_equal(v[0], getattr(truth, name)[k])


def test_times_outside_the_truth_and_unsupported_fields_are_refused():
    truth = circle_truth(0.1)
    with pytest.raises(SensorError, match="truth: must cover the sample times"):
        truth_fields(truth, np.array([int(truth.t_ns[-1]) + 1]), ("ambient_temp_degc",))
    with pytest.raises(SensorError, match="names: 'lon_deg' is not interpolated linearly here"):
        truth_fields(truth, truth.t_ns[:2], ("lon_deg",))
