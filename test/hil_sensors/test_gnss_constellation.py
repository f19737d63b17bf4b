"""Constellation layers: almanac parsers, orbits, geometry/DOP, atmosphere, error processes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest

from hil_sensors.errors import SensorError
from hil_sensors.models.gnss_constellation.almanac import (
    format_sem,
    load_almanac,
    parse_sem,
    parse_yuma,
    resolve_week,
)
from hil_sensors.models.gnss_constellation.atmosphere import (
    klobuchar_delay_m,
    niell_dry,
    niell_wet,
    zenith_hydrostatic_delay_m,
    zenith_wet_delay_m,
)
from hil_sensors.models.gnss_constellation.config import (
    load_constellation_config,
    parse_constellation_config,
)
from hil_sensors.models.gnss_constellation.error_sources import (
    CHIP_LENGTH_M,
    GaussMarkov,
    ReceiverClock,
    dll_sigma_m,
)
from hil_sensors.models.gnss_constellation.geometry import (
    ElevationMask,
    az_el,
    dops,
    ecef_to_enu_matrix,
    lla_to_ecef,
)
from hil_sensors.models.gnss_constellation.orbits import satellite_states, transmit_states
from hil_sensors.models.gnss_constellation.timebase import (
    C_MPS,
    OMEGA_E_RADPS,
    gps_seconds,
    gps_week_seconds,
)

ROOT = Path(__file__).resolve().parents[2]
ALMANAC = ROOT / "config" / "gnss" / "gps_almanac_2018-02.yuma"
REF_EPOCH = "2018-02-10T19:50:24"
TURIN = (45.07, 7.65, 300.0)

RADIUS_TOL_KM = 100.0  # GPS semi-major axes are 26,560 km within a few tens of km
PERIOD_TOL_MIN = 1.0


@pytest.fixture(scope="module")
def alm():
    return load_almanac(ALMANAC, toa_week=1987)


def _site(lat: float, lon: float, alt: float, n: int):
    rx = np.repeat(lla_to_ecef([lat], [lon], [alt]), n, axis=0)
    return rx, ecef_to_enu_matrix(np.full(n, lat), np.full(n, lon))


# ----------------------------------------------------------------------------- almanac
def test_shipped_almanac_has_31_satellites_without_prn_4_and_prn_18_unhealthy(alm):
    assert len(alm) == 31
    assert 4 not in alm.prn.tolist()
    assert alm.prn.tolist() == sorted(alm.prn.tolist())
    assert alm.health[alm.prn == 18].tolist() == [63]
    assert alm.healthy.sum() == 30
    assert not alm.healthy[alm.prn == 18][0]


def test_shipped_almanac_is_a_copy_of_the_shared_data_file():
    shared = ROOT.parent / "shared" / "data" / "gnss" / "gps_almanac_2018-02.yuma"
    if not shared.is_file():
        pytest.skip(f"{shared} not present on this machine")
    assert ALMANAC.read_bytes() == shared.read_bytes()


def test_shipped_config_pins_the_reference_epoch_2018_02_10_19_50_24_gps():
    cfg = load_constellation_config(ROOT / "config" / "gnss" / "constellation.yaml")
    assert np.all(cfg.almanac.ref_gps_s == gps_seconds(REF_EPOCH))
    assert gps_week_seconds(gps_seconds(REF_EPOCH)) == (1987, 589824.0)
    assert int(cfg.almanac.week10[0]) == 963 and int(cfg.almanac.toa_week[0]) == 1987


def test_shipped_config_file_holds_exactly_the_defaults():
    from_file = load_constellation_config(ROOT / "config" / "gnss" / "constellation.yaml")
    default = parse_constellation_config({})
    skip = {"almanac", "almanac_path"}
    for name in from_file.__dataclass_fields__:
        if name not in skip:
            assert getattr(from_file, name) == getattr(default, name), name
    assert np.array_equal(from_file.almanac.ref_gps_s, default.almanac.ref_gps_s)


def test_gps_week_numbers_match_the_rollover_dates():
    assert gps_seconds("1999-08-22") / 604800 == 1024
    assert gps_seconds("2019-04-07") / 604800 == 2048
    assert gps_seconds("2018-02-04") / 604800 == 1987
    assert gps_seconds("2018-02-15T12:00:00Z") - gps_seconds("2018-02-15T12:00:00") == 18.0


def test_ten_bit_week_resolves_to_the_full_week_nearest_the_hint():
    assert resolve_week(963, gps_seconds("2018-02-10")) == 1987
    assert resolve_week(963, gps_seconds("1998-06-01")) == 963
    assert resolve_week(10, gps_seconds("2019-05-01")) == 2058
    default = parse_constellation_config({"almanac": {"file": str(ALMANAC)}})  # no epoch given
    assert np.all(default.almanac.ref_gps_s == gps_seconds(REF_EPOCH))


def test_toa_from_the_following_week_puts_satellites_thousands_of_km_off(alm):
    t = gps_seconds("2018-02-10T20:00:00")
    right = satellite_states(alm, t).pos_ecef_m
    wrong = satellite_states(alm.with_toa_week(1988), t).pos_ecef_m
    off_km = np.linalg.norm(right - wrong, axis=-1) / 1e3
    assert np.median(off_km) > 2000.0
    with pytest.raises(SensorError, match="days from the almanac reference epoch"):
        parse_constellation_config({"almanac": {"toa_week": 1988}}, start_epoch="2018-02-10T20:00:00")


def test_reference_epoch_that_is_not_a_week_start_plus_toa_is_refused():
    with pytest.raises(SensorError, match="almanac.reference_epoch.*not the start of a GPS week"):
        parse_constellation_config({"almanac": {"reference_epoch": "2018-02-10T19:00:00"}})
    with pytest.raises(SensorError, match="implies toa week 1987, but toa_week says 1986"):
        parse_constellation_config({"almanac": {"reference_epoch": REF_EPOCH, "toa_week": 1986}},
                                   start_epoch="2018-02-05T00:00:00")


def test_sem_text_round_trips_the_yuma_almanac(alm):
    back = parse_sem(format_sem(alm), toa_week=1987)
    for name in ("prn", "health", "toa_s", "week10", "toa_week"):
        assert np.array_equal(getattr(back, name), getattr(alm, name)), name
    for name in ("e", "i0_rad", "omegadot_radps", "sqrt_a_sqrtm", "omega0_rad", "argp_rad", "m0_rad",
                 "af0_s", "af1_sps"):
        np.testing.assert_allclose(getattr(back, name), getattr(alm, name), rtol=1e-12, atol=1e-20)


def test_sem_record_converts_semicircles_and_the_inclination_offset():
    text = """1 TEST.AL3
