"""Benchmark: the four chip emulators served at PX4's rates, through the bit-level buses.

- ICM-20689 (SPI): 1 kHz sample batches (8 gyro + 4 accel), and PX4's read pattern every 1250 us:
  FIFO count (`F2 00 00`) + a 10-record burst (`F4` + 120 bytes).
- MS5611 (SPI): every 2.5 ms an ADC read and the next conversion (PX4's D2, D1, D1, D1 cycle).
- IST8310 (I2C): every 20 ms PX4's 7-byte read from STAT1 and the next single measurement.
- M8N (UART 115200): NAV-PVT/STATUS/DOP/MON-HW at 5 Hz, the host reads every 10 ms.

Prints the real-time factor (sim seconds per wall second; target >= 20) with the bus faults off
and with a bit-noise fault active on every target (on every transfer the injector's compiled fault
plan, bit for bit hil_faults' apply_bus_faults, and a raw-frame record):
by wall clock and CPU time of the whole loop (the driver side included), and by the time spent
inside the chip/bus calls only, with the per-chip split. The machine load is printed too. Usage:
    .venv/bin/python bench/bench_chips.py [sim_seconds]
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'src/hil_adapter_bridge'), str(ROOT / 'src/hil_faults')]

from hil_adapter_bridge.buses import BusFaultInjector, I2cBus, SpiBus, UartLink  # noqa: E402
from hil_adapter_bridge.chips import GnssSolution, Icm20689, Ist8310, Ms5611, UbloxM8n  # noqa: E402

G = 9.80665
US = 1000
MS = 1_000_000


def noise_faults() -> list:
    from hil_faults.models.fault import FaultCase
    return [FaultCase(fault_id=f'noise-{t}', target=t, layer='communication', mode='noise',
                      params={'ber': 1e-4}, seed=1) for t in ('imu0', 'baro0', 'mag0', 'gnss0')]


def run(sim_s: float, faults: list) -> dict[str, float]:
    rng = np.random.default_rng(0)
    imu, baro, mag, gps = Icm20689(), Ms5611(), Ist8310(), UbloxM8n(baud=115200)
    spi = SpiBus(mode=3, clock_hz=8e6, injector=BusFaultInjector(faults))
    spi.attach(0, imu, target='imu0')
    spi.attach(1, baro, target='baro0')
    i2c = I2cBus(400e3, injector=BusFaultInjector(faults))
    i2c.attach(0x0E, mag, target='mag0')
    link = UartLink(gps, host_baud=115200, injector=BusFaultInjector(faults), target='gnss0')
    for reg, v in ((0x6B, 0x01), (0x1A, 0x47), (0x1B, 0x18), (0x1C, 0x18), (0x1D, 0x08), (0x23, 0x78),
                   (0x6A, 0x54)):
        spi.transfer(0, bytes([reg, v]), 0)
    i2c.write(0x0E, bytes([0x0D, 0x70]), 0)
    i2c.write(0x0E, bytes([0x41, 0x24]), 0)
    gps.out_proto = 0x01
    gps.meas_rate_ms = 200
    for key in ((0x01, 0x07), (0x01, 0x03), (0x01, 0x04), (0x0A, 0x09)):
        gps.rates[key] = 1
    gyro = rng.normal(0, 0.1, (8000, 3))
    accel = rng.normal([0, 0, -G], 0.1, (4000, 3))
    spent = dict.fromkeys(('imu', 'baro', 'mag', 'gps'), 0.0)
    end_ns = int(sim_s * 1e9)
    t_imu, t_push, t_baro, t_mag, t_gps = 1250 * US, 0, 2500 * US, 20 * MS, 10 * MS
    baro_cycle = 0
    d2 = 0
    i_batch = 0
    n_imu_reads = 0
    spi.transfer(1, b'\x54', 0)
    i2c.write(0x0E, b'\x0a\x01', 0)
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    t = 0
    while t < end_ns:
        t = min(t_imu, t_push, t_baro, t_mag, t_gps)
        c0 = time.perf_counter()
        if t == t_push:
            k = (i_batch % 1000) * 8
            imu.push_samples(t, gyro[k:k + 8], accel[k // 2:k // 2 + 4], 35.0)
            if i_batch % 10 == 0:
                baro.push_sample(t, 101325.0 + rng.normal(0, 2.0), 25.0)
                mag.push_sample(t, [2e-5, 1e-6, 4e-5], 30.0)
            i_batch += 1
            t_push += MS
        if t == t_imu:
            c = spi.transfer(0, b'\xf2\x00\x00', t)
            n = min(((c[1] << 8 | c[2]) // 24) * 2, 10)
            if n:
                spi.transfer(0, b'\xf4' + bytes(12 * n), t)
            n_imu_reads += 1
            t_imu += 1250 * US
        c1 = time.perf_counter()
        spent['imu'] += c1 - c0
        if t == t_baro:
            raw = int.from_bytes(spi.transfer(1, b'\x00\x00\x00\x00', t)[1:], 'big')
            if baro_cycle % 4 == 0:
                d2 = raw
            baro_cycle += 1
            spi.transfer(1, b'\x54' if baro_cycle % 4 == 0 else b'\x44', t)
            t_baro += 2500 * US
        c2 = time.perf_counter()
        spent['baro'] += c2 - c1
        if t == t_mag:
            i2c.write_read(0x0E, b'\x02', 7, t)
            i2c.write(0x0E, b'\x0a\x01', t)
            t_mag += 20 * MS
        c3 = time.perf_counter()
        spent['mag'] += c3 - c2
        if t == t_gps:
            if (t // MS) % 200 == 0:
                gps.set_solution(GnssSolution(t_ns=t, lat_deg=47.39, lon_deg=8.54, hmsl_m=488.0, height_m=535.0))
            link.host_read(t)
            t_gps += 10 * MS
        spent['gps'] += time.perf_counter() - c3
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    assert d2 != 0 and n_imu_reads > 0
    return {'wall_s': wall, 'cpu_s': cpu, 'rtf': sim_s / wall, 'rtf_cpu': sim_s / cpu,
            'rtf_emulator': sim_s / sum(spent.values()),
            **{k: sim_s / v for k, v in spent.items()}}


def main() -> None:
    sim_s = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    run(0.05, noise_faults())                    # warm-up: imports, numba cache load / compile
    for label, faults in (('no bus faults', []), ('bit noise on every line', noise_faults())):
        r = run(sim_s, faults)
        print(f'{label:>24}: {sim_s:.0f} s sim in {r["wall_s"]:.2f} s wall / {r["cpu_s"]:.2f} s CPU -> '
              f'{r["rtf"]:.1f}x real time by wall clock, {r["rtf_cpu"]:.1f}x by CPU time; '
              f'inside the emulator calls only {r["rtf_emulator"]:.1f}x (wall, per chip: imu {r["imu"]:.0f}x, baro {r["baro"]:.0f}x, mag {r["mag"]:.0f}x, gps {r["gps"]:.0f}x)')
    print(f'load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs')


if __name__ == '__main__':
    main()
