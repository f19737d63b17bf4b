"""The QoS profiles of the project's topics, by role (the one table; README "Topics").

- ``QOS_RELIABLE``: every /hil/* data topic by default (reliable, keep last 100, volatile): a recorder
  or a DUT must get every sample.
- ``QOS_SENSOR_DATA``: best effort, depth 5 (rclpy's sensor-data profile), chosen per node with
  ``qos: sensor_data``.
- ``QOS_LATCHED``: state whose latest value a late joiner needs (``/hil/faults/set``): reliable,
  keep last 1, transient local.
- ``QOS_EVENTS``: event streams (``/hil/faults/events``): reliable, keep last 100, volatile.
- ``QOS_COMMAND``: commands and views (``/hil/actuators``, odometry): reliable, keep last 10.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from hil_common.errors import HilError

__all__ = ["QOS_COMMAND", "QOS_EVENTS", "QOS_LATCHED", "QOS_NAMES", "QOS_RELIABLE", "QOS_SENSOR_DATA",
           "qos_named"]

QOS_RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
QOS_SENSOR_DATA = qos_profile_sensor_data
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
QOS_EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
QOS_COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
QOS_NAMES = ("reliable", "sensor_data")


def qos_named(name: str, parameter: str = "qos", error: type[HilError] = HilError) -> QoSProfile:
    """The profile a ``qos`` parameter names: ``reliable`` or ``sensor_data``; else ``error``."""
    if name == "reliable":
        return QOS_RELIABLE
    if name == "sensor_data":
        return QOS_SENSOR_DATA
    raise error(f"parameter {parameter!r}: unknown profile {name!r}; allowed values: {list(QOS_NAMES)}",
                   field=parameter)
