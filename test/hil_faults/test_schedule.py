"""The fault schedule's one switch search: the injector's per-tick events and the runner's whole-run events."""

from __future__ import annotations

import pytest

from hil_faults.models.fault import FaultCase
from hil_faults.models.schedule import fault_events, switch_time, tick_events

MS = 1_000_000


def bias(**kw: object) -> FaultCase:
    base = dict(fault_id="f1", target="imu0", mode="bias", magnitude=0.5, onset_s=0.4, duration_s=0.3)
    base.update(kw)
    return FaultCase(**base)  # type: ignore[arg-type]


def ticks(f: FaultCase, period_ns: int, end_ns: int) -> list[tuple[int, str, str]]:
    """What fault_injector's timer publishes ticking every ``period_ns`` from 0 to ``end_ns``."""
    state, out = "armed", []
    for lo in range(0, end_ns, period_ns):
        state, events = tick_events(f, state, lo, lo + period_ns)
        out += events
    return out


def test_the_switch_is_found_to_the_nanosecond():
    f = bias(intermittency="periodic", period_s=0.1, duty=0.5)  # on 400-450 ms, off 450-500 ms, ...
    assert switch_time(f, 430 * MS, 470 * MS, False) == 450 * MS
    assert switch_time(f, 470 * MS, 530 * MS, True) == 500 * MS
    assert switch_time(f, 0, 420 * MS, True) == 400 * MS  # the onset itself, not a bisection near it


@pytest.mark.parametrize("period_ms", [7, 10, 23])
def test_ticks_report_the_exact_transition_times_whatever_the_tick(period_ms):
    f = bias(intermittency="periodic", period_s=0.1, duty=0.5)
    got = ticks(f, period_ms * MS, 1000 * MS)
    assert got == [(400 * MS, "active", "window open"), (450 * MS, "inactive", "intermittency off"),
                   (500 * MS, "active", "intermittency on"), (550 * MS, "inactive", "intermittency off"),
                   (600 * MS, "active", "intermittency on"), (650 * MS, "inactive", "intermittency off"),
                   (700 * MS, "inactive", "window closed")]
    runner = [(t, e, d) for t, e, _, d in fault_events([f], 1000 * MS, armed_detail="x") if e != "armed"]
    assert runner == got  # the offline runner's events are the node's


def test_a_window_shorter_than_a_tick_still_opens_and_closes():
    f = bias(onset_s=0.401, duration_s=0.002)
    assert ticks(f, 10 * MS, 500 * MS) == [(401 * MS, "active", "window open"), (403 * MS, "inactive", "window closed")]


def test_time_going_back_before_the_onset_rearms():
    f = bias()
    state, _ = tick_events(f, "armed", 390 * MS, 410 * MS)
    assert state == "active"
    state, events = tick_events(f, state, 410 * MS, 5 * MS)
    assert (state, events) == ("armed", [(5 * MS, "armed", "sim time went back before the onset")])


def test_a_permanent_fault_opens_once_and_never_closes():
    f = bias(duration_s=0.0)
    assert ticks(f, 10 * MS, 1000 * MS) == [(400 * MS, "active", "window open")]
    assert [e for _, e, _, _ in fault_events([f], 1000 * MS, armed_detail="x")] == ["armed", "active"]
