"""Robustness of the MAVLink HIL server: 100k random and mutated MAVLink frames over TCP, clients that
vanish and come back; bad frames are counted, valid actuator controls keep arriving, nothing stalls.
Deterministic (seeded generator); bounded in count and time.
"""

from __future__ import annotations

import socket
import time

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.mavlink.hil_bridge import MavlinkHil
from hil_adapter_bridge.mavlink.server import HilServer

N_FRAMES = 100_000
FLUSH = bytes(300)  # zeros end any half-parsed bogus frame, so the next valid one is read from its start


def frames(rng: np.random.Generator, mav: mavlink2.MAVLink) -> list[bytes]:
    """Valid frames of the messages the server interprets, with hostile field values."""
    nan, inf = float("nan"), float("inf")
    out = [
        mav.hil_actuator_controls_encode(int(rng.integers(0, 2**63)), [nan, inf, -inf] + [3e38] * 13,
                                         int(rng.integers(0, 256)), int(rng.integers(0, 2**63))).pack(mav),
        mav.command_long_encode(1, 1, 511, 0, nan, nan, 0, 0, 0, 0, 0).pack(mav),
        mav.command_long_encode(1, 1, 511, 0, 115.0, inf, 0, 0, 0, 0, 0).pack(mav),
        mav.command_long_encode(1, 1, 511, 0, 115.0, -1.0, 0, 0, 0, 0, 0).pack(mav),
        mav.command_long_encode(1, 1, 511, 0, 3e38, 5000.0, 0, 0, 0, 0, 0).pack(mav),
        mav.command_long_encode(1, 1, 511, 0, 115.0, 5000.0, 0, 0, 0, 0, 0).pack(mav),
        mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav),
        mav.hil_sensor_encode(0, *([0.0] * 13), 0, 0).pack(mav),
    ]
    return out


def mutate(rng: np.random.Generator, pool: list[bytes]) -> bytes:
    kind = int(rng.integers(0, 5))
    base = bytearray(pool[int(rng.integers(0, len(pool)))])
    if kind == 0:
        return rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
    if kind == 1:
        for _ in range(int(rng.integers(1, 6))):
            i = int(rng.integers(0, len(base)))
            base[i] ^= 1 << int(rng.integers(0, 8))
        return bytes(base)
    if kind == 2:
        return bytes(base[:int(rng.integers(1, len(base)))])
    if kind == 3:  # a start byte and a random header: a frame of random id and length
        return bytes([0xFD]) + rng.integers(0, 256, 9, dtype=np.uint8).tobytes()
    return bytes(base)  # valid, hostile values


def test_100k_bad_frames_and_reconnecting_clients_do_not_stop_the_controls():
    server = HilServer("127.0.0.1", 0)
    hil = MavlinkHil(server, CommFaults(), use_chips=False)
    rng = np.random.default_rng(4242)
    mav = mavlink2.MAVLink(None, 1, 1)
    pool = frames(rng, mav)
    got: list[int] = []
    sent_markers: list[int] = []
    t0 = time.monotonic()

    def pump(until_bytes: int) -> None:
        deadline = time.monotonic() + 3.0
        while server.stats.rx_bytes < until_bytes and time.monotonic() < deadline:
            got.extend(c.time_usec for c in hil.poll(0.01) if 10**12 <= c.time_usec < 2 * 10**12)

    try:
        rx_total = 0
        n = 0
        for session in range(5):  # a client that vanishes and comes back (PX4 restarted)
            c = socket.create_connection(server.address)
            deadline = time.monotonic() + 3.0
            while server.stats.connections < session + 1 and time.monotonic() < deadline:
                server.poll(0.01)
            assert server.connected
            rx_total = server.stats.rx_bytes
            for _ in range(N_FRAMES // 5 // 200):
                chunk = b"".join(mutate(rng, pool) for _ in range(200))
                marker = 10**12 + n
                chunk += FLUSH + mav.hil_actuator_controls_encode(marker, [0.5] * 16, 129, 1).pack(mav)
                sent_markers.append(marker)
                n += 1
                c.sendall(chunk)
                rx_total += len(chunk)
                pump(rx_total)
                assert server.stats.rx_bytes == rx_total, "server stopped reading"
            c.close()
            deadline = time.monotonic() + 3.0
            while server.connected and time.monotonic() < deadline:
                server.poll(0.01)
            assert not server.connected
        elapsed = time.monotonic() - t0
        assert elapsed < 30.0
        s = server.stats
        assert s.connections == 5 and s.disconnects == 5
        assert s.bad_data + s.unknown > 10_000
        assert got == sent_markers  # every valid frame after a flush arrived, in order
        assert hil.stats.bad_messages == 0  # hostile values are clipped, not errors
        assert hil.gt_interval_ns in (None, 5_000_000)
    finally:
        server.close()


def test_a_second_client_is_refused_while_the_owner_is_connected_and_owns_the_link_once_it_closed():
    server = HilServer("127.0.0.1", 0)
    try:
        a = socket.create_connection(server.address)
        deadline = time.monotonic() + 3.0
        while not server.connected and time.monotonic() < deadline:
            server.poll(0.01)
        b = socket.create_connection(server.address)
        while server.stats.refused < 1 and time.monotonic() < deadline:
            server.poll(0.01)
        assert server.stats.refused == 1 and server.peer == a.getsockname()  # the owner keeps the link
        assert b.recv(10) == b""  # refused: closed by the server, however long the owner has been silent
        a.close()  # the owner's connection ends: the next client owns the link
        while server.connected and time.monotonic() < deadline:
            server.poll(0.01)
        c = socket.create_connection(server.address)
        while not server.connected and time.monotonic() < deadline:
            server.poll(0.01)
        assert server.peer == c.getsockname() and server.stats.connections == 2 and server.stats.refused == 1
        for s in (b, c):
            s.close()
    finally:
        server.close()
