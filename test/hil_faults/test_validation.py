"""Validation by range (issue 18 items 1, 2, 10; issue 16 item 4) and consumers that survive what slipped.

Pure: FaultCase.validate, the fault-list loader, the schedule's idempotent load, the next-transition
search the injector's timer waits on (checked against a brute-force scan of ``state_at``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_faults.errors import FaultError
from hil_faults.models import profile
from hil_faults.models.fault import MAX_RATE_HZ, MAX_TIME_S, FaultCase, axes_mask_from
from hil_faults.models.faultlist import parse_fault_source
from hil_faults.models.schedule import FaultSchedule, TickQueue, content_id, next_transition_ns

MS = 1_000_000
S = 1_000_000_000


def bias(**kw: object) -> FaultCase:
    base = dict(target="imu0", quantity="accel", mode="bias", magnitude=0.5, onset_s=10.0, duration_s=5.0)
    base.update(kw)
    return FaultCase(**base)  # type: ignore[arg-type]


def refused(f: FaultCase) -> FaultError:
    with pytest.raises(FaultError) as info:
        f.validate()
    return info.value


@pytest.mark.parametrize("bad, field, text", [
    (dict(onset_s=1e300), "onset_s", "allowed: [0, 1e+07] s"),
    (dict(duration_s=1e300), "duration_s", "allowed: [0, 1e+07] s"),
    (dict(profile="ramp", profile_time_s=1e12), "profile_time_s", "allowed: [0, 1e+07] s"),
    (dict(intermittency="periodic", period_s=1e12, duty=0.5), "period_s", "allowed: [0, 1e+07] s"),
    (dict(intermittency="periodic", period_s=1e-9, duty=0.5), "period_s", "at least one sample"),
    (dict(intermittency="periodic", period_s=1.0, duty=0.0), "duty", "allowed: (0, 1]"),
    (dict(intermittency="periodic", period_s=1.0, duty=1.5), "duty", "allowed: (0, 1]"),
    (dict(intermittency="random", rate_hz=1e9), "rate_hz", "allowed: (0, 10000] 1/s"),
    (dict(rate_hz=-1.0), "rate_hz", "out of range"),
    (dict(fault_id="x" * 256), "fault_id", "256 UTF-8 bytes; allowed: at most 255 (the FPGA link's limit)"),
    (dict(fault_id="é" * 128), "fault_id", "256 UTF-8 bytes"),
    (dict(fault_id="a\nb"), "fault_id", "control character"),
    (dict(target="imu0\x00"), "target", "control character"),
    (dict(mode="b" * 10_000), "mode", "at most 64"),
    (dict(axes_mask=44), "axes_mask", "44 has bits outside x=1 y=2 z=4"),
    (dict(axes_mask=300), "axes_mask", "out of range for a uint8 field (0..255)"),
])
def test_out_of_range_fields_are_refused_naming_the_field(bad, field, text):
    exc = refused(bias(**bad))
    assert exc.field == field and f"field '{field}'" in str(exc) and text in str(exc), str(exc)


def test_axes_mask_44_says_what_ros2cli_did_to_300():
    msg = str(refused(bias(axes_mask=44)))
    assert "a uint8 field: values above 255 wrap, so 300 sent from ros2cli arrives as 44" in msg
    assert "allowed: 0..7" in msg and "0 = all axes" in msg


def test_largest_allowed_values_are_accepted_and_convert():
    f = bias(onset_s=MAX_TIME_S, duration_s=MAX_TIME_S, intermittency="periodic", period_s=MAX_TIME_S,
             duty=1.0, fault_id="é" * 127 + "x").validate()
    assert f.end_ns == 2 * int(MAX_TIME_S) * S and f.state_at(f.onset_ns) == "active"
    assert bias(intermittency="periodic", period_s=1e-5, duty=0.5).validate().period_s == 1e-5


def test_a_long_string_is_not_echoed_whole():
    exc = refused(bias(target="imu" + "9" * 1_000_000))
    assert len(str(exc)) < 300


def test_unvalidated_huge_values_never_raise_in_consumers():
    """What slipped through (or was never validated) clamps: the window never opens, no OverflowError."""
    for f in (bias(onset_s=1e300), bias(duration_s=1e300, onset_s=1.0), bias(onset_s=math.inf),
              bias(onset_s=1.0, intermittency="periodic", period_s=1e300, duty=0.5),
              bias(onset_s=1.0, intermittency="periodic", period_s=1e12, duty=7.0),
              bias(onset_s=1.0, intermittency="random", rate_hz=1e300)):
        t = np.array([0, 2 * S, 10**18], dtype=np.int64)
        f.active(t)
        f.envelope(t)
        f.state_at(2 * S)
        next_transition_ns(f, 2 * S)
        assert f.range_problem() is not None
    assert not bias(onset_s=1e300).active([10**18])[0]


@pytest.mark.parametrize("field, lo, hi", [("onset_s", 0.0, MAX_TIME_S), ("duration_s", 0.0, MAX_TIME_S),
                                           ("profile_time_s", 0.0, MAX_TIME_S), ("period_s", 0.0, MAX_TIME_S),
                                           ("duty", 0.0, 1.0), ("rate_hz", 0.0, MAX_RATE_HZ)])
def test_range_problem_and_validate_agree_on_every_range_bound(field, lo, hi):
    for v in (lo, hi):
        assert bias(**{field: v}).range_problem() is None
    for v in (math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf), math.nan):
        f = bias(**{field: v})
        assert f.range_problem() is not None and field in f.range_problem()  # type: ignore[operator]
        assert refused(f).field == field


def test_random_intermittency_far_from_the_onset_does_not_recurse():
    """The switch parity before block 10^7 (the documented maximum) is a loop, not a 40,000-deep recursion,
    and it is the parity of every switch drawn since the onset (counted here straight from the draws)."""
    f = bias(onset_s=0.0, duration_s=0.0, intermittency="random", rate_hz=0.5, seed=3).validate()
    t = int(MAX_TIME_S) * S - 1  # the last ns of block 10^7 - 1: every switch of blocks 0 .. 10^7 - 1 is before it
    chunks, rest = divmod(int(MAX_TIME_S), profile._CHUNK_BLOCKS)
    n = 0
    for c in range(chunks + 1):  # per chunk of blocks the Poisson switch counts (the module docstring's rule)
        counts = np.random.default_rng([3, 0x7E1E, c]).poisson(0.5, profile._CHUNK_BLOCKS)
        n += int(counts[:rest].sum() if c == chunks else counts.sum())
    assert f.state_at(t) == ("active" if n % 2 == 0 else "inactive") == "active"


def test_from_dict_refuses_a_huge_integer_with_the_field():
    with pytest.raises(FaultError) as info:
        FaultCase.from_dict({"target": "imu0", "mode": "bias", "onset_s": 10**400})
    assert info.value.field == "onset_s"
    with pytest.raises(FaultError):
        axes_mask_from(300)


def test_the_fault_list_loader_refuses_the_same_values_with_file_line():
    text = "faults:\n  - {target: imu0, mode: bias, magnitude: 0.1, onset_s: 1.0e300}\n"
    with pytest.raises(FaultError) as info:
        parse_fault_source(text, source="<t>")
    assert "<t>:2: field 'faults[0].onset_s'" in str(info.value) and "allowed: [0, 1e+07] s" in str(info.value)


# -- idempotent loads ---------------------------------------------------------------------------------
TEXT = "faults:\n  - {target: imu0, mode: bias, magnitude: 0.1, onset_s: 30.0}\n" \
       "  - {target: imu0, mode: scale, magnitude: 1.1, onset_s: 31.0}\n"


def load(s: FaultSchedule, text: str, replace: bool = False):  # type: ignore[no-untyped-def]
    auto: set[str] = set()
    faults, targets = parse_fault_source(text, source="<t>", auto_ids=auto)
    return s.load(faults, 1.0, replace, targets, auto_ids=auto)


def test_loading_the_same_id_less_list_twice_is_idempotent():
    s = FaultSchedule()
    added, removed, unchanged = load(s, TEXT)
    assert [f.fault_id for f in added] == ["f1-bias", "f2-scale"] and not removed and not unchanged
    rev = s.revision
    added, removed, unchanged = load(s, TEXT)
    assert not added and not removed and [f.fault_id for f in unchanged] == ["f1-bias", "f2-scale"]
    assert s.revision == rev and [f.fault_id for f in s.faults] == ["f1-bias", "f2-scale"]
    added, removed, unchanged = load(s, TEXT, replace=True)  # replace with the same: nothing changes
    assert not added and not removed and s.revision == rev and len(s) == 2


def test_a_different_id_less_list_gets_content_ids_and_reloads_to_the_same_ids():
    s = FaultSchedule()
    load(s, TEXT)
    other = TEXT.replace("0.1", "0.2")
    added, _, _ = load(s, other)
    new_id = added[0].fault_id
    assert new_id.startswith("f1-bias-") and new_id == content_id(added[0].with_id("f1-bias"))
    assert [f.fault_id for f in added] == [new_id]  # f2-scale is the same fault: unchanged
    added, _, unchanged = load(s, other)
    assert not added and new_id in [f.fault_id for f in unchanged] and len(s) == 3


def test_a_given_id_taken_by_a_different_fault_is_still_refused():
    s = FaultSchedule()
    s.load([bias(fault_id="mine")], 1.0, False)
    with pytest.raises(FaultError) as info:
        s.load([bias(fault_id="mine", magnitude=0.7)], 1.0, False)
    assert "already scheduled" in str(info.value) and len(s) == 1


# -- the timer's next-transition search ---------------------------------------------------------------
CASES = [
    bias(onset_s=0.5, duration_s=2.0),
    bias(onset_s=0.5, duration_s=0.0),
    bias(onset_s=0.2, duration_s=2.5, intermittency="periodic", period_s=0.3, duty=0.4),
    bias(onset_s=0.2, duration_s=0.0, intermittency="periodic", period_s=0.05, duty=0.5),
    bias(onset_s=0.1, duration_s=2.9, intermittency="random", rate_hz=3.0, seed=7),
    bias(onset_s=0.0, duration_s=0.0, intermittency="random", rate_hz=40.0, seed=11),
]


@pytest.mark.parametrize("f", CASES, ids=lambda f: f"{f.intermittency}-{f.duration_s:g}")
def test_next_transition_is_never_after_a_state_change(f):
    """Brute force on a 1 ms grid: between t and next_transition_ns(t) the state does not change."""
    f = f.validate()
    t = np.arange(0, 3 * S, MS, dtype=np.int64)
    states = [f.state_at(int(x)) for x in t]
    changes = [int(t[i]) for i in range(1, len(t)) if states[i] != states[i - 1]]
    for i in range(0, len(t), 7):
        now = int(t[i])
        nxt = next_transition_ns(f, now)
        first = next((c for c in changes if c > now), None)
        if first is None:
            continue
        assert nxt is not None and nxt <= first, (now, nxt, first)


def test_tick_queue_pops_only_what_is_due_and_forgets_discarded():
    q = TickQueue()
    for i in range(1000):
        q.push(f"f{i}", i * MS)
    q.discard("f3")
    q.push("f5", 10 * S)  # moved later: the old entry is stale
    assert q.due(6 * MS) == ["f0", "f1", "f2", "f4", "f6"]
    assert q.next_ns() == 7 * MS and len(q) == 994
    assert q.due(10 * S)[-1] == "f5" and len(q) == 0


# -- consumers of a fault set -------------------------------------------------------------------------
def test_the_measurement_chain_survives_unvalidated_huge_values():
    """issue 18 item 1: period_s 1e12 killed imu0 ('Python int too large to convert to C long')."""
    from hil_faults.models.measurement import MeasurementFaults

    bad = [bias(fault_id="p", onset_s=0.0, intermittency="periodic", period_s=1e12, duty=0.5),
           bias(fault_id="o", onset_s=1e300), bias(fault_id="d", onset_s=0.0, duration_s=1e300),
           bias(fault_id="r", onset_s=0.0, intermittency="random", rate_hz=1e300)]
    m = MeasurementFaults(bad, "imu0", "accel", 3, 160.0)
    t = np.arange(0, 50 * MS, MS, dtype=np.int64)
    m.pre(t)
    u, valid = m.post(t, np.zeros((len(t), 3)))
    assert u.shape == (len(t), 3) and valid.all()
    ids, active = m.labels(t)
    assert dict(zip(ids, active.any(axis=1), strict=True))["o"] == False  # noqa: E712 - never opens


def test_faults_from_set_leaves_out_what_no_consumer_can_convert():
    pytest.importorskip("hil_msgs", reason="hil_msgs not importable (source scripts/env.sh)")
    from hil_faults.conversions import fault_set_msg, faults_from_set

    good = bias(fault_id="ok").validate()
    slipped = [bias(fault_id="x" * 300), bias(fault_id="huge", onset_s=1e300),
               bias(fault_id="per", intermittency="periodic", period_s=1e12, duty=0.5)]
    dropped: list[tuple[str, str]] = []
    got = faults_from_set(fault_set_msg([good, *slipped], 1, 0), dropped)
    assert got == (good,)
    assert [d[0] for d in dropped] == ["x" * 255, "huge", "per"]
    assert "255 UTF-8 bytes" in dropped[0][1] and "onset_s" in dropped[1][1] and "period_s" in dropped[2][1]
