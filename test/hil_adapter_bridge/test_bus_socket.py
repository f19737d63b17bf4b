"""Virtual bus over a local socket: SPI and I2C transactions from an external client."""

import socket
import struct
import time

import numpy as np
import pytest

from hil_adapter_bridge.buses import I2cBus, SpiBus, VirtualBusClient, VirtualBusServer
from hil_adapter_bridge.buses.socket_server import (
    CLOCK_NOW,
    MAGIC,
    OP,
    REP,
    REQ,
    STATUS,
    TURN_REQUESTS,
    pack_request,
)
from hil_adapter_bridge.chips import Icm20689, Ist8310, Ms5611
from hil_adapter_bridge.errors import BridgeError

MS = 1_000_000


def make_server(address, **limits):  # type: ignore[no-untyped-def]
    imu, baro, mag = Icm20689(), Ms5611(), Ist8310()
    spi = SpiBus(mode=3)
    spi.attach(0, imu, target='imu0')
    spi.attach(1, baro, target='baro0')
    i2c = I2cBus()
    i2c.attach(0x0E, mag, target='mag0')
    return VirtualBusServer(spi={0: spi}, i2c={1: i2c}, address=address, **limits), imu, mag


@pytest.mark.parametrize('kind', ['tcp', 'unix'])
def test_spi_and_i2c_transactions_round_trip(kind, tmp_path):
    address = ('127.0.0.1', 0) if kind == 'tcp' else str(tmp_path / 'vbus.sock')
    server, imu, mag = make_server(address)
    with server, VirtualBusClient(server.address if kind == 'tcp' else address) as c:
        assert c.spi_transfer(0, 0, b'\xf5\x00', t_ns=0) == b'\x00\x98'
        c.spi_transfer(0, 0, b'\x6b\x01', t_ns=0)
        imu.push_samples(0, np.tile([0.0, 0.0, 1.0], (16, 1)), np.zeros((8, 3)), 25.0)
        raw = c.spi_transfer(0, 0, b'\xc7\x00\x00', t_ns=MS)
        assert int.from_bytes(raw[1:], 'big', signed=True) == round(-np.degrees(1.0) * 131.072)
        r = c.i2c_write_read(1, 0x0E, b'\x00', 1, t_ns=MS)
        assert r.status == STATUS['OK'] and r.payload == b'\x10'
        assert c.i2c_read(1, 0x0C, 1, t_ns=MS).status == STATUS['NACK']
        w = c.i2c_write(1, 0x0E, b'\x0a\x01', t_ns=2 * MS)
        assert w.status == STATUS['OK'] and struct.unpack('<H', w.payload)[0] == 2
        d = c.describe()
        assert d['spi']['0']['chip_selects'] == [0, 1] and d['i2c']['1']['addresses'] == [0x0E]
        assert c.request(OP['SPI_TRANSFER'], bus=5, target=0, t_ns=3 * MS, payload=b'\x00').status == \
            STATUS['NO_DEVICE']
        back = c.request(OP['SPI_TRANSFER'], bus=0, target=0, t_ns=1, payload=b'\xf5\x00')
        assert back.status == STATUS['ERROR'] and b'backwards' in back.payload


def test_a_malformed_request_is_refused_and_changes_nothing():
    server, imu, _ = make_server(('127.0.0.1', 0))
    with server:
        s = socket.create_connection(server.address, timeout=5)
        s.sendall(b'XX' + bytes(REQ.size - 2))
        reply = s.recv(REP.size)
        magic, _, _, _, status, _, _, _ = REP.unpack(reply)
        assert magic == MAGIC and status == STATUS['BAD_REQUEST']
        assert s.recv(1) == b''                                 # connection closed
        s.close()
        assert server.bad_requests == 1 and imu.regs[0x6B] == 0x40


def test_the_server_binds_loopback_only():
    with pytest.raises(BridgeError, match='127.0.0.1 only'):
        VirtualBusServer(address=('0.0.0.0', 0))


def test_clock_now_uses_the_server_clock():
    server, imu, _ = make_server(('127.0.0.1', 0))
    server.clock_ns = lambda: 42 * MS
    with server, VirtualBusClient(server.address) as c:
        r = c.request(OP['SPI_TRANSFER'], 0, 0, payload=b'\xf5\x00')
        assert r.t_ns == 42 * MS and r.payload == b'\x00\x98'


# ---------------------------------------------------------------------- peers that misbehave (issue 18)

def raw_request(op: int, seq: int = 1, t_ns: int = CLOCK_NOW, payload: bytes = b'', bus: int = 0, target: int = 0,
                n_read: int = 0) -> bytes:
    return pack_request(op, seq, bus, target, t_ns, n_read, payload)


def wait_for(cond, timeout_s: float = 5.0) -> bool:  # type: ignore[no-untyped-def]
    """Poll a condition (the server runs in its own thread) until it holds or the deadline passes."""
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


def reset_with_unread_replies(address, n: int = 500) -> None:  # type: ignore[no-untyped-def]
    s = socket.create_connection(address, timeout=5)
    s.sendall(raw_request(OP['DESCRIBE']) * n)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack('ii', 1, 0))  # close = RST
    s.close()


