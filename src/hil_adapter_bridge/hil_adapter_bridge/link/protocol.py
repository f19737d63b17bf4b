"""FPGA link protocol, version 1: pure encode/decode of the datagrams (spec: docs/fpga_link.md).

Every datagram is a 28-byte little-endian header followed by one typed payload. The header holds
magic, version, frame type, chip and instance, the sender's sequence number, the sim timestamp, the
payload length, a reserved word and a CRC-32 (IEEE 802.3, ``zlib.crc32``) over header bytes 0..23
followed by the payload. Each payload is a frozen dataclass with ``encode() -> bytes`` and a
``decode(payload)`` classmethod; bulk sample arrays go through numpy. Nothing here touches a
socket or a clock: the endpoint (``link.endpoint``) and the bridge supply sequence numbers and time.

Physical values cross the link in fixed point (int32, sensor body FRD axes, the LSB in the constant
name), because the chip model on the FPGA owns the driver-written configuration (full scale, FIFO
layout, resolution) and turns the values into its registers itself, as FPGA paper section 4.3 puts
data type conversion, byte splitting and FIFO storage in the FPGA's adapter model.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_adapter_bridge.errors import BridgeError

__all__ = [
    "ACCEL_LSB_MPS2",
    "AFE_BASE",
    "GYRO_LSB_RADPS",
    "HEADER",
    "HEADER_SIZE",
    "MAGIC",
    "MAG_LSB_T",
    "MAX_DATAGRAM",
    "MAX_PAYLOAD",
    "MAX_T_NS",
    "PRESSURE_LSB_PA",
    "TEMP_LSB_DEGC",
    "VERSION",
    "ActuatorCapture",
    "Bus",
    "Chip",
    "FaultMasks",
    "FifoAppend",
    "Frame",
    "FrameType",
    "Heartbeat",
    "LinkFault",
    "LinkStatus",
    "RawTransfer",
    "RegisterImage",
    "Role",
    "TimeSync",
    "UartBytes",
    "afe_baro",
    "afe_mag",
    "check_datagram",
    "crc32",
    "decode_datagram",
    "decode_payload",
    "encode_datagram",
    "split_fault_masks",
]

MAGIC = b"HILF"
VERSION = 1
# magic, version, frame type, chip, instance, sequence, t_ns, payload length, reserved, crc32
HEADER = struct.Struct("<4sBBBBIQHHI")
HEADER_SIZE = HEADER.size  # 28
_CRC_OFFSET = 24
MAX_DATAGRAM = 1472  # one Ethernet frame without IP fragmentation (1500 - 20 IP - 8 UDP)
MAX_PAYLOAD = MAX_DATAGRAM - HEADER_SIZE  # 1444
MAX_T_NS = 2**62  # sim time bound (~146 years): keeps every receiver's int64 time arithmetic exact

# Fixed-point LSBs of the physical values on the link (int32, saturating).
GYRO_LSB_RADPS = 1e-6  # 1 urad/s: +-2147 rad/s
ACCEL_LSB_MPS2 = 1e-6  # 1 um/s^2: +-2147 m/s^2
MAG_LSB_T = 1e-9  # 1 nT: +-2.1 T
PRESSURE_LSB_PA = 1e-3  # 1 mPa: up to 2.1 MPa
TEMP_LSB_DEGC = 1e-3  # 1 mdegC
_I32_MIN, _I32_MAX = -(2**31), 2**31 - 1
assert GYRO_LSB_RADPS == ACCEL_LSB_MPS2  # FifoAppend.encode converts both series in one go

# Register-image addresses 0x1000.. are the chip's analog front end (AFE): the physical input the
# chip's next conversion latches into its output registers. Below 0x1000: the chip's own registers.
AFE_BASE = 0x1000


class FrameType(IntEnum):
    """Frame types. 0x01..0x7F travel host -> FPGA, 0x81..0xFF FPGA -> host (heartbeat: both)."""

    REGISTER_IMAGE = 0x01
    FIFO_APPEND = 0x02
    UART_TX = 0x03
    FAULT_MASKS = 0x04
    TIME_SYNC = 0x05
    HEARTBEAT = 0x06
    ACTUATOR_CAPTURE = 0x81
    LINK_STATUS = 0x82
    UART_RX = 0x83
    RAW_TRANSFER = 0x84


class Chip(IntEnum):
    """Chip ids of the header (0 = the link itself)."""

    LINK = 0
    ICM20689 = 1
    IST8310 = 2
    MS5611 = 3
    UBX_M8N = 4


class Role(IntEnum):
    """Who sent a heartbeat."""

    HOST = 0
    FPGA = 1


class Bus(IntEnum):
    """Bus of a raw transfer record."""

    SPI = 0
    I2C = 1
    UART = 2
    UDP = 3


_FRAME_TYPES = frozenset(int(t) for t in FrameType)
_CHIPS = frozenset(int(c) for c in Chip)


def _err(field_name: str, value: object, allowed: str) -> BridgeError:
    return BridgeError(f"FPGA link: {field_name} = {value!r} is not allowed (allowed: {allowed})")


def crc32(data: bytes | bytearray | memoryview, value: int = 0) -> int:
    """CRC-32/IEEE 802.3 (reflected, poly 0x04C11DB7, init/xorout 0xFFFFFFFF); check 0xCBF43926."""
    return zlib.crc32(data, value) & 0xFFFFFFFF


@dataclass(frozen=True, slots=True)
class Frame:
    """One decoded datagram: header fields and the raw payload bytes."""

    frame_type: int
    chip: int
    instance: int
    seq: int
    t_ns: int
    payload: bytes


def encode_datagram(frame_type: int, payload: bytes, *, chip: int = 0, instance: int = 0, seq: int = 0,
                    t_ns: int = 0) -> bytes:
    """Header + payload with the CRC filled in. Raises BridgeError naming a field out of range."""
    if int(frame_type) not in _FRAME_TYPES:
        raise _err("frame_type", frame_type, ", ".join(f"0x{t:02X}" for t in sorted(_FRAME_TYPES)))
    if int(chip) not in _CHIPS:
        raise _err("chip", chip, ", ".join(f"{c.value} {c.name}" for c in Chip))
    if not 0 <= instance <= 255:
        raise _err("instance", instance, "0..255")
    if not 0 <= seq < 2**32:
        raise _err("seq", seq, "0..2^32-1")
    if not 0 <= t_ns < MAX_T_NS:
        raise _err("t_ns", t_ns, "0..2^62-1 ns of sim time")
    if len(payload) > MAX_PAYLOAD:
        raise _err("payload length", len(payload), f"0..{MAX_PAYLOAD} bytes")
    head = HEADER.pack(MAGIC, VERSION, int(frame_type), int(chip), int(instance), int(seq), int(t_ns),
                       len(payload), 0, 0)
    crc = crc32(payload, crc32(memoryview(head)[:_CRC_OFFSET]))
    return head[:_CRC_OFFSET] + struct.pack("<I", crc) + bytes(payload)


def check_datagram(data: bytes | bytearray | memoryview) -> tuple[Frame | None, str]:
    """Parse without raising: ``(frame, "ok")`` or ``(None, reason)``.

    Reasons (the counters of the link statistics): ``short`` (shorter than a header), ``magic``,
    ``version``, ``length`` (header length disagrees with the datagram size), ``crc``, ``type``
    (unknown frame type or chip), ``reserved`` (reserved word not zero), ``time`` (t_ns >= 2^62).
    """
    n = len(data)
    if n < HEADER_SIZE:
        return None, "short"
    magic, version, ftype, chip, instance, seq, t_ns, length, reserved, crc = HEADER.unpack_from(data)
    if magic != MAGIC:
        return None, "magic"
    if version != VERSION:
        return None, "version"
    if length != n - HEADER_SIZE:
        return None, "length"
    mv = memoryview(data)
    if crc32(mv[HEADER_SIZE:], crc32(mv[:_CRC_OFFSET])) != crc:
        return None, "crc"
    if ftype not in _FRAME_TYPES or chip not in _CHIPS:
        return None, "type"
    if reserved != 0:
        return None, "reserved"
    if t_ns >= MAX_T_NS:
        return None, "time"
    return Frame(ftype, chip, instance, seq, t_ns, bytes(mv[HEADER_SIZE:])), "ok"


def decode_datagram(data: bytes | bytearray | memoryview) -> Frame:
    """Parse one datagram; raises BridgeError naming the rejected field."""
    frame, reason = check_datagram(data)
    if frame is None:
        raise BridgeError(f"FPGA link: datagram rejected ({reason}): " + {
            "short": f"{len(data)} bytes, a header is {HEADER_SIZE}",
            "magic": f"magic must be {MAGIC!r}",
            "version": f"version must be {VERSION}",
            "length": "header length must equal the payload size",
            "crc": "CRC-32 mismatch",
            "type": f"frame type must be one of {sorted(_FRAME_TYPES)} and chip one of {sorted(_CHIPS)}",
            "reserved": "reserved word must be 0",
            "time": "t_ns must be below 2^62",
        }[reason])
    return frame


# --------------------------------------------------------------------------------------------
# fixed point helpers


def _to_i32(values: ArrayLike, lsb: float) -> NDArray[np.int32]:
    x = np.asarray(values, dtype=np.float64) * (1.0 / lsb)
    if not np.isfinite(x).all():
        raise _err("sample value", "non-finite", "finite numbers")
    np.rint(x, out=x)
    np.maximum(x, _I32_MIN, out=x)
    np.minimum(x, _I32_MAX, out=x)
    return x.astype("<i4")


def _i32(value: float, lsb: float) -> int:
    """One scalar in fixed point (rounded half to even like numpy, saturated)."""
    if not math.isfinite(value):
        raise _err("sample value", value, "finite numbers")
    return int(min(max(round(value / lsb), _I32_MIN), _I32_MAX))


def _from_i32(raw: NDArray[np.integer], lsb: float) -> NDArray[np.float64]:
    return raw.astype(np.float64) * lsb


class _Reader:
    """Bounds-checked reader over one payload; every overrun raises BridgeError."""

    __slots__ = ("_data", "_name", "pos")

    def __init__(self, data: bytes, name: str) -> None:
        self._data = data
        self._name = name
        self.pos = 0

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self._data):
            raise _err(f"{self._name} payload length", len(self._data), f"at least {self.pos + max(n, 0)} bytes")
        out = self._data[self.pos:self.pos + n]
        self.pos += n
        return out

    def unpack(self, st: struct.Struct) -> tuple:
        return st.unpack(self.take(st.size))

    def string(self) -> str:
        (n,) = self.take(1)
        raw = self.take(n)
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise _err(f"{self._name} string", raw, "UTF-8 text") from None

    def done(self) -> None:
        if self.pos != len(self._data):
            raise _err(f"{self._name} payload length", len(self._data), f"exactly {self.pos} bytes")


def _pack_str(s: str, name: str) -> bytes:
    raw = s.encode("utf-8")
    if len(raw) > 255:
        raise _err(name, s, "at most 255 UTF-8 bytes")
    return bytes((len(raw),)) + raw


# --------------------------------------------------------------------------------------------
# payloads

_REG_ENTRY = struct.Struct("<HH")


@dataclass(frozen=True)
class RegisterImage:
    """Writes into a chip's register image: ``entries`` of (address, bytes).

    Addresses below ``AFE_BASE`` are the chip's own registers (PROM words, factory trim, any
    override); from ``AFE_BASE`` up the chip's analog inputs, int32 LE fixed point (see afe_mag,
    afe_baro), latched by the chip's next conversion.
    """

    entries: tuple[tuple[int, bytes], ...]

    def encode(self) -> bytes:
        out = bytearray()
        for addr, data in self.entries:
            if not 0 <= addr <= 0xFFFF or addr + len(data) > 0x10000:
                raise _err("register address", addr, "0x0000..0xFFFF with the block inside")
            out += _REG_ENTRY.pack(addr, len(data)) + bytes(data)
        return bytes(out)

    @classmethod
    def decode(cls, payload: bytes) -> RegisterImage:
        r = _Reader(payload, "REGISTER_IMAGE")
        entries = []
        while r.pos < len(payload):
            addr, n = r.unpack(_REG_ENTRY)
            if addr + n > 0x10000:
                raise _err("register block end", addr + n, "<= 0x10000")
            entries.append((addr, r.take(n)))
        return cls(tuple(entries))

    def int32_at(self, addr: int) -> int | None:
        """The int32 LE written at ``addr`` (the last write wins), or None if not written."""
        value = None
        for a, data in self.entries:
            if a <= addr and addr + 4 <= a + len(data):
                value = int.from_bytes(data[addr - a:addr - a + 4], "little", signed=True)
        return value


# AFE maps (offsets from AFE_BASE), int32 LE each.
AFE_MAG_X_NT, AFE_MAG_Y_NT, AFE_MAG_Z_NT, AFE_MAG_TEMP_MDEGC = 0x1000, 0x1004, 0x1008, 0x100C
AFE_BARO_PRESSURE_MPA, AFE_BARO_TEMP_MDEGC = 0x1000, 0x1004


def afe_mag(mag_frd_t: ArrayLike, temp_degc: float) -> RegisterImage:
    """IST8310 analog inputs: field (3,) [T] in the sensor's FRD axes and die temperature [degC]."""
    m = _to_i32(np.reshape(mag_frd_t, 3), MAG_LSB_T)
    return RegisterImage(((AFE_MAG_X_NT, m.tobytes() + struct.pack("<i", _i32(temp_degc, TEMP_LSB_DEGC))),))


