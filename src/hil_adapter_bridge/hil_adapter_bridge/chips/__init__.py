"""Pure chip emulators of the Pixhawk 4 sensor set (FPGA paper section 4.3, Fig. 4).

Each chip takes timestamped physical samples (the faulted sensor values, sensor body frame FRD,
SI units) and turns them into its raw registers; it is driven by bus transactions that carry an
explicit time ``t_ns``, so no wall clock is involved. See ``docs/chips.md`` for the API.
"""

from .icm20689 import Icm20689
from .ist8310 import Ist8310
from .ms5611 import Ms5611, compensate, crc4, inverse_compensation, make_prom
from .ublox_m8n import TxChunk, UbloxM8n
from .ubx import GnssSolution, UbxParser, ubx_checksum, ubx_frame

__all__ = ['GnssSolution', 'Icm20689', 'Ist8310', 'Ms5611', 'TxChunk', 'UbloxM8n', 'UbxParser',
           'compensate', 'crc4', 'inverse_compensation', 'make_prom', 'ubx_checksum', 'ubx_frame']
