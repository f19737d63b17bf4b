"""IST8310 on the I2C bus against PX4's and ArduPilot's driver sequences (chips.md)."""

import numpy as np
import pytest

from hil_adapter_bridge.buses import I2cBus
from hil_adapter_bridge.chips import Ist8310
from hil_adapter_bridge.chips.ist8310 import LSB_PER_GAUSS_16BIT
from hil_adapter_bridge.errors import BridgeError

MS = 1_000_000
FIELD_FRD_T = np.array([21.5e-6, -1.8e-6, 43.2e-6])
PX4_CFG = [(0x0B, 0x00, 0x01), (0x0D, 0x70, 0x00), (0x41, 0x24, 0x1B), (0x42, 0xC0, 0x00)]   # reg, set, clear


@pytest.fixture
def bus():
    chip = Ist8310()
    chip.push_sample(0, FIELD_FRD_T, 30.0)
    b = I2cBus(400e3)
    b.attach(0x0E, chip, name='ist8310', target='mag0')
    return b, chip


def reg_read(b: I2cBus, reg: int, t: int, n: int = 1) -> bytes:
    r = b.write_read(0x0E, bytes([reg]), n, t)
    assert r.ack
    return r.data


def test_wrong_address_is_nacked(bus):
    b, _ = bus
    assert not b.write_read(0x0C, b'\x00', 1, 0).ack
    assert b.read(0x0C, 2, 0).data == b'\xff\xff'


def test_px4_reset_configure_and_measure_cycle_decodes_within_one_lsb(bus):
    b, chip = bus
    t = 0
    assert reg_read(b, 0x00, t) == b'\x10'
    assert b.write(0x0E, b'\x0b\x01', t).ack                    # CNTL2 SRST
    t += 50 * MS
    assert reg_read(b, 0x00, t) == b'\x10' and reg_read(b, 0x0B, t)[0] & 0x01 == 0
    t += 10 * MS
    for reg, set_bits, clear_bits in PX4_CFG:
        v = reg_read(b, reg, t)[0]
        new = (v & ~clear_bits & 0xFF) | set_bits
        if new != v:
            assert b.write(0x0E, bytes([reg, new]), t).ack
    for reg, set_bits, clear_bits in PX4_CFG:
        v = reg_read(b, reg, t)[0]
        assert v & set_bits == set_bits and v & clear_bits == 0
    t += 20 * MS
    b.write(0x0E, b'\x0a\x01', t)                              # CNTL1 single measurement
    for _ in range(5):
        t += 20 * MS
        buf = reg_read(b, 0x02, t, 7)
        assert buf[0] & 0x01                                   # DRDY
        x, y, z = np.frombuffer(buf[1:], dtype='<i2').astype(np.int64)
        z = -z                                                 # sensor +z up -> FRD
        gauss = np.array([x, y, z]) / LSB_PER_GAUSS_16BIT
        assert np.allclose(gauss * 1e-4, FIELD_FRD_T, atol=1e-4 / LSB_PER_GAUSS_16BIT)
        assert reg_read(b, 0x02, t)[0] & 0x01 == 0            # reading the data cleared DRDY
        b.write(0x0E, b'\x0a\x01', t)


def test_ardupilot_sequence_reads_14_bit_data_at_0_3_ut_per_lsb(bus):
    b, chip = bus
    t = 0
    assert reg_read(b, 0x00, t) == b'\x10'
    b.write(0x0E, b'\x0b\x01', t)
    t += 10 * MS
    assert reg_read(b, 0x0B, t)[0] & 0x01 == 0
    b.write(0x0E, bytes([0x41, 0x24]), t)
    b.write(0x0E, bytes([0x42, 0xC0]), t)
    b.write(0x0E, b'\x0a\x01', t)
    t += 10 * MS
    x, y, z = np.frombuffer(reg_read(b, 0x03, t, 6), dtype='<i2').astype(np.int64)
    assert abs(x) <= 5334 and abs(y) <= 5334 and abs(z) <= 8334
    field_mgauss = np.array([x, y, -z]) * 3.0
    assert np.allclose(field_mgauss * 1e-7, FIELD_FRD_T, atol=3e-7)


def test_data_is_not_ready_before_the_conversion_time(bus):
    b, chip = bus
    b.write(0x0E, bytes([0x41, 0x24]), 0)
    assert chip.conversion_time_ns == 450_000 + 16 * 347_000    # about 6 ms at 16x averaging
    b.write(0x0E, b'\x0a\x01', 0)
    assert reg_read(b, 0x02, 5 * MS)[0] & 0x01 == 0
    assert reg_read(b, 0x02, 7 * MS)[0] & 0x01 == 1


def test_unread_result_sets_data_overrun(bus):
    b, _ = bus
    b.write(0x0E, b'\x0a\x01', 0)
    b.write(0x0E, b'\x0a\x01', 10 * MS)
    assert reg_read(b, 0x02, 20 * MS)[0] == 0x03


def test_soft_reset_restores_the_14_bit_scale(bus):
    b, chip = bus
    b.write(0x0E, bytes([0x0D, 0x70]), 0)
    assert np.allclose(chip.lsb_per_ut(), 13.2)
    b.write(0x0E, b'\x0b\x01', 0)
    assert np.allclose(chip.lsb_per_ut(), 1 / 0.3) and reg_read(b, 0x0D, 0) == b'\x00'


def test_fields_beyond_full_scale_saturate():
    chip = Ist8310()
    chip.push_sample(0, [5e-3, 0.0, 0.0], 25.0)
    chip.i2c_write(b'\x0a\x01', 0)
    chip.i2c_write(b'\x03', 10 * MS)
    x = int.from_bytes(chip.i2c_read(2, 10 * MS), 'little', signed=True)
    assert x == round(1600 / 0.3)


def test_bad_sample_shape_is_refused():
    with pytest.raises(BridgeError, match='mag_frd_t'):
        Ist8310().push_sample([0, 1], np.zeros((3, 3)))
