"""``hil launch``: start the node graph, each node its own process, the way ``ros2 run`` would.

A launch file is YAML::

    nodes:
      - package: hil_dynamics        # ament package
        executable: dynamics_node    # console script installed in <prefix>/lib/<package>/
        name: dynamics               # node name (remapped with __node:=)
        parameters: {rate_hz: 1000}  # written to a params file in the /name: ros__parameters layout
        params_file: path.yaml       # optional, passed before the inline parameters
        args: []                     # extra --ros-args arguments
        stop_first: false            # stopped before the others (the clock master / source of the data)

Executables are found on AMENT_PREFIX_PATH exactly where ``ros2 run`` looks. Output lines are
prefixed with the node name. Ctrl-C (SIGINT) or SIGTERM stops every node: SIGINT first (the nodes'
``main`` closes cleanly: the recorder finishes its bag), then SIGTERM, then SIGKILL after bounded
waits. The stop is staged so that a bag holds everything the nodes published: first the
``stop_first`` nodes (the dynamics: no new state), then, once each recorder (hil_campaigns/recorder)
has written what they sent (its ``~/counts`` steady; at most ``drain_timeout_s``), the other nodes
(idle by then: nothing is cut in the middle of a batch), then again after the recorders have
drained, the recorders. Every child gets the loopback discovery default.

A node that exits on its own stops the graph, and first becomes an event in the bag: the launcher
publishes it on ``/hil/graph/events`` (hil_campaigns.graph_events: node, exit code or signal, wall
time; reliable, transient local) and, when the graph has a recorder (hil_campaigns/recorder), waits
(bounded, ``event_timeout_s``) until the recorder's ``~/counts`` shows it has written the event,
then stops the nodes. The recorder puts the events into the bag's ``hil.graph.events`` metadata,
and ``hil report`` names them first. Without rclpy (or ``events=False``) there is no event.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hil_campaigns.graph_events import GRAPH_EVENTS_TOPIC, node_exited
from hil_common.rosenv import ensure_loopback_discovery, loopback_env

__all__ = ["LaunchError", "NodeSpec", "find_executable", "load_launch_file", "main", "run_graph"]


class LaunchError(Exception):
    """A launch file or an executable that cannot be used; the message names the field."""


@dataclass(frozen=True)
class NodeSpec:
    package: str
    executable: str
    name: str
    parameters: Mapping[str, Any] = field(default_factory=dict)
    params_file: str | None = None
    args: tuple[str, ...] = ()
    stop_first: bool = False


def find_executable(package: str, executable: str, prefixes: Sequence[str] | None = None) -> Path:
    """``<prefix>/lib/<package>/<executable>`` for the first prefix of AMENT_PREFIX_PATH that has it."""
    if prefixes is None:
        prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in prefixes:
        candidate = Path(prefix) / "lib" / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    raise LaunchError(
        f"executable {executable!r} of package {package!r} not found under lib/{package}/ of "
        f"AMENT_PREFIX_PATH ({len(prefixes)} prefixes); build the workspace (bin/hil setup) and source "
        "scripts/env.sh"
    )


def load_launch_file(path: str | Path) -> list[NodeSpec]:
    """Parse a launch file; errors name the file, the node index and the field."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise LaunchError(f"{path}: cannot read launch file: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("nodes"), list) or not doc["nodes"]:
        raise LaunchError(f"{path}: expected a mapping with a non-empty list 'nodes'")
    specs = []
    names: set[str] = set()
    for i, entry in enumerate(doc["nodes"]):
        where = f"{path}: nodes[{i}]"
        if not isinstance(entry, dict):
            raise LaunchError(f"{where}: expected a mapping with package, executable, name")
        unknown = set(entry) - {"package", "executable", "name", "parameters", "params_file", "args", "stop_first"}
        if unknown:
            raise LaunchError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: package, executable, "
                              "name, parameters, params_file, args, stop_first")
        if not isinstance(entry.get("stop_first", False), bool):
            raise LaunchError(f"{where}.stop_first: expected true or false")
        for key in ("package", "executable"):
            if not isinstance(entry.get(key), str) or not entry[key]:
                raise LaunchError(f"{where}.{key}: required, a non-empty string")
        name = entry.get("name", entry["executable"])
        if name in names:
            raise LaunchError(f"{where}.name: {name!r} is used twice; node names must be unique")
        names.add(name)
        params = entry.get("parameters", {}) or {}
        if not isinstance(params, dict):
            raise LaunchError(f"{where}.parameters: expected a mapping of parameter name to value")
        params_file = entry.get("params_file")
        if params_file is not None:
            params_file = str((path.parent / params_file).resolve())
        specs.append(NodeSpec(entry["package"], entry["executable"], name, params, params_file,
                              tuple(str(a) for a in entry.get("args", []) or []),
                              bool(entry.get("stop_first", False))))
    return specs


