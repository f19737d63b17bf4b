"""The software FPGA: a separate process that speaks the FPGA link protocol and holds the chips.

It stands in for the FPGA of the paper's platform (section 2.1, 4.3) on one machine: it receives the
host's frames (docs/fpga_link.md) on UDP, loads the values into the chip emulators (ICM-20689,
IST8310, MS5611), applies the communication faults of FAULT_MASKS on the chips' lines through the
bus fault injector, and serves the buses to a driver in another process over the virtual-bus socket
(docs/bus_socket.md) and the u-blox UART over a pty (the M8N protocol engine runs on the host; the
FPGA is its UART: UART_TX bytes go to the pty, what the driver writes goes back as UART_RX).
It reports HEARTBEAT and LINK_STATUS every second, every faulted transfer as RAW_TRANSFER, and the
PWM widths a driver reports on the PWM-capture socket as ACTUATOR_CAPTURE.

Bus layout seen by a driver: SPI bus 0 = ICM-20689 instance i on chip select i, SPI bus 1 = MS5611
instance i on chip select i, I2C bus i = IST8310 instance i at 0x0E. PWM capture input: UDP datagrams
of n little-endian u16 pulse widths [us] (channel 0 first) to the PWM address.

Time: the FPGA keeps a sim clock from TIME_SYNC (``t + rate (local - local_rx)``) and the stamps of
arriving frames, never going backwards; driver requests with ``t_ns = CLOCK_NOW`` use it, and a
driver request stamped more than ``max_ahead_s`` beyond it is refused for that driver alone.

Sessions: the link and the PWM input each have one owner, the configured address (``host``,
``pwm_source``) or else the first sender of a valid datagram; datagrams of anyone else are counted
and dropped, so no local process can redirect the replies or inject captures. A learned owner
silent for ``owner_timeout_s`` is released (the next valid sender owns the session);
:meth:`SoftFpga.reset_owners` (SIGHUP to the console script) releases both at once.

Console script ``soft_fpga`` (``main(argv)``); everything binds to 127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import argparse
import json
import select
import signal
import socket
import struct
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hil_adapter_bridge.buses import BusFaultInjector, GpsPty, I2cBus, SpiBus, UartLink, VirtualBusServer
from hil_adapter_bridge.buses.faults import RawFrameRecord
from hil_adapter_bridge.buses.i2c import I2cResult
from hil_adapter_bridge.buses.socket_server import CLOCK_NOW, STATUS, VirtualBusClient
from hil_adapter_bridge.chips import Icm20689, Ist8310, Ms5611, TxChunk
from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.commfaults import case_from_link_fault
from hil_adapter_bridge.link.endpoint import LinkEndpoint, Received, check_address
from hil_adapter_bridge.link.protocol import (
    AFE_BARO_PRESSURE_MPA,
    AFE_BARO_TEMP_MDEGC,
    AFE_BASE,
    AFE_MAG_TEMP_MDEGC,
    AFE_MAG_X_NT,
    AFE_MAG_Y_NT,
    AFE_MAG_Z_NT,
    MAG_LSB_T,
    PRESSURE_LSB_PA,
    TEMP_LSB_DEGC,
    ActuatorCapture,
    Bus,
    Chip,
    FaultMasks,
    FifoAppend,
    FrameType,
    LinkStatus,
    RawTransfer,
    RegisterImage,
    Role,
    TimeSync,
    UartBytes,
)
from hil_adapter_bridge.link.session import SessionOwner
from hil_faults.models.fault import FaultCase

__all__ = ["DEFAULT_BUS_PORT", "DEFAULT_FPGA_PORT", "DEFAULT_PWM_PORT", "RemoteI2cBus", "RemoteSpiBus",
           "RemoteUart", "SimClock", "SoftFpga", "main"]

DEFAULT_FPGA_PORT = 15400
DEFAULT_BUS_PORT = 15410
DEFAULT_PWM_PORT = 15420
DEFAULT_MAX_AHEAD_S = 1.0  # driver requests may be stamped this far beyond the FPGA clock
PWM_MAX_US = 2500          # a captured width above this is not a servo/ESC pulse: the datagram is refused
SPI_BUS_IMU, SPI_BUS_BARO = 0, 1
IST8310_ADDRESS = 0x0E
MAX_TIME_RATE = 1000.0
AFE_MAX_FIELD_T = 0.01  # 100 gauss: far beyond either chip's range, which saturates at its own limit
AFE_PRESSURE_RANGE_PA = (100.0, 200_000.0)
AFE_TEMP_RANGE_DEGC = (-100.0, 200.0)
_BUS_CODE = {"spi": Bus.SPI, "i2c": Bus.I2C, "uart": Bus.UART, "udp": Bus.UDP}
_CHIP_CODE = {"icm20689": Chip.ICM20689, "ist8310": Chip.IST8310, "ms5611": Chip.MS5611, "ubx_m8n": Chip.UBX_M8N}


def _check_range(name: str, value: float, lo: float, hi: float, unit: str) -> None:
    if not lo <= value <= hi:
        raise BridgeError(f"{name} {value:g} {unit} not allowed (allowed: {lo:g}..{hi:g} {unit})")


class SimClock:
    """The FPGA's estimate of sim time, never decreasing (see module docstring)."""

    def __init__(self, mono_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self._mono = mono_ns
        self._sync: tuple[int, int, float] | None = None  # (t_sim, local mono at rx, rate)
        self._floor = 0
        self._last = 0
        self._lock = threading.Lock()

    def sync(self, t_ns: int, rate: float) -> None:
        with self._lock:
            self._sync = (int(t_ns), self._mono(), float(rate))
            self._floor = max(self._floor, int(t_ns))

    def see(self, t_ns: int) -> None:
        with self._lock:
            self._floor = max(self._floor, int(t_ns))

    def now(self) -> int:
        with self._lock:
            est = self._floor
            if self._sync is not None:
                t0, m0, rate = self._sync
                est = max(est, t0 + int(rate * (self._mono() - m0)))
            self._last = max(self._last, est)
            return self._last


class RemoteUart:
    """The u-blox UART as the FPGA sees it: bytes to send come from UART_TX, bytes received go to the
    host as UART_RX. Duck-types the chip interface :class:`UartLink` needs (baud, receive, transmit)."""

    def __init__(self, to_host: Callable[[bytes, int, int], None], baud: int = 9600) -> None:
        self.baud = baud
        self._to_host = to_host
        self._tx: deque[TxChunk] = deque()
        self.max_backlog = 4096

    def push_tx(self, t_ns: int, baud: int, data: bytes) -> None:
        """A UART_TX chunk: its baud becomes the UART's (both directions, as one baud register); an
        empty chunk only sets the baud (the host's port changed after its last output)."""
        if baud:
            self.baud = int(baud)
        if not data:
            return
        self._tx.append(TxChunk(int(t_ns), bytes(data), self.baud))
        while len(self._tx) > self.max_backlog:
            self._tx.popleft()

    def receive(self, data: bytes, t_ns: int) -> None:
        if data:
            self._to_host(bytes(data), self.baud, int(t_ns))

    def transmit(self, t_ns: int) -> list[TxChunk]:
        out = []
        while self._tx and self._tx[0].t_ns <= t_ns:
            out.append(self._tx.popleft())
        return out


@dataclass
class SoftFpgaStats:
    frames: int = 0
    bad_frames: int = 0
    fault_lists: int = 0
    bad_faults: int = 0
    raw_sent: int = 0
    raw_dropped: int = 0
    captures_sent: int = 0
    bad_pwm: int = 0
    pwm_foreign: int = 0
    pwm_owner_changes: int = 0
    late_samples: int = 0
    internal_errors: int = 0


class SoftFpga:
    """Link endpoint + chips + buses + virtual-bus server + GPS pty + PWM capture (module docstring)."""

    def __init__(self, *, link: tuple[str, int] = ("127.0.0.1", DEFAULT_FPGA_PORT), host: tuple[str, int] | None = None,
                 bus_address: tuple[str, int] | str = ("127.0.0.1", DEFAULT_BUS_PORT),
                 pwm_address: tuple[str, int] | None = ("127.0.0.1", DEFAULT_PWM_PORT),
                 imus: Sequence[int] = (0,), mags: Sequence[int] = (0,), baros: Sequence[int] = (0,),
                 gnss: Sequence[int] = (0,), gps_pty: bool = True, apply_fn: Callable[..., Any] | None = None,
                 status_period_s: float = 1.0, max_raw_per_s: float = 2000.0,
                 mono_ns: Callable[[], int] = time.monotonic_ns, owner_timeout_s: float = 3.0,
                 pwm_source: tuple[str, int] | None = None, max_ahead_s: float = DEFAULT_MAX_AHEAD_S,
                 bus_idle_timeout_s: float = 60.0) -> None:
        self.stats = SoftFpgaStats()
        self.clock = SimClock(mono_ns)
        self._mono = mono_ns
        self.endpoint = LinkEndpoint(link, host, role=Role.FPGA, learn_peer=host is None, clock_ns=mono_ns,
                                     owner_timeout_s=owner_timeout_s)
        self.pwm_source = check_address(*pwm_source, field_name="pwm_source") if pwm_source else None
        self.pwm_session = SessionOwner(self.pwm_source, learn=self.pwm_source is None,
                                        timeout_ns=self.endpoint.session.timeout_ns)
        self._raw: deque[RawFrameRecord] = deque(maxlen=10_000)
        self.injector = BusFaultInjector((), apply_fn=apply_fn, on_record=self._raw.append)
        self.icm = {i: Icm20689() for i in imus}
        self.ist = {i: Ist8310() for i in mags}
        self.ms = {i: Ms5611() for i in baros}
        imu_bus, baro_bus = SpiBus(3, 8e6, self.injector), SpiBus(3, 20e6, self.injector)
        for i, icm in self.icm.items():
            imu_bus.attach(i, icm, "icm20689", i, f"imu{i}")
        for i, ms in self.ms.items():
            baro_bus.attach(i, ms, "ms5611", i, f"baro{i}")
        i2c = {}
        for i, ist in self.ist.items():
            i2c[i] = I2cBus(400e3, self.injector)
            i2c[i].attach(IST8310_ADDRESS, ist, "ist8310", i, f"mag{i}")
        self.bus_server = VirtualBusServer({SPI_BUS_IMU: imu_bus, SPI_BUS_BARO: baro_bus}, i2c, bus_address,
                                           clock_ns=self.clock.now, max_ahead_s=max_ahead_s, clock_name="FPGA",
                                           idle_timeout_s=bus_idle_timeout_s)
        self.lock = self.bus_server.lock
        self.uarts: dict[int, RemoteUart] = {}
        self.ptys: dict[int, GpsPty] = {}
        self._links: dict[int, UartLink] = {}
        for i in gnss:
            self.uarts[i] = RemoteUart(self._uart_rx_of(i))
            self._links[i] = UartLink(self.uarts[i], 9600, self.injector, "ubx_m8n", i, f"gnss{i}")
            if gps_pty:
                self.ptys[i] = GpsPty(self._links[i])
        self._pwm: socket.socket | None = None
        if pwm_address is not None:
            self._pwm = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                self._pwm.bind(pwm_address)
            except OSError as exc:
                self.close()
                raise BridgeError(f"pwm address: cannot bind UDP {pwm_address} ({exc.strerror})") from None
            self._pwm.setblocking(False)
        self._pending_masks: dict[tuple[int, int, int], dict[int, FaultMasks]] = {}
        self._faults: dict[tuple[int, int], tuple[FaultCase, ...]] = {}
        self._status_period_ns = int(status_period_s * 1e9)
        self._next_status_ns = 0
        self._raw_budget = 0.0
        self._raw_rate = max_raw_per_s
        self._last_budget_ns = mono_ns()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ endpoints
    def endpoints(self) -> dict[str, Any]:
        """Where everything listens (printed by the console script as one JSON line)."""
        return {"link": list(self.endpoint.address), "bus": (self.bus_server.address if isinstance(
            self.bus_server.address, str) else list(self.bus_server.address)),
                "pwm": list(self._pwm.getsockname()) if self._pwm else None,
                "gps_pty": {str(i): p.path for i, p in self.ptys.items()},
                "spi": {"imu_bus": SPI_BUS_IMU, "baro_bus": SPI_BUS_BARO}, "i2c_ist8310_address": IST8310_ADDRESS}

    def counters(self) -> dict[str, Any]:
        """Everything counted so far: the link's receive counters, the FPGA's own, the virtual bus's."""
        return {"link": self.endpoint.stats.counters(), "fpga": asdict(self.stats),
                "bus": asdict(self.bus_server.stats)}

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> SoftFpga:
        self.bus_server.start()
        self._thread = threading.Thread(target=self.run, args=(self._stop,), name="soft-fpga", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def close(self) -> None:
        self.stop()
        try:
            self.bus_server.stop()
        except Exception:  # noqa: BLE001 - closing best effort
            pass
        for p in self.ptys.values():
            p.close()
        self.ptys.clear()
        if self._pwm is not None:
            self._pwm.close()
        self.endpoint.close()

    def run(self, stop: threading.Event) -> None:
        """Serve until ``stop`` is set."""
        while not stop.is_set():
            self.step(0.002)

    # ------------------------------------------------------------------ one pass
    def step(self, timeout_s: float = 0.0) -> None:
        """Wait up to ``timeout_s`` for traffic, then handle everything that is pending."""
        socks = [self.endpoint] + ([self._pwm] if self._pwm is not None else [])
        try:
            select.select(socks, [], [], timeout_s)
        except (OSError, ValueError):
            return
        for r in self.endpoint.receive():
            self._handle(r)
        self._read_pwm()
        now = self.clock.now()
        for p in self.ptys.values():
            try:
                p.service(now)
            except BridgeError:
                pass
        mono = self._mono()
        if mono >= self._next_status_ns:
            self._next_status_ns = mono + self._status_period_ns
            self.endpoint.send_heartbeat(now)
            self.endpoint.send(FrameType.LINK_STATUS, LinkStatus(self.endpoint.session_id,
                                                                 self.endpoint.stats.counters()), t_ns=now)
        self._send_raw(mono, now)

    def _handle(self, r: Received) -> None:
        f, p = r.frame, r.payload
        self.stats.frames += 1
        try:
            if isinstance(p, TimeSync):
                if p.rate > MAX_TIME_RATE:
                    raise BridgeError(f"TIME_SYNC rate {p.rate} not allowed (allowed: 0..{MAX_TIME_RATE})")
                self.clock.sync(f.t_ns, p.rate)
                return
            if f.frame_type in (FrameType.FIFO_APPEND, FrameType.REGISTER_IMAGE, FrameType.UART_TX):
                self.clock.see(f.t_ns)
            if isinstance(p, FifoAppend):
                chip = self.icm.get(f.instance)
                if f.chip != Chip.ICM20689 or chip is None:
                    raise BridgeError(f"FIFO_APPEND for chip {f.chip} instance {f.instance}: no such ICM-20689")
                if len(p.gyro_frd_radps) == 0:
                    return
                accel = p.accel_frd_mps2 if len(p.accel_frd_mps2) else p.gyro_frd_radps[:0]
                with self.lock:
                    chip.push_samples(f.t_ns, p.gyro_frd_radps, accel, p.temp_degc, p.gyro_dt_ns, p.accel_dt_ns)
            elif isinstance(p, RegisterImage):
                self._register_image(f.chip, f.instance, f.t_ns, p)
            elif isinstance(p, UartBytes) and f.frame_type == FrameType.UART_TX:
                u = self.uarts.get(f.instance)
                if f.chip != Chip.UBX_M8N or u is None:
                    raise BridgeError(f"UART_TX for chip {f.chip} instance {f.instance}: no such UART")
                u.push_tx(f.t_ns, p.baud, p.data)
            elif isinstance(p, FaultMasks):
                self._fault_masks(f.chip, f.instance, p)
        except (BridgeError, ValueError):
            self.stats.bad_frames += 1
        except Exception:  # noqa: BLE001 - a frame must never stop the FPGA; counted for the tests
            self.stats.internal_errors += 1

    def _register_image(self, chip_id: int, inst: int, t_ns: int, img: RegisterImage) -> None:
        with self.lock:
            if chip_id == Chip.IST8310 and inst in self.ist:
                ist = self.ist[inst]
                vals = [img.int32_at(a) for a in (AFE_MAG_X_NT, AFE_MAG_Y_NT, AFE_MAG_Z_NT, AFE_MAG_TEMP_MDEGC)]
                if all(v is not None for v in vals[:3]):
                    temp = vals[3] * TEMP_LSB_DEGC if vals[3] is not None else 25.0
                    field_t = np.array(vals[:3], dtype=np.float64) * MAG_LSB_T
                    _check_range("IST8310 AFE field", float(np.max(np.abs(field_t))), 0.0, AFE_MAX_FIELD_T, "T")
                    _check_range("IST8310 AFE temperature", temp, *AFE_TEMP_RANGE_DEGC, "degC")
                    ist.push_sample(t_ns, field_t, temp)
                for addr, data in img.entries:
                    if addr < AFE_BASE:
                        end = min(addr + len(data), len(ist.regs))
                        ist.regs[addr:end] = data[:end - addr]
            elif chip_id == Chip.MS5611 and inst in self.ms:
                ms = self.ms[inst]
                p_raw, t_raw = img.int32_at(AFE_BARO_PRESSURE_MPA), img.int32_at(AFE_BARO_TEMP_MDEGC)
                if p_raw is not None:
                    p_pa = p_raw * PRESSURE_LSB_PA
                    temp = t_raw * TEMP_LSB_DEGC if t_raw is not None else 20.0
                    _check_range("MS5611 AFE pressure", p_pa, *AFE_PRESSURE_RANGE_PA, "Pa")
                    _check_range("MS5611 AFE temperature", temp, *AFE_TEMP_RANGE_DEGC, "degC")
                    ms.push_sample(t_ns, p_pa, temp)
                for addr, data in img.entries:
                    if addr < AFE_BASE:
                        if not (0xA0 <= addr <= 0xAE and addr % 2 == 0 and len(data) == 2):
                            raise BridgeError(f"MS5611 register image: address {addr:#x} not allowed "
                                              "(allowed: PROM words 0xA0 + 2i, 2 bytes)")
                        ms.prom[(addr - 0xA0) >> 1] = int.from_bytes(data, "big")
            elif chip_id == Chip.ICM20689 and inst in self.icm:
                icm = self.icm[inst]
                for addr, data in img.entries:
                    if addr < AFE_BASE:
                        end = min(addr + len(data), len(icm.regs))
                        icm.regs[addr:end] = data[:end - addr]
            else:
                raise BridgeError(f"REGISTER_IMAGE for chip {chip_id} instance {inst}: no such chip")

    def _fault_masks(self, chip_id: int, inst: int, m: FaultMasks) -> None:
        key = (chip_id, inst, m.revision)
        parts = self._pending_masks.setdefault(key, {})
        parts[m.part] = m
        if len(parts) < m.parts:
            return
        del self._pending_masks[key]
        for k in [k for k in self._pending_masks if k[:2] == (chip_id, inst) and k[2] != m.revision]:
            del self._pending_masks[k]
        try:
            cases = tuple(case_from_link_fault(lf) for i in range(m.parts) for lf in parts[i].faults)
            for c in cases:
                if c.layer != "communication":
                    raise BridgeError(f"FAULT_MASKS: fault {c.fault_id!r} layer {c.layer!r} (allowed: communication)")
                c.validate()
        except (ValueError, KeyError, TypeError):
            self.stats.bad_faults += 1
            return
        self._faults[(chip_id, inst)] = cases
        with self.lock:
            self.injector.set_faults(tuple(c for v in self._faults.values() for c in v))
        self.stats.fault_lists += 1

    @property
    def faults(self) -> tuple[Any, ...]:
        return self.injector.faults

    def reset_owners(self) -> None:
        """Release the link's and the PWM input's learned owners (a configured one stays): the next
        valid sender of each opens a new session."""
        self.endpoint.reset_owner()
        self.pwm_session.release()

    def _uart_rx_of(self, inst: int) -> Callable[[bytes, int, int], None]:
        def to_host(data: bytes, baud: int, t_ns: int) -> None:
            self._uart_rx(inst, data, baud, t_ns)
        return to_host

    def _uart_rx(self, inst: int, data: bytes, baud: int, t_ns: int) -> None:
        for k in range(0, len(data), 1024):
            self.endpoint.send(FrameType.UART_RX, UartBytes(baud, data[k:k + 1024]), chip=Chip.UBX_M8N,
                               instance=inst, t_ns=t_ns)

    def _read_pwm(self) -> None:
        if self._pwm is None:
            return
        for _ in range(1024):
            try:
                data, sender = self._pwm.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            mono = self._mono()
            if not self.pwm_session.admits(sender, mono):
                self.stats.pwm_foreign += 1
                continue
            if not data or len(data) % 2 or len(data) > 2 * 255:
                self.stats.bad_pwm += 1
                continue
            widths = struct.unpack(f"<{len(data) // 2}H", data)
            if max(widths) > PWM_MAX_US:
                self.stats.bad_pwm += 1
                continue
            self.stats.pwm_owner_changes += int(self.pwm_session.take(sender)[1])
            self.pwm_session.heard(mono)
            if self.endpoint.send(FrameType.ACTUATOR_CAPTURE, ActuatorCapture(widths), t_ns=self.clock.now()) is not None:
                self.stats.captures_sent += 1

    def _send_raw(self, mono: int, now: int) -> None:
        self._raw_budget = min(self._raw_budget + (mono - self._last_budget_ns) * 1e-9 * self._raw_rate,
                               self._raw_rate)
        self._last_budget_ns = mono
        while self._raw:
            rec = self._raw.popleft()
            if self._raw_budget < 1.0 or self.endpoint.peer is None:
                self.stats.raw_dropped += 1
                continue
            self._raw_budget -= 1.0
            n = min(len(rec.data), 1024)
            rt = RawTransfer(_BUS_CODE.get(rec.bus, Bus.SPI), rec.direction, rec.data[:n], rec.clean_data[:n],
                             tuple(rec.fault_ids)[:8])
            if self.endpoint.send(FrameType.RAW_TRANSFER, rt, chip=_CHIP_CODE.get(rec.chip, Chip.LINK),
                                  instance=rec.instance, t_ns=rec.t_ns) is not None:
                self.stats.raw_sent += 1


# ---------------------------------------------------------------------- driver-side helpers


class RemoteSpiBus:
    """An SPI bus of a (soft) FPGA seen through the virtual-bus socket, with the ``transfer`` of
    :class:`SpiBus`, so PX4's driver loops (``mavlink.px4_drivers``) can run in another process."""

    def __init__(self, client: VirtualBusClient, bus: int) -> None:
        self.client, self.bus = client, bus

    def transfer(self, cs: int, mosi: bytes, t_ns: int = CLOCK_NOW) -> bytes:
        return self.client.spi_transfer(self.bus, cs, mosi, t_ns)


class RemoteI2cBus:
    """An I2C bus of a (soft) FPGA through the virtual-bus socket (``write``, ``read``, ``write_read``)."""

    def __init__(self, client: VirtualBusClient, bus: int) -> None:
        self.client, self.bus = client, bus

    @staticmethod
    def _result(r: Any, n: int) -> I2cResult:
        return I2cResult(r.status == STATUS["OK"], r.payload if n else b"", n)

    def write(self, address: int, data: bytes, t_ns: int = CLOCK_NOW) -> I2cResult:
        return self._result(self.client.i2c_write(self.bus, address, data, t_ns), 0)

    def read(self, address: int, n: int, t_ns: int = CLOCK_NOW) -> I2cResult:
        return self._result(self.client.i2c_read(self.bus, address, n, t_ns), n)

    def write_read(self, address: int, data: bytes, n: int, t_ns: int = CLOCK_NOW) -> I2cResult:
        return self._result(self.client.i2c_write_read(self.bus, address, data, n, t_ns), n)


# ---------------------------------------------------------------------- console script


def _ints(text: str) -> list[int]:
    try:
        out = [int(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated instance numbers, e.g. 0 or 0,1") from None
    if any(not 0 <= x <= 255 for x in out):
        raise argparse.ArgumentTypeError(f"{text!r}: instances must be 0..255")
    return out


def _host_port(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    try:
        if not sep:
            raise ValueError
        return check_address(host, int(port))
    except (ValueError, BridgeError):
        raise argparse.ArgumentTypeError(f"{text!r}: expected IPv4:PORT, e.g. 127.0.0.1:15401") from None


def _seconds(hi: float) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = float("nan")
        if not 0.0 <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} not allowed (allowed: 0..{hi:g} s)")
        return v
    return parse


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="soft_fpga", description=__doc__.split("\n\n")[0])
    ap.add_argument("--host", default="127.0.0.1", help="address to bind all sockets to (default 127.0.0.1)")
    ap.add_argument("--link-port", type=int, default=DEFAULT_FPGA_PORT, help="UDP port of the FPGA link")
    ap.add_argument("--bus-port", type=int, default=DEFAULT_BUS_PORT, help="TCP port of the virtual bus (0 = any)")
    ap.add_argument("--bus-socket", default=None, help="Unix socket path for the virtual bus instead of TCP")
    ap.add_argument("--pwm-port", type=int, default=DEFAULT_PWM_PORT, help="UDP port of the PWM capture input")
    ap.add_argument("--no-pwm", action="store_true", help="no PWM capture input")
    ap.add_argument("--imus", type=_ints, default=[0], help="ICM-20689 instances (default 0)")
    ap.add_argument("--mags", type=_ints, default=[0], help="IST8310 instances (default 0)")
    ap.add_argument("--baros", type=_ints, default=[0], help="MS5611 instances (default 0)")
    ap.add_argument("--gnss", type=_ints, default=[0], help="u-blox M8N UART instances (default 0)")
    ap.add_argument("--no-gps-pty", action="store_true", help="do not open a pty for the GPS UART")
    ap.add_argument("--owner", type=_host_port, default=None,
                    help="the host's link address IPv4:PORT; default: the first valid sender owns the session")
    ap.add_argument("--pwm-source", type=_host_port, default=None,
                    help="the only sender accepted on the PWM input, IPv4:PORT; default: its first valid sender")
    ap.add_argument("--owner-timeout", type=_seconds(86400.0), default=3.0,
                    help="release a learned owner silent this long [s] (0 = never; SIGHUP releases at once)")
    ap.add_argument("--max-ahead-s", type=_seconds(3600.0), default=DEFAULT_MAX_AHEAD_S,
                    help="refuse driver requests stamped further beyond the FPGA clock [s]")
    ap.add_argument("--bus-idle-timeout", type=_seconds(86400.0), default=60.0,
                    help="close a virtual-bus client silent this long with nothing pending [s] (0 = never)")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0 = until signal)")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        fpga = SoftFpga(link=(args.host, args.link_port),
                        bus_address=args.bus_socket or (args.host, args.bus_port),
                        pwm_address=None if args.no_pwm else (args.host, args.pwm_port),
                        imus=args.imus, mags=args.mags, baros=args.baros, gnss=args.gnss,
                        gps_pty=not args.no_gps_pty, host=args.owner, pwm_source=args.pwm_source,
                        owner_timeout_s=args.owner_timeout, max_ahead_s=args.max_ahead_s,
                        bus_idle_timeout_s=args.bus_idle_timeout)
    except (BridgeError, OSError) as exc:
        print(f"soft_fpga: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    release = threading.Event()

    def on_signal(signum: int, frame: object) -> None:
        stop.set()

    def on_hup(signum: int, frame: object) -> None:
        release.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGHUP, on_hup)
    fpga.bus_server.start()
    print(json.dumps(fpga.endpoints()), flush=True)
    deadline = time.monotonic() + args.duration if args.duration > 0 else None
    try:
        while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            if release.is_set():
                release.clear()
                fpga.reset_owners()
            fpga.step(0.002)
    finally:
        print(f"soft_fpga: counters {json.dumps(fpga.counters())}", file=sys.stderr, flush=True)
        fpga.close()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
