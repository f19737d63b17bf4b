"""PX4's driver loops over the chip emulators: values within one LSB, and bus faults reaching HIL_SENSOR."""

from __future__ import annotations

import numpy as np
import pytest

from hil_adapter_bridge.chips.ubx import GnssSolution
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.link.samples import BaroSample, ImuChunk, MagSample
from hil_adapter_bridge.mavlink import px4
from hil_adapter_bridge.mavlink.hil_bridge import MavlinkHil
from hil_adapter_bridge.mavlink.px4_drivers import ACCEL_MPS2_PER_LSB, GYRO_RADPS_PER_LSB, MAG_GAUSS_PER_LSB
from hil_faults.models.catalog import LINES
from hil_faults.models.fault import FaultCase

GYRO = np.array([0.1, -0.2, 0.3])
ACCEL = np.array([0.5, -0.4, -9.8])
MAG_T = np.array([2.0e-5, -3.0e-6, 4.0e-5])


def comm(fid, target, mode, line, onset_s, duration_s, **params):
    return FaultCase(fault_id=fid, target=target, layer="communication", mode=mode, onset_s=onset_s,
                     duration_s=duration_s, params={"line": LINES.index(line) + 1, **params})


def run(faults=(), steps=600, use_chips=True):
    """1 kHz IMU chunks (8 gyro / 4 accel), mag and baro at 100 Hz; returns the HIL_SENSOR list."""
    cf = CommFaults()
    cf.set_faults(faults)
    hil = MavlinkHil(None, cf, use_chips=use_chips)
    out = []
    for k in range(1, steps + 1):
        t = k * 1_000_000
        if k % 10 == 0:
            hil.on_mag(MagSample(t, MAG_T, 30.0))
            hil.on_baro(BaroSample(t, 95000.0, 21.5))
        sent = hil.on_imu(ImuChunk(t - 875_000, 125_000, 250_000, np.tile(GYRO, (8, 1)),
                                   np.tile(ACCEL, (4, 1)), 35.0))
        assert sent is not None and [m.sensor_id for m in sent] == [0]  # one IMU/mag/baro: id 0 only
        out.append(sent[0])
    return hil, cf, out


@pytest.fixture(scope="module")
def clean():
    return run()


def test_every_step_carries_accel_and_gyro_within_one_lsb(clean):
    _, _, msgs = clean
    assert all(m.fields_updated & (px4.FIELDS_ACCEL | px4.FIELDS_GYRO) == 0x3F for m in msgs)
    last = msgs[-1]
    assert np.all(np.abs(last.gyro_frd_radps - GYRO) <= GYRO_RADPS_PER_LSB)
    assert np.all(np.abs(last.accel_frd_mps2 - ACCEL) <= ACCEL_MPS2_PER_LSB)
    assert [m.time_usec for m in msgs[:3]] == [1000, 2000, 3000]


def test_mag_arrives_at_the_driver_rate_in_gauss_and_baro_in_hpa(clean):
    hil, _, msgs = clean
    mag_steps = [m for m in msgs if m.fields_updated & px4.FIELDS_MAG == px4.FIELDS_MAG]
    baro_steps = [m for m in msgs if m.fields_updated & px4.FIELDS_BARO == px4.FIELDS_BARO]
    assert 600 / 20 - 2 <= len(mag_steps) <= 600 / 20  # PX4 polls the IST8310 every 20 ms
    assert 600 / 10 * 3 / 4 - 3 <= len(baro_steps) <= 600 / 10 * 3 / 4  # D2, D1, D1, D1 every 10 ms
    assert np.all(np.abs(mag_steps[-1].mag_frd_gauss - MAG_T * 1e4) <= MAG_GAUSS_PER_LSB)
    assert baro_steps[-1].abs_pressure_hpa == pytest.approx(950.0, abs=0.01)
    assert baro_steps[-1].temperature_degc == pytest.approx(21.5, abs=0.01)
    assert baro_steps[-1].pressure_alt_m == pytest.approx(px4.pressure_altitude_m(95000.0))
    counters = hil.driver_counters()
    assert counters["imu0"]["bad_transfer"] == 0 and counters["mag0"]["no_data"] == 0


def test_without_chips_the_values_pass_straight(clean):
    _, _, msgs = run(steps=50, use_chips=False)
    assert np.allclose(msgs[-1].gyro_frd_radps, GYRO) and np.allclose(msgs[-1].accel_frd_mps2, ACCEL)
    assert sum(1 for m in msgs if m.fields_updated & px4.FIELDS_MAG) == 5


