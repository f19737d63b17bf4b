"""gnss_node: a GNSS receiver (simple or constellation fidelity, from the chip file) on the ROS graph.

Publishes per solution (5 Hz for the M8N; sim stamp = solution time, frame id = instance):
``/hil/<gnss>/fix`` and ``/hil/<gnss>/fix_clean`` (sensor_msgs/NavSatFix, WGS84 deg and m above
the ellipsoid, diagonal ENU covariance from the receiver's accuracies; NaN and STATUS_NO_FIX
without a fix), ``/hil/<gnss>/vel`` (geometry_msgs/TwistWithCovarianceStamped, ENU m/s),
``/hil/<gnss>/status`` (hil_msgs/GnssStatus) and ``/hil/<gnss>/label`` (hil_msgs/FaultLabel).
Parameters: :mod:`hil_sensors.nodes.common` (the truth history kept covers the receiver latency).
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import TwistWithCovarianceStamped
from rcl_interfaces.msg import ParameterDescriptor
from sensor_msgs.msg import NavSatFix

from hil_msgs.msg import FaultLabel, GnssStatus
from hil_sensors.conversions import gnss_msgs
from hil_sensors.models.gnss_receivers import make_gnss_receiver
from hil_sensors.nodes.common import SensorNode, run_node

__all__ = ["GnssNode", "main"]


class GnssNode(SensorNode):
    KIND = "gnss"
    DEFAULT_CHIP = "ublox_m8n"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("gnss_node", **kwargs)
        q = self.pub_qos
        self.pub_fix = self.create_publisher(NavSatFix, f"{self.topic}/fix", q)
        self.pub_clean = self.create_publisher(NavSatFix, f"{self.topic}/fix_clean", q)
        self.pub_vel = self.create_publisher(TwistWithCovarianceStamped, f"{self.topic}/vel", q)
        self.pub_status = self.create_publisher(GnssStatus, f"{self.topic}/status", q)
        self.pub_label = self.create_publisher(FaultLabel, f"{self.topic}/label", q)

    def build_model(self) -> Any:
        if not self.has_parameter("start_epoch_utc"):
            self.declare_parameter("start_epoch_utc", "", ParameterDescriptor(
                description="UTC of sim time 0 (ISO-8601, e.g. 2018-02-11T12:00:00Z) placing the constellation "
                            "in the sky; '' = the chip file's constellation.start_epoch (constellation only)",
                read_only=True))
        epoch = str(self.get_parameter("start_epoch_utc").value or "")
        return make_gnss_receiver(self.cfg, self.instance, start_epoch_utc=epoch or None)

    def lookback_ns(self) -> int:
        return int(round(self.cfg.latency_s * 1e9)) + self.period_ns

    def publish_samples(self, sample: Any) -> None:
        for k, (fix, clean, vel, status) in enumerate(gnss_msgs(sample, self.instance)):
            if fix is not None:
                self.pub_fix.publish(fix)
            if vel is not None:
                self.pub_vel.publish(vel)
            self.pub_clean.publish(clean)
            self.pub_status.publish(status)
            self.pub_label.publish(self.label_of(sample, k))


def main() -> None:
    run_node(GnssNode)
