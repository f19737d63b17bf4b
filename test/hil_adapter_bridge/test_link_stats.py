"""Sequence tracking: lost, duplicated, reordered, stale and restarted peers are told apart."""

from __future__ import annotations

from hil_adapter_bridge.link.stats import LinkStats, SequenceTracker


def feed(tracker: SequenceTracker, seqs):
    return [tracker.update(s) for s in seqs]


def test_in_order_traffic_counts_nothing_bad():
    t = SequenceTracker()
    assert set(feed(t, range(100))) == {"ok"}
    assert (t.received, t.lost, t.duplicated, t.reordered) == (100, 0, 0, 0)


def test_a_gap_counts_the_missing_numbers_as_lost():
    t = SequenceTracker()
    assert feed(t, [0, 1, 5, 6]) == ["ok", "ok", "gap", "ok"]
    assert t.lost == 3


def test_a_late_arrival_is_reordered_and_no_longer_lost():
    t = SequenceTracker()
    assert feed(t, [0, 2, 1, 3]) == ["ok", "gap", "reordered", "ok"]
    assert (t.lost, t.reordered, t.duplicated) == (0, 1, 0)


def test_a_repeat_is_a_duplicate_whether_recent_or_late():
    t = SequenceTracker()
    assert feed(t, [0, 1, 1, 2, 0]) == ["ok", "ok", "duplicate", "ok", "duplicate"]
    assert (t.duplicated, t.lost, t.reordered) == (2, 0, 0)


def test_the_counter_may_wrap_around_without_a_false_loss():
    t = SequenceTracker()
    assert feed(t, [2**32 - 2, 2**32 - 1, 0, 1]) == ["ok"] * 4
    assert t.lost == 0


def test_a_straggler_older_than_the_window_is_stale_and_changes_no_count():
    t = SequenceTracker(window=16)
    feed(t, range(100))
    assert t.update(10) == "stale"
    assert (t.lost, t.duplicated, t.reordered, t.stale) == (0, 0, 0, 1)


def test_a_huge_jump_is_a_restart_not_a_loss():
    t = SequenceTracker(restart_gap=1000)
    feed(t, range(50_000, 50_010))
    assert t.update(3) == "restart"
    assert feed(t, [4, 5]) == ["ok", "ok"]
    assert (t.restarts, t.lost) == (1, 0)


def test_link_stats_sort_rejections_into_corrupted_and_malformed():
    s = LinkStats()
    for reason in ("crc", "crc", "magic", "length"):
        s.reject(reason)
    s.bad_payload += 1
    c = s.counters()
    assert (c["corrupted"], c["malformed"]) == (2, 3)


def test_datagrams_from_another_sender_are_foreign_not_a_fault_of_the_link():
    s = LinkStats()
    for reason in ("sender", "sender", "sender", "crc", "magic"):
        s.reject(reason)
    c = s.counters()
    assert (c["foreign"], c["corrupted"], c["malformed"], c["owner_changes"]) == (3, 1, 1, 0)
