"""PX4's sensor drivers, replayed over the chip emulators, so bus faults reach HIL_SENSOR as in flight.

HIL_SENSOR carries values, not bytes. To let a communication fault (FPGA paper eq. 23-25, 27) reach
PX4 the way it would on the real board, each value takes the real way: into the chip emulator as a
physical sample (hil_adapter_bridge.chips), out through the bus transfers PX4's driver makes, with
the chip's communication faults applied to the bytes the chip drives (MISO, SDA, TX), and back to a
value with the arithmetic and the checks of PX4's driver.

The driver loops are ``hil_drivers``' (the one implementation, shared with the reference
autopilot's board support, hil_autopilot.board); they run here over the in-process ``SpiBus`` /
``I2cBus``. What stays here is the chip side of the GNSS: :class:`Px4UbxGps` encodes each solution
as the M8N's NAV-PVT frame, applies the TX faults and hands the bytes to ``hil_drivers``' UBX driver.
Pure: chips, faults and time come in as arguments; nothing reads a clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime

from hil_adapter_bridge.chips.ubx import GnssSolution, ReceiverReport, nav_pvt, ubx_frame
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_drivers.icm20689 import ACCEL_MPS2_PER_LSB, GYRO_RADPS_PER_LSB, ImuReading, Px4Icm20689Driver
from hil_drivers.ist8310 import MAG_GAUSS_PER_LSB, Px4Ist8310Driver
from hil_drivers.loop import DriverCounters
from hil_drivers.ms5611 import Px4Ms5611Driver
from hil_drivers.ubx import NavPvt, Px4UbxGpsDriver, UbxParser, decode_nav_pvt

__all__ = ["ACCEL_MPS2_PER_LSB", "GYRO_RADPS_PER_LSB", "MAG_GAUSS_PER_LSB", "DriverCounters", "ImuReading",
           "NavPvt", "NavPvtTx", "Px4Icm20689Driver", "Px4Ist8310Driver", "Px4Ms5611Driver", "Px4UbxGps",
           "decode_nav_pvt"]


@dataclass
class NavPvtTx:
    """The M8N's TX line for one receiver: each solution as the receiver reports it (``ubx.receiver_report``:
    an epoch without fix has fixType 0, the last position, saturated accuracies, never NaN), framed as
    NAV-PVT, with ``target``'s communication faults on ``tx``."""

    faults: CommFaults
    target: str
    utc_start: datetime
    receiver: ReceiverReport = field(default_factory=ReceiverReport)

    def wire(self, sol: GnssSolution) -> bytes:
        sol = self.receiver.report(sol)
        frame = ubx_frame(0x01, 0x07, nav_pvt(sol, self.utc_start))
        return self.faults.apply(frame, self.target, sol.t_ns, "tx", bus="uart")


@dataclass
class Px4UbxGps:
    """A GNSS solution through the M8N's NAV-PVT bytes on TX, with the faults, and PX4's parser."""

    faults: CommFaults
    target: str
    utc_start: datetime
    driver: Px4UbxGpsDriver = field(default_factory=Px4UbxGpsDriver)

    def __post_init__(self) -> None:
        self.tx = NavPvtTx(self.faults, self.target, self.utc_start)

    @property
    def parser(self) -> UbxParser:
        return self.driver.parser

    @property
    def counters(self) -> DriverCounters:
        return self.driver.counters

    def decode(self, sol: GnssSolution) -> NavPvt | None:
        """The NAV-PVT PX4 would parse from this solution, or None when the frame was lost."""
        return self.driver.read(self.tx.wire(sol))
