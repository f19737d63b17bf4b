"""MS5611: datasheet vectors, CRC4, PROM, conversions, and PX4 (SPI) / ArduPilot (I2C) cycles."""

import numpy as np
import pytest

from hil_adapter_bridge.buses import I2cBus, SpiBus
from hil_adapter_bridge.chips import Ms5611, compensate, crc4, inverse_compensation, make_prom
from hil_adapter_bridge.errors import BridgeError

MS = 1_000_000
C = (40127, 36924, 23317, 23282, 33464, 28312)


@pytest.mark.parametrize('d2, temp, p', [(8569150, 2007, 100009), (8000000, -62, 95989), (7000000, -4431, 85693)])
def test_compensation_reproduces_the_datasheet_vectors(d2, temp, p):
    assert compensate(9085466, d2, C) == (p, temp)


def test_crc4_of_the_reference_prom_is_8():
    prom = [0xFFFF, *C, 0x0008]
    assert crc4(prom) == 8
    assert make_prom(C) == prom


def test_a_flipped_prom_bit_breaks_the_crc():
    prom = make_prom(C)
    for word in range(1, 7):
        for bit in range(16):
            bad = list(prom)
            bad[word] ^= 1 << bit
            assert crc4(bad) != prom[7] & 0xF


@pytest.mark.parametrize('p_pa, t_degc', [(101325.0, 25.0), (100009.4, 20.07), (95989.0, -0.62),
                                          (85693.0, -44.31), (30000.0, 60.0), (109000.2, 10.0)])
def test_inverse_compensation_gives_back_the_true_values(p_pa, t_degc):
    d1, d2 = inverse_compensation(p_pa, t_degc, C)
    p, temp = compensate(d1, d2, C)
    assert p == round(p_pa)
    assert abs(temp - round(t_degc * 100)) <= 1


def test_random_inverse_is_exact_in_pressure_and_within_one_lsb_in_temperature():
    rng = np.random.default_rng(7)
    for p_pa, t_degc in zip(rng.uniform(1e4, 1.2e5, 300), rng.uniform(-40, 85, 300), strict=True):
        p, temp = compensate(*inverse_compensation(p_pa, t_degc, C), C)
        assert p == round(p_pa) and abs(temp - round(t_degc * 100)) <= 1


def ardupilot_float_math(d1: int, d2: int) -> tuple[float, float]:
    """ArduPilot's AP_Baro_MS5611 _calculate_5611 in float."""
    c1, c2, c3, c4, c5, c6 = C
    dt = d2 - c5 * 256.0
    temp = 2000 + dt * c6 / 8388608
    off = c2 * 65536.0 + (c4 * dt) / 128
    sens = c1 * 32768.0 + (c3 * dt) / 256
    if temp < 2000:
        t2 = dt * dt / 2147483648.0
        aux = (temp - 2000) ** 2
        off2, sens2 = 2.5 * aux, 1.25 * aux
        if temp < -1500:
            off2 += 7 * (temp + 1500) ** 2
            sens2 += 5.5 * (temp + 1500) ** 2
        temp, off, sens = temp - t2, off - off2, sens - sens2
    return (d1 * sens / 2097152 - off) / 32768, temp * 0.01


def spi_cmd(bus: SpiBus, cmd: int, n: int, t: int) -> bytes:
    return bus.transfer(0, bytes([cmd]) + bytes(n), t)[1:]


def test_px4_spi_cycle_d2_then_three_d1_at_osr_1024_returns_the_true_pressure():
    chip = Ms5611(C)
    bus = SpiBus(mode=3, clock_hz=20e6)
    bus.attach(0, chip, name='ms5611', target='baro0')
    chip.push_sample(0, 100480.0, 18.25)
    t = 0
    spi_cmd(bus, 0x1E, 0, t)
    t += 10 * MS
    prom = [int.from_bytes(spi_cmd(bus, 0xA0 + 2 * i, 2, t), 'big') for i in range(8)]
    assert crc4(prom) == prom[7] & 0xF and prom[1:7] == list(C)
    d2 = None
    for cycle in range(8):
        cmd = 0x54 if cycle % 4 == 0 else 0x44
        spi_cmd(bus, cmd, 0, t)
        t += 2_500_000                                   # > 2.28 ms for OSR 1024
        raw = int.from_bytes(spi_cmd(bus, 0x00, 3, t), 'big')
        assert raw != 0
        if cmd == 0x54:
            d2 = raw
        else:
            p, temp = compensate(raw, d2, C)
            assert (p, temp) == (100480, 1825)
            pf, tf = ardupilot_float_math(raw, d2)
            assert abs(pf - 100480.0) <= 1.0 and abs(tf - 18.25) <= 0.011


def test_ardupilot_i2c_prom_and_osr_4096_conversions():
    chip = Ms5611(C, address=0x77)
    bus = I2cBus(400e3)
    bus.attach(0x77, chip, name='ms5611', target='baro0')
    chip.push_sample(0, 90000.0, -20.0)
    assert bus.write(0x77, b'\x1e', 0).ack
    assert not bus.write(0x77, b'\xa2', MS).ack          # busy during the 2.8 ms reset
    t = 5 * MS
    prom = [int.from_bytes(bus.write_read(0x77, bytes([0xA0 + 2 * i]), 2, t).data, 'big') for i in range(8)]
    assert crc4(prom) == prom[7] & 0xF
    bus.write(0x77, b'\x58', t)
    t += 10 * MS
    d2 = int.from_bytes(bus.write_read(0x77, b'\x00', 3, t).data, 'big')
    bus.write(0x77, b'\x48', t)
    t += 10 * MS
    d1 = int.from_bytes(bus.write_read(0x77, b'\x00', 3, t).data, 'big')
    assert compensate(d1, d2, C) == (90000, -2000)
    pf, tf = ardupilot_float_math(d1, d2)
    assert abs(pf - 90000.0) <= 1.0 and abs(tf + 20.0) <= 0.011


def test_adc_read_before_the_conversion_ends_or_twice_returns_zero():
    chip = Ms5611(C)
    chip.push_sample(0, 101325.0, 25.0)
    chip.spi_transfer(b'\x48', 0)
    assert chip.spi_transfer(b'\x00\x00\x00\x00', 5 * MS)[1:] == bytes(3)     # 9.04 ms at OSR 4096
    chip.spi_transfer(b'\x48', 6 * MS)
    assert chip.spi_transfer(b'\x00\x00\x00\x00', 16 * MS)[1:] != bytes(3)
    assert chip.spi_transfer(b'\x00\x00\x00\x00', 17 * MS)[1:] == bytes(3)


@pytest.mark.parametrize('osr, cmd, t_ms', [(256, 0x40, 0.60), (512, 0x42, 1.17), (1024, 0x44, 2.28),
                                            (2048, 0x46, 4.54), (4096, 0x48, 9.04)])
def test_conversion_time_per_osr(osr, cmd, t_ms):
    chip = Ms5611(C)
    chip.spi_transfer(bytes([cmd]), 0)
    assert chip.spi_transfer(b'\x00\x00\x00\x00', int(t_ms * MS) - 1000)[1:] == bytes(3)
    chip.spi_transfer(bytes([cmd]), 20 * MS)
    assert chip.spi_transfer(b'\x00\x00\x00\x00', 20 * MS + int(t_ms * MS))[1:] != bytes(3)


def test_bad_configuration_is_refused_with_the_allowed_values():
    with pytest.raises(BridgeError, match='0x76 or 0x77'):
        Ms5611(address=0x70)
    with pytest.raises(BridgeError, match='six unsigned 16-bit'):
        make_prom((1, 2, 3))
