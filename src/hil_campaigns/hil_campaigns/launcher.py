"""``hil launch``: start the node graph, each node its own process, the way ``ros2 run`` would.

A launch file is YAML::

    nodes:
      - package: hil_dynamics        # ament package
        executable: dynamics_node    # console script installed in <prefix>/lib/<package>/
        name: dynamics               # node name (remapped with __node:=)
        parameters: {rate_hz: 1000}  # written to a params file in the /name: ros__parameters layout
        params_file: path.yaml       # optional, passed before the inline parameters
        args: []                     # extra --ros-args arguments

Executables are found on AMENT_PREFIX_PATH exactly where ``ros2 run`` looks. Output lines are
prefixed with the node name. Ctrl-C (SIGINT) or SIGTERM stops every node: SIGINT first (the nodes'
``main`` closes cleanly: the recorder finishes its bag), then SIGTERM, then SIGKILL after bounded
waits. Every child gets the loopback discovery default.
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

from hil_common.rosenv import loopback_env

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
        unknown = set(entry) - {"package", "executable", "name", "parameters", "params_file", "args"}
        if unknown:
            raise LaunchError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: package, executable, "
                              "name, parameters, params_file, args")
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
                              tuple(str(a) for a in entry.get("args", []) or [])))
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
              stop_timeout_s: float = 5.0, out: Any = None) -> int:
    """Start every node, wait for Ctrl-C / SIGTERM / ``duration_s`` / a node exiting, stop them all.

    Returns 0 when the graph was stopped on request, 1 when a node exited on its own.
    """
    out = sys.stdout if out is None else out
    stop = threading.Event()
    old = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    procs: list[tuple[NodeSpec, subprocess.Popen[str]]] = []
    status = 0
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
                    status = 1
                    break
                if deadline is not None and time.monotonic() >= deadline:
                    break
                stop.wait(0.1)
            _stop_all(procs, stop_timeout_s, out)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    return status


def _stop_all(procs: Sequence[tuple[NodeSpec, subprocess.Popen[str]]], timeout_s: float, out: Any) -> None:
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
    for s, p in procs:
        out.write(f"[launch] {s.name} stopped (code {p.returncode})\n")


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
