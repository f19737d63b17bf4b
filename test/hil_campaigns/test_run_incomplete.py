"""An interrupted ``hil run --mode ros`` leaves a bag marked incomplete, and ``hil report`` says so
in its first line; a finished run has no such mark (issue 18 item 5)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy not importable (source scripts/env.sh)")
pytest.importorskip("hil_msgs.msg", reason="hil_msgs not built (scripts/setup.sh) or not sourced")

from ros_helpers import private_domain  # noqa: E402

from hil_campaigns.bag import read_bag  # noqa: E402
from hil_campaigns.bag.check import check_bag  # noqa: E402
from hil_campaigns.bag.writer import incomplete_mark  # noqa: E402
from hil_campaigns.campaign import parse_campaign  # noqa: E402
from hil_campaigns.runner import run_campaign  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]

CAMPAIGN = """\
name: stop_early
seed: 3
duration_s: {duration}
physics_rate_hz: 1000.0
vehicle: quad_x_f450
dut: none
task: {{type: hover, alt_m: 2.0}}
sensors:
  imu0: {{chip: icm20689, rate_hz: 1000.0}}
  baro0: {{chip: ms5611, rate_hz: 50.0}}
faults:
  - {{fault_id: late-bias, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,
     onset_s: {onset}, duration_s: 1.0}}
"""


def _report_first_line(bag: Path, tmp_path: Path) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, "-m", "hil_campaigns.cli", "report", str(bag), "--no-plots",
                           "--out", str(tmp_path / "report")], capture_output=True, text=True, timeout=300)
    return proc.returncode, (proc.stdout.splitlines() or [""])[0]


def test_a_finished_ros_run_has_no_incomplete_mark(tmp_path):
    c = parse_campaign(CAMPAIGN.format(duration=0.5, onset=0.2))
    res = run_campaign(c, tmp_path / "run", mode="ros", domain_id=private_domain())
    data = read_bag(res.bag_path)
    assert incomplete_mark(data.custom_data) is None
    assert check_bag(res.bag_path) == []
    status, first = _report_first_line(res.bag_path, tmp_path)
    assert status == 0 and first.startswith("report of ") and "INCOMPLETE" not in first


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_ros_run_is_marked_incomplete_and_the_report_says_so_first(tmp_path, sig):
    campaign = tmp_path / "stop_early.yaml"
    campaign.write_text(CAMPAIGN.format(duration=30.0, onset=25.0))
    env = dict(os.environ, ROS_DOMAIN_ID=str(private_domain()),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, "-m", "hil_campaigns.cli", "run", str(campaign), "--mode", "ros",
                             "--out", str(tmp_path / "out")], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        assert proc.stderr is not None
        for line in proc.stderr:  # progress lines: "[###   ]  11.9 %   3.57 / 30 s sim  12.47 s wall  ros"
            m = re.search(r"%\s+([\d.]+) / [\d.]+ s sim .* ros$", line.strip())
            if (m and float(m.group(1)) >= 3.0) or time.monotonic() > deadline:
                break
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == (130 if sig == signal.SIGINT else 2), err
    bag = tmp_path / "out" / "stop_early"
    assert (bag / "metadata.yaml").is_file() and check_bag(bag) == []
    data = read_bag(bag)
    mark = incomplete_mark(data.custom_data)
    assert mark is not None, data.custom_data.keys()
    assert 2.9 <= mark["t_reached_s"] < 30.0, mark
    assert ("SIGINT" if sig == signal.SIGINT else "SIGTERM") in mark["reason"]
    truth_end_s = data["/hil/truth"].t_ns[-1] * 1e-9
    assert truth_end_s <= mark["t_reached_s"] + 1e-9  # the time reached bounds what the bag holds
    assert mark["t_reached_s"] == round(mark["t_reached_ns"] * 1e-9, 9)  # the two forms of one time
    status, first = _report_first_line(bag, tmp_path)
    assert status == 0 and first.startswith("INCOMPLETE bag: the run stopped at t = "), (status, first)
