"""The chip path offline: the reference autopilot reads chip emulators through its drivers, in one process.

``dut: {name: reference, path: chip}`` selects it; ``closedloop.fly`` then builds a :class:`ChipDut`
instead of the message-path ``ReferenceDut`` and the loop is otherwise the same (dynamics -> sensor
models -> DUT -> actuators, one control period at a time). Where the message path hands the
autopilot the samples the sensor nodes publish, the chip path hands each instance's faulted physical
samples to its chip emulator (hil_adapter_bridge.chips: ICM-20689, IST8310, MS5611; the GNSS
solution as the M8N's NAV-PVT frame on its TX line), and the autopilot's board support
(hil_autopilot.board) reads them back through hil_drivers' PX4 driver loops over the emulated buses,
with the campaign's communication faults acting on the bytes the chips drive (MISO, SDA, TX: FPGA
paper eq. 23-25, 27) through one ``BusFaultInjector`` per bus. So a MISO open circuit on ``imu0``
reads all zeros: an empty FIFO, failed register read-backs, chip resets, no IMU samples, and the
estimator and selector decide what follows.

Bus layout (the soft FPGA's, docs of hil_adapter_bridge): SPI bus 0 = ICM-20689 instance i on chip
select i (mode 3, 8 MHz), SPI bus 1 = MS5611 instance i on chip select i (20 MHz), I2C bus i =
IST8310 instance i at 0x0E (400 kHz), one UART per GNSS receiver. Each chip gets its instance's
samples (sensor FRD, SI): the IMU's chip-rate samples (8 kHz gyro / 4 kHz accel, an undelivered one
held at the previous, as the bridge does with ImuBatch), the magnetometer and barometer samples the
faults deliver. Timing: the samples of a control period are pushed first, then the drivers run up
to just before the period's end (``t_end - 1`` ns: every chip then holds its samples), then the
autopilot runs its period.

What the drivers saw goes with the DUT's log: the board's events (``driver_reset``,
``sensor_timeout``, ``sensor_recovered``) among the autopilot's (/hil/dut/events, the run
summary's ``dut_events``) and the drivers' perf counters per instance (``ChipDutLog.drivers``,
the bag's custom data ``hil.chip_path``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_adapter_bridge.buses import BusFaultInjector, I2cBus, SpiBus
from hil_adapter_bridge.chips import Icm20689, Ist8310, Ms5611
from hil_adapter_bridge.chips.ubx import solution_from_gnss_sample
from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.mavlink.px4_drivers import NavPvtTx
from hil_autopilot.board import Board, I2cDevice, SpiDevice
from hil_campaigns.campaign import Campaign
from hil_campaigns.dut import DutLog, DutSpec, ReferenceDut
from hil_dynamics.models.tasks import CompiledTask

__all__ = ["CHIP_PATH_KEY", "ChipDut", "ChipDutLog", "UartQueue"]

CHIP_PATH_KEY = "hil.chip_path"  # bag custom_data: the drivers' counters of a chip-path run (JSON)
IST8310_ADDRESS = 0x0E
DEFAULT_UTC_START = datetime(2025, 1, 1, tzinfo=UTC)


@dataclass
class ChipDutLog(DutLog):
    """The DUT's log of a chip-path run: the message path's, plus the drivers' counters per instance."""

    board: Board | None = None
    late_samples: int = 0  # physical samples a chip refused (stamped before its clock): should stay 0

    @property
    def drivers(self) -> dict[str, dict[str, int]]:
        """The drivers' perf counters and samples delivered per sensor instance, as of now."""
        return self.board.counters() if self.board is not None else {}

    def custom_data(self) -> dict[str, str]:
        """The bag custom_data entry of this log (``hil.chip_path``: counters and late samples)."""
        return {CHIP_PATH_KEY: json.dumps({"drivers": self.drivers, "late_samples": self.late_samples},
                                          sort_keys=True)}


class UartQueue:
    """A UART between a chip's TX (bytes with the time they were sent) and the host (``host_read``)."""

    def __init__(self) -> None:
        self._chunks: list[tuple[int, bytes]] = []

    def send(self, t_ns: int, data: bytes) -> None:
        self._chunks.append((int(t_ns), bytes(data)))

    def host_read(self, t_ns: int) -> bytes:
        ready = [c for c in self._chunks if c[0] <= t_ns]
        if not ready:
            return b""
        self._chunks = [c for c in self._chunks if c[0] > t_ns]
        return b"".join(d for _, d in ready)


def _hold_invalid(x: NDArray[np.float64], ok: NDArray[np.bool_], last: NDArray[np.float64] | None
                  ) -> NDArray[np.float64]:
    """Rows not delivered take the previous delivered row (``last`` before the first; zeros if none)."""
    if ok.all():
        return x
    idx = np.where(ok, np.arange(len(x)), -1)
    np.maximum.accumulate(idx, out=idx)
    prev = np.zeros(3) if last is None else last
    return np.where((idx >= 0)[:, None], x[np.maximum(idx, 0)], prev[None, :])