def afe_baro(pressure_pa: float, temp_degc: float) -> RegisterImage:
    """MS5611 analog inputs: static pressure [Pa] and temperature [degC]."""
    return RegisterImage(((AFE_BARO_PRESSURE_MPA, struct.pack("<ii", _i32(pressure_pa, PRESSURE_LSB_PA),
                                                              _i32(temp_degc, TEMP_LSB_DEGC))),))


_FIFO_HEAD = struct.Struct("<IIHHi")


@dataclass(frozen=True)
class FifoAppend:
    """ICM-20689 chip-rate samples to append: gyro (N,3) [rad/s] every ``gyro_dt_ns``, accel (M,3)
    [m/s^2] every ``accel_dt_ns``, both from the header's ``t_ns`` on, sensor FRD axes, faulted."""

    gyro_dt_ns: int
    accel_dt_ns: int
    temp_degc: float
    gyro_frd_radps: NDArray[np.float64]
    accel_frd_mps2: NDArray[np.float64]

    def encode(self) -> bytes:
        g = np.asarray(self.gyro_frd_radps, dtype=np.float64).reshape(-1, 3)
        a = np.asarray(self.accel_frd_mps2, dtype=np.float64).reshape(-1, 3)
        for name, dt in (("gyro_dt_ns", self.gyro_dt_ns), ("accel_dt_ns", self.accel_dt_ns)):
            if not 0 < dt < 2**32:
                raise _err(name, dt, "1..2^32-1 ns")
        if len(g) > 0xFFFF or len(a) > 0xFFFF:
            raise _err("sample count", (len(g), len(a)), "0..65535 per frame")
        head = _FIFO_HEAD.pack(self.gyro_dt_ns, self.accel_dt_ns, len(g), len(a),
                               _i32(self.temp_degc, TEMP_LSB_DEGC))
        # gyro and accel share the 1e-6 LSB: one conversion for both series
        return head + _to_i32(np.concatenate((g.ravel(), a.ravel())), GYRO_LSB_RADPS).tobytes()

    @classmethod
    def decode(cls, payload: bytes) -> FifoAppend:
        r = _Reader(payload, "FIFO_APPEND")
        gdt, adt, ng, na, temp = r.unpack(_FIFO_HEAD)
        if gdt == 0 or adt == 0:
            raise _err("FIFO_APPEND sample period", (gdt, adt), "> 0 ns")
        g = np.frombuffer(r.take(12 * ng), dtype="<i4").reshape(ng, 3)
        a = np.frombuffer(r.take(12 * na), dtype="<i4").reshape(na, 3)
        r.done()
        return cls(gdt, adt, temp * TEMP_LSB_DEGC, _from_i32(g, GYRO_LSB_RADPS), _from_i32(a, ACCEL_LSB_MPS2))

    @staticmethod
    def max_samples() -> int:
        """Gyro + accel samples that fit in one datagram."""
        return (MAX_PAYLOAD - _FIFO_HEAD.size) // 12


