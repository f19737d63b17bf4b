"""recorder: record live topics into a rosbag2 (MCAP or sqlite3) through raw subscriptions.

Design: one ``raw=True`` subscription per recorded topic, so a message arrives as its CDR bytes
and goes into the bag without being deserialised (hil_campaigns.bag.BagWriter, rosbags underneath).
Topics are the ``types`` given (``topic=pkg/msg/Type``, subscribed at once) plus every topic on
the graph that matches a ``topics`` pattern (fnmatch) and no ``exclude`` pattern, found by a
discovery timer. The subscription QoS follows the publishers: best effort if any publisher is,
transient local if all are (and for the ``latched`` topics), else reliable; depth ``qos_depth``.
Fast CDR leaves the alignment padding of a message uninitialised, so with ``canonical`` (default)
the padding is zeroed before writing: the bag is then a pure function of the message content.
The log time of a message is its receive time on the node clock (``stamp_source: receive``, as
rosbag2 does; sim time with ``use_sim_time``) or its ``header.stamp`` (``header``) for types
whose first field is a ``std_msgs/Header``. ``~/counts`` (std_msgs/String, JSON, latched)
reports the counts every ``status_period_s``; they also go into the bag's custom metadata
(``hil.recorder.counts``) and the log when the bag is closed (destroy_node, SIGINT, SIGTERM).

Loss on a crash is bounded: the bag writer writes a chunk at least every ``flush_period_s`` of
wall time (on the next message, or from a timer when the topics are quiet) or every ``flush_mb``,
and hands it to the OS, so a recorder killed with SIGKILL loses at most that; ``hil bag repair``
then writes the summary and metadata.yaml from the chunks in the file. At close the counts (in the
log, ``~/counts`` and ``hil.recorder.counts``) are the file's, so metadata.yaml and the MCAP agree
whichever signal stopped the node. Each topic's log times are non-decreasing in the bag: a message
stamped earlier than the previous one on its topic (``stamp_source: header``) is written at the
previous log time and counted (``hil.recorder.clamped``). With ``end_s`` > 0 (node clock, sim time
with ``use_sim_time``) a recorder stopped before that time marks the bag incomplete
(``hil.incomplete``: the time reached and the reason), which ``hil report`` states first.
A graph event (``/hil/graph/events``: ``hil launch`` saw a node die; hil_campaigns.graph_events) is
recorded like any topic, logged, collected into ``hil.graph.events`` with its log time, and
answered at once on ``~/counts``, so the launcher knows the bag has it before it stops the graph.

Flow control (issue 16: a recorder that loses nothing): ``~/progress`` (std_msgs/Int64, latched) is
the oldest of the newest log times [ns] written on the ``progress_topics`` (default ``/hil/truth``;
-1 while one has none), published each time it has advanced by ``progress_period_s`` (so a
dynamics ``recorder_lead_s`` must exceed that plus the largest batch of a progress topic, e.g. the
IMU's 10 samples: 0.05 > 0.01 + 0.01 s by default); -1 first means
"ready": published once the first progress topic has a matched publisher and at least
``ready_subscribers`` subscriptions (the graph's sensor nodes and the recorder: their publishers
exist by then) and no new topic appeared for ``ready_settle_s``, so every topic of the graph is
subscribed before the first sample. A lockstep dynamics_node with
``recorder_progress`` set does not run more than ``recorder_lead_s`` of sim time past it: the
simulation slows down to the recorder's pace instead of the recorder dropping samples. Loss is
counted, not assumed away: for every topic whose log times lie on one grid (every step between
messages a multiple of the smallest, e.g. a 1 kHz sensor with header stamps), the messages missing
from that grid between its first and last are ``hil.recorder.lost`` (topic -> count, all topics
on a grid listed, 0 included) with the grid steps in ``hil.recorder.grid_ns``.
"""

from __future__ import annotations

import fnmatch
import importlib
import json
import math
import struct
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Nodetype, Qos, QosDurability, QosReliability
from std_msgs.msg import Int64, String

from hil_campaigns.bag import QOS_LATCHED, QOS_RELIABLE, STORAGES, BagWriter, canonical_cdr
from hil_campaigns.bag.types import ensure_type, typestore
from hil_campaigns.bag.writer import signals_held
from hil_campaigns.errors import CampaignError
from hil_campaigns.graph_events import GRAPH_EVENTS_KEY, GRAPH_EVENTS_TOPIC, LOST_KEY, describe, string_of_cdr
from hil_common.rosenv import run_node

__all__ = ["Recorder", "main"]

