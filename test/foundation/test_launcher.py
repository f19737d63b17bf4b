"""hil launch starts each node as its own process from lib/<package>/ and stops all on Ctrl-C."""

from __future__ import annotations

import json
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


_DYING = "#!{python}\nimport sys, time\ntime.sleep(1.0)\nsys.exit(3)\n"


@pytest.mark.ros
@pytest.mark.slow
def test_a_node_that_dies_is_an_event_in_the_bag_and_the_report(prefix, tmp_path):
    pytest.importorskip("rclpy")
    if not (ROOT / "install" / "hil_campaigns" / "lib" / "hil_campaigns" / "recorder").exists():
        pytest.skip("workspace not built (bin/hil setup)")
    from hil_campaigns.bag import read_bag
    from hil_campaigns.graph_events import GRAPH_EVENTS_TOPIC, graph_events

    dying = prefix / "lib" / "probe_pkg" / "dying_node"
    dying.write_text(_DYING.format(python=sys.executable))
    dying.chmod(0o755)
    bag_dir = tmp_path / "bag"
    launch = tmp_path / "graph.yaml"
    launch.write_text(
        "nodes:\n"
        f"  - {{package: hil_campaigns, executable: recorder, name: recorder, parameters: {{output: '{bag_dir}'}}}}\n"
        "  - {package: probe_pkg, executable: dying_node, name: probe}\n"
    )
    env = dict(os.environ, ROS_DOMAIN_ID="64")
    env["AMENT_PREFIX_PATH"] = f"{prefix}{os.pathsep}{env.get('AMENT_PREFIX_PATH', '')}"
    out = subprocess.run([sys.executable, "-m", "hil_campaigns.cli", "launch", str(launch)], env=env,
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    log = out.stdout + out.stderr
    assert out.returncode == 1, log  # a node exited on its own
    assert "[launch] probe exited with code 3; stopping the graph" in log
    assert "not confirmed" not in log, log
    bag = read_bag(bag_dir)
    [msg] = list(bag[GRAPH_EVENTS_TOPIC].messages())
    event = json.loads(msg.data)
    assert (event["event"], event["node"], event["executable"], event["exit_code"]) == \
        ("node_exited", "probe", "dying_node", 3)
    [noted] = graph_events(bag.custom_data)  # the metadata has it, with the bag's log time
    assert noted["node"] == "probe" and noted["exit_code"] == 3 and noted["t_s"] > 0
    report = subprocess.run([sys.executable, "-m", "hil_campaigns.cli", "report", str(bag_dir), "--no-plots",
                             "--out", str(tmp_path / "report")], env=env, capture_output=True, text=True,
                            timeout=120)
    assert report.returncode == 0, report.stderr
    first = report.stdout.splitlines()[0]
    assert first.startswith("GRAPH EVENT: node probe (probe_pkg/dying_node) exited with code 3 at t = "), first
