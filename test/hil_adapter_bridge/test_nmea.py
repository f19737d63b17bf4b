"""NMEA 0183 sentences (chips/nmea.py): checksums against published sentences, every builder decoded by
pynmea2 (an independent parser, checksum verified), fix / no-fix forms, hemispheres and rounding. The
chip's power-on output over the UART is tested in test_chip_ublox_m8n.py."""

from __future__ import annotations

import dataclasses
from datetime import UTC, datetime

import numpy as np
import pynmea2
import pytest

from hil_adapter_bridge.chips import GnssSolution
from hil_adapter_bridge.chips.nmea import (
    NMEA_BUILDERS,
    gga,
    gll,
    gsa,
    gsv,
    nmea_checksum,
    rmc,
    sentence,
    txt,
    vtg,
)

UTC0 = datetime(2025, 6, 1, 12, 0, 0, tzinfo=UTC)
DEG_TOL = 1e-7  # ddmm.mmmmm: 1e-5 minutes = 1.7e-7 deg; the builders round to it


def solution(**kw: object) -> GnssSolution:
    base = GnssSolution(
        t_ns=1_250_000_000, lat_deg=47.3977419, lon_deg=8.5455938, height_m=535.123, hmsl_m=488.456,
        vel_ned_mps=(3.0, 4.0, 0.1), fix_type=3, num_sv=6, pdop=1.3, hdop=0.7, vdop=1.1,
        sv_gnss_id=np.zeros(6, np.uint8), sv_id=np.array([2, 5, 13, 29, 30, 31], np.uint8),
        sv_cno_dbhz=np.array([42.0, 38.0, 33.0, 0.0, 25.4, 40.0]),
        sv_elev_deg=np.array([60.0, 35.0, 20.0, 5.0, 12.0, 77.0]),
        sv_azim_deg=np.array([45.0, 130.0, 250.0, 310.0, 359.6, 2.0]),
        sv_used=np.array([True, True, True, False, True, True]), sv_pr_res_m=np.zeros(6))
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]


def parse(raw: bytes) -> pynmea2.NMEASentence:
    assert raw.startswith(b"$") and raw.endswith(b"\r\n")
    return pynmea2.parse(raw.decode("ascii").strip(), check=True)


@pytest.mark.parametrize(
    ("line", "cs"),
    [  # the textbook examples (NMEA 0183 references, e.g. gpsd's and the NMEA FAQ)
        ("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,", "47"),
        ("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W", "6A"),
    ],
)
def test_checksum_is_the_xor_between_dollar_and_star(line: str, cs: str) -> None:
    assert nmea_checksum(line) == cs
    assert sentence(line) == f"${line}*{cs}\r\n".encode("ascii")


def test_gga_carries_position_altitude_quality_and_geoid_separation() -> None:
    p = parse(gga(solution(), UTC0))
    assert p.talker == "GP" and p.sentence_type == "GGA"
    assert p.latitude == pytest.approx(47.3977419, abs=DEG_TOL)
    assert p.longitude == pytest.approx(8.5455938, abs=DEG_TOL)
    assert p.altitude == pytest.approx(488.5) and p.altitude_units == "M"  # 0.1 m
    assert float(p.geo_sep) == pytest.approx(535.123 - 488.456, abs=0.05)
    assert p.gps_qual == 1 and p.num_sats == "06" and float(p.horizontal_dil) == 0.7
    assert p.timestamp.isoformat()[:15] == "12:00:01.250000"  # hhmmss.ss of t_ns after the start


def test_rmc_vtg_and_gll_carry_speed_course_and_date() -> None:
    sol = solution()  # 3 m/s north, 4 m/s east: 5 m/s towards 053.13 deg
    r = parse(rmc(sol, UTC0))
    assert r.status == "A" and r.datestamp.isoformat() == "2025-06-01"
    assert r.spd_over_grnd == pytest.approx(5.0 / 0.514444, abs=1e-3)
    assert r.true_course == pytest.approx(53.13, abs=0.005)
    assert r.latitude == pytest.approx(47.3977419, abs=DEG_TOL)
    v = parse(vtg(sol, UTC0))
    assert float(v.true_track) == pytest.approx(53.13, abs=0.005)
    assert float(v.spd_over_grnd_kts) == pytest.approx(5.0 / 0.514444, abs=1e-3)
    assert float(v.spd_over_grnd_kmph) == pytest.approx(18.0, abs=1e-3)
    g = parse(gll(sol, UTC0))
    assert g.status == "A" and g.longitude == pytest.approx(8.5455938, abs=DEG_TOL)


def test_gsa_lists_the_used_satellites_and_the_dops() -> None:
    p = parse(gsa(solution(), UTC0))
    assert p.mode == "A" and p.mode_fix_type == "3"
    assert [p.sv_id01, p.sv_id02, p.sv_id03, p.sv_id04, p.sv_id05, p.sv_id06] == ["2", "5", "13", "30", "31", ""]
    assert (float(p.pdop), float(p.hdop), float(p.vdop)) == (1.3, 0.7, 1.1)


def test_gsv_splits_the_sky_four_satellites_per_message() -> None:
    raw = gsv(solution(), UTC0)
    lines = raw.split(b"\r\n")[:-1]
    assert len(lines) == 2  # 6 satellites: 4 + 2
    first, second = (parse(ln + b"\r\n") for ln in lines)
    assert (first.num_messages, first.msg_num, first.num_sv_in_view) == ("2", "1", "06")
    assert (first.sv_prn_num_1, first.elevation_deg_1, first.azimuth_1, first.snr_1) == ("02", "60", "045", "42")
    assert first.sv_prn_num_4 == "29" and first.snr_4 == ""  # no signal: an empty C/N0 field
    assert (second.msg_num, second.sv_prn_num_1, second.azimuth_1) == ("2", "30", "000")  # 359.6 rounds to 0
    assert second.snr_1 == "25"


def test_without_a_fix_the_sentences_say_so() -> None:
    sol = solution(fix_ok=False, fix_type=0)
    g = parse(gga(sol, UTC0))
    assert g.gps_qual == 0 and g.lat == "" and g.lon == ""
    assert parse(rmc(sol, UTC0)).status == "V"
    assert parse(gll(sol, UTC0)).status == "V"
    assert parse(vtg(sol, UTC0)).faa_mode == "N"
    assert parse(gsa(sol, UTC0)).mode_fix_type == "1"


def test_southern_and_western_positions_and_minute_rounding() -> None:
    p = parse(gga(solution(lat_deg=-33.8688197, lon_deg=-151.2092955), UTC0))
    assert (p.lat_dir, p.lon_dir) == ("S", "W")
    assert p.latitude == pytest.approx(-33.8688197, abs=DEG_TOL)
    assert p.longitude == pytest.approx(-151.2092955, abs=DEG_TOL)
    # 59.999999 minutes would print as 60.00000: carried into the degrees instead
    q = parse(gga(solution(lat_deg=47.99999999, lon_deg=8.99999999), UTC0))
    assert q.lat == "4800.00000" and q.lon == "00900.00000"


def test_talker_and_txt() -> None:
    assert parse(gga(solution(), UTC0, talker="GN")).talker == "GN"
    t = parse(txt("u-blox AG - www.u-blox.com"))
    assert t.sentence_type == "TXT" and t.text == "u-blox AG - www.u-blox.com"
    assert set(NMEA_BUILDERS) == {"GGA", "GLL", "GSA", "GSV", "RMC", "VTG"}
    for name, build in NMEA_BUILDERS.items():
        assert parse(build(solution(), UTC0).split(b"\r\n")[0] + b"\r\n").sentence_type == name
