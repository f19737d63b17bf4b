"""The software FPGA's sessions (issue 18 item 8): the link and the PWM input each have one owner;
a second sender is counted and ignored (it cannot move the FPGA clock, load the chips, take the
replies or inject captures); a silent owner is released after the timeout, SIGHUP releases it at
once; configured owners are never replaced. Loopback only, bounded waits on conditions.
"""

from __future__ import annotations

import json
import signal
import socket
import struct
import time

import numpy as np
import pytest
from soft_fpga_helpers import start_soft_fpga, stop_soft_fpga

from hil_adapter_bridge.buses.socket_server import VirtualBusClient
from hil_adapter_bridge.link import protocol as p
from hil_adapter_bridge.link.endpoint import LinkEndpoint
from hil_adapter_bridge.soft_fpga import PWM_MAX_US, SoftFpga, main

T, C = p.FrameType, p.Chip
S = 1_000_000_000


class FakeMono:
    def __init__(self) -> None:
        self.t_ns = 10 * S

    def __call__(self) -> int:
        return self.t_ns


@pytest.fixture
def fpga():
    f = SoftFpga(link=("127.0.0.1", 0), bus_address=("127.0.0.1", 0), pwm_address=("127.0.0.1", 0), gps_pty=False)
    f.bus_server.start()
    host = LinkEndpoint(("127.0.0.1", 0), f.endpoint.address)
    yield f, host
    host.close()
    f.close()


def step_until(f: SoftFpga, cond, timeout_s: float = 3.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not (ok := cond()) and time.monotonic() < deadline:
        f.step(0.01)
    assert ok


def frames_of(ep: LinkEndpoint, ftype: int) -> list:
    return [r for r in ep.receive() if r.frame.frame_type == ftype]


def test_a_second_host_cannot_move_the_clock_load_the_chips_or_take_the_replies(fpga):
    f, host = fpga
    host.send(T.TIME_SYNC, p.TimeSync(0, 0.0), t_ns=S)
    step_until(f, lambda: f.endpoint.stats.rx_ok == 2)  # the session heartbeat and the sync
    intruder = LinkEndpoint(("127.0.0.1", 0), f.endpoint.address)
    try:
        masks = p.split_fault_masks(9, [p.LinkFault("evil", "imu0", "open", 0.0, {"line": 1.0, "bit_mask": 255.0})])
        intruder.send(T.TIME_SYNC, p.TimeSync(0, 1000.0), t_ns=100 * S)   # a clock far ahead
        intruder.send(T.FAULT_MASKS, masks[0], chip=C.ICM20689)
        intruder.send(T.REGISTER_IMAGE, p.afe_baro(150000.0, 20.0), chip=C.MS5611, t_ns=200 * S)
        step_until(f, lambda: f.endpoint.stats.rx_datagrams == 2 + 4)
        assert f.endpoint.stats.foreign == 4 and f.endpoint.peer == host.address
        assert f.clock.now() == S and f.faults == () and f.stats.frames == 2
        with VirtualBusClient(f.bus_server.address) as c:                 # the chips answer as before
            assert c.spi_transfer(0, 0, b"\xf5\x00") == b"\x00\x98"
        step_until(f, lambda: host.wait(0) and bool(frames_of(host, T.LINK_STATUS)))   # 1 Hz, to the owner
        assert intruder.receive() == [] and intruder.stats.rx_datagrams == 0
    finally:
        intruder.close()


def test_pwm_captures_come_only_from_the_pwm_owner_and_at_its_rate(fpga):
    f, host = fpga
    host.send_heartbeat()
    step_until(f, lambda: f.endpoint.peer == host.address)
    pwm = tuple(f.endpoints()["pwm"])
    owner = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    owner.bind(("127.0.0.1", 0))
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = np.random.default_rng(8)
    try:
        sent, got, foreign = [], [], 0
        for k in range(50):
            widths = (1000 + 10 * k, 1500, 1500, 2000 - 10 * k)
            owner.sendto(struct.pack("<4H", *widths), pwm)
            sent.append(widths)
            for _ in range(20):  # random datagrams and plausible-looking widths from another process
                junk = (rng.integers(0, 256, int(rng.integers(1, 40)), dtype=np.uint8).tobytes() if k % 2
                        else struct.pack("<4H", *rng.integers(900, 2100, 4).tolist()))
                other.sendto(junk, pwm)
                foreign += 1
            step_until(f, lambda n=foreign, k=k: f.stats.pwm_foreign == n and f.stats.captures_sent == k + 1)
            while len(got) < k + 1 and host.wait(1.0):
                got += [r.payload.pwm_us for r in frames_of(host, T.ACTUATOR_CAPTURE)]
        assert got == sent                                    # every one of the owner's, in order, nothing else
        assert f.stats.bad_pwm == 0
        owner.sendto(struct.pack("<2H", 1500, PWM_MAX_US + 1), pwm)   # not a servo pulse: refused
        step_until(f, lambda: f.stats.bad_pwm == 1)
        assert f.stats.captures_sent == 50
    finally:
        owner.close()
        other.close()


def test_silent_owners_are_released_after_the_timeout_and_reset_owners_releases_both():
    mono = FakeMono()
    f = SoftFpga(link=("127.0.0.1", 0), bus_address=("127.0.0.1", 0), pwm_address=("127.0.0.1", 0),
                 gps_pty=False, mono_ns=mono, owner_timeout_s=3.0)
    pwm = tuple(f.endpoints()["pwm"])
    a, b, c = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(3))
    for s in (a, b, c):
        s.bind(("127.0.0.1", 0))
    try:
        a.sendto(struct.pack("<H", 1500), pwm)
        step_until(f, lambda: f.pwm_session.owner == a.getsockname())
        mono.t_ns += 2 * S
        b.sendto(struct.pack("<H", 1600), pwm)
        step_until(f, lambda: f.stats.pwm_foreign == 1)
        mono.t_ns += 1_100_000_000                    # 3.1 s since a's last datagram
        b.sendto(struct.pack("<H", 1600), pwm)
        step_until(f, lambda: f.pwm_session.owner == b.getsockname())
        assert f.stats.pwm_owner_changes == 1
        f.reset_owners()                              # (SIGHUP in the console script)
        c.sendto(struct.pack("<H", 1700), pwm)
        step_until(f, lambda: f.pwm_session.owner == c.getsockname())
        b.sendto(struct.pack("<H", 1600), pwm)
        step_until(f, lambda: f.stats.pwm_foreign == 2)
    finally:
        for s in (a, b, c):
            s.close()
        f.close()


