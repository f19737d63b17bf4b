"""End to end over loopback: sensor topics -> bridge_node -> UDP -> soft_fpga (own process) -> a driver.

The driver is PX4's driver loop (mavlink.px4_drivers) running over the software FPGA's virtual-bus
socket; communication faults are switched on and off by the fault_injector node's services.
Launch-free: own rclpy context on a private domain, all nodes on one SingleThreadedExecutor.
"""

from __future__ import annotations

import socket
import struct
import time

import numpy as np
import pytest
from ros_helpers import new_context
from soft_fpga_helpers import start_soft_fpga, stop_soft_fpga

try:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import FluidPressure, MagneticField, Temperature

    from hil_msgs.msg import ActuatorCommand, ImuBatch, RawFrame
    from hil_msgs.srv import ClearFault, InjectFault
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:  # the project's modules import unguarded: a broken import fails, never skips
    from hil_adapter_bridge.conversions import stamp_from_ns
    from hil_adapter_bridge.nodes.bridge_node import BridgeNode
    from hil_common.qos import QOS_RELIABLE
    from hil_faults.conversions import fault_to_msg
    from hil_faults.nodes.fault_injector import FaultInjector

from hil_adapter_bridge.buses.socket_server import VirtualBusClient
from hil_adapter_bridge.mavlink.px4_drivers import (
    ACCEL_MPS2_PER_LSB,
    GYRO_RADPS_PER_LSB,
    MAG_GAUSS_PER_LSB,
    Px4Icm20689Driver,
    Px4Ist8310Driver,
    Px4Ms5611Driver,
)
from hil_adapter_bridge.soft_fpga import RemoteI2cBus, RemoteSpiBus
from hil_faults.models.catalog import LINES
from hil_faults.models.fault import FaultCase

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]

GYRO = np.array([0.2, -0.1, 0.05])
ACCEL = np.array([0.3, 0.1, -9.7])
MAG_FRD_T = np.array([2.1e-5, 1.5e-6, 4.3e-5])


class Graph:
    def __init__(self, link_port: int) -> None:
        self.ctx = new_context()  # a private domain (test/ros_helpers.py)
        self.bridge = BridgeNode(context=self.ctx, parameter_overrides=[
            Parameter("fpga_enabled", value=True), Parameter("fpga_port", value=link_port),
            Parameter("local_port", value=0), Parameter("fpga_time_rate", value=0.0),
            Parameter("gnss", value=["gnss0"]), Parameter("status_period_s", value=0.0)])
        self.injector = FaultInjector(context=self.ctx, parameter_overrides=[
            Parameter("use_sim_time", value=True), Parameter("targets", value=["imu0", "mag0", "baro0", "gnss0"])])
        self.test = rclpy.create_node("bridge_fpga_test", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        for n in (self.bridge, self.injector, self.test):
            self.ex.add_node(n)
        q = QOS_RELIABLE
        self.pub_batch = self.test.create_publisher(ImuBatch, "/hil/imu0/batch", q)
        self.pub_mag = self.test.create_publisher(MagneticField, "/hil/mag0/mag", q)
        self.pub_p = self.test.create_publisher(FluidPressure, "/hil/baro0/pressure", q)
        self.pub_t = self.test.create_publisher(Temperature, "/hil/baro0/temperature", q)
        self.cmds: list[ActuatorCommand] = []
        self.raw: list[RawFrame] = []
        self.test.create_subscription(ActuatorCommand, "/hil/actuators", self.cmds.append, 10)
        self.test.create_subscription(RawFrame, "/hil/bridge/raw", self.raw.append, q)
        self.inject_cli = self.test.create_client(InjectFault, "/hil/faults/inject")
        self.clear_cli = self.test.create_client(ClearFault, "/hil/faults/clear")
        self.t_ms = 0
        self.published = 0

    def close(self) -> None:
        self.ex.shutdown()
        for n in (self.test, self.injector, self.bridge):
            n.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def spin_until(self, cond, timeout: float = 5.0) -> bool:  # type: ignore[no-untyped-def]
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.01)
        return bool(cond())

    def wait_matched(self) -> None:
        pubs = (self.pub_batch, self.pub_mag, self.pub_p, self.pub_t)
        assert self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs))

    def publish_ms(self, n: int) -> None:
        """n milliseconds of sensor data: 1 kHz ImuBatch (8 gyro + 4 accel), mag and baro at 100 Hz."""
        for _ in range(n):
            self.t_ms += 1
            t = self.t_ms * 1_000_000
            b = ImuBatch()
            b.header.stamp = stamp_from_ns(t)
            b.t0_ns, b.gyro_dt_ns, b.accel_dt_ns = t - 875_000, 125_000, 250_000
            b.gyro_frd_radps = np.tile(GYRO, 8).astype(np.float32).tolist()
            b.accel_frd_mps2 = np.tile(ACCEL, 4).astype(np.float32).tolist()
            b.temp_degc = 36.0
            self.pub_batch.publish(b)
            if self.t_ms % 10 == 0:
                m = MagneticField()
                m.header.stamp = stamp_from_ns(t)
                m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z = MAG_FRD_T * [1, -1, -1]  # FLU
                self.pub_mag.publish(m)
                tm = Temperature()
                tm.header.stamp, tm.temperature = stamp_from_ns(t), 22.0
                self.pub_t.publish(tm)
                p = FluidPressure()
                p.header.stamp, p.fluid_pressure = stamp_from_ns(t), 97000.0
                self.pub_p.publish(p)
            self.published += 1
            # let the bridge take each message before the next: the history is KEEP_LAST
            self.spin_until(lambda: self.bridge.feeder.stats.fifo_frames >= self.published, timeout=2.0)

    def call(self, client, req):  # type: ignore[no-untyped-def]
        assert client.wait_for_service(timeout_sec=5.0)
        fut = client.call_async(req)
        assert self.spin_until(fut.done)
        return fut.result()


