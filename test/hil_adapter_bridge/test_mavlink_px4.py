"""PX4 MAVLink HIL units: pressure altitude, HIL_GPS fields, actuator controls, fields_updated groups."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_adapter_bridge.mavlink import px4


def test_fields_updated_groups_are_the_bits_px4_tests():
    assert px4.FIELDS_ACCEL == 0b111 and px4.FIELDS_GYRO == 0b111 << 3 and px4.FIELDS_MAG == 0b111 << 6
    assert px4.FIELDS_BARO == (1 << 9) | (1 << 11) | (1 << 12) and px4.FIELDS_DIFF_PRESSURE == 1 << 10


@pytest.mark.parametrize(("pressure_pa", "alt_m"), [(101325.0, 0.0), (89874.6, 1000.0), (54019.9, 5000.0)])
def test_pressure_altitude_matches_the_isa_table(pressure_pa, alt_m):
    assert px4.pressure_altitude_m(pressure_pa) == pytest.approx(alt_m, abs=0.5)


def test_hil_gps_carries_px4_units():
    g = px4.hil_gps_from_fix(2_500_000_123, 47.3977419, 8.5455938, 488.12, [1.0, -2.0, 0.5], 1.25, 2.5, 3, 11)
    assert (g.time_usec, g.fix_type, g.satellites_visible) == (2_500_000, 3, 11)
    assert (g.lat_dege7, g.lon_dege7, g.alt_mm) == (473977419, 85455938, 488120)
    assert (g.eph_cm, g.epv_cm) == (125, 250)
    assert (g.vn_cmps, g.ve_cmps, g.vd_cmps, g.vel_cmps) == (100, -200, 50, 224)
    assert g.cog_cdeg == round((math.degrees(math.atan2(-2.0, 1.0)) % 360) * 100)


def test_hil_gps_reports_an_unknown_course_when_standing_still_and_no_fix_as_1():
    g = px4.hil_gps_from_fix(0, 0.0, 0.0, 0.0, [0.01, 0.0, 0.0], 1.0, 1.0, 0, 0)
    assert g.cog_cdeg == px4.COG_UNKNOWN and g.fix_type == 1


def test_hil_gps_saturates_instead_of_wrapping():
    g = px4.hil_gps_from_fix(0, 1.0, 1.0, 0.0, [500.0, 0.0, -500.0], 1e6, float("inf"), 3, 300)
    assert (g.eph_cm, g.epv_cm, g.vn_cmps, g.vd_cmps, g.satellites_visible) == (65535, 65535, 32767, -32767, 255)


def test_actuator_controls_read_armed_and_lockstep_from_mode_and_flags():
    c = px4.HilActuatorControls.from_fields(10, [0.2, -1.5, float("nan")] + [0.0] * 13, 129, 1, n_channels=4)
    assert c.controls == (0.2, -1.0, 0.0, 0.0) and c.armed and c.lockstep
    c = px4.HilActuatorControls.from_fields(10, [0.0] * 16, 1, 0)
    assert not c.armed and not c.lockstep


def test_hil_sensor_args_are_in_pymavlink_order():
    s = px4.HilSensor(7, np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.array([0.1, 0.2, 0.3]),
                      1013.25, 0.0, 21.0, px4.FIELDS_ACCEL | px4.FIELDS_BARO, 0)
    assert s.args() == (7, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0.1, 0.2, 0.3, 1013.25, 0.0, 0.0, 21.0, 0x1A07, 0)
