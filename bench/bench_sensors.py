"""Offline generation of all four sensors (no ROS): real-time factor of the measurement models.

    python bench/bench_sensors.py [--seconds 60] [--repeat 5] [--truth truth.npz] [--ros 20 [--batch-size 10]]

Truth: a recorded TruthBatch (``np.savez`` of ``TruthBatch.to_dict()``) or, by default, a
synthetic 1 kHz climbing circle with wind. Each sensor runs its shipped chip file at its default
rate (IMU 1 kHz publish with 8 kHz gyro / 4 kHz accel chip samples, mag 50 Hz, baro 100 Hz, GNSS
5 Hz) as one whole-flight call. Prints the best of ``--repeat`` runs per sensor (process CPU time
and wall time: the machine is shared, CPU time is the stable figure), the total and the real-time
factor (target >= 1000x), then the per-call cost of the node path (one sample per call).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from hil_dynamics.models.state import TruthBatch
from hil_sensors.models.baro import BaroModel
from hil_sensors.models.config import load_chip
from hil_sensors.models.gnss_receivers import make_gnss_receiver
from hil_sensors.models.imu import ImuModel
from hil_sensors.models.mag import MagModel
from hil_sensors.models.synthetic import circle_truth


def _models():
    return {
        "imu (icm20689)": ImuModel(load_chip("icm20689")),
        "mag (ist8310)": MagModel(load_chip("ist8310")),
        "baro (ms5611)": BaroModel(load_chip("ms5611")),
        "gnss (ublox_m8n)": make_gnss_receiver(load_chip("ublox_m8n")),
    }


def _times(model, truth: TruthBatch) -> np.ndarray:
    return np.arange(0, int(truth.t_ns[-1]) + 1, model.period_ns, dtype=np.int64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--truth", default=None, help="npz of TruthBatch.to_dict() (default: synthetic circle)")
    ap.add_argument("--ros", type=float, default=0.0, metavar="SECONDS",
                    help="also run the four nodes over ROS for SECONDS of real time (needs scripts/env.sh)")
    ap.add_argument("--batch-size", type=int, default=1, help="the nodes' batch_size parameter in --ros mode")
    args = ap.parse_args()
    if args.truth:
        with np.load(args.truth) as z:
            truth = TruthBatch.from_dict({k: z[k] for k in z.files})
    else:
        truth = circle_truth(args.seconds)
    flight_s = (int(truth.t_ns[-1]) - int(truth.t_ns[0])) * 1e-9
    print(f"truth: {len(truth)} samples, {flight_s:.1f} s")
    best: dict[str, float] = {}
    wall: dict[str, float] = {}
    counts: dict[str, int] = {}
    for model in _models().values():  # warm-up: numba caches, imports
        model.measure(truth.slice(0, 3), _times(model, truth.slice(0, 3)), np.random.default_rng(0))
    for r in range(args.repeat):
        for name, model in _models().items():
            t = _times(model, truth)
            c0, w0 = time.process_time(), time.perf_counter()
            s = model.measure(truth, t, np.random.default_rng(r))
            c1, w1 = time.process_time(), time.perf_counter()
            best[name] = min(best.get(name, np.inf), c1 - c0)
            wall[name] = min(wall.get(name, np.inf), w1 - w0)
            counts[name] = len(s)
    total = sum(best.values())
    total_wall = sum(wall.values())
    for name, dt in best.items():
        print(f"  {name:18s} {counts[name]:7d} samples  cpu {dt * 1e3:7.1f} ms  wall {wall[name] * 1e3:7.1f} ms  "
              f"{flight_s / dt:8.0f}x real time (cpu)")
    print(f"all four sensors: cpu {total * 1e3:.1f} ms (wall {total_wall * 1e3:.1f} ms) for {flight_s:.0f} s -> "
          f"{flight_s / total:.0f}x real time by CPU time, {flight_s / total_wall:.0f}x by wall time "
          f"(best of {args.repeat}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores)")

    # node path: one sample per call, the truth window the nodes keep
    print("node path (one sample per call):")
    for name, model in _models().items():
        t = _times(model, truth)[:200]
        rng = np.random.default_rng(0)
        lookback = int(round(getattr(model.cfg, "latency_s", 0.0) * 1e9)) + model.period_ns
        windows = []
        for tk in t:
            i0 = int(np.searchsorted(truth.t_ns, tk - lookback, side="right")) - 1
            i1 = int(np.searchsorted(truth.t_ns, tk, side="right"))
            windows.append(truth.slice(max(0, i0), i1))
        c0 = time.process_time()
        for tk, win in zip(t, windows, strict=True):
            model.measure(win, [tk], rng)
        per = (time.process_time() - c0) / len(t)
        print(f"  {name:18s} {per * 1e6:8.0f} us cpu per sample  (budget at {model.rate_hz:g} Hz: "
              f"{1e6 / model.rate_hz:.0f} us, {per * model.rate_hz * 100:.0f} % of one core)")
    if args.ros > 0:
        try:
            ros_main(args.ros, args.batch_size)
        except ImportError as exc:
            print(f"over ROS: skipped ({exc}; source scripts/env.sh)")


# ---------------------------------------------------------------------------------- over ROS
_PLAYER = """
import sys, time
import rclpy
from hil_dynamics.conversions import truth_to_msg
from hil_msgs.msg import VehicleState
from hil_sensors.models.synthetic import circle_truth
from hil_common.qos import QOS_RELIABLE
seconds = float(sys.argv[1])
rclpy.init()
node = rclpy.create_node("bench_truth_player")
pub = node.create_publisher(VehicleState, "/hil/truth", QOS_RELIABLE)
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() < 4 and time.monotonic() < deadline:
    time.sleep(0.05)
