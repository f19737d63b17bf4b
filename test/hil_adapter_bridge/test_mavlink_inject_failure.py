"""MAV_CMD_INJECT_FAILURE over the MAVLink link (issue 15 "Must show": PX4 failure command).

A ground-station-side client (pymavlink's MAVLink 2 codec on a TCP socket to 127.0.0.1, as PX4's
``failure`` command via QGC or MAVSDK sends it) sends COMMAND_LONG 420 for every unit/type pair of
``hil_faults.models.px4_failure``'s table, then ``ok`` for the same unit, and checks each COMMAND_ACK
and the faults scheduled: first on the pure server (``MavlinkHil`` with ``inject_failure`` running
the table's ``execute`` on a real ``FaultSchedule`` in a thread), then end to end on a real
bridge_node and fault_injector (ListFaults).
"""

from __future__ import annotations

import itertools
import socket
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink2
from ros_helpers import new_context

from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.mavlink.hil_bridge import MavlinkHil
from hil_adapter_bridge.mavlink.server import HilServer
from hil_faults.models import px4_failure as px4
from hil_faults.models.schedule import FaultSchedule

try:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from hil_msgs.srv import ListFaults
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:
    from hil_adapter_bridge.nodes.bridge_node import BridgeNode
    from hil_faults.nodes.fault_injector import FaultInjector

IMUS, MAGS, BAROS, GNSS = ["imu0", "imu1"], ["mag0"], ["baro0"], ["gnss0"]
MOTORS = ["motor0", "motor1", "motor2", "motor3"]
TARGETS = {**{n: "imu" for n in IMUS}, "mag0": "mag", "baro0": "baro", "gnss0": "gnss"}
PAIRS = list(itertools.product(px4.UNITS, [t for t in px4.TYPES if t != "ok"]))


class Gcs:
    """The sender of the command: pymavlink's MAVLink 2 codec over TCP (system 255, QGC's id)."""

    def __init__(self, address: tuple[str, int]) -> None:
        self.sock = socket.create_connection(address, timeout=2.0)
        self.sock.setblocking(False)
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True
        self.chunks: list[tuple[int, str]] = []  # STATUSTEXT (id, text) in arrival order

    def inject(self, unit: float, ftype: float, instance: float) -> None:
        msg = self.mav.command_long_encode(1, 1, px4.MAV_CMD_INJECT_FAILURE, 0, float(unit), float(ftype),
                                           float(instance), 0, 0, 0, 0)
        self.sock.sendall(msg.pack(self.mav))

    def acks(self) -> list[object]:
        out = []
        try:
            data = self.sock.recv(65536)
        except BlockingIOError:
            return out
        for m in self.mav.parse_buffer(data) or []:
            if m.get_type() == "COMMAND_ACK":
                out.append(m)
            elif m.get_type() == "STATUSTEXT":
                self.chunks.append((m.id, m.text))
        return out

    @property
    def texts(self) -> list[str]:
        """The STATUSTEXTs, each one's chunks joined (MAVLink 2: one id, chunk_seq 0, 1, ...)."""
        out: dict[int, str] = {}
        for i, text in self.chunks:
            out[i] = out.get(i, "") + text
        return list(out.values())

    def close(self) -> None:
        self.sock.close()


