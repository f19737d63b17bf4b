"""MAVLink HIL server and core with the PX4 stand-in over loopback TCP: units, PX4's lockstep rules,
the session owner, resets, commands, instances, no-fix GNSS, garbage, stalled clients."""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from hil_adapter_bridge.chips.ubx import GnssSolution
from hil_adapter_bridge.errors import BridgeError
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


def chunk(t: int, n_g: int = 32, gyro=(0.0, 0.0, 0.5), accel=(0.0, 0.0, -9.80665)) -> ImuChunk:
    """A chip-rate chunk ending at ``t``: ``n_g`` gyro samples (8 kHz), half as many accel (4 kHz)."""
    return ImuChunk(t - (n_g - 1) * 125_000, 125_000, 250_000, np.tile(gyro, (n_g, 1)),
                    np.tile(accel, (n_g // 2, 1)), 30.0)


def test_the_server_listens_on_loopback(server):
    assert server.address[0] == "127.0.0.1"


def test_a_lockstep_run_delivers_px4_units_and_waits_for_answers_only_after_the_first(server):
    px = Px4StandIn(*server.address, controls=lambda p: [0.6, 0.6, 0.6, 0.6], arm_delay_s=0.0, need_fix=False)
    assert until(lambda: server.connected and server.heartbeat_seen, server)
    hil = MavlinkHil(server, CommFaults(), rate_hz=250.0)
    controls: list = []
    first_reply = None
    for k in range(1, 201):
        t = k * 4_000_000  # 250 Hz steps, chip-rate chunks of 32 gyro / 16 accel samples
        if k % 3 == 0:
            hil.on_mag(MagSample(t, np.array([2e-5, 0.0, 4e-5]), 25.0))
            hil.on_baro(BaroSample(t, 100000.0, 15.0))
        if k % 25 == 0:
            hil.on_gnss(GnssSolution(t_ns=t, lat_deg=47.5, lon_deg=8.5, height_m=520.0, hmsl_m=470.0,
                                     vel_ned_mps=(3.0, 4.0, -1.0), h_acc_m=0.8, v_acc_m=1.2, num_sv=14))
        hil.on_imu(chunk(t))
        # whether PX4 answers is PX4's to decide: wait until it has taken this HIL_SENSOR, then for its answer
        assert until(lambda t=t: bool(controls.extend(hil.poll())) or px.clock_usec == t // 1000, standin=px), k
        if px.answered and first_reply is None:
            first_reply = k
        assert until(lambda: bool(controls.extend(hil.poll())) or len(controls) == px.answered, standin=px), k
        assert first_reply is None or px.answered == k - first_reply + 1, k  # once it answers, every step
    sensors = [m for m in px.received if m.get_type() == "HIL_SENSOR"]
    gps = [m for m in px.received if m.get_type() == "HIL_GPS"]
    assert len(sensors) == 200 and first_reply == 2  # PX4's loop first runs on its second clock tick
    assert len(controls) == 199 and px.answered == 199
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


def test_px4_answers_at_its_own_rate_not_once_per_hil_sensor(server):
    px = Px4StandIn(*server.address, control_rate_hz=250.0, need_fix=False, arm_delay_s=0.5)
    assert until(lambda: server.connected, server)
    hil = MavlinkHil(server, CommFaults(), use_chips=False)  # rate 0: one HIL_SENSOR per 1 kHz chunk
    controls: list = []
    for k in range(1, 1001):
        hil.on_imu(chunk(k * 1_000_000, 8))
        server.poll()
        px.poll()
        controls += hil.poll()
    assert until(lambda: bool(controls.extend(hil.poll())) or len(controls) >= 250, standin=px)
    assert px.sensor_ids[0] == 1000 and len(controls) == 250  # one answer per 4 ms of its clock (4 .. 1000 ms)
    stamps = [c.time_usec for c in controls]
    assert all(s % 4000 == 0 for s in stamps) and stamps == sorted(stamps)
    # disarmed (zero controls, mode without the armed bit) for 0.5 s after its clock started (1 ms), then armed
    armed = [c.armed for c in controls]
    first = armed.index(True)
    assert stamps[first] == 504_000 and not any(armed[:first]) and all(armed[first:])
    assert all(max(c.controls) == 0.0 for c in controls[:first])
    px.close()


def test_the_first_client_owns_the_session_a_second_one_is_refused(server):
    owner = Px4StandIn(*server.address, need_fix=False)
    assert until(lambda: server.connected, server)
    intruder = socket.create_connection(server.address)
    assert until(lambda: server.stats.refused == 1, server)
    assert intruder.recv(10) == b""  # closed at once
    hil = MavlinkHil(server, CommFaults(), use_chips=False)
    hil.on_imu(chunk(1_000_000, 8))
    assert owner.wait_for("HIL_SENSOR", 1, 2.0)  # the owner still has the link
    assert server.stats.connections == 1
    intruder.close()
    owner.close()
    assert until(lambda: not server.connected, server)
    again = Px4StandIn(*server.address, need_fix=False)  # a restarted PX4 becomes the owner
    assert until(lambda: server.connected, server)
    hil.on_imu(chunk(2_000_000, 8))
    assert again.wait_for("HIL_SENSOR", 1, 2.0)
    again.close()


def test_an_owner_reset_is_dropped_and_the_peer_reconnects(server):
    c = socket.create_connection(server.address)
    assert until(lambda: server.connected, server)
    c.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    c.close()  # RST, no FIN
    assert until(lambda: not server.connected and server.stats.disconnects == 1, server)
    px = Px4StandIn(*server.address, need_fix=False)
    assert until(lambda: server.connected and server.heartbeat_seen, server)
    assert server.stats.connections == 2 and server.stats.refused == 0
    px.close()


def test_a_configured_peer_is_the_only_owner():
    server = HilServer("127.0.0.1", 0, peer_host="127.0.0.2")
    try:
        wrong = socket.create_connection(server.address)
        assert until(lambda: server.stats.refused == 1, server) and not server.connected
        right = socket.create_connection(server.address, source_address=("127.0.0.2", 0))
        assert until(lambda: server.connected, server) and server.peer[0] == "127.0.0.2"
        wrong.close()
        right.close()
    finally:
        server.close()


def test_every_command_long_is_acknowledged(server):
    c = socket.create_connection(server.address)
    assert until(lambda: server.connected, server)
    mav = mavlink2.MAVLink(None, 1, 1)
    hil = MavlinkHil(server, CommFaults(), use_chips=False)
    nan = math.nan
    cmds = [(511, 115.0, 5000.0), (511, 33.0, 1000.0), (400, 1.0, 0.0), (511, nan, 5000.0), (511, 115.0, -1.0)]
    for cmd, p1, p2 in cmds:
        c.sendall(mav.command_long_encode(51, 1, cmd, 0, p1, p2, 0, 0, 0, 0, 0).pack(mav))
    assert until(lambda: hil.handle(server.poll()) is not None and hil.stats.commands == 5, server)
    rx = mavlink2.MAVLink(None)
    acks: list = []
    deadline = time.monotonic() + 3.0
    c.settimeout(0.2)
    while len(acks) < 5 and time.monotonic() < deadline:
        server.poll()
        try:
            acks += [m for m in rx.parse_buffer(c.recv(4096)) or [] if m.get_type() == "COMMAND_ACK"]
        except TimeoutError:
            pass
    assert [(a.command, a.result) for a in acks] == [(511, 0), (511, 3), (400, 3), (511, 2), (511, 0)]
    assert (acks[0].target_system, acks[0].target_component) == (1, 1)
    assert hil.gt_interval_ns is None  # the last request (-1) stopped the stream
    c.close()


@pytest.mark.parametrize("physics_hz", [250, 1000])
def test_ground_truth_follows_the_requested_interval_not_the_physics_step(server, physics_hz):
    hil = MavlinkHil(server, CommFaults(), use_chips=False)
    c = socket.create_connection(server.address)
    assert until(lambda: server.connected, server)
    hil.gt_interval_ns = 5_000_000  # PX4's request: 5000 us
    dt = 1_000_000_000 // physics_hz
    sent = sum(hil.on_truth(k * dt, (1.0, 0, 0, 0), (0, 0, 0), 47.0, 8.0, 500.0, (0, 0, 0), (0, 0, -9.8))
               for k in range(physics_hz))  # one second of states
    assert sent == 200
    c.close()


def test_three_imus_two_mags_two_baros_go_out_by_id(server):
    px = Px4StandIn(*server.address, need_fix=False)
    assert until(lambda: server.connected, server)
    hil = MavlinkHil(server, CommFaults(), imu=["imu0", "imu1", "imu2"], mag=["mag0", "mag1"],
                     baro=["baro0", "baro1"], use_chips=False, rate_hz=250.0)
    for k in range(1, 11):
        t = k * 4_000_000
        for i, name in enumerate(("imu0", "imu1", "imu2")):
            hil.on_imu(chunk(t, gyro=(0.1 * (i + 1), 0.0, 0.0)), name)  # imu0 last: its chunk ends the step
        for i in range(2):
            hil.on_mag(MagSample(t, np.array([1e-5 * (i + 1), 0.0, 0.0]), 25.0), f"mag{i}")
            hil.on_baro(BaroSample(t, 100000.0 + 100 * i, 15.0), f"baro{i}")
    got = px.wait_for("HIL_SENSOR", 27, 3.0)
    assert [m.id for m in got[:3]] == [0, 1, 2] and {m.time_usec for m in got[:3]} == {4000}
    last = {m.id: m for m in got[-3:]}
    assert [last[i].xgyro for i in range(3)] == pytest.approx([0.1, 0.2, 0.3])
    assert last[1].xmag == pytest.approx(0.2) and last[1].abs_pressure == pytest.approx(1001.0)
    assert last[2].fields_updated & px4.FIELDS_MAG == 0 and last[2].fields_updated & px4.FIELDS_BARO == 0
    with pytest.raises(BridgeError, match="at most 3"):
        MavlinkHil(None, CommFaults(), imu=["imu0", "imu1", "imu2", "imu3"])
    px.close()


@pytest.mark.parametrize("use_chips", [True, False], ids=["chips", "values"])
def test_gnss_epochs_without_fix_go_out_as_a_receiver_without_fix_reports_them(use_chips):
    hil = MavlinkHil(None, CommFaults(), use_chips=use_chips)
    nan = math.nan
    no_fix = GnssSolution(t_ns=0, lat_deg=nan, lon_deg=nan, height_m=nan, hmsl_m=nan, vel_ned_mps=(nan, nan, nan),
                          fix_type=0, fix_ok=False, num_sv=0, h_acc_m=nan, v_acc_m=nan)
    g = hil.on_gnss(no_fix)
    assert g is not None and g.fix_type == 1 and (g.lat_dege7, g.lon_dege7, g.alt_mm) == (0, 0, 0)
    assert (g.eph_cm, g.epv_cm, g.vn_cmps, g.cog_cdeg) == (65535, 65535, 0, 65535)
    fix = GnssSolution(t_ns=200_000_000, lat_deg=47.5, lon_deg=8.5, height_m=520.0, hmsl_m=470.0)
    assert hil.on_gnss(fix).fix_type == 3
    lost = hil.on_gnss(GnssSolution(**{**no_fix.__dict__, "t_ns": 400_000_000}))
    assert lost.fix_type == 1 and (lost.lat_dege7, lost.lon_dege7, lost.alt_mm) == (475000000, 85000000, 470000)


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


@pytest.mark.parametrize("use_chips", [False, True], ids=["values", "chips"])
def test_a_250_hz_hil_sensor_averages_the_1khz_content_of_its_interval(use_chips):
    hil = MavlinkHil(None, CommFaults(), use_chips=use_chips, rate_hz=250.0)
    sent = []
    for k in range(1, 41):  # 1 kHz chunks; gyro x ramps 0.1, 0.2, 0.3, 0.4 rad/s within each 4 ms
        out = hil.on_imu(chunk(k * 1_000_000, 8, gyro=(0.1 * ((k - 1) % 4 + 1), 0.0, 0.0)))
        sent += out or []
    assert [m.time_usec for m in sent] == [4000 * i for i in range(1, 11)]  # on the grid, from 4 ms
    lsb = 2000.0 / 32768.0 * math.pi / 180.0
    for m in sent[1:]:
        assert m.gyro_frd_radps[0] == pytest.approx(0.25, abs=lsb if use_chips else 1e-12)
