"""PX4's u-blox driver configuration sequence against the emulated M8N: through the soft FPGA + pty, and
directly on the emulator's pty.

The driver stand-in follows PX4's src/drivers/gps/devices/src/ubx.cpp (GPSDriverUBX::configure and
configureDevicePreV27) step by step on a pseudo-terminal it sets with termios, as PX4 sets its
serial port: baud scan 38400, 57600, 9600 (each: flush, CFG-VALSET of the UART1 keys, refused by an
M8 (protocol < 27) -> CFG-PRT at the test baud, ACK required -> CFG-PRT to 38400, no ACK required),
38400, MON-VER (the reply names the board: u-blox 8) -> CFG-PRT to 115200, 115200, CFG-RATE 200 ms,
CFG-NAV5, CFG-MSG for NAV-PVT, NAV-DOP, NAV-SVINFO, MON-HW, then the messages other drivers ask for
(ArduPilot, gpsd): NAV-TIMEGPS, NAV-POSECEF, NAV-VELECEF, NAV-EOE, NAV-TIMELS, and one the emulator does
not produce (RXM-RAWX: must be NAKed). Then it listens: every ACKed message must arrive at its rate,
NAV-PVT at 5 Hz with the fix, all decoded with pyubx2 (an independent UBX parser). Timeouts are
PX4's (250 ms for an ACK; the VALSET wait shortened from 2 s to 0.5 s, the emulator answers at once).
"""

from __future__ import annotations

import os
import struct
import termios
import threading
import time
import tty
from collections.abc import Callable

import pytest
from pyubx2 import UBXReader

from hil_adapter_bridge.buses import GpsPty, UartLink
from hil_adapter_bridge.chips import GnssSolution, UbloxM8n
from hil_adapter_bridge.chips.ubx import UbxParser, ubx_frame
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.link.endpoint import LinkEndpoint
from hil_adapter_bridge.link.feeder import FpgaFeeder
from hil_adapter_bridge.soft_fpga import SoftFpga

LAT, LON, HMSL = 47.3977419, 8.5455938, 488.42
CFG_PRT, CFG_MSG, CFG_RATE, CFG_NAV5, CFG_VALSET, MON_VER = (6, 0), (6, 1), (6, 8), (6, 0x24), (6, 0x8A), (0x0A, 4)
ACKED_EXTRA = {"NAV-TIMEGPS": ((1, 0x20), 1), "NAV-POSECEF": ((1, 1), 1), "NAV-VELECEF": ((1, 0x11), 1),
               "NAV-EOE": ((1, 0x61), 1), "NAV-TIMELS": ((1, 0x26), 5)}
PX4_MSGS = {"NAV-PVT": ((1, 7), 1), "NAV-DOP": ((1, 4), 1), "NAV-SVINFO": ((1, 0x30), 5), "MON-HW": ((0x0A, 9), 1)}


