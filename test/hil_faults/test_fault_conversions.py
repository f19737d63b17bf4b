"""FaultCase <-> hil_msgs conversions (FaultCase, FaultSet, FaultEvent)."""

from __future__ import annotations

import pytest

try:
    from hil_msgs.msg import FaultCase as FaultCaseMsg
    from hil_msgs.msg import FaultEvent
    HAVE_MSGS = True
except ImportError:  # pragma: no cover
    HAVE_MSGS = False
if HAVE_MSGS:  # the project's modules import unguarded: a broken import fails, never skips
    from hil_common.stamps import stamp_from_ns, stamp_to_ns
    from hil_faults.conversions import (
        event_msg,
        event_name,
        fault_from_msg,
        fault_set_msg,
        fault_to_msg,
        faults_from_set,
    )

from hil_faults.errors import FaultError
from hil_faults.models.fault import FaultCase

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_MSGS, reason="hil_msgs not importable (source scripts/env.sh)")]

F = FaultCase(fault_id="a", target="imu0", quantity="accel", axes_mask=5, layer="measurement", mode="spike",
              magnitude=40.0, params={"samples": 3.0, "train_period_s": 0.5}, profile="ramp", profile_time_s=1.0,
              onset_s=2.5, duration_s=3.0, intermittency="periodic", period_s=1.0, duty=0.5, rate_hz=0.0,
              seed=2**64 - 1)


def test_fault_case_round_trips_through_the_message():
    m = fault_to_msg(F)
    assert list(m.param_keys) == ["samples", "train_period_s"] and list(m.param_values) == [3.0, 0.5]
    assert fault_from_msg(m) == F


def test_empty_profile_and_intermittency_mean_step_and_none():
    m = FaultCaseMsg(target="imu0", mode="bias")
    f = fault_from_msg(m)
    assert f.profile == "step" and f.intermittency == "none" and f.layer == "measurement"


def test_unpaired_or_duplicate_params_are_refused():
    m = fault_to_msg(F)
    m.param_values = [1.0]
    with pytest.raises(FaultError, match="field 'param_values': 1 values for 2 param_keys"):
        fault_from_msg(m)
    m.param_keys, m.param_values = ["ber", "ber"], [0.1, 0.2]
    with pytest.raises(FaultError, match="field 'param_keys': duplicate keys ber"):
        fault_from_msg(m)


def test_fault_set_and_event_messages_carry_sim_stamps():
    s = fault_set_msg([F, F.with_id("b")], revision=7, t_ns=12_345_678_901)
    assert s.revision == 7 and (s.header.stamp.sec, s.header.stamp.nanosec) == (12, 345_678_901)
    assert [f.fault_id for f in faults_from_set(s)] == ["a", "b"]
    cached = fault_to_msg(F)  # the injector passes its converted-once messages: carried as they are
    s = fault_set_msg([cached, F.with_id("b")], revision=2**32 + 3, t_ns=0, frame_id="map")
    assert s.faults[0] is cached and s.faults[1] == fault_to_msg(F.with_id("b"))
    assert s.revision == 3 and s.header.frame_id == "map"
    e = event_msg("active", 10_000_000_000, F, "window open")
    assert e.event == FaultEvent.ACTIVE and e.t_ns == 10_000_000_000 and e.fault_id == "a"
    assert event_name(e.event) == "active" and e.fault.mode == "spike"
    assert stamp_to_ns(stamp_from_ns(5_000_000_001)) == 5_000_000_001
    with pytest.raises(FaultError, match="unknown event 'boom'; allowed: armed, active"):
        event_msg("boom", 0)
