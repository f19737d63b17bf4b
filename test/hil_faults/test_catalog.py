"""The catalogue: superset of the papers' and peers' modes, ranges and units."""

from __future__ import annotations

import pytest

from hil_faults.errors import FaultError
from hil_faults.models import catalog


def test_measurement_modes_cover_the_papers_and_px4_and_adahrs():
    m = set(catalog.modes("measurement"))
    papers = {"scale", "bias", "drift", "noise", "spike", "open", "short", "null", "temperature"}
    px4 = {"off", "stuck", "garbage", "wrong", "slow", "delayed", "intermittent"}
    assert papers | px4 <= m


def test_communication_and_receiver_modes_cover_eq_23_to_25_and_table_3():
    assert set(catalog.modes("communication")) == {"noise", "open", "short"}
    assert set(catalog.modes("receiver")) == {"filter_freeze", "pll_loss", "sat_loss", "mask_angle"}


def test_every_measurement_mode_has_a_stage_and_a_source():
    for spec in catalog.MODES["measurement"].values():
        assert spec.stage in ("pre", "post", "valid")
        assert spec.source and spec.description
        assert set(spec.quantities) == set(catalog.QUANTITIES)


def test_magnitude_ranges_and_units_follow_the_quantity():
    assert catalog.magnitude_range("measurement", "bias", "accel") == (-2000.0, 2000.0)
    assert catalog.magnitude_unit("measurement", "bias", "gyro") == "rad/s"
    assert catalog.magnitude_unit("measurement", "drift", "pressure") == "Pa/s"
    assert catalog.magnitude_unit("measurement", "temperature", "accel") == "degC/s"
    assert catalog.magnitude_range("communication", "noise") == (0.0, 1.0)


def test_kind_of_target_reads_the_instance_name():
    assert catalog.kind_of_target("imu0") == "imu"
    assert catalog.kind_of_target("gnss12") == "gnss"
    assert catalog.kind_of_target("baro") == "baro"
    assert catalog.kind_of_target("lidar0") is None
    assert catalog.kind_of_target("imuX") is None


def test_line_codes_round_trip():
    for i, name in enumerate(catalog.LINES, start=1):
        assert catalog.line_code(name) == i and catalog.line_name(i) == name
    assert catalog.line_code("all") == 0
    with pytest.raises(FaultError, match="unknown bus line 'can'; allowed: all, miso"):
        catalog.line_code("can")


def test_unknown_mode_error_lists_the_allowed_modes():
    with pytest.raises(FaultError, match="unknown fault mode 'x' for layer 'receiver'; allowed: filter_freeze"):
        catalog.mode_spec("receiver", "x")
