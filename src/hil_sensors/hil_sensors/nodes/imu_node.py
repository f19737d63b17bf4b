"""imu_node: the IMU model on the ROS graph.

Publishes per 1 kHz sample (sim stamp = sample time, frame id = instance, FLU, SI):
``/hil/<imu>/imu`` and ``/hil/<imu>/imu_clean`` (sensor_msgs/Imu, covariances from the noise
model, orientation not provided), ``/hil/<imu>/batch`` (hil_msgs/ImuBatch: the 8 gyro + 4 accel
FRD chip samples of the period, as they enter the FIFO), ``/hil/<imu>/temperature``
(sensor_msgs/Temperature, every ``temperature_decimation``-th sample) and ``/hil/<imu>/label``
(hil_msgs/FaultLabel). Parameters: see :mod:`hil_sensors.nodes.common`, plus
``temperature_decimation``.
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from sensor_msgs.msg import Imu, Temperature

from hil_msgs.msg import FaultLabel, ImuBatch
from hil_sensors.conversions import ImuMessages, by_sample, fill, imu_temperature_columns
from hil_sensors.models.imu import ImuModel
from hil_sensors.nodes.common import SensorNode, run_node

__all__ = ["ImuNode", "main"]


class ImuNode(SensorNode):
    KIND = "imu"
    DEFAULT_CHIP = "icm20689"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("imu_node", **kwargs)
        self.declare_parameter("temperature_decimation", 10, ParameterDescriptor(
            description="publish the die temperature every n-th sample [1..1000]",
            integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)], read_only=True))
        self.temp_every = int(self.get_parameter("temperature_decimation").value)
        q = self.pub_qos
        self.pub_imu = self.create_publisher(Imu, f"{self.topic}/imu", q)
        self.pub_clean = self.create_publisher(Imu, f"{self.topic}/imu_clean", q)
        self.pub_batch = self.create_publisher(ImuBatch, f"{self.topic}/batch", q)
        self.pub_temp = self.create_publisher(Temperature, f"{self.topic}/temperature", q)
        self.pub_label = self.create_publisher(FaultLabel, f"{self.topic}/label", q)
        self.accel_var = self.model.accel_variance
        self.gyro_var = self.model.gyro_variance
        t = self.cfg.temperature
        self.temp_var = t.noise_degc**2 + t.lsb_degc**2 / 12.0
        self._msgs = ImuMessages(self.instance, self.accel_var, self.gyro_var, self.model.gyro_dt_ns,
                                 self.model.accel_dt_ns, self.instance)

    def build_model(self) -> ImuModel:
        return ImuModel(self.cfg, self.instance)

    def publish_samples(self, sample: Any) -> None:
        temps = imu_temperature_columns(sample, self.model.period_ns, self.temp_every, self.temp_var)
        temp_of = by_sample(temps, len(sample))
        for k, (imu, clean, batch, label) in enumerate(self._msgs.messages(sample)):
            if imu is not None:
                self.pub_imu.publish(imu)
                self.pub_batch.publish(batch)
            self.pub_clean.publish(clean)
            j = temp_of[k]
            if j is not None:
                self.pub_temp.publish(fill(Temperature(), temps, j, self.instance))
            self.pub_label.publish(label)


def main() -> None:
    run_node(ImuNode)
