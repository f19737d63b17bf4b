"""The launched graph's recorder: loss and throughput, with and without lockstep flow control.

Runs ``hil launch config/launch/default.yaml`` (every node its own process) for ``--wall`` seconds,
stops it with SIGINT, and reads the bag: sim time reached (so the real-time factor), messages
written and per wall second, the recorder's own loss count (``hil.recorder.lost``: samples missing
from each topic's grid) and recorded vs published for /hil/truth and the four sensors (what each
node says it published at exit). ``--no-flow`` runs the same graph with the dynamics not waiting for
the recorder (``recorder_progress: ''``), as before issue 16. Load from other processes changes the
real-time factor (flow control turns a slow recorder into a slow simulation, not into loss).

    python bench/bench_recorder.py --wall 30            # flow control (the default graph)
    python bench/bench_recorder.py --wall 30 --no-flow  # without
    python bench/bench_recorder.py --alone 20000        # the recorder node alone, one process: N queued
                                                        # sensor_msgs/Imu on 4 topics, messages per CPU s

Run it under scripts/env.sh, with the workspace built.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PUBLISHED = {
    "/hil/truth": r"dynamics: (\d+) states published on /hil/truth",
    "/hil/imu0/imu": r"imu0: (\d+) samples published",
    "/hil/mag0/mag": r"mag0: (\d+) samples published",
    "/hil/baro0/pressure": r"baro0: (\d+) samples published",
    "/hil/gnss0/fix": r"gnss0: (\d+) samples published",
}


def run(wall_s: float, flow: bool, workdir: Path) -> dict[str, object]:
    from hil_campaigns.bag import read_bag

    doc = yaml.safe_load((ROOT / "config" / "launch" / "default.yaml").read_text())
    if not flow:
        for node in doc["nodes"]:
            if node["name"] == "dynamics":
                node["parameters"]["recorder_progress"] = ""
    launch = workdir / "graph.yaml"
    launch.write_text(yaml.safe_dump({"nodes": doc["nodes"]}))
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "68"))
    log_path = workdir / "launch.log"
    with log_path.open("w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "hil_campaigns.cli", "launch", str(launch)], cwd=workdir,
                                env=env, stdout=log, stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + 120
        started = "the recorder is ready" if flow else "recording /hil/truth"
        while started not in log_path.read_text() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        t0 = time.monotonic()
        time.sleep(wall_s)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
        stop_s = time.monotonic() - t0 - wall_s
    text = log_path.read_text()
    [bag_dir] = [p.parent for p in (workdir / "runs").glob("rec_*/metadata.yaml")]
    bag = read_bag(bag_dir)
    total = sum(len(t) for t in bag.topics.values())
    sim_s = (bag["/hil/truth"].t_ns[-1] - bag["/hil/truth"].t_ns[0]) / 1e9 if len(bag["/hil/truth"]) else 0.0
    lost = json.loads(bag.custom_data.get("hil.recorder.lost", "{}"))
    pub = {}
    for topic, pattern in PUBLISHED.items():
        m = re.search(pattern, text)
        pub[topic] = (int(m.group(1)) if m else None, len(bag[topic]) if topic in bag.topics else 0)
    return {"flow": flow, "wall_s": wall_s, "sim_s": round(sim_s, 3), "rtf": round(sim_s / wall_s, 4),
            "messages": total, "msg_per_wall_s": round(total / wall_s, 1), "lost_on_grid": sum(lost.values()),
            "published_recorded": pub, "stop_s": round(stop_s, 1)}


def alone(n: int) -> dict[str, object]:
    """The Recorder node in this process: ``n`` sensor_msgs/Imu queued on each of 4 topics, then timed
    while it takes and writes them all (wall and process CPU)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    from hil_campaigns.nodes.recorder import Recorder

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "69")))
    with tempfile.TemporaryDirectory(prefix="bench-recorder-") as tmp:
        pub_node = rclpy.create_node("bench_pub", context=ctx)
        qos = QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE)
        pubs = [pub_node.create_publisher(Imu, f"/hil/bench{i}/imu", qos) for i in range(4)]
        rec = Recorder(context=ctx, parameter_overrides=[
            rclpy.parameter.Parameter("output", value=str(Path(tmp) / "bag")),
            rclpy.parameter.Parameter("stamp_source", value="header"),
            rclpy.parameter.Parameter("qos_depth", value=min(n, 100_000))])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(rec)
        deadline = time.monotonic() + 30
        while not all(p.get_subscription_count() for p in pubs) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        msg = Imu()
        msg.orientation.w = 1.0
        msg.header.frame_id = "imu0"
        for k in range(n):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            for p in pubs:
                p.publish(msg)
        t0, c0 = time.perf_counter(), time.process_time()
        while sum(rec.counts.values()) < 4 * n and time.perf_counter() - t0 < 120:
            ex.spin_once(timeout_sec=0.1)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        got = sum(rec.counts.values())
        rec.destroy_node()
        pub_node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return {"messages": got, "queued": 4 * n, "wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
            "msg_per_wall_s": round(got / wall), "msg_per_cpu_s": round(got / cpu)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wall", type=float, default=30.0, help="wall seconds the graph records (default 30)")
    ap.add_argument("--no-flow", action="store_true", help="the dynamics does not wait for the recorder")
    ap.add_argument("--alone", type=int, default=0, metavar="N",
                    help="instead: the recorder alone, N queued messages on each of 4 topics")
    args = ap.parse_args()
    if args.alone:
        res_alone = alone(args.alone)
        print(json.dumps(res_alone))
        print(f"recorder alone: {res_alone['messages']}/{res_alone['queued']} messages, "
              f"{res_alone['msg_per_wall_s']}/s wall, {res_alone['msg_per_cpu_s']} per CPU s")
        return
    with tempfile.TemporaryDirectory(prefix="bench-recorder-") as tmp:
        res = run(args.wall, not args.no_flow, Path(tmp))
    print(json.dumps(res, indent=1))
    print(f"flow control {'on' if res['flow'] else 'off'}: {res['sim_s']} sim s in {res['wall_s']} wall s "
          f"(RTF {res['rtf']}), {res['messages']} messages ({res['msg_per_wall_s']}/s), lost on the grid "
          f"{res['lost_on_grid']}, recorded/published " + ", ".join(
              f"{t}: {r}/{p}" for t, (p, r) in res["published_recorded"].items()))  # type: ignore[attr-defined]


if __name__ == "__main__":
    main()
