"""outcome.estimate_error_series: the one definition of the estimate's errors (run summary and hil report)."""

from __future__ import annotations

import numpy as np
import pytest

from hil_campaigns.outcome import estimate_error_series
from hil_dynamics.models.frames import euler_to_quat


def test_each_estimate_sample_meets_the_truth_sample_at_or_after_it_and_the_errors_have_their_meanings():
    truth_t = np.array([0, 10, 20], dtype=np.int64)
    truth_pos = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    truth_q = np.tile(euler_to_quat(0.0, 0.0, 0.0), (3, 1))
    est_t = np.array([5, 10, 30], dtype=np.int64)  # -> truth samples 1, 1, 2 (the last one past the end)
    est_pos = np.array([[1.0, 3.0, 4.0], [1.0, 0.0, 0.0], [2.0, 0.0, -2.0]])
    est_q = np.stack([euler_to_quat(0.0, 0.0, np.radians(170.0)), euler_to_quat(np.radians(10.0), 0.0, 0.0),
                      euler_to_quat(0.0, 0.0, np.radians(-190.0))])
    e = estimate_error_series(truth_t, truth_pos, truth_q, est_t, est_pos, est_q)
    assert e["pos_m"] == pytest.approx([5.0, 0.0, 2.0])
    assert e["hpos_m"] == pytest.approx([3.0, 0.0, 0.0])
    assert e["vpos_m"] == pytest.approx([4.0, 0.0, 2.0])
    assert e["att_deg"] == pytest.approx([170.0, 10.0, 170.0])  # rotation angle, sign-insensitive
    assert e["tilt_deg"] == pytest.approx([0.0, 10.0, 0.0], abs=1e-6)  # the roll/pitch part only
    assert e["heading_deg"] == pytest.approx([170.0, 0.0, 170.0])  # yaw difference wrapped to +-180