def wait_ack(gcs: Gcs, pump, timeout_s: float = 5.0):  # type: ignore[no-untyped-def]
    """The next COMMAND_ACK (None after ``timeout_s``); ``pump()`` drives the server side meanwhile."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        pump()
        acks = gcs.acks()
        if acks:
            assert len(acks) == 1
            return acks[0]
    return None


class _Schedule:
    """The injector as a real FaultSchedule (validation, duplicate ids), now = 3 s, behind a lock (the
    answers come from other threads)."""

    def __init__(self) -> None:
        self.s = FaultSchedule(TARGETS)
        self.lock = threading.Lock()
        calls = px4.schedule_calls(self.s, lambda: 3.0)
        self.ids, self.inject, self.clear = (self._locked(c) for c in calls)

    def _locked(self, fn):  # type: ignore[no-untyped-def]
        def call(*args):  # type: ignore[no-untyped-def]
            with self.lock:
                return fn(*args)
        return call


@pytest.fixture
def pure():
    sched = _Schedule()

    def inject_failure(plan, done):  # type: ignore[no-untyped-def]
        def run() -> None:  # answered later, from another thread, as the bridge node does
            out = px4.execute(plan, sched.ids, sched.inject, sched.clear)
            done(out.result, out.reason)
        threading.Thread(target=run, daemon=True).start()

    server = HilServer("127.0.0.1", 0)
    hil = MavlinkHil(server, CommFaults(), imu=IMUS, mag=MAGS, baro=BAROS, gnss=GNSS, motors=MOTORS,
                     inject_failure=inject_failure)
    gcs = Gcs(server.address)
    yield hil, gcs, sched
    gcs.close()
    server.close()


def _expected(unit: str, ftype: str, instance: int) -> px4.Plan:
    return px4.plan(unit, ftype, instance, {"imu": IMUS, "mag": MAGS, "baro": BAROS, "gnss": GNSS, "motor": MOTORS})


def test_every_unit_type_pair_over_the_link_is_acked_and_scheduled_then_cleared_by_ok(pure):
    hil, gcs, sched = pure

    def pump() -> None:
        hil.poll(0.002)

    for unit, ftype in PAIRS:
        plan = _expected(unit, ftype, 1)
        gcs.inject(px4.UNITS[unit], px4.TYPES[ftype], 1)
        ack = wait_ack(gcs, pump)
        assert ack is not None, f"no COMMAND_ACK for failure {unit} {ftype}"
        assert ack.command == px4.MAV_CMD_INJECT_FAILURE and ack.target_system == 255
        assert ack.result == (mavlink2.MAV_RESULT_ACCEPTED if plan.faults else mavlink2.MAV_RESULT_UNSUPPORTED), \
            (unit, ftype, gcs.texts[-4:])
        scheduled = [f for f in sched.s.faults if f.fault_id.startswith(plan.prefixes)] if plan.faults else []
        assert [(f.target, f.layer, f.mode, f.quantity, f.magnitude) for f in scheduled] == \
            [(f.target, f.layer, f.mode, f.quantity, f.magnitude) for f in plan.faults]
        assert all(f.onset_s == 3.0 and f.duration_s == 0.0 for f in scheduled)  # now, until ok
        if not plan.faults:
            assert gcs.texts and gcs.texts[-1].startswith(f"failure: {unit} {ftype}: "), gcs.texts[-1:]
            continue
        gcs.inject(px4.UNITS[unit], px4.TYPES["ok"], 1)
        ack = wait_ack(gcs, pump)
        assert ack is not None and ack.result == mavlink2.MAV_RESULT_ACCEPTED
        assert sched.ids() == [], (unit, ftype)
    assert hil.stats.failures_injected == 2 * sum(1 for u, t in PAIRS if _expected(u, t, 1).faults)


def test_unknown_instance_is_denied_with_the_reason_in_a_statustext(pure):
    hil, gcs, sched = pure
    gcs.inject(px4.UNITS["accel"], px4.TYPES["stuck"], 3)
    ack = wait_ack(gcs, lambda: hil.poll(0.002))
    assert ack is not None and ack.result == mavlink2.MAV_RESULT_DENIED
    text = "".join(gcs.texts)
    assert "param3 instance 3" in text and "1 = imu0, 2 = imu1" in text  # chunks of one STATUSTEXT id
    assert sched.ids() == []
    gcs.inject(px4.UNITS["accel"], px4.TYPES["stuck"], 0)  # 0 = every IMU
    ack = wait_ack(gcs, lambda: hil.poll(0.002))
    assert ack is not None and ack.result == mavlink2.MAV_RESULT_ACCEPTED
    assert sorted(f.target for f in sched.s.faults) == ["imu0", "imu1"]


def test_without_an_injector_the_command_is_unsupported():
    server = HilServer("127.0.0.1", 0)
    hil = MavlinkHil(server, CommFaults(), imu="imu0")
    gcs = Gcs(server.address)
    try:
        gcs.inject(px4.UNITS["gyro"], px4.TYPES["off"], 1)
        ack = wait_ack(gcs, lambda: hil.poll(0.002))
        assert ack is not None and ack.result == mavlink2.MAV_RESULT_UNSUPPORTED
        assert "no fault injector" in "".join(gcs.texts)
    finally:
        gcs.close()
        server.close()


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")
def test_end_to_end_the_bridge_schedules_on_the_fault_injector_and_acks_only_after_it_accepted():
    ctx = new_context()  # a private domain (test/ros_helpers.py)
    nodes = []
    gcs = None
    try:
        injector = FaultInjector(context=ctx, parameter_overrides=[
            Parameter("time_base", value="start"), Parameter("targets", value=["imu0", "mag0", "baro0", "gnss0"])])
        bridge = BridgeNode(context=ctx, parameter_overrides=[
            Parameter("mavlink_enabled", value=True), Parameter("mavlink_port", value=0),
            Parameter("imus", value=["imu0", "imu1"]), Parameter("status_period_s", value=0.0)])
        test = rclpy.create_node("inject_failure_test", context=ctx)
        nodes = [injector, bridge, test]
        ex = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        lister = test.create_client(ListFaults, "/hil/faults/list")

        def spin() -> None:
            ex.spin_once(timeout_sec=0.005)

        def listed() -> list:  # type: ignore[type-arg]
            fut = lister.call_async(ListFaults.Request())
            deadline = time.monotonic() + 5.0
            while not fut.done() and time.monotonic() < deadline:
                spin()
            assert fut.done()
            return list(fut.result().faults)

        gcs = Gcs(bridge.server.address)
        gcs.inject(px4.UNITS["mag"], px4.TYPES["off"], 1)  # -> communication open on mag0's I2C bus
        ack = wait_ack(gcs, spin, 15.0)
        assert ack is not None and ack.result == mavlink2.MAV_RESULT_ACCEPTED, gcs.texts
        faults = listed()
        assert [(f.fault_id, f.target, f.layer, f.mode) for f in faults] == [
            ("px4-mag-mag0-off-1", "mag0", "communication", "open")]
        # the bridge serves imu1, the injector does not know it: DENIED with the injector's reason
        gcs.inject(px4.UNITS["gyro"], px4.TYPES["stuck"], 2)
        ack = wait_ack(gcs, spin, 15.0)
        assert ack is not None and ack.result == mavlink2.MAV_RESULT_DENIED
        assert "unknown target 'imu1'" in "".join(gcs.texts)
        assert [f.fault_id for f in listed()] == ["px4-mag-mag0-off-1"]
        gcs.inject(px4.UNITS["mag"], px4.TYPES["ok"], 1)
        ack = wait_ack(gcs, spin, 15.0)
        assert ack is not None and ack.result == mavlink2.MAV_RESULT_ACCEPTED
        assert listed() == []
    finally:
        if gcs is not None:
            gcs.close()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
