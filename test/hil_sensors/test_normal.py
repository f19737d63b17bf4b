"""The chains' standard normal stream (SFC64 + ziggurat): bits, distribution, batching, seeding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hil_sensors.errors import SensorError
from hil_sensors.models.normal import ZIGGURAT_R, ZIGGURAT_V, NormalStream, sfc64_raw, ziggurat_tables

N_DRAWS = 2_000_000


@pytest.fixture(scope="module")
def draws():
    return NormalStream(np.random.SeedSequence(2024)).standard_normal(N_DRAWS // 4, 4).ravel()


def test_the_raw_words_are_numpys_sfc64_for_the_same_seed_sequence():
    stream = NormalStream(np.random.SeedSequence(7))
    state = stream.state.copy()
    assert np.array_equal(sfc64_raw(state, 5000), np.random.SFC64(np.random.SeedSequence(7)).random_raw(5000))


def test_ziggurat_layers_all_have_the_area_v_and_end_at_zero():
    x, f = ziggurat_tables()
    assert x[1] == ZIGGURAT_R and x[-1] == 0.0 and np.all(np.diff(x) < 0)
    # base layer: the box under f(r) plus the tail; the others: width x[i] times their height
    tail = math.sqrt(math.pi / 2) * math.erfc(ZIGGURAT_R / math.sqrt(2))
    assert ZIGGURAT_R * f[1] + tail == pytest.approx(ZIGGURAT_V, rel=1e-9)
    np.testing.assert_allclose(x[1:-1] * (f[2:] - f[1:-1]), ZIGGURAT_V, rtol=1e-9)


def test_draws_have_zero_mean_unit_variance_and_normal_shape(draws):
    se = 1.0 / math.sqrt(draws.size)
    assert abs(draws.mean()) < 5 * se
    assert abs(draws.var() - 1.0) < 5 * math.sqrt(2.0) * se
    assert abs(stats.skew(draws)) < 5 * math.sqrt(6.0) * se
    assert abs(stats.kurtosis(draws)) < 5 * math.sqrt(24.0) * se
    assert stats.kstest(draws, "norm").pvalue > 1e-3


@pytest.mark.parametrize("level", [1.0, 2.0, 3.0, ZIGGURAT_R, 4.0])
def test_tail_probabilities_match_the_normal_law(draws, level):
    p = 2.0 * stats.norm.sf(level)
    observed = float(np.mean(np.abs(draws) > level))
    assert abs(observed - p) < 5 * math.sqrt(p * (1 - p) / draws.size)


def test_consecutive_draws_are_uncorrelated(draws):
    r = np.corrcoef(draws[:-1], draws[1:])[0, 1]
    assert abs(r) < 5 / math.sqrt(draws.size)


def test_batches_concatenate_to_one_draw_and_sigma_scales_each_column():
    whole = NormalStream(np.random.SeedSequence(3)).standard_normal(1000, 3)
    s = NormalStream(np.random.SeedSequence(3))
    parts = np.vstack([s.standard_normal(n, 3) for n in (1, 10, 489, 500)])
    assert np.array_equal(whole, parts)
    scaled = NormalStream(np.random.SeedSequence(3)).fill(np.empty((1000, 3)), np.array([1.0, 2.0, 0.5]))
    assert np.array_equal(scaled, whole * np.array([1.0, 2.0, 0.5]))


def test_streams_of_spawned_generators_differ_and_leave_the_generator_untouched():
    parent = np.random.default_rng(11)
    a, b = parent.spawn(2)
    before = a.bit_generator.state
    xa = NormalStream.from_generator(a).standard_normal(100)
    xb = NormalStream.from_generator(b).standard_normal(100)
    assert not np.array_equal(xa, xb)
    assert a.bit_generator.state == before
    again = NormalStream.from_generator(np.random.default_rng(11).spawn(2)[0]).standard_normal(100)
    assert np.array_equal(xa, again)


def test_bad_arguments_name_the_field():
    with pytest.raises(SensorError, match="seed: must be a numpy.random.SeedSequence"):
        NormalStream(5)  # type: ignore[arg-type]
    s = NormalStream(np.random.SeedSequence(1))
    with pytest.raises(SensorError, match="sigma: expected 3 values"):
        s.fill(np.empty((4, 3)), np.ones(2))
    with pytest.raises(SensorError, match="out: expected a C-contiguous float64"):
        s.fill(np.empty((4, 3), dtype=np.float32), np.ones(3))
