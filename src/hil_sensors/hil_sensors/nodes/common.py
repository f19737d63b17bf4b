"""What the four sensor nodes share: parameters, truth buffer, sim-stamp sampling, faults.

A sensor node is a thin shell over its pure model. It subscribes ``/hil/truth``
(``hil_msgs/VehicleState``) and ``/hil/faults/set`` (``hil_msgs/FaultSet``, latched), keeps a short
truth history, and whenever truth has reached one or more points of the sensor's own sample grid
(``k / rate_hz`` in sim time, independent of message arrival), calls ``model.measure`` on those
times and publishes one message set per sample, stamped with the sample time. Faults are data: the
latest FaultSet is handed to the model, which applies those aimed at this instance at the samples
whose stamps fall in their windows, so onset is sample-exact however late the set arrives.

Parameters (all read-only: a change needs a restart, because the model and its random streams are
built from them): ``instance`` (sensor name, topic prefix and frame id), ``chip`` (chip name in
config/sensors or a YAML path), ``rate_hz`` (0 = the chip file's rate), ``seed``, ``qos``
(``reliable`` = reliable depth 100, the project default for /hil/*, or ``sensor_data`` = best effort
depth 5) for the published topics, ``truth_qos`` for the truth subscription, ``batch_size``
(samples per model call; >1 trades latency for CPU; a partial batch is published once no truth
has arrived for ``batch_flush_s`` wall seconds, so a paused or finished stream leaves nothing behind).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

from hil_common import rosenv
from hil_common.qos import QOS_LATCHED, QOS_NAMES, QOS_RELIABLE, QOS_SENSOR_DATA
from hil_common.qos import qos_named as _qos_named
from hil_dynamics.conversions import truth_from_msgs
from hil_faults.conversions import faults_from_set
from hil_msgs.msg import FaultLabel, FaultSet, VehicleState
from hil_sensors.conversions import LABEL_QUANTITY, label_msg
from hil_sensors.errors import SensorError
from hil_sensors.models.config import SensorConfig, load_chip

__all__ = ["QOS_RELIABLE", "QOS_SENSOR_DATA", "SensorNode", "qos_named", "run_node"]


def qos_named(name: str) -> Any:
    """The profile a sensor node's ``qos``/``truth_qos`` parameter names (hil_common.qos)."""
    return _qos_named(name, "qos", SensorError)


