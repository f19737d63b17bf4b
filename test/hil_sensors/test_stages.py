"""Stages of the measurement chain: statistics, filter behaviour and batch independence."""

from __future__ import annotations

import math

import allantools
import numpy as np
import pytest
from scipy import signal

from hil_sensors.errors import SensorError
from hil_sensors.models.stages import (
    ArNoise,
    Bias,
    DeadZone,
    Hysteresis,
    Noise,
    Quantiser,
    Saturation,
    ScaleMisalignment,
    SecondOrderDynamics,
    SlowGrid,
    misalignment_matrix,
)

SPLITS = [1, 2, 3, 500, 1, 17, 999]


def _split_run(make, call, total: int, splits=SPLITS):
    whole = call(make(), total)
    obj = make()
    parts, done = [], 0
    for n in splits:
        parts.append(call(obj, n))
        done += n
    parts.append(call(obj, total - done))
    return whole, np.vstack(parts)


def test_generator_normal_streams_concatenate_across_calls():
    a = np.random.default_rng(11)
    b = np.random.default_rng(11)
    whole = a.standard_normal((1000, 3))
    parts = np.vstack([b.standard_normal((n, 3)) for n in (1, 10, 489, 500)])
    assert np.array_equal(whole, parts)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"white_density": 0.01},
        {"random_walk": 1e-3},
        {"bias_instability": 1e-3},
        {"ar": {"coefficients": [0.5, 0.2], "sigma": 0.1, "fit_rate_hz": 100.0}},
        {"white_density": 0.01, "random_walk": 1e-3, "bias_instability": 1e-3,
         "ar": {"coefficients": [0.9], "sigma": 0.1, "fit_rate_hz": 1000.0, "highpass_order": 0}},
    ],
)
def test_noise_is_identical_whatever_the_batching(kwargs):
    whole, parts = _split_run(lambda: Noise(1000.0, 3, np.random.default_rng(3), **kwargs),
                              lambda o, n: o.draw(n), 5000)
    assert np.array_equal(whole, parts)


def test_bias_is_identical_whatever_the_batching():
    def make():
        return Bias(1000.0, 3, np.random.default_rng(4), fixed=1.0, turn_on_sigma=0.1, gm_sigma=0.5, gm_tau_s=2.0)

    whole, parts = _split_run(make, lambda o, n: o.random_part(n), 4000)
    assert np.array_equal(whole, parts)


def test_second_order_dynamics_is_identical_whatever_the_batching():
    x = np.cumsum(np.random.default_rng(1).standard_normal((2000, 3)), axis=0)

    def call(obj, n, _pos=[0]):  # noqa: B006 - position shared between calls of one run
        return obj.apply(x[_pos[0]:_pos[0] + n])

    d1 = SecondOrderDynamics(1000.0, 3, 50.0, 0.7, 0.0123)
    whole = d1.apply(x)
    d2 = SecondOrderDynamics(1000.0, 3, 50.0, 0.7, 0.0123)
    parts = np.vstack([d2.apply(x[i:i + 7]) for i in range(0, 2000, 7)])
    assert np.array_equal(whole, parts)


def test_white_noise_has_density_times_sqrt_rate_standard_deviation():
    nz = Noise(400.0, 3, np.random.default_rng(0), white_density=0.02)
    x = nz.draw(100_000)
    assert np.allclose(x.std(axis=0), 0.02 * math.sqrt(400.0), rtol=0.02)


def test_gauss_markov_bias_has_configured_variance_and_correlation_time():
    sigma, tau, fs = 2.0, 5.0, 100.0
    b = Bias(fs, 3, np.random.default_rng(5), gm_sigma=sigma, gm_tau_s=tau)
    x = b.random_part(400_000)  # 4000 s = 800 correlation times
    assert np.allclose(x.std(axis=0), sigma, rtol=0.08)
    lag = int(tau * fs)
    for c in range(3):
        v = x[:, c] - x[:, c].mean()
        rho = np.dot(v[:-lag], v[lag:]) / np.dot(v, v)
        assert rho == pytest.approx(math.exp(-1.0), abs=0.06)


