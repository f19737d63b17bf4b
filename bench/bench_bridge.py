"""Benchmark: the bridge's outputs on loopback.

1. FPGA link, real-time paced: IMU at 1 kHz (each chunk 8 gyro + 4 accel samples: 8 kHz FIFO
   content), magnetometer 100 Hz, barometer 100 Hz, GNSS 10 Hz (the host-side u-blox set to 10 Hz
   NAV-PVT), through the bridge's feeder (the code path bridge_node runs after message conversion)
   into UDP. A receiver in another process (plain socket + the protocol's header check) stamps each
   datagram. Reported: latency from the sample stamp (the time the sample reaches the bridge, as a sensor
   message would) to (a) ``sendto`` returning ("on the wire") and (b) the receiver holding it,
   p50/p99/max; datagrams sent and received, lost/duplicated/reordered by sequence number; the
   bridge's CPU (thread time of the feeder calls) per datagram and per sample message. Target p99 < 1 ms.
2. MAVLink lockstep: the bridge's HIL core and TCP server against the PX4 stand-in
   (mavlink/standin.py) in another process, which runs its own 250 Hz loop on its lockstep clock and
   answers when its outputs update (as PX4 SITL). HIL_SENSOR at 250 Hz on the step grid; a step that
   sent one waits for the answer stamped with its time (after the first answer), as the dynamics node
   does. Physics steps per second at 250 Hz and 1 kHz physics, with the chip path (values through the
   chip emulators and PX4's driver loops) and without.

The ROS transport in front of the bridge (sensor node -> bridge_node callback) is not included; see
reference/performance.md for its figures. Usage:
    .venv/bin/python bench/bench_bridge.py [--duration S] [--lockstep-steps N]
(the issue's figure is --duration 60; the default is a quick 10 s run).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import socket
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(p) for p in sorted((ROOT / "src").glob("hil_*")) if p.is_dir()]

from hil_adapter_bridge.chips.ubx import GnssSolution, ubx_frame  # noqa: E402
from hil_adapter_bridge.link import protocol as p  # noqa: E402
from hil_adapter_bridge.link.commfaults import CommFaults  # noqa: E402
from hil_adapter_bridge.link.endpoint import LinkEndpoint  # noqa: E402
from hil_adapter_bridge.link.feeder import FpgaFeeder  # noqa: E402
from hil_adapter_bridge.link.samples import BaroSample, ImuChunk, MagSample  # noqa: E402
from hil_adapter_bridge.link.stats import SequenceTracker  # noqa: E402

MS = 1_000_000


# ---------------------------------------------------------------------------- FPGA link


def receiver(port_q: mp.Queue, stop: mp.Event, out_q: mp.Queue) -> None:
    """Receive datagrams, stamp them, check them, count sequence numbers (runs in its own process)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.2)
    port_q.put(s.getsockname()[1])
    tracker = SequenceTracker()
    lat_ns: list[int] = []
    kinds: dict[int, int] = {}
    bad = 0
    while not stop.is_set():
        try:
            data = s.recv(2048)
        except TimeoutError:
            continue
        now = time.monotonic_ns()
        frame, reason = p.check_datagram(data)
        if frame is None:
            bad += 1
            continue
        tracker.update(frame.seq)
        kinds[frame.frame_type] = kinds.get(frame.frame_type, 0) + 1
        if frame.frame_type in (p.FrameType.FIFO_APPEND, p.FrameType.REGISTER_IMAGE):
            stamp = frame.t_ns + (875_000 if frame.frame_type == p.FrameType.FIFO_APPEND else 0)
            lat_ns.append(now - stamp)
    out_q.put(dict(received=tracker.received, lost=tracker.lost, duplicated=tracker.duplicated,
                   reordered=tracker.reordered, bad=bad, kinds=kinds, lat_ns=np.array(lat_ns, dtype=np.int64)))


def pct(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q)) / 1e3 if len(x) else float("nan")