963 589824

1
63
0
 7.31992721557617E-03  8.81958009145512E-03 -2.45563569490296E-09
 5.15363183593750E+03 -2.37553000465300E-01  1.95459127490110E-01
-9.91340160361431E-01 -2.76565551757812E-05 -3.63797880709171E-12
0
11
"""
    a = parse_sem(text, toa_week=1987)
    assert a.prn.tolist() == [1] and a.health.tolist() == [0]
    assert a.i0_rad[0] == pytest.approx((0.30 + 8.81958009145512e-03) * np.pi, rel=1e-12)
    assert a.i0_rad[0] == pytest.approx(0.9701853241, abs=1e-6)  # the YUMA value of PRN 1
    assert a.omega0_rad[0] == pytest.approx(-0.7462947611, abs=1e-6)
    assert a.m0_rad[0] == pytest.approx(-3.114386965, abs=1e-6)
    assert a.argp_rad[0] == pytest.approx(0.614052959, abs=1e-6)
    assert a.omegadot_radps[0] == pytest.approx(-0.7714607059e-8, rel=1e-9)


@pytest.mark.parametrize(("text", "match"), [
    ("**** PRN 1\nID: 01\nColour: 3\n", "unknown YUMA label 'Colour'"),
    ("**** PRN 1\nID: 01\nHealth: x\n", "Health: 'x' is not a number"),
    ("**** PRN 1\nID: 01\nHealth: 0\n", "lacks"),
    ("ID: 01\n", "before the first"),
])
def test_bad_yuma_text_names_the_line_and_the_field(text, match):
    with pytest.raises(SensorError, match=match):
        parse_yuma(text, toa_week=1987)


def test_bad_sem_header_and_record_count_are_refused():
    with pytest.raises(SensorError, match="bad SEM header"):
        parse_sem("x y\nz\n1 2 3", toa_week=1)
    with pytest.raises(SensorError, match="header says 2 records"):
        parse_sem("2 X\n963 589824\n" + " ".join(["0"] * 14), toa_week=1)


# ----------------------------------------------------------------------------- orbits
def test_satellite_radius_is_about_26560_km(alm):
    t = gps_seconds(REF_EPOCH) + np.arange(0.0, 86400.0, 600.0)[:, None]
    r_km = np.linalg.norm(satellite_states(alm, t).pos_ecef_m, axis=-1) / 1e3
    assert abs(r_km.mean() - 26560.0) < RADIUS_TOL_KM
    a_km = alm.sqrt_a_sqrtm**2 / 1e3
    assert np.all(r_km <= a_km * (1 + alm.e) + 1e-6) and np.all(r_km >= a_km * (1 - alm.e) - 1e-6)


def test_orbital_period_is_about_11_h_58_min(alm):
    # follow PRN 1 in an Earth-centred inertial frame and find its return near 12 h
    t = gps_seconds(REF_EPOCH) + np.arange(0.0, 13 * 3600.0, 5.0)
    p = satellite_states(alm.select([1]), t[:, None]).pos_ecef_m[:, 0, :]
    th = OMEGA_E_RADPS * (t - t[0])
    eci = np.stack([np.cos(th) * p[:, 0] - np.sin(th) * p[:, 1], np.sin(th) * p[:, 0] + np.cos(th) * p[:, 1],
                    p[:, 2]], axis=-1)
    late = t - t[0] > 10 * 3600
    k = np.flatnonzero(late)[np.argmin(np.linalg.norm(eci[late] - eci[0], axis=1))]
    period_min = (t[k] - t[0]) / 60.0
    assert abs(period_min - (11 * 60 + 58)) < PERIOD_TOL_MIN


def test_satellite_velocity_is_the_derivative_of_position(alm):
    t = gps_seconds(REF_EPOCH) + np.array([[0.0], [3600.0]])
    st = satellite_states(alm, t)
    h = 1.0  # GPS seconds near 1.2e9 resolve 0.24 us: a longer step keeps the difference exact enough
    fd = (satellite_states(alm, t + h).pos_ecef_m - satellite_states(alm, t - h).pos_ecef_m) / (2 * h)
    np.testing.assert_allclose(st.vel_ecef_mps, fd, atol=2e-3)
    drift_fd = (satellite_states(alm, t + h).clock_s - satellite_states(alm, t - h).clock_s) / (2 * h)
    np.testing.assert_allclose(st.clock_drift_sps, drift_fd, atol=1e-15)


def test_transit_time_is_consistent_with_the_rotated_range(alm):
    t = np.array([gps_seconds(REF_EPOCH) + 600.0])
    rx, r_enu = _site(*TURIN, 1)
    st = transmit_states(alm, t, rx)
    rng = np.linalg.norm(st.pos_ecef_m - rx[:, None, :], axis=-1)
    assert st.tau_s is not None
    np.testing.assert_allclose(rng, C_MPS * st.tau_s, atol=1e-3)
    _, el, _, _ = az_el(rx, st.pos_ecef_m, r_enu)
    up = el > 0
    assert np.all((st.tau_s[up] > 0.064) & (st.tau_s[up] < 0.09))  # 20,200 km overhead .. 25,800 km at the horizon
    # Sagnac: the rotation during transit moves each satellite by up to ~40 m
    plain = satellite_states(alm, t[:, None] - st.tau_s).pos_ecef_m
    shift = np.linalg.norm(plain - st.pos_ecef_m, axis=-1)
    np.testing.assert_allclose(shift, OMEGA_E_RADPS * st.tau_s * np.hypot(plain[..., 0], plain[..., 1]), rtol=1e-6)


# ----------------------------------------------------------------------------- geometry
def test_azimuth_elevation_match_pymap3d(alm):
    t = gps_seconds(REF_EPOCH) + np.arange(0.0, 3600.0, 900.0)
    rx, r_enu = _site(*TURIN, t.size)
    st = transmit_states(alm, t, rx)
    az, el, rng, _ = az_el(rx, st.pos_ecef_m, r_enu)
    p = st.pos_ecef_m
    az_r, el_r, rng_r = pymap3d.ecef2aer(p[..., 0], p[..., 1], p[..., 2], TURIN[0], TURIN[1], TURIN[2])
    np.testing.assert_allclose(np.degrees(el), el_r, atol=1e-7)
    np.testing.assert_allclose(rng, rng_r, rtol=1e-12)
    daz = (np.degrees(az) - az_r + 180.0) % 360.0 - 180.0
    assert np.abs(daz).max() < 1e-6


def test_visible_count_over_a_day_at_mid_latitude_is_6_to_14_at_5_deg(alm):
    t = gps_seconds("2018-02-10T00:00:00") + np.arange(0.0, 86400.0, 120.0)
    rx, r_enu = _site(*TURIN, t.size)
    _, el, _, _ = az_el(rx, transmit_states(alm, t, rx).pos_ecef_m, r_enu)
    in_view = (el >= np.radians(5.0)).sum(axis=1)
    assert in_view.min() >= 6 and in_view.max() <= 14
    assert np.ptp(in_view) >= 2  # the sky changes over the day


def test_dop_equals_an_independent_computation_from_the_same_geometry(alm):
    t = gps_seconds(REF_EPOCH) + np.array([0.0, 5000.0])
    rx, r_enu = _site(*TURIN, t.size)
    st = transmit_states(alm, t, rx)
    _, el, _, los = az_el(rx, st.pos_ecef_m, r_enu)
    used = el >= np.radians(5.0)
    d = dops(los, used)
    p = st.pos_ecef_m
    for k in range(t.size):
        az_d, el_d, _ = pymap3d.ecef2aer(p[k, :, 0], p[k, :, 1], p[k, :, 2], *TURIN)
        sel = el_d >= 5.0
        a, e = np.radians(az_d[sel]), np.radians(el_d[sel])
        g = np.column_stack([np.cos(e) * np.sin(a), np.cos(e) * np.cos(a), np.sin(e), np.ones(sel.sum())])
        q = np.linalg.inv(g.T @ g)
        assert d.gdop[k] == pytest.approx(np.sqrt(np.trace(q)), rel=1e-9)
        assert d.pdop[k] == pytest.approx(np.sqrt(q[0, 0] + q[1, 1] + q[2, 2]), rel=1e-9)
        assert d.hdop[k] == pytest.approx(np.sqrt(q[0, 0] + q[1, 1]), rel=1e-9)
        assert d.vdop[k] == pytest.approx(np.sqrt(q[2, 2]), rel=1e-9)
        assert d.tdop[k] == pytest.approx(np.sqrt(q[3, 3]), rel=1e-9)


def test_dop_is_undefined_below_four_satellites():
    los = np.zeros((1, 3, 3))
    los[0, :, 2] = 1.0
    assert np.isnan(dops(los, np.ones((1, 3), bool)).pdop[0])


def test_mask_is_constant_or_periodic_piecewise_linear_in_azimuth():
    assert np.degrees(ElevationMask.constant(7.0).elevation_rad(np.radians([0.0, 200.0]))).tolist() == \
        pytest.approx([7.0, 7.0])
    m = ElevationMask.from_config([[0.0, 10.0], [90.0, 30.0], [180.0, 10.0]])
    got = np.degrees(m.elevation_rad(np.radians([45.0, 90.0, 270.0, 359.0])))
    np.testing.assert_allclose(got, [20.0, 30.0, 10.0, 10.0], atol=1e-9)
    with pytest.raises(SensorError, match="must increase strictly"):
        ElevationMask.from_config([[90.0, 5.0], [10.0, 5.0]])
    with pytest.raises(SensorError, match="allowed: a number"):
        ElevationMask.from_config("high")  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- atmosphere
NIELL_5DEG_RANGE = (9.5, 11.5)


def test_niell_mapping_is_1_at_zenith_and_about_10_at_5_deg():
    zen, low = np.radians(90.0), np.radians(5.0)
    for lat in (15.0, 45.0, -45.0, 70.0):
        assert niell_dry(zen, lat, 0.0, 41.0) == pytest.approx(1.0, abs=1e-9)
        assert niell_wet(zen, lat) == pytest.approx(1.0, abs=1e-9)
        assert NIELL_5DEG_RANGE[0] < niell_dry(low, lat, 0.0, 41.0) < NIELL_5DEG_RANGE[1]
        assert NIELL_5DEG_RANGE[0] < niell_wet(low, lat) < NIELL_5DEG_RANGE[1]
    el = np.radians(np.arange(5.0, 90.0, 5.0))
    assert np.all(np.diff(niell_dry(el, 45.0, 0.0, 41.0)) < 0)
    # height correction: the dry mapping grows with height at low elevation
    assert niell_dry(low, 45.0, 3000.0, 41.0) > niell_dry(low, 45.0, 0.0, 41.0)


def test_zenith_delays_have_the_textbook_magnitudes():
    assert zenith_hydrostatic_delay_m(101325.0, 45.0, 0.0) == pytest.approx(2.3069, abs=2e-3)
    zwd = zenith_wet_delay_m(20.0, 0.6)
    assert 0.05 < zwd < 0.3


def test_klobuchar_is_the_5_ns_floor_at_night_and_larger_by_day():
    t_day = gps_seconds("2018-02-10T00:00:00")
    night = klobuchar_delay_m(45.0, 0.0, 0.0, np.radians(90.0), t_day + 2 * 3600.0)
    f_zenith = 1.0 + 16.0 * (0.53 - 0.5) ** 3
    assert night == pytest.approx(5e-9 * f_zenith * C_MPS, rel=1e-12)
    day = klobuchar_delay_m(45.0, 0.0, 0.0, np.radians(90.0), t_day + 14 * 3600.0)
    low = klobuchar_delay_m(45.0, 0.0, 0.0, np.radians(10.0), t_day + 14 * 3600.0)
    assert day > night and low > 2.0 * day


# ----------------------------------------------------------------------------- error processes
def test_receiver_clock_allan_variance_matches_h0_and_h_2():
    h0, h_2 = 2e-19, 2e-20
    clk = ReceiverClock(h0, h_2, 0.0, 0.0)
    dt = 1.0
    n = 200_000
    bias, _ = clk.step(np.r_[0.0, np.full(n - 1, dt)], np.random.default_rng(5))
    for m in (1, 50):
        tau = m * dt
        x = bias[::m]
        avar = np.mean((x[2:] - 2 * x[1:-1] + x[:-2]) ** 2) / (2 * tau**2)
        expect = h0 / (2 * tau) + (2 * np.pi**2 / 3) * h_2 * tau
        assert avar == pytest.approx(expect, rel=0.15), m


def test_gauss_markov_has_the_configured_sigma_and_correlation_time():
    gm = GaussMarkov((2,), [1.0, 3.0], 10.0)
    x = gm.step(np.r_[0.0, np.full(199_999, 0.1)], np.random.default_rng(2))
    np.testing.assert_allclose(x.std(axis=0), [1.0, 3.0], rtol=0.1)
    lag = 100  # 10 s = tau
    rho = np.corrcoef(x[:-lag, 0], x[lag:, 0])[0, 1]
    assert rho == pytest.approx(np.exp(-1.0), abs=0.08)


def test_error_processes_give_the_same_numbers_batch_by_batch():
    dt = np.r_[0.0, np.full(99, 0.1)]
    whole_gm, part_gm = GaussMarkov((3,), 1.0, 5.0), GaussMarkov((3,), 1.0, 5.0)
    whole_clk, part_clk = ReceiverClock(2e-19, 2e-20, 1e-6, 1e-8), ReceiverClock(2e-19, 2e-20, 1e-6, 1e-8)
    r1, r2, r3, r4 = (np.random.default_rng(9) for _ in range(4))
    a = whole_gm.step(dt, r1)
    b = np.concatenate([part_gm.step(dt[:37], r2), part_gm.step(dt[37:], r2)])
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    ca = whole_clk.step(dt, r3)[0]
    cb = np.concatenate([part_clk.step(dt[:50], r4)[0], part_clk.step(dt[50:], r4)[0]])
    np.testing.assert_allclose(ca, cb, rtol=0, atol=1e-20)


def test_dll_jitter_follows_the_early_late_formula():
    cn0 = 10 ** 4.5
    expect = np.sqrt(1.0 * 0.5 / (2 * cn0) * (1 + 2 / (0.02 * cn0 * 1.5))) * CHIP_LENGTH_M
    assert dll_sigma_m(45.0, 1.0, 0.5, 0.02) == pytest.approx(expect, rel=1e-12)
    assert dll_sigma_m(35.0, 1.0, 0.5, 0.02) > 3 * dll_sigma_m(45.0, 1.0, 0.5, 0.02)


# ----------------------------------------------------------------------------- config errors
@pytest.mark.parametrize(("block", "match"), [
    ({"filter": "lsq"}, r"^chip\.yaml: field 'constellation\.filter': unknown value 'lsq'; allowed: wls, ekf, ukf$"),
    ({"colour": 1}, "field 'constellation.colour': unknown key 'colour'; allowed: almanac, start_epoch"),
    ({"errors": {"multipath": {"tau_s": -1}}}, r"'constellation\.errors\.multipath\.tau_s': -1 out of range; allowed: \(0"),
    ({"errors": {"orbit": {"sigma_rac_m": [1, 2]}}}, "'constellation.errors.orbit.sigma_rac_m': must be a list of 3 numbers"),
    ({"errors": {"orbit": {"sigma_rac_m": [1, -2, 3]}}}, r"'constellation\.errors\.orbit\.sigma_rac_m\[1\]': -2 out of range"),
    ({"use_unhealthy": "yes"}, "'constellation.use_unhealthy': must be true or false, got 'yes'"),
    ({"mask_deg": [[10, 5], [5, 5]]}, "field 'constellation.mask_deg': mask.azimuth_deg"),
    ({"start_epoch": "2018-03-30T00:00:00"}, r"^chip\.yaml: field 'constellation\.start_epoch': \+4\d\.\d\d days from "
                                             r"the almanac reference epoch; allowed within \+-5 days"),
    ({"start_epoch": "yesterday"}, r"^chip\.yaml: field 'constellation\.start_epoch': 'yesterday' is not a date; use"),
    ({"almanac": {"reference_epoch": "2018-02-30T00:00:00"}},
     r"^chip\.yaml: field 'constellation\.almanac\.reference_epoch': '2018-02-30T00:00:00': day is out of range"),
    ({"almanac": {"file": "nope.yuma"}}, "field 'constellation.almanac.file': 'nope.yuma' not found"),
    ({"weighting": {"sigma_rr_mps": {"value": 1.0, "unit": "cm/s"}}}, "'constellation.weighting.sigma_rr_mps.unit': unit 'cm/s'; this key takes 'm/s'"),
])
def test_bad_constellation_block_names_the_key_and_the_allowed_values(block, match):
    with pytest.raises(SensorError, match=match):
        parse_constellation_config(block, source="chip.yaml")


def test_errors_none_switches_every_source_off():
    cfg = parse_constellation_config({"errors": "none"})
    for name in ("receiver_clock", "satellite_clock", "orbit", "troposphere", "ionosphere", "multipath",
                 "code_noise", "doppler"):
        assert getattr(cfg, name).enabled is False


def test_ecef_to_lla_matches_pymap3d_from_the_ground_to_gps_altitude():
    from hil_sensors.models.gnss_constellation.geometry import ecef_to_lla

    rng = np.random.default_rng(0)
    lat, lon = rng.uniform(-89.9, 89.9, 2000), rng.uniform(-180.0, 180.0, 2000)
    alt = rng.uniform(-500.0, 2.7e7, 2000)
    x, y, z = pymap3d.geodetic2ecef(lat, lon, alt)
    la, lo, al = ecef_to_lla(np.stack([x, y, z], axis=-1))
    assert np.abs(la - lat).max() < 1e-10 and np.abs(al - alt).max() < 1e-6
    assert np.abs((lo - lon + 180.0) % 360.0 - 180.0).max() < 1e-10


def test_a_bad_constellation_block_names_the_line_in_the_chip_file_or_the_gnss_file(tmp_path: Path):
    from hil_sensors.models.config import find_chip_file, load_sensor_config
    from hil_sensors.models.gnss_constellation.adapter import make_receiver

    chip = find_chip_file("ublox_m8n").read_text().replace("fidelity: simple", "fidelity: constellation")
    n = len(chip.splitlines())
    bad = tmp_path / "gnss.yaml"
    bad.write_text(chip + "constellation:\n  filter: ekf\n  errors:\n    multipath: {tau_s: -1}\n")
    cfg = load_sensor_config(bad)  # the chip reader keeps the block (and its lines) for the receiver
    with pytest.raises(SensorError, match=rf"gnss\.yaml:{n + 4}: field 'constellation\.errors\.multipath\.tau_s': "
                       r"-1 out of range"):
        make_receiver(cfg)
    own = tmp_path / "own.yaml"  # a file of its own, the block's keys at the top level
    own.write_text("filter: ekf\nmask_deg: 5.0\nuse_unhealthy: 1\n")
    with pytest.raises(SensorError, match=r"own\.yaml:3: field 'constellation\.use_unhealthy': must be true or false"):
        load_constellation_config(own)
    wrapped = tmp_path / "wrapped.yaml"  # a file of its own holding a constellation: block
    wrapped.write_text("constellation:\n  filter: ekf\n  start_epoch: yesterday\n")
    with pytest.raises(SensorError, match=r"wrapped\.yaml:3: field 'constellation\.start_epoch': 'yesterday' is not"):
        load_constellation_config(wrapped)


def test_a_bad_start_epoch_outside_a_file_names_the_parameter():
    cfg = parse_constellation_config({})
    with pytest.raises(SensorError, match=r"^start_epoch: 'noon' is not a date") as bad_date:
        cfg.with_start_epoch("noon")
    assert bad_date.value.field == "start_epoch"
    with pytest.raises(SensorError, match=r"^start_epoch: \+30\.\d\d days from the almanac reference epoch"):
        cfg.with_start_epoch(cfg.start_epoch_gps_s + 30 * 86400.0)
