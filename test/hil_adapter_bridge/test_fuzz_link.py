"""Robustness of the UDP link: 100k random and mutated datagrams into the software FPGA and into the
bridge's link socket, over loopback. Nothing crashes or stalls, every bad datagram is counted and
dropped, and valid traffic still works afterwards (a PX4 driver reads what the host sent last).
Deterministic (seeded generator); bounded in count and time.
"""

from __future__ import annotations

import socket
import struct
import time

import numpy as np
import pytest

from hil_adapter_bridge.buses.socket_server import VirtualBusClient
from hil_adapter_bridge.link import protocol as p
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.link.endpoint import LinkEndpoint
from hil_adapter_bridge.link.feeder import FpgaFeeder
from hil_adapter_bridge.link.samples import ImuChunk, MagSample
from hil_adapter_bridge.mavlink.px4_drivers import GYRO_RADPS_PER_LSB, Px4Icm20689Driver, Px4Ist8310Driver
from hil_adapter_bridge.soft_fpga import RemoteI2cBus, RemoteSpiBus, SoftFpga

N_DATAGRAMS = 100_000
BATCH = 50  # datagrams in flight before the receiver drains (stays far below the socket buffer)
T, C = p.FrameType, p.Chip


def recrc(d: bytearray) -> bytes:
    d[24:28] = struct.pack("<I", p.crc32(bytes(d[:24]) + bytes(d[28:])))
    return bytes(d)


def valid_pool(t_ns: int) -> list[bytes]:
    lf = p.LinkFault("fz", "imu0", "noise", 0.0, {"ber": 1e-4, "line": 1.0}, onset_s=1e6)  # far in the future
    items = [
        (T.FIFO_APPEND, C.ICM20689, p.FifoAppend(125000, 250000, 30.0, np.full((8, 3), 0.1), np.full((4, 3), 1.0))),
        (T.REGISTER_IMAGE, C.IST8310, p.afe_mag([2e-5, 0.0, 4e-5], 25.0)),
        (T.REGISTER_IMAGE, C.MS5611, p.afe_baro(100000.0, 20.0)),
        (T.UART_TX, C.UBX_M8N, p.UartBytes(9600, b"$GPTXT,01,01,02,fuzz*00\r\n")),
        (T.FAULT_MASKS, C.ICM20689, p.split_fault_masks(1, [lf])[0]),
        (T.TIME_SYNC, C.LINK, p.TimeSync(0, 0.0)),
        (T.HEARTBEAT, C.LINK, p.Heartbeat(7, 0, 0)),
        (T.ACTUATOR_CAPTURE, C.LINK, p.ActuatorCapture((1500, 1500))),
        (T.LINK_STATUS, C.LINK, p.LinkStatus(1, {})),
        (T.UART_RX, C.UBX_M8N, p.UartBytes(9600, b"\xb5\x62\x0a\x04\x00\x00\x0e\x34")),
        (T.RAW_TRANSFER, C.ICM20689, p.RawTransfer(p.Bus.SPI, 1, b"\x00\x98", b"\x00\x98")),
    ]
    return [p.encode_datagram(ft, pl.encode(), chip=ch, seq=i, t_ns=t_ns) for i, (ft, ch, pl) in enumerate(items)]


