"""fault_injector at 10 / 600 / 5,000 faults: tick cost, idle CPU, service latency (issue 18 item 10).

One process, loopback only, on a private ROS domain: the injector (``time_base: start``) and a client
node on one executor. For each size the faults are loaded with one LoadCampaign (``yaml_text``):
99 % armed far in the future, 1 % periodic (2 s period, active now: a few transitions per second).
Figures: LoadCampaign time; mean tick cost (the heap, over 2 s of campaign time), split into the
median idle tick and the cost per published transition event, next to the full scan the timer did
before (``tick_events`` on every fault); the node's process CPU over 2 s of spinning with the
1 % periodic faults switching ("busy CPU"), and with the same number of faults none of which is
due ("idle CPU": the timer sleeps until the next transition, at most IDLE_PERIOD_S); median and
p95 round trip of InjectFault and ListFaults.

    source scripts/env.sh && python bench/bench_injector.py [--sizes 10 600 5000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_faults", "hil_campaigns"):
    sys.path.insert(0, str(ROOT / "src" / pkg))


def campaign_text(n: int, periodic: bool = True) -> str:
    lines = ["faults:"]
    for i in range(n):
        if periodic and i % 100 == 99:
            lines.append(f"  - {{target: imu0, mode: bias, magnitude: 0.1, onset_s: 0.0, intermittency: periodic, "
                         f"period_s: 2.0, duty: 0.{1 + i % 8}}}")
        else:
            lines.append(f"  - {{target: imu0, mode: bias, magnitude: 0.1, onset_s: {100.0 + i:.1f}, "
                         "duration_s: 5.0}")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 600, 5000])
    args = ap.parse_args()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from hil_faults.conversions import fault_to_msg
    from hil_faults.models.fault import FaultCase
    from hil_faults.models.schedule import tick_events
    from hil_faults.nodes.fault_injector import FaultInjector
    from hil_msgs.srv import InjectFault, ListFaults, LoadCampaign

    print(f"{'faults':>6} {'load s':>7} {'tick us':>8} {'idle tick us':>12} {'events':>6} {'us/event':>8} "
          f"{'scan us':>9} {'busy CPU %':>10} {'idle CPU %':>10} {'inject ms p50/p95':>18} {'list ms p50/p95':>16}")
    for k, n in enumerate(args.sizes):
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=150 + (os.getpid() + k) % 60)
        node = FaultInjector(context=ctx, parameter_overrides=[
            Parameter("time_base", value="start"), Parameter("targets", value=["imu0"]),
            Parameter("forbid_past_onset", value=False)])
        client = rclpy.create_node("bench_client", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(client)

        def call(cli, req, ex=ex):  # type: ignore[no-untyped-def]
            fut = cli.call_async(req)
            t0 = time.perf_counter()
            while not fut.done():
                ex.spin_once(timeout_sec=0.05)
            return time.perf_counter() - t0, fut.result()

        load = client.create_client(LoadCampaign, "/hil/faults/load_campaign")
        inject = client.create_client(InjectFault, "/hil/faults/inject")
        listing = client.create_client(ListFaults, "/hil/faults/list")
        for c in (load, inject, listing):
            c.wait_for_service(timeout_sec=5.0)
        t_load, r = call(load, LoadCampaign.Request(yaml_text=campaign_text(n)))
        assert r.accepted and len(r.fault_ids) == n, r.reason
        # tick cost: the timer's work, called directly (mean of 200 ticks 10 ms apart in campaign time:
        # each moves the time_base origin back by one timer period instead of waiting for it)
        # each tick is timed alone and split by whether it published transition events (counted by
        # wrapping the node's event publisher), so the idle tick and the per-event cost show apart
        for _ in range(3):
            node._tick()
        published = node._event
        n_events = [0]

        def counted(*a, _pub=published, _n=n_events, **kw):  # type: ignore[no-untyped-def]
            _n[0] += 1
            return _pub(*a, **kw)

        node._event = counted
        idle_s, busy_s, events = [], [], 0
        for _ in range(200):
            node._origin_ns -= 10_000_000
            n_events[0] = 0
            t0 = time.perf_counter()
            node._tick()
            dt = time.perf_counter() - t0
            (busy_s if n_events[0] else idle_s).append(dt)
            events += n_events[0]
        node._event = published
        tick_us = (sum(idle_s) + sum(busy_s)) / 200 * 1e6
        idle_us = statistics.median(idle_s) * 1e6 if idle_s else float("nan")
        per_event_us = (sum(busy_s) - len(busy_s) * idle_us / 1e6) / events * 1e6 if events else float("nan")
        faults, now = node.schedule.faults, node.now_ns()
        t0 = time.perf_counter()
        for f in faults:  # what the timer did before: every fault, every tick
            tick_events(f, node._states.get(f.fault_id, "armed"), now - 10_000_000, now)
        scan_us = (time.perf_counter() - t0) * 1e6
        # idle CPU of spinning with the timer at 100 Hz
        c0, w0 = time.process_time(), time.perf_counter()
        while time.perf_counter() - w0 < 2.0:
            ex.spin_once(timeout_sec=0.05)
        cpu = (time.process_time() - c0) / (time.perf_counter() - w0) * 100.0
        lat_i, lat_l = [], []
        for i in range(20):
            f = FaultCase(target="imu0", mode="bias", magnitude=0.2, onset_s=5000.0 + i)
            lat_i.append(call(inject, InjectFault.Request(fault=fault_to_msg(f)))[0] * 1e3)
            lat_l.append(call(listing, ListFaults.Request())[0] * 1e3)

        def p(xs: list[float]) -> str:
            xs = sorted(xs)
            return f"{statistics.median(xs):.1f}/{xs[int(0.95 * (len(xs) - 1))]:.1f}"

        ex.shutdown()
        client.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        idle_cpu = idle_cpu_percent(n, 210 + (os.getpid() + k) % 20)
        print(f"{n:>6} {t_load:>7.2f} {tick_us:>8.1f} {idle_us:>12.1f} {events:>6} {per_event_us:>8.0f} "
              f"{scan_us:>9.0f} {cpu:>10.1f} {idle_cpu:>10.2f} {p(lat_i):>18} {p(lat_l):>16}", flush=True)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    return 0


def idle_cpu_percent(n: int, domain: int) -> float:
    """Process CPU [% of one core] of spinning the injector alone for 2 s with ``n`` faults, none due."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from hil_faults.nodes.fault_injector import FaultInjector
    from hil_msgs.srv import LoadCampaign

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = FaultInjector(context=ctx, parameter_overrides=[
        Parameter("time_base", value="start"), Parameter("targets", value=["imu0"])])
    r = node._on_load(LoadCampaign.Request(yaml_text=campaign_text(n, periodic=False)), LoadCampaign.Response())
    assert r.accepted and len(r.fault_ids) == n, r.reason
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    end = time.perf_counter() + 0.5
    while time.perf_counter() < end:  # the first tick evaluates the new faults
        ex.spin_once(timeout_sec=0.05)
    c0, w0 = time.process_time(), time.perf_counter()
    while time.perf_counter() - w0 < 2.0:
        ex.spin_once(timeout_sec=0.05)
    cpu = (time.process_time() - c0) / (time.perf_counter() - w0) * 100.0
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return cpu


if __name__ == "__main__":
    sys.exit(main())
