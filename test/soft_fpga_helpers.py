"""The soft_fpga console script's module in its own process, for tests and benchmarks.

Its own process: the clients under test and the server do not share one interpreter lock. The child
gets every ``src/hil_*`` package on its PYTHONPATH (the way pytest's pythonpath and scripts/env.sh
see the tree) and stays on loopback discovery. It prints one JSON line of its endpoints at start.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC_PATHS = [str(p) for p in sorted((ROOT / "src").glob("hil_*")) if p.is_dir()]


def start_soft_fpga(*args: str, stderr: bool = False) -> tuple[subprocess.Popen, dict]:
    """``python -m hil_adapter_bridge.soft_fpga --link-port 0 --bus-port 0 ARGS``: (process, endpoints).
    ``stderr``: keep its stderr in a pipe (read it after it ended) instead of passing it through."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=os.pathsep.join(SRC_PATHS + [os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "hil_adapter_bridge.soft_fpga", "--link-port", "0",
                             "--bus-port", "0", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE if stderr else None, text=True, env=env)
    line = proc.stdout.readline()  # type: ignore[union-attr]
    if not line:
        proc.kill()
        err = proc.stderr.read() if stderr else ""  # type: ignore[union-attr]
        raise RuntimeError(f"soft_fpga did not start {err}".rstrip())
    return proc, json.loads(line)


def stop_soft_fpga(proc: subprocess.Popen) -> None:
    """Terminate it and wait; kill it if it does not end within 5 s."""
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:  # pragma: no cover
        proc.kill()
        proc.wait(timeout=5)
