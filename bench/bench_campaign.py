"""Benchmark: an offline campaign of 60 s, quadrotor, all four sensors at default rates, three faults.

Target (issue 5): >= 100x real time on one core, MCAP bag written; with ``--dut reference`` the same
campaign flown closed loop by the reference autopilot (issue 14's target: >= 100x as well). Prints the real-time factor of
the whole run and where the wall time goes, per stage of ``hil_campaigns.runner`` (dynamics, each
sensor's model and its message encoding, bag writing), after a warm-up run (imports, numba JIT
caches, chip files). Then it compares the bag path alone against the per-message rosbags path
(``serialize_cdr`` + ``Writer.write``) on the same IMU messages.

    .venv/bin/python bench/bench_campaign.py [--duration 60] [--repeat 3] [--campaign default] [--dut reference]

The machine is shared: take the best of ``--repeat`` runs and the ratios, not the absolutes.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    sys.path.insert(0, str(ROOT / "src" / pkg))


def per_message_reference(n: int, tmp: Path) -> tuple[float, float]:
    """us per message for the same Imu messages: (bulk CdrLayout + BagWriter, rosbags per message)."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer

    from hil_campaigns.bag import BagWriter, blank, layout_of, stamp_fields
    from hil_campaigns.bag.types import typestore

    store = typestore()
    t = np.arange(n, dtype=np.int64) * 1_000_000
    acc = np.random.default_rng(0).normal(size=(n, 3))
    template = blank("sensor_msgs/msg/Imu", header=blank("std_msgs/msg/Header", frame_id="imu0"))
    layout = layout_of("sensor_msgs/msg/Imu", template)
    t0 = time.perf_counter()
    with BagWriter(tmp / "bulk") as bag:
        bag.add_topic("/imu", "sensor_msgs/msg/Imu")
        bag.write_fields("/imu", t, layout, {**stamp_fields(t), "linear_acceleration": acc})
    bulk = (time.perf_counter() - t0) / n * 1e6
    Imu, Header, Time, Vec = (store.types[k] for k in ("sensor_msgs/msg/Imu", "std_msgs/msg/Header",
                                                       "builtin_interfaces/msg/Time", "geometry_msgs/msg/Vector3"))
    t0 = time.perf_counter()
    with Writer(tmp / "per_message", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
        for i in range(n):
            sec, nsec = divmod(int(t[i]), 1_000_000_000)
            msg = Imu(Header(Time(sec, nsec), "imu0"), template.orientation, template.orientation_covariance,
                      Vec(0.0, 0.0, 0.0), template.angular_velocity_covariance, Vec(*acc[i]),
                      template.linear_acceleration_covariance)
            w.write(conn, int(t[i]), store.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
    per_msg = (time.perf_counter() - t0) / n * 1e6
    return bulk, per_msg


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--campaign", default="default", help="campaign name or file (default: default, 3 faults)")
    ap.add_argument("--duration", type=float, default=60.0, help="sim seconds (default 60)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs after the warm-up (default 3)")
    ap.add_argument("--dut", choices=("none", "reference"), default="none",
                    help="none: open loop, the truth-state controller flies (default, the recording path alone); "
                         "reference: closed loop, the reference autopilot flies on the faulted sensors (target "
                         ">= 100x); the fault-free twin is not flown here")
    args = ap.parse_args()

    from hil_campaigns.campaign import load_campaign
    from hil_campaigns.dut_spec import DutSpec
    from hil_campaigns.runner import run_campaign

    c = load_campaign(args.campaign)
    c = dataclasses.replace(c, duration_s=args.duration,
                            dut=DutSpec(name=args.dut, twin=False) if args.dut == "reference" else DutSpec(name="none"))
    print(f"campaign {c.name}: {args.duration:g} s, vehicle {c.vehicle}, sensors "
          + ", ".join(f"{n} ({s.chip} {s.rate_hz:g} Hz)" for n, s in c.sensors.items())
          + f", {len(c.faults)} faults, dut {c.dut.name}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_campaign_"))
    try:
        warm = dataclasses.replace(c, duration_s=min(2.0, args.duration))
        run_campaign(warm, tmp / "warm")
        results, cpu = [], []
        for i in range(args.repeat):
            c0 = time.process_time()
            results.append(run_campaign(c, tmp / f"run{i}"))
            cpu.append(time.process_time() - c0)
        best = min(results, key=lambda r: r.wall_s)
        size = sum(p.stat().st_size for p in best.bag_path.iterdir())
        print("runs: " + ", ".join(f"{r.wall_s:.3f} s" for r in results)
              + "  (process CPU: " + ", ".join(f"{x:.3f} s" for x in cpu) + ")")
        print(f"best: {best.sim_s:g} s sim in {best.wall_s:.3f} s wall = {best.real_time_factor:.1f}x real time "
              f"(target >= 100x); {best.messages} messages, {size / 1e6:.1f} MB MCAP")
        print(f"best by process CPU time: {min(cpu):.3f} s = {best.sim_s / min(cpu):.1f}x real time "
              f"(the machine is shared: CPU time is the stabler figure)")
        total = sum(best.stages.values())
        print(f"{'stage':<22}{'wall s':>9}{'share':>8}")
        for name, sec in sorted(best.stages.items(), key=lambda kv: -kv[1]):
            print(f"{name:<22}{sec:9.3f}{sec / total * 100:7.1f}%")
        print(f"{'(outside stages)':<22}{best.wall_s - total:9.3f}")
        bulk, per_msg = per_message_reference(20_000, tmp)
        print(f"bag path on 20k sensor_msgs/Imu: bulk CdrLayout + BagWriter {bulk:.2f} us/message, "
              f"rosbags serialize_cdr + Writer.write {per_msg:.2f} us/message ({per_msg / bulk:.0f}x)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
