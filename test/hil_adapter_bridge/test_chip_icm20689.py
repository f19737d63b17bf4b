"""ICM-20689 against the byte sequences of PX4's and ArduPilot's drivers (chips.md)."""

import numpy as np
import pytest

from hil_adapter_bridge.buses import SpiBus
from hil_adapter_bridge.chips import Icm20689
from hil_adapter_bridge.errors import BridgeError

G = 9.80665
MS = 1_000_000
PX4_CFG = [(0x1A, 0x47), (0x1B, 0x18), (0x1C, 0x18), (0x1D, 0x08), (0x23, 0x78), (0x37, 0x80), (0x38, 0x01),
           (0x6A, 0x50), (0x6B, 0x01)]
GYRO_SCALE_PX4 = np.radians(2000.0 / 32768.0)     # rad/s per LSB
ACCEL_SCALE = G / 2048.0


class Driver:
    """The register helpers both drivers use: 2-byte read/write frames on one chip select."""

    def __init__(self, bus: SpiBus, cs: int = 0) -> None:
        self.bus, self.cs, self.t = bus, cs, 0

    def xfer(self, mosi: bytes) -> bytes:
        return self.bus.transfer(self.cs, mosi, self.t)

    def read(self, reg: int) -> int:
        return self.xfer(bytes([reg | 0x80, 0]))[1]

    def write(self, reg: int, value: int) -> None:
        assert self.xfer(bytes([reg, value])) == b'\x00\x00'

    def set_clear(self, reg: int, set_bits: int, clear_bits: int = 0) -> None:
        v = self.read(reg)
        new = (v & ~clear_bits & 0xFF) | set_bits
        if new != v:
            self.write(reg, new)


def px4_init(d: Driver) -> None:
    d.write(0x6B, 0x80)                                     # RESET: DEVICE_RESET
    d.t += 100 * MS
    assert d.read(0x75) == 0x98 and d.read(0x6B) == 0x40    # WAIT_FOR_RESET
    d.write(0x6B, 0x01)
    d.write(0x68, 0x03)
    d.write(0x6A, 0x11)
    d.t += 35 * MS
    for reg, val in PX4_CFG:                                # CONFIGURE: set and clear bits, then check
        d.set_clear(reg, val, 0x20 if reg == 0x23 else 0)
    for reg, val in PX4_CFG:
        assert d.read(reg) & val == val, hex(reg)
    d.write(0x23, 0)                                        # FIFOReset
    d.set_clear(0x6A, 0x04, 0x40)
    d.set_clear(0x23, 0x78, 0x80)
    d.set_clear(0x6A, 0x50)