@dataclass(frozen=True)
class UartBytes:
    """UART bytes at ``baud``: UART_TX = what the chip sends to the driver, UART_RX = what the
    driver sent to the chip (as the FPGA's receiver sampled it)."""

    baud: int
    data: bytes

    def encode(self) -> bytes:
        if not 0 <= self.baud < 2**32:
            raise _err("baud", self.baud, "0..2^32-1 bit/s (0 = unknown)")
        return struct.pack("<I", self.baud) + bytes(self.data)

    @classmethod
    def decode(cls, payload: bytes) -> UartBytes:
        r = _Reader(payload, "UART")
        (baud,) = r.unpack(struct.Struct("<I"))
        return cls(baud, payload[4:])


_FAULT_FIXED = struct.Struct("<BdddddddQ")


@dataclass(frozen=True)
class LinkFault:
    """A communication fault as it travels to the FPGA: the fields of hil_msgs/FaultCase."""

    fault_id: str
    target: str
    mode: str
    magnitude: float = 0.0
    params: Mapping[str, float] = field(default_factory=dict)
    quantity: str = ""
    axes_mask: int = 0
    layer: str = "communication"
    profile: str = ""
    profile_time_s: float = 0.0
    onset_s: float = 0.0
    duration_s: float = 0.0
    intermittency: str = ""
    period_s: float = 0.0
    duty: float = 0.0
    rate_hz: float = 0.0
    seed: int = 0

    def encode(self) -> bytes:
        if not 0 <= self.seed < 2**64:
            raise _err("seed", self.seed, "0..2^64-1")
        if not 0 <= self.axes_mask <= 255:
            raise _err("axes_mask", self.axes_mask, "0..255")
        if len(self.params) > 255:
            raise _err("params", len(self.params), "at most 255 entries")
        out = bytearray(_FAULT_FIXED.pack(self.axes_mask, self.magnitude, self.profile_time_s,
                                          self.onset_s, self.duration_s, self.period_s, self.duty,
                                          self.rate_hz, self.seed))
        for name in ("fault_id", "target", "quantity", "layer", "mode", "profile", "intermittency"):
            out += _pack_str(getattr(self, name), name)
        out.append(len(self.params))
        for k, v in self.params.items():
            out += _pack_str(k, "param key") + struct.pack("<d", float(v))
        return bytes(out)

    @classmethod
    def read(cls, r: _Reader) -> LinkFault:
        axes, mag, ptime, onset, dur, period, duty, rate, seed = r.unpack(_FAULT_FIXED)
        fid, target, quantity, layer, mode, profile, inter = (r.string() for _ in range(7))
        (n,) = r.take(1)
        params = {}
        for _ in range(n):
            k = r.string()
            (params[k],) = struct.unpack("<d", r.take(8))
        return cls(fault_id=fid, target=target, mode=mode, magnitude=mag, params=params, quantity=quantity,
                   axes_mask=axes, layer=layer, profile=profile, profile_time_s=ptime, onset_s=onset,
                   duration_s=dur, intermittency=inter, period_s=period, duty=duty, rate_hz=rate, seed=seed)


