"""Communication faults on the wire: each changes exactly the bits it should, and a PX4-style
driver check (register read-back, FIFO accel pattern, PROM CRC, UBX checksum, I2C ACK) sees it."""

from io import BytesIO

import numpy as np
import pytest
from pyubx2 import UBXReader

from hil_adapter_bridge.buses import BusFaultInjector, SpiBus, UartLink, ber_from_noise
from hil_adapter_bridge.buses.spi import shift_one_bit
from hil_adapter_bridge.buses.uart import uart_resample
from hil_adapter_bridge.chips import Icm20689, Ms5611, UbloxM8n, UbxParser, crc4
from hil_adapter_bridge.errors import BridgeError

fault_mod = pytest.importorskip('hil_faults.models.fault', reason='hil_faults not importable')
FaultCase = fault_mod.FaultCase
LINE = {'miso': 1, 'mosi': 2, 'sda': 3, 'tx': 4, 'rx': 5}
MS = 1_000_000
G = 9.80665


def fault(mode: str, line: str, target: str, onset_s: float = 0.0, duration_s: float = 0.0, **params) -> FaultCase:
    return FaultCase(fault_id=f'{mode}-{line}', target=target, layer='communication', mode=mode,
                     params={'line': LINE[line], **params}, onset_s=onset_s, duration_s=duration_s, seed=11)


def imu_bus(faults=()):
    chip = Icm20689()
    inj = BusFaultInjector(faults)
    bus = SpiBus(mode=3, injector=inj)
    bus.attach(0, chip, name='icm20689', target='imu0')
    return chip, bus, inj


def test_open_miso_reads_zeros_and_px4_register_check_fails():
    chip, bus, inj = imu_bus([fault('open', 'miso', 'imu0', onset_s=0.5)])
    bus.transfer(0, b'\x1a\x47', 0)
    assert bus.transfer(0, b'\x9a\x00', 1 * MS)[1] == 0x47             # before onset: clean
    miso = bus.transfer(0, b'\x9a\x00', 600 * MS)
    assert miso == b'\x00\x00'
    assert (miso[1] & 0x47) != 0x47                                    # PX4 RegisterCheck -> reset
    rec = inj.records[-1]
    assert rec.clean_data == b'\x00\x47' and rec.data == b'\x00\x00' and rec.fault_mask == b'\x00\x47'
    assert rec.fault_ids == ('open-miso',) and rec.bus == 'spi' and rec.chip == 'icm20689'


def test_short_miso_reads_ones_and_who_am_i_check_fails():
    chip, bus, inj = imu_bus([fault('short', 'miso', 'imu0', byte_offset=1)])
    miso = bus.transfer(0, b'\xf5\x00', 0)
    assert miso == b'\x00\xff'
    assert inj.records[-1].fault_mask == bytes([0x00, 0xFF ^ 0x98])


def test_a_fault_on_another_target_or_line_leaves_the_transfer_clean():
    chip, bus, inj = imu_bus([fault('short', 'miso', 'baro0'), fault('short', 'sda', 'imu0')])
    assert bus.transfer(0, b'\xf5\x00', 0) == b'\x00\x98'
    assert inj.records == []


def test_bit_mask_and_byte_window_select_exactly_those_bits():
    chip, bus, inj = imu_bus([fault('short', 'miso', 'imu0', byte_offset=2, byte_count=3, bit_mask=0x81)])
    clean = bytes(16)
    miso = bus.transfer(0, b'\xbb' + bytes(15), 0)                 # sleeping chip: data regs read 0
    expect = bytearray(clean)
    for i in range(2, 5):
        expect[i] |= 0x81
    assert miso == bytes(expect)


def test_noise_flips_bits_at_the_configured_rate_within_a_binomial_bound():
    ber = 0.02
    chip, bus, inj = imu_bus([fault('noise', 'miso', 'imu0', ber=ber, byte_offset=1)])
    flips = 0
    n_bits = 0
    for k in range(200):
        miso = bus.transfer(0, b'\xf4' + bytes(120), k * MS)        # empty FIFO reads 0xFF
        flips += int(np.unpackbits(np.frombuffer(miso[1:], np.uint8) ^ 0xFF).sum())
        n_bits += 120 * 8
        assert miso[0] == 0                                          # byte 0 outside the window
    mean, sd = n_bits * ber, np.sqrt(n_bits * ber * (1 - ber))
    assert abs(flips - mean) < 5 * sd
    assert all(r.fault_ids == ('noise-miso',) for r in inj.records)


def test_noise_is_a_pure_function_of_seed_and_time():
    a = imu_bus([fault('noise', 'miso', 'imu0', ber=0.1)])[1].transfer(0, b'\xf4' + bytes(64), 5 * MS)
    b = imu_bus([fault('noise', 'miso', 'imu0', ber=0.1)])[1].transfer(0, b'\xf4' + bytes(64), 5 * MS)
    assert a == b


