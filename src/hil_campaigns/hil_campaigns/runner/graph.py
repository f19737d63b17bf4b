"""The ROS-graph run: recorder, fault_injector, the sensor nodes and dynamics_node in one process.

One SingleThreadedExecutor on a context of its own (``domain_id``), paced so nothing is dropped:
the bag holds the offline run's topics, and the payloads equal the offline run's
(test/hil_campaigns/test_runner_ros.py). A run that stops early (Ctrl-C, SIGTERM, a stall, an
error) still closes the bag, marked incomplete (``hil.incomplete``: the sim time reached, the reason).
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from hil_campaigns.bag import BagWriter
from hil_campaigns.campaign import Campaign, load_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.nodes.recorder import Recorder
from hil_campaigns.runner.messages import SENSOR_TOPICS
from hil_campaigns.runner.models import custom_data, plain, safe_name, sensor_seed, sim_kwargs
from hil_campaigns.runner.result import Progress, StageClock
from hil_common.rosenv import ensure_loopback_discovery
from hil_dynamics.nodes.dynamics_node import DynamicsNode
from hil_faults.nodes.fault_injector import FaultInjector
from hil_sensors.models.config import load_chip
from hil_sensors.nodes.baro_node import BaroNode
from hil_sensors.nodes.gnss_node import GnssNode
from hil_sensors.nodes.imu_node import ImuNode
from hil_sensors.nodes.mag_node import MagNode

__all__ = ["run_ros"]


def _ros_campaign_file(c: Campaign, directory: Path) -> Path:
    """A self-contained campaign file whose faults load to exactly ``c.faults`` (ids, seeds explicit)."""
    data = plain(dict(c.data))
    data.pop("base", None)
    data["seed"] = int(c.seed)
    data["duration_s"] = float(c.duration_s)
    data["faults"] = [f.to_dict(compact=False) for f in c.faults]
    path = directory / f"{safe_name(c.name)}.campaign.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    if load_campaign(path).faults != c.faults:  # pragma: no cover - the loader would have to change
        raise CampaignError(f"{path}: the written campaign does not load to the same faults")
    return path


def _ros_topics(c: Campaign) -> dict[str, str]:
    """The recorded topics of a ROS run: the offline run's topic set."""
    topics = {"/hil/truth": "hil_msgs/msg/VehicleState", "/hil/faults/set": "hil_msgs/msg/FaultSet",
              "/hil/faults/events": "hil_msgs/msg/FaultEvent"}
    for name, spec in c.sensors.items():
        for sfx, msgtype in SENSOR_TOPICS[spec.kind].items():
            topics[f"/hil/{name}/{sfx}"] = msgtype
    return topics