class Px4UbxDriver:
    """PX4's GPSDriverUBX::configure on a serial port (a pty), with PX4's messages and timeouts."""

    def __init__(self, path: str) -> None:
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self.parser = UbxParser()
        self.log: list[tuple[float, str]] = []
        self.frames: list[tuple[float, bytes]] = []  # (monotonic, raw UBX frame) of everything decoded
        self.board = ""

    def close(self) -> None:
        os.close(self.fd)

    def set_baud(self, baud: int) -> None:
        a = termios.tcgetattr(self.fd)
        a[4] = a[5] = getattr(termios, f"B{baud}")
        termios.tcsetattr(self.fd, termios.TCSANOW, a)
        self.log.append((time.monotonic(), f"baud {baud}"))

    def send(self, key: tuple[int, int], payload: bytes = b"") -> None:
        os.write(self.fd, ubx_frame(key[0], key[1], payload))

    def receive(self, timeout_s: float, until: Callable[[int, int, bytes], bool] | None = None) -> bool:
        """Read for ``timeout_s`` (or until ``until`` matches a decoded message)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                data = os.read(self.fd, 4096)
            except BlockingIOError:
                time.sleep(0.002)
                continue
            for cls, mid, payload in self.parser.feed(data):
                self.frames.append((time.monotonic(), ubx_frame(cls, mid, payload)))
                if until is not None and until(cls, mid, payload):
                    return True
            self.parser.take_other()
        return False

    def flush(self) -> None:  # PX4: decodeInit(); receive(20); decodeInit()
        self.receive(0.02)
        self.parser = UbxParser()

    def wait_for_ack(self, key: tuple[int, int], timeout_s: float = 0.25) -> bool:
        got: list[bool] = []

        def match(cls: int, mid: int, p: bytes) -> bool:
            if cls == 5 and p[:2] == bytes(key):
                got.append(mid == 1)
                return True
            if key == MON_VER and (cls, mid) == MON_VER:
                self.board = p[30:40].rstrip(b"\0").decode()
                got.append(True)
                return True
            return False

        self.receive(timeout_s, match)
        self.log.append((time.monotonic(), f"{key} -> {got}"))
        return bool(got and got[0])

    @staticmethod
    def cfg_prt(baud: int) -> bytes:
        """Two CFG-PRT blocks as PX4 sends them: UART1 8N1 (mode 0x08D0) and USB (port 3)."""
        uart = struct.pack("<BBHIIHHH2s", 1, 0, 0, 0x08D0, baud, 0x01 | 0x20, 0x01, 0, b"\0\0")
        usb = struct.pack("<BBHIIHHH2s", 3, 0, 0, 0x08D0, baud, 0x01 | 0x20, 0x01, 0, b"\0\0")
        return uart + usb

    def configure(self) -> int:
        """PX4's sequence; returns the final baud (0 when configuration failed)."""
        valset = struct.pack("<BBBB", 0, 1, 0, 0) + b"".join(  # version 0, layer RAM, UART1 keys
            struct.pack("<IB", key, val) for key, val in ((0x20520002, 1), (0x20520003, 0), (0x20520004, 0),
                                                          (0x10730001, 1), (0x10730002, 0), (0x10740001, 1),
                                                          (0x10740002, 0)))
        for test_baud in (38400, 57600, 9600, 115200):
            self.set_baud(test_baud)
            self.flush()
            self.send(CFG_VALSET, valset)
            if self.wait_for_ack(CFG_VALSET, 0.5):
                return 0  # a protocol 27+ receiver: not an M8
            self.send(CFG_PRT, self.cfg_prt(test_baud))
            if not self.wait_for_ack(CFG_PRT):
                continue
            self.send(CFG_PRT, self.cfg_prt(38400))
            self.wait_for_ack(CFG_PRT)  # no ACK expected, the buffer is read anyway
            if test_baud != 38400:
                self.set_baud(38400)
                self.flush()
            break
        else:
            return 0
        self.send(MON_VER)
        if not self.wait_for_ack(MON_VER):
            return 0
        baud = 38400
        if self.board.startswith("0008"):  # u-blox 8: move to UBX_BAUDRATE_M8_AND_NEWER
            self.send(CFG_PRT, self.cfg_prt(115200))
            self.wait_for_ack(CFG_PRT)
            self.set_baud(115200)
            baud = 115200
        self.send(CFG_RATE, struct.pack("<HHH", 200, 1, 0))
        if not self.wait_for_ack(CFG_RATE):
            return 0
        nav5 = struct.pack("<HBBiIbBHHHHBBBB2sHB5s", 0x0005, 7, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, b"\0\0",
                           0, 0, b"\0" * 5)
        self.send(CFG_NAV5, nav5)
        if not self.wait_for_ack(CFG_NAV5):
            return 0
        for (cls, mid), rate in list(PX4_MSGS.values()) + list(ACKED_EXTRA.values()):
            self.send(CFG_MSG, bytes((cls, mid, rate)))
            if not self.wait_for_ack(CFG_MSG):
                return 0
        return baud


def solution(t_ns: int) -> GnssSolution:
    return GnssSolution(t_ns=t_ns, lat_deg=LAT, lon_deg=LON, height_m=HMSL + 47.0, hmsl_m=HMSL,
                        vel_ned_mps=(1.0, -0.5, 0.1), num_sv=14)


def run_driver(path: str, pump: Callable[[], None], stop: threading.Event) -> tuple[Px4UbxDriver, int, bool]:
    """Configure (in a thread, as PX4's gps task), listen 1.5 s, try one unimplemented CFG-MSG."""
    drv = Px4UbxDriver(path)
    out: dict[str, object] = {}

    def task() -> None:
        try:
            out["baud"] = drv.configure()
            t_cfg = time.monotonic()
            drv.receive(1.5)
            out["t_cfg"] = t_cfg
            drv.send(CFG_MSG, bytes((0x02, 0x15, 1)))  # RXM-RAWX: not produced by the emulator
            out["rawx"] = drv.wait_for_ack(CFG_MSG, 0.5)
        finally:
            stop.set()

    th = threading.Thread(target=task, daemon=True)
    th.start()
    deadline = time.monotonic() + 30.0
    while not stop.is_set() and time.monotonic() < deadline:
        pump()
    th.join(timeout=2.0)
    drv.t_cfg = out.get("t_cfg", 0.0)  # type: ignore[attr-defined]
    return drv, int(out.get("baud", 0)), bool(out.get("rawx", True))