def test_turn_on_bias_differs_between_seeds_and_is_constant_in_a_run():
    b1 = Bias(100.0, 3, np.random.default_rng(1), turn_on_sigma=0.5)
    b2 = Bias(100.0, 3, np.random.default_rng(2), turn_on_sigma=0.5)
    x = b1.random_part(10)
    assert np.all(x == x[0])
    assert not np.allclose(b1.turn_on, b2.turn_on)


def test_bias_temperature_part_is_coefficient_times_offset_from_reference():
    b = Bias(100.0, 3, np.random.default_rng(1), temp_coeff_per_k=[0.01, -0.02, 0.0], reference_temp_degc=25.0)
    out = b.temperature_part(np.array([25.0, 35.0]))
    assert np.allclose(out, [[0, 0, 0], [0.1, -0.2, 0.0]])


def test_flicker_bank_gives_allan_floor_of_0_664_b():
    b, k = 1.0e-3, 8
    nz = Noise(100.0, k, np.random.default_rng(6), bias_instability=b, bi_tau_min_s=0.1, bi_tau_max_s=1000.0)
    z = nz.draw(300_000)
    taus = np.array([2.0, 5.0, 10.0, 20.0])
    avar = np.mean([allantools.oadev(z[:, c], rate=100.0, data_type="freq", taus=taus)[1] ** 2 for c in range(k)],
                   axis=0)
    ratio = np.sqrt(avar) / (0.664 * b)
    assert np.all(np.abs(ratio - 1.0) < 0.10), ratio


def test_random_walk_allan_deviation_grows_as_k_sqrt_tau_over_3():
    k = 1e-3
    nz = Noise(100.0, 1, np.random.default_rng(7), random_walk=k)
    z = nz.draw(200_000)[:, 0]
    taus = np.array([5.0, 10.0, 20.0])
    t, adev, _, _ = allantools.oadev(z, rate=100.0, data_type="freq", taus=taus)
    assert np.all(np.abs(adev / (k * np.sqrt(t / 3.0)) - 1.0) < 0.15)


def test_second_order_dynamics_has_unit_dc_gain_and_the_configured_delay():
    fs = 1000.0
    d = SecondOrderDynamics(fs, 1, natural_frequency_hz=20.0, damping_ratio=0.7, delay_s=0.010)
    x = np.zeros((400, 1))
    d.apply(x[:1])
    step = np.ones((400, 1))
    y = d.apply(step)
    assert y[-1, 0] == pytest.approx(1.0, abs=1e-6)
    assert np.all(np.abs(y[:10, 0]) < 1e-12)  # 10 ms pure delay
    pure = SecondOrderDynamics(fs, 1, None, 1.0, 0.005)
    z = pure.apply(np.arange(20.0).reshape(-1, 1))
    assert np.allclose(z[5:, 0], np.arange(15.0))


def test_second_order_dynamics_matches_the_analogue_magnitude_response():
    fs, fn, xi = 2000.0, 50.0, 0.5
    d = SecondOrderDynamics(fs, 1, fn, xi, 0.0)
    w, h = signal.freqz(d._b, d._a, worN=[10.0, 50.0], fs=fs)
    wn = 2 * math.pi * fn
    s = 2j * math.pi * np.array([10.0, 50.0])
    ha = wn**2 / (s**2 + 2 * xi * wn * s + wn**2)
    assert np.allclose(np.abs(h), np.abs(ha), rtol=0.05)


def test_hysteresis_follows_different_paths_up_and_down():
    fs = 1000.0
    h = Hysteresis(fs, 1, mass=1e-4, damping=0.05, alpha=1.0, beta=-2.0, gamma=1.2)
    t = np.arange(4000) / fs
    x = 1.5 * np.sin(2 * math.pi * 0.5 * t)[:, None]
    y = h.apply(x)[:, 0]
    rising = np.gradient(x[:, 0]) > 0
    i_up = np.argmin(np.abs(x[2000:, 0] - 0.3) + 10 * ~rising[2000:]) + 2000
    i_dn = np.argmin(np.abs(x[2000:, 0] - 0.3) + 10 * rising[2000:]) + 2000
    assert y[i_dn] - y[i_up] > 0.5