def test_configured_owners_are_never_replaced():
    mono = FakeMono()
    host = LinkEndpoint(("127.0.0.1", 0), ("127.0.0.1", 9))   # its address is what the FPGA is told
    src = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    src.bind(("127.0.0.1", 0))
    f = SoftFpga(link=("127.0.0.1", 0), bus_address=("127.0.0.1", 0), pwm_address=("127.0.0.1", 0), gps_pty=False,
                 mono_ns=mono, host=host.address, pwm_source=src.getsockname())
    other = LinkEndpoint(("127.0.0.1", 0), f.endpoint.address)
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        mono.t_ns += 1000 * S
        f.reset_owners()
        other.send_heartbeat()
        junk.sendto(struct.pack("<H", 1500), tuple(f.endpoints()["pwm"]))
        step_until(f, lambda: f.endpoint.stats.foreign == 1 and f.stats.pwm_foreign == 1)
        assert f.endpoint.peer == host.address and f.pwm_session.owner == src.getsockname()
    finally:
        for s in (junk, src):
            s.close()
        other.close()
        host.close()
        f.close()


def test_the_console_script_releases_its_owners_on_sighup():
    proc, eps = start_soft_fpga("--no-pwm", "--no-gps-pty", "--owner-timeout", "0")
    a = b = None
    try:
        link = tuple(eps["link"])
        a, b = LinkEndpoint(("127.0.0.1", 0), link), LinkEndpoint(("127.0.0.1", 0), link)

        def heard(ep: LinkEndpoint, other: LinkEndpoint, timeout_s: float = 5.0) -> bool:
            """ep keeps its session alive until the FPGA answers it (its status comes at 1 Hz)."""
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                ep.send_heartbeat()
                other.send_heartbeat()
                if ep.wait(0.1) and ep.receive():
                    return True
            return False

        assert heard(a, b)                               # a opened the session; b is ignored
        assert b.receive() == [] and b.stats.rx_datagrams == 0
        proc.send_signal(signal.SIGHUP)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:               # after the release, b's next heartbeat wins
            b.send_heartbeat()
            if b.wait(0.1) and b.receive():
                break
        else:
            raise AssertionError("no reply to b after SIGHUP")
        a.receive()
        assert not heard(a, b, timeout_s=1.5)            # and a is the foreign one now
        assert proc.poll() is None
    finally:
        for ep in (a, b):
            if ep is not None:
                ep.close()
        stop_soft_fpga(proc)


def test_the_console_script_refuses_a_bad_owner_address(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--owner", "localhost", "--no-gps-pty"])
    assert exc.value.code == 2 and "expected IPv4:PORT" in capsys.readouterr().err


def test_an_owner_that_vanishes_costs_nothing_and_its_restart_on_the_same_port_is_served(fpga):
    f, host = fpga
    port = host.address[1]
    host.send_heartbeat()
    step_until(f, lambda: f.endpoint.peer == host.address)
    host.close()                                   # gone without a word (ICMP port unreachable, if anything)
    tx = f.endpoint.stats.tx_datagrams
    for _ in range(3):
        f._next_status_ns = 0                      # status reports now instead of at 1 Hz
        f.step(0.0)
    assert f.endpoint.stats.tx_datagrams + f.endpoint.stats.tx_errors >= tx + 6 and f.stats.internal_errors == 0
    again = LinkEndpoint(("127.0.0.1", port), f.endpoint.address)   # restarted on its fixed port
    try:
        again.send(T.TIME_SYNC, p.TimeSync(0, 0.0), t_ns=3 * S)
        step_until(f, lambda: f.clock.now() == 3 * S)
        assert f.endpoint.stats.tracker.restarts == 1 and f.endpoint.stats.owner_changes == 0
        step_until(f, lambda: again.wait(0) and bool(frames_of(again, T.LINK_STATUS)))
    finally:
        again.close()


def test_the_console_script_reports_what_it_counted_when_it_stops(capsys):
    assert main(["--link-port", "0", "--bus-port", "0", "--no-pwm", "--no-gps-pty", "--duration", "0.1"]) == 0
    err = capsys.readouterr().err
    counters = json.loads(err.split("soft_fpga: counters ", 1)[1])
    assert counters["link"]["foreign"] == 0 and counters["bus"]["resets"] == 0 and counters["fpga"]["pwm_foreign"] == 0


@pytest.mark.parametrize("flag", ["--owner-timeout", "--max-ahead-s", "--bus-idle-timeout"])
def test_the_console_script_refuses_a_negative_time_naming_the_flag(flag, capsys):
    with pytest.raises(SystemExit) as exc:
        main([flag, "-1", "--no-gps-pty"])
    assert exc.value.code == 2 and flag in capsys.readouterr().err
