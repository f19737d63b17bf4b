"""IMU model: noiseless twin, Allan deviation, temperature drift, quantisation, saturation,
determinism, batch == per-sample, lever arm, faults only inside their window."""

from __future__ import annotations

import math
from dataclasses import replace

import allantools
import numpy as np
import pytest

from hil_dynamics.models.frames import euler_to_quat
from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.config import ChainConfig, ideal_config, load_chip
from hil_sensors.models.imu import ImuModel, ImuSample
from hil_sensors.models.synthetic import circle_truth, static_truth, truth_from_kinematics

G = 9.80665


@pytest.fixture(scope="module")
def chip():
    return load_chip("icm20689")


def _run(cfg, truth, seed=1, faults=(), t_ns=None):
    m = ImuModel(cfg, "imu0", faults)
    return m.measure(truth, truth.t_ns if t_ns is None else t_ns, np.random.default_rng(seed))


def test_chip_clocks_give_eight_gyro_and_four_accel_samples_per_publish(chip):
    s = _run(chip, static_truth(0.05))
    assert np.all(np.diff(s.chip.gyro_offsets)[1:] == 8)
    assert np.all(np.diff(s.chip.accel_offsets)[1:] == 4)
    assert np.all(np.diff(s.chip.gyro_t_ns) == 125_000)
    assert np.all(np.diff(s.chip.accel_t_ns) == 250_000)


def test_noiseless_twin_reproduces_truth_exactly(chip):
    truth = circle_truth(1.0)
    s = _run(ideal_config(chip), truth)
    on_truth = s.chip.gyro_t_ns % 1_000_000 == 0
    idx = s.chip.gyro_t_ns[on_truth] // 1_000_000
    assert np.array_equal(s.chip.gyro_clean[on_truth], truth.omega_frd_radps[idx])
    on_truth_a = s.chip.accel_t_ns % 1_000_000 == 0
    idx_a = s.chip.accel_t_ns[on_truth_a] // 1_000_000
    assert np.array_equal(s.chip.accel_clean[on_truth_a], truth.specific_force_frd_mps2[idx_a])
    assert np.array_equal(s.clean.gyro_frd_radps, s.faulted.gyro_frd_radps)


def test_static_level_imu_reads_minus_g_on_z_and_no_rate(chip):
    s = _run(ideal_config(chip), static_truth(0.2))
    assert np.allclose(s.clean.accel_frd_mps2[:, :2], 0.0, atol=1e-12)
    assert np.allclose(s.clean.accel_frd_mps2[:, 2], -9.8063, atol=2e-3)  # WGS84 gravity at 47.4 deg
    assert np.allclose(s.clean.gyro_frd_radps, 0.0)


def test_lever_arm_adds_centripetal_acceleration_eq_11(chip):
    n = 201
    t = np.arange(n) * 1_000_000
    w = 3.0
    z = np.zeros((n, 3))
    q = euler_to_quat(np.zeros(n), np.zeros(n), w * t * 1e-9)
    truth = truth_from_kinematics(t, z, z, z, q, np.tile([0, 0, w], (n, 1)), z)
    cfg = replace(ideal_config(chip), lever_arm_frd_m=(0.1, 0.0, 0.0))
    s = _run(cfg, truth)
    assert np.allclose(s.clean.accel_frd_mps2[:, 0], -w * w * 0.1, atol=1e-9)


def _noise_only(chip, odr=200.0, rate=100.0, **gyro_changes):
    def chain(q, **ch):
        return ChainConfig.ideal(q, **ch)
    return replace(
        ideal_config(chip), rate_hz=rate,
        gyro=replace(chip.gyro, odr_hz=odr, chain=chain("gyro", **gyro_changes)),
        accel=replace(chip.accel, odr_hz=odr, chain=chain("accel", noise_density=chip.accel.chain.noise_density)),
    )


def _fit_allan(x: np.ndarray, rate: float, taus: np.ndarray) -> tuple[float, float]:
    """Least-squares fit of sigma^2(tau) = N^2 / tau + C^2 (relative weights) -> (N, C)."""
    t, adev, _, _ = allantools.oadev(x, rate=rate, data_type="freq", taus=taus)
    a = np.stack([1.0 / t, np.ones_like(t)], axis=1) / (adev[:, None] ** 2)
    b = np.ones_like(t)
    (n2, c2), *_ = np.linalg.lstsq(a, b, rcond=None)
    return math.sqrt(n2), math.sqrt(max(c2, 0.0))


