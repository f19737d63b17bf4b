"""Benchmark of hil_dynamics: simulated seconds per wall second, quadrotor at 1 kHz with the controller.

Figures (one run each, one core, JIT warm-up excluded and reported separately):
- core: the numba loop alone (RK4 rigid body + eq. 1 motors + contacts + cascaded controller + task),
  ``Simulator.advance``;
- simulate(): the offline entry point with the full TruthBatch (environment fields, WMM);
- node lockstep: ``dynamics_node`` stepping as fast as it can (max_speed_factor 0, nobody listening),
  truth + clock published per step (skipped without rclpy / hil_msgs, or with --no-ros).
The last line is ``BENCH_JSON {...}`` for bench/suite.py. Target (issue 3): >= 200x real time; a sweep
(issue 9) spends ``simulate()``'s CPU time per run (printed in ms per run) before sensors and bags.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    sys.path.insert(0, str(ROOT / "src" / pkg))

from hil_dynamics.models.sim import Simulator, simulate  # noqa: E402

TASK = {"type": "circle", "alt_m": 10.0, "radius_m": 10.0, "speed_mps": 4.0}
WIND = {"vel_ned_mps": [2.0, 1.0, 0.0], "gust_std_mps": [0.5, 0.5, 0.2]}


def bench_core(duration_s: float) -> tuple[float, float]:
    sim = Simulator("quad_x_f450", TASK, seed=1, wind=WIND)
    n = int(duration_s * 1000)
    t0, c0 = time.perf_counter(), time.process_time()
    sim.advance(n)
    return duration_s / (time.perf_counter() - t0), duration_s / (time.process_time() - c0)


def bench_simulate(duration_s: float) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    tb = simulate("quad_x_f450", TASK, duration_s, seed=1, wind=WIND)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    assert len(tb) == int(duration_s * 1000)
    return duration_s / wall, duration_s / cpu


def bench_node(duration_s: float) -> tuple[float, float] | None:
    try:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from hil_dynamics.nodes.dynamics_node import DynamicsNode
    except ImportError:
        return None
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=231)
    try:
        params = [Parameter("mode", value="lockstep"), Parameter("max_speed_factor", value=0.0),
                  Parameter("duration_s", value=duration_s), Parameter("odom_rate_hz", value=50.0),
                  Parameter("task", value=json.dumps(TASK))]
        node = DynamicsNode(context=ctx, parameter_overrides=params)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        t0, c0 = time.perf_counter(), time.process_time()
        while node.sim.t_ns < duration_s * 1e9 - 1e6 and time.perf_counter() - t0 < 600:
            ex.spin_once(timeout_sec=0.01)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        sim_s = node.sim.t_ns / 1e9
        ex.shutdown()
        node.destroy_node()
        return sim_s / wall, sim_s / cpu
    finally:
        rclpy.try_shutdown(context=ctx)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per figure (default 60)")
    ap.add_argument("--node-duration", type=float, default=10.0, help="simulated seconds of the node figure")
    ap.add_argument("--no-ros", action="store_true", help="skip the node figure")
    args = ap.parse_args()
    t0 = time.perf_counter()
    simulate("quad_x_f450", TASK, 0.01, seed=1, wind=WIND)  # JIT (or cache load) + WMM grid
    warm = time.perf_counter() - t0
    print(f"warm-up (numba JIT or cache load, imports): {warm:.2f} s")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {os.cpu_count()} cores, load average (1 min) {load:.1f} at start "
          "(wall figures fall with the load; per-CPU-second figures much less)")
    core, core_cpu = bench_core(args.duration)
    print(f"core (physics + controller, 1 kHz): {core:.0f}x real time per wall s, {core_cpu:.0f}x per CPU s "
          f"({args.duration:g} s simulated)")
    full, full_cpu = bench_simulate(args.duration)
    print(f"simulate() with TruthBatch, 1 kHz: {full:.0f}x real time per wall s, {full_cpu:.0f}x per CPU s "
          f"({args.duration:g} s simulated: {1e3 * args.duration / full_cpu:.0f} ms CPU per run)")
    node = None if args.no_ros else bench_node(args.node_duration)
    if node is not None:
        print(f"dynamics_node lockstep (truth + clock published per step): {node[0]:.1f}x real time per wall s, "
              f"{node[1]:.1f}x per CPU s")
    else:
        print("dynamics_node lockstep: skipped (no rclpy/hil_msgs, or --no-ros)")
    print("BENCH_JSON " + json.dumps({
        "core_x": round(core, 1), "core_x_per_cpu_s": round(core_cpu, 1),
        "simulate_x": round(full, 1), "simulate_x_per_cpu_s": round(full_cpu, 1),
        "simulate_cpu_ms_per_run": round(1e3 * args.duration / full_cpu, 1),
        "node_lockstep_x": None if node is None else round(node[0], 2),
        "node_lockstep_x_per_cpu_s": None if node is None else round(node[1], 2),
        "warmup_s": round(warm, 2), "load_avg": round(load, 2), "target_x": 200}))

if __name__ == "__main__":
    main()
