"""A PX4 SITL stand-in for tests and benchmarks: simulator_mavlink's wire behaviour and a small flyer.

Written from what PX4's SimulatorMavlink.cpp and its lockstep do (facts in the bridge README):

- TCP client: connects to the simulator, retrying until a deadline (PX4 retries every 500 us);
- at connect: one HEARTBEAT (MAV_AUTOPILOT_PX4) and COMMAND_LONG SET_MESSAGE_INTERVAL(115 =
  HIL_STATE_QUATERNION, 5000 us);
- the clock advances only on HIL_SENSOR with id 0 (``clock_usec`` = its ``time_usec``); ids 1..2
  are other sensor instances (counted, not used by the flyer);
- its own control loop at ``control_rate_hz`` (250 Hz) on that clock: the loop runs when the clock
  reaches its next period, and only then a HIL_ACTUATOR_CONTROLS goes out, stamped with the clock
  (it answers the HIL_SENSOR that moved the clock). HIL_SENSOR faster than the loop (1 kHz) get no
  answer of their own, as from PX4;
- boots disarmed: controls zero, mode 1 (custom mode enabled); arms ``arm_delay_s`` after its
  clock started and once HIL_GPS has a 3D fix; armed: mode 1 | 128; flags bit 0 = lockstep.

The flyer (crude, it only has to fly a quad X in PX4's motor order): attitude from gyro integration
with an accelerometer tilt correction (complementary filter), heading from the first magnetometer
sample; position and velocity from HIL_GPS (local NED about the first fix) blended with the
accelerometer and the baro altitude. Cascaded P/PI controllers: position -> velocity -> thrust
vector -> attitude -> body rates -> torques, mixed to four motor thrusts and inverted through the
motor curve (thrust = k (c_r u + omega_b)^2). It takes off to the first setpoint, holds it for
``hover_s`` and then flies the ``waypoints`` (NED north, east, altitude above the start),
recording when each is reached. ``controls`` replaces the flyer's output with a scripted one
(the arming and rate rules stay).

Run it in a thread (``start``/``stop``) or drive it with ``poll`` from the test's own loop.
"""

from __future__ import annotations

import math
import select
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pymavlink.dialects.v20 import common as mavlink2

from hil_adapter_bridge.errors import BridgeError

__all__ = ["FlyerParams", "Px4StandIn"]

G_MPS2 = 9.80665
MSG_HIL_STATE_QUATERNION = 115
MODE_CUSTOM = 1
MODE_ARMED = 128
EARTH_R_M = 6_378_137.0


@dataclass(frozen=True)
class FlyerParams:
    """The quad the flyer assumes (defaults: the project's quad_x_f450, PX4 quad X order)."""

    mass_kg: float = 1.5
    inertia_kgm2: tuple[float, float, float] = (1.745e-2, 1.745e-2, 3.175e-2)
    arm_xy_m: float = 0.1591
    k_thrust: float = 1.105e-5
    k_torque: float = 1.489e-7
    c_r_radps: float = 646.53
    omega_b_radps: float = 324.68
    max_tilt_rad: float = math.radians(20.0)
    max_speed_h_mps: float = 2.5
    max_speed_v_mps: float = 1.5


def _skew(w: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _expm_so3(w: NDArray[np.float64]) -> NDArray[np.float64]:
    th = float(np.linalg.norm(w))
    k = _skew(w)
    if th < 1e-9:
        return np.eye(3) + k
    return np.eye(3) + math.sin(th) / th * k + (1.0 - math.cos(th)) / th**2 * (k @ k)


def _orthonormalise(r: NDArray[np.float64]) -> NDArray[np.float64]:
    u, _, vt = np.linalg.svd(r)
    return u @ vt


@dataclass
class _Estimate:
    r_nb: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))  # body FRD -> NED
    pos_ned_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    vel_ned_mps: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    omega_frd_radps: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    heading_set: bool = False
    origin: tuple[float, float, float] | None = None  # lat, lon [deg], alt [m] of the first fix
    baro0_m: float | None = None