def bench_link(duration_s: float) -> None:
    ctx = mp.get_context("spawn")
    port_q, out_q, stop = ctx.Queue(), ctx.Queue(), ctx.Event()
    rx = ctx.Process(target=receiver, args=(port_q, stop, out_q), daemon=True)
    rx.start()
    port = port_q.get(timeout=30)
    ep = LinkEndpoint(("127.0.0.1", 0), ("127.0.0.1", port))
    feeder = FpgaFeeder(ep, CommFaults(), time_rate=1.0)
    # the host-side M8N at 10 Hz with NAV-PVT on (as PX4 configures it): CFG-RATE 100 ms, CFG-MSG
    m8n = feeder._m8n["gnss0"]
    m8n.receive(ubx_frame(0x06, 0x08, (100).to_bytes(2, "little") + (1).to_bytes(2, "little")
                          + (1).to_bytes(2, "little")), 0)
    m8n.receive(ubx_frame(0x06, 0x01, bytes([0x01, 0x07, 1])), 0)
    m8n.baud = 115200
    rng = np.random.default_rng(1)
    g8 = rng.normal(0, 0.01, (8, 3))
    a4 = rng.normal(0, 0.05, (4, 3)) + [0, 0, -9.81]
    send_lat: list[int] = []
    late: list[int] = []
    n_msgs = {"imu": 0, "mag": 0, "baro": 0, "gnss": 0}
    t_start = time.monotonic_ns()
    k = 0
    cpu = 0.0
    wall0 = time.monotonic()
    sent0 = ep.stats.tx_datagrams

    def timed(fn, *a) -> None:  # type: ignore[no-untyped-def]
        nonlocal cpu
        c0 = time.thread_time()
        fn(*a)
        cpu += time.thread_time() - c0

    while True:
        k += 1
        due = t_start + k * MS
        now = time.monotonic_ns()
        if due > now:  # pace at 1 kHz on the monotonic clock
            time.sleep((due - now) / 1e9)
        if due - t_start > duration_s * 1e9:
            break
        # the sample arrives now (as a sensor message would reach the bridge): its stamp
        stamp = time.monotonic_ns()
        late.append(stamp - due)
        timed(feeder.on_imu, "imu0", ImuChunk(stamp - 875_000, 125_000, 250_000, g8, a4, 35.0))
        send_lat.append(time.monotonic_ns() - stamp)
        n_msgs["imu"] += 1
        if k % 10 == 0:
            stamp = time.monotonic_ns()
            timed(feeder.on_mag, "mag0", MagSample(stamp, np.array([2e-5, 0.0, 4e-5]), 30.0))
            send_lat.append(time.monotonic_ns() - stamp)
            stamp = time.monotonic_ns()
            timed(feeder.on_baro, "baro0", BaroSample(stamp, 100000.0, 20.0))
            send_lat.append(time.monotonic_ns() - stamp)
            n_msgs["mag"] += 1
            n_msgs["baro"] += 1
        if k % 100 == 0:
            timed(feeder.on_gnss, "gnss0", GnssSolution(t_ns=k * MS, lat_deg=47.0, lon_deg=8.0, height_m=500.0,
                                                        hmsl_m=450.0))
            n_msgs["gnss"] += 1
        if k % 10 == 0:  # the node's 10 ms timer: TIME_SYNC, heartbeat, the M8N's UART bytes
            timed(feeder.tick, k * MS, time.monotonic_ns())
    wall = time.monotonic() - wall0
    sent = ep.stats.tx_datagrams - sent0
    time.sleep(0.3)
    stop.set()
    res = out_q.get(timeout=30)
    rx.join(timeout=10)
    ep.close()
    sl = np.array(send_lat, dtype=np.int64)
    rl = res["lat_ns"]
    msgs = sum(n_msgs.values())
    print(f"FPGA link, {duration_s:g} s real time: IMU 1 kHz (8 kHz FIFO content), mag 100 Hz, baro 100 Hz, GNSS 10 Hz")
    print(f"  messages in: {n_msgs}; datagrams sent {sent} ({sent / wall:.0f}/s), received {res['received']}, "
          f"lost {res['lost']}, duplicated {res['duplicated']}, reordered {res['reordered']}, bad {res['bad']}")
    print(f"  latency stamp -> sendto returned [us]: p50 {pct(sl, 50):.1f}  p99 {pct(sl, 99):.1f}  "
          f"max {sl.max() / 1e3:.1f}")
    print(f"  latency stamp -> receiver has it [us]: p50 {pct(rl, 50):.1f}  p99 {pct(rl, 99):.1f}  "
          f"max {rl.max() / 1e3 if len(rl) else float('nan'):.1f}  (n = {len(rl)})")
    print(f"  bridge CPU (feeder calls): {cpu / wall * 100:.1f} % of one core; {cpu / max(sent, 1) * 1e6:.1f} us "
          f"per datagram, {cpu / max(msgs, 1) * 1e6:.1f} us per sample message")
    lt = np.array(late, dtype=np.int64)
    print(f"  (scheduling of this paced loop, not the bridge: wake-up late by p50 {pct(lt, 50):.0f} us, "
          f"p99 {pct(lt, 99):.0f} us)")
    ok = res["lost"] == 0 and res["duplicated"] == 0 and res["received"] >= sent
    print(f"  target p99 < 1 ms on the wire (sendto: a loopback datagram is in the receiver's queue when it "
          f"returns): {'met' if ok and pct(sl, 99) < 1000.0 else 'NOT met'}; at the receiving process: "
          f"{'met' if ok and pct(rl, 99) < 1000.0 else 'not met'} (includes its wake-up on this machine)")


