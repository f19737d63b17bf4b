"""Navigation solvers of the constellation receiver (gnss_constellation/solvers.py) on synthetic epochs:
exact measurements from a known receiver state, satellites placed with pymap3d. The receiver-level tests
(error budget, faults) are in test_gnss_constellation_receiver.py."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest

from hil_sensors.errors import SensorError
from hil_sensors.models.gnss_constellation.solvers import (
    FIX_2D,
    FIX_3D,
    FIX_DEAD_RECKONING,
    FIX_NONE,
    Epochs,
    FilterParams,
    make_solver,
)

RX_LLA = (45.07, 7.65, 300.0)
RX_VEL_ECEF = np.array([10.0, -5.0, 2.0])
BIAS_M, DRIFT_MPS = 1500.0, 3.0
# (azimuth, elevation) deg of eight satellites spread over the sky
SKY = [(0, 80), (45, 30), (100, 15), (160, 45), (210, 20), (260, 60), (300, 10), (340, 35)]
POS_TOL_M = 1e-3
VEL_TOL_MPS = 1e-6


def rx_ecef(t_s: float, vel: np.ndarray = RX_VEL_ECEF) -> np.ndarray:
    return np.array(pymap3d.geodetic2ecef(*RX_LLA)) + vel * t_s


def epochs(t_s: list[float], n_sats: int | list[int] = 8, *, sigma_pr: float = 1.0, update: list[bool] | None = None,
           noise_pr: float = 0.0, seed: int = 0, vel: np.ndarray = RX_VEL_ECEF) -> Epochs:
    """Exact (or noisy) pseudoranges / range rates of the receiver moving at RX_VEL_ECEF."""
    rng = np.random.default_rng(seed)
    n = len(t_s)
    counts = [n_sats] * n if isinstance(n_sats, int) else n_sats
    sat = np.zeros((n, len(SKY), 3))
    vs = np.zeros((n, len(SKY), 3))
    for k, (az, el) in enumerate(SKY):
        sat[:, k] = pymap3d.aer2ecef(az, el, 2.2e7, *RX_LLA)
        vs[:, k] = [3000.0 * np.cos(k), 3000.0 * np.sin(k), 500.0 * (k % 3 - 1)]
    sat += vs * np.asarray(t_s)[:, None, None]
    r = np.stack([rx_ecef(t, vel) for t in t_s])
    d = sat - r[:, None, :]
    rng_m = np.linalg.norm(d, axis=-1)
    u = d / rng_m[..., None]
    bias = BIAS_M + DRIFT_MPS * np.asarray(t_s)
    pr = rng_m + bias[:, None] + noise_pr * rng.standard_normal(rng_m.shape)
    rr = np.einsum("tsi,tsi->ts", u, vs - vel) + DRIFT_MPS
    used = np.zeros((n, len(SKY)), bool)
    for k, c in enumerate(counts):
        used[k, :c] = True
    return Epochs(t_s=np.asarray(t_s, float), sat_pos_m=sat, sat_vel_mps=vs, pr_m=pr, rr_mps=rr,
                  sigma_pr_m=np.full(pr.shape, sigma_pr), sigma_rr_mps=np.full(pr.shape, 0.05), used=used,
                  update=np.ones(n, bool) if update is None else np.asarray(update))


def test_wls_recovers_position_velocity_and_clock_from_exact_measurements() -> None:
    t = [0.0, 1.0, 2.0]
    sol = make_solver("wls", FilterParams()).solve(epochs(t))
    np.testing.assert_array_equal(sol.fix_mode, FIX_3D)
    np.testing.assert_array_equal(sol.n_used, 8)
    for k, tk in enumerate(t):
        np.testing.assert_allclose(sol.pos_ecef_m[k], rx_ecef(tk), atol=POS_TOL_M)
        np.testing.assert_allclose(sol.vel_ecef_mps[k], RX_VEL_ECEF, atol=VEL_TOL_MPS)
        assert sol.clock_bias_m[k] == pytest.approx(BIAS_M + DRIFT_MPS * tk, abs=POS_TOL_M)
        assert sol.clock_drift_mps[k] == pytest.approx(DRIFT_MPS, abs=VEL_TOL_MPS)


def test_wls_covariance_scales_with_the_pseudorange_variance() -> None:
    a = make_solver("wls", FilterParams()).solve(epochs([0.0], sigma_pr=1.0))
    b = make_solver("wls", FilterParams()).solve(epochs([0.0], sigma_pr=3.0))
    np.testing.assert_allclose(b.cov_pos_m2[0], 9.0 * a.cov_pos_m2[0], rtol=1e-9)
    assert np.all(np.linalg.eigvalsh(a.cov_pos_m2[0]) > 0.0)


def test_three_satellites_give_a_2d_fix_at_the_height_of_the_last_3d_fix() -> None:
    still = np.zeros(3)  # a parked receiver: the held height is the true one
    sol = make_solver("wls", FilterParams()).solve(epochs([0.0, 1.0, 2.0], [8, 3, 3], vel=still))
    np.testing.assert_array_equal(sol.fix_mode, [FIX_3D, FIX_2D, FIX_2D])
    np.testing.assert_array_equal(sol.n_used, [8, 3, 3])
    for k in (1, 2):
        np.testing.assert_allclose(sol.pos_ecef_m[k], rx_ecef(float(k), still), atol=POS_TOL_M)
    # the vertical speed is held at zero
    lat, lon = np.radians(RX_LLA[0]), np.radians(RX_LLA[1])
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    assert abs(sol.vel_ecef_mps[1] @ up) < 1e-6
    # climbing at ~8 m/s, the held height lags: the 2D fix is off by the climb since the last 3D fix
    climb = make_solver("wls", FilterParams()).solve(epochs([0.0, 1.0], [8, 3]))
    assert 1.0 < np.linalg.norm(climb.pos_ecef_m[1] - rx_ecef(1.0)) < 30.0


def test_a_frozen_solver_propagates_its_last_fix_then_gives_up() -> None:
    params = FilterParams(max_dead_reckoning_s=5.0)
    t = [0.0, 1.0, 3.0, 10.0]
    sol = make_solver("wls", params).solve(epochs(t, update=[True, True, False, False]))
    np.testing.assert_array_equal(sol.fix_mode, [FIX_3D, FIX_3D, FIX_DEAD_RECKONING, FIX_NONE])
    np.testing.assert_allclose(sol.pos_ecef_m[2], sol.pos_ecef_m[1] + 2.0 * sol.vel_ecef_mps[1], atol=1e-9)
    np.testing.assert_allclose(sol.pos_ecef_m[3], sol.pos_ecef_m[1], atol=1e-9)  # no fix: held
    assert sol.n_used[2] == 0 and sol.n_used[3] == 0


def test_under_three_satellites_there_is_no_fix_and_nothing_is_invented() -> None:
    sol = make_solver("wls", FilterParams()).solve(epochs([0.0, 1.0], 2))
    np.testing.assert_array_equal(sol.fix_mode, FIX_NONE)
    assert np.all(np.isnan(sol.pos_ecef_m))


def test_wls_batch_by_batch_equals_one_call() -> None:
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    counts = [8, 3, 8, 2, 3]
    full = epochs(t, counts)
    one = make_solver("wls", FilterParams()).solve(full)
    solver = make_solver("wls", FilterParams())
    first = solver.solve(_slice(full, 0, 2))  # the 2D epoch of the second batch needs the 3D height of the first
    second = solver.solve(_slice(full, 2, 5))
    np.testing.assert_array_equal(np.concatenate([first.fix_mode, second.fix_mode]), one.fix_mode)
    np.testing.assert_allclose(np.concatenate([first.pos_ecef_m, second.pos_ecef_m]), one.pos_ecef_m,
                               rtol=0, atol=1e-6, equal_nan=True)


def _slice(ep: Epochs, i0: int, i1: int) -> Epochs:
    return Epochs(*(getattr(ep, f)[i0:i1] for f in ("t_s", "sat_pos_m", "sat_vel_mps", "pr_m", "rr_mps",
                                                    "sigma_pr_m", "sigma_rr_mps", "used", "update")))


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_kalman_filters_track_a_constant_velocity_receiver(name: str) -> None:
    t = [float(k) for k in range(20)]
    sol = make_solver(name, FilterParams()).solve(epochs(t))
    np.testing.assert_array_equal(sol.fix_mode, FIX_3D)
    np.testing.assert_allclose(sol.pos_ecef_m[-1], rx_ecef(t[-1]), atol=0.01)
    np.testing.assert_allclose(sol.vel_ecef_mps[-1], RX_VEL_ECEF, atol=1e-3)
    assert sol.clock_drift_mps[-1] == pytest.approx(DRIFT_MPS, abs=1e-3)


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_kalman_filters_average_code_noise_below_the_snapshot_solution(name: str) -> None:
    t = [float(k) for k in range(120)]
    ep = epochs(t, noise_pr=3.0, sigma_pr=3.0, seed=5)
    truth = np.stack([rx_ecef(tk) for tk in t])
    wls = make_solver("wls", FilterParams(accel_psd_m2ps3=0.01)).solve(ep)
    kf = make_solver(name, FilterParams(accel_psd_m2ps3=0.01)).solve(ep)
    err_w = np.linalg.norm(wls.pos_ecef_m[60:] - truth[60:], axis=1)
    err_k = np.linalg.norm(kf.pos_ecef_m[60:] - truth[60:], axis=1)
    assert np.sqrt(np.mean(err_k**2)) < 0.5 * np.sqrt(np.mean(err_w**2))
    # and the filter's reported covariance covers its error (3-sigma of the trace)
    assert np.all(err_k < 3.0 * np.sqrt(np.trace(kf.cov_pos_m2[60:], axis1=1, axis2=2)))


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_a_frozen_kalman_filter_dead_reckons(name: str) -> None:
    t = [0.0, 1.0, 2.0, 5.0]
    sol = make_solver(name, FilterParams()).solve(epochs(t, update=[True, True, True, False]))
    assert sol.fix_mode[3] == FIX_DEAD_RECKONING and sol.n_used[3] == 0
    np.testing.assert_allclose(sol.pos_ecef_m[3], sol.pos_ecef_m[2] + 3.0 * sol.vel_ecef_mps[2], atol=1e-9)


def test_an_unknown_filter_name_lists_the_allowed_ones() -> None:
    with pytest.raises(SensorError, match=r"filter: 'lsq'; allowed \('wls', 'ekf', 'ukf'\)"):
        make_solver("lsq", FilterParams())
