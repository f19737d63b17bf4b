"""MAVLink HIL server with a scripted PX4 stand-in over loopback TCP: units, lockstep, reconnects, garbage."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from hil_adapter_bridge.chips.ubx import GnssSolution
from hil_adapter_bridge.link.commfaults import CommFaults
from hil_adapter_bridge.link.samples import BaroSample, ImuChunk, MagSample
from hil_adapter_bridge.mavlink import px4
from hil_adapter_bridge.mavlink.hil_bridge import MavlinkHil
from hil_adapter_bridge.mavlink.server import HilServer
from hil_adapter_bridge.mavlink.standin import Px4StandIn


def until(cond, server: HilServer | None = None, timeout_s: float = 3.0, standin: Px4StandIn | None = None):
    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        if server is not None:
            server.poll(0.005)
        if standin is not None:
            standin.poll(0.005)
    return cond()


@pytest.fixture
def server():
    s = HilServer("127.0.0.1", 0)
    yield s
    s.close()


def test_the_server_listens_on_loopback(server):
    assert server.address[0] == "127.0.0.1"


def test_a_lockstep_run_delivers_px4_units_and_gets_one_answer_per_step(server):
    px = Px4StandIn(*server.address, controls=lambda m: [0.6, 0.6, 0.6, 0.6])
    assert until(lambda: server.connected and server.heartbeat_seen, server)
    hil = MavlinkHil(server, CommFaults())
    controls = []
    for k in range(1, 201):
        t = k * 4_000_000  # 250 Hz steps, chip-rate chunks of 32 gyro / 16 accel samples
        if k % 3 == 0:
            hil.on_mag(MagSample(t, np.array([2e-5, 0.0, 4e-5]), 25.0))
            hil.on_baro(BaroSample(t, 100000.0, 15.0))
        if k % 25 == 0:
            hil.on_gnss(GnssSolution(t_ns=t, lat_deg=47.5, lon_deg=8.5, height_m=520.0, hmsl_m=470.0,
                                     vel_ned_mps=(3.0, 4.0, -1.0), h_acc_m=0.8, v_acc_m=1.2, num_sv=14))
        hil.on_imu(ImuChunk(t - 31 * 125_000, 125_000, 250_000, np.tile([0.0, 0.0, 0.5], (32, 1)),
                            np.tile([0.0, 0.0, -9.80665], (16, 1)), 30.0))
        n = len(controls)
        assert until(lambda n=n: bool(controls.extend(hil.poll()) or len(controls) > n), standin=px), k
    sensors = [m for m in px.received if m.get_type() == "HIL_SENSOR"]
    gps = [m for m in px.received if m.get_type() == "HIL_GPS"]
    assert len(sensors) == 200 and px.answered == 200 and len(controls) == 200
    assert [m.time_usec for m in sensors[:2]] == [4000, 8000] and {m.id for m in sensors} == {0}
    last = sensors[-1]
    assert last.zacc == pytest.approx(-9.80665, abs=0.005) and last.zgyro == pytest.approx(0.5, abs=1.1e-3)
    with_mag = [m for m in sensors if (m.fields_updated & px4.FIELDS_MAG) == px4.FIELDS_MAG]
    with_baro = [m for m in sensors if (m.fields_updated & px4.FIELDS_BARO) == px4.FIELDS_BARO]
    assert with_mag and with_mag[-1].xmag == pytest.approx(0.2, abs=1e-3) and with_mag[-1].zmag == pytest.approx(0.4, abs=1e-3)
    assert with_baro and with_baro[-1].abs_pressure == pytest.approx(1000.0, abs=0.01)
    assert with_baro[-1].temperature == pytest.approx(15.0, abs=0.01)
    assert len(gps) == 8
    assert (gps[-1].lat, gps[-1].alt, gps[-1].vn, gps[-1].ve, gps[-1].vel) == (475000000, 470000, 300, 400, 500)
    assert (gps[-1].eph, gps[-1].epv, gps[-1].satellites_visible, gps[-1].fix_type) == (80, 120, 14, 3)
    assert controls[-1].controls[:4] == (pytest.approx(0.6),) * 4 and controls[-1].armed and controls[-1].lockstep
    assert controls[-1].time_usec == sensors[-1].time_usec
    px.close()


def test_a_restarted_px4_is_picked_up_and_replaces_the_old_connection(server):
    first = Px4StandIn(*server.address)
    assert until(lambda: server.connected, server)
    second = Px4StandIn(*server.address)
    assert until(lambda: server.stats.replaced == 1, server)
    hil = MavlinkHil(server, CommFaults(), use_chips=False)
    hil.on_imu(ImuChunk(1_000_000, 125_000, 250_000, np.zeros((8, 3)), np.zeros((4, 3)), 20.0))
    assert second.wait_for("HIL_SENSOR", 1, 2.0)
    first.close()
    second.close()
    assert until(lambda: not server.connected, server)
    third = Px4StandIn(*server.address)
    assert until(lambda: server.connected, server)
    hil.on_imu(ImuChunk(2_000_000, 125_000, 250_000, np.zeros((8, 3)), np.zeros((4, 3)), 20.0))
    assert third.wait_for("HIL_SENSOR", 1, 2.0)
    third.close()


def test_garbage_before_a_valid_message_is_counted_and_the_message_still_arrives(server):
    c = socket.create_connection(server.address)
    mav = mavlink2.MAVLink(None, 1, 1)
    rng = np.random.default_rng(7)
    valid = mav.hil_actuator_controls_encode(5, [0.1] * 16, 129, 1).pack(mav)
    # a garbage start byte may swallow the next frame (as on a real link): send it a few times
    c.sendall(rng.integers(0, 256, 3000, dtype=np.uint8).tobytes() + b"\xfd\x09" + bytes(40) + valid * 4)
    got = []
    assert until(lambda: got.extend(m for m in server.poll() if m.get_type() == "HIL_ACTUATOR_CONTROLS") or got,
                 timeout_s=3.0)
    assert got[0].time_usec == 5
    assert server.stats.bad_data + server.stats.unknown > 0
    c.close()


def test_a_client_that_stops_reading_is_dropped_instead_of_stalling(server):
    small = HilServer("127.0.0.1", 0, max_out_bytes=20_000)
    try:
        c = socket.create_connection(small.address)
        c.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        assert until(lambda: small.connected, small)
        s = px4.HilSensor(1, np.zeros(3), np.zeros(3), np.zeros(3), 1000.0, 0.0, 20.0, 0x3F)
        t0 = time.monotonic()
        for i in range(200_000):
            s.time_usec = i + 1
            if not small.send_hil_sensor(s):
                break
        assert time.monotonic() - t0 < 5.0 and small.stats.stalled_drops == 1 and not small.connected
        c.close()
    finally:
        small.close()