_MASKS_HEAD = struct.Struct("<IBBBB")


@dataclass(frozen=True)
class FaultMasks:
    """The complete list of communication faults of one chip, revision ``revision``; split into
    ``parts`` datagrams when long. The receiver replaces the chip's list when all parts of one
    revision have arrived, so a lost datagram is healed by the next periodic resend."""

    revision: int
    part: int
    parts: int
    faults: tuple[LinkFault, ...]

    def encode(self) -> bytes:
        if not 0 <= self.revision < 2**32:
            raise _err("revision", self.revision, "0..2^32-1")
        if not (1 <= self.parts <= 255 and 0 <= self.part < self.parts):
            raise _err("part/parts", (self.part, self.parts), "0 <= part < parts <= 255")
        if len(self.faults) > 255:
            raise _err("fault count", len(self.faults), "0..255 per part")
        out = bytearray(_MASKS_HEAD.pack(self.revision, self.part, self.parts, len(self.faults), 0))
        for f in self.faults:
            out += f.encode()
        return bytes(out)

    @classmethod
    def decode(cls, payload: bytes) -> FaultMasks:
        r = _Reader(payload, "FAULT_MASKS")
        rev, part, parts, n, _ = r.unpack(_MASKS_HEAD)
        if not (1 <= parts and part < parts):
            raise _err("FAULT_MASKS part/parts", (part, parts), "0 <= part < parts")
        faults = tuple(LinkFault.read(r) for _ in range(n))
        r.done()
        return cls(rev, part, parts, faults)