class SensorNode(Node):
    """Base of the sensor nodes; subclasses build the model and publish one sample."""

    KIND = ""  # imu | mag | baro | gnss
    DEFAULT_CHIP = ""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        ro = {"read_only": True}
        self.declare_parameter("instance", f"{self.KIND}0", ParameterDescriptor(
            description="sensor instance: topic prefix /hil/<instance>/, frame id and fault target", **ro))
        self.declare_parameter("chip", self.DEFAULT_CHIP, ParameterDescriptor(
            description="chip file: a name in config/sensors (e.g. icm20689) or a path to a YAML file", **ro))
        self.declare_parameter("rate_hz", 0.0, ParameterDescriptor(
            description="sample (publish) rate [Hz], > 0; 0 = the chip file's rate", **ro))
        self.declare_parameter("seed", 0, ParameterDescriptor(
            description="seed of the model's random streams (same seed = same numbers)",
            integer_range=[IntegerRange(from_value=0, to_value=2**62, step=1)], **ro))
        self.declare_parameter("qos", "reliable", ParameterDescriptor(
            description="published topics: 'reliable' (reliable, depth 100) or 'sensor_data' (best effort, depth 5)",
            **ro))
        self.declare_parameter("truth_qos", "reliable", ParameterDescriptor(
            description="/hil/truth subscription: 'reliable' or 'sensor_data' (match the publisher)", **ro))
        self.declare_parameter("batch_size", 1, ParameterDescriptor(
            description="samples per model call [1..1000]; > 1 saves CPU and delays publishing by that many samples",
            integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)], **ro))
        self.declare_parameter("batch_flush_s", 0.1, ParameterDescriptor(
            description="with batch_size > 1: publish a partial batch after this many wall seconds [s] "
                        "without new truth (a paused or ended stream), 0.01..10", **ro))
        self.add_on_set_parameters_callback(self._on_set)
        self._validate_all()
        p = self.get_parameters(["instance", "chip", "rate_hz", "seed", "qos", "truth_qos", "batch_size"])
        self.instance = str(p[0].value)
        self.cfg = self._load_config(str(p[1].value), float(p[2].value))
        self.seed = int(p[3].value)
        self.rng = np.random.default_rng(self.seed)
        self.pub_qos = qos_named(str(p[4].value))
        truth_qos = qos_named(str(p[5].value))
        self.batch_size = int(p[6].value)
        self.period_ns = int(round(1e9 / self.cfg.rate_hz))
        self.model = self.build_model()
        self._rows: deque[VehicleState] = deque()
        self._next_k: int | None = None
        self.samples_published = 0
        self.batch_flush_s = float(self.get_parameter("batch_flush_s").value)
        self._last_truth_wall = 0.0
        if self.batch_size > 1:  # a steady-clock timer: sim time stops with the truth stream
            self.create_timer(self.batch_flush_s / 2, self._flush_stale, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_subscription(VehicleState, "/hil/truth", self._on_truth, truth_qos)
        self.create_subscription(FaultSet, "/hil/faults/set", self._on_faults, QOS_LATCHED)
        self.topic = f"/hil/{self.instance}"

    # ------------------------------------------------------------------ parameters
    def _check(self, name: str, value: Any) -> str | None:
        if name == "instance" and (not isinstance(value, str) or not value or not value.replace("_", "").isalnum()):
            return f"parameter 'instance': must be a non-empty name of letters, digits and '_', got {value!r}"
        if name == "rate_hz" and (not isinstance(value, (int, float)) or value < 0 or not math.isfinite(value)):
            return f"parameter 'rate_hz': must be >= 0 (0 = chip file's rate), got {value!r}"
        if name in ("qos", "truth_qos") and value not in QOS_NAMES:
            return f"parameter '{name}': unknown profile {value!r}; allowed values: {list(QOS_NAMES)}"
        if name == "batch_size" and (not isinstance(value, int) or not 1 <= value <= 1000):
            return f"parameter 'batch_size': must be an integer in [1, 1000], got {value!r}"
        if name == "batch_flush_s" and (isinstance(value, bool) or not isinstance(value, (int, float))
                                        or not 0.01 <= value <= 10.0):
            return f"parameter 'batch_flush_s': must be a number of seconds in [0.01, 10], got {value!r}"
        return None

    def _on_set(self, params: Sequence[Parameter]) -> SetParametersResult:
        for prm in params:
            reason = self._check(prm.name, prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _validate_all(self) -> None:
        for name in ("instance", "rate_hz", "qos", "truth_qos", "batch_size", "batch_flush_s"):
            reason = self._check(name, self.get_parameter(name).value)
            if reason:
                raise SensorError(reason)

    def _load_config(self, chip: str, rate_hz: float) -> SensorConfig:
        cfg = load_chip(chip)
        if cfg.kind != self.KIND:
            raise SensorError(f"parameter 'chip': {cfg.path} is a {cfg.kind!r} chip, this node needs kind {self.KIND!r}")
        if rate_hz > 0:
            from dataclasses import replace

            cfg = replace(cfg, rate_hz=rate_hz)
        return cfg

    # ------------------------------------------------------------------ subclass interface
    def build_model(self) -> Any:
        raise NotImplementedError

    def lookback_ns(self) -> int:
        """How much truth before a sample time the model needs (IMU: one period; GNSS: latency)."""
        return self.period_ns

    def publish_samples(self, sample: Any) -> None:
        raise NotImplementedError

    def label_of(self, sample: Any, k: int) -> FaultLabel:
        """The ``hil_msgs/FaultLabel`` of sample ``k`` of ``sample`` (target and frame id: the instance)."""
        return label_msg(sample.labels, k, int(sample.t_ns[k]), self.instance, LABEL_QUANTITY[self.KIND],
                         self.instance)

    # ------------------------------------------------------------------ callbacks
    def _on_faults(self, msg: FaultSet) -> None:
        try:
            faults = faults_from_set(msg)
        except Exception as exc:  # a malformed set changes nothing  # noqa: BLE001
            self.get_logger().error(f"FaultSet revision {msg.revision} ignored: {exc}")
            return
        self.model.set_faults(faults)

    def _on_truth(self, msg: VehicleState) -> None:
        t_new = int(msg.t_ns)
        if self._rows and t_new <= int(self._rows[-1].t_ns):
            self.get_logger().warn(f"truth t_ns={t_new} not after the previous one: dropped")
            return
        self._rows.append(msg)
        self._last_truth_wall = time.monotonic()
        if self._next_k is None:
            self._next_k = -(-t_new // self.period_ns)  # first grid point at or after the first truth
        last_k = t_new // self.period_ns
        n_due = last_k - self._next_k + 1
        if n_due >= self.batch_size:
            self._process(self._next_k, last_k)
            self._next_k = last_k + 1
        self._trim()

    def _flush_stale(self) -> None:
        """Publish the due samples of a partial batch when the truth stream has gone quiet."""
        if self._next_k is None or not self._rows or time.monotonic() - self._last_truth_wall < self.batch_flush_s:
            return
        last_k = int(self._rows[-1].t_ns) // self.period_ns
        if last_k >= self._next_k:
            self._process(self._next_k, last_k)
            self._next_k = last_k + 1
            self._trim()

    def _trim(self) -> None:
        assert self._next_k is not None
        keep_from = self._next_k * self.period_ns - self.lookback_ns() - self.period_ns
        while len(self._rows) > 2 and int(self._rows[1].t_ns) <= keep_from:
            self._rows.popleft()

    def _process(self, k0: int, k1: int) -> None:
        times = np.arange(k0, k1 + 1, dtype=np.int64) * self.period_ns
        try:
            truth = truth_from_msgs(list(self._rows))
            sample = self.model.measure(truth, times, self.rng)
        except (SensorError, ValueError) as exc:  # a malformed truth message or a model refusal
            self.get_logger().error(f"samples {times[0]}..{times[-1]} ns not produced: {exc}")
            return
        self.publish_samples(sample)
        self.samples_published += len(times)


def _report_count(node: Node) -> None:
    import sys

    print(f"{node.get_name()}: {getattr(node, 'samples_published', 0)} samples published", file=sys.stderr)


def run_node(factory: Callable[[], Node]) -> None:
    """``main()`` of a sensor node: hil_common's ``run_node``, printing the samples published at exit."""
    status = rosenv.run_node(factory, errors=(SensorError,), on_exit=_report_count)
    if status:
        raise SystemExit(status)