def test_fifo_noise_breaks_the_accel_duplicate_pattern_px4_checks():
    chip, bus, _ = imu_bus([fault('noise', 'miso', 'imu0', ber=0.05, onset_s=0.05)])
    for reg, v in ((0x6B, 0x01), (0x1A, 0x47), (0x1B, 0x18), (0x1C, 0x18), (0x1D, 0x08), (0x23, 0x78),
                   (0x6A, 0x54)):
        bus.transfer(0, bytes([reg, v]), 0)
    rng = np.random.default_rng(3)
    chip.push_samples(0, rng.normal(0, 0.5, (800, 3)), rng.normal([0, 0, -G], 0.5, (400, 3)), 30.0)
    detected = []
    t = 0
    for _ in range(70):
        t += 1_250_000
        bus.transfer(0, b'\xf2\x00\x00', t)
        data = bus.transfer(0, b'\xf4' + bytes(120), t)[1:]
        rec = np.frombuffer(data, '>i2').reshape(10, 6)
        ok = (rec[0, :3] == rec[1, :3]).all() and (rec[2, :3] == rec[3, :3]).all() or \
            (rec[1, :3] == rec[2, :3]).all()
        detected.append(not ok)
    assert not any(detected[:35])                                      # clean before onset (50 ms)
    assert sum(detected[45:]) >= 20


def test_prom_read_noise_is_caught_by_the_crc4():
    chip = Ms5611()
    inj = BusFaultInjector([fault('noise', 'miso', 'baro0', ber=0.05, byte_offset=1)])
    bus = SpiBus(mode=0, injector=inj)
    bus.attach(1, chip, name='ms5611', target='baro0')
    caught = 0
    for trial in range(40):
        t = trial * 10 * MS
        prom = [int.from_bytes(bus.transfer(1, bytes([0xA0 + 2 * i, 0, 0]), t + i * 1000)[1:], 'big')
                for i in range(8)]
        if prom != chip.prom:
            caught += crc4(prom) != prom[7] & 0xF
    assert caught >= 30                   # a 4-bit CRC misses about 1 in 16 corrupted PROMs


def test_tx_noise_is_caught_by_the_ubx_checksum():
    chip = UbloxM8n(baud=115200)
    chip.out_proto = 0x01
    chip.rates[(0x01, 0x07)] = 1
    chip.meas_rate_ms = 100
    inj = BusFaultInjector([fault('noise', 'tx', 'gnss0', ber=0.002)])
    link = UartLink(chip, host_baud=115200, injector=inj, target='gnss0')
    parser = UbxParser()
    good = len(parser.feed(link.host_read(5_000 * MS)))
    assert parser.bad_checksum > 0
    assert good + parser.bad_checksum <= 51
    faulted = b''.join(r.data for r in inj.records)
    n_valid = sum(1 for _, p in UBXReader(BytesIO(faulted), protfilter=2, quitonerror=0) if p is not None)
    assert n_valid <= good


def test_a_custom_fault_callable_replaces_hil_faults():
    calls = []

    def stuck_low_bit(data, faults, t_ns, line, target=None):
        calls.append((line, target))
        if line != 'miso':
            return data, np.zeros_like(data), []
        out = data & 0xFE
        return out, out ^ data, ['lsb']

    chip = Icm20689()
    inj = BusFaultInjector(faults=['any'], apply_fn=stuck_low_bit)
    bus = SpiBus(injector=inj)
    bus.attach(0, chip, target='imu0')
    assert bus.transfer(0, b'\x6b\x41', 0) == b'\x00\x00'
    assert bus.transfer(0, b'\xeb\x00', 0) == b'\x00\x40'            # 0x41 & 0xFE
    assert set(calls) == {('miso', 'imu0')}          # an all-lines fault acts on the chip's output line


def test_a_fault_that_names_mosi_corrupts_what_the_chip_receives():
    chip, bus, inj = imu_bus([fault('short', 'mosi', 'imu0', byte_offset=1, bit_mask=0x01)])
    bus.transfer(0, b'\x1a\x46', 0)                  # CONFIG = 0x46 arrives as 0x47
    assert chip.regs[0x1A] == 0x47
    assert inj.records[-1].direction == 0 and inj.records[-1].clean_data == b'\x1a\x46'


def test_spi_mode_1_against_a_mode_3_chip_shifts_every_bit():
    chip = Icm20689()
    bus = SpiBus(mode=1)
    bus.attach(0, chip)
    assert shift_one_bit(b'\x98') == b'\x4c'
    # the chip sees 0xF5 >> 1 = 0x7A (a write to 0x7A), the master reads MISO delayed by one bit
    assert bus.transfer(0, b'\xf5\x00', 0) == b'\x00\x00'
    assert chip.regs[0x7A] == 0x80                                    # F5 00 >> 1 = 7A 80: a write


