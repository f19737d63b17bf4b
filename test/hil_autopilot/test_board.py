"""The board support: the autopilot reads its sensors through PX4's drivers over buses, and what the
drivers drop, reset or time out is what the autopilot sees and what the board reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hil_adapter_bridge.buses import I2cBus, SpiBus
from hil_adapter_bridge.chips import Icm20689, Ist8310
from hil_autopilot.board import Board, I2cDevice, SpiDevice, pwm_us
from hil_autopilot.errors import AutopilotError
from hil_autopilot.models.autopilot import ReferenceAutopilot

PARAMS = Path(__file__).resolve().parents[2] / "config" / "autopilot" / "quad_x_f450.yaml"
MS = 1_000_000


class Cuttable:
    """An SPI port whose MISO can be cut (reads zeros, an open circuit) and reconnected."""

    def __init__(self, bus: SpiBus) -> None:
        self.bus, self.cut = bus, False

    def transfer(self, cs: int, mosi: bytes, t_ns: int) -> bytes:
        miso = self.bus.transfer(cs, mosi, t_ns)
        return bytes(len(miso)) if self.cut else miso


def _board(n_imu: int = 1, with_mag: bool = False) -> tuple[Board, ReferenceAutopilot, list[Cuttable]]:
    ap = ReferenceAutopilot(PARAMS, n_imu=n_imu, n_mag=int(with_mag), n_baro=0, n_gnss=0)
    bus = SpiBus(3, 8e6)
    ports = []
    for i in range(n_imu):
        chip = Icm20689()
        bus.attach(i, chip, "icm20689", i, f"imu{i}")
        chip.push_samples(0, np.tile([0.0, 0.0, 0.01 * (i + 1)], (24_001, 1)), np.tile([0.0, 0.0, -9.80665], (12_001, 1)),
                          30.0)
        ports.append(Cuttable(bus))
    mags = []
    if with_mag:
        mag = Ist8310()
        i2c = I2cBus()
        i2c.attach(0x0E, mag, "ist8310", 0, "mag0")
        t = np.arange(0, 3001 * MS, 10 * MS)
        mag.push_sample(t, np.tile([2e-5, 0.0, 4e-5], (len(t), 1)), np.full(len(t), 25.0))
        mags.append(I2cDevice(i2c, 0x0E))
    board = Board(ap, imus=[SpiDevice(p, i) for i, p in enumerate(ports)], mags=mags)
    return board, ap, ports


def test_the_drivers_deliver_one_imu_sample_per_read_and_a_mag_sample_per_20_ms_to_the_autopilot():
    board, ap, _ = _board(with_mag=True)
    board.run_until(1000 * MS)
    c = board.counters()
    assert c["imu0"]["delivered"] == 1000 and c["mag0"]["delivered"] == 50
    assert ap.dropped_samples == {"imu": [0], "mag": [0], "baro": [], "gnss": []}
    assert board.drain_events() == []


def test_a_cut_miso_line_resets_the_imu_times_it_out_and_it_recovers_when_reconnected():
    board, ap, (port,) = _board()
    board.run_until(500 * MS)
    port.cut = True
    board.run_until(1000 * MS)
    ev = board.drain_events()
    timeouts = [e for e in ev if e.kind == "sensor_timeout"]
    assert len(timeouts) == 1 and timeouts[0].t_ns == 520 * MS and "imu0" in timeouts[0].reason
    # an empty FIFO (count 0) gives no sample; the register read-back every 100 ms sees zeros and
    # resets the chip; once timed out, the resets are counted, not reported one by one
    assert all(e.kind == "driver_reset" and e.t_ns < 520 * MS for e in ev if e is not timeouts[0])
    c = board.counters()["imu0"]
    assert c["delivered"] == 500 and c["fifo_empty"] > 0 and c["resets"] >= 4
    port.cut = False
    board.run_until(1500 * MS)
    rec = board.drain_events()
    assert [e.kind for e in rec] == ["sensor_recovered"] and rec[0].t_ns <= 1100 * MS + 100 * MS


def test_a_board_needs_one_device_per_autopilot_instance_and_a_positive_imu_period():
    ap = ReferenceAutopilot(PARAMS, n_imu=2, n_mag=0, n_baro=0, n_gnss=0)
    with pytest.raises(AutopilotError, match=r"board imus: 1 devices for 2 autopilot instances"):
        Board(ap, imus=[SpiDevice(SpiBus(), 0)])
    with pytest.raises(AutopilotError, match=r"board imu_period_ns: 0 not allowed"):
        Board(ap, imus=[SpiDevice(SpiBus(), 0), SpiDevice(SpiBus(), 1)], imu_period_ns=0)


def test_motor_commands_become_pwm_widths_clipped_to_1000_2000_us():
    assert pwm_us([0.0, 0.5, 1.0, 1.4, -0.2, np.nan]).tolist() == [1000.0, 1500.0, 2000.0, 2000.0, 1000.0, 1000.0]


def _two_imus_turning_apart(cut_imu0: bool) -> ReferenceAutopilot:
    """Two IMUs at rest; imu1's gyro reads 0.5 rad/s about z from 1 s on (imu0 keeps 0); imu0's MISO cut
    at 0.5 s when asked. The autopilot runs its 250 Hz periods on what the board delivers."""
    ap = ReferenceAutopilot(PARAMS, n_imu=2, n_mag=0, n_baro=0, n_gnss=0)
    ap.airborne_start(0, [0.0, 0.0, -10.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])
    bus = SpiBus(3, 8e6)
    rng = np.random.default_rng(3)
    ports = []
    for i in range(2):
        chip = Icm20689()
        bus.attach(i, chip, "icm20689", i, f"imu{i}")
        g = rng.normal(0.0, 0.003, (24_001, 3))  # sensor noise: a constant output would be "stuck"
        if i == 1:
            g[8_000:, 2] += 0.5
        a = rng.normal(0.0, 0.03, (12_001, 3)) + [0.0, 0.0, -9.80665]
        chip.push_samples(0, g, a, 30.0)
        ports.append(Cuttable(bus))
    board = Board(ap, imus=[SpiDevice(p, i) for i, p in enumerate(ports)])
    for k in range(1, 751):  # 3 s
        t = k * 4 * MS
        ports[0].cut = cut_imu0 and t > 500 * MS
        board.run_until(t - 1)
        ap.update(t)
    return ap


def test_a_timed_out_imu_is_no_reference_for_the_consistency_check_of_the_other():
    from hil_autopilot.models import core as C

    both = _two_imus_turning_apart(cut_imu0=False)  # both deliver: the check sees them disagree
    assert (both.status(0).fault_flags | both.status(1).fault_flags) & C.F_IMU_INCONS
    cut = _two_imus_turning_apart(cut_imu0=True)  # imu0 timed out: imu1 is not judged against its stale means
    assert cut.status(0).fault_flags & C.F_IMU_TIMEOUT
    assert not cut.status(1).fault_flags & C.F_IMU_INCONS
