"""hil launch starts each node as its own process from lib/<package>/ and stops all on Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from hil_campaigns.launcher import LaunchError, find_executable, load_launch_file

ROOT = Path(__file__).resolve().parents[2]

# A node executable shaped like ours: rclpy main with the Jazzy demo shutdown pattern, which
# writes a marker when it was stopped cleanly and reports the parameter and env it got.
_NODE = textwrap.dedent(
    """\
    #!{python}
    import os, sys, pathlib
    import rclpy
    from rclpy.executors import ExternalShutdownException
    def main():
        rclpy.init(args=sys.argv)
        node = rclpy.create_node('probe')
        node.declare_parameter('greeting', 'none')
        out = pathlib.Path(os.environ['PROBE_DIR']) / node.get_name()
        out.write_text(node.get_parameter('greeting').value + ' '
                       + os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'unset') + ' '
                       + os.path.basename(os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE', 'unset')))
        try:
            rclpy.spin(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            out.with_suffix('.stopped').write_text('clean')
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    main()
    """
)


@pytest.fixture
def prefix(tmp_path):
    exe = tmp_path / "prefix" / "lib" / "probe_pkg" / "probe_node"
    exe.parent.mkdir(parents=True)
    exe.write_text(_NODE.format(python=sys.executable))
    exe.chmod(0o755)
    return tmp_path / "prefix"


def test_executables_are_found_where_ros2_run_looks(prefix):
    assert find_executable("probe_pkg", "probe_node", [str(prefix)]) == prefix / "lib/probe_pkg/probe_node"
    with pytest.raises(LaunchError, match="executable 'nope' of package 'probe_pkg' not found"):
        find_executable("probe_pkg", "nope", [str(prefix)])


def test_a_bad_launch_file_names_the_node_and_the_field(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("nodes:\n  - package: a\n    executable: b\n  - package: a\n    exe: c\n")
    with pytest.raises(LaunchError, match=r"nodes\[1\]: unknown key\(s\) \['exe'\]"):
        load_launch_file(f)
    f.write_text("nodes:\n  - package: a\n    executable: b\n    name: x\n  - package: a\n    executable: c\n    name: x\n")
    with pytest.raises(LaunchError, match=r"nodes\[1\].name: 'x' is used twice"):
        load_launch_file(f)


@pytest.mark.ros
def test_ctrl_c_stops_every_node_cleanly(prefix, tmp_path):
    pytest.importorskip("rclpy")
    launch = tmp_path / "graph.yaml"
    launch.write_text(
        "nodes:\n"
        "  - {package: probe_pkg, executable: probe_node, name: one, parameters: {greeting: hello}}\n"
        "  - {package: probe_pkg, executable: probe_node, name: two, parameters: {greeting: world}}\n"
    )
    env = dict(os.environ)
    for var in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"):
        env.pop(var, None)  # the launcher must apply the loopback default: the project's Fast DDS profile
    env["AMENT_PREFIX_PATH"] = f"{prefix}{os.pathsep}{env.get('AMENT_PREFIX_PATH', '')}"
    env["PROBE_DIR"] = str(tmp_path)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src" / "hil_faults"), env.get("PYTHONPATH", "")])
    launcher = subprocess.Popen([sys.executable, "-m", "hil_campaigns.cli", "launch", str(launch)], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 30
    while not all((tmp_path / n).exists() for n in ("one", "two")):
        assert time.monotonic() < deadline, "nodes did not start"
        assert launcher.poll() is None, launcher.stdout.read()
        time.sleep(0.05)
    assert (tmp_path / "one").read_text() == "hello SYSTEM_DEFAULT fastdds_loopback.xml"
    assert (tmp_path / "two").read_text() == "world SYSTEM_DEFAULT fastdds_loopback.xml"
    launcher.send_signal(signal.SIGINT)
    out, _ = launcher.communicate(timeout=30)
    assert launcher.returncode == 0, out
    assert (tmp_path / "one.stopped").read_text() == "clean"
    assert (tmp_path / "two.stopped").read_text() == "clean"
    assert "[launch] one stopped (code 0)" in out