def comm(fid: str, target: str, mode: str, line: str, **params: float) -> FaultCase:
    return FaultCase(fault_id=fid, target=target, layer="communication", mode=mode, onset_s=0.0, duration_s=0.0,
                     params={"line": LINES.index(line) + 1, **params})


@pytest.fixture(scope="module")
def chain():
    proc, eps = start_soft_fpga("--pwm-port", "0", "--no-gps-pty", stderr=True)
    g = Graph(eps["link"][1])
    bus = VirtualBusClient(tuple(eps["bus"]))
    try:
        g.wait_matched()
        yield g, bus, eps
    finally:
        bus.close()
        g.close()
        stop_soft_fpga(proc)


def fpga_clock(bus: VirtualBusClient) -> int:
    return bus.request(6).t_ns  # CLOCK


def wait_fpga_time(g: Graph, bus: VirtualBusClient, t_ns: int) -> None:
    assert g.spin_until(lambda: fpga_clock(bus) >= t_ns, timeout=5.0), (fpga_clock(bus), t_ns)


def test_a_px4_driver_reads_the_published_values_through_the_soft_fpga(chain):
    g, bus, _ = chain
    g.publish_ms(20)
    wait_fpga_time(g, bus, 19_000_000)
    t0 = fpga_clock(bus) // 1_000_000 * 1_000_000  # whole ms, so the 10 and 20 ms driver grids line up
    imu = Px4Icm20689Driver(RemoteSpiBus(bus, 0), 0, t0)
    mag = Px4Ist8310Driver(RemoteI2cBus(bus, 0), 0x0E, t0)
    baro = Px4Ms5611Driver(RemoteSpiBus(bus, 1), 0, t0)
    g.publish_ms(80)
    wait_fpga_time(g, bus, 99_000_000)
    # the virtual bus takes requests in time order across its buses: step the three drivers together
    gyro_rows, accel_rows, mags, baros = [], [], [], []
    for t in range(t0 + 1_000_000, fpga_clock(bus) + 1, 1_000_000):
        reading = imu.run_until(t)
        gyro_rows.append(reading.gyro_frd_radps)
        accel_rows.append(reading.accel_frd_mps2)
        mags += mag.run_until(t)
        baros += baro.run_until(t)
    gyro_all, accel_all = np.vstack(gyro_rows), np.vstack(accel_rows)
    assert len(gyro_all) >= 8 * 70
    assert np.all(np.abs(gyro_all - GYRO) <= GYRO_RADPS_PER_LSB)
    assert np.all(np.abs(accel_all - ACCEL) <= ACCEL_MPS2_PER_LSB)
    assert mags and np.all(np.abs(mags[-1][1] - MAG_FRD_T * 1e4) <= MAG_GAUSS_PER_LSB)
    assert baros and baros[-1][1] == pytest.approx(97000.0, abs=1.0) and baros[-1][2] == pytest.approx(22.0, abs=0.01)
    assert imu.counters.bad_transfer == 0 and imu.counters.fifo_overflow == 0
    c = g.bridge.feeder.endpoint.stats.counters()
    assert g.bridge.feeder.stats.fifo_frames == g.published == 100 and c["tx_errors"] == 0


