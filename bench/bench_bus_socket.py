"""Benchmark: the soft FPGA's virtual bus serving a driver, alone and while other local processes misbehave.

The soft FPGA runs as its console script (own process, as in use). A driver in this process sends
one ICM-20689 WHO_AM_I SPI transfer at a time (the protocol's one request in flight) and times each
round trip. Phase 1: the driver alone. Phase 2: the same while a second process, in a loop, opens
connections that pipeline 200 requests and reset with the replies unread, keeps one connection
that never reads its replies, leaves requests cut off, and sends requests stamped 9.9 s ahead of
the FPGA clock (issue 18 items 3 and 8). Reported per phase: requests per second and round-trip
p50/p99/max [us]; then the hostile process's counts. Every reply must be WHO_AM_I = 0x98 and the
server must still be running at the end. Usage:
    .venv/bin/python bench/bench_bus_socket.py [--seconds S]     (default 5 s per phase)
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import socket
import struct
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "test")] + [str(p) for p in sorted((ROOT / "src").glob("hil_*")) if p.is_dir()]

from soft_fpga_helpers import start_soft_fpga, stop_soft_fpga  # noqa: E402

from hil_adapter_bridge.buses.socket_server import OP, VirtualBusClient, pack_request  # noqa: E402


def hostile(address: tuple[str, int], stop: mp.Event, counts: mp.Array) -> None:  # type: ignore[type-arg]
    """Resetting, non-reading, half-open and clock-ahead clients, round robin, until ``stop``."""
    hog = socket.create_connection(address)
    hog.setblocking(False)
    burst = pack_request(OP["DESCRIBE"]) * 200
    ahead = VirtualBusClient(address)
    while not stop.is_set():
        s = socket.create_connection(address)                       # reset with replies unread
        s.sendall(burst)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        s.close()
        counts[0] += 1
        try:                                                         # a client that never reads
            hog.send(burst)
        except (BlockingIOError, OSError):
            pass
        h = socket.create_connection(address)                       # a request cut off, then gone
        h.sendall(pack_request(OP["SPI_TRANSFER"], payload=b"\xf5\x00")[:9])
        h.close()
        counts[1] += 1
        now = ahead.request(OP["CLOCK"]).t_ns                        # 9.9 s ahead of the FPGA clock
        r = ahead.request(OP["SPI_TRANSFER"], 0, 0, now + 9_900_000_000, 0, b"\xf5\x00")
        counts[2] += int(r.status != 0)
    hog.close()
    ahead.close()


def drive(address: tuple[str, int], seconds: float) -> dict[str, float]:
    rtt = []
    with VirtualBusClient(address) as c:
        end = time.perf_counter() + seconds
        while (t0 := time.perf_counter()) < end:
            miso = c.spi_transfer(0, 0, b"\xf5\x00")
            rtt.append(time.perf_counter() - t0)
            if miso != b"\x00\x98":
                raise SystemExit(f"wrong WHO_AM_I answer {miso!r}")
    us = np.array(rtt) * 1e6
    return {"requests_per_s": len(us) / seconds, "p50_us": float(np.percentile(us, 50)),
            "p99_us": float(np.percentile(us, 99)), "max_us": float(us.max())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="length of each phase [s]")
    args = ap.parse_args()
    proc, eps = start_soft_fpga("--no-pwm", "--no-gps-pty")
    try:
        address = tuple(eps["bus"])
        drive(address, 0.5)  # warm-up (first calls into the chips)
        alone = drive(address, args.seconds)
        stop, counts = mp.Event(), mp.Array("q", 3)
        h = mp.Process(target=hostile, args=(address, stop, counts), daemon=True)
        h.start()
        attacked = drive(address, args.seconds)
        stop.set()
        h.join(timeout=10)
        alive = proc.poll() is None
        for name, r in (("driver alone", alone), ("with hostile clients", attacked)):
            print(f"{name:22s}: {r['requests_per_s']:8.0f} requests/s, round trip p50 {r['p50_us']:.0f} us, "
                  f"p99 {r['p99_us']:.0f} us, max {r['max_us']:.0f} us")
        print(f"hostile process: {counts[0]} connections reset with 200 replies unread, {counts[1]} requests "
              f"cut off, {counts[2]} requests 9.9 s ahead refused, 1 client never reading; server running: {alive}")
        print("BENCH_JSON " + json.dumps({"vbus_alone_requests_per_s": round(alone["requests_per_s"]),
                                          "vbus_alone_p99_us": round(alone["p99_us"]),
                                          "vbus_attacked_requests_per_s": round(attacked["requests_per_s"]),
                                          "vbus_attacked_p99_us": round(attacked["p99_us"]),
                                          "vbus_resets_survived": counts[0]}))
        return 0 if alive else 1
    finally:
        stop_soft_fpga(proc)


if __name__ == "__main__":
    sys.exit(main())
