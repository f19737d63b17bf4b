"""Environment models against published values: ISA tables, WGS84 gravity, NOAA WMM2025, pymap3d."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.environment import (
    AmbientTemperature,
    MagneticField,
    decimal_year_from_utc,
    geopotential_altitude_m,
    gravity_wgs84_mps2,
    isa,
    lla_to_ned,
    ned_to_lla,
)

# ICAO / US Standard Atmosphere 1976 table values at geopotential altitude:
# (H [m], p [Pa], T [K], rho [kg/m^3]); pressures are printed to 5 significant digits.
ISA_TABLE = [
    (0.0, 101325.0, 288.15, 1.2250),
    (1000.0, 89874.6, 281.65, 1.1116),
    (5000.0, 54019.9, 255.65, 0.73612),
    (11000.0, 22632.1, 216.65, 0.36392),
    (20000.0, 5474.89, 216.65, 0.088035),
    (32000.0, 868.019, 228.65, 0.013225),
    (47000.0, 110.906, 270.65, 0.0014275),
    (-500.0, 107477.0, 291.40, 1.2849),
]
ISA_REL_TOL = 2e-5  # the table's 5-6 significant digits
ISA_TEMP_TOL_K = 1e-9


@pytest.mark.parametrize(("alt_m", "p_pa", "t_k", "rho"), ISA_TABLE)
def test_isa_matches_the_standard_table(alt_m: float, p_pa: float, t_k: float, rho: float) -> None:
    p, t, r = isa(alt_m)
    assert t == pytest.approx(t_k, abs=ISA_TEMP_TOL_K)
    assert p == pytest.approx(p_pa, rel=ISA_REL_TOL)
    assert r == pytest.approx(rho, rel=1e-4)


def test_isa_is_vectorised_and_continuous_at_layer_bases() -> None:
    for base in (11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0):
        p, t, _ = isa(np.array([base - 1e-3, base, base + 1e-3]))
        assert p.shape == (3,)
        assert np.all(np.abs(np.diff(p)) < 0.01)
        assert np.all(np.abs(np.diff(t)) < 1e-4)


def test_isa_rejects_altitudes_outside_its_layers() -> None:
    with pytest.raises(DynamicsError, match="alt_m"):
        isa(90000.0)
    with pytest.raises(DynamicsError, match="alt_m"):
        isa(-1000.0)


def test_geopotential_altitude_is_slightly_below_geometric() -> None:
    assert geopotential_altitude_m(11019.0) == pytest.approx(11000.0, abs=1.0)


GRAVITY_TOL_MPS2 = 1e-9


def test_gravity_at_equator_and_pole_is_the_wgs84_normal_gravity() -> None:
    assert gravity_wgs84_mps2(0.0) == pytest.approx(9.7803253359, abs=GRAVITY_TOL_MPS2)
    assert gravity_wgs84_mps2(90.0) == pytest.approx(9.8321849378, abs=GRAVITY_TOL_MPS2)
    assert gravity_wgs84_mps2(-90.0) == pytest.approx(9.8321849378, abs=GRAVITY_TOL_MPS2)


def test_gravity_free_air_gradient_is_about_3_086e_6_per_metre() -> None:
    g0 = gravity_wgs84_mps2(45.0, 0.0)
    g1 = gravity_wgs84_mps2(45.0, 1000.0)
    assert (g0 - g1) / 1000.0 == pytest.approx(3.086e-6, rel=2e-3)


def test_gravity_rejects_latitudes_beyond_the_poles() -> None:
    with pytest.raises(DynamicsError, match="lat_deg"):
        gravity_wgs84_mps2(91.0)


# NOAA WMM2025 test values (WMM2025 report / WMM2025_TEST_VALUES, main field):
# (decimal year, height above WGS84 ellipsoid [km], lat, lon, X, Y, Z [nT])
WMM2025_TEST_VALUES = [
    (2025.0, 0.0, 80.0, 0.0, 6521.6, 145.9, 54791.5),
    (2025.0, 0.0, 0.0, 120.0, 39677.8, -109.6, -10580.2),
    (2025.0, 0.0, -80.0, 240.0, 6117.5, 15751.9, -52022.5),
    (2025.0, 100.0, 80.0, 0.0, 6216.0, 92.4, 52598.8),
    (2025.0, 100.0, 0.0, 120.0, 37688.6, -96.2, -10152.1),
    (2025.0, 100.0, -80.0, 240.0, 5907.6, 14780.3, -49540.7),
    (2027.5, 0.0, 80.0, 0.0, 6500.8, 294.5, 54869.4),
    (2027.5, 0.0, 0.0, 120.0, 39701.6, -167.4, -10381.8),
    (2027.5, 0.0, -80.0, 240.0, 6200.7, 15730.3, -51783.7),
    (2027.5, 100.0, 80.0, 0.0, 6196.7, 233.8, 52670.5),
    (2027.5, 100.0, 0.0, 120.0, 37711.5, -148.7, -9969.8),
    (2027.5, 100.0, -80.0, 240.0, 5984.0, 14760.1, -49317.7),
]
WMM_EXACT_TOL_NT = 0.1  # the table is printed to 0.1 nT
WMM_GRID_TOL_NT = 2.0  # trilinear interpolation on the default 0.05 deg / 500 m grid


@pytest.mark.parametrize(("year", "h_km", "lat", "lon", "x", "y", "z"), WMM2025_TEST_VALUES)
def test_wmm2025_matches_noaa_test_values(
    year: float, h_km: float, lat: float, lon: float, x: float, y: float, z: float
) -> None:
    exact = MagneticField(year, grid_deg=0.0).field_ned_t(lat, lon, h_km * 1000.0)
    np.testing.assert_allclose(exact * 1e9, [x, y, z], atol=WMM_EXACT_TOL_NT + 1e-6)
    gridded = MagneticField(year).field_ned_t(lat, lon, h_km * 1000.0)
    np.testing.assert_allclose(gridded * 1e9, [x, y, z], atol=WMM_GRID_TOL_NT)


def test_wmm_is_vectorised_and_refuses_years_outside_every_shipped_life_span() -> None:
    field = MagneticField(2026.0)
    out = field.field_ned_t(np.array([47.0, 47.001]), np.array([8.0, 8.0]), np.array([400.0, 410.0]))
    assert out.shape == (2, 3)
    assert 4.0e-5 < np.linalg.norm(out[0]) < 5.5e-5  # ~48 uT in central Europe
    with pytest.raises(DynamicsError, match="decimal_year: 2005.0 outside the WMM-2025 life span"):
        MagneticField(2005.0)
    with pytest.raises(DynamicsError, match="decimal_year: 2031.0 outside the WMM-2025 life span"):
        MagneticField(2031.0)
    with pytest.raises(DynamicsError, match="decimal_year: 2019.0 outside the WMM-2025 life span"):
        MagneticField(2019.0, release="WMM-2025")


def test_decimal_year_counts_seconds_of_the_year() -> None:
    assert decimal_year_from_utc("2025-01-01T00:00:00Z") == 2025.0
    assert decimal_year_from_utc("2025-07-02T12:00:00Z") == pytest.approx(2025.5)
    with pytest.raises(DynamicsError, match="start_epoch_utc"):
        decimal_year_from_utc("yesterday")


HOME = (47.397742, 8.545594, 488.0)
# Flat earth vs the ellipsoid (pymap3d: the flat-earth LLA expressed in the true local tangent
# plane NED). Both errors grow with distance squared. Measured at HOME over 24 bearings:
# horizontal <= 0.10 m at 1 km, <= 9.8 m at 10 km (meridian convergence); vertical 0.078 m and
# 7.85 m (the curvature drop d^2 / 2R, which the flat model ignores).
FLAT_EARTH_TOL_M = {1000.0: (0.15, 0.1), 10000.0: (12.0, 8.0)}  # (horizontal, vertical)


@pytest.mark.parametrize("dist_m", sorted(FLAT_EARTH_TOL_M))
def test_flat_earth_stays_within_stated_error_of_pymap3d(dist_m: float) -> None:
    tol_h, tol_v = FLAT_EARTH_TOL_M[dist_m]
    for bearing in np.radians(np.arange(0.0, 360.0, 15.0)):
        ned = np.array([dist_m * np.cos(bearing), dist_m * np.sin(bearing), -50.0])
        lat, lon, alt = ned_to_lla(ned, HOME)
        err = np.array(pymap3d.geodetic2ned(lat, lon, alt, *HOME)) - ned
        assert np.hypot(err[0], err[1]) < tol_h
        assert abs(err[2]) < tol_v
    # and near home the flat model is essentially exact
    lat, lon, alt = ned_to_lla(np.array([10.0, 10.0, 0.0]), HOME)
    assert np.linalg.norm(np.array(pymap3d.geodetic2ned(lat, lon, alt, *HOME)) - [10.0, 10.0, 0.0]) < 1e-3


def test_lla_to_ned_inverts_ned_to_lla() -> None:
    ned = np.array([[100.0, -250.0, 3.0], [-5000.0, 7000.0, -120.0]])
    np.testing.assert_allclose(lla_to_ned(ned_to_lla(ned, HOME), HOME), ned, atol=1e-8)


def test_flat_earth_rejects_a_malformed_home() -> None:
    with pytest.raises(DynamicsError, match="home_lla"):
        ned_to_lla([0.0, 0.0, 0.0], (95.0, 0.0, 0.0))


def test_ambient_temperature_follows_isa_plus_schedule() -> None:
    amb = AmbientTemperature({"sea_level_temp_degc": 25.0, "schedule": [[10.0, 0.0], [20.0, 30.0]]})
    assert amb.temp_degc(0, 0.0) == pytest.approx(25.0)
    assert amb.temp_degc(0, 1000.0) == pytest.approx(25.0 - 6.5)
    assert amb.temp_degc(15_000_000_000, 0.0) == pytest.approx(40.0)
    assert amb.temp_degc(60_000_000_000, 0.0) == pytest.approx(55.0)
    assert AmbientTemperature().temp_degc(0, 0.0) == pytest.approx(15.0)


def test_ambient_temperature_names_an_unknown_key() -> None:
    with pytest.raises(DynamicsError, match="unknown keys"):
        AmbientTemperature({"sealevel": 3})


def test_wmm_grid_gives_bit_identical_values_whatever_the_batching() -> None:
    field = MagneticField(2026.0)
    lat = 47.397742 + np.linspace(0.0, 0.2, 400)
    lon = 8.545594 + np.linspace(0.0, -0.3, 400)
    alt = np.linspace(480.0, 2600.0, 400)
    batch = field.field_ned_t(lat, lon, alt)
    single = np.array([field.field_ned_t(lat[i : i + 1], lon[i : i + 1], alt[i : i + 1])[0] for i in range(400)])
    halves = np.concatenate([field.field_ned_t(lat[:123], lon[:123], alt[:123]),
                             field.field_ned_t(lat[123:], lon[123:], alt[123:])])
    np.testing.assert_array_equal(single, batch)
    np.testing.assert_array_equal(halves, batch)


def test_wmm_grid_batch_equals_points_on_a_path_revisiting_many_cells() -> None:
    # a zig-zag over ~40 cells that comes back to cells it left (the compiled batch path keeps a
    # table of the distinct cells; it grows past its initial 16 entries here)
    field = MagneticField(2026.0)
    s = np.linspace(0.0, 1.0, 900)
    lat = -33.9 + 0.4 * np.sin(6.0 * np.pi * s)
    lon = 151.2 + 0.5 * s
    alt = 40.0 + 1200.0 * np.abs(np.sin(4.0 * np.pi * s))
    batch = field.field_ned_t(lat, lon, alt)
    single = np.array([field.field_ned_t(lat[i : i + 1], lon[i : i + 1], alt[i : i + 1])[0] for i in range(900)])
    cells = {(int(np.floor(a / 0.05)), int(np.floor(b / 0.05)), int(np.floor(c / 500.0)))
             for a, b, c in zip(lat, lon, alt, strict=True)}
    assert len(cells) > 16
    np.testing.assert_array_equal(single, batch)


def test_a_past_epoch_uses_the_wmm_release_of_its_time():
    # February 2018 (the shipped GPS almanac's week) is covered by WMM-2015v2, not by WMM-2025
    from hil_dynamics.models.environment import MagneticField, decimal_year_from_utc, wmm_release_for

    year = decimal_year_from_utc("2018-02-11T12:00:00Z")
    assert wmm_release_for(year) == "WMM-2015v2"
    assert wmm_release_for(2026.5) == "WMM-2025"
    assert wmm_release_for(2022.0) == "WMM-2020"
    field = MagneticField(year, grid_deg=0.0)
    assert field.model.startswith("WMM-2015")
    b = field.field_ned_t(47.4, 8.5, 500.0)
    # Zurich region, 2018: |B| ~ 48 uT, inclination ~ 63 deg
    total = float(np.linalg.norm(b))
    assert 46e-6 < total < 50e-6
    assert 61.0 < np.degrees(np.arctan2(b[2], np.hypot(b[0], b[1]))) < 65.0
