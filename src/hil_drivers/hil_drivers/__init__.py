"""PX4-style sensor drivers over bus transactions: the one driver implementation of the project.

The MAVLink path's replay (hil_adapter_bridge.mavlink) and the reference autopilot's board support
(hil_autopilot.board) both run these loops; they talk to a bus only through the small protocol of
:mod:`hil_drivers.ports` (SPI transfer, I2C write / write-read, UART host read), so this package
needs neither the chip emulators nor the DUT (numpy only). Modules: ``icm20689``, ``ist8310``,
``ms5611`` (with the PROM CRC4 and the compensation), ``ubx`` (checksum, parser, NAV-PVT), ``loop``
(counters, the sim-time grid), ``rotation`` (PX4 board rotations).
"""

from hil_drivers.errors import DriverError
from hil_drivers.icm20689 import ImuReading, Px4Icm20689Driver
from hil_drivers.ist8310 import Px4Ist8310Driver
from hil_drivers.loop import DriverCounters
from hil_drivers.ms5611 import Px4Ms5611Driver, compensate, crc4
from hil_drivers.ubx import NavPvt, Px4UbxGpsDriver, UbxParser, decode_nav_pvt

__all__ = ["DriverCounters", "DriverError", "ImuReading", "NavPvt", "Px4Icm20689Driver", "Px4Ist8310Driver",
           "Px4Ms5611Driver", "Px4UbxGpsDriver", "UbxParser", "compensate", "crc4", "decode_nav_pvt"]