def test_a_stuck_high_bit_in_the_fifo_burst_shows_up_in_gyro_x_only_inside_its_window():
    # MISO byte 0 answers the F4 command; record 0 = bytes 1..12, GYRO_XOUT_H is byte 7
    fault = comm("f-gx", "imu0", "short", "miso", 0.2, 0.1, byte_offset=7, byte_count=1, bit_mask=0x40)
    _, cf, msgs = run([fault], steps=400)
    before, inside, after = msgs[150], msgs[250], msgs[350]
    for m in (before, after):
        assert abs(m.gyro_frd_radps[0] - GYRO[0]) <= GYRO_RADPS_PER_LSB
    n_records = 8  # one record of the step carries the flipped bit: +16384 LSB
    assert inside.gyro_frd_radps[0] - GYRO[0] == pytest.approx(16384 * GYRO_RADPS_PER_LSB / n_records, rel=1e-3)
    assert np.allclose(inside.gyro_frd_radps[1:], before.gyro_frd_radps[1:])
    assert np.allclose(inside.accel_frd_mps2, before.accel_frd_mps2)
    recs = cf.take_records()
    assert recs and all(r.chip == "icm20689" and r.fault_ids == ("f-gx",) and r.bus == "spi" for r in recs)


def test_an_open_miso_line_empties_the_imu_and_mag_keeps_flowing():
    fault = comm("f-open", "imu0", "open", "miso", 0.2, 0.1, bit_mask=0xFF)
    hil, _, msgs = run([fault], steps=400)
    inside = msgs[220:300]
    assert all(m.fields_updated & px4.FIELDS_GYRO == 0 for m in inside)
    assert any(m.fields_updated & px4.FIELDS_MAG == px4.FIELDS_MAG for m in inside)
    # PX4's register check reads 0x00 back: the driver resets the chip; after the window data resumes
    assert msgs[-1].fields_updated & px4.FIELDS_GYRO == px4.FIELDS_GYRO
    counters = hil.driver_counters()["imu0"]
    assert counters["resets"] >= 1 and counters["bad_register"] >= 1


def test_a_cleared_drdy_bit_on_sda_makes_px4_drop_every_mag_sample():
    # I2C read frame = data bytes then the address ACK slot: STAT1 is byte 0, DRDY bit 0
    fault = comm("f-drdy", "mag0", "open", "sda", 0.1, 0.2, byte_offset=0, byte_count=1, bit_mask=0x01)
    hil, _, msgs = run([fault], steps=400)
    assert not any(m.fields_updated & px4.FIELDS_MAG for m in msgs[120:299])  # window ends at 300 ms
    assert any(m.fields_updated & px4.FIELDS_MAG for m in msgs[320:])
    assert hil.driver_counters()["mag0"]["no_data"] >= 9


def test_a_zeroed_adc_word_on_the_baro_is_an_error_not_a_pressure():
    fault = comm("f-adc", "baro0", "open", "miso", 0.1, 0.2, bit_mask=0xFF)
    hil, _, msgs = run([fault], steps=400)
    assert not any(m.fields_updated & px4.FIELDS_BARO for m in msgs[115:300])
    assert any(m.fields_updated & px4.FIELDS_BARO for m in msgs[330:])
    assert hil.driver_counters()["baro0"]["no_data"] >= 15


def test_a_corrupted_nav_pvt_frame_is_dropped_like_px4_would():
    fault = comm("f-tx", "gnss0", "short", "tx", 1.0, 1.0, byte_offset=30, byte_count=1, bit_mask=0x01)
    cf = CommFaults()
    cf.set_faults([fault])
    hil = MavlinkHil(None, cf)
    sols = [GnssSolution(t_ns=int(t * 1e9), lat_deg=47.0, lon_deg=8.0, height_m=500.0, hmsl_m=450.0,
                         vel_ned_mps=(1.0, 0.0, 0.0)) for t in (0.5, 1.5, 2.5)]
    got = [hil.on_gnss(s) for s in sols]
    assert got[0] is not None and got[1] is None and got[2] is not None
    assert (got[0].lat_dege7, got[0].alt_mm, got[0].vn_cmps) == (470000000, 450000, 100)
    assert hil.stats.gps_dropped == 1
