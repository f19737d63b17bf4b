"""mag_node: the magnetometer model on the ROS graph.

Publishes per sample (50 Hz for the IST8310; sim stamp, frame id = instance, FLU, tesla):
``/hil/<mag>/mag`` and ``/hil/<mag>/mag_clean`` (sensor_msgs/MagneticField, covariance from the
noise model) and ``/hil/<mag>/label`` (hil_msgs/FaultLabel). Parameters: :mod:`hil_sensors.nodes.common`.
"""

from __future__ import annotations

from typing import Any

from sensor_msgs.msg import MagneticField

from hil_msgs.msg import FaultLabel
from hil_sensors.conversions import mag_msgs
from hil_sensors.models.mag import MagModel
from hil_sensors.nodes.common import SensorNode, run_node

__all__ = ["MagNode", "main"]


class MagNode(SensorNode):
    KIND = "mag"
    DEFAULT_CHIP = "ist8310"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("mag_node", **kwargs)
        q = self.pub_qos
        self.pub_mag = self.create_publisher(MagneticField, f"{self.topic}/mag", q)
        self.pub_clean = self.create_publisher(MagneticField, f"{self.topic}/mag_clean", q)
        self.pub_label = self.create_publisher(FaultLabel, f"{self.topic}/label", q)
        self.var = self.model.variance_t2

    def build_model(self) -> MagModel:
        return MagModel(self.cfg, self.instance)

    def lookback_ns(self) -> int:
        return 0

    def publish_samples(self, sample: Any) -> None:
        for k, (msg, clean) in enumerate(mag_msgs(sample, self.instance, self.var)):
            if msg is not None:
                self.pub_mag.publish(msg)
            self.pub_clean.publish(clean)
            self.pub_label.publish(self.label_of(sample, k))


def main() -> None:
    run_node(MagNode)