# ---------------------------------------------------------------------------- MAVLink lockstep


def px4_standin(port: int, stop: mp.Event) -> None:
    """The PX4 stand-in (its own 250 Hz loop on its lockstep clock, answers when its outputs update)."""
    from hil_adapter_bridge.mavlink.standin import Px4StandIn

    px = Px4StandIn("127.0.0.1", port, controls=lambda p: [0.5, 0.5, 0.5, 0.5], arm_delay_s=0.0, need_fix=False)
    px.keep_received = False
    while not stop.is_set():
        try:
            px.poll(0.05)
        except Exception:  # noqa: BLE001 - the simulator closed: done
            break


def bench_lockstep(physics_hz: float, steps: int, use_chips: bool, sensor_hz: float = 250.0) -> float:
    """Physics steps per wall second in PX4's lockstep: HIL_SENSOR at ``sensor_hz`` on the step grid,
    each answered by the stand-in's 250 Hz loop; a step that sent a HIL_SENSOR waits for the answer
    stamped with its time (after the first answer), as the dynamics node does."""
    from hil_adapter_bridge.mavlink.hil_bridge import MavlinkHil
    from hil_adapter_bridge.mavlink.server import HilServer

    server = HilServer("127.0.0.1", 0)
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    proc = ctx.Process(target=px4_standin, args=(server.address[1], stop), daemon=True)
    proc.start()
    deadline = time.monotonic() + 30
    while not server.connected and time.monotonic() < deadline:
        server.poll(0.01)
    hil = MavlinkHil(server, CommFaults(), use_chips=use_chips, rate_hz=sensor_hz)
    dt = int(round(1e9 / physics_hz))
    n_g, n_a = dt // 125_000, dt // 250_000
    g = np.tile([0.01, -0.02, 0.03], (n_g, 1))
    a = np.tile([0.0, 0.0, -9.81], (n_a, 1))
    per_mag = max(int(round(physics_hz / 100)), 1)
    per_gnss = max(int(round(physics_hz / 5)), 1)
    answered = [-1]

    def take(wait_for_us: int | None) -> None:
        until = time.monotonic() + 5.0
        while True:
            for c in hil.poll(0.001 if wait_for_us is not None else 0.0):
                answered[0] = max(answered[0], c.time_usec)
            if wait_for_us is None or answered[0] >= wait_for_us:
                return
            if time.monotonic() > until:
                raise RuntimeError(f"no HIL_ACTUATOR_CONTROLS for {wait_for_us} us")

    def step(k: int) -> None:
        t = k * dt
        if k % per_mag == 0:
            hil.on_mag(MagSample(t, np.array([2e-5, 0.0, 4e-5]), 25.0))
            hil.on_baro(BaroSample(t, 100000.0, 20.0))
        if k % per_gnss == 0:
            hil.on_gnss(GnssSolution(t_ns=t, lat_deg=47.0, lon_deg=8.0, height_m=500.0, hmsl_m=450.0))
        sent = hil.on_imu(ImuChunk(t - (n_g - 1) * 125_000, 125_000, 250_000, g, a, 30.0))
        take(sent[0].time_usec if sent and answered[0] >= 0 else None)

    for k in range(1, 51):  # warm-up (JIT caches, connection, PX4's first answer)
        step(k)
    t0 = time.monotonic()
    for k in range(51, 51 + steps):
        step(k)
    wall = time.monotonic() - t0
    stop.set()
    server.close()
    proc.join(timeout=10)
    return steps / wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="FPGA link run [s of real time] (issue: 60)")
    ap.add_argument("--lockstep-steps", type=int, default=2000, help="steps per MAVLink lockstep run")
    args = ap.parse_args(argv)
    print(f"machine: {os.cpu_count()} cores, load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    bench_link(args.duration)
    print(f"MAVLink lockstep against the PX4 stand-in process (own 250 Hz loop; HIL_SENSOR 250 Hz; "
          f"{args.lockstep_steps} physics steps each):")
    for rate in (250.0, 1000.0):
        for chips in (True, False):
            sps = bench_lockstep(rate, args.lockstep_steps, chips)
            print(f"  {rate:6.0f} Hz physics, chip path {'on ' if chips else 'off'}: {sps:7.0f} steps/s "
                  f"= {sps / rate:5.2f} x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
