"""The UDP endpoint over loopback: delivery, counting of bad traffic, peer restart and pick-up."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link import protocol as p
from hil_adapter_bridge.link.endpoint import LinkEndpoint

T = p.FrameType


def drain(ep: LinkEndpoint, n: int, timeout_s: float = 2.0):
    """Receive until n frames arrived or the deadline passes."""
    out, deadline = [], time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        if ep.wait(0.05):
            out += ep.receive()
    return out


def receive_until(ep: LinkEndpoint, rx_datagrams: int, timeout_s: float = 2.0):
    """Receive until the endpoint has counted ``rx_datagrams`` datagrams (delivered or not)."""
    out, deadline = [], time.monotonic() + timeout_s
    while ep.stats.rx_datagrams < rx_datagrams and time.monotonic() < deadline:
        if ep.wait(0.05):
            out += ep.receive()
    assert ep.stats.rx_datagrams == rx_datagrams
    return out


@pytest.fixture
def pair():
    fpga = LinkEndpoint(("127.0.0.1", 0), role=p.Role.FPGA)
    host = LinkEndpoint(("127.0.0.1", 0), fpga.address, role=p.Role.HOST)
    yield host, fpga
    host.close()
    fpga.close()


def test_both_ends_bind_to_loopback_by_default(pair):
    host, fpga = pair
    assert host.address[0] == "127.0.0.1" and fpga.address[0] == "127.0.0.1"


def test_a_session_opens_with_a_heartbeat_and_frames_arrive_in_order(pair):
    host, fpga = pair
    for i in range(5):
        host.send(T.REGISTER_IMAGE, p.afe_baro(100000.0 + i, 20.0), chip=p.Chip.MS5611, t_ns=i)
    got = drain(fpga, 6)
    assert [r.frame.frame_type for r in got] == [T.HEARTBEAT] + [T.REGISTER_IMAGE] * 5
    assert [r.frame.seq for r in got] == list(range(6))
    assert got[-1].payload.int32_at(p.AFE_BARO_PRESSURE_MPA) == 100004_000
    assert fpga.peer == host.address  # learned, so the FPGA can answer
    fpga.send(T.ACTUATOR_CAPTURE, p.ActuatorCapture((1500,)))
    back = drain(host, 2)
    assert back[-1].payload.pwm_us == (1500,)


def test_lost_duplicated_reordered_and_corrupted_datagrams_are_counted(pair):
    host, fpga = pair
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.bind(("127.0.0.1", 0))
    hb = p.encode_datagram(T.HEARTBEAT, p.Heartbeat(77, 0, 0).encode(), seq=0)
    frames = [p.encode_datagram(T.TIME_SYNC, p.TimeSync(0, 1.0).encode(), seq=s, t_ns=s) for s in range(1, 8)]
    bad = bytearray(frames[0])
    bad[30] ^= 0x40
    for d in [hb, frames[0], frames[2], frames[1], frames[1], frames[5], bytes(bad), b"junk", frames[6]]:
        raw.sendto(d, fpga.address)
    got = drain(fpga, 6)
    c = fpga.stats.counters()
    assert [r.frame.seq for r in got] == [0, 1, 3, 2, 6, 7]
    assert [r.verdict for r in got] == ["ok", "ok", "gap", "reordered", "gap", "ok"]
    assert (c["lost"], c["duplicated"], c["reordered"], c["corrupted"], c["malformed"]) == (2, 1, 1, 1, 1)
    assert c["rx_datagrams"] == 9
    raw.close()


class FakeClock:
    """Monotonic time the test moves by hand (the owner timeout without waiting for it)."""

    def __init__(self) -> None:
        self.t_ns = 1_000_000_000

    def __call__(self) -> int:
        return self.t_ns


def test_a_second_sender_is_counted_and_can_neither_reach_the_caller_nor_redirect_replies(pair):
    host, fpga = pair
    host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
    assert len(drain(fpga, 2)) == 2 and fpga.peer == host.address
    intruder = LinkEndpoint(("127.0.0.1", 0), fpga.address)  # valid frames, its own session
    try:
        for i in range(50):
            intruder.send(T.TIME_SYNC, p.TimeSync(0, 1000.0), t_ns=10**12 + i)
        host.send(T.TIME_SYNC, p.TimeSync(0, 1.0), t_ns=5)
        got = receive_until(fpga, 2 + 51 + 1)
        assert [(r.sender, r.frame.t_ns) for r in got] == [(host.address, 5)]
        assert fpga.peer == host.address and fpga.stats.foreign == 51 and fpga.stats.owner_changes == 0
        c = fpga.stats.counters()
        assert (c["malformed"], c["corrupted"], c["lost"], c["foreign"]) == (0, 0, 0, 51)  # link quality untouched
        fpga.send(T.ACTUATOR_CAPTURE, p.ActuatorCapture((1500,)))
        assert drain(host, 1)[-1].payload.pwm_us == (1500,)  # the reply went to the owner
        assert intruder.receive() == [] and intruder.stats.rx_datagrams == 0
    finally:
        intruder.close()


def test_the_owner_restarting_on_the_same_address_opens_a_new_session_at_once(pair):
    host, fpga = pair
    for _ in range(3):
        host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
    assert len(drain(fpga, 4)) == 4
    first = fpga.peer_session
    host.new_session()  # as a restarted host on its fixed port: new session id, sequence from 0
    host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
    got = drain(fpga, 2)
    assert [(r.frame.frame_type, r.frame.seq) for r in got] == [(T.HEARTBEAT, 0), (T.TIME_SYNC, 1)]
    assert fpga.peer_session not in (None, first) and fpga.stats.tracker.restarts == 1
    assert fpga.stats.counters()["lost"] == 0 and fpga.stats.owner_changes == 0


def test_a_silent_owner_is_released_after_the_timeout_and_a_new_port_may_open_a_session():
    clock = FakeClock()
    fpga = LinkEndpoint(("127.0.0.1", 0), role=p.Role.FPGA, clock_ns=clock, owner_timeout_s=3.0)
    host = LinkEndpoint(("127.0.0.1", 0), fpga.address)
    host2 = LinkEndpoint(("127.0.0.1", 0), fpga.address)
    try:
        host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
        assert len(drain(fpga, 2)) == 2
        first_session = fpga.peer_session
        clock.t_ns += 2_900_000_000  # within the timeout: the owner holds the session
        host2.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
        assert receive_until(fpga, 4) == [] and fpga.stats.foreign == 2 and fpga.peer == host.address
        host.close()  # the owner is gone (a restart on another port)
        clock.t_ns += 200_000_000  # 3.1 s since its last datagram
        host2.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
        got = drain(fpga, 1)
        assert [r.frame.seq for r in got] == [2]
        assert fpga.peer == host2.address and fpga.stats.owner_changes == 1
        host2.new_session()
        host2.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
        assert [r.frame.seq for r in drain(fpga, 2)] == [0, 1] and fpga.peer_session != first_session
        fpga.send(T.HEARTBEAT, p.Heartbeat(fpga.session_id, 0, 1))
        assert drain(host2, 1)[0].frame.frame_type == T.HEARTBEAT
    finally:
        host2.close()
        fpga.close()


def test_reset_owner_releases_at_once_and_timeout_zero_keeps_the_first_owner():
    clock = FakeClock()
    fpga = LinkEndpoint(("127.0.0.1", 0), role=p.Role.FPGA, clock_ns=clock, owner_timeout_s=0.0)
    a = LinkEndpoint(("127.0.0.1", 0), fpga.address)
    b = LinkEndpoint(("127.0.0.1", 0), fpga.address)
    try:
        a.send_heartbeat()
        assert len(drain(fpga, 1)) == 1
        clock.t_ns += 10**12  # silent for 1000 s: with timeout 0 the owner is kept
        b.send_heartbeat()
        assert receive_until(fpga, 2) == [] and fpga.peer == a.address
        fpga.reset_owner()
        b.send_heartbeat()
        assert [r.sender for r in drain(fpga, 1)] == [b.address] and fpga.peer == b.address
        a.send_heartbeat()
        assert receive_until(fpga, 4) == [] and fpga.stats.foreign == 2
    finally:
        a.close()
        b.close()
        fpga.close()


def test_a_fixed_peer_is_never_replaced():
    fpga_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fpga_sock.bind(("127.0.0.1", 0))
    clock = FakeClock()
    host = LinkEndpoint(("127.0.0.1", 0), fpga_sock.getsockname(), clock_ns=clock)
    other = LinkEndpoint(("127.0.0.1", 0), host.address, role=p.Role.FPGA)
    try:
        clock.t_ns += 10**12
        other.send(T.ACTUATOR_CAPTURE, p.ActuatorCapture((2000, 2000)))
        assert receive_until(host, 2) == [] and host.stats.foreign == 2
        assert host.peer == fpga_sock.getsockname() and host.owner_released() is False
    finally:
        other.close()
        host.close()
        fpga_sock.close()


def test_an_out_of_range_owner_timeout_is_refused_naming_the_field():
    with pytest.raises(BridgeError, match="owner_timeout_s: -1 not allowed"):
        LinkEndpoint(("127.0.0.1", 0), owner_timeout_s=-1)


def test_a_peer_that_goes_away_costs_send_errors_at_most_and_comes_back():
    fpga = LinkEndpoint(("127.0.0.1", 0), role=p.Role.FPGA)
    port = fpga.address[1]
    host = LinkEndpoint(("127.0.0.1", 0), fpga.address)
    try:
        host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
        assert len(drain(fpga, 2)) == 2
        fpga.close()
        for _ in range(20):
            host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
            host.receive()  # ICMP errors must not raise
        fpga = LinkEndpoint(("127.0.0.1", port), role=p.Role.FPGA)
        host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
        got = drain(fpga, 1)
        assert got and got[0].frame.frame_type == T.TIME_SYNC
        fpga.send_heartbeat()
        assert drain(host, 1)[0].payload.role == p.Role.FPGA
    finally:
        host.close()
        fpga.close()


def test_the_corrupt_hook_acts_on_the_wire_and_the_receiver_counts_it(pair):
    host, fpga = pair
    host.send_heartbeat()

    def flip(d: bytes, chip: int, instance: int, t_ns: int) -> bytes:
        a = np.frombuffer(d, dtype=np.uint8).copy()
        a[-1] ^= 0x80
        return a.tobytes()

    host.corrupt = flip
    host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
    host.corrupt = None
    host.send(T.TIME_SYNC, p.TimeSync(0, 1.0))
    got = drain(fpga, 2)
    assert [r.frame.seq for r in got] == [0, 2]
    assert fpga.stats.corrupted == 1 and fpga.stats.tracker.lost == 1


def test_a_bad_address_is_refused_naming_the_field():
    with pytest.raises(BridgeError, match="peer: host 'localhost-ish'"):
        LinkEndpoint(("127.0.0.1", 0), ("localhost-ish", 1))
    with pytest.raises(BridgeError, match="bind: port 70000"):
        LinkEndpoint(("127.0.0.1", 70000))
