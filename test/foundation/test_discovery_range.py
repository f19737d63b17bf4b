"""The lab's network rule: DDS discovery stays on loopback unless the user says otherwise.

Checked three ways: the shell entry points export the default, the Python entry points apply it
before rclpy.init, and a packet capture on every non-loopback interface sees no RTPS traffic while
two default-configured ROS processes talk (with a capture on ``lo`` as the positive control that
proves the capture works and the processes did talk).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil_common.rosenv import (
    FASTDDS_PROFILE_VARS,
    ensure_loopback_discovery,
    fastdds_loopback_profile,
    loopback_env,
)

ROOT = Path(__file__).resolve().parents[2]


def _shell(cmd: str, env: dict[str, str]) -> str:
    return subprocess.run(
        ["bash", "-c", cmd], env=env, cwd=ROOT, capture_output=True, text=True, check=True, timeout=60
    ).stdout.strip()


def _env_without_range() -> dict[str, str]:
    env = dict(os.environ)
    for var in ("ROS_AUTOMATIC_DISCOVERY_RANGE", *FASTDDS_PROFILE_VARS):
        env.pop(var, None)
    return env


_SHOW = "source scripts/env.sh >/dev/null; echo $ROS_AUTOMATIC_DISCOVERY_RANGE ${FASTRTPS_DEFAULT_PROFILES_FILE:-unset}"


def test_env_script_defaults_to_the_loopback_profile_and_keeps_a_user_choice():
    env = _env_without_range()
    assert _shell(_SHOW, env) == f"SYSTEM_DEFAULT {fastdds_loopback_profile()}"
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # what bin/hil and .ci/run export first
    assert _shell(_SHOW, env) == f"SYSTEM_DEFAULT {fastdds_loopback_profile()}"
    assert _shell(_SHOW, dict(env, RMW_IMPLEMENTATION="rmw_cyclonedds_cpp")) == "LOCALHOST unset"
    assert _shell(_SHOW, dict(env, FASTDDS_DEFAULT_PROFILES_FILE="/mine.xml")) == "LOCALHOST unset"
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"
    assert _shell(_SHOW, env) == "OFF unset"


@pytest.mark.parametrize("entry", ["bin/hil", "scripts/setup.sh", "scripts/test.sh", "scripts/bench.sh", ".ci/run"])
def test_every_shell_entry_point_sets_the_loopback_default(entry):
    text = (ROOT / entry).read_text()
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" in text and "LOCALHOST" in text


def test_python_entry_points_apply_the_default_before_rclpy_init():
    env: dict[str, str] = {}
    assert ensure_loopback_discovery(env) == "LOCALHOST"
    assert env == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
                   "FASTRTPS_DEFAULT_PROFILES_FILE": str(fastdds_loopback_profile())}
    assert ensure_loopback_discovery(env) == "LOCALHOST"  # a child applying it again changes nothing
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    other = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    assert ensure_loopback_discovery(other) == "LOCALHOST"
    assert other == {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    mine = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}
    assert ensure_loopback_discovery(mine) == "LOCALHOST"
    assert mine == {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    assert ensure_loopback_discovery({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}) == "SYSTEM_DEFAULT"
    assert ensure_loopback_discovery({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) == "SUBNET"
    with pytest.raises(ValueError, match="ROS_AUTOMATIC_DISCOVERY_RANGE='EVERYWHERE' is not one of"):
        ensure_loopback_discovery({"ROS_AUTOMATIC_DISCOVERY_RANGE": "EVERYWHERE"})


def test_importing_any_nodes_package_sets_the_default_in_a_fresh_process():
    code = (
        "import os, sys; os.environ.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)\n"
        "import importlib\n"
        "for p in ('hil_dynamics', 'hil_sensors', 'hil_faults', 'hil_adapter_bridge', 'hil_campaigns'):\n"
        "    os.environ.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)\n"
        "    importlib.import_module(p + '.nodes')\n"
        "    importlib.reload(sys.modules[p + '.nodes'])\n"
        "    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT', p\n"
        "    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'].endswith('fastdds_loopback.xml'), p\n"
        "print('ok')\n"
    )
    env = _env_without_range()
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT / "src" / p) for p in ("hil_common", "hil_dynamics", "hil_sensors", "hil_faults",
                                         "hil_adapter_bridge", "hil_campaigns")]
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


# --- packet capture ---------------------------------------------------------------------------

_TALKER = """
import sys, time
import hil_faults.nodes  # applies the project default, as every node entry point does
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node(sys.argv[1])
pub = node.create_publisher(String, '/hil/discovery_probe', 10)
got = []
node.create_subscription(String, '/hil/discovery_probe', lambda m: got.append(m.data), 10)
deadline = time.monotonic() + float(sys.argv[2])
while time.monotonic() < deadline:
    pub.publish(String(data=sys.argv[1]))
    rclpy.spin_once(node, timeout_sec=0.05)
print(len({g for g in got if g != sys.argv[1]}))
"""


def _interfaces() -> list[str]:
    """Interfaces that can carry traffic (a DOWN interface sends nothing and cannot be captured)."""
    names = []
    for name in sorted(os.listdir("/sys/class/net")):
        state = Path("/sys/class/net", name, "operstate").read_text().strip()
        if name == "lo" or state != "down":
            names.append(name)
    return names


def _rtps_packets(frames: list[bytes]) -> int:
    return sum(1 for f in frames if b"RTPS" in f)


def _open_capture(ifname: str) -> socket.socket:
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
    s.bind((ifname, 0))
    s.setblocking(False)
    return s


@pytest.mark.ros
def test_default_ros_processes_send_no_rtps_packet_off_the_machine():
    pytest.importorskip("rclpy")
    if os.geteuid() != 0 or not hasattr(socket, "AF_PACKET"):
        pytest.skip("packet capture needs root and AF_PACKET (CI runs as root)")
    captures = {name: _open_capture(name) for name in _interfaces()}
    frames: dict[str, list[bytes]] = {name: [] for name in captures}
    env = loopback_env(_env_without_range())
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE")  # the processes must apply the default themselves
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src" / "hil_faults"), env.get("PYTHONPATH", "")])
    procs = [
        subprocess.Popen([sys.executable, "-c", _TALKER, name, "4.0"], env=env, stdout=subprocess.PIPE, text=True)
        for name in ("probe_a", "probe_b")
    ]
    deadline = time.monotonic() + 30.0
    while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
        for name, s in captures.items():
            while True:
                try:
                    frames[name].append(s.recv(65535))
                except (BlockingIOError, InterruptedError):
                    break
        time.sleep(0.01)
    heard = []
    for p in procs:
        out, _ = p.communicate(timeout=10)
        heard.append(int(out.strip().splitlines()[-1]))
    for s in captures.values():
        s.close()
    # positive control: the two processes discovered each other, over loopback
    assert heard == [1, 1], "the probes did not hear each other: the capture proves nothing"
    assert _rtps_packets(frames.get("lo", [])) > 0
    leaked = {name: _rtps_packets(f) for name, f in frames.items() if name != "lo"}
    assert all(n == 0 for n in leaked.values()), f"RTPS packets left loopback: {leaked}"
