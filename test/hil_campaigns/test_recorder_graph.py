"""The launched graph's recorder loses nothing (issue 16 item 3): `hil launch` of the default graph
(lockstep dynamics with recorder flow control), stopped with SIGINT after a while, leaves a bag that
holds exactly what the nodes say they published (dynamics /hil/truth, each sensor's samples), no
sample missing from any topic's grid (``hil.recorder.lost`` all 0), counts in metadata.yaml equal to
the file's, and every topic's log times in order (``hil bag check``).

How long: ``HIL_RECORDER_TEST_S`` seconds of wall time (default 60, as the issue asks; shorter for a
quick local check). The sim time reached depends on the machine's load: flow control slows the
simulation to what the recorder can write. Every topic of a sensor that carries one message per
sample (its measurement, clean twin, label, batch, status) must hold exactly the count the sensor
says it published; the rest are checked against their grids by ``hil.recorder.lost``.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [pytest.mark.ros, pytest.mark.slow]

WALL_S = float(os.environ.get("HIL_RECORDER_TEST_S", "60"))
# what each node says it published at exit -> the bag topic that carries one message per unit
PUBLISHED = {
    "dynamics": (r"dynamics: (\d+) states published on /hil/truth", "/hil/truth"),
    "imu0": (r"imu0: (\d+) samples published", "/hil/imu0/imu"),
    "mag0": (r"mag0: (\d+) samples published", "/hil/mag0/mag"),
    "baro0": (r"baro0: (\d+) samples published", "/hil/baro0/pressure"),
    "gnss0": (r"gnss0: (\d+) samples published", "/hil/gnss0/fix"),
}
# sensor topics that do not carry one message per sample (covered by hil.recorder.lost's grid check below):
# the IMU's die temperature every 10th sample, GNSS velocity only for epochs with a fix
PER_SAMPLE_EXCEPT = {"/hil/imu0/temperature", "/hil/gnss0/vel"}


def test_the_launched_graph_records_exactly_what_was_published(tmp_path):
    pytest.importorskip("rclpy")
    if not (ROOT / "install" / "hil_dynamics" / "lib" / "hil_dynamics" / "dynamics_node").exists():
        pytest.skip("workspace not built (bin/hil setup)")
    from hil_campaigns.bag import read_bag
    from hil_campaigns.bag.check import check_bag

    env = dict(os.environ, ROS_DOMAIN_ID="67")
    # the numba kernels compiled where the node processes load them from (see test_launch_graph)
    warm = subprocess.run(
        [sys.executable, "-m", "hil_campaigns.cli", "run", str(ROOT / "config" / "campaigns" / "default.yaml"),
         "--duration", "0.2", "--dut", "none", "--out", str(tmp_path / "warmup"), "--quiet"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert warm.returncode == 0, (warm.stdout + warm.stderr)[-3000:]
    log_path = tmp_path / "launch.log"
    with log_path.open("w") as log_file:
        launcher = subprocess.Popen(
            [sys.executable, "-m", "hil_campaigns.cli", "launch", str(ROOT / "config" / "launch" / "default.yaml")],
            cwd=tmp_path, env=env, stdout=log_file, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.monotonic() + 120
            while "the recorder is ready" not in log_path.read_text():
                assert launcher.poll() is None and time.monotonic() < deadline, log_path.read_text()[-3000:]
                time.sleep(0.2)
            time.sleep(WALL_S)  # the run itself: how long the graph records (not a wait for a condition)
            launcher.send_signal(signal.SIGINT)  # Ctrl-C in the middle of the flight
            launcher.wait(timeout=120)
        finally:
            if launcher.poll() is None:
                launcher.kill()
                launcher.wait(timeout=30)
    log = log_path.read_text()
    assert launcher.returncode == 0, log[-3000:]
    assert "still writing" not in log and "flow-control timeouts" in log, log[-3000:]
    [bag_dir] = [p.parent for p in (tmp_path / "runs").glob("rec_*/metadata.yaml")]
    bag = read_bag(bag_dir)
    for node, (pattern, topic) in PUBLISHED.items():
        m = re.search(pattern, log)
        assert m, f"{node} did not say what it published:\n{log[-3000:]}"
        assert len(bag[topic]) == int(m.group(1)) > 0, f"{topic}: recorded {len(bag[topic])}, published {m.group(1)}"
        if node != "dynamics":  # every topic of the sensor that carries one message per sample, not only the main one
            family = {t for t in bag.topics if t.startswith(f"/hil/{node}/")} - PER_SAMPLE_EXCEPT
            assert topic in family and {t: len(bag[t]) for t in family} == dict.fromkeys(family, int(m.group(1)))
    assert re.search(r"dynamics: \d+ states published on /hil/truth \(0 flow-control timeouts\)", log)
    lost = json.loads(bag.custom_data["hil.recorder.lost"])
    assert {"/hil/truth", "/hil/imu0/imu", "/hil/imu0/label", "/hil/baro0/pressure"} | PER_SAMPLE_EXCEPT <= set(lost)
    assert {t: n for t, n in lost.items() if n} == {}
    truth = bag["/hil/truth"]
    assert truth.t_ns[0] == 0  # nothing lost at the start either
    assert check_bag(bag_dir) == []  # per-topic time order, summary, metadata counts == file counts
