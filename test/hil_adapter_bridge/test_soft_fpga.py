"""The software FPGA on its own: frames in, chips and pty out; refusals; the console script."""

from __future__ import annotations

import json
import os
import select
import time

import numpy as np
import pytest

from hil_adapter_bridge.buses.socket_server import STATUS, VirtualBusClient
from hil_adapter_bridge.link import protocol as p
from hil_adapter_bridge.link.commfaults import link_fault_from_case
from hil_adapter_bridge.link.endpoint import LinkEndpoint
from hil_adapter_bridge.mavlink.px4_drivers import Px4Ms5611Driver
from hil_adapter_bridge.soft_fpga import RemoteSpiBus, SimClock, SoftFpga, main
from hil_faults.models.catalog import LINES
from hil_faults.models.fault import FaultCase

T, C = p.FrameType, p.Chip


@pytest.fixture
def fpga():
    f = SoftFpga(link=("127.0.0.1", 0), bus_address=("127.0.0.1", 0), pwm_address=None, gps_pty=True)
    f.bus_server.start()
    host = LinkEndpoint(("127.0.0.1", 0), f.endpoint.address)
    yield f, host
    host.close()
    f.close()


def deliver(f: SoftFpga, host: LinkEndpoint, *frames: tuple) -> None:
    """Send frames from the host and let the FPGA handle all of them (the session heartbeat too)."""
    target = f.endpoint.stats.rx_datagrams
    n0 = host.stats.tx_datagrams
    for ftype, chip, payload, t_ns in frames:
        host.send(ftype, payload, chip=chip, t_ns=t_ns)
    target += host.stats.tx_datagrams - n0
    deadline = time.monotonic() + 3.0
    while f.endpoint.stats.rx_datagrams < target and time.monotonic() < deadline:
        f.step(0.01)
    assert f.endpoint.stats.rx_datagrams == target


def test_the_clock_follows_sync_and_frames_and_never_goes_back():
    now = [0]
    c = SimClock(lambda: now[0])
    c.see(5_000)
    assert c.now() == 5_000
    c.sync(1_000_000, 2.0)
    now[0] = 1_000
    assert c.now() == 1_002_000
    c.sync(10, 0.0)  # an older sync cannot move it back
    assert c.now() == 1_002_000


def test_a_fifo_block_without_accel_samples_is_taken(fpga):
    f, host = fpga
    deliver(f, host, (T.FIFO_APPEND, C.ICM20689, p.FifoAppend(125000, 250000, 30.0, np.ones((4, 3)), np.zeros((0, 3))),
                      1_000_000))
    assert f.stats.frames >= 2 and f.stats.bad_frames == 0 and f.stats.internal_errors == 0


def test_out_of_range_analog_inputs_and_time_rates_are_refused(fpga):
    f, host = fpga
    deliver(f, host, (T.REGISTER_IMAGE, C.MS5611, p.afe_baro(5.0, 20.0), 1_000_000),
            (T.REGISTER_IMAGE, C.IST8310, p.afe_mag([1.0, 0.0, 0.0], 20.0), 1_000_000),
            (T.TIME_SYNC, C.LINK, p.TimeSync(0, 5000.0), 1_000_000),
            (T.REGISTER_IMAGE, C.MS5611, p.afe_baro(100_000.0, 20.0), 1_000_000))
    assert f.stats.bad_frames == 3 and f.stats.internal_errors == 0


def test_a_prom_word_written_by_the_host_breaks_the_crc_px4_checks(fpga):
    f, host = fpga
    img = p.RegisterImage(((0x00A2, (12345).to_bytes(2, "big")),))
    deliver(f, host, (T.REGISTER_IMAGE, C.MS5611, img, 1_000_000))
    with VirtualBusClient(f.bus_server.address) as c:
        assert c.spi_transfer(1, 0, b"\xa2\x00\x00", 1_000_000)[1:] == (12345).to_bytes(2, "big")
        drv = Px4Ms5611Driver(RemoteSpiBus(c, 1), 0, 1_000_000)
        assert drv.run_until(40_000_000) == [] and drv.counters.crc_errors >= 3


def comm(fid: str, mode: str = "open") -> FaultCase:
    return FaultCase(fault_id=fid, target="imu0", layer="communication", mode=mode,
                     params={"line": LINES.index("miso") + 1})