def mutate(rng: np.random.Generator, pool: list[bytes]) -> bytes:
    """One fuzz datagram: random bytes, or a valid frame with flipped bits, cut, extended, or with a
    header field or the payload changed and the CRC made valid again (so payload decoders run).
    The sim time of valid-CRC frames is left alone: a host that announces another time is obeyed."""
    kind = int(rng.integers(0, 8))
    base = bytearray(pool[int(rng.integers(0, len(pool)))])
    if kind == 0:
        return rng.integers(0, 256, int(rng.integers(0, 1500)), dtype=np.uint8).tobytes()
    if kind == 1:
        for _ in range(int(rng.integers(1, 9))):
            i = int(rng.integers(0, len(base)))
            base[i] ^= 1 << int(rng.integers(0, 8))
        return bytes(base)
    if kind == 2:
        return bytes(base[:int(rng.integers(0, len(base)))])
    if kind == 3:
        return bytes(base) + rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8).tobytes()
    if kind == 4:  # header fields other than t_ns, CRC fixed
        off = int(rng.choice([4, 5, 6, 7, 8, 9, 20, 21, 22]))
        base[off] = int(rng.integers(0, 256))
        return recrc(base)
    if kind == 5:  # payload bytes replaced, CRC fixed
        n = len(base) - p.HEADER_SIZE
        if n > 0:
            for _ in range(int(rng.integers(1, 6))):
                base[p.HEADER_SIZE + int(rng.integers(0, n))] = int(rng.integers(0, 256))
        return recrc(base)
    if kind == 6:  # random payload under a valid header of a random known type
        body = rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8).tobytes()
        ft = int(rng.choice([int(t) for t in T]))
        head = bytearray(base[:p.HEADER_SIZE])
        head[5] = ft
        head[20:22] = struct.pack("<H", len(body))
        return recrc(head + bytearray(body))
    # kind 7: a valid frame resent (duplicate / reordered sequence numbers)
    return bytes(base)