def test_hysteresis_with_linear_stiffness_is_a_unit_gain_spring():
    h = Hysteresis(1000.0, 2, mass=1e-3, damping=0.2, alpha=1.0)
    y = h.apply(np.full((3000, 2), 2.5))
    assert np.allclose(y[-1], 2.5, atol=1e-6)


def test_misalignment_matrix_follows_eq_6():
    c = misalignment_matrix([1.1, 1.2, 1.3], [0.01, 0.02, 0.03, 0.04, 0.05, 0.06])
    expected = np.array([[1.1, 0.02, -0.01], [-0.04, 1.2, 0.03], [0.06, -0.05, 1.3]])
    assert np.allclose(c, expected)


def test_scale_temperature_coefficient_scales_each_row():
    s = ScaleMisalignment(np.eye(3), [0.001, 0.0, 0.0], 25.0)
    y = s.apply(np.ones((2, 3)), np.array([25.0, 35.0]))
    assert np.allclose(y, [[1, 1, 1], [1.01, 1, 1]])
    with pytest.raises(SensorError, match="temp_degc"):
        s.apply(np.ones((1, 3)))


def test_dead_zone_saturation_and_quantiser():
    x = np.array([[0.004, -0.02, 5.0]])
    assert np.array_equal(DeadZone(0.01, 3).apply(x), [[0.0, -0.02, 5.0]])
    assert np.array_equal(Saturation(-1.0, 1.0, 3).apply(x), [[0.004, -0.02, 1.0]])
    q = Quantiser(0.01, 3).apply(np.array([[0.004, 0.006, -0.016]]))
    assert np.allclose(q, [[0.0, 0.01, -0.02]])


def test_slow_grid_interpolates_linearly_between_slow_samples():
    counter = {"next": 0.0}

    def advance(m):
        out = np.arange(counter["next"], counter["next"] + m).reshape(-1, 1) * 10.0
        counter["next"] += m
        return out

    g = SlowGrid(4, advance)
    y = np.vstack([g.take(3), g.take(6)])[:, 0]
    assert np.allclose(y, [0, 2.5, 5, 7.5, 10, 12.5, 15, 17.5, 20])


def test_ar_noise_rejects_non_stationary_coefficients():
    with pytest.raises(SensorError, match="not stationary"):
        ArNoise(1, np.random.default_rng(0), coefficients=[1.2], sigma=1.0, fit_rate_hz=100.0)


def test_ar_noise_rate_must_divide_the_stage_rate():
    with pytest.raises(SensorError, match="integer multiple"):
        Noise(1000.0, 1, np.random.default_rng(0), ar={"coefficients": [0.5], "sigma": 1.0, "fit_rate_hz": 300.0})


def test_ar_high_pass_removes_the_low_frequency_content():
    kw = {"coefficients": [0.999], "sigma": 1.0, "fit_rate_hz": 20.0}
    raw = ArNoise(1, np.random.default_rng(2), highpass_order=0, **kw).advance(40_000)[:, 0]
    hp = ArNoise(1, np.random.default_rng(2), **kw).advance(40_000)[:, 0]
    f, p_raw = signal.welch(raw, fs=20.0, nperseg=8192)
    _, p_hp = signal.welch(hp, fs=20.0, nperseg=8192)
    low = (f > 0) & (f < 0.02)
    high = f > 1.0
    assert np.mean(p_hp[low]) < 0.1 * np.mean(p_raw[low])
    # Chebyshev type I, 1 dB ripple (ADAHRS Table 2): the passband gain stays within [-1, 0] dB
    ratio = np.mean(p_hp[high]) / np.mean(p_raw[high])
    assert 10 ** (-0.1) * 0.9 < ratio < 1.1
