"""Benchmark of the closed-loop graph in lockstep: simulated seconds per wall second.

``config/launch/closed_loop.yaml`` started the way ``bin/hil launch`` starts it (each node its own
process: dynamics_node in lockstep with the external autopilot, the four sensor nodes, the fault
injector, the recorder, autopilot_node), on a private ROS domain; a monitor in this process listens
to /hil/actuators. The figure is the sim time advanced between the monitor's first and last command
divided by the wall time between them (start-up and numba cache loading excluded; the graph waits
for its slowest node at every 1 ms physics step). ``--no-recorder`` drops the recorder (and its bag).
The dynamics' lockstep timeouts seen in the output are counted (they should be 0 once running).
The last line is ``BENCH_JSON {...}`` for bench/suite.py.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wall", type=float, default=40.0, help="wall seconds to run the graph [s]")
    ap.add_argument("--no-recorder", action="store_true", help="leave the recorder out")
    ap.add_argument("--domain", type=int, default=180 + os.getpid() % 40, help="ROS domain id (private)")
    args = ap.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    os.environ.setdefault("HIL_ROOT", str(ROOT))

    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor

    from hil_campaigns.launcher import load_launch_file, run_graph
    from hil_common.qos import QOS_COMMAND
    from hil_msgs.msg import ActuatorCommand

    specs = load_launch_file(ROOT / "config" / "launch" / "closed_loop.yaml")
    if args.no_recorder:
        specs = [s for s in specs if s.executable != "recorder"]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain)
    node = rclpy.create_node("bench_monitor", context=ctx)
    seen: list[tuple[float, int]] = []
    node.create_subscription(ActuatorCommand, "/hil/actuators",
                             lambda m: seen.append((time.monotonic(), int(m.t_ns))), QOS_COMMAND)
    odom: list[tuple[float, float, float]] = []  # the true position (ENU) at 50 Hz: is it hovering?
    node.create_subscription(Odometry, "/hil/odom", lambda m: odom.append(
        (m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z)), QOS_COMMAND)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    out = io.StringIO()
    here = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="bench-closed-loop-") as tmp:  # the recorder's bag goes here
        os.chdir(tmp)
        try:
            run_graph(specs, duration_s=args.wall, out=out)
        finally:
            os.chdir(here)
    stop.set()
    th.join(2.0)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    log = out.getvalue()
    timeouts = log.count("lockstep: no actuator command")
    if len(seen) < 2:
        print(log[-6000:])
        print("no actuator commands seen: the graph did not fly", file=sys.stderr)
        return 1
    (w0, t0), (w1, t1) = seen[0], seen[-1]
    # steady state: skip the first 10 % of the commands (discovery, first periods)
    k = len(seen) // 10
    ws, ts = seen[k]
    sim_s, wall_s = (t1 - ts) * 1e-9, w1 - ws
    rtf = sim_s / wall_s if wall_s > 0 else float("nan")
    print(f"closed-loop graph (lockstep, {len(specs)} processes{', no recorder' if args.no_recorder else ''}): "
          f"{(t1 - t0) * 1e-9:.2f} sim s in {w1 - w0:.1f} wall s after the first command; steady "
          f"{sim_s:.2f} sim s / {wall_s:.1f} wall s = {rtf:.3f}x real time ({len(seen)} commands, "
          f"{timeouts} lockstep timeout warnings)")
    err = max((math.dist(p, (0.0, 0.0, 10.0)) for p in odom), default=math.nan)
    print(f"hover: max distance of the true position from the 10 m set point {err:.2f} m over {len(odom)} odom "
          f"samples")
    print("BENCH_JSON " + json.dumps({"bench": "closed_loop_graph", "rtf": round(rtf, 4),
                                      "recorder": not args.no_recorder, "commands": len(seen),
                                      "timeout_warnings": timeouts, "hover_err_max_m": round(err, 3), "cpus": os.cpu_count()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
