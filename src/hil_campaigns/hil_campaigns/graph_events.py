"""Graph events: what happened to the node graph itself during a recording (a node died).

``hil launch`` publishes one ``std_msgs/String`` (JSON) on ``/hil/graph/events`` (reliable, transient
local) when a node of the graph exits on its own; the recorder writes it into the bag like any
``/hil/*`` topic (log time: its clock, sim time in the launched graph) and collects the events into
the bag's custom metadata ``hil.graph.events`` (a JSON list, each event with the log time ``t_s``),
which ``hil report`` prints before anything else. An event::

    {"event": "node_exited", "node": "imu0", "package": "hil_sensors", "executable": "imu_node",
     "exit_code": 1, "signal": "", "wall_time_utc": "2026-...Z", "wall_s": 12.3}

``signal`` names the signal that ended the process ('' when it exited; ``exit_code`` is then its
status); ``wall_s`` is seconds since the launch started. The recorder's other word on how the
recording went, ``hil.recorder.lost`` (samples missing from each topic's grid), is read here too
(:func:`recorder_loss`), for ``hil report``. Pure Python (no rclpy).
"""

from __future__ import annotations

import json
import signal
import struct
import time
from collections.abc import Mapping
from typing import Any

__all__ = ["GRAPH_EVENTS_KEY", "GRAPH_EVENTS_TOPIC", "LOST_KEY", "describe", "graph_events", "node_exited",
           "recorder_loss", "string_of_cdr"]

GRAPH_EVENTS_TOPIC = "/hil/graph/events"
GRAPH_EVENTS_KEY = "hil.graph.events"
LOST_KEY = "hil.recorder.lost"  # topic -> samples missing from its grid (written by the recorder)
_U32 = struct.Struct("<I")


def node_exited(node: str, package: str, executable: str, returncode: int, wall_s: float) -> str:
    """The JSON of a ``node_exited`` event; ``returncode`` as Popen reports it (negative: a signal)."""
    sig = ""
    if returncode < 0:
        try:
            sig = signal.Signals(-returncode).name
        except ValueError:
            sig = f"signal {-returncode}"
    return json.dumps({"event": "node_exited", "node": node, "package": package, "executable": executable,
                       "exit_code": int(returncode), "signal": sig,
                       "wall_time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                       "wall_s": round(float(wall_s), 3)}, sort_keys=True)


def string_of_cdr(raw: bytes) -> str:
    """The ``data`` of a CDR-encoded ``std_msgs/String`` (4-byte encapsulation header, uint32 length with
    the NUL, the bytes); '' when it is malformed."""
    if len(raw) < 8:
        return ""
    (n,) = _U32.unpack_from(raw, 4)
    body = raw[8:8 + n]
    if n == 0 or len(body) != n:
        return ""
    return body[:-1].decode("utf-8", errors="replace")


def graph_events(custom_data: Mapping[str, str]) -> list[dict[str, Any]]:
    """The events in a bag's custom metadata (``hil.graph.events``), [] when there are none."""
    text = custom_data.get(GRAPH_EVENTS_KEY)
    if not text:
        return []
    try:
        events = json.loads(text)
    except ValueError:
        return [{"event": "unreadable", "text": str(text)[:200]}]
    return [e for e in events if isinstance(e, dict)] if isinstance(events, list) else []


def describe(event: Mapping[str, Any]) -> str:
    """One line for a person: 'node imu0 (hil_sensors/imu_node) exited with code 1 at t = 12.345 s'."""
    if event.get("event") != "node_exited":
        return f"graph event {json.dumps(dict(event), sort_keys=True)}"
    how = f"was killed by {event['signal']}" if event.get("signal") else f"exited with code {event.get('exit_code')}"
    where = f" ({event.get('package')}/{event.get('executable')})" if event.get("package") else ""
    t = event.get("t_s")
    at = f" at t = {t:.3f} s" if isinstance(t, (int, float)) else ""
    wall = event.get("wall_time_utc")
    return f"node {event.get('node')}{where} {how}{at}" + (f" ({wall})" if wall else "")


def recorder_loss(custom_data: Mapping[str, str]) -> dict[str, int]:
    """The topics with samples missing from their grid (``hil.recorder.lost``, the zeros left out)."""
    try:
        lost = json.loads(custom_data.get(LOST_KEY) or "{}")
    except ValueError:
        return {}
    if not isinstance(lost, dict):
        return {}
    return {str(t): int(n) for t, n in lost.items() if isinstance(n, int) and n > 0}