def feed(chip: Icm20689, t0: int, t1: int, gyro, accel, temp=35.0) -> None:
    n = (t1 - t0) // 125_000
    chip.push_samples(t0, np.tile(gyro, (n, 1)), np.tile(accel, (n // 2, 1)), temp)


@pytest.fixture
def px4():
    chip = Icm20689(rotation=0)
    bus = SpiBus(mode=3, clock_hz=8e6)
    bus.attach(0, chip, name='icm20689', target='imu0')
    d = Driver(bus)
    px4_init(d)
    return chip, d


def test_reset_values_and_who_am_i_read_as_the_datasheet_says():
    chip = Icm20689()
    assert chip.spi_transfer(b'\xf5\x00', 0) == b'\x00\x98'
    assert chip.spi_transfer(b'\xeb\x00', 0) == b'\x00\x40'
    assert chip.spi_transfer(b'\x9a\x00\x00\x00\x00', 0) == bytes(5)     # CONFIG..ACCEL_CONFIG2 = 0


def test_px4_init_sequence_is_accepted_and_every_checked_register_reads_back(px4):
    chip, d = px4
    for reg, val in PX4_CFG:
        assert d.read(reg) == val
    assert d.read(0x68) == 0 and chip.fifo == bytearray()


def test_px4_read_loop_gets_ten_records_with_doubled_accel_and_decodes_within_one_lsb(px4):
    chip, d = px4
    gyro = np.array([0.3, -1.2, 2.5])            # rad/s FRD
    accel = np.array([0.4, -0.7, -9.6])          # m/s^2 FRD
    t0 = d.t
    feed(chip, t0, t0 + 20 * MS, gyro, accel)
    for _ in range(8):                           # every 1250 us: count read + burst
        d.t += 1_250_000
        count_frame = d.xfer(b'\xf2\x00\x00')
        count = (count_frame[1] << 8) | count_frame[2]
        assert count == 120
        samples = (count // 12 // 2) * 2
        data = d.xfer(b'\xf4' + bytes(12 * samples))[1:]
        rec = np.frombuffer(data, dtype='>i2').reshape(samples, 6).astype(np.int64)
        # PX4 ProcessAccel: A0 == A1 and A2 == A3
        assert (rec[0, :3] == rec[1, :3]).all() and (rec[2, :3] == rec[3, :3]).all()
        ax, ay, az = rec[1, 0], -rec[1, 1], -rec[1, 2]       # flip y, z to FRD
        gx, gy, gz = rec[0, 3], -rec[0, 4], -rec[0, 5]
        assert np.allclose(np.array([ax, ay, az]) * ACCEL_SCALE, accel, atol=ACCEL_SCALE)
        assert np.allclose(np.array([gx, gy, gz]) * GYRO_SCALE_PX4, gyro, atol=GYRO_SCALE_PX4)
    temp = d.xfer(b'\xc1\x00\x00')
    t_raw = np.frombuffer(temp[1:], dtype='>i2')[0]
    assert abs(t_raw / 326.8 + 25.0 - 35.0) < 1 / 326.8


def test_temperature_register_reads_3268_at_35_degc(px4):
    chip, d = px4
    feed(chip, d.t, d.t + 2 * MS, [0, 0, 0], [0, 0, -G], temp=35.0)
    d.t += MS
    assert d.xfer(b'\xc1\x00\x00')[1:] == (3268).to_bytes(2, 'big')


def test_fifo_overflows_at_512_bytes_and_px4_resets_it(px4):
    chip, d = px4
    feed(chip, d.t, d.t + 10 * MS, [0, 0, 0], [0, 0, -G])
    d.t += 10 * MS                                # 80 records of 12 bytes > 512
    c = d.xfer(b'\xf2\x00\x00')
    assert (c[1] << 8 | c[2]) == 512
    assert d.read(0x3A) & 0x10                   # FIFO_OFLOW_INT
    d.write(0x23, 0)
    d.set_clear(0x6A, 0x04, 0x40)
    c = d.xfer(b'\xf2\x00\x00')
    assert (c[1] << 8 | c[2]) == 0 and d.read(0x6A) == 0x10      # FIFO_RST cleared itself


def test_ardupilot_init_and_14_byte_fifo_records_with_temperature_decode():
    chip = Icm20689()
    bus = SpiBus(mode=3)
    bus.attach(0, chip)
    d = Driver(bus)
    assert d.read(0x75) == 0x98
    user_ctrl = d.read(0x6A)
    d.write(0x6B, 0x80)
    d.t += 100 * MS
    d.write(0x6A, user_ctrl | 0x10)
    d.write(0x6B, 0x03)                          # CLK_ZGYRO
    d.t += 5 * MS
    assert d.read(0x6B) == 0x03
    d.write(0x6C, 0x00)
    d.write(0x23, 0)                             # _fifo_reset
    d.write(0x6A, 0x10)
    d.write(0x6A, 0x14)
    d.write(0x6A, 0x50)
    d.write(0x23, 0xF8)
    d.write(0x1A, 0x40)                          # DLPF 256 Hz no LPF2 (8 kHz) | FIFO_MODE_STOP
    d.write(0x1D, 0x08)                          # ACCEL_FCHOICE_B: 4 kHz accel
    d.write(0x19, 0)
    d.write(0x1B, 0x18)
    d.write(0x1C, 0x18)
    d.write(0x38, 0x01)
    offs = [d.read(r) for r in (0x77, 0x78, 0x7A, 0x7B, 0x7D, 0x7E)]
    for r, v in zip((0x77, 0x78, 0x7A, 0x7B, 0x7D, 0x7E), offs, strict=True):
        d.write(r, v)                            # write the factory values back as checked registers
    gyro, accel = np.array([0.05, 0.1, -0.2]), np.array([1.0, 2.0, -9.0])
    feed(chip, d.t, d.t + 5 * MS, gyro, accel, temp=30.0)
    d.t += 1 * MS
    c = d.xfer(b'\xf2\x00\x00')
    n = ((c[1] << 8) | c[2]) // 14
    assert n == 8
    data = d.xfer(b'\xf4' + bytes(14 * n))[1:]
    rec = np.frombuffer(data, dtype='>i2').reshape(n, 7).astype(np.int64)
    # ArduPilot: accel = (y, x, -z) * scale in its own frame; back to FRD via the chip axes (x, -y, -z)
    a_chip = rec[0, 0:3] * ACCEL_SCALE
    assert np.allclose([a_chip[0], -a_chip[1], -a_chip[2]], accel, atol=ACCEL_SCALE)
    g_chip = rec[0, 4:7] * np.radians(1.0) / 16.4
    assert np.allclose([g_chip[0], -g_chip[1], -g_chip[2]], gyro, rtol=2e-3, atol=np.radians(1) / 16.4)
    t_reg = int.from_bytes(d.xfer(b'\xc1\x00\x00')[1:], 'big', signed=True)
    assert abs(rec[0, 3] - t_reg) < 400          # ArduPilot _check_raw_temp
    assert offs == [d.read(r) for r in (0x77, 0x78, 0x7A, 0x7B, 0x7D, 0x7E)]


def test_full_scale_setting_changes_the_lsb_scale():
    chip = Icm20689()
    chip.spi_transfer(b'\x6b\x01', 0)
    chip.push_samples(0, np.tile([1.0, 0, 0], (16, 1)), np.tile([G, 0, 0], (8, 1)), 25.0)
    t = 0
    for fs, lsb_g, lsb_dps in ((0, 16384, 131.072), (3, 2048, 16.384)):
        chip.spi_transfer(bytes([0x1C, fs << 3]), t)
        chip.spi_transfer(bytes([0x1B, fs << 3]), t)
        t += 250_000
        raw = np.frombuffer(chip.spi_transfer(b'\xbb' + bytes(14), t)[1:], dtype='>i2')
        assert raw[0] == lsb_g
        assert abs(raw[4] - np.degrees(1.0) * lsb_dps) <= 0.5


def test_board_rotation_yaw_90_puts_body_x_on_chip_minus_y():
    chip = Icm20689(rotation=2)                  # body = Rz(90) sensor -> sensor = Rz(-90) body
    chip.spi_transfer(b'\x6b\x01', 0)
    chip.push_samples(0, np.zeros((8, 3)), np.tile([G, 0, 0], (4, 1)), 25.0)
    raw = np.frombuffer(chip.spi_transfer(b'\xbb' + bytes(6), 500_000)[1:], dtype='>i2')
    # sensor FRD = (0, -1, 0) g; chip axes flip y: (0, +1, 0) g
    assert list(raw) == [0, 16384, 0]                    # +-2 g at reset


def test_sleeping_chip_does_not_sample():
    chip = Icm20689()
    chip.spi_transfer(b'\x6a\x40', 0)
    chip.spi_transfer(b'\x23\x78', 0)
    chip.push_samples(0, np.ones((80, 3)), np.ones((40, 3)), 25.0)
    assert chip.spi_transfer(b'\xf2\x00\x00', 5 * MS) == b'\x00\x00\x00'


def test_a_written_accel_offset_shifts_the_output_by_the_offset_step():
    chip = Icm20689(factory_accel_offset=(0, 0, 0))
    chip.spi_transfer(b'\x6b\x01', 0)
    chip.push_samples(0, np.zeros((8, 3)), np.zeros((4, 3)), 25.0)
    chip.spi_transfer(bytes([0x77, 0x03, 0xE8]), 0)      # +500 steps in bits 15:1 -> 0.49 g
    raw = np.frombuffer(chip.spi_transfer(b'\xbb\x00\x00', 500_000)[1:], dtype='>i2')
    assert raw[0] == round(500 * 0.98e-3 * 16384)        # +-2 g at reset: 16384 LSB/g


def test_time_going_backwards_is_refused():
    chip = Icm20689()
    chip.spi_transfer(b'\xf5\x00', 10)
    with pytest.raises(BridgeError, match='time went backwards'):
        chip.spi_transfer(b'\xf5\x00', 5)


def test_bad_factory_offset_is_refused_with_the_range():
    with pytest.raises(BridgeError, match='signed 15-bit'):
        Icm20689(factory_accel_offset=(0, 0, 20000))


def _gyro_x_raw(chip: Icm20689, t_ns: int) -> int:
    return int(np.frombuffer(chip.spi_transfer(b'\xc3\x00\x00', t_ns)[1:], dtype='>i2')[0])


def test_a_re_sent_batch_replaces_the_samples_from_its_start_on():
    chip = Icm20689()
    chip.spi_transfer(b'\x6b\x01\x00\x00', 0)
    lsb = np.degrees(1.0) * 131.072                       # +-250 dps at reset, LSB per rad/s
    chip.push_samples(0, np.tile([0.1, 0, 0], (8, 1)), np.zeros((4, 3)), 25.0)
    chip.push_samples(500_000, np.tile([0.2, 0, 0], (8, 1)), np.zeros((4, 3)), 25.0)   # overlaps 0.5..1 ms
    assert _gyro_x_raw(chip, 375_000) == round(0.1 * lsb)
    assert _gyro_x_raw(chip, 625_000) == round(0.2 * lsb)
    assert _gyro_x_raw(chip, 1_250_000) == round(0.2 * lsb)   # zero-order hold after the last sample


def test_non_finite_samples_are_refused_and_leave_the_queue_unchanged():
    chip = Icm20689()
    chip.spi_transfer(b'\x6b\x01\x00\x00', 0)
    chip.push_samples(0, np.tile([0.1, 0, 0], (8, 1)), np.zeros((4, 3)), 25.0)
    bad_accel = np.zeros((4, 3))
    bad_accel[2, 1] = np.nan
    with pytest.raises(BridgeError, match='accel_frd_mps2: samples must be finite'):
        chip.push_samples(500_000, np.tile([0.9, 0, 0], (8, 1)), bad_accel, 25.0)
    with pytest.raises(BridgeError, match='gyro_frd_radps: samples must be finite'):
        chip.push_samples(500_000, np.full((8, 3), np.inf), np.zeros((4, 3)), 25.0)
    with pytest.raises(BridgeError, match='temp_degc: samples must be finite'):
        chip.push_samples(500_000, np.zeros((8, 3)), np.zeros((4, 3)), np.nan)
    assert _gyro_x_raw(chip, 750_000) == round(0.1 * np.degrees(1.0) * 131.072)


def test_a_batch_longer_than_the_sample_queue_is_kept_whole():
    chip = Icm20689()
    chip.spi_transfer(b'\x6b\x01\x00\x00', 0)
    gyro = np.zeros((5000, 3))
    gyro[:, 0] = np.arange(5000) * 1e-4
    chip.push_samples(0, gyro, np.zeros((2500, 3)), 25.0)
    lsb = np.degrees(1.0) * 131.072
    for k in (10, 1234, 4999):
        assert _gyro_x_raw(chip, k * 125_000) == round(gyro[k, 0] * lsb)
