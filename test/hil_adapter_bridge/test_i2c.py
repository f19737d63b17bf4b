"""I2C bus (buses/i2c.py): addressing, ACK/NACK, repeated start, bus timing, a busy chip, and the faults on
SDA as the master sees them (the ACK slots)."""

from __future__ import annotations

import pytest

from hil_adapter_bridge.buses import BusFaultInjector, I2cBus
from hil_adapter_bridge.chips import Ist8310
from hil_adapter_bridge.errors import BridgeError

MS = 1_000_000
BYTE_NS_400K = 22_500  # 9 clocks (8 bits + ACK) at 400 kHz


class RegisterChip:
    """A stand-in I2C chip: a register pointer and a register file; logs what reached it and when."""

    def __init__(self, accept: int | None = None) -> None:
        self.regs = bytearray(range(256))
        self.ptr = 0
        self.writes: list[tuple[bytes, int]] = []
        self.reads: list[tuple[int, int]] = []
        self.accept = accept  # how many bytes it takes per write (None: all); 0 = busy

    def i2c_write(self, data: bytes, t_ns: int) -> int:
        self.writes.append((bytes(data), t_ns))
        n = len(data) if self.accept is None else min(self.accept, len(data))
        if n:
            self.ptr = data[0]
            for i, b in enumerate(data[1:n]):
                self.regs[(self.ptr + i) & 0xFF] = b
        return n

    def i2c_read(self, n: int, t_ns: int) -> bytes:
        self.reads.append((n, t_ns))
        out = bytes(self.regs[(self.ptr + i) & 0xFF] for i in range(n))
        self.ptr = (self.ptr + n) & 0xFF
        return out


def bus_with(chip: object, address: int = 0x1E, **kw: object) -> I2cBus:
    bus = I2cBus(**kw)  # type: ignore[arg-type]
    bus.attach(address, chip, name="reg", target="dev0")
    return bus


def test_register_write_then_read_back_with_a_repeated_start() -> None:
    chip = RegisterChip()
    bus = bus_with(chip)
    w = bus.write(0x1E, b"\x10\xaa\xbb", 0)
    assert (w.ack, w.acked_bytes) == (True, 3)
    r = bus.write_read(0x1E, b"\x10", 2, 1 * MS)
    assert r.ack and r.data == b"\xaa\xbb" and r.acked_bytes == 2
    assert bus.addresses == [0x1E]


def test_an_absent_address_is_nacked_and_reads_the_idle_line() -> None:
    chip = RegisterChip()
    bus = bus_with(chip)
    assert not bus.write(0x1F, b"\x00", 0).ack
    r = bus.read(0x1F, 3, 1 * MS)
    assert not r.ack and r.data == b"\xff\xff\xff"  # SDA pulled up: nobody drives it
    assert bus.write_read(0x1F, b"\x00", 2, 2 * MS).data == b"\xff\xff"
    assert chip.writes == [] and chip.reads == []


def test_transactions_queue_on_the_bus_and_the_read_follows_the_write_phase() -> None:
    chip = RegisterChip()
    bus = bus_with(chip, clock_hz=400e3)
    assert bus.byte_time_ns() == BYTE_NS_400K
    bus.write_read(0x1E, b"\x00", 6, 1000)  # address + 1 byte, then address + 6 bytes
    assert chip.writes[0][1] == 1000
    assert chip.reads[0] == (6, 1000 + 2 * BYTE_NS_400K)
    assert bus.free_ns == 1000 + (2 + 7) * BYTE_NS_400K
    # requested while the bus is busy: starts when it is free
    bus.write(0x1E, b"\x05", 1001)
    assert chip.writes[1][1] == 1000 + 9 * BYTE_NS_400K


def test_a_busy_chip_nacks_its_address_and_a_partial_write_reports_the_bytes_taken() -> None:
    busy = RegisterChip(accept=0)  # e.g. an MS5611 during its reset
    assert not bus_with(busy).write(0x1E, b"\x1e", 0).ack
    partial = RegisterChip(accept=2)
    r = bus_with(partial).write(0x1E, b"\x10\x01\x02\x03", 0)
    assert (r.ack, r.acked_bytes) == (False, 2)


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(BridgeError, match="clock_hz"):
        I2cBus(clock_hz=0.0)
    with pytest.raises(BridgeError, match=r"0x7f outside 0x08\.\.0x77"):
        I2cBus().attach(0x7F, RegisterChip())
    with pytest.raises(BridgeError, match="lacks i2c_write/i2c_read"):
        I2cBus().attach(0x1E, object())


def test_a_real_chip_answers_its_who_am_i() -> None:
    bus = I2cBus()
    bus.attach(0x0E, Ist8310(), name="ist8310", target="mag0")
    assert bus.write_read(0x0E, b"\x00", 1, 0).data == b"\x10"  # IST8310 WAI register


# --------------------------------------------------------------------------------------- SDA faults
SDA = 3  # the line number of SDA in a communication fault's params


def sda_fault(mode: str, target: str, onset_s: float = 0.0, **params: object) -> object:
    fault_mod = pytest.importorskip("hil_faults.models.fault", reason="hil_faults not importable")
    return fault_mod.FaultCase(fault_id=f"{mode}-sda", target=target, layer="communication", mode=mode,
                               params={"line": SDA, **params}, onset_s=onset_s, duration_s=0.0, seed=11)


def test_open_sda_loses_the_ack_and_the_master_gets_no_data() -> None:
    chip = Ist8310()
    inj = BusFaultInjector([sda_fault("open", "mag0", onset_s=1.0)])
    bus = I2cBus(injector=inj)
    bus.attach(0x0E, chip, name="ist8310", target="mag0")
    assert bus.write_read(0x0E, b"\x00", 1, 0).data == b"\x10"
    r = bus.write_read(0x0E, b"\x00", 1, 1100 * MS)
    assert not r.ack
    rec = inj.records[-1]  # the write phase: address ACK slot + one byte ACK slot
    assert rec.data == b"\x00\x00" and rec.clean_data == b"\xff\xff" and rec.fault_mask == b"\xff\xff"


def test_short_sda_reads_ones_in_the_data_bytes() -> None:
    chip = Ist8310()
    inj = BusFaultInjector([sda_fault("short", "mag0", byte_count=1)])
    bus = I2cBus(injector=inj)
    bus.attach(0x0E, chip, target="mag0")
    r = bus.write_read(0x0E, b"\x00", 2, 0)
    assert r.ack and r.data == b"\xff\x00"


def test_a_write_stops_after_the_first_byte_whose_ack_was_lost() -> None:
    chip = RegisterChip()
    # open SDA on the third ACK slot only: address, data byte 0 ACKed, data byte 1's ACK lost
    inj = BusFaultInjector([sda_fault("open", "dev0", byte_offset=2, byte_count=1)])
    bus = I2cBus(injector=inj)
    bus.attach(0x1E, chip, target="dev0")
    r = bus.write(0x1E, b"\x10\x01\x02\x03", 0)
    assert (r.ack, r.acked_bytes) == (False, 1)
    assert chip.writes[0][0] == b"\x10\x01"  # the chip took the byte, the master saw no ACK and stopped
