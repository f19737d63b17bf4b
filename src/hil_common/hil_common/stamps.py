"""Sim time in integer nanoseconds <-> ``builtin_interfaces/Time`` (the one implementation)."""

from __future__ import annotations

from builtin_interfaces.msg import Time

__all__ = ["NS_PER_S", "stamp_from_ns", "stamp_to_ns"]

NS_PER_S = 1_000_000_000


def stamp_from_ns(t_ns: int) -> Time:
    """``builtin_interfaces/Time`` of sim time ``t_ns``; a negative time is clamped to 0 (a ROS stamp
    is unsigned; sim time starts at 0)."""
    t = max(int(t_ns), 0)
    return Time(sec=t // NS_PER_S, nanosec=t % NS_PER_S)


def stamp_to_ns(stamp: Time) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)