class Px4StandIn:
    """PX4 SITL's simulator_mavlink and a crude flight stack, as a pymavlink TCP client."""

    def __init__(self, host: str = "127.0.0.1", port: int = 4560, *, control_rate_hz: float = 250.0,
                 arm_delay_s: float = 1.0, hover_alt_m: float = 5.0, hover_s: float = 3.0,
                 waypoints: Sequence[tuple[float, float, float]] = (), acceptance_m: float = 1.0,
                 controls: Callable[[Px4StandIn], Sequence[float]] | None = None, lockstep: bool = True,
                 need_fix: bool = True, connect_timeout_s: float = 10.0, params: FlyerParams | None = None) -> None:
        if not control_rate_hz > 0:
            raise BridgeError(f"PX4 stand-in control_rate_hz = {control_rate_hz} not allowed (allowed: > 0 Hz)")
        self.period_us = int(round(1e6 / control_rate_hz))
        self.arm_delay_us = int(arm_delay_s * 1e6)
        self.hover_alt_m, self.hover_us = float(hover_alt_m), int(hover_s * 1e6)
        self.waypoints = [tuple(float(x) for x in w) for w in waypoints]
        self.acceptance_m = acceptance_m
        self.scripted = controls
        self.lockstep, self.need_fix = lockstep, need_fix
        self.p = params or FlyerParams()
        self.clock_usec = 0
        self.clock_start_usec: int | None = None
        self._next_control_us: int | None = None
        self.armed = False
        self.armed_at_usec: int | None = None
        self.received: list[Any] = []
        self.keep_received = True
        self.counts: dict[str, int] = {}
        self.sensor_ids: dict[int, int] = {}
        self.answered = 0
        self.acks: list[Any] = []
        self.reached: list[tuple[int, int]] = []  # (waypoint index, clock_usec)
        self.last_controls: list[float] = [0.0] * 16
        self.gps_fix = 0
        self.gps_log: list[tuple[int, int, int, int, int, int]] = []  # time_usec, fix_type, lat, lon, alt, eph
        self._gps: Any = None
        self._gps_new = False
        self._baro_alt_m: float | None = None
        self._est = _Estimate()
        self._vz_i = 0.0
        self._yaw_sp: float | None = None
        self._wp_index = -1  # -1: take-off / hover; then index into waypoints
        self._hover_since_us: int | None = None
        self._hold_ned = np.zeros(3)
        self._last_imu_us: int | None = None
        self._mix = self._mixer()
        self._mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self._rx = mavlink2.MAVLink(None)
        self._rx.robust_parsing = True
        self._sock = self._connect(host, port, connect_timeout_s)
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._send(self._mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4,
                                              MODE_CUSTOM, 0, mavlink2.MAV_STATE_STANDBY))
        self._send(self._mav.command_long_encode(0, 0, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                 float(MSG_HIL_STATE_QUATERNION), 5000.0, 0, 0, 0, 0, 0))

    # ------------------------------------------------------------------ link
    @staticmethod
    def _connect(host: str, port: int, timeout_s: float) -> socket.socket:
        deadline = time.monotonic() + timeout_s
        while True:
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            try:
                s.connect((host, port))
                s.setblocking(False)
                return s
            except OSError:
                s.close()
                if time.monotonic() > deadline:
                    raise BridgeError(f"PX4 stand-in: no simulator listening on {host}:{port} "
                                      f"within {timeout_s} s") from None
                time.sleep(0.002)

    def _send(self, msg: Any) -> None:
        data = msg.pack(self._mav)
        while data:
            try:
                n = self._sock.send(data)
                data = data[n:]
            except BlockingIOError:
                select.select([], [self._sock], [], 0.1)

    def close(self) -> None:
        self.stop()
        try:
            self._sock.close()
        except OSError:
            pass

    def start(self) -> Px4StandIn:
        """Run the receive / control loop in a thread (what the PX4 process does)."""
        self._thread = threading.Thread(target=self._run, name="px4-standin", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self.poll(0.05)
        except BridgeError as exc:
            if not self._stop.is_set():
                self.error = exc
        except Exception as exc:  # noqa: BLE001 - kept for the test to report
            self.error = exc

    def poll(self, timeout_s: float = 0.0) -> list[Any]:
        """Read what arrived (waiting up to ``timeout_s`` for the first bytes) and react to it."""
        r, _, _ = select.select([self._sock], [], [], max(timeout_s, 0.0))
        new: list[Any] = []
        while r:
            try:
                data = self._sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                raise BridgeError(f"PX4 stand-in: connection lost ({exc})") from None
            if not data:
                raise BridgeError("PX4 stand-in: the simulator closed the connection")
            for m in self._rx.parse_buffer(data) or []:
                kind = m.get_type()
                if kind == "BAD_DATA" or kind.startswith("UNKNOWN_"):
                    continue
                with self._lock:
                    self.counts[kind] = self.counts.get(kind, 0) + 1
                    if self.keep_received:
                        new.append(m)
                    self._on_message(kind, m)
            r, _, _ = select.select([self._sock], [], [], 0.0)
        with self._lock:
            self.received += new
        return new

    def wait_for(self, kind: str, n: int = 1, timeout_s: float = 5.0) -> list[Any]:
        """Until ``n`` messages of type ``kind`` arrived in total (or the deadline passes); polls
        itself unless it runs in its thread."""
        deadline = time.monotonic() + timeout_s
        while True:
            with self._lock:
                got = [m for m in self.received if m.get_type() == kind]
            if len(got) >= n or time.monotonic() > deadline:
                return got
            if self._thread is None:
                self.poll(0.02)
            else:
                time.sleep(0.005)

    # ------------------------------------------------------------------ PX4's side
    def _on_message(self, kind: str, m: Any) -> None:
        if kind == "HIL_SENSOR":
            sid = int(m.id)
            self.sensor_ids[sid] = self.sensor_ids.get(sid, 0) + 1
            if sid == 0:
                self._on_sensor(m)
        elif kind == "HIL_GPS":
            self.gps_log.append((int(m.time_usec), int(m.fix_type), int(m.lat), int(m.lon), int(m.alt), int(m.eph)))
            if int(m.id) == 0:
                self._gps, self._gps_new = m, True
                self.gps_fix = int(m.fix_type)
        elif kind == "COMMAND_ACK":
            self.acks.append(m)

    def _on_sensor(self, m: Any) -> None:
        t_us = int(m.time_usec)
        if t_us <= self.clock_usec:
            return  # PX4's clock never goes back
        self.clock_usec = t_us
        if self.clock_start_usec is None:
            self.clock_start_usec = t_us
            self._next_control_us = (t_us // self.period_us + 1) * self.period_us
        self._estimate(m)
        assert self._next_control_us is not None
        if t_us < self._next_control_us:
            return  # the control loop has not come round: no output update, no answer
        self._next_control_us = (t_us // self.period_us + 1) * self.period_us
        self._control()

    def _control(self) -> None:
        assert self.clock_start_usec is not None
        if not self.armed and self.clock_usec - self.clock_start_usec >= self.arm_delay_us and (
                self.gps_fix >= 3 or not self.need_fix):
            self.armed, self.armed_at_usec = True, self.clock_usec
            self._hold_ned = np.array([self._est.pos_ned_m[0], self._est.pos_ned_m[1], -self.hover_alt_m])
        controls = [0.0] * 16
        if self.armed:
            out = self.scripted(self) if self.scripted is not None else self._fly()
            controls[:len(out)] = [float(x) for x in out][:16]
        mode = MODE_CUSTOM | (MODE_ARMED if self.armed else 0)
        self.last_controls = controls
        self._send(self._mav.hil_actuator_controls_encode(self.clock_usec, controls, mode,
                                                          1 if self.lockstep else 0))
        self.answered += 1

    # ------------------------------------------------------------------ estimator
    def _estimate(self, m: Any) -> None:
        e = self._est
        t_us = int(m.time_usec)
        dt = 0.0 if self._last_imu_us is None else min((t_us - self._last_imu_us) * 1e-6, 0.05)
        self._last_imu_us = t_us
        f = int(m.fields_updated)
        gyro = np.array([m.xgyro, m.ygyro, m.zgyro], dtype=float)
        acc = np.array([m.xacc, m.yacc, m.zacc], dtype=float)
        if (f & 0x1C0) == 0x1C0 and not e.heading_set:
            mag = np.array([m.xmag, m.ymag, m.zmag], dtype=float)
            e.r_nb = _expm_so3(np.array([0.0, 0.0, math.atan2(-mag[1], mag[0])]))
            e.heading_set = True
        if (f & 0x1A00) == 0x1A00 and math.isfinite(m.pressure_alt):
            self._baro_alt_m = float(m.pressure_alt)
            if e.baro0_m is None:
                e.baro0_m = self._baro_alt_m
        if (f & 0x38) != 0x38:
            gyro = e.omega_frd_radps
        e.omega_frd_radps = gyro
        norm = float(np.linalg.norm(acc))
        w = gyro.copy()
        if (f & 0x7) == 0x7 and 0.5 * G_MPS2 < norm < 1.5 * G_MPS2:
            down_meas = -acc / norm  # specific force is up at rest: gravity direction = -f
            down_est = e.r_nb.T @ np.array([0.0, 0.0, 1.0])
            w += 0.3 * np.cross(down_meas, down_est)
        if dt > 0.0:
            e.r_nb = _orthonormalise(e.r_nb @ _expm_so3(w * dt))
            a_ned = e.r_nb @ acc + np.array([0.0, 0.0, G_MPS2]) if (f & 0x7) == 0x7 else np.zeros(3)
            e.vel_ned_mps += a_ned * dt
            e.pos_ned_m += e.vel_ned_mps * dt
            if self._baro_alt_m is not None and e.baro0_m is not None:
                z_baro = -(self._baro_alt_m - e.baro0_m)
                e.pos_ned_m[2] += 2.0 * dt * (z_baro - e.pos_ned_m[2])
        if self._gps_new:
            self._gps_new = False
            self._gps_update()

    def _gps_update(self) -> None:
        g, e = self._gps, self._est
        if g is None or int(g.fix_type) < 3:
            return
        lat, lon, alt = g.lat * 1e-7, g.lon * 1e-7, g.alt * 1e-3
        if e.origin is None:
            e.origin = (lat, lon, alt)
            e.pos_ned_m[:2] = 0.0
        lat0, lon0, _ = e.origin
        n = math.radians(lat - lat0) * EARTH_R_M
        east = math.radians(lon - lon0) * EARTH_R_M * math.cos(math.radians(lat0))
        v = np.array([g.vn, g.ve, g.vd], dtype=float) * 1e-2
        e.pos_ned_m[0] += 0.3 * (n - e.pos_ned_m[0])
        e.pos_ned_m[1] += 0.3 * (east - e.pos_ned_m[1])
        e.vel_ned_mps += 0.3 * (v - e.vel_ned_mps)

    # ------------------------------------------------------------------ controller
    def _mixer(self) -> NDArray[np.float64]:
        """Motor thrusts [N] from (total thrust, roll, pitch, yaw moment): PX4 quad X order."""
        a, kq = self.p.arm_xy_m, self.p.k_torque / self.p.k_thrust
        pos = np.array([[a, a], [-a, -a], [a, -a], [-a, a]])
        spin = np.array([1.0, 1.0, -1.0, -1.0])  # m1, m2 ccw; m3, m4 cw
        alloc = np.vstack([np.ones(4), -pos[:, 1], pos[:, 0], spin * kq])
        return np.linalg.inv(alloc)

    def setpoint_ned(self) -> NDArray[np.float64]:
        """The position the flyer holds or heads for now (NED about the first fix)."""
        if self._wp_index < 0 or self._wp_index >= len(self.waypoints):
            return self._hold_ned
        n, e, alt = self.waypoints[self._wp_index]
        return np.array([n, e, -alt])

    def _progress(self) -> None:
        sp = self.setpoint_ned()
        err = float(np.linalg.norm(sp - self._est.pos_ned_m))
        if self._wp_index < 0:
            if err < self.acceptance_m and self._hover_since_us is None:
                self._hover_since_us = self.clock_usec
            if self._hover_since_us is not None and self.clock_usec - self._hover_since_us >= self.hover_us:
                self.reached.append((-1, self.clock_usec))
                self._wp_index = 0
        elif self._wp_index < len(self.waypoints) and err < self.acceptance_m:
            self.reached.append((self._wp_index, self.clock_usec))
            self._hold_ned = sp
            self._wp_index += 1

    def _fly(self) -> list[float]:
        p, e = self.p, self._est
        self._progress()
        sp = self.setpoint_ned()
        dt = self.period_us * 1e-6
        # position -> velocity setpoint -> acceleration
        v_sp = 0.8 * (sp - e.pos_ned_m)
        vh = float(np.hypot(v_sp[0], v_sp[1]))
        if vh > p.max_speed_h_mps:
            v_sp[:2] *= p.max_speed_h_mps / vh
        v_sp[2] = float(np.clip(v_sp[2], -p.max_speed_v_mps, p.max_speed_v_mps))
        dv = v_sp - e.vel_ned_mps
        self._vz_i = float(np.clip(self._vz_i + dv[2] * dt, -5.0, 5.0))
        a_sp = np.array([1.5 * dv[0], 1.5 * dv[1], 3.0 * dv[2] + 1.0 * self._vz_i])
        a_h = float(np.hypot(a_sp[0], a_sp[1]))
        a_h_max = G_MPS2 * math.tan(p.max_tilt_rad)
        if a_h > a_h_max:
            a_sp[:2] *= a_h_max / a_h
        thrust_ned = p.mass_kg * (a_sp - np.array([0.0, 0.0, G_MPS2]))  # force the rotors must make
        z_b_des = -thrust_ned / float(np.linalg.norm(thrust_ned))  # body z (down) axis wanted, in NED
        if self._yaw_sp is None:  # hold the heading it armed with
            self._yaw_sp = math.atan2(e.r_nb[1, 0], e.r_nb[0, 0])
        yaw_sp = self._yaw_sp
        x_c = np.array([math.cos(yaw_sp), math.sin(yaw_sp), 0.0])
        y_b = np.cross(z_b_des, x_c)
        y_b /= float(np.linalg.norm(y_b))
        x_b = np.cross(y_b, z_b_des)
        r_des = np.column_stack([x_b, y_b, z_b_des])
        # attitude error (vee of the skew part of R_des^T R) -> rate setpoint -> torque
        r_err = 0.5 * (r_des.T @ e.r_nb - e.r_nb.T @ r_des)
        att_err = np.array([r_err[2, 1], r_err[0, 2], r_err[1, 0]])
        rate_sp = -np.array([7.0, 7.0, 2.0]) * att_err
        torque = np.asarray(p.inertia_kgm2) * (np.array([18.0, 18.0, 6.0]) * (rate_sp - e.omega_frd_radps))
        collective = max(float(thrust_ned @ (e.r_nb @ np.array([0.0, 0.0, -1.0]))), 0.5)
        thrusts = self._mix @ np.array([collective, torque[0], torque[1], torque[2]])
        omega = np.sqrt(np.clip(thrusts, 0.0, None) / p.k_thrust)
        u = np.clip((omega - p.omega_b_radps) / p.c_r_radps, 0.0, 1.0)
        return [float(x) for x in u]
