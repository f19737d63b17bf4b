"""baro_node: the barometer model on the ROS graph.

Publishes per sample (100 Hz for the MS5611; sim stamp, frame id = instance):
``/hil/<baro>/pressure`` and ``/hil/<baro>/pressure_clean`` (sensor_msgs/FluidPressure [Pa],
variance from the noise model), ``/hil/<baro>/temperature`` (sensor_msgs/Temperature [degC], the
chip's reading) and ``/hil/<baro>/label`` (hil_msgs/FaultLabel). Parameters:
:mod:`hil_sensors.nodes.common`.
"""

from __future__ import annotations

from typing import Any

from sensor_msgs.msg import FluidPressure, Temperature

from hil_msgs.msg import FaultLabel
from hil_sensors.conversions import baro_msgs
from hil_sensors.models.baro import BaroModel
from hil_sensors.nodes.common import SensorNode, run_node

__all__ = ["BaroNode", "main"]


class BaroNode(SensorNode):
    KIND = "baro"
    DEFAULT_CHIP = "ms5611"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("baro_node", **kwargs)
        q = self.pub_qos
        self.pub_p = self.create_publisher(FluidPressure, f"{self.topic}/pressure", q)
        self.pub_clean = self.create_publisher(FluidPressure, f"{self.topic}/pressure_clean", q)
        self.pub_temp = self.create_publisher(Temperature, f"{self.topic}/temperature", q)
        self.pub_label = self.create_publisher(FaultLabel, f"{self.topic}/label", q)

    def build_model(self) -> BaroModel:
        return BaroModel(self.cfg, self.instance)

    def lookback_ns(self) -> int:
        return 0

    def publish_samples(self, sample: Any) -> None:
        m = self.model
        for k, (p, clean, temp) in enumerate(baro_msgs(sample, self.instance, m.variance_pa2,
                                                        m.temp_variance_degc2)):
            if p is not None:
                self.pub_p.publish(p)
            self.pub_clean.publish(clean)
            if temp is not None:
                self.pub_temp.publish(temp)
            self.pub_label.publish(self.label_of(sample, k))


def main() -> None:
    run_node(BaroNode)
