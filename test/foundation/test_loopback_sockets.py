"""DDS and every server of the lab bind loopback only, with the default environment.

The Fast DDS profile config/dds/fastdds_loopback.xml (applied by hil_common.rosenv and scripts/env.sh)
restricts UDP to 127.0.0.1: no socket of a node process is bound to 0.0.0.0 or to the machine's
external address, listening or sending, and two nodes still discover each other and exchange
messages. A ``hil launch`` graph (the recorder and the bridge with its MAVLink server and FPGA link
on) and the software FPGA (link, virtual bus, PWM capture) are checked the same way, from outside,
with psutil. The processes start with the loopback variables removed: they must apply the default
themselves, as every entry point does.
"""

from __future__ import annotations

import ipaddress
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil_common.rosenv import FASTDDS_PROFILE_VARS

psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "test"))
from soft_fpga_helpers import SRC_PATHS, start_soft_fpga, stop_soft_fpga  # noqa: E402

pytestmark = pytest.mark.ros

_PROBE = """
import select, sys, time
import hil_faults.nodes  # applies the project default, as every node entry point does
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node(sys.argv[1])
pub = node.create_publisher(String, '/hil/loopback_probe', 10)
heard = set()
node.create_subscription(String, '/hil/loopback_probe', lambda m: heard.add(m.data), 10)
deadline = time.monotonic() + 60.0
said = False
while time.monotonic() < deadline:
    pub.publish(String(data=sys.argv[1]))
    rclpy.spin_once(node, timeout_sec=0.05)
    if not said and heard - {sys.argv[1]}:
        print('heard ' + ','.join(sorted(heard - {sys.argv[1]})), flush=True)
        said = True
    if said and sys.stdin in select.select([sys.stdin], [], [], 0)[0]:
        break
node.destroy_node()
rclpy.try_shutdown()
"""


def _default_env(domain: int) -> dict[str, str]:
    """The caller's environment without any loopback setting: the processes must apply it."""
    env = dict(os.environ)
    for var in ("ROS_AUTOMATIC_DISCOVERY_RANGE", *FASTDDS_PROFILE_VARS):
        env.pop(var, None)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["PYTHONPATH"] = os.pathsep.join(SRC_PATHS + [env.get("PYTHONPATH", "")])
    return env


def _inet_sockets(pids: list[int]) -> list[tuple[int, str, tuple, tuple]]:
    """(pid, kind, local address, remote address) of every IPv4/IPv6 socket of ``pids``."""
    out = []
    for pid in pids:
        try:
            conns = psutil.Process(pid).net_connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        for c in conns:
            kind = "tcp" if c.type == socket.SOCK_STREAM else "udp"
            out.append((pid, kind, tuple(c.laddr), tuple(c.raddr)))
    return out


def _not_loopback(sockets: list[tuple[int, str, tuple, tuple]]) -> list[tuple[int, str, tuple, tuple]]:
    def loop(addr: tuple) -> bool:
        return not addr or ipaddress.ip_address(addr[0]).is_loopback

    return [s for s in sockets if not (loop(s[2]) and loop(s[3]))]


def _wait_line(proc: subprocess.Popen, prefix: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        if line.startswith(prefix):
            return line.strip()
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"no {prefix!r} line from pid {proc.pid} within {timeout_s} s")


def test_two_default_nodes_talk_and_hold_only_loopback_sockets():
    pytest.importorskip("rclpy")
    env = _default_env(71)
    procs = [subprocess.Popen([sys.executable, "-c", _PROBE, name], env=env, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for name in ("probe_a", "probe_b")]
    try:
        # the roundtrip: each heard the other (discovery and data over the restricted transports)
        assert _wait_line(procs[0], "heard", 30) == "heard probe_b"
        assert _wait_line(procs[1], "heard", 30) == "heard probe_a"
        sockets = _inet_sockets([p.pid for p in procs])
        for p in procs:  # positive control: each participant has its UDP sockets, so the check sees them
            assert sum(1 for s in sockets if s[0] == p.pid and s[1] == "udp") >= 2, sockets
        assert _not_loopback(sockets) == [], "sockets beyond loopback"
    finally:
        for p in procs:
            try:
                p.communicate("stop\n", timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)


@pytest.mark.slow
def test_a_launched_graph_and_the_soft_fpga_hold_only_loopback_sockets(tmp_path):
    pytest.importorskip("rclpy")
    if not (ROOT / "install" / "hil_adapter_bridge" / "lib" / "hil_adapter_bridge" / "bridge_node").exists():
        pytest.skip("workspace not built (bin/hil setup)")
    fpga, ends = start_soft_fpga("--pwm-port", "0", "--no-gps-pty")
    launch = tmp_path / "graph.yaml"
    launch.write_text(
        "nodes:\n"
        "  - {package: hil_campaigns, executable: recorder, name: recorder,\n"
        f"     parameters: {{output: '{tmp_path / 'bag'}', topics: ['/hil/*']}}}}\n"
        "  - {package: hil_adapter_bridge, executable: bridge_node, name: bridge,\n"
        "     parameters: {mavlink_enabled: true, mavlink_port: 0, fpga_enabled: true,\n"
        f"                  fpga_port: {int(ends['link'][1])}, local_port: 0}}}}\n"
    )
    launcher = subprocess.Popen([sys.executable, "-m", "hil_campaigns.cli", "launch", str(launch)],
                                env=_default_env(72), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, cwd=tmp_path)
    try:
        # wait until both node processes run their participants and the bridge's MAVLink server listens
        deadline = time.monotonic() + 90
        while True:
            assert launcher.poll() is None, launcher.stdout.read()  # type: ignore[union-attr]
            kids = [c.pid for c in psutil.Process(launcher.pid).children(recursive=True)]
            sockets = _inet_sockets(kids)
            udp_pids = {s[0] for s in sockets if s[1] == "udp"}
            listening = [s for s in sockets if s[1] == "tcp" and not s[3]]
            if len(udp_pids) >= 2 and listening:
                break
            assert time.monotonic() < deadline, f"graph did not come up: {sockets}"
            time.sleep(0.2)
        time.sleep(1.0)  # let discovery and the link's first exchange open their sending sockets
        sockets = _inet_sockets([c.pid for c in psutil.Process(launcher.pid).children(recursive=True)])
        fpga_sockets = _inet_sockets([fpga.pid])
        assert {s[1] for s in fpga_sockets} == {"tcp", "udp"}, fpga_sockets  # bus (TCP), link and PWM (UDP)
        assert _not_loopback(sockets + fpga_sockets) == [], "sockets beyond loopback"
    finally:
        launcher.send_signal(signal.SIGINT)
        try:
            launcher.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            launcher.kill()
            launcher.communicate(timeout=10)
        stop_soft_fpga(fpga)