def test_electrical_model_gives_the_gaussian_tail_against_the_thresholds():
    assert ber_from_noise(0.0) == 0.0
    b = ber_from_noise([0.2, 0.4, 0.8, 1.6])
    assert np.all(np.diff(b) > 0)
    # lvcmos33: low level errs above 0.8 V (band) / 2.0 V (full); high level below 2.0 / 0.8 V
    from math import erfc, sqrt
    q = lambda x: 0.5 * erfc(x / sqrt(2))                              # noqa: E731
    s = 0.5
    p_hi = q(2.5 / s) + 0.5 * (q(1.3 / s) - q(2.5 / s))
    p_lo = q(2.0 / s) + 0.5 * (q(0.8 / s) - q(2.0 / s))
    assert ber_from_noise(s) == pytest.approx(0.5 * (p_hi + p_lo), rel=1e-12)
    with pytest.raises(BridgeError, match='unknown logic family'):
        ber_from_noise(0.1, family='ecl')


def test_uart_wrong_baud_garbles_and_small_mismatch_still_decodes():
    data = bytes(range(256))
    assert uart_resample(data, 115200, 115200 * 1.02) == data
    assert uart_resample(data, 9600, 115200) != data
    assert uart_resample(data, 115200, 9600) != data


def _random_fault(rng: np.random.Generator, i: int) -> FaultCase:
    """A valid communication fault with a random mode, selection, line, window and profile."""
    mode = ('noise', 'open', 'short')[rng.integers(3)]
    params = {'line': int(rng.integers(0, 6)), 'byte_offset': int(rng.integers(0, 6)),
              'byte_count': int(rng.integers(0, 8)), 'bit_mask': int(rng.choice([0xFF, 0x01, 0x80, 0x5A, 0x00]))}
    if mode == 'noise' and rng.random() < 0.7:
        params['ber'] = float(rng.choice([1e-3, 0.05, 0.5, 1.0]))
    kw = {}
    shape = rng.integers(4)
    if shape == 1:
        kw = {'intermittency': 'periodic', 'period_s': 0.01, 'duty': 0.4}
    elif shape == 2:
        kw = {'intermittency': 'random', 'rate_hz': 50.0}
    elif shape == 3:
        kw = {'profile': str(rng.choice(['ramp', 'sine'])), 'profile_time_s': 0.03}
    return FaultCase(fault_id=f'f{i}', target=str(rng.choice(['imu0', 'mag0'])), layer='communication',
                     mode=mode, magnitude=float(rng.choice([0.0, 0.02, 0.3])), params=params,
                     onset_s=float(rng.choice([0.0, 0.01, 0.04])), duration_s=float(rng.choice([0.0, 0.05])),
                     seed=int(rng.integers(1 << 31)), **kw).validate()


def test_the_compiled_fault_plan_gives_the_bits_and_records_of_apply_bus_faults():
    """The default injector (faults compiled once, bits by the numba kernel) against the same
    injector calling hil_faults' apply_bus_faults on every transfer: identical bytes and records."""
    from hil_faults.models.communication import apply_bus_faults
    rng = np.random.default_rng(2026)
    for case in range(40):
        faults = [_random_fault(rng, i) for i in range(int(rng.integers(1, 4)))]
        fast, ref = BusFaultInjector(faults, record_all=case % 2 == 0), \
            BusFaultInjector(faults, apply_fn=apply_bus_faults, record_all=case % 2 == 0)
        for _ in range(40):
            data = rng.integers(0, 256, int(rng.integers(0, 40)), dtype=np.uint8).tobytes()
            t_ns = int(rng.integers(0, 120 * MS))
            line = str(rng.choice(['miso', 'mosi', 'sda', 'tx', 'rx']))
            target = str(rng.choice(['imu0', 'mag0']))
            kw = {'chip': 'c', 'bus': 'b', 'target': target}
            assert fast.apply(data, t_ns, line, **kw) == ref.apply(data, t_ns, line, **kw), (case, faults)
        assert fast.records == ref.records, case
    assert any(r.fault_ids and r.data != r.clean_data for r in ref.records)    # the cases do flip bits


def test_the_raw_frame_log_keeps_the_newest_max_records():
    inj = BusFaultInjector([fault('short', 'miso', 'imu0')], max_records=5)
    for i in range(23):
        inj.apply(b'\x00', i, 'miso', chip='c', target='imu0')
        assert len(inj.records) == min(i + 1, 5)
    assert [r.t_ns for r in inj.records] == [18, 19, 20, 21, 22]
    inj.records = []                                   # drained by the node
    inj.apply(b'\x00', 30, 'miso', chip='c', target='imu0')
    assert [r.t_ns for r in inj.records] == [30]