class _PublishCounter:
    """Counts what the nodes of the run publish, per topic (a thin wrapper on ``Publisher.publish``)."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}

    def wrap(self, node: Any, initial: Mapping[str, int] | None = None) -> None:
        for pub in list(node.publishers):
            topic = pub.topic_name
            if not topic.startswith("/hil/"):
                continue
            self.counts[topic] = self.counts.get(topic, 0) + int((initial or {}).get(topic, 0))
            orig = pub.publish

            def publish(msg: Any, _orig: Any = orig, _topic: str = topic) -> None:
                _orig(msg)
                self.counts[_topic] += 1

            pub.publish = publish


def run_ros(c: Campaign, bag_path: Path, storage: str, progress: Progress | None, clock: StageClock,
             domain_id: int | None = None, timeout_s: float | None = None) -> BagWriter:
    """The node graph in one process on one SingleThreadedExecutor, paced so nothing is dropped.

    Nodes: recorder (every topic of the offline run, log time = header stamp), fault_injector (the
    campaign), one hil_sensors node per sensor (seed ``sensor_seed``, reliable QoS, sim time) and
    dynamics_node (lockstep, built-in controller, stops at ``duration_s``). The dynamics' timer
    starts once every sensor model holds the FaultSet, and is held whenever a recorded topic or the
    IMU has more than ``_MAX_LAG`` messages in flight (the subscriptions keep 100): no message is
    lost, so the models see the offline run's inputs. The run ends when the recorder has every
    message each node published.
    """
    ensure_loopback_discovery()
    kw = sim_kwargs(c)
    for i, f in enumerate(c.faults):  # dynamics_node has no rotor-effectiveness input (yet)
        if f.layer == "actuator":
            raise CampaignError(f"field 'faults[{i}].layer': actuator faults run offline only (mode 'ros': the "
                                "dynamics node cannot apply them); allowed: --mode offline", field=f"faults[{i}].layer")
    if not isinstance(kw["vehicle"], str):
        raise CampaignError("vehicle: mode 'ros' needs a vehicle name from config/vehicles (dynamics_node takes a name)")
    for name, spec in c.sensors.items():
        if spec.kind == "gnss" and spec.fidelity and load_chip(spec.chip).fidelity != spec.fidelity:
            raise CampaignError(f"sensors.{name}.fidelity: {spec.fidelity!r} differs from the chip file's; "
                             "gnss_node takes the fidelity from the chip file (mode 'ros')")
    duration_ns = int(round(c.duration_s * 1e9))
    steps = int(round(c.duration_s * c.physics_rate_hz))
    last_truth_ns = int(round((steps - 1) * 1e9 / c.physics_rate_hz))
    deadline = time.monotonic() + (timeout_s if timeout_s is not None else 120.0 + 200.0 * c.duration_s)
    campaign_file = _ros_campaign_file(c, bag_path.parent)
    topics = _ros_topics(c)
    sim = [Parameter("use_sim_time", value=True)]

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    # rclpy's own SIGTERM handler only shuts its default context down: this run would go on to its end.
    # Both stop signals raise at once (to leave a blocking wait) AND are remembered: a raise that lands
    # in a __del__ (rclpy's Future.__del__) is swallowed by Python, so the run loop raises it again.
    stop_signals: list[int] = []

    def on_stop_signal(signum: int, frame: Any) -> None:
        stop_signals.append(signum)
        _raise_stop(signum)

    main_thread = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, on_stop_signal) if main_thread else None
    old_int = signal.signal(signal.SIGINT, on_stop_signal) if main_thread else None
    nodes: list[Any] = []
    executor = SingleThreadedExecutor(context=context)
    recorder = None
    dyn = None
    try:
        with clock("ros setup"):
            # no parameter services: 6 services per node would be in every wait set of the executor
            lean = {"context": context, "start_parameter_services": False}
            recorder = Recorder(**lean, custom_data=custom_data(c, "ros"), parameter_overrides=[
                Parameter("output", value=str(bag_path)), Parameter("storage", value=storage),
                Parameter("types", value=[f"{t}={m}" for t, m in topics.items()]), Parameter("topics", value=[""]),
                Parameter("stamp_source", value="header"), Parameter("status_period_s", value=0.0), *sim])
            nodes.append(recorder)
            counter = _PublishCounter()
            injector = FaultInjector(**lean, parameter_overrides=[
                Parameter("campaign", value=str(campaign_file)), *sim])
            nodes.append(injector)
            counter.wrap(injector, {"/hil/faults/set": 1, "/hil/faults/events": len(c.faults)})
            classes = {"imu": ImuNode, "mag": MagNode, "baro": BaroNode, "gnss": GnssNode}
            sensors = []
            have_faults: set[str] = set()
            for name, spec in c.sensors.items():
                node = classes[spec.kind](**lean, cli_args=["--ros-args", "-r", f"__node:={name}"],
                                          parameter_overrides=[
                    Parameter("instance", value=name), Parameter("chip", value=spec.chip),
                    Parameter("rate_hz", value=float(spec.rate_hz or 0.0)),
                    Parameter("seed", value=sensor_seed(c.seed, name)), *sim,
                    *([Parameter("start_epoch_utc", value=str(c.start_epoch or ""))] if spec.kind == "gnss" else [])])
                orig = node.model.set_faults

                def set_faults(faults: Any, _orig: Any = orig, _name: str = name) -> None:
                    _orig(faults)
                    have_faults.add(_name)

                node.model.set_faults = set_faults
                counter.wrap(node)
                sensors.append(node)
                nodes.append(node)
            dyn = DynamicsNode(**lean, parameter_overrides=[
                Parameter("vehicle", value=kw["vehicle"]), Parameter("rate_hz", value=kw["rate_hz"]),
                Parameter("home_lat_deg", value=float(c.home.lat_deg)),
                Parameter("home_lon_deg", value=float(c.home.lon_deg)),
                Parameter("home_alt_m", value=float(c.home.alt_m)),
                Parameter("task", value=yaml.safe_dump(kw["task"])), Parameter("seed", value=int(c.seed)),
                Parameter("mode", value="lockstep"), Parameter("wind", value=yaml.safe_dump(kw["wind"])),
                Parameter("ambient", value=yaml.safe_dump(kw["ambient"]) if kw["ambient"] else ""),
                Parameter("start_epoch_utc", value=str(kw["start_epoch_utc"] or "")),
                Parameter("use_external_actuators", value="false"), Parameter("odom_rate_hz", value=0.0),
                Parameter("max_speed_factor", value=1.0), Parameter("duration_s", value=float(c.duration_s))])
            dyn.timer.cancel()
            nodes.append(dyn)
            counter.wrap(dyn)
            for node in nodes:
                executor.add_node(node)
        grids = {node.instance: _grid_len(node.period_ns, last_truth_ns) for node in sensors}
        imu_nodes = [n for n in sensors if n.KIND == "imu"]

        watched = [t for t in counter.counts if t in topics]

        def lag() -> int:
            rec, pub = recorder.counts, counter.counts
            worst = max((pub[t] - rec.get(t, 0) for t in watched), default=0)
            for node in imu_nodes:  # the IMU samples every truth step: its backlog in truth messages
                worst = max(worst, dyn.steps - node.samples_published)
            return worst

        with clock("ros run"):
            _spin_until(executor, lambda: len(have_faults) == len(sensors)
                        and recorder.counts.get("/hil/faults/set", 0) >= 1, deadline,
                        "the sensor nodes did not get the FaultSet")
            dyn.timer.reset()
            held = False
            last_report = -1.0
            while True:
                executor.spin_once(timeout_sec=0.001)  # one callback, then the backlog check
                if stop_signals:
                    _raise_stop(stop_signals[0])
                backlog = lag()
                if not held and backlog > _MAX_LAG:
                    dyn.timer.cancel()
                    held = True
                elif held and backlog <= _RESUME_LAG:
                    dyn.timer.reset()
                    held = False
                t_s = dyn.sim.t_ns * 1e-9
                if progress and t_s - last_report >= 0.05 * c.duration_s:
                    last_report = t_s
                    progress("ros", min(t_s, c.duration_s), c.duration_s)
                if dyn.sim.t_ns >= duration_ns - 1 and dyn.steps >= steps and backlog == 0 and all(
                        node.samples_published >= grids[node.instance] for node in sensors):
                    break
                if time.monotonic() > deadline:
                    raise CampaignError(f"mode 'ros': the graph stalled at t = {t_s:.3f} s (backlog {backlog}; "
                                     f"recorded {sum(recorder.counts.values())} of {sum(counter.counts.values())})")
            _spin_until(executor, lambda: all(recorder.counts.get(t, 0) >= n for t, n in counter.counts.items()
                                              if t in topics), deadline, "the recorder did not get every message")
        if progress:
            progress("ros", c.duration_s, c.duration_s)
        with clock("bag write"):
            recorder.close()
        return recorder.bag
    except BaseException as exc:
        if recorder is None:
            raise
        t_ns = int(dyn.sim.t_ns) if dyn is not None else 0
        reason = _stop_reason(exc, context)
        recorder.mark_incomplete(f"{reason} at t = {t_ns * 1e-9:.3f} s of {c.duration_s:g} s", t_ns)
        if isinstance(exc, KeyboardInterrupt | CampaignError):
            raise
        raise CampaignError(f"mode 'ros': {reason} at t = {t_ns * 1e-9:.3f} s of {c.duration_s:g} s; the bag "
                            f"{bag_path} is marked incomplete") from exc
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
        executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


class _Terminated(BaseException):
    """SIGTERM during a ROS-mode run (a BaseException, like KeyboardInterrupt: no handler swallows it)."""


def _raise_stop(signum: int) -> None:
    raise KeyboardInterrupt() if signum == signal.SIGINT else _Terminated()


def _stop_reason(exc: BaseException, context: Any) -> str:
    """Why a ROS-mode run stopped early, in a few words for the bag's ``hil.incomplete`` mark."""
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted (SIGINT)"
    if isinstance(exc, _Terminated):
        return "terminated (SIGTERM)"
    if not context.ok():  # rclpy's signal handler shut the context down (SIGTERM) or something else did
        return f"the ROS context was shut down (SIGTERM?; {type(exc).__name__})"
    if isinstance(exc, CampaignError):
        return f"stopped: {exc}"
    return f"failed: {type(exc).__name__}: {exc}"


_MAX_LAG = 30  # messages in flight per topic before the dynamics are held (subscriptions keep 100)
_RESUME_LAG = 5


def _grid_len(period_ns: int, last_truth_ns: int) -> int:
    return last_truth_ns // period_ns + 1


def _spin_until(executor: Any, condition: Callable[[], bool], deadline: float, what: str) -> None:
    while not condition():
        if time.monotonic() > deadline:
            raise CampaignError(f"mode 'ros': {what} in time")
        executor.spin_once(timeout_sec=0.01)


