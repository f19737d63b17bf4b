"""MAVLink HIL to PX4 SITL: units (``px4``), PX4's driver loops over the chip emulators
(``px4_drivers``), the TCP server PX4 connects to (``server``), the bridge's HIL core
(``hil_bridge``), a PX4-faithful stand-in for tests and benchmarks (``standin``) and the launch
file's MAVLink preset (``preset``)."""

from hil_adapter_bridge.mavlink.hil_bridge import MavlinkHil
from hil_adapter_bridge.mavlink.px4 import HilActuatorControls, HilGps, HilSensor
from hil_adapter_bridge.mavlink.server import DEFAULT_PORT, HilServer
from hil_adapter_bridge.mavlink.standin import Px4StandIn

__all__ = ["DEFAULT_PORT", "HilActuatorControls", "HilGps", "HilSensor", "HilServer", "MavlinkHil", "Px4StandIn"]