class ChipDut(ReferenceDut):
    """The reference autopilot on the chip path (see the module doc): same interface as ReferenceDut."""

    def __init__(self, spec: DutSpec, c: Campaign, task: CompiledTask, sensors: Mapping[str, str]) -> None:
        super().__init__(spec, c.vehicle, task, sensors)
        self.log: ChipDutLog = ChipDutLog()
        comm_faults = tuple(f for f in c.faults if f.layer == "communication")

        def on(targets: list[str]) -> tuple[Any, ...]:
            """The communication faults that can act on a bus with these chips (an empty target: all);
            a bus without any keeps the injector's clean fast path."""
            return tuple(f for f in comm_faults if not f.target or f.target in targets)

        self._utc = datetime.fromisoformat(c.start_epoch) if c.start_epoch else DEFAULT_UTC_START
        names: dict[str, list[str]] = {"imu": [], "mag": [], "baro": [], "gnss": []}
        for name, kind in sensors.items():
            names[kind].append(name)
        self.chips: dict[str, Any] = {}
        imu_bus = SpiBus(3, 8e6, BusFaultInjector(on(names["imu"])))
        baro_bus = SpiBus(3, 20e6, BusFaultInjector(on(names["baro"])))
        imus, mags, baros = [], [], []
        for i, name in enumerate(names["imu"]):
            chip = self.chips[name] = Icm20689()
            imu_bus.attach(i, chip, "icm20689", i, name)
            imus.append(SpiDevice(imu_bus, i))
        for i, name in enumerate(names["mag"]):
            chip = self.chips[name] = Ist8310()
            bus = I2cBus(400e3, BusFaultInjector(on([name])))
            bus.attach(IST8310_ADDRESS, chip, "ist8310", i, name)
            mags.append(I2cDevice(bus, IST8310_ADDRESS))
        for i, name in enumerate(names["baro"]):
            chip = self.chips[name] = Ms5611()
            baro_bus.attach(i, chip, "ms5611", i, name)
            baros.append(SpiDevice(baro_bus, i))
        comm = CommFaults()
        comm.set_faults(on(names["gnss"]))
        self._gnss_tx = {name: NavPvtTx(comm, name, self._utc) for name in names["gnss"]}
        self._uarts = {name: UartQueue() for name in names["gnss"]}
        self.buses = {"spi0": imu_bus, "spi1": baro_bus}
        self.board = Board(self.ap, imus=imus, mags=mags, baros=baros,
                           gnss=[self._uarts[n] for n in names["gnss"]], t0_ns=0, names=names)
        self.log.board = self.board
        self._last_imu: dict[str, tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]] = {}

    # ------------------------------------------------------------------ physical samples into the chips
    def push(self, name: str, sample: Any, frame_id: str) -> None:
        """One sensor model's sample batch into its chip (the faulted physical values the faults deliver)."""
        kind = self.kinds[name]
        try:
            if kind == "imu":
                self._push_imu(name, sample)
            elif kind == "mag":
                ok = np.asarray(sample.valid, dtype=bool)
                if ok.any():
                    temp = np.nan_to_num(np.asarray(sample.die_temp_degc, dtype=float)[ok], nan=25.0)
                    self.chips[name].push_sample(sample.t_ns[ok], sample.faulted[ok], temp)
            elif kind == "baro":
                ok = np.asarray(sample.valid, dtype=bool)
                if ok.any():
                    temp = np.asarray(sample.temp_degc_faulted, dtype=float)[ok]
                    temp = np.where(np.isfinite(temp), temp, np.asarray(sample.temp_degc_clean, dtype=float)[ok])
                    self.chips[name].push_sample(sample.t_ns[ok], sample.pressure_pa_faulted[ok], temp)
            elif kind == "gnss":
                tx, uart = self._gnss_tx[name], self._uarts[name]
                for i in range(len(sample)):
                    sol = solution_from_gnss_sample(sample, i)
                    uart.send(sol.t_ns, tx.wire(sol))
        except BridgeError:
            self.log.late_samples += 1

    def _push_imu(self, name: str, sample: Any) -> None:
        ch = sample.chip
        if len(ch.gyro_t_ns) == 0 or len(ch.accel_t_ns) == 0:
            return
        last_g, last_a = self._last_imu.get(name, (None, None))
        g = _hold_invalid(np.asarray(ch.gyro_faulted, dtype=float), np.asarray(ch.gyro_valid, dtype=bool), last_g)
        a = _hold_invalid(np.asarray(ch.accel_faulted, dtype=float), np.asarray(ch.accel_valid, dtype=bool), last_a)
        self._last_imu[name] = (g[-1], a[-1])
        temp = np.asarray(sample.faulted.temp_degc, dtype=float)
        temp = temp[np.isfinite(temp)]
        g_dt = int(ch.gyro_t_ns[1] - ch.gyro_t_ns[0]) if len(ch.gyro_t_ns) > 1 else 125_000
        a_dt = int(ch.accel_t_ns[1] - ch.accel_t_ns[0]) if len(ch.accel_t_ns) > 1 else 250_000
        # as hil_msgs/ImuBatch: both series from the first gyro sample's time
        self.chips[name].push_samples(int(ch.gyro_t_ns[0]), g, a, float(temp[-1]) if len(temp) else 25.0,
                                      g_dt, a_dt)

    # ------------------------------------------------------------------ one control period
    def update(self, t_ns: int) -> tuple[NDArray[np.float64], bool]:
        self.board.run_until(t_ns - 1)
        board_events = self.board.drain_events()
        n_before = len(self.log.events)
        u, armed = super().update(t_ns)
        if board_events:  # in time order among the autopilot's events of this period
            new = self.log.events[n_before:] + board_events
            new.sort(key=lambda e: e.t_ns)
            self.log.events[n_before:] = new
        return u, armed