def test_allan_deviation_matches_random_walk_and_bias_instability_within_10_percent(chip):
    arw = 1.0e-3  # rad/s/sqrt(Hz)
    bi = 1.0e-3  # rad/s
    cfg = _noise_only(chip, noise_density=(arw,) * 3, bias_instability=(bi,) * 3)
    s = _run(cfg, static_truth(3000.0, rate_hz=100.0))
    taus = np.array([0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50])
    vrw = chip.accel.chain.noise_density[0]
    for axis in range(3):
        n_est, c_est = _fit_allan(s.clean.gyro_frd_radps[:, axis], 100.0, taus)
        assert n_est == pytest.approx(arw, rel=0.10)
        assert c_est / 0.664 == pytest.approx(bi, rel=0.10)
        t, adev, _, _ = allantools.oadev(s.clean.accel_frd_mps2[:, axis], rate=100.0, data_type="freq",
                                         taus=np.array([0.1, 1.0, 10.0]))
        assert np.all(np.abs(adev * np.sqrt(t) / vrw - 1.0) < 0.10)


def test_temperature_ramp_17_to_50_degc_produces_the_configured_drift(chip):
    ramp = lambda t_s: 17.0 + 33.0 * np.clip(t_s / 600.0, 0.0, 1.0)  # noqa: E731
    truth = static_truth(900.0, rate_hz=10.0, ambient_temp_degc=ramp)
    a = chip.accel.chain
    quiet = ChainConfig.ideal("accel", scale_factor=a.scale_factor, misalignment_rad=a.misalignment_rad,
                              scale_temp_coeff_per_k=a.scale_temp_coeff_per_k,
                              bias_temp_coeff_per_k=a.bias_temp_coeff_per_k)
    ideal = ideal_config(chip)
    cfg = replace(ideal, rate_hz=10.0, accel=replace(chip.accel, odr_hz=20.0, chain=quiet),
                  gyro=replace(ideal.gyro, odr_hz=20.0))
    s = _run(cfg, truth)
    temp = s.clean.temp_degc
    assert temp[0] == pytest.approx(17.0 + chip.temperature.self_heating_k, abs=1e-6)
    assert temp[-1] == pytest.approx(50.0 + chip.temperature.self_heating_k, abs=0.2)
    # drift follows the (lagged) die temperature: slope per axis = bias coefficient (+ scale term on z)
    acc = s.clean.accel_frd_mps2
    for axis in range(2):
        slope = np.polyfit(temp, acc[:, axis], 1)[0]
        assert slope == pytest.approx(a.bias_temp_coeff_per_k[axis], rel=0.02)
    dz = acc[-1, 2] - acc[0, 2]
    f_z = -9.806  # the static specific force on z
    expected = (a.bias_temp_coeff_per_k[2] + a.scale_factor[2] * f_z * a.scale_temp_coeff_per_k[2]) * (temp[-1] - temp[0])
    assert dz == pytest.approx(expected, rel=0.03)


def test_chip_samples_are_quantised_to_the_chip_lsb(chip):
    s = _run(chip, circle_truth(0.2))
    lsb_a, lsb_g = 9.80665 / 2048, math.radians(2000 / 32768)
    ka = s.chip.accel_faulted / lsb_a
    kg = s.chip.gyro_faulted / lsb_g
    assert np.allclose(ka, np.rint(ka), atol=1e-6)
    assert np.allclose(kg, np.rint(kg), atol=1e-6)


def test_gyro_saturates_at_full_scale(chip):
    n = 51
    t = np.arange(n) * 1_000_000
    z = np.zeros((n, 3))
    q = np.tile([1.0, 0, 0, 0], (n, 1))
    truth = truth_from_kinematics(t, z, z, z, q, np.tile([50.0, -50.0, 0.0], (n, 1)), z)
    s = _run(chip, truth)
    hi = math.radians(32767 * 2000 / 32768)
    assert np.allclose(s.chip.gyro_clean[5:, 0], hi)
    assert np.allclose(s.chip.gyro_clean[5:, 1], -math.radians(2000.0))


def test_same_seed_gives_the_same_numbers_and_another_seed_does_not(chip):
    truth = circle_truth(0.3)
    a, b, c = _run(chip, truth, 7), _run(chip, truth, 7), _run(chip, truth, 8)
    assert np.array_equal(a.faulted.accel_frd_mps2, b.faulted.accel_frd_mps2)
    assert np.array_equal(a.chip.gyro_faulted, b.chip.gyro_faulted)
    assert not np.allclose(a.faulted.accel_frd_mps2, c.faulted.accel_frd_mps2)


def test_a_different_generator_on_a_later_call_is_refused(chip):
    truth = static_truth(0.01)
    m = ImuModel(chip)
    m.measure(truth, truth.t_ns[:2], np.random.default_rng(1))
    with pytest.raises(SensorError, match="same Generator"):
        m.measure(truth, truth.t_ns[2:4], np.random.default_rng(1))


def _faults():
    return [
        FaultCase(fault_id="acc_bias", target="imu0", quantity="accel", mode="bias", magnitude=0.5, onset_s=0.10, duration_s=0.05),
        FaultCase(fault_id="gyro_drift", target="imu0", quantity="gyro", mode="drift", magnitude=0.1, onset_s=0.2, duration_s=0.0),
        FaultCase(fault_id="other", target="imu1", quantity="accel", mode="bias", magnitude=5.0),
    ]