def test_an_injected_open_miso_fault_reaches_the_driver_and_clearing_it_restores_the_chip(chain):
    g, bus, _ = chain
    who = lambda: bus.spi_transfer(0, 0, b"\xf5\x00")[1]  # noqa: E731 - WHO_AM_I over the virtual bus
    assert who() == 0x98
    r = g.call(g.inject_cli, InjectFault.Request(fault=fault_to_msg(comm("open-miso", "imu0", "open", "miso",
                                                                         bit_mask=0xFF))))
    assert r.accepted, r.reason
    assert g.spin_until(lambda: who() == 0x00, timeout=5.0)
    assert g.spin_until(lambda: any(f.chip == "icm20689" and "open-miso" in f.fault_ids for f in g.raw), timeout=5.0)
    raw = next(f for f in g.raw if f.chip == "icm20689")
    assert raw.bus == "spi" and bytes(raw.clean_data)[1] == 0x98 and bytes(raw.data) == b"\x00\x00"
    # the other chips are untouched
    assert bus.i2c_write_read(0, 0x0E, b"\x00", 1).payload == b"\x10"
    r = g.call(g.clear_cli, ClearFault.Request(fault_id="open-miso"))
    assert r.accepted and r.cleared == 1
    assert g.spin_until(lambda: who() == 0x98, timeout=5.0)


def test_a_bit_noise_fault_on_the_udp_line_is_counted_as_corrupted_by_the_fpga(chain):
    g, bus, eps = chain
    before = dict(g.bridge.feeder.remote_status)
    r = g.call(g.inject_cli, InjectFault.Request(fault=fault_to_msg(comm("udp-noise", "imu0", "noise", "udp",
                                                                         ber=0.01))))
    assert r.accepted, r.reason
    assert g.spin_until(lambda: bool(g.bridge.faults.for_target("imu0")), timeout=5.0)
    g.publish_ms(200)
    g.call(g.clear_cli, ClearFault.Request(all=True))
    def bad(st: dict) -> int:
        return st.get("corrupted", 0) + st.get("malformed", 0)

    assert g.spin_until(lambda: bad(g.bridge.feeder.remote_status) > bad(before) + 150, timeout=5.0)
    st = g.bridge.feeder.remote_status
    # a corrupted datagram's sequence number cannot be trusted, so its number also counts as lost
    assert st["lost"] - before.get("lost", 0) >= st["corrupted"] - before.get("corrupted", 0) - 5
    assert st["duplicated"] == 0


def test_pwm_widths_captured_by_the_fpga_become_an_actuator_command(chain):
    g, _, eps = chain
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.sendto(struct.pack("<4H", 1500, 1500, 2000, 900), tuple(eps["pwm"]))
    s.close()
    assert g.spin_until(lambda: any(c.source == ActuatorCommand.SOURCE_FPGA for c in g.cmds), timeout=5.0)
    cmd = next(c for c in g.cmds if c.source == ActuatorCommand.SOURCE_FPGA)
    assert list(cmd.controls) == pytest.approx([0.5, 0.5, 1.0, 0.0]) and cmd.armed and not cmd.lockstep