def split_fault_masks(revision: int, faults: Sequence[LinkFault]) -> list[FaultMasks]:
    """FAULT_MASKS payloads for a fault list, each within MAX_PAYLOAD (at least one, maybe empty)."""
    groups: list[list[LinkFault]] = [[]]
    size = _MASKS_HEAD.size
    for f in faults:
        n = len(f.encode())
        if n + _MASKS_HEAD.size > MAX_PAYLOAD:
            raise _err("fault description size", n, f"<= {MAX_PAYLOAD - _MASKS_HEAD.size} bytes")
        if size + n > MAX_PAYLOAD or len(groups[-1]) == 255:
            groups.append([])
            size = _MASKS_HEAD.size
        groups[-1].append(f)
        size += n
    if len(groups) > 255:
        raise _err("fault list", len(faults), "fits in 255 datagrams")
    return [FaultMasks(revision, i, len(groups), tuple(g)) for i, g in enumerate(groups)]


_SYNC = struct.Struct("<QfI")


@dataclass(frozen=True)
class TimeSync:
    """The host's sim time (header t_ns) at its monotonic clock ``host_mono_ns``; ``rate`` sim
    seconds per wall second (1 real time, 0 paused or lockstep: hold the time until the next sync)."""

    host_mono_ns: int
    rate: float

    def encode(self) -> bytes:
        if not (np.isfinite(self.rate) and self.rate >= 0.0):
            raise _err("rate", self.rate, "a finite number >= 0")
        return _SYNC.pack(self.host_mono_ns, self.rate, 0)

    @classmethod
    def decode(cls, payload: bytes) -> TimeSync:
        r = _Reader(payload, "TIME_SYNC")
        mono, rate, _ = r.unpack(_SYNC)
        r.done()
        if not (np.isfinite(rate) and rate >= 0.0):
            raise _err("TIME_SYNC rate", rate, "a finite number >= 0")
        return cls(mono, float(rate))