def _command(spec: NodeSpec, tmpdir: Path) -> list[str]:
    exe = find_executable(spec.package, spec.executable)
    cmd = [str(exe), "--ros-args", "-r", f"__node:={spec.name}"]
    if spec.params_file:
        cmd += ["--params-file", spec.params_file]
    if spec.parameters:
        pfile = tmpdir / f"{spec.name}.params.yaml"
        pfile.write_text(yaml.safe_dump({f"/{spec.name}": {"ros__parameters": dict(spec.parameters)}}))
        cmd += ["--params-file", str(pfile)]
    return cmd + list(spec.args)


def _pump(name: str, stream: Any, out: Any) -> None:
    for line in iter(stream.readline, ""):
        out.write(f"[{name}] {line}")
        out.flush()


def run_graph(specs: Sequence[NodeSpec], *, duration_s: float | None = None,
              stop_timeout_s: float = 5.0, out: Any = None, events: bool = True,
              event_timeout_s: float = 5.0) -> int:
    """Start every node, wait for Ctrl-C / SIGTERM / ``duration_s`` / a node exiting, stop them all.

    A node exiting on its own is first published as a graph event (see the module docstring).
    Returns 0 when the graph was stopped on request, 1 when a node exited on its own.
    """
    out = sys.stdout if out is None else out
    stop = threading.Event()
    old = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    procs: list[tuple[NodeSpec, subprocess.Popen[str]]] = []
    status = 0
    reporter = _EventReporter.open([s.name for s in specs if _is_recorder(s)], out) if events else None
    t0 = time.monotonic()
    try:
        with tempfile.TemporaryDirectory(prefix="hil-launch-") as tmp:
            env = loopback_env()
            for spec in specs:
                proc = subprocess.Popen(_command(spec, Path(tmp)), env=env, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True, start_new_session=True)
                threading.Thread(target=_pump, args=(spec.name, proc.stdout, out), daemon=True).start()
                procs.append((spec, proc))
                out.write(f"[launch] started {spec.name} ({spec.package}/{spec.executable}) pid {proc.pid}\n")
            deadline = None if duration_s is None else time.monotonic() + duration_s
            while not stop.is_set():
                dead = [(s, p) for s, p in procs if p.poll() is not None]
                if dead:
                    for s, p in dead:
                        out.write(f"[launch] {s.name} exited with code {p.returncode}; stopping the graph\n")
                    if reporter is not None:
                        reporter.report([node_exited(s.name, s.package, s.executable, int(p.returncode),
                                                     time.monotonic() - t0) for s, p in dead],
                                        event_timeout_s, alive=[s.name for s, p in procs if p.poll() is None])
                    status = 1
                    break
                if deadline is not None and time.monotonic() >= deadline:
                    break
                stop.wait(0.1)
    finally:
        _stop_all(procs, stop_timeout_s, out, reporter)  # whatever happened above, no node is left running
        if reporter is not None:
            reporter.close()
        for sig, handler in old.items():
            signal.signal(sig, handler)
    return status


def _is_recorder(spec: NodeSpec) -> bool:
    return (spec.package, spec.executable) == ("hil_campaigns", "recorder")