def who_am_i(c: VirtualBusClient, t_ns: int) -> bytes:
    return c.spi_transfer(0, 0, b'\xf5\x00', t_ns=t_ns)


def test_clients_that_reset_with_replies_unread_leave_the_server_serving_the_others():
    server, _, _ = make_server(('127.0.0.1', 0))
    with server, VirtualBusClient(server.address) as driver:
        assert who_am_i(driver, 0) == b'\x00\x98'
        for k in range(20):
            reset_with_unread_replies(server.address)
            assert who_am_i(driver, (k + 1) * MS) == b'\x00\x98'   # the driver's traffic keeps flowing
        # each close with replies unread is an RST, and an RST is ECONNRESET on the next recv or send
        assert wait_for(lambda: server.stats.resets + server.stats.closed == 20 and server.clients == 1)
        assert (server.stats.resets, server.stats.closed) == (20, 0)
        with VirtualBusClient(server.address) as later:           # and a later client is served
            assert who_am_i(later, 30 * MS) == b'\x00\x98'
        assert server._thread is not None and server._thread.is_alive()
        assert server.stats.internal_errors == 0


class FakeMono:
    """The server's monotonic clock [s], advanced by hand."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def make_timed_server(**limits: float) -> tuple[VirtualBusServer, FakeMono]:
    mono = FakeMono()
    server, _, _ = make_server(('127.0.0.1', 0), mono_s=mono, **limits)
    return server, mono


def synced(c: VirtualBusClient, t_ns: int) -> None:
    """Two round trips: the serving loop has then finished a whole round at the current fake time."""
    assert who_am_i(c, t_ns) == b'\x00\x98' and who_am_i(c, t_ns) == b'\x00\x98'


def test_a_client_that_stops_reading_is_not_read_and_is_closed_after_the_stall_timeout():
    server, mono = make_timed_server(stall_timeout_s=0.5, idle_timeout_s=0.0)
    with server, VirtualBusClient(server.address, timeout_s=2.0) as driver:
        hog = socket.create_connection(server.address, timeout=5)
        hog.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        hog.setblocking(False)
        sent = 0
        burst = raw_request(OP['DESCRIBE']) * 1000
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:          # until the hog's send buffer is full: the server stopped reading
            try:
                sent += hog.send(burst)
            except BlockingIOError:
                break
        assert sent > 0 and time.monotonic() < deadline
        for k in range(50):                         # meanwhile the driver is answered (the server's clock stands
            assert who_am_i(driver, k * MS) == b'\x00\x98'   # still: no timeout frees the server for it)
        mono.now_s = 0.5                            # not yet past the stall timeout
        synced(driver, 50 * MS)
        assert server.stats.timeouts == 0 and server.clients == 2

        def stalled_out() -> bool:                  # the server sends to the hog until the socket buffers are
            mono.now_s += 0.1                       # full; 0.5 s after its last byte it is closed
            return server.stats.timeouts == 1

        assert wait_for(stalled_out) and server.clients == 1
        hog.close()
        assert who_am_i(driver, 60 * MS) == b'\x00\x98'


def test_half_open_and_idle_peers_time_out_and_free_their_slot():
    server, mono = make_timed_server(stall_timeout_s=0.3, idle_timeout_s=0.6, max_clients=3)
    with server:
        half = socket.create_connection(server.address, timeout=5)
        half.sendall(raw_request(OP['SPI_TRANSFER'], t_ns=0, payload=b'\xf5\x00')[:11])  # a request cut off
        idle = socket.create_connection(server.address, timeout=5)
        driver = VirtualBusClient(server.address)
        assert who_am_i(driver, 0) == b'\x00\x98'
        extra = socket.create_connection(server.address, timeout=5)   # a 4th peer: refused at once
        assert extra.recv(1) == b'' and wait_for(lambda: server.stats.refused == 1)
        extra.close()
        mono.now_s = 0.3
        synced(driver, MS)
        assert server.stats.timeouts == 0 and server.clients == 3
        mono.now_s = 0.36                         # the cut-off request first (looked for every 0.05 s)
        assert wait_for(lambda: server.stats.timeouts == 1) and half.recv(1) == b''
        for k in range(4, 7):                     # the idle one later (quiet > 0.6 s); the driver, busy all
            mono.now_s = k / 10                   # along, stays
            synced(driver, k * MS)
            assert server.stats.timeouts == 1 and server.clients == 2, k
        mono.now_s = 0.66
        assert wait_for(lambda: server.stats.timeouts == 2) and idle.recv(1) == b''
        synced(driver, 8 * MS)
        assert server.stats.timeouts == 2 and server.clients == 1
        with VirtualBusClient(server.address) as later:
            assert who_am_i(later, 9 * MS) == b'\x00\x98'
        driver.close()
        half.close()
        idle.close()


def test_a_client_that_half_closes_still_gets_every_reply():
    server, _, _ = make_server(('127.0.0.1', 0))
    with server:
        s = socket.create_connection(server.address, timeout=5)
        s.sendall(b''.join(raw_request(OP['SPI_TRANSFER'], seq=i, t_ns=i * MS, payload=b'\xf5\x00')
                           for i in range(100)))
        s.shutdown(socket.SHUT_WR)
        data = b''
        while chunk := s.recv(65536):
            data += chunk
        s.close()
        assert len(data) == 100 * (REP.size + 2) and data.count(b'\x00\x98') == 100
        assert wait_for(lambda: server.stats.closed == 1 and server.clients == 0)


def test_each_connection_keeps_its_own_time_and_the_chips_one_shared_time():
    server, _, _ = make_server(('127.0.0.1', 0))
    with server, VirtualBusClient(server.address) as a, VirtualBusClient(server.address) as b:
        ra = a.request(OP['SPI_TRANSFER'], 0, 0, 10 * MS, payload=b'\xf5\x00')
        rb = b.request(OP['SPI_TRANSFER'], 0, 0, 5 * MS, payload=b'\xf5\x00')   # behind a: served, not refused
        assert ra.status == rb.status == STATUS['OK'] and rb.payload == b'\x00\x98'
        assert ra.t_ns == 10 * MS and rb.t_ns >= 10 * MS                        # at the chips' time, as on the wire
        assert b.request(OP['SPI_TRANSFER'], 0, 0, 6 * MS, payload=b'\xf5\x00').status == STATUS['OK']
        back = b.request(OP['SPI_TRANSFER'], 0, 0, 4 * MS, payload=b'\xf5\x00')  # behind its own last request
        assert back.status == STATUS['ERROR'] and b'backwards' in back.payload
        assert server.stats.backwards == 1


def test_a_request_far_ahead_of_the_clock_is_refused_for_that_client_only():
    now = [2_000 * MS]
    imu, mag = Icm20689(), Ist8310()
    spi = SpiBus(mode=3)
    spi.attach(0, imu, target='imu0')
    i2c = I2cBus()
    i2c.attach(0x0E, mag, target='mag0')
    server = VirtualBusServer({0: spi}, {1: i2c}, clock_ns=lambda: now[0], max_ahead_s=1.0, clock_name='FPGA')
    with server, VirtualBusClient(server.address) as driver, VirtualBusClient(server.address) as rogue:
        assert driver.request(OP['SPI_TRANSFER'], 0, 0, 2_001 * MS, payload=b'\xf5\x00').status == STATUS['OK']
        r = rogue.request(OP['SPI_TRANSFER'], 0, 0, 2_000 * MS + 9_900 * MS, payload=b'\xf5\x00')   # 9.9 s ahead
        assert r.status == STATUS['ERROR'] and b'ahead of the FPGA clock' in r.payload
        assert rogue.i2c_write_read(1, 0x0E, b'\x00', 1, t_ns=12_000 * MS).status == STATUS['ERROR']
        for k in range(2, 50):                                    # the driver keeps its own time
            ok = driver.request(OP['SPI_TRANSFER'], 0, 0, (2_000 + k) * MS, payload=b'\xf5\x00')
            assert ok.status == STATUS['OK'] and ok.t_ns < 2_100 * MS and ok.payload == b'\x00\x98'
        assert driver.request(OP['CLOCK']).t_ns == 2_000 * MS
        assert server.stats.ahead == 2 and server.stats.backwards == 0
        near = rogue.request(OP['SPI_TRANSFER'], 0, 0, 2_900 * MS, payload=b'\xf5\x00')   # within the 1 s
        assert near.status == STATUS['OK']
        later = driver.request(OP['SPI_TRANSFER'], 0, 0, 2_050 * MS, payload=b'\xf5\x00')
        assert later.status == STATUS['OK'] and later.t_ns >= 2_900 * MS   # not locked out: served at chip time


def test_bad_server_limits_are_refused_naming_the_field():
    with pytest.raises(BridgeError, match='max_ahead_s: -1 not allowed'):
        VirtualBusServer(max_ahead_s=-1)
    with pytest.raises(BridgeError, match='max_clients: 0 not allowed'):
        VirtualBusServer(max_clients=0)
    with pytest.raises(BridgeError, match='stall_timeout_s: -2 not allowed'):
        VirtualBusServer(stall_timeout_s=-2)


def test_a_client_flooding_requests_cannot_make_another_wait_for_all_of_them():
    server, _, _ = make_server(('127.0.0.1', 0))
    order: list[int] = []
    handle = server.handle

    def logged(op, *args):  # type: ignore[no-untyped-def]
        order.append(op)
        return handle(op, *args)

    server.handle = logged  # type: ignore[method-assign]
    with server:
        flood = socket.create_connection(server.address, timeout=5)
        other = socket.create_connection(server.address, timeout=5)
        assert wait_for(lambda: server.clients == 2)
        with server.lock:                                        # hold the server inside the flood's first request
            flood.sendall(raw_request(OP['DESCRIBE']) * 2000)
            assert wait_for(lambda: len(order) == 1)
            other.sendall(raw_request(OP['CLOCK']))
        assert len(other.recv(REP.size)) == REP.size
        assert order.index(OP['CLOCK']) <= TURN_REQUESTS + 1    # the next turn is the other's, not after 2000
        flood.close()
        other.close()