def check_stream(drv: Px4UbxDriver, baud: int, rawx_acked: bool) -> None:
    assert baud == 115200, "; ".join(e for _, e in drv.log)
    assert not rawx_acked  # what it does not send, it NAKs
    after = [(t, UBXReader.parse(f)) for t, f in drv.frames if t > drv.t_cfg]  # type: ignore[attr-defined]
    names = [m.identity for _, m in after]
    pvt = [m for _, m in after if m.identity == "NAV-PVT"]
    assert 6 <= len(pvt) <= 9, names  # 5 Hz over 1.5 s
    itows = [m.iTOW for m in pvt]
    assert all(b - a == 200 for a, b in zip(itows, itows[1:], strict=False))
    last = pvt[-1]
    assert last.fixType == 3 and last.gnssFixOk == 1 and last.numSV == 14
    assert abs(last.lat - LAT) < 1e-6 and abs(last.lon - LON) < 1e-6 and abs(last.hMSL - HMSL * 1e3) <= 1
    for name, (_, rate) in list(PX4_MSGS.items()) + list(ACKED_EXTRA.items()):
        n = names.count(name)
        assert len(pvt) // rate - 1 <= n <= len(pvt) // rate + 1, (name, n, len(pvt))
    # the emulator's ECEF agrees with its LLH (pyubx2's own field scaling)
    ecef = next(m for _, m in after if m.identity == "NAV-POSECEF")
    r = (ecef.ecefX ** 2 + ecef.ecefY ** 2 + ecef.ecefZ ** 2) ** 0.5 / 100.0
    assert 6_366_000 < r < 6_368_000
    ls = next(m for _, m in after if m.identity == "NAV-TIMELS")
    assert ls.currLs == 18 and ls.validCurrLs == 1
    # each epoch: its NAV-PVT before its NAV-EOE, and no NAV-* of that epoch after the EOE
    nav = [m for m in (UBXReader.parse(f) for _, f in drv.frames) if m.identity.startswith("NAV-")]
    eoe = [i for i, m in enumerate(nav) if m.identity == "NAV-EOE"]
    assert len(eoe) >= len(pvt), names
    for i in eoe:
        same = [j for j, m in enumerate(nav) if m.iTOW == nav[i].iTOW]
        assert any(nav[j].identity == "NAV-PVT" for j in same if j < i), (nav[i].iTOW, names)
        assert max(same) == i, (nav[i].iTOW, names)


def test_px4_configures_the_m8n_directly_on_its_pty():
    chip = UbloxM8n()
    link = UartLink(chip, 9600)
    pty = GpsPty(link)
    stop = threading.Event()
    t0 = time.monotonic_ns()
    next_fix = [0]

    def pump() -> None:
        t = time.monotonic_ns() - t0
        while next_fix[0] <= t:
            chip.set_solution(solution(next_fix[0]))
            next_fix[0] += 100_000_000
        pty.service(t)
        time.sleep(0.002)

    try:
        drv, baud, rawx = run_driver(pty.path, pump, stop)
        try:
            check_stream(drv, baud, rawx)
            assert chip.baud == 115200
        finally:
            drv.close()
    finally:
        pty.close()


def test_px4_configures_the_m8n_through_the_soft_fpga_and_its_pty():
    fpga = SoftFpga(link=("127.0.0.1", 0), bus_address=("127.0.0.1", 0), pwm_address=None, gps_pty=True)
    host = LinkEndpoint(("127.0.0.1", 0), fpga.endpoint.address)
    feeder = FpgaFeeder(host, CommFaults(), imus=(), mags=(), baros=(), gnss=("gnss0",), time_rate=1.0)
    stop = threading.Event()
    t0 = time.monotonic_ns()
    next_fix = [0]

    def pump() -> None:
        mono = time.monotonic_ns()
        t = mono - t0
        while next_fix[0] <= t:
            feeder.on_gnss("gnss0", solution(next_fix[0]))
            next_fix[0] += 100_000_000
        feeder.tick(t, mono)
        feeder.poll()
        fpga.step(0.002)

    try:
        drv, baud, rawx = run_driver(fpga.ptys[0].path, pump, stop)
        try:
            check_stream(drv, baud, rawx)
            # the FPGA's UART followed the driver's two port changes, in both directions
            assert fpga.uarts[0].baud == 115200 and feeder.stats.uart_baud_changes == 2
            assert feeder._m8n["gnss0"].baud == 115200
        finally:
            drv.close()
    finally:
        host.close()
        fpga.close()


@pytest.mark.parametrize("rx_baud", [9600, 38400])
def test_the_feeder_gives_the_chip_what_its_port_decodes_of_the_fpgas_uart_rx(rx_baud):
    host = LinkEndpoint(("127.0.0.1", 0), ("127.0.0.1", 9))
    try:
        feeder = FpgaFeeder(host, CommFaults(), imus=(), mags=(), baros=(), gnss=("gnss0",))
        m = feeder._m8n["gnss0"]
        from hil_adapter_bridge.link import protocol as p

        class R:  # a received UART_RX frame, as the endpoint hands it over
            frame = p.Frame(p.FrameType.UART_RX, p.Chip.UBX_M8N, 0, 1, 1_000_000, b"")
            payload = p.UartBytes(rx_baud, ubx_frame(0x0A, 0x04))

        feeder._handle(R(), [])
        out = m.transmit(2_000_000_000)
        got = b"".join(c.data for c in out)
        # at the chip's 9600 the MON-VER poll is answered; sampled at 38400 it is garbage to the chip
        assert (b"\xb5\x62\x0a\x04" in got) == (rx_baud == 9600)
        assert feeder.stats.uart_rx_baud_mismatch == (0 if rx_baud == 9600 else 1)
    finally:
        host.close()
