"""PX4's failure command table: codes as MAVLink defines them, every unit/type pair a valid fault case
or a refusal with a reason, instances, and the all-or-nothing execution on a real FaultSchedule."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from hil_faults.models import px4_failure as px4
from hil_faults.models.schedule import FaultSchedule

INSTANCES = {"imu": ["imu0", "imu1"], "mag": ["mag0"], "baro": ["baro0"], "gnss": ["gnss0"],
             "motor": ["motor0", "motor1", "motor2", "motor3"]}
TARGETS = {"imu0": "imu", "imu1": "imu", "mag0": "mag", "baro0": "baro", "gnss0": "gnss"}
ROOT = Path(__file__).resolve().parents[2]


def test_unit_and_type_codes_are_mavlinks():
    for name, code in px4.UNITS.items():
        assert getattr(mavlink2, f"FAILURE_UNIT_{'SENSOR' if code < 100 else 'SYSTEM'}_{name.upper()}") == code
    for name, code in px4.TYPES.items():
        assert getattr(mavlink2, f"FAILURE_TYPE_{name.upper()}") == code
    n_units = sum(1 for k in dir(mavlink2) if k.startswith("FAILURE_UNIT_") and not k.endswith("ENUM_END"))
    n_types = sum(1 for k in dir(mavlink2) if k.startswith("FAILURE_TYPE_") and not k.endswith("ENUM_END"))
    assert (len(px4.UNITS), len(px4.TYPES)) == (n_units, n_types)  # every MAVLink value has a row
    assert mavlink2.MAV_CMD_INJECT_FAILURE == px4.MAV_CMD_INJECT_FAILURE


@pytest.mark.parametrize("unit, ftype", list(itertools.product(px4.UNITS, px4.TYPES)))
def test_every_pair_is_valid_fault_cases_a_clear_or_unsupported_with_a_reason(unit, ftype):
    row = px4.mapping(unit, ftype)
    p = px4.plan(px4.UNITS[unit], float(px4.TYPES[ftype]), 1.0, INSTANCES)
    if row.unsupported:
        assert not row.cases and not row.clear
        assert p.result == px4.RESULT_UNSUPPORTED and row.unsupported in p.reason
        return
    assert p.result == px4.RESULT_ACCEPTED
    if ftype == "ok":
        assert row.clear and not p.faults
        return
    assert row.cases and len(p.faults) == len(row.cases)
    for f in p.faults:
        targets = None if f.layer == "actuator" else TARGETS
        f.validate(targets=targets)  # raises FaultError naming the field if the table were wrong
        assert f.fault_id.startswith(px4.owned_prefix(unit, f.target) + ftype)
        assert f.onset_s == 0.0 and f.duration_s == 0.0  # now (relative onset), open-ended


def test_chip_layer_where_the_unit_has_its_own_bus_measurement_where_the_bus_is_shared():
    assert {f.layer for f in px4.plan("mag", "off", 1, INSTANCES).faults} == {"communication"}
    assert px4.plan("baro", "garbage", 1, INSTANCES).faults[0].mode == "noise"
    off_gyro = px4.plan("gyro", "off", 1, INSTANCES).faults
    assert [(f.layer, f.mode, f.quantity) for f in off_gyro] == [("measurement", "off", "gyro")]
    assert px4.plan("motor", "off", 2, INSTANCES).faults[0].target == "motor1"


def test_instance_zero_is_every_instance_and_an_unknown_one_is_denied():
    assert px4.plan("accel", "stuck", 0, INSTANCES).targets == ("imu0", "imu1")
    assert px4.plan("accel", "stuck", 2, INSTANCES).targets == ("imu1",)
    p = px4.plan("accel", "stuck", 3, INSTANCES)
    assert p.result == px4.RESULT_DENIED and "1 = imu0, 2 = imu1" in p.reason
    for bad in (-1.0, 1.5, float("nan"), 256):
        q = px4.plan("mag", "off", bad, INSTANCES)
        assert q.result == px4.RESULT_DENIED and "param3" in q.reason
    assert px4.plan("gyro", "off", 2, {}).targets == ("imu1",)  # no list: named by number
    assert px4.plan("motor", "off", 0, {}).targets == ("motors",)


def test_unknown_codes_are_unsupported_and_unusable_numbers_denied():
    p = px4.plan(9.0, 1.0, 0, INSTANCES)
    assert p.result == px4.RESULT_UNSUPPORTED and "param1 FAILURE_UNIT" in p.reason and "gyro (0)" in p.reason
    p = px4.plan(0.0, 8.0, 0, INSTANCES)
    assert p.result == px4.RESULT_UNSUPPORTED and "param2 FAILURE_TYPE" in p.reason and "intermittent (7)" in p.reason
    assert px4.plan(float("nan"), 1.0, 0, INSTANCES).result == px4.RESULT_DENIED
    with pytest.raises(ValueError, match="field 'unit': unknown unit 'gyros'; allowed: gyro"):
        px4.unit_code("gyros")
    with pytest.raises(ValueError, match="field 'type': unknown type 'broken'; allowed: ok"):
        px4.type_code("broken")


class _Injector:
    """The injector as a real FaultSchedule (its validation, its duplicate-id rule), now = 12.5 s."""

    def __init__(self) -> None:
        self.s = FaultSchedule(TARGETS)
        self.ids, self.inject, self.clear = px4.schedule_calls(self.s, lambda: 12.5)

    def run(self, *args):  # type: ignore[no-untyped-def]
        return px4.execute(px4.plan(*args, INSTANCES), self.ids, self.inject, self.clear)


def test_execute_schedules_now_replaces_the_old_type_and_ok_clears_only_its_own_instance():
    inj = _Injector()
    out = inj.run("gyro", "stuck", 0)
    assert out.result == px4.RESULT_ACCEPTED and out.fault_ids == ["px4-gyro-imu0-stuck-1", "px4-gyro-imu1-stuck-1"]
    assert all(f.onset_s == 12.5 for f in inj.s.faults)  # onset = the injector's now
    assert inj.run("gyro", "stuck", 1).fault_ids == ["px4-gyro-imu0-stuck-2"]  # same command again: accepted
    assert inj.ids() == ["px4-gyro-imu1-stuck-1", "px4-gyro-imu0-stuck-2"]
    inj.run("gyro", "delayed", 1)  # replaces imu0's stuck
    inj.run("accel", "off", 1)
    assert sorted(inj.ids()) == ["px4-accel-imu0-off-1", "px4-gyro-imu0-delayed-1", "px4-gyro-imu1-stuck-1"]
    out = inj.run("gyro", "ok", 1)
    assert out.result == px4.RESULT_ACCEPTED and out.fault_ids == ["px4-gyro-imu0-delayed-1"]
    assert sorted(inj.ids()) == ["px4-accel-imu0-off-1", "px4-gyro-imu1-stuck-1"]
    assert inj.run("mag", "ok", 0).fault_ids == []  # nothing to clear: still accepted


def test_a_refusal_by_the_injector_is_denied_with_its_reason_and_changes_nothing():
    inj = _Injector()
    inj.s.targets = {"imu0": "imu"}  # an injector that knows only imu0: imu1 is refused
    out = inj.run("accel", "wrong", 0)
    assert out.result == px4.RESULT_DENIED and "unknown target 'imu1'" in out.reason
    assert inj.ids() == []  # imu0's fault, already in, was taken back


def test_the_readme_holds_the_generated_table():
    text = (ROOT / "src/hil_faults/README.md").read_text(encoding="utf-8")
    assert px4.markdown_table() in text
