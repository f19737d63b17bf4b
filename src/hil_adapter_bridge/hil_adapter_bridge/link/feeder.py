"""The host side of the FPGA link: samples in, frames out; captures, UART bytes and status back.

:class:`FpgaFeeder` turns the bridge's faulted samples into the protocol's frames (docs/fpga_link.md):
IMU chunks -> FIFO_APPEND (split to fit a datagram), magnetometer and barometer samples -> AFE
REGISTER_IMAGE updates, GNSS solutions -> the host-side u-blox M8N emulator, whose UART output goes
out as UART_TX and which gets the driver's bytes from UART_RX. It keeps the FPGA's fault lists in
step with the FaultSet (FAULT_MASKS for every chip on every change and with every heartbeat), sends
TIME_SYNC and HEARTBEAT on its own schedule (``tick``), applies communication faults on the ``udp``
line to its own datagrams, and reads what the FPGA sends: ACTUATOR_CAPTURE (normalised with
:func:`pwm_to_controls`), LINK_STATUS, RAW_TRANSFER records and heartbeats.
No clock inside: ``tick(t_ns, mono_ns)`` gets both times from the caller.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_adapter_bridge.buses.faults import RawFrameRecord
from hil_adapter_bridge.buses.uart import uart_resample
from hil_adapter_bridge.chips.ublox_m8n import UbloxM8n
from hil_adapter_bridge.chips.ubx import GnssSolution
from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.commfaults import (
    CHIP_OF_KIND,
    LINK_CHIP_OF_KIND,
    CommFaults,
    link_fault_from_case,
    split_target,
)
from hil_adapter_bridge.link.endpoint import LinkEndpoint
from hil_adapter_bridge.link.protocol import (
    ActuatorCapture,
    Bus,
    Chip,
    FifoAppend,
    FrameType,
    Heartbeat,
    LinkStatus,
    RawTransfer,
    TimeSync,
    UartBytes,
    afe_baro,
    afe_mag,
    split_fault_masks,
)
from hil_adapter_bridge.link.samples import BaroSample, ImuChunk, MagSample
from hil_faults.models.fault import FaultCase

__all__ = ["FpgaCapture", "FpgaFeeder", "pwm_to_controls"]

_KIND_OF_CHIP = {int(v): k for k, v in LINK_CHIP_OF_KIND.items()}
_BUS_NAME = {int(Bus.SPI): "spi", int(Bus.I2C): "i2c", int(Bus.UART): "uart", int(Bus.UDP): "udp"}


def pwm_to_controls(pwm_us: Sequence[int], *, pwm_min_us: float = 1000.0, pwm_max_us: float = 2000.0,
                    disarmed_max_us: float = 950.0, centered_channels: Iterable[int] = ()
                    ) -> tuple[NDArray[np.float64], bool]:
    """PWM widths [us] -> normalised controls and armed.

    Motor channels: ``(w - min) / (max - min)`` clipped to 0..1; centred channels (surfaces,
    steering): ``2 (w - centre) / (max - min)`` clipped to -1..1, centre = (min + max) / 2. A width of
    0 (no pulse) or at most ``disarmed_max_us`` gives 0. Armed when any width exceeds ``disarmed_max_us``.
    """
    if not pwm_max_us > pwm_min_us:
        raise BridgeError(f"pwm_max_us = {pwm_max_us} not allowed (allowed: > pwm_min_us = {pwm_min_us})")
    w = np.asarray(pwm_us, dtype=np.float64)
    span = pwm_max_us - pwm_min_us
    out = np.clip((w - pwm_min_us) / span, 0.0, 1.0)
    cen = np.array([i for i in centered_channels if 0 <= i < len(w)], dtype=np.int64)
    if len(cen):
        out[cen] = np.clip(2.0 * (w[cen] - 0.5 * (pwm_min_us + pwm_max_us)) / span, -1.0, 1.0)
    live = w > disarmed_max_us
    out = np.where(live, out, 0.0)
    return out, bool(np.any(live))


@dataclass(frozen=True)
class FpgaCapture:
    """One ACTUATOR_CAPTURE as received: FPGA sim time, widths [us], frame period [us]."""

    t_ns: int
    pwm_us: tuple[int, ...]
    period_us: int


@dataclass
class FeederStats:
    frames_sent: int = 0
    fifo_frames: int = 0
    afe_frames: int = 0
    uart_tx_bytes: int = 0
    uart_rx_bytes: int = 0
    uart_baud_changes: int = 0
    uart_rx_baud_mismatch: int = 0
    fault_mask_frames: int = 0
    captures: int = 0
    fpga_restarts: int = 0
    internal_errors: int = 0


@dataclass
class FpgaFeeder:
    """Host side of the FPGA link for one set of chips (see module docstring)."""

    endpoint: LinkEndpoint
    faults: CommFaults
    imus: Sequence[str] = ("imu0",)
    mags: Sequence[str] = ("mag0",)
    baros: Sequence[str] = ("baro0",)
    gnss: Sequence[str] = ("gnss0",)
    utc_start: datetime | None = None
    time_sync_period_ns: int = 100_000_000
    heartbeat_period_ns: int = 1_000_000_000
    time_rate: float = 1.0
    stats: FeederStats = field(default_factory=FeederStats)
    remote_status: dict[str, int] = field(default_factory=dict)
    records: deque[RawFrameRecord] = field(default_factory=lambda: deque(maxlen=10_000))
    _m8n: dict[str, UbloxM8n] = field(default_factory=dict)
    _last_sync_mono: int | None = None
    _last_hb_mono: int | None = None
    _sent_targets: set[str] = field(default_factory=set)
    _fpga_session: int | None = None
    _t_last_ns: int = 0
    _addr: dict[str, tuple[Chip, int]] = field(default_factory=dict)
    _uart_baud: dict[str, int] = field(default_factory=dict)  # baud the FPGA's UART was last told

    def __post_init__(self) -> None:
        start = self.utc_start or datetime.fromisoformat("2025-06-01T12:00:00+00:00")
        for name in self.gnss:
            self._m8n[name] = UbloxM8n(utc_start=start)
        self.endpoint.corrupt = self._corrupt

    # ------------------------------------------------------------------ helpers
    def _send(self, ftype: FrameType, payload: Any, target: str | None, t_ns: int) -> None:
        chip, inst = (Chip.LINK, 0)
        if target is not None:
            addr = self._addr.get(target)
            if addr is None:
                kind, i = split_target(target)
                if kind not in LINK_CHIP_OF_KIND:
                    raise BridgeError(f"target {target!r}: no chip for kind {kind!r} "
                                      f"(allowed: {', '.join(LINK_CHIP_OF_KIND)} + instance number)")
                addr = self._addr[target] = (LINK_CHIP_OF_KIND[kind], i)
            chip, inst = addr
        if self.endpoint.send(ftype, payload, chip=chip, instance=inst, t_ns=max(int(t_ns), 0)) is not None:
            self.stats.frames_sent += 1

    def _corrupt(self, datagram: bytes, chip: int, instance: int, t_ns: int) -> bytes:
        kind = _KIND_OF_CHIP.get(chip)
        if kind is None:
            return datagram
        return self.faults.apply(datagram, f"{kind}{instance}", t_ns, "udp", bus="udp", chip="link")

    # ------------------------------------------------------------------ samples
    def on_imu(self, target: str, chunk: ImuChunk) -> None:
        """FIFO_APPEND frames for one chunk; a chunk too long for one datagram is split on the accel
        grid, so each part's two series start at its own t_ns as the protocol requires."""
        g, a = chunk.gyro_frd_radps, chunk.accel_frd_mps2
        per = FifoAppend.max_samples()
        if len(g) + len(a) <= per:
            parts = [(chunk.t0_ns, g, a)]
        else:
            if chunk.accel_dt_ns % chunk.gyro_dt_ns:
                raise BridgeError(f"ImuChunk of {len(g)} + {len(a)} samples needs splitting, which needs "
                                  f"accel_dt_ns ({chunk.accel_dt_ns}) a multiple of gyro_dt_ns ({chunk.gyro_dt_ns})")
            ratio = chunk.accel_dt_ns // chunk.gyro_dt_ns
            n_g = max((per * ratio // (ratio + 1)) // ratio * ratio, ratio)
            parts = [(chunk.t0_ns + i * chunk.gyro_dt_ns, g[i:i + n_g], a[i // ratio:(i + n_g) // ratio])
                     for i in range(0, len(g), n_g)]
        for t_i, gp, ap in parts:
            self._send(FrameType.FIFO_APPEND, FifoAppend(chunk.gyro_dt_ns, chunk.accel_dt_ns, chunk.temp_degc,
                                                         gp, ap), target, t_i)
            self.stats.fifo_frames += 1
        self._t_last_ns = max(self._t_last_ns, chunk.last_t_ns)

    def on_mag(self, target: str, s: MagSample) -> None:
        self._send(FrameType.REGISTER_IMAGE, afe_mag(s.mag_frd_t, s.temp_degc), target, s.t_ns)
        self.stats.afe_frames += 1
        self._t_last_ns = max(self._t_last_ns, s.t_ns)

    def on_baro(self, target: str, s: BaroSample) -> None:
        self._send(FrameType.REGISTER_IMAGE, afe_baro(s.pressure_pa, s.temp_degc), target, s.t_ns)
        self.stats.afe_frames += 1
        self._t_last_ns = max(self._t_last_ns, s.t_ns)

    def on_gnss(self, target: str, sol: GnssSolution) -> None:
        m = self._m8n.get(target)
        if m is None:
            raise BridgeError(f"gnss target {target!r} unknown (allowed: {sorted(self._m8n)})")
        m.set_solution(sol)

    # ------------------------------------------------------------------ faults
    def set_faults(self, faults: Iterable[FaultCase], revision: int) -> None:
        """New FaultSet: FAULT_MASKS for every chip at once."""
        self.faults.set_faults(faults, revision)
        self.send_fault_masks(0)

    def send_fault_masks(self, t_ns: int) -> None:
        """The fault list of every chip the feeder serves (empty lists too, so the FPGA converges to
        the host's set whatever it received before) and of any other chip target with faults."""
        targets = set(self.faults.targets)
        for target in sorted(targets | self._sent_targets | set(self.imus) | set(self.mags) | set(self.baros)
                             | set(self.gnss)):
            kind, _ = split_target(target)
            if kind not in LINK_CHIP_OF_KIND:
                continue
            lf = [link_fault_from_case(f) for f in self.faults.for_target(target)]
            for part in split_fault_masks(self.faults.revision & 0xFFFFFFFF, lf):
                self._send(FrameType.FAULT_MASKS, part, target, t_ns)
                self.stats.fault_mask_frames += 1
        self._sent_targets = {t for t in targets if split_target(t)[0] in LINK_CHIP_OF_KIND}

    # ------------------------------------------------------------------ schedule
    def tick(self, t_ns: int, mono_ns: int) -> None:
        """Periodic work at sim time ``t_ns`` / host monotonic ``mono_ns``: TIME_SYNC, HEARTBEAT (+ the
        fault lists), and the u-blox emulators' UART output up to ``t_ns``."""
        t_ns = int(t_ns)
        if self._last_sync_mono is None or mono_ns - self._last_sync_mono >= self.time_sync_period_ns:
            self._last_sync_mono = mono_ns
            self._send(FrameType.TIME_SYNC, TimeSync(int(mono_ns), float(self.time_rate)), None, t_ns)
        if self._last_hb_mono is None or mono_ns - self._last_hb_mono >= self.heartbeat_period_ns:
            self._last_hb_mono = mono_ns
            self.endpoint.send_heartbeat(max(t_ns, 0))
            self.send_fault_masks(t_ns)
        for name, m in self._m8n.items():
            # the chip's clock never goes back (UART_RX stamped by the FPGA may be a little ahead of t_ns)
            for c in m.transmit(t_ns):
                for k in range(0, len(c.data), 1024):
                    self._send(FrameType.UART_TX, UartBytes(c.baud, c.data[k:k + 1024]), name, c.t_ns)
                    self.stats.uart_tx_bytes += len(c.data[k:k + 1024])
                self._uart_baud[name] = c.baud
            if m.baud != self._uart_baud.get(name, 9600) and m.tx_baud_settled:
                # the driver moved the port (CFG-PRT / PUBX,41): the FPGA's UART follows once the output
                # at the old baud (the ACK) is out: an empty UART_TX carries the new baud
                self._send(FrameType.UART_TX, UartBytes(m.baud, b""), name, t_ns)
                self._uart_baud[name] = m.baud
                self.stats.uart_baud_changes += 1

    # ------------------------------------------------------------------ from the FPGA
    def poll(self) -> list[FpgaCapture]:
        """Read what the FPGA sent; returns the actuator captures."""
        caps: list[FpgaCapture] = []
        for r in self.endpoint.receive():
            try:
                self._handle(r, caps)
            except Exception:  # noqa: BLE001 - one frame must never stop the others; counted
                self.stats.internal_errors += 1
        self.stats.captures += len(caps)
        return caps

    def _handle(self, r: Any, caps: list[FpgaCapture]) -> None:
        """One received frame: a capture is appended to ``caps``; the rest updates the feeder."""
        p, f = r.payload, r.frame
        if isinstance(p, ActuatorCapture) and f.frame_type == FrameType.ACTUATOR_CAPTURE:
            caps.append(FpgaCapture(f.t_ns, p.pwm_us, p.period_us))
        elif isinstance(p, LinkStatus):
            self.remote_status = dict(p.counters)
        elif isinstance(p, UartBytes) and f.frame_type == FrameType.UART_RX:
            kind = _KIND_OF_CHIP.get(f.chip)
            m = self._m8n.get(f"{kind}{f.instance}")
            if m is not None:
                data = p.data
                if p.baud and p.baud != m.baud:
                    # the FPGA sampled the driver at another baud than the chip's port: what the chip's
                    # UART at its baud makes of that line (garbage, as on hardware)
                    data = uart_resample(data, p.baud, m.baud)
                    self.stats.uart_rx_baud_mismatch += 1
                m.receive(data, max(f.t_ns, self._t_last_ns))
                self.stats.uart_rx_bytes += len(p.data)
        elif isinstance(p, RawTransfer):
            kind = _KIND_OF_CHIP.get(f.chip, "link")
            self.records.append(RawFrameRecord(f.t_ns, CHIP_OF_KIND.get(kind, "link"), f.instance,
                                               _BUS_NAME.get(p.bus, "udp"), p.direction, f.seq, p.data,
                                               p.clean_data, bytes(a ^ b for a, b in zip(p.data, p.clean_data,
                                                                                         strict=True)),
                                               p.fault_ids))
        elif isinstance(p, Heartbeat):
            if self._fpga_session is not None and p.session_id != self._fpga_session:
                self.stats.fpga_restarts += 1
                self.send_fault_masks(f.t_ns)  # a restarted FPGA has lost its fault lists
            self._fpga_session = p.session_id

    def take_records(self) -> list[RawFrameRecord]:
        out = list(self.records)
        self.records.clear()
        return out
