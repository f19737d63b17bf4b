"""bridge_node: the node graph's sensors to the autopilot under test, and its actuators back.

A thin shell over ``link.feeder.FpgaFeeder`` (FPGA or software FPGA over the UDP link) and
``mavlink.hil_bridge.MavlinkHil`` (PX4 SITL over MAVLink HIL); either or both outputs are enabled by
parameters. Subscribes to the faulted sensor topics (``/hil/<imu>/batch`` chip-rate content or
``/hil/<imu>/imu``, ``/hil/<mag>/mag``, ``/hil/<baro>/pressure`` + ``temperature``, ``/hil/<gnss>/fix``
+ ``vel`` + ``status``), the latched ``/hil/faults/set`` (communication faults) and, for MAVLink
ground truth, ``/hil/truth``. Publishes ``/hil/actuators`` (hil_msgs/ActuatorCommand, source MAVLINK
or FPGA) and ``/hil/bridge/raw`` (hil_msgs/RawFrame of every transfer a communication fault acted
on, from the MAVLink path's buses and from the FPGA's RAW_TRANSFER reports).

Threads: the executor runs the subscriptions and a tick timer (TIME_SYNC, heartbeats, u-blox UART
output, raw frames, status log); one I/O thread waits on the sockets (MAVLink client, UDP link) and
publishes actuator commands the moment PX4 or the FPGA answers, so lockstep is not paced by a
timer. One lock guards the feeder and the MAVLink core. All sockets bind 127.0.0.1 unless the
address parameters say otherwise. MAV_CMD_INJECT_FAILURE from PX4 or a ground station runs on one
worker thread (in order) through the fault injector's services (``/hil/faults/list``, ``inject``,
``clear``; ``hil_faults.models.px4_failure.execute``), each call bounded by ``FAILURE_TIMEOUT_S``.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from functools import partial
from typing import Any

from geometry_msgs.msg import TwistWithCovarianceStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, MagneticField, NavSatFix, Temperature

from hil_adapter_bridge.conversions import (
    actuator_command_msg,
    baro_sample,
    gnss_solution,
    imu_chunk_from_batch,
    imu_chunk_from_imu,
    mag_sample,
    raw_frame_msg,
    stamp_to_ns,
)
from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.link.endpoint import LinkEndpoint
from hil_adapter_bridge.link.feeder import FpgaFeeder, pwm_to_controls
from hil_adapter_bridge.link.protocol import Role
from hil_adapter_bridge.link.samples import ImuChunk
from hil_adapter_bridge.mavlink.hil_bridge import MAX_BAROS, MAX_GPS, MAX_IMUS, MAX_MAGS, MavlinkHil
from hil_adapter_bridge.mavlink.server import HilServer
from hil_common.qos import QOS_COMMAND, QOS_LATCHED, QOS_RELIABLE, qos_named
from hil_common.rosenv import run_node
from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.airframe import load_airframe
from hil_faults.conversions import faults_from_set
from hil_faults.models import px4_failure
from hil_faults.px4_services import SERVICES, injector_calls
from hil_msgs.msg import ActuatorCommand, FaultSet, GnssStatus, ImuBatch, RawFrame, VehicleState

__all__ = ["FAILURE_TIMEOUT_S", "BridgeNode", "main"]

FAILURE_TIMEOUT_S = 3.0  # per fault injector service call of one MAV_CMD_INJECT_FAILURE [s]



def _d(description: str, read_only: bool = False, **kw: Any) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=read_only, **kw)


def _frange(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


def _irange(lo: int, hi: int) -> list[IntegerRange]:
    return [IntegerRange(from_value=lo, to_value=hi, step=1)]


class BridgeNode(Node):
    """Sensor topics -> FPGA link and/or MAVLink HIL; actuator outputs -> /hil/actuators."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("bridge_node", **kwargs)
        ro = True
        strs = ParameterType.PARAMETER_STRING_ARRAY
        self.declare_parameter("imus", ["imu0"], _d("IMU instances (ICM-20689 chips)", ro, type=strs))
        self.declare_parameter("mags", ["mag0"], _d("magnetometer instances (IST8310 chips)", ro, type=strs))
        self.declare_parameter("baros", ["baro0"], _d("barometer instances (MS5611 chips)", ro, type=strs))
        self.declare_parameter("gnss", ["gnss0"], _d("GNSS instances (u-blox M8N chips)", ro, type=strs))
        self.declare_parameter("imu_source", "batch", _d(
            "'batch': chip-rate /hil/<imu>/batch (8 kHz FIFO content); 'imu': /hil/<imu>/imu samples", ro))
        self.declare_parameter("sensor_qos", "reliable", _d(
            "QoS of the sensor subscriptions: 'reliable' (depth 100, the sensors' default) or 'sensor_data'", ro))
        self.declare_parameter("fpga_enabled", False, _d("send to an FPGA / the software FPGA over UDP", ro))
        self.declare_parameter("fpga_host", "127.0.0.1", _d("FPGA IPv4 address", ro))
        self.declare_parameter("fpga_port", 15400, _d("FPGA UDP port [1..65535]", ro, integer_range=_irange(1, 65535)))
        self.declare_parameter("local_host", "127.0.0.1", _d("address the link socket binds to", ro))
        self.declare_parameter("local_port", 15401, _d("UDP port the link socket binds to [0 = any, ..65535]", ro,
                                                        integer_range=_irange(0, 65535)))
        self.declare_parameter("fpga_time_rate", 1.0, _d(
            "TIME_SYNC rate: sim seconds per wall second for the FPGA clock (0 = hold, lockstep) [0..1000]",
            floating_point_range=_frange(0.0, 1000.0)))
        self.declare_parameter("mavlink_enabled", False, _d("serve PX4 SITL over MAVLink HIL (TCP)", ro))
        self.declare_parameter("mavlink_host", "127.0.0.1", _d("address the MAVLink TCP server listens on", ro))
        self.declare_parameter("mavlink_port", 4560, _d("base TCP port; PX4 instance n connects to port + n", ro,
                                                         integer_range=_irange(0, 65535)))
        self.declare_parameter("mavlink_instance", 0, _d("PX4 instance number [0..255]", ro,
                                                          integer_range=_irange(0, 255)))
        self.declare_parameter("mavlink_peer_host", "", _d(
            "the only client address that may own the MAVLink session ('' = the first client)", ro))
        self.declare_parameter("mavlink_rate_hz", 0.0, _d(
            "HIL_SENSOR rate [Hz] (PX4 SITL: 250); 0 = one per IMU message [0..10000]", ro,
            floating_point_range=_frange(0.0, 1e4)))
        self.declare_parameter("mavlink_use_chips", True, _d(
            "pass values through the chip emulators and PX4's driver loops (communication faults act)", ro))
        self.declare_parameter("utc_start", "2025-06-01T12:00:00+00:00", _d(
            "UTC at sim time 0 (ISO 8601 with offset), for GNSS time", ro))
        self.declare_parameter("geoid_separation_m", 0.0, _d(
            "geoid undulation [m]: MSL height = ellipsoid height - this [-200..200]", ro,
            floating_point_range=_frange(-200.0, 200.0)))
        self.declare_parameter("vehicle", "quad_x_f450", _d(
            "airframe (config/vehicles name or YAML path): its actuator count and channel roles", ro))
        self.declare_parameter("actuator_channels", 0, _d(
            "channels per ActuatorCommand; 0 = the vehicle's actuator count [0..16]", ro, integer_range=_irange(0, 16)))
        self.declare_parameter("pwm_min_us", 1000.0, _d("PWM width of 0 throttle / -1 [us] [500..2500]",
                                                         floating_point_range=_frange(500.0, 2500.0)))
        self.declare_parameter("pwm_max_us", 2000.0, _d("PWM width of full throttle / +1 [us] [500..2500]",
                                                         floating_point_range=_frange(500.0, 2500.0)))
        self.declare_parameter("pwm_disarmed_max_us", 950.0, _d(
            "widths at or below this are 'no output'; armed = any channel above it [us] [0..2500]",
            floating_point_range=_frange(0.0, 2500.0)))
        self.declare_parameter("pwm_centered_channels", [], _d(
            "channels mapped to -1..1 around the centre; empty = the vehicle's surfaces/steering; others 0..1",
            type=ParameterType.PARAMETER_INTEGER_ARRAY))
        self.declare_parameter("publish_raw", True, _d("publish /hil/bridge/raw for every faulted transfer"))
        self.declare_parameter("tick_period_s", 0.01, _d("period of the link/UART/raw-frame timer [s] [0.001..1]", ro,
                                                          floating_point_range=_frange(0.001, 1.0)))
        self.declare_parameter("status_period_s", 10.0, _d("period of the status log line [s]; 0 = never [0..3600]",
                                                             floating_point_range=_frange(0.0, 3600.0)))
        self.add_on_set_parameters_callback(self._on_set)
        g = self.get_parameter
        try:
            self._configure(g)
        except BridgeError as exc:
            raise BridgeError(f"bridge_node: {exc}") from None

    # ------------------------------------------------------------------ setup
    def _configure(self, g: Any) -> None:
        self.imus = list(g("imus").value)
        self.mags = list(g("mags").value)
        self.baros = list(g("baros").value)
        self.gnss = list(g("gnss").value)
        src = str(g("imu_source").value)
        if src not in ("batch", "imu"):
            raise BridgeError(f"parameter 'imu_source' = {src!r} not allowed (allowed: batch, imu)")
        q = qos_named(str(g("sensor_qos").value), "sensor_qos", BridgeError)
        try:
            utc = datetime.fromisoformat(str(g("utc_start").value))
        except ValueError:
            raise BridgeError(f"parameter 'utc_start' = {g('utc_start').value!r} is not ISO 8601") from None
        if utc.tzinfo is None:
            raise BridgeError("parameter 'utc_start' needs a UTC offset, e.g. 2025-06-01T12:00:00+00:00")
        self.geoid_sep_m = float(g("geoid_separation_m").value)
        self._pwm = {k: float(g(k).value) for k in ("pwm_min_us", "pwm_max_us", "pwm_disarmed_max_us")}
        try:
            airframe = load_airframe(str(g("vehicle").value))
        except DynamicsError as exc:
            raise BridgeError(f"parameter 'vehicle': {exc}") from None
        self.n_channels = int(g("actuator_channels").value) or airframe.n_act
        self._throttle_channels = set(airframe.motor_indices())
        self._centered = [int(x) for x in g("pwm_centered_channels").value] or [
            i for i in range(airframe.n_act) if i not in self._throttle_channels]
        self.publish_raw = bool(g("publish_raw").value)
        self.status_period_s = float(g("status_period_s").value)
        self._lock = threading.Lock()
        self.faults = CommFaults()
        self._temps: dict[str, float] = {}
        self._gnss_parts: dict[str, dict[str, Any]] = {n: {} for n in self.gnss}
        self._sim_t_ns = 0
        self.feeder: FpgaFeeder | None = None
        self.mavlink: MavlinkHil | None = None
        self.server: HilServer | None = None
        if bool(g("fpga_enabled").value):
            ep = LinkEndpoint((str(g("local_host").value), int(g("local_port").value)),
                              (str(g("fpga_host").value), int(g("fpga_port").value)), role=Role.HOST)
            self.feeder = FpgaFeeder(ep, self.faults, self.imus, self.mags, self.baros, self.gnss, utc_start=utc,
                                     time_rate=float(g("fpga_time_rate").value))
        if bool(g("mavlink_enabled").value):
            port = int(g("mavlink_port").value) + int(g("mavlink_instance").value)
            self.server = HilServer(str(g("mavlink_host").value), port,
                                    peer_host=str(g("mavlink_peer_host").value) or None)
            self.mavlink = MavlinkHil(self.server, self.faults, imu=self.imus[:MAX_IMUS], mag=self.mags[:MAX_MAGS],
                                      baro=self.baros[:MAX_BAROS], gnss=self.gnss[:MAX_GPS],
                                      use_chips=bool(g("mavlink_use_chips").value),
                                      rate_hz=float(g("mavlink_rate_hz").value), utc_start=utc,
                                      motors=[f"motor{i}" for i in airframe.motor_indices()],
                                      inject_failure=self._inject_failure)
            self._failure_pool = ThreadPoolExecutor(1, thread_name_prefix="bridge-failure")
            self._fault_clients = {name: self.create_client(t, name) for t, name in SERVICES.items()}
        for name in self.imus:
            if src == "batch":
                self.create_subscription(ImuBatch, f"/hil/{name}/batch", partial(self._on_batch, name), q)
            else:
                self.create_subscription(Imu, f"/hil/{name}/imu", partial(self._on_imu, name), q)
                self.create_subscription(Temperature, f"/hil/{name}/temperature",
                                         partial(self._on_temp, name), q)
        for name in self.mags:
            self.create_subscription(MagneticField, f"/hil/{name}/mag", partial(self._on_mag, name), q)
        for name in self.baros:
            self.create_subscription(FluidPressure, f"/hil/{name}/pressure", partial(self._on_baro, name), q)
            self.create_subscription(Temperature, f"/hil/{name}/temperature", partial(self._on_temp, name), q)
        for name in self.gnss:
            self.create_subscription(NavSatFix, f"/hil/{name}/fix", partial(self._gnss_part, name, "fix"), q)
            self.create_subscription(TwistWithCovarianceStamped, f"/hil/{name}/vel",
                                     partial(self._gnss_part, name, "vel"), q)
            self.create_subscription(GnssStatus, f"/hil/{name}/status", partial(self._on_gnss_status, name), q)
        self.create_subscription(FaultSet, "/hil/faults/set", self._on_fault_set, QOS_LATCHED)
        if self.mavlink is not None:
            self.create_subscription(VehicleState, "/hil/truth", self._on_truth, QOS_RELIABLE)
        self.pub_cmd = self.create_publisher(ActuatorCommand, "/hil/actuators", QOS_COMMAND)
        self.pub_raw = self.create_publisher(RawFrame, "/hil/bridge/raw", QOS_RELIABLE)
        self.create_timer(float(g("tick_period_s").value), self._on_tick)
        self._next_status = time.monotonic() + self.status_period_s
        self._stop = threading.Event()
        self._io = threading.Thread(target=self._io_loop, name="bridge-io", daemon=True)
        self._io.start()
        outs = [f"FPGA link {self.feeder.endpoint.address} -> {self.feeder.endpoint.peer}" if self.feeder else "",
                f"MAVLink HIL on {self.server.address}" if self.server else ""]
        self.get_logger().info("outputs: " + (", ".join(o for o in outs if o) or "none (only RawFrames)"))

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        for p in params:
            if p.name in ("pwm_min_us", "pwm_max_us"):
                lo = p.value if p.name == "pwm_min_us" else self._pwm["pwm_min_us"]
                hi = p.value if p.name == "pwm_max_us" else self._pwm["pwm_max_us"]
                if not hi > lo:
                    return SetParametersResult(successful=False, reason="pwm_max_us must be > pwm_min_us")
            if p.name == "pwm_centered_channels" and any(int(c) < 0 or int(c) > 254 for c in p.value):
                return SetParametersResult(successful=False, reason="pwm_centered_channels: channel numbers 0..254")
        if not hasattr(self, "_pwm"):
            return SetParametersResult(successful=True)
        for p in params:
            if p.name in self._pwm:
                self._pwm[p.name] = float(p.value)
            elif p.name == "pwm_centered_channels":
                self._centered = [int(c) for c in p.value]
            elif p.name == "publish_raw":
                self.publish_raw = bool(p.value)
            elif p.name == "status_period_s":
                self.status_period_s = float(p.value)
            elif p.name == "fpga_time_rate" and self.feeder is not None:
                self.feeder.time_rate = float(p.value)
                self.feeder._last_sync_mono = None  # send the new rate at the next tick
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ sensor callbacks
    def _seen(self, t_ns: int) -> None:
        if t_ns > self._sim_t_ns:
            self._sim_t_ns = t_ns

    def _feed_imu(self, name: str, chunk: ImuChunk) -> None:
        with self._lock:
            self._seen(chunk.last_t_ns)
            if self.feeder is not None:
                self.feeder.on_imu(name, chunk)
            if self.mavlink is not None:
                self.mavlink.on_imu(chunk, name)

    def _on_batch(self, name: str, msg: ImuBatch) -> None:
        chunk = imu_chunk_from_batch(msg)
        if chunk is not None:
            self._feed_imu(name, chunk)

    def _on_imu(self, name: str, msg: Imu) -> None:
        chunk = imu_chunk_from_imu(msg, self._temps.get(name, 25.0))
        if chunk is not None:
            self._feed_imu(name, chunk)

    def _on_temp(self, name: str, msg: Temperature) -> None:
        self._temps[name] = float(msg.temperature)

    def _on_mag(self, name: str, msg: MagneticField) -> None:
        s = mag_sample(msg)
        if s is None:
            return
        with self._lock:
            self._seen(s.t_ns)
            if self.feeder is not None:
                self.feeder.on_mag(name, s)
            if self.mavlink is not None:
                self.mavlink.on_mag(s, name)

    def _on_baro(self, name: str, msg: FluidPressure) -> None:
        s = baro_sample(msg, self._temps.get(name, 20.0))
        if s is None:
            return
        with self._lock:
            self._seen(s.t_ns)
            if self.feeder is not None:
                self.feeder.on_baro(name, s)
            if self.mavlink is not None:
                self.mavlink.on_baro(s, name)

    def _gnss_part(self, name: str, kind: str, msg: Any) -> None:
        self._gnss_parts[name][kind] = msg

    def _on_gnss_status(self, name: str, msg: GnssStatus) -> None:
        parts = self._gnss_parts[name]
        t = int(msg.t_ns) if msg.t_ns else stamp_to_ns(msg.header.stamp)
        fix = parts.get("fix")
        vel = parts.get("vel")
        fix = fix if fix is not None and stamp_to_ns(fix.header.stamp) == t else None
        vel = vel if vel is not None and stamp_to_ns(vel.header.stamp) == t else None
        sol = gnss_solution(msg, fix, vel, self.geoid_sep_m)
        with self._lock:
            self._seen(t)
            if self.feeder is not None:
                self.feeder.on_gnss(name, sol)
            if self.mavlink is not None:
                self.mavlink.on_gnss(sol, name)

    def _on_truth(self, msg: VehicleState) -> None:
        if self.mavlink is None or self.mavlink.gt_interval_ns is None:
            return
        with self._lock:
            self.mavlink.on_truth(int(msg.t_ns), tuple(msg.quat_wxyz), tuple(msg.omega_frd_radps), msg.lat_deg,
                                  msg.lon_deg, msg.alt_m, tuple(msg.vel_ned_mps), tuple(msg.specific_force_frd_mps2))

    def _on_fault_set(self, msg: FaultSet) -> None:
        try:
            faults = faults_from_set(msg)
        except Exception as exc:  # noqa: BLE001 - a malformed set must not stop the bridge
            self.get_logger().error(f"FaultSet revision {msg.revision} refused: {exc}")
            return
        with self._lock:
            if self.feeder is not None:
                self.feeder.set_faults(faults, int(msg.revision))
            else:
                self.faults.set_faults(faults, int(msg.revision))
        n = len(self.faults.injector.faults)
        self.get_logger().info(f"FaultSet revision {msg.revision}: {n} communication fault(s) for "
                               f"{', '.join(self.faults.targets) or 'no target'}")

    # ------------------------------------------------------------------ periodic and I/O
    def _on_tick(self) -> None:
        with self._lock:
            if self.feeder is not None:
                self.feeder.tick(self._sim_t_ns, time.monotonic_ns())
            records = self.faults.take_records() + (self.feeder.take_records() if self.feeder else [])
        if self.publish_raw:
            for r in records:
                self.pub_raw.publish(raw_frame_msg(r))
        if self.status_period_s > 0 and time.monotonic() >= self._next_status:
            self._next_status = time.monotonic() + self.status_period_s
            self.get_logger().info(self.status_line())

    def status_line(self) -> str:
        parts = []
        if self.feeder is not None:
            c = self.feeder.endpoint.stats.counters()
            alive = "alive" if self.feeder.endpoint.peer_alive(3.0) else "silent for 3 s"
            parts.append(f"link tx {c['tx_datagrams']} rx {c['rx_ok']} lost {c['lost']} corrupted {c['corrupted']} "
                         f"malformed {c['malformed']} foreign {c['foreign']} (not from {self.feeder.endpoint.peer}); "
                         f"fpga {alive}, its counters {self.feeder.remote_status}")
        if self.server is not None and self.mavlink is not None:
            s, m = self.server.stats, self.mavlink.stats
            parts.append(f"mavlink {'connected ' + str(self.server.peer) if self.server.connected else 'waiting'} "
                         f"steps {m.steps} controls {m.controls} commands {m.commands} "
                         f"(unsupported {m.commands_unsupported}) bad {s.bad_data + s.unknown}; sessions "
                         f"{s.connections} refused {s.refused} dropped {s.disconnects}")
        return "; ".join(parts) or "no output enabled"

    def _io_loop(self) -> None:
        import select

        while not self._stop.is_set():
            socks: list[Any] = []
            if self.server is not None:
                try:
                    socks += self.server.sockets()
                except OSError:
                    pass
            if self.feeder is not None:
                socks.append(self.feeder.endpoint)
            if not socks:
                self._stop.wait(0.1)
                continue
            try:
                select.select(socks, [], [], 0.05)
            except (OSError, ValueError):
                self._stop.wait(0.01)
                continue
            try:
                self._io_once()
            except Exception as exc:  # noqa: BLE001 - the I/O thread must survive any peer
                self.get_logger().error(f"bridge I/O: {exc!r}", throttle_duration_sec=5.0)

    def _io_once(self) -> None:
        cmds = []
        if self.mavlink is not None:
            for c in self.mavlink.poll():
                cmds.append(actuator_command_msg(c.time_usec * 1000, self._channels(c.controls),
                                                 ActuatorCommand.SOURCE_MAVLINK, c.armed, c.lockstep))
        if self.feeder is not None:
            with self._lock:
                caps = self.feeder.poll()
            for cap in caps:
                controls, armed = pwm_to_controls(cap.pwm_us, pwm_min_us=self._pwm["pwm_min_us"],
                                                  pwm_max_us=self._pwm["pwm_max_us"],
                                                  disarmed_max_us=self._pwm["pwm_disarmed_max_us"],
                                                  centered_channels=self._centered)
                cmds.append(actuator_command_msg(cap.t_ns, self._channels(controls), ActuatorCommand.SOURCE_FPGA,
                                                 armed, False))
        for m in cmds:
            self.pub_cmd.publish(m)

    # ------------------------------------------------------------------ PX4 failure command
    def _inject_failure(self, plan: px4_failure.Plan, done: Any) -> None:
        self._failure_pool.submit(self._run_failure, plan, done)

    def _call(self, client: Any, request: Any) -> Any:
        """One service call from the worker thread (the executor delivers the answer)."""
        if not client.wait_for_service(timeout_sec=FAILURE_TIMEOUT_S):
            raise TimeoutError(f"no {client.srv_name} service within {FAILURE_TIMEOUT_S:g} s (is fault_injector "
                               "running?)")
        answered = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: answered.set())
        if not answered.wait(FAILURE_TIMEOUT_S) or future.result() is None:
            raise TimeoutError(f"{client.srv_name}: no answer within {FAILURE_TIMEOUT_S:g} s")
        return future.result()

    def _run_failure(self, plan: px4_failure.Plan, done: Any) -> None:
        calls = injector_calls(lambda _t, name, req: self._call(self._fault_clients[name], req))
        try:
            out = px4_failure.execute(plan, *calls)
            result, reason = out.result, out.reason
        except Exception as exc:  # noqa: BLE001 - the command gets an answer whatever happened
            result, reason = px4_failure.RESULT_FAILED, str(exc)
        self.get_logger().info(f"MAV_CMD_INJECT_FAILURE {plan.unit} {plan.ftype} on {', '.join(plan.targets)}: "
                               f"result {result}: {reason}")
        done(result, reason)

    def _channels(self, controls: Any) -> list[float]:
        """The first ``n_channels`` outputs (zero-padded): the airframe's channel order."""
        c = [float(x) for x in controls][:self.n_channels]
        return c + [0.0] * (self.n_channels - len(c))

    def destroy_node(self) -> None:
        if hasattr(self, "_stop"):
            self._stop.set()
            self._io.join(timeout=2.0)
        pool = getattr(self, "_failure_pool", None)
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        server, feeder = getattr(self, "server", None), getattr(self, "feeder", None)
        if server is not None:
            server.close()
        if feeder is not None:
            feeder.endpoint.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    status = run_node(BridgeNode, args, errors=(BridgeError,))
    if status:
        raise SystemExit(status)

if __name__ == "__main__":  # pragma: no cover
    main()
