"""Bit-level bus models (SPI, I2C, UART), communication faults on the wire, and the local
interfaces an external driver uses: the virtual-bus socket server and the GPS pty.

No ROS here; the bridge node converts :class:`RawFrameRecord` to hil_msgs/RawFrame.
"""

from .faults import (
           DIR_FROM_CHIP,
           DIR_TO_CHIP,
           LOGIC_FAMILIES,
           BusFaultInjector,
           RawFrameRecord,
           ber_from_noise,
)
from .gps_pty import GpsPty
from .i2c import I2cBus, I2cResult
from .socket_server import VirtualBusClient, VirtualBusServer
from .spi import SpiBus
from .uart import UartLink, uart_resample

__all__ = ['DIR_FROM_CHIP', 'DIR_TO_CHIP', 'LOGIC_FAMILIES', 'BusFaultInjector', 'GpsPty', 'I2cBus', 'I2cResult',
           'RawFrameRecord', 'SpiBus', 'UartLink', 'VirtualBusClient', 'VirtualBusServer', 'ber_from_noise',
           'uart_resample']