_HB = struct.Struct("<IIBBH")


@dataclass(frozen=True)
class Heartbeat:
    """Liveness and identity: a new ``session_id`` means the peer restarted (its sequence restarts)."""

    session_id: int
    uptime_ms: int
    role: int

    def encode(self) -> bytes:
        if int(self.role) not in (0, 1):
            raise _err("role", self.role, "0 host, 1 fpga")
        return _HB.pack(self.session_id & 0xFFFFFFFF, self.uptime_ms & 0xFFFFFFFF, int(self.role), 0, 0)

    @classmethod
    def decode(cls, payload: bytes) -> Heartbeat:
        r = _Reader(payload, "HEARTBEAT")
        sid, up, role, _, _ = r.unpack(_HB)
        r.done()
        if role not in (0, 1):
            raise _err("HEARTBEAT role", role, "0 host, 1 fpga")
        return cls(sid, up, role)


_ACT = struct.Struct("<BBH")


@dataclass(frozen=True)
class ActuatorCapture:
    """PWM pulse widths [us] the FPGA captured per output channel (0 = no pulse) and the measured
    frame period [us] (0 = unknown)."""

    pwm_us: tuple[int, ...]
    period_us: int = 0

    def encode(self) -> bytes:
        if len(self.pwm_us) > 255:
            raise _err("channel count", len(self.pwm_us), "0..255")
        w = np.asarray(self.pwm_us, dtype=np.int64)
        if np.any((w < 0) | (w > 0xFFFF)) or not 0 <= self.period_us <= 0xFFFF:
            raise _err("pwm width", self.pwm_us, "0..65535 us")
        return _ACT.pack(len(w), 0, self.period_us) + w.astype("<u2").tobytes()

    @classmethod
    def decode(cls, payload: bytes) -> ActuatorCapture:
        r = _Reader(payload, "ACTUATOR_CAPTURE")
        n, _, period = r.unpack(_ACT)
        w = np.frombuffer(r.take(2 * n), dtype="<u2")
        r.done()
        return cls(tuple(int(x) for x in w), period)