def test_fault_lists_apply_when_all_parts_arrived_and_invalid_ones_are_refused(fpga):
    f, host = fpga
    faults = [link_fault_from_case(comm(f"fault-{i:02d}-" + "x" * 100)) for i in range(12)]
    parts = p.split_fault_masks(5, faults)
    assert len(parts) >= 2
    deliver(f, host, *[(T.FAULT_MASKS, C.ICM20689, m, 0) for m in parts[:-1]])
    assert f.faults == ()
    deliver(f, host, (T.FAULT_MASKS, C.ICM20689, parts[-1], 0))
    assert len(f.faults) == 12 and f.stats.fault_lists == 1
    with VirtualBusClient(f.bus_server.address) as c:
        assert c.spi_transfer(0, 0, b"\xf5\x00", 0) == b"\x00\x00"  # open MISO
    bad = p.LinkFault("bad", "imu0", "melt", params={"line": 1.0})
    deliver(f, host, (T.FAULT_MASKS, C.ICM20689, p.split_fault_masks(6, [bad])[0], 0))
    assert f.stats.bad_faults == 1 and len(f.faults) == 12  # the refused list changes nothing
    deliver(f, host, (T.FAULT_MASKS, C.ICM20689, p.split_fault_masks(7, [])[0], 0))
    assert f.faults == ()
    with VirtualBusClient(f.bus_server.address) as c:
        assert c.spi_transfer(0, 0, b"\xf5\x00", 0) == b"\x00\x98"


def test_driver_requests_far_ahead_of_the_fpga_clock_are_refused(fpga):
    f, _ = fpga
    with VirtualBusClient(f.bus_server.address) as c:
        r = c.request(1, 0, 0, 60 * 10**9, 0, b"\xf5\x00")
        assert r.status == STATUS["ERROR"] and b"ahead of the FPGA clock" in r.payload
        assert c.spi_transfer(0, 0, b"\xf5\x00", 0) == b"\x00\x98"  # and the bus time did not move


def test_uart_tx_bytes_reach_the_pty_and_what_the_driver_writes_comes_back_as_uart_rx(fpga):
    f, host = fpga
    fd = os.open(f.ptys[0].path, os.O_RDWR | os.O_NOCTTY)
    try:
        deliver(f, host, (T.UART_TX, C.UBX_M8N, p.UartBytes(9600, b"$GPTXT,hello*00\r\n"), 1_000_000),
                (T.TIME_SYNC, C.LINK, p.TimeSync(0, 0.0), 2_000_000))
        got = b""
        deadline = time.monotonic() + 3.0
        while b"hello" not in got and time.monotonic() < deadline:
            f.step(0.01)
            if select.select([fd], [], [], 0.0)[0]:
                got += os.read(fd, 1024)
        assert b"$GPTXT,hello*00" in got
        os.write(fd, b"\xb5\x62\x0a\x04\x00\x00\x0e\x34")  # MON-VER poll from the driver
        rx = []
        deadline = time.monotonic() + 3.0
        while not rx and time.monotonic() < deadline:
            f.step(0.01)
            rx = [r for r in host.receive() if r.frame.frame_type == T.UART_RX]
        assert rx and rx[0].payload.data == b"\xb5\x62\x0a\x04\x00\x00\x0e\x34" and rx[0].payload.baud == 9600
    finally:
        os.close(fd)


def test_the_console_script_prints_its_endpoints_and_stops_after_its_duration(capsys):
    rc = main(["--link-port", "0", "--bus-port", "0", "--pwm-port", "0", "--no-gps-pty", "--duration", "0.2"])
    assert rc == 0
    eps = json.loads(capsys.readouterr().out.splitlines()[0])
    assert eps["link"][0] == "127.0.0.1" and eps["bus"][0] == "127.0.0.1" and eps["pwm"][0] == "127.0.0.1"


def test_the_console_script_refuses_a_bad_instance_list():
    with pytest.raises(SystemExit):
        main(["--imus", "0,x"])


def test_an_empty_uart_tx_moves_the_fpgas_uart_to_the_new_baud_in_both_directions(fpga):
    """The host's port change (the driver's CFG-PRT): after an empty UART_TX at 38400 the FPGA decodes
    the driver's 38400-baud bytes and stamps UART_RX with 38400; before it, the same bytes are garbage."""
    import termios
    import tty

    f, host = fpga
    fd = os.open(f.ptys[0].path, os.O_RDWR | os.O_NOCTTY)
    poll = b"\xb5\x62\x0a\x04\x00\x00\x0e\x34"
    try:
        tty.setraw(fd)
        a = termios.tcgetattr(fd)
        a[4] = a[5] = termios.B38400
        termios.tcsetattr(fd, termios.TCSANOW, a)

        def rx_after_write() -> list:
            os.write(fd, poll)
            got: list = []
            deadline = time.monotonic() + 3.0
            while not got and time.monotonic() < deadline:
                f.step(0.01)
                got = [r.payload for r in host.receive() if r.frame.frame_type == T.UART_RX]
            return got

        deliver(f, host, (T.TIME_SYNC, C.LINK, p.TimeSync(0, 0.0), 1_000_000))
        before = rx_after_write()  # the FPGA's UART still at 9600: a 38400 line is garbage to it
        assert before and before[0].baud == 9600 and before[0].data != poll
        deliver(f, host, (T.UART_TX, C.UBX_M8N, p.UartBytes(38400, b""), 2_000_000))
        assert f.uarts[0].baud == 38400 and not f.uarts[0].transmit(10**12)  # nothing queued to send
        after = rx_after_write()
        assert after and after[0].baud == 38400 and after[0].data == poll
    finally:
        os.close(fd)
