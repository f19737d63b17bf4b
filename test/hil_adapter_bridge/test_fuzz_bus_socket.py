"""Robustness of the software FPGA's virtual-bus socket: 100k random and mutated requests, junk
connections, clients that hang up mid-request and clients that reset the connection with replies
unread (issue 18 item 3). Every request is answered or its connection closed, nothing stalls, and a
well-formed driver request still gets the chip's answer.
Deterministic (seeded generator); bounded in count and time.
"""

from __future__ import annotations

import socket
import struct
import time

import numpy as np
from soft_fpga_helpers import start_soft_fpga, stop_soft_fpga

from hil_adapter_bridge.buses.socket_server import CLOCK_NOW, REP, REQ, VirtualBusClient, pack_request

N_REQUESTS = 100_000


class Requests:
    """Fuzz requests drawn in bulk from one seeded generator: the right magic and version, and
    everything else random or nearly valid (ops, buses, targets, times, read lengths, payloads)."""

    OPS = np.array([1, 1, 1, 2, 3, 4, 4, 5, 6, 0, 7, 255])

    def __init__(self, rng: np.random.Generator, n: int) -> None:
        self.kind = rng.integers(0, 100, n)
        self.op = self.OPS[rng.integers(0, len(self.OPS), n)]
        self.bus = rng.integers(0, 3, n)
        self.target = np.where(rng.random(n) < 0.8, np.array([0, 1, 0x0E, 0x77])[rng.integers(0, 4, n)],
                               rng.integers(0, 256, n))
        tsel = rng.integers(0, 3, n)
        self.t_rand = rng.integers(0, 2**63, n, dtype=np.int64)
        self.tsel = tsel
        self.n_read = np.where(rng.random(n) < 0.75, np.array([0, 1, 7])[rng.integers(0, 3, n)],
                               rng.integers(0, 4096, n))
        self.body_len = rng.integers(0, 64, n)
        self.seq = rng.integers(0, 65536, n)
        self.cut = rng.integers(1, REQ.size, n)
        self.bytes = rng.integers(0, 256, 64 * n + 64, dtype=np.uint8).tobytes()

    def request(self, i: int) -> bytes:
        t_ns = (CLOCK_NOW, 0, int(self.t_rand[i]))[int(self.tsel[i])]
        body = self.bytes[64 * i:64 * i + int(self.body_len[i])]
        return pack_request(int(self.op[i]), int(self.seq[i]), int(self.bus[i]), int(self.target[i]), t_ns,
                            int(self.n_read[i]), body)

    def junk(self, i: int) -> bytes:
        return self.bytes[64 * i:64 * i + 40]


def read_reply(s: socket.socket) -> bytes | None:
    head = b""
    while len(head) < REP.size:
        chunk = s.recv(REP.size - len(head))
        if not chunk:
            return None
        head += chunk
    n = struct.unpack_from("<H", head, 16)[0]
    body = b""
    while len(body) < n:
        chunk = s.recv(n - len(body))
        if not chunk:
            return None
        body += chunk
    return head + body


def test_100k_bad_requests_leave_the_virtual_bus_serving():
    proc, eps = start_soft_fpga("--no-pwm", "--no-gps-pty")  # its own process: the fuzzer has its own GIL
    addr = tuple(eps["bus"])
    reqs = Requests(np.random.default_rng(777), N_REQUESTS)
    t0 = time.monotonic()
    answered = closed = resets = 0

    def connect() -> socket.socket:
        c = socket.create_connection(addr)
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        c.settimeout(10.0)  # generous: a loaded machine or a first JIT compile in a chip
        return c

    try:
        s = connect()
        for i in range(N_REQUESTS):
            kind = int(reqs.kind[i])
            if kind == 0:  # junk that is not the protocol at all: one BAD_REQUEST, then the server hangs up
                s.sendall(reqs.junk(i))
                reply = read_reply(s)
                assert reply is None or reply[6] == 3
                s.close()
                s = connect()
                closed += 1
            elif kind == 1:  # a client that hangs up in the middle of a request
                s.sendall(reqs.request(i)[:int(reqs.cut[i])])
                s.close()
                s = connect()
                closed += 1
            elif kind == 2:  # a client that pipelines requests, then resets the connection unread
                s.sendall(reqs.request(i) * 20)
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                s.close()
                s = connect()
                closed += 1
                resets += 1
            else:  # one request in flight, as the protocol has it
                req = reqs.request(i)
                s.sendall(req)
                reply = read_reply(s)
                assert reply is not None and reply[:2] == b"VB" and reply[4:6] == req[4:6], "request not answered"
                answered += 1
        s.close()
        elapsed = time.monotonic() - t0
        assert elapsed < 30.0, elapsed
        assert answered > 0.94 * N_REQUESTS and closed > 1000 and resets > 500
        with VirtualBusClient(addr) as c:  # a driver still gets the chips' answers
            assert c.spi_transfer(0, 0, b"\xf5\x00") == b"\x00\x98"  # ICM-20689 WHO_AM_I
            assert c.i2c_write_read(0, 0x0E, b"\x00", 1).payload == b"\x10"  # IST8310 WAI
            # the fuzz may have left the MS5611 resetting at a sim time the frozen clock never passes:
            # read the PROM half a second of sim time later (within the 1 s the FPGA accepts ahead)
            t = c.request(6).t_ns + 500_000_000
            assert c.spi_transfer(1, 0, b"\xa2\x00\x00", t)[1:] == (40127).to_bytes(2, "big")  # MS5611 C1
        assert proc.poll() is None  # still running
    finally:
        stop_soft_fpga(proc)