def test_the_soft_fpga_survives_100k_bad_datagrams_and_still_serves_the_driver():
    fpga = SoftFpga(link=("127.0.0.1", 0), bus_address=("127.0.0.1", 0), pwm_address=("127.0.0.1", 0),
                    gps_pty=False)
    fpga.bus_server.start()
    host = LinkEndpoint(("127.0.0.1", 0), fpga.endpoint.address)
    feeder = FpgaFeeder(host, CommFaults(), time_rate=0.0)
    # most of the fuzz comes from the owner's own address (so every decoder runs), one batch in ten
    # from another local process, which must not get past the owner check
    owner_sock = host._sock  # noqa: SLF001 - the host endpoint's socket: datagrams from the owner's address
    foreign = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = np.random.default_rng(20240607)
    pool = valid_pool(1_000_000)
    t0 = time.monotonic()
    try:
        feeder.tick(1_000_000, time.monotonic_ns())  # heartbeat, time sync, the (empty) fault lists
        fuzzed = from_foreign = 0
        for i in range(N_DATAGRAMS // BATCH):
            src = foreign if i % 10 == 5 else owner_sock
            for _ in range(BATCH):
                src.sendto(mutate(rng, pool), fpga.endpoint.address)
            fuzzed += BATCH
            from_foreign += BATCH if src is foreign else 0
            if i % 20 == 0:  # real host traffic keeps arriving in between
                feeder.on_imu("imu0", ImuChunk(1_000_000 + i, 125_000, 250_000, np.zeros((8, 3)), np.zeros((4, 3)),
                                               25.0))
            sent = fuzzed + host.stats.tx_datagrams
            deadline = time.monotonic() + 2.0
            while fpga.endpoint.stats.rx_datagrams < sent and time.monotonic() < deadline:
                fpga.step(0.01)
            assert fpga.endpoint.stats.rx_datagrams == sent, "receiver stalled or the kernel dropped datagrams"
        elapsed = time.monotonic() - t0
        st = fpga.endpoint.stats
        rejected = sum(st.rejected.values())
        assert st.rx_datagrams == rejected + st.bad_payload + st.rx_ok + st.tracker.duplicated + st.tracker.stale
        assert st.foreign == from_foreign == N_DATAGRAMS // 10 and st.owner_changes == 0
        assert rejected - st.foreign > N_DATAGRAMS * 0.3 and st.bad_payload > 1000 and fpga.stats.bad_frames > 100
        assert fpga.stats.internal_errors == 0  # every refusal was a checked one, none an accident
        assert elapsed < 30.0
        # the owner's session survived its own garbage and nobody else took it; the chips still do
        # their job for a driver
        # garbage with forged sequence numbers from the owner's address leaves the tracker anywhere;
        # a restarted host (same address, new session id) is taken at its first datagram
        host.new_session()
        feeder.send_fault_masks(1_000_000)  # as with every heartbeat: the FPGA's lists follow the host's again
        bus = VirtualBusClient(fpga.bus_server.address)
        t = fpga.clock.now() // 1_000_000 * 1_000_000 + 1_000_000
        imu = Px4Icm20689Driver(RemoteSpiBus(bus, 0), 0, t)
        mag = Px4Ist8310Driver(RemoteI2cBus(bus, 0), 0x0E, t)
        gyro = np.array([0.25, -0.5, 1.0])
        rows = []
        for k in range(1, 41):
            tk = t + k * 1_000_000
            feeder.on_imu("imu0", ImuChunk(tk - 875_000, 125_000, 250_000, np.tile(gyro, (8, 1)),
                                           np.zeros((4, 3)), 25.0))
            if k % 10 == 0:
                feeder.on_mag("mag0", MagSample(tk, np.array([3e-5, 0.0, 0.0]), 25.0))
            deadline = time.monotonic() + 2.0
            while fpga.clock.now() < tk - 875_000 and time.monotonic() < deadline:
                fpga.step(0.01)
            rows.append(imu.run_until(tk).gyro_frd_radps)
            mag.run_until(tk)
        assert fpga.endpoint.peer == host.address and st.owner_changes == 0 and st.tracker.restarts >= 1
        g = np.vstack(rows[5:])
        assert len(g) > 100 and np.all(np.abs(g - gyro) <= GYRO_RADPS_PER_LSB)
        bus.close()
    finally:
        foreign.close()
        host.close()
        fpga.close()


def test_the_bridge_link_socket_survives_100k_bad_datagrams_from_its_fpga():
    fuzz = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fuzz.bind(("127.0.0.1", 0))
    ep = LinkEndpoint(("127.0.0.1", 0), fuzz.getsockname())  # the fuzzer plays the FPGA
    feeder = FpgaFeeder(ep, CommFaults())
    rng = np.random.default_rng(99)
    pool = valid_pool(5_000_000)
    good = p.encode_datagram(T.ACTUATOR_CAPTURE, p.ActuatorCapture((1200, 1800)).encode(), t_ns=6_000_000)
    t0 = time.monotonic()
    captures = []
    try:
        sent = 0
        for i in range(N_DATAGRAMS // BATCH):
            for _ in range(BATCH):
                fuzz.sendto(mutate(rng, pool), ep.address)
            sent += BATCH
            if i % 100 == 0:
                fuzz.sendto(good, ep.address)
                sent += 1
            deadline = time.monotonic() + 2.0
            while ep.stats.rx_datagrams < sent and time.monotonic() < deadline:
                ep.wait(0.01)
                captures += feeder.poll()
            assert ep.stats.rx_datagrams == sent
        assert time.monotonic() - t0 < 30.0
        st = ep.stats
        assert sum(st.rejected.values()) > N_DATAGRAMS * 0.4 and st.bad_payload > 1000
        # the real capture frames came through (a resent one is a duplicate of the same sequence number)
        assert sum(1 for c in captures if c.pwm_us == (1200, 1800)) >= 1
        assert len(feeder.records) <= 10_000  # raw-transfer log stays bounded
        assert feeder.stats.internal_errors == 0
    finally:
        fuzz.close()
        ep.close()


@pytest.mark.parametrize("n", [0, 27, 1473, 65507])
def test_a_datagram_of_any_size_is_counted_not_fatal(n):
    ep = LinkEndpoint(("127.0.0.1", 0))
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.sendto(bytes(n), ep.address)
        assert ep.wait(2.0)
        assert ep.receive() == [] and ep.stats.rx_datagrams == 1 and sum(ep.stats.rejected.values()) == 1
    finally:
        s.close()
        ep.close()