truth = circle_truth(seconds + 1.0)
msgs = [truth_to_msg(truth, i) for i in range(len(truth))]
n = int(seconds * 1000)
t0 = time.perf_counter()
late = 0
for i in range(n):
    pub.publish(msgs[i])
    left = t0 + (i + 1) * 1e-3 - time.perf_counter()
    if left > 0:
        time.sleep(left)
    else:
        late += 1
wall = time.perf_counter() - t0
print(f"{n} messages in {wall:.2f} s ({n / wall:.0f} Hz), {late} ticks late")
node.destroy_node()
rclpy.shutdown()
"""


def ros_main(seconds: float, batch_size: int) -> None:
    """The four sensor nodes, each in its own process, fed a 1 kHz wall-clock truth stream.

    Prints per sensor: samples received vs expected (lost = missing sample stamps), the receive
    rate and the p50/p99 deviation of the receive period from the nominal period.
    """
    import os
    import struct
    import subprocess
    import sys

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import FluidPressure, Imu, MagneticField, NavSatFix

    domain = 150 + os.getpid() % 50
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    procs = []
    for mod in ("imu_node", "mag_node", "baro_node", "gnss_node"):
        cmd = [sys.executable, "-c", f"from hil_sensors.nodes.{mod} import main; main()", "--ros-args",
               "-p", f"batch_size:={batch_size}"]
        procs.append(subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("bench_sensors_ros", context=ctx)
    topics = {"imu": ("/hil/imu0/imu_clean", Imu, 1000.0), "mag": ("/hil/mag0/mag_clean", MagneticField, 50.0),
              "baro": ("/hil/baro0/pressure_clean", FluidPressure, 100.0),
              "gnss": ("/hil/gnss0/fix_clean", NavSatFix, 5.0)}
    rx: dict[str, list[tuple[float, int]]] = {k: [] for k in topics}
    # The monitor must not be the bottleneck it measures: raw CDR (no deserialisation; the stamp is
    # header.stamp, the first 8 bytes after the 4-byte encapsulation header) and a 5 s deep reader
    # queue, as a recorder would use, so a scheduling stall of this process loses nothing.
    monitor_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

    def on_raw(data: bytes, key: str) -> None:
        sec, nsec = struct.unpack_from("<iI", data, 4)
        rx[key].append((time.perf_counter(), sec * 10**9 + nsec))

    for key, (topic, typ, _) in topics.items():
        node.create_subscription(typ, topic, lambda m, k=key: on_raw(m, k), monitor_qos, raw=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 30.0
        while any(node.count_publishers(t) < 1 for t, _, _ in topics.values()) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        # the truth player is a process of its own, so this one only listens
        player = subprocess.Popen([sys.executable, "-c", _PLAYER, str(seconds)], env=env, stdout=subprocess.PIPE,
                                  text=True)
        procs.append(player)
        n = int(seconds * 1000)
        end = time.perf_counter() + seconds + 40.0
        while player.poll() is None and time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.01)
        end = time.perf_counter() + 3.0
        while time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.01)
        played = (player.stdout.read() if player.stdout else "").strip()
        print(f"truth player: {played}")
        print(f"over ROS, {seconds:g} s of 1 kHz truth in real time, batch_size={batch_size}, "
              f"nodes in 4 processes:")
        for key, (_, _, rate) in topics.items():
            got = rx[key]
            period_ns = int(round(1e9 / rate))
            expected = n * 1_000_000 // period_ns
            stamps = {s for _, s in got}
            lost = sum(1 for k in range(expected) if k * period_ns not in stamps)
            w = np.array([t for t, _ in got])
            if w.size > 2:
                dev = np.abs(np.diff(w) - 1.0 / rate) * 1e3
                rate_rx = (w.size - 1) / (w[-1] - w[0])
                p50, p99 = np.percentile(dev, [50, 99])
            else:
                rate_rx, p50, p99 = 0.0, float("nan"), float("nan")
            print(f"  {key:5s} {len(got):6d}/{expected:6d} samples, lost {lost:5d}, rate {rate_rx:8.1f} Hz "
                  f"(nominal {rate:g}), period deviation p50 {p50:.2f} ms p99 {p99:.2f} ms")
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                _, err = p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                continue
            for line in (err or "").splitlines():
                if "samples published" in line:
                    print(f"  node side: {line.strip()}")
        with open("/proc/loadavg") as fh:
            print(f"  machine load average during the run: {fh.read().split()[0]} (2 cores, shared)")
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


if __name__ == "__main__":
    main()