LINK_COUNTERS = ("rx_datagrams", "rx_ok", "lost", "duplicated", "reordered", "corrupted", "malformed",
                 "restarts", "tx_datagrams", "last_seq")
_STATUS = struct.Struct("<I" + "I" * len(LINK_COUNTERS))


@dataclass(frozen=True)
class LinkStatus:
    """The FPGA's receive counters (as link.stats.LinkStats counts them)."""

    session_id: int
    counters: Mapping[str, int]

    def encode(self) -> bytes:
        return _STATUS.pack(self.session_id & 0xFFFFFFFF,
                            *(int(self.counters.get(k, 0)) & 0xFFFFFFFF for k in LINK_COUNTERS))

    @classmethod
    def decode(cls, payload: bytes) -> LinkStatus:
        r = _Reader(payload, "LINK_STATUS")
        sid, *vals = r.unpack(_STATUS)
        r.done()
        return cls(sid, dict(zip(LINK_COUNTERS, vals, strict=True)))


_RAW = struct.Struct("<BBH")


@dataclass(frozen=True)
class RawTransfer:
    """One bus transfer the FPGA saw, with the bytes before and after its communication faults."""

    bus: int
    direction: int
    data: bytes
    clean_data: bytes
    fault_ids: tuple[str, ...] = ()

    def encode(self) -> bytes:
        if int(self.bus) not in (0, 1, 2, 3) or self.direction not in (0, 1):
            raise _err("bus/direction", (self.bus, self.direction), "bus 0..3, direction 0 to chip / 1 from chip")
        if len(self.data) != len(self.clean_data) or len(self.data) > 0xFFFF:
            raise _err("data/clean_data length", (len(self.data), len(self.clean_data)), "equal, <= 65535")
        out = bytearray(_RAW.pack(int(self.bus), self.direction, len(self.data)))
        out += bytes(self.data) + bytes(self.clean_data) + bytes((len(self.fault_ids),))
        for fid in self.fault_ids:
            out += _pack_str(fid, "fault_id")
        return bytes(out)

    @classmethod
    def decode(cls, payload: bytes) -> RawTransfer:
        r = _Reader(payload, "RAW_TRANSFER")
        bus, direction, n = r.unpack(_RAW)
        if bus > 3 or direction > 1:
            raise _err("RAW_TRANSFER bus/direction", (bus, direction), "bus 0..3, direction 0/1")
        data, clean = r.take(n), r.take(n)
        (k,) = r.take(1)
        ids = tuple(r.string() for _ in range(k))
        r.done()
        return cls(bus, direction, data, clean, ids)


_DECODERS = {
    FrameType.REGISTER_IMAGE: RegisterImage.decode,
    FrameType.FIFO_APPEND: FifoAppend.decode,
    FrameType.UART_TX: UartBytes.decode,
    FrameType.UART_RX: UartBytes.decode,
    FrameType.FAULT_MASKS: FaultMasks.decode,
    FrameType.TIME_SYNC: TimeSync.decode,
    FrameType.HEARTBEAT: Heartbeat.decode,
    FrameType.ACTUATOR_CAPTURE: ActuatorCapture.decode,
    FrameType.LINK_STATUS: LinkStatus.decode,
    FrameType.RAW_TRANSFER: RawTransfer.decode,
}


def decode_payload(frame: Frame) -> object:
    """The typed payload of a frame; raises BridgeError when the payload is malformed."""
    return _DECODERS[FrameType(frame.frame_type)](frame.payload)