_STAMP_SOURCES = ("receive", "header")
_COMPRESSION = ("none", "zstd")
_HEADER_STAMP = struct.Struct("<iI")  # header.stamp right after the 4-byte CDR header
_DRAIN_MAX = 256  # messages taken from one subscription per executor callback (see Recorder._drain)


def _message_class(msgtype: str) -> Any:
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _bag_qos(reliable: bool, latched: bool, depth: int) -> Qos:
    base = QOS_LATCHED if latched else QOS_RELIABLE
    return base._replace(depth=depth, reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
                         durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE)


class Recorder(Node):
    """Records topics into one bag; ``counts`` per topic, ``close()`` finishes the bag."""

    def __init__(self, node_name: str = "recorder", *, custom_data: Mapping[str, str] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.add_on_set_parameters_callback(self._on_set)
        self._declare()
        p = self._params()
        output = p["output"] or str(Path("runs") / time.strftime("rec_%Y%m%d_%H%M%S"))
        self.store = typestore()
        self.bag = BagWriter(output, storage=p["storage"], store=self.store, custom_data=custom_data,
                             compression=None if p["compression"] == "none" else p["compression"],
                             flush_period_s=float(p["flush_period_s"]),
                             flush_bytes=int(round(float(p["flush_mb"]) * (1 << 20)))).open()
        self.path = self.bag.path
        self.counts: dict[str, int] = {}
        self.clamped: dict[str, int] = {}  # messages stamped before the previous one of their topic
        self._last_t: dict[str, int] = {}
        self._end_ns = int(round(float(p["end_s"]) * 1e9))
        self._incomplete: tuple[str, int | None] | None = None
        self._subs: dict[str, Any] = {}
        self._header_first: dict[str, bool] = {}
        self.graph_events: list[dict[str, Any]] = []  # hil.graph.events, with the log time t_s
        self._closed = False
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._status_pub = self.create_publisher(String, "~/counts", latched)
        self._progress_pub = self.create_publisher(Int64, "~/progress", latched)
        self._own = {self.resolve_topic_name("~/counts"), self.resolve_topic_name("~/progress")}
        self._progress_topics = list(p["progress_topics"])
        self._progress_topic = self._progress_topics[0] if self._progress_topics else ""
        self._progress_set = frozenset(self._progress_topics)
        self._ready_subscribers = int(p["ready_subscribers"])
        self._progress_period_ns = int(round(float(p["progress_period_s"]) * 1e9))
        self._progress_sent = -1
        self._ready_settle_s = float(p["ready_settle_s"])
        self._ready = False
        self._last_new_topic = time.monotonic()
        self._grid: dict[str, list[int]] = {}  # topic -> [first t, last t, gcd of steps, smallest step]
        for entry in p["types"]:
            topic, _, msgtype = entry.partition("=")
            self.record(topic.strip(), msgtype.strip())
        self._discover()
        # the recorder's own timers run on wall time (steady), also with use_sim_time: sim time may stand
        # still until the recorder is ready (flow control), and a chunk is due every flush_period_s of wall time
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p["discovery_period_s"], self._discover, clock=wall)
        if p["status_period_s"] > 0:
            self.create_timer(p["status_period_s"], self.publish_counts, clock=wall)
        self.create_timer(min(0.25, float(p["flush_period_s"]) / 2), self._flush_due, clock=wall)
        self.get_logger().info(f"recording to {self.path} ({p['storage']})")

    # ------------------------------------------------------------------ parameters
    def _declare(self) -> None:
        def desc(text: str, *, read_only: bool = True) -> ParameterDescriptor:
            return ParameterDescriptor(description=text, read_only=read_only)

        self.declare_parameter("output", "", desc("bag directory to create (must not exist); empty = runs/rec_<time>"))
        self.declare_parameter("storage", "mcap", desc("rosbag2 storage: mcap | sqlite3"))
        self.declare_parameter("compression", "none", desc("chunk/message compression: none | zstd"))
        self.declare_parameter("topics", ["/hil/*"], desc(
            "fnmatch patterns of topics to record when discovered", read_only=False))
        self.declare_parameter("exclude", [""], desc("fnmatch patterns never recorded", read_only=False))
        self.declare_parameter("types", [""], desc("topics recorded from the start, 'topic=pkg/msg/Type' each"))
        self.declare_parameter("latched", ["/hil/faults/set"], desc(
            "topics subscribed transient local (latched state), fnmatch patterns"))
        self.declare_parameter("qos_depth", 2000, desc("subscription history depth [messages], 1..100000 (2000: a 2 s stall of this process at 1 kHz loses nothing)"))
        self.declare_parameter("discovery_period_s", 0.2, desc("graph discovery period [s], 0.01..60"))
        self.declare_parameter("status_period_s", 1.0, desc("~/counts publish period [s], 0 = off, 0..3600"))
        self.declare_parameter("stamp_source", "receive", desc(
            "bag log time: receive (node clock, sim time with use_sim_time) | header (header.stamp)"))
        self.declare_parameter("canonical", True, desc("zero the CDR alignment padding before writing"))
        self.declare_parameter("flush_period_s", 1.0, desc(
            "a chunk is written at least this often [s of wall time], 0.05..60: what SIGKILL can lose"))
        self.declare_parameter("flush_mb", 4.0, desc("a chunk is written when this much is buffered [MiB], 0.01..1024"))
        self.declare_parameter("progress_topics", ["/hil/truth"], desc(
            "~/progress is the oldest of the newest log times written on these topics ([''] = no progress)"))
        self.declare_parameter("ready_subscribers", 0, desc(
            "ready once the first progress topic has this many subscriptions (this recorder's included), 0..1000"))
        self.declare_parameter("progress_period_s", 0.01, desc(
            "~/progress is published when it advanced by this much [s of log time], 0..60"))
        self.declare_parameter("ready_settle_s", 1.0, desc(
            "~/progress says ready (-1) once no new topic appeared for this long [s of wall time], 0..60"))
        self.declare_parameter("end_s", 0.0, desc(
            "time [s, node clock] at which the recording is complete; stopped before it, the bag is marked "
            "incomplete; 0 = no configured end, 0..1e9"))

    def _params(self) -> dict[str, Any]:
        names = ("output", "storage", "compression", "topics", "exclude", "types", "latched", "qos_depth",
                 "discovery_period_s", "status_period_s", "stamp_source", "canonical", "flush_period_s",
                 "flush_mb", "end_s", "progress_topics", "progress_period_s", "ready_settle_s", "ready_subscribers")
        out = {n: self.get_parameter(n).value for n in names}
        for key in ("topics", "exclude", "types", "latched", "progress_topics"):
            out[key] = [v for v in (out[key] or []) if v]
        return out

    @staticmethod
    def _check(param: Parameter) -> str | None:
        v = param.value
        checks = {
            "storage": lambda: v in STORAGES or f"storage: {v!r} is not one of {', '.join(STORAGES)}",
            "compression": lambda: v in _COMPRESSION or f"compression: {v!r} is not one of {', '.join(_COMPRESSION)}",
            "stamp_source": lambda: v in _STAMP_SOURCES or f"stamp_source: {v!r} is not one of receive, header",
            "qos_depth": lambda: 1 <= v <= 100_000 or f"qos_depth: {v} outside 1..100000",
            "discovery_period_s": lambda: 0.01 <= v <= 60 or f"discovery_period_s: {v} outside 0.01..60 s",
            "status_period_s": lambda: 0 <= v <= 3600 or f"status_period_s: {v} outside 0..3600 s",
            "flush_period_s": lambda: 0.05 <= v <= 60 or f"flush_period_s: {v} outside 0.05..60 s",
            "flush_mb": lambda: 0.01 <= v <= 1024 or f"flush_mb: {v} outside 0.01..1024 MiB",
            "end_s": lambda: 0 <= v <= 1e9 or f"end_s: {v} outside 0..1e9 s",
            "progress_period_s": lambda: 0 <= v <= 60 or f"progress_period_s: {v} outside 0..60 s",
            "ready_settle_s": lambda: 0 <= v <= 60 or f"ready_settle_s: {v} outside 0..60 s",
            "ready_subscribers": lambda: 0 <= v <= 1000 or f"ready_subscribers: {v} outside 0..1000",
            "types": lambda: all(not e or ("=" in e and e.count("/") >= 3) for e in v)
            or f"types: entries must read 'topic=pkg/msg/Type', got {list(v)}",
        }
        if param.name in checks:
            ok = checks[param.name]()
            return None if ok is True else str(ok)
        return None

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.type_ == ParameterType.PARAMETER_NOT_SET:
                continue
            reason = self._check(param)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ subscriptions
    def record(self, topic: str, msgtype: str, *, publishers: Sequence[Any] = ()) -> None:
        """Start recording ``topic`` of ``msgtype`` (idempotent)."""
        if topic in self._subs or self._closed:
            return
        try:
            ensure_type(self.store, msgtype)
            cls = _message_class(msgtype)
        except (CampaignError, ImportError, AttributeError, ValueError) as exc:
            self.get_logger().error(f"cannot record {topic}: type {msgtype}: {exc}")
            self._subs[topic] = None
            return
        p = self._params()
        latched = any(fnmatch.fnmatchcase(topic, pat) for pat in p["latched"])
        reliable = True
        if publishers:
            reliable = all(info.qos_profile.reliability != ReliabilityPolicy.BEST_EFFORT for info in publishers)
            latched = latched or all(info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                     for info in publishers)
        depth = int(p["qos_depth"])
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        self.bag.add_topic(topic, msgtype, qos=_bag_qos(reliable, latched, depth))
        fields = self.store.get_msgdef(msgtype).fields
        self._header_first[topic] = bool(fields) and fields[0][1] == (Nodetype.NAME, "std_msgs/msg/Header")
        self.counts[topic] = 0
        canonical = bool(p["canonical"])
        by_header = p["stamp_source"] == "header" and self._header_first[topic]

        def on_message(raw: bytes, topic: str = topic, msgtype: str = msgtype) -> None:
            self._write(topic, msgtype, raw, canonical, by_header)
            self._drain(topic, msgtype, canonical, by_header)

        self._subs[topic] = self.create_subscription(cls, topic, on_message, qos, raw=True)
        self._last_new_topic = time.monotonic()
        self.get_logger().info(f"recording {topic} [{msgtype}] {'latched' if latched else ''}".rstrip())

    def _write(self, topic: str, msgtype: str, raw: bytes, canonical: bool, by_header: bool) -> None:
        if self._closed:
            return
        if by_header and len(raw) >= 12:
            sec, nsec = _HEADER_STAMP.unpack_from(raw, 4)
            t_ns = max(0, sec * 1_000_000_000 + nsec)
        else:
            t_ns = self.get_clock().now().nanoseconds
        last = self._last_t.get(topic, 0)
        if t_ns < last:  # strict readers want each topic's log times non-decreasing
            t_ns = last
            self.clamped[topic] = self.clamped.get(topic, 0) + 1
        self._last_t[topic] = t_ns
        try:
            data = canonical_cdr(raw, msgtype, self.store) if canonical else raw
        except Exception as exc:  # a malformed message is counted by its absence and logged, never raised
            self.get_logger().error(f"{topic}: cannot canonicalise a {len(raw)}-byte message: {exc}")
            return
        self.bag.write_raw(topic, t_ns, data)
        self.counts[topic] += 1
        grid = self._grid.get(topic)
        if grid is None:
            self._grid[topic] = [t_ns, t_ns, 0, 0]
        elif t_ns > grid[1]:
            step = t_ns - grid[1]
            grid[1] = t_ns
            grid[2] = math.gcd(grid[2], step)
            grid[3] = step if grid[3] == 0 else min(grid[3], step)
        if self._ready and topic in self._progress_set:
            mark = min(self._last_t.get(t, -1) for t in self._progress_topics)
            if mark >= 0 and (self._progress_sent < 0 or mark >= self._progress_sent + self._progress_period_ns):
                self._progress_sent = mark
                self._progress_pub.publish(Int64(data=mark))
        if topic == GRAPH_EVENTS_TOPIC:
            self._graph_event(raw, t_ns)

    def _drain(self, topic: str, msgtype: str, canonical: bool, by_header: bool) -> None:
        """Take what else is waiting on ``topic`` now, up to ``_DRAIN_MAX`` messages, without a round
        through the executor: rclpy rebuilds its wait set for every message it hands out, which costs
        more than writing one (bench_recorder.py --alone: 10,700 messages per CPU s with one message per
        wait, 62,000-78,000 with the drain)."""
        sub = self._subs.get(topic)
        if sub is None:
            return
        for _ in range(_DRAIN_MAX):
            if self._closed:
                return
            try:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
            except Exception:  # noqa: BLE001 - a subscription destroyed at shutdown: the executor's turn again
                return
            if got is None:
                return
            self._write(topic, msgtype, got[0], canonical, by_header)

    def _graph_event(self, raw: bytes, t_ns: int) -> None:
        try:
            event = json.loads(string_of_cdr(raw))
        except ValueError:
            event = None
        if not isinstance(event, dict):
            event = {"event": "unreadable", "text": string_of_cdr(raw)[:200]}
        event["t_s"] = t_ns * 1e-9
        self.graph_events.append(event)
        self.get_logger().warning(f"graph event: {describe(event)}")
        self.publish_counts()  # the launcher waits for this before it stops the graph

    def _discover(self) -> None:
        if self._closed:
            return
        p = self._params()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._own or not types:
                continue
            if not any(fnmatch.fnmatchcase(topic, pat) for pat in p["topics"]):
                continue
            if any(fnmatch.fnmatchcase(topic, pat) for pat in p["exclude"]):
                continue
            self.record(topic, types[0], publishers=self.get_publishers_info_by_topic(topic))
        self._check_ready()

    def _check_ready(self) -> None:
        """Say ready (``~/progress`` -1) once the progress topic has a publisher matched and the topic set
        has settled."""
        if self._ready or not self._progress_topic:
            return
        sub = self._subs.get(self._progress_topic)
        if sub is None or sub.get_publisher_count() < 1:
            return
        if self.count_subscribers(self._progress_topic) < self._ready_subscribers:
            return
        if time.monotonic() - self._last_new_topic < self._ready_settle_s:
            return
        self._ready = True
        self._progress_pub.publish(Int64(data=-1))
        self.get_logger().info(f"ready: {len(self._subs)} topics subscribed; progress on {self._progress_topic}")

    def lost(self) -> tuple[dict[str, int], dict[str, int]]:
        """(lost, grid_ns): per topic on a grid (every step a multiple of the smallest), the messages
        missing from it between the first and the last written, and the grid step [ns]."""
        lost: dict[str, int] = {}
        grid_ns: dict[str, int] = {}
        for topic, (first, last, gcd, smallest) in self._grid.items():
            if smallest <= 0 or gcd != smallest:
                continue  # fewer than two distinct times, or not on one grid: loss unknown
            lost[topic] = (last - first) // smallest + 1 - self.counts.get(topic, 0)
            grid_ns[topic] = smallest
        return lost, grid_ns

    # ------------------------------------------------------------------ status and close
    def counts_json(self) -> str:
        return json.dumps({"bag": str(self.path), "messages": sum(self.counts.values()), "topics": self.counts},
                          sort_keys=True)

    def publish_counts(self) -> None:
        if not self._closed:
            self._status_pub.publish(String(data=self.counts_json()))

    def _flush_due(self) -> None:
        if not self._closed:
            self.bag.flush_due()

    def mark_incomplete(self, reason: str, t_reached_ns: int | None = None) -> None:
        """Close the bag marked incomplete (``hil.incomplete``): ``reason`` and the time reached
        (default: the node clock now)."""
        self._incomplete = (reason, t_reached_ns)

    def close(self) -> dict[str, int]:
        """Finish the bag (metadata, index) and return the counts (the file's); safe to call twice."""
        if not self._closed:
            self._closed = True
            with signals_held():
                self.counts.update(self.bag.file_counts())
                self.bag.set_custom_data("hil.recorder.counts", self.counts_json())
                if self.clamped:
                    self.bag.set_custom_data("hil.recorder.clamped", json.dumps(self.clamped, sort_keys=True))
                lost, grid_ns = self.lost()
                self.bag.set_custom_data(LOST_KEY, json.dumps(lost, sort_keys=True))
                self.bag.set_custom_data("hil.recorder.grid_ns", json.dumps(grid_ns, sort_keys=True))
                if self.graph_events:
                    self.bag.set_custom_data(GRAPH_EVENTS_KEY, json.dumps(self.graph_events, sort_keys=True))
                now_ns = self._now_ns()
                if self._incomplete is None and self._end_ns and now_ns < self._end_ns:
                    self._incomplete = (f"the recorder stopped at {now_ns * 1e-9:.3f} s, before its configured "
                                        f"end_s {self._end_ns * 1e-9:.3f} s", now_ns)
                if self._incomplete is not None:
                    reason, t_reached = self._incomplete
                    self.bag.mark_incomplete(reason, now_ns if t_reached is None else t_reached)
                self.bag.close()
            total = sum(self.counts.values())
            per_topic = ", ".join(f"{t}: {n}" for t, n in sorted(self.counts.items()))
            note = "" if self._incomplete is None else f"; marked incomplete: {self._incomplete[0]}"
            try:
                self.get_logger().info(f"bag {self.path} closed: {total} messages ({per_topic}){note}")
            except Exception:  # noqa: BLE001 - the logger after rclpy's shutdown: the bag is closed, say it plainly
                print(f"bag {self.path} closed: {total} messages ({per_topic}){note}", file=sys.stderr)
        return dict(self.counts)

    def _now_ns(self) -> int:
        try:
            return int(self.get_clock().now().nanoseconds)
        except Exception:  # noqa: BLE001 - a clock of a context already shut down
            return max(self._last_t.values(), default=0)

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    status = run_node(Recorder, args if args is not None else sys.argv, errors=(CampaignError,))
    if status:
        raise SystemExit(status)

if __name__ == "__main__":
    main()
