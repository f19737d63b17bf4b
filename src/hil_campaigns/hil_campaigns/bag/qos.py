"""The QoS profiles a bag records per topic (rosbags ``Qos``, as rosbag2 writes ``offered_qos_profiles``).

The same three profiles the graph uses (``hil_common.qos``), written without rclpy so bags can be
written and read where ROS is not installed: reliable depth 100 for /hil/* data, transient local
depth 1 for latched state, best effort depth 5 for sensor data. Durations are rmw's "infinite".
"""

from __future__ import annotations

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

__all__ = ["QOS_LATCHED", "QOS_RELIABLE", "QOS_SENSOR"]

# rmw's "infinite" duration as rosbag2 writes it in offered_qos_profiles
_INFINITE = QosTime(9223372036, 854775807)


def _qos(reliability: QosReliability, durability: QosDurability, depth: int) -> Qos:
    return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, _INFINITE, _INFINITE,
               QosLiveliness.AUTOMATIC, _INFINITE, False)


QOS_RELIABLE = _qos(QosReliability.RELIABLE, QosDurability.VOLATILE, 100)
"""The project's default for /hil/* topics (contracts: reliable, depth 100)."""
QOS_LATCHED = _qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 1)
"""Latched state, e.g. /hil/faults/set (transient local)."""
QOS_SENSOR = _qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE, 5)
"""The sensor-data profile (best effort, depth 5)."""