class _EventReporter:
    """The launcher's own ROS participant (own context, no signal handlers: the launcher's stay):
    a latched publisher of graph events, and the recorders' ``~/counts`` to see them written."""

    def __init__(self, recorders: Sequence[str], out: Any) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        self._String = String
        self.out = out
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("hil_launch", context=self.context, start_parameter_services=False)
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub = self.node.create_publisher(String, GRAPH_EVENTS_TOPIC, latched)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.written: dict[str, int] = {}  # recorder name -> graph events it has written
        self.totals: dict[str, list[int]] = {}  # recorder name -> message totals of its ~/counts, in order
        self.published = 0
        self.recorders = list(recorders)
        for name in self.recorders:
            self.node.create_subscription(String, f"/{name}/counts", lambda m, n=name: self._on_counts(n, m.data),
                                          QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                     durability=DurabilityPolicy.TRANSIENT_LOCAL))

    @classmethod
    def open(cls, recorders: Sequence[str], out: Any) -> _EventReporter | None:
        ensure_loopback_discovery()  # this process joins the graph too
        try:
            return cls(recorders, out)
        except ImportError:  # no ROS client library: a graph without events
            return None

    def _on_counts(self, name: str, text: str) -> None:
        import json

        try:
            counts = json.loads(text)
            self.written[name] = int(counts.get("topics", {}).get(GRAPH_EVENTS_TOPIC, 0))
            self.totals.setdefault(name, []).append(int(counts.get("messages", 0)))
        except (ValueError, AttributeError, TypeError):
            pass

    def wait_drained(self, names: Sequence[str], timeout_s: float) -> None:
        """Wait until each recorder of ``names`` reported the same message total twice in a row after
        this call (it has written what the stopped nodes published), at most ``timeout_s``."""
        try:
            start = {n: len(self.totals.get(n, [])) for n in names}
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                fresh = {n: self.totals.get(n, [])[start[n]:] for n in names}
                if all(len(t) >= 2 and t[-1] == t[-2] for t in fresh.values()):
                    return
                self.executor.spin_once(timeout_sec=0.05)
            self.out.write(f"[launch] {', '.join(names)} still writing after {timeout_s:g} s; stopping it\n")
        except Exception as exc:  # noqa: BLE001 - the stop goes on
            self.out.write(f"[launch] could not follow the recorder: {type(exc).__name__}: {exc}\n")

    def report(self, events: Sequence[str], timeout_s: float, alive: Sequence[str]) -> None:
        """Publish ``events``; wait until every live recorder has written them (at most ``timeout_s``).
        A failure here is said and swallowed: the graph is stopped all the same."""
        try:
            self._report(events, timeout_s, alive)
        except Exception as exc:  # noqa: BLE001 - the event is lost, the stop must not be
            self.out.write(f"[launch] could not publish the graph event: {type(exc).__name__}: {exc}\n")

    def _report(self, events: Sequence[str], timeout_s: float, alive: Sequence[str]) -> None:
        waiting = [n for n in self.recorders if n in alive]
        deadline = time.monotonic() + timeout_s
        while waiting and self.pub.get_subscription_count() < len(waiting) and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        for text in events:
            self.pub.publish(self._String(data=text))
        self.published += len(events)
        while waiting and time.monotonic() < deadline:
            if all(self.written.get(n, 0) >= self.published for n in waiting):
                return
            self.executor.spin_once(timeout_sec=0.05)
        if waiting:
            self.out.write(f"[launch] graph event not confirmed by {', '.join(waiting)} within {timeout_s:g} s\n")

    def close(self) -> None:
        try:
            self.executor.shutdown()
            self.node.destroy_node()
        finally:
            self.context.try_shutdown()


def _stop_all(procs: Sequence[tuple[NodeSpec, subprocess.Popen[str]]], timeout_s: float, out: Any,
              reporter: _EventReporter | None = None, drain_timeout_s: float = 10.0) -> None:
    """Stop the graph in stages (see the module docstring): ``stop_first`` nodes, the others, the
    recorders; before each stage after the first, the recorders drain (``~/counts`` steady, bounded)."""
    recorders = [(s, p) for s, p in procs if _is_recorder(s)]
    stages = [[(s, p) for s, p in procs if s.stop_first and not _is_recorder(s)],
              [(s, p) for s, p in procs if not s.stop_first and not _is_recorder(s)], recorders]
    for i, stage in enumerate(stages):
        if i > 0 and stages[i - 1] and recorders and reporter is not None:
            reporter.wait_drained([s.name for s, p in recorders if p.poll() is None], drain_timeout_s)
        _signal_all(stage, timeout_s, out)
    for s, p in procs:
        out.write(f"[launch] {s.name} stopped (code {p.returncode})\n")


def _signal_all(procs: Sequence[tuple[NodeSpec, subprocess.Popen[str]]], timeout_s: float, out: Any) -> None:
    """SIGINT, then SIGTERM, then SIGKILL, each with a bounded wait, until every process ended."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        alive = [(s, p) for s, p in procs if p.poll() is None]
        if not alive:
            break
        for _, p in alive:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + timeout_s
        for s, p in alive:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                out.write(f"[launch] {s.name} ignored {signal.Signals(sig).name}\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hil launch", description=__doc__.splitlines()[0])
    parser.add_argument("launch_file", nargs="?", default=str(_default_launch_file()),
                        help="launch YAML (default: config/launch/default.yaml)")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    args = parser.parse_args(argv)
    try:
        specs = load_launch_file(args.launch_file)
        return run_graph(specs, duration_s=args.duration)
    except LaunchError as exc:
        print(f"hil launch: {exc}", file=sys.stderr)
        return 2


def _default_launch_file() -> Path:
    root = Path(os.environ.get("HIL_ROOT", Path.cwd()))
    return root / "config" / "launch" / "default.yaml"
