"""PX4's driver loops (hil_drivers) over the emulated chips and buses: each bus fault kind (bit noise,
open, short, intermittent) on each bus type (SPI, I2C, UART) has the consequence PX4's driver gives
it: dropped samples, chip resets, error counters, or garbage that passes the driver's checks."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np
import pytest

from hil_adapter_bridge.buses import BusFaultInjector, I2cBus, SpiBus
from hil_adapter_bridge.chips import Icm20689, Ist8310, Ms5611
from hil_adapter_bridge.chips.ubx import GnssSolution
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.mavlink.px4_drivers import Px4UbxGps
from hil_drivers import DriverError, Px4Icm20689Driver, Px4Ist8310Driver, Px4Ms5611Driver, Px4UbxGpsDriver
from hil_faults.models.fault import FaultCase

MS = 1_000_000
LINE = {"miso": 1, "sda": 3, "tx": 4}
GYRO = np.array([0.1, -0.2, 0.3])
ACCEL = np.array([0.5, -0.4, -9.8])
MAG_T = np.array([20e-6, 2e-6, 43e-6])


def fault(mode: str, line: str, target: str, onset_s: float = 0.5, **kw: object) -> FaultCase:
    params = {"line": LINE[line], **kw.pop("params", {})}  # type: ignore[dict-item]
    return FaultCase(fault_id=f"{mode}-{line}", target=target, layer="communication", mode=mode, params=params,
                     onset_s=onset_s, duration_s=0.0, seed=5, **kw)  # type: ignore[arg-type]


KINDS = {
    "noise": dict(mode="noise", params={"ber": 2e-3}),
    "open": dict(mode="open"),
    "short": dict(mode="short"),
    "intermittent": dict(mode="open", intermittency="periodic", period_s=0.2, duty=0.5),
}


def _fault(kind: str, line: str, target: str) -> list[FaultCase]:
    if kind == "clean":
        return []
    spec = dict(KINDS[kind])
    return [fault(spec.pop("mode"), line, target, **spec)]  # type: ignore[arg-type]


# ------------------------------------------------------------------ SPI: ICM-20689
def _imu(kind: str) -> tuple[Px4Icm20689Driver, list[tuple[int, np.ndarray, np.ndarray]]]:
    chip = Icm20689()
    bus = SpiBus(3, 8e6, BusFaultInjector(_fault(kind, "miso", "imu0")))
    bus.attach(0, chip, "icm20689", 0, "imu0")
    chip.push_samples(0, np.tile(GYRO, (8001, 1)), np.tile(ACCEL, (4001, 1)), 30.0, 125_000, 250_000)
    drv = Px4Icm20689Driver(bus, 0, 0)
    out = []
    for t in range(MS, 1000 * MS + 1, MS):
        g, a = drv.run_until(t).mean()
        if g is not None and a is not None:
            out.append((t, g, a))
    return drv, out


def _after(samples: list, t_ns: int) -> list:
    return [s for s in samples if s[0] >= t_ns]


def test_a_clean_spi_bus_gives_every_imu_read_with_the_pushed_values():
    drv, out = _imu("clean")
    assert len(out) == 1000  # one sample per 1 ms read
    _, g, a = out[-1]
    assert np.allclose(g, GYRO, atol=2e-3) and np.allclose(a, ACCEL, atol=5e-3)
    c = drv.counters
    assert c.resets == c.bad_register == c.bad_transfer == c.fifo_overflow == 0


def test_spi_miso_open_or_short_fails_the_register_read_back_the_driver_resets_and_delivers_nothing():
    for kind in ("open", "short"):
        drv, out = _imu(kind)
        assert not _after(out, 500 * MS), kind  # every read after the onset gives no sample
        assert drv.counters.resets >= 4 and drv.counters.bad_register >= 4, kind  # one reset per 100 ms
        assert len(out) >= 490, kind  # until the onset the IMU delivered


def test_spi_miso_bit_noise_breaks_fifo_records_the_checks_count_it_and_most_reads_still_deliver():
    drv, out = _imu("noise")
    c = drv.counters
    assert c.bad_transfer + c.fifo_overflow + c.resets > 0
    late = _after(out, 500 * MS)
    assert len(late) > 250  # the reads between the resets still deliver
    worst = max(float(np.max(np.abs(g - GYRO))) for _, g, _ in late)
    assert worst > 0.01  # flipped bits that pass every check reach the estimator as wrong values


def test_an_intermittent_spi_open_drops_the_imu_while_on_and_the_driver_recovers_while_off():
    drv, out = _imu("intermittent")
    assert drv.counters.resets >= 1
    late = _after(out, 500 * MS)
    assert 0 < len(late) < 450  # some reads after the onset deliver (the fault is off half the time)


# ------------------------------------------------------------------ I2C: IST8310
def _mag(kind: str) -> tuple[Px4Ist8310Driver, list[tuple[int, np.ndarray]]]:
    chip = Ist8310()
    bus = I2cBus(400e3, BusFaultInjector(_fault(kind, "sda", "mag0")))
    bus.attach(0x0E, chip, "ist8310", 0, "mag0")
    t = np.arange(0, 1001 * MS, 10 * MS)
    chip.push_sample(t, np.tile(MAG_T, (len(t), 1)), np.full(len(t), 25.0))
    drv = Px4Ist8310Driver(bus, 0x0E, 0)
    return drv, drv.run_until(1000 * MS)


def test_i2c_sda_open_loses_every_ack_the_driver_counts_bad_transfers_and_delivers_nothing():
    drv, out = _mag("open")
    assert not _after(out, 500 * MS) and len(out) >= 20
    assert drv.counters.bad_transfer >= 25


def test_i2c_sda_short_forces_acks_and_ones_the_register_read_back_resets_the_chip():
    drv, out = _mag("short")
    assert drv.counters.resets >= 2
    clean_gauss = MAG_T * 1e4
    late = _after(out, 500 * MS)
    assert all(not np.allclose(m, clean_gauss, atol=0.01) for _, m in late)  # 0xFF data: DRDY reads as set


def test_i2c_sda_noise_corrupts_or_drops_magnetometer_samples():
    drv, out = _mag("noise")
    clean_gauss = MAG_T * 1e4
    late = _after(out, 500 * MS)
    wrong = sum(not np.allclose(m, clean_gauss, atol=2e-3) for _, m in late)  # 2e-3 gauss: 3 LSB
    c = drv.counters
    assert wrong + c.bad_transfer + c.no_data + c.resets > 0


def test_an_intermittent_i2c_open_drops_the_magnetometer_while_on():
    drv, out = _mag("intermittent")
    late = _after(out, 500 * MS)
    assert 0 < len(late) < 25  # 25 cycles of 20 ms after the onset, the fault on half the time
    assert drv.counters.bad_transfer > 0


# ------------------------------------------------------------------ SPI: MS5611
def _baro(kind: str) -> tuple[Px4Ms5611Driver, list[tuple[int, float, float]]]:
    chip = Ms5611()
    bus = SpiBus(3, 20e6, BusFaultInjector(_fault(kind, "miso", "baro0")))
    bus.attach(0, chip, "ms5611", 0, "baro0")
    t = np.arange(0, 1001 * MS, 20 * MS)
    chip.push_sample(t, np.full(len(t), 95_000.0), np.full(len(t), 22.0))
    drv = Px4Ms5611Driver(bus, 0, 0)
    return drv, drv.run_until(1000 * MS)


def test_spi_baro_miso_open_reads_adc_zero_no_data_and_short_reads_ones_that_pass_as_a_wild_pressure():
    drv, out = _baro("clean")
    assert out and all(abs(p - 95_000.0) < 2.0 for _, p, _ in out)
    drv, out = _baro("open")
    assert not _after(out, 500 * MS) and drv.counters.no_data >= 45
    drv, out = _baro("short")
    late = _after(out, 500 * MS)
    assert late and all(abs(p - 95_000.0) > 1000.0 for _, p, _ in late)  # ADC 0xFFFFFF is no error to PX4


# ------------------------------------------------------------------ UART: u-blox NAV-PVT
def _gps(kind: str) -> tuple[Px4UbxGps, int]:
    comm = CommFaults()
    comm.set_faults(_fault(kind, "tx", "gnss0"))
    gps = Px4UbxGps(comm, "gnss0", datetime(2025, 6, 1, tzinfo=UTC))
    got = 0
    for k in range(10):  # 5 Hz for 2 s, the fault from 0.5 s
        t = (k * 200 + 1000) * MS
        sol = GnssSolution(t_ns=t, lat_deg=47.4, lon_deg=8.5, height_m=500.0, hmsl_m=452.0,
                           vel_ned_mps=(1.0, 0.0, 0.0), fix_type=3, fix_ok=True, num_sv=12, h_acc_m=1.0,
                           v_acc_m=1.5, s_acc_mps=0.2)
        got += gps.decode(sol) is not None
    return gps, got


def test_uart_tx_faults_lose_nav_pvt_frames_by_checksum_or_framing():
    assert _gps("clean")[1] == 10
    for kind in ("open", "short"):
        gps, got = _gps(kind)
        assert got == 0 and gps.counters.no_data == 10, kind
    gps, got = _gps("noise")  # 800 bits per frame at BER 2e-3: most frames fail the Fletcher checksum
    assert got < 10 and gps.counters.crc_errors > 0


def test_the_ubx_driver_counts_no_cycle_for_a_read_without_bytes_and_rejects_a_short_payload():
    d = Px4UbxGpsDriver()
    assert d.read(b"") is None and d.counters.cycles == 0
    assert d.read(b"\x00\x01") is None and d.counters.cycles == 1 and d.counters.no_data == 1
    with pytest.raises(DriverError, match="NAV-PVT payload length 3 not allowed"):
        from hil_drivers.ubx import decode_nav_pvt
        decode_nav_pvt(b"abc")


def test_a_driver_period_must_be_positive():
    with pytest.raises(DriverError, match=r"period_ns: 0 not allowed \(allowed: > 0 ns\)"):
        Px4Ms5611Driver(SpiBus(), 0, 0, period_ns=0)