def test_sample_by_sample_equals_whole_flight_with_faults(chip):
    truth = circle_truth(0.4)
    whole = _run(chip, truth, 3, _faults())
    m = ImuModel(chip, "imu0", _faults())
    rng = np.random.default_rng(3)
    parts = [m.measure(truth.slice(max(0, k - 1), k + 1), truth.t_ns[k:k + 1], rng) for k in range(len(truth))]
    each = ImuSample.concat(parts)
    for which in ("clean", "faulted"):
        for name in ("accel_frd_mps2", "gyro_frd_radps", "temp_degc"):
            assert np.array_equal(getattr(getattr(whole, which), name), getattr(getattr(each, which), name)), (which, name)
    assert np.array_equal(whole.chip.accel_faulted, each.chip.accel_faulted)
    assert np.array_equal(whole.chip.gyro_offsets, each.chip.gyro_offsets)
    assert whole.labels.equals(each.labels)


def test_bias_fault_shifts_only_inside_its_window_and_leaves_the_clean_twin_untouched(chip):
    truth = circle_truth(0.4)
    plain = _run(chip, truth, 5)
    hit = _run(chip, truth, 5, _faults())
    assert np.array_equal(plain.clean.accel_frd_mps2, hit.clean.accel_frd_mps2)
    d = hit.faulted.accel_frd_mps2 - hit.clean.accel_frd_mps2
    t_s = hit.t_ns * 1e-9
    inside = (t_s > 0.1005) & (t_s < 0.1495)
    outside = (t_s < 0.0995) | (t_s > 0.1505)
    assert np.all(np.abs(d[inside] - 0.5) < 9.80665 / 2048)  # within one LSB of the 0.5 m/s^2 bias
    assert np.all(d[outside] == 0.0)
    ids = list(hit.labels.fault_ids)
    assert "other" not in ids
    act = hit.labels.active[ids.index("acc_bias")]
    assert act[inside].all() and not act[outside].any()


def test_truth_must_cover_the_publish_times(chip):
    truth = static_truth(0.01)
    with pytest.raises(SensorError, match="truth: must cover"):
        ImuModel(chip).measure(truth, [truth.t_ns[-1] + 1_000_000], np.random.default_rng(0))


def test_covariances_come_from_the_noise_model(chip):
    m = ImuModel(chip)
    nd = chip.gyro.chain.noise_density[0]
    assert m.gyro_variance[0] >= nd * nd * 1000.0
    assert m.gyro_variance[0] < 2 * nd * nd * 1000.0 + chip.gyro.chain.bias_gm_sigma[0] ** 2 + 1e-9


def test_off_fault_delivers_no_accel_sample_but_keeps_the_gyro(chip):
    truth = circle_truth(0.3)
    off = [FaultCase(fault_id="aoff", target="imu0", quantity="accel", mode="off", onset_s=0.1, duration_s=0.1)]
    s = _run(chip, truth, 2, off)
    ts = s.t_ns * 1e-9
    gone = (ts > 0.1005) & (ts < 0.1995)
    assert not s.accel_valid[gone].any() and s.accel_valid[ts < 0.0995].all()
    assert s.gyro_valid.all() and s.valid.all()
    assert np.all(np.isnan(s.faulted.accel_frd_mps2[gone]))
    k = int(np.flatnonzero(gone)[0])
    g, a, _ = s.chip_samples(k)
    assert np.all(np.isnan(a)) and np.all(np.isfinite(g))


def test_temperature_fault_acts_through_the_temperature_coefficients(chip):
    ideal = ideal_config(chip)
    a = chip.accel.chain
    accel = ChainConfig.ideal("accel", bias_temp_coeff_per_k=a.bias_temp_coeff_per_k)
    cfg = replace(ideal, accel=replace(chip.accel, odr_hz=200.0, chain=accel), gyro=replace(ideal.gyro, odr_hz=200.0),
                  rate_hz=100.0)
    ramp = [FaultCase(fault_id="heat", target="imu0", mode="temperature", magnitude=2.0, onset_s=1.0)]
    s = _run(cfg, static_truth(3.0, rate_hz=100.0), 1, ramp)
    ts = s.t_ns * 1e-9
    dtemp = s.faulted.temp_degc - s.clean.temp_degc
    assert np.all(dtemp[ts < 1.0] == 0.0)
    assert dtemp[-1] == pytest.approx(2.0 * (ts[-1] - 1.0), abs=0.01)  # 2 degC/s from the onset
    dacc = s.faulted.accel_frd_mps2 - s.clean.accel_frd_mps2
    assert np.allclose(dacc[-1], np.asarray(a.bias_temp_coeff_per_k) * dtemp[-1], rtol=0.02)
