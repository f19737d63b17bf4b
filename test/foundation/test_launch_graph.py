"""The default graph (config/launch/default.yaml) through `hil launch`, every node its own process
started from install/<pkg>/lib/<pkg> as `ros2 run` would: all start, the recorder's bag fills with
truth and sensor data, and SIGINT at the end stops every node cleanly (exit code 0)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_the_default_graph_runs_records_and_stops_cleanly(tmp_path):
    pytest.importorskip("rclpy")
    if not (ROOT / "install" / "hil_dynamics" / "lib" / "hil_dynamics" / "dynamics_node").exists():
        pytest.skip("workspace not built (bin/hil setup)")
    from hil_campaigns.bag import read_bag

    env = dict(os.environ)
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)  # the launcher must apply the loopback default
    env["ROS_DOMAIN_ID"] = "63"
    # Compile the numba kernels first, where the node processes load them from: they import the
    # packages through install/ (build/, symlinked), whose JIT cache is not the one pytest's
    # in-process imports of src/ fill; on a fresh clone the first dynamics step would otherwise
    # spend the whole run compiling. A 0.2 s offline run calls every model once.
    warm = subprocess.run(
        [sys.executable, "-m", "hil_campaigns.cli", "run", str(ROOT / "config" / "campaigns" / "default.yaml"),
         "--duration", "0.2", "--dut", "none", "--out", str(tmp_path / "warmup"), "--quiet"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert warm.returncode == 0, (warm.stdout + warm.stderr)[-3000:]
    out = subprocess.run(
        [sys.executable, "-m", "hil_campaigns.cli", "launch", str(ROOT / "config" / "launch" / "default.yaml"),
         "--duration", "30"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    log = out.stdout + out.stderr
    assert out.returncode == 0, log[-3000:]
    names = ("dynamics", "imu0", "mag0", "baro0", "gnss0", "fault_injector", "recorder")
    for name in names:
        assert f"[launch] {name} stopped (code 0)" in log, log[-3000:]
    bags = [p.parent for p in (tmp_path / "runs").glob("rec_*/metadata.yaml")]
    assert len(bags) == 1, log[-3000:]
    bag = read_bag(bags[0])
    for topic in ("/hil/truth", "/hil/imu0/imu", "/hil/mag0/mag", "/hil/baro0/pressure", "/hil/faults/set"):
        assert len(bag[topic]) > 0, f"{topic} empty"
    closed = re.search(r"closed: (\d+) messages", log)
    assert closed and int(closed.group(1)) == sum(len(t) for t in bag.topics.values())
