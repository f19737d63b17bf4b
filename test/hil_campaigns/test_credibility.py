"""Eq. 28 credibility index against the FPGA paper's Table 2."""

from __future__ import annotations

import numpy as np
import pytest

from hil_campaigns.credibility import credibility, credibility_index, performance_parameter
from hil_campaigns.errors import CampaignError

# Table 2: per axis the error e_t and the threshold eps_t, and the paper's index
TABLE_2 = [(0.000900, 0.002517, 0.90259640), (0.000744, 0.002607, 0.93463131), (0.000759, 0.002493, 0.92652503)]


def test_table_2_inputs_give_the_papers_indices_within_the_rounding_of_the_printed_inputs():
    e, eps, eta = (np.array(c) for c in zip(*TABLE_2, strict=True))
    got = credibility_index(e, eps)
    # e and eps are printed to 1e-6; d(eta)/d(e) is about -190 here, so +-5e-7 in e moves eta by
    # about 1e-4: the printed inputs give 90.266 % for x where the paper (unrounded) has 90.2596 %
    np.testing.assert_allclose(got, eta, atol=1.5e-4)
    np.testing.assert_allclose(100 * got, [90.26, 93.46, 92.65], atol=0.015)
    assert 100 * got.mean() == pytest.approx(92.1251, abs=0.01)
    assert round(100 * got.mean(), 1) == 92.1


def test_index_is_one_for_a_perfect_simulation_and_falls_with_the_error():
    assert credibility_index(0.0, 0.01) == 1.0
    assert credibility_index(0.0, 0.0) == 1.0
    vals = credibility_index([0.001, 0.005, 0.02], 0.01)
    assert np.all(np.diff(vals) < 0)
    assert credibility_index(0.0075, 0.01) == pytest.approx(np.sqrt(0.5))


def test_credibility_of_traces_uses_the_rms_deviation_per_axis():
    rng = np.random.default_rng(0)
    meas = rng.normal([0.0, 0.0, -9.81], [0.025, 0.026, 0.025], size=(20_000, 3))
    sim = rng.normal([0.0, 0.0, -9.81], [0.0241, 0.0253, 0.0242], size=(15_000, 3))
    c = credibility(sim, meas)
    np.testing.assert_allclose(c.sigma_meas, performance_parameter(meas))
    np.testing.assert_allclose(c.threshold, 0.1 * c.sigma_meas)
    np.testing.assert_allclose(c.index, credibility_index(np.abs(c.sigma_meas - c.sigma_sim), c.threshold))
    assert c.passed and 0.8 < c.mean < 1.0
    far = credibility(3.0 * sim, meas)
    assert not far.passed


def test_bad_inputs_are_refused():
    with pytest.raises(CampaignError, match="field 'trace'"):
        credibility([1.0], [1.0, 2.0])
    with pytest.raises(CampaignError, match="field 'simulated': 2 axes but measured has 3"):
        credibility(np.zeros((5, 2)), np.zeros((5, 3)))
    with pytest.raises(CampaignError, match="field 'performance'"):
        performance_parameter(np.zeros(4), "mae")
