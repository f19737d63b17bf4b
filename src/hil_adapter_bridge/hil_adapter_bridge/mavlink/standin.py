"""A scripted PX4 stand-in: the client side of simulator_mavlink, for tests and benchmarks.

It does what PX4 SITL's simulator_mavlink does on the wire and nothing more: connects over TCP to
the simulator (retrying until a deadline), sends a HEARTBEAT, reads HIL_SENSOR / HIL_GPS /
HIL_STATE_QUATERNION, keeps its clock at the ``time_usec`` of the last HIL_SENSOR with id 0 (the
lockstep clock), and answers each such HIL_SENSOR with one HIL_ACTUATOR_CONTROLS (flags bit 0 =
lockstep, mode bit 7 = armed) whose controls come from a callable of the received message. It has
no estimator or controller: the tests script the controls.
"""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from hil_adapter_bridge.errors import BridgeError

__all__ = ["Px4StandIn"]


class Px4StandIn:
    """PX4 SITL's simulator_mavlink as a small pymavlink TCP client."""

    def __init__(self, host: str = "127.0.0.1", port: int = 4560, *,
                 controls: Callable[[object], list[float]] | None = None, armed: bool = True,
                 lockstep: bool = True, connect_timeout_s: float = 5.0) -> None:
        self.controls = controls or (lambda msg: [0.0] * 16)
        self.armed, self.lockstep = armed, lockstep
        self.clock_usec = 0
        self.received: list[Any] = []
        self.answered = 0
        self._mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self._rx = mavlink2.MAVLink(None)
        self._rx.robust_parsing = True
        deadline = time.monotonic() + connect_timeout_s
        while True:
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            try:
                s.connect((host, port))
                break
            except OSError:
                s.close()
                if time.monotonic() > deadline:
                    raise BridgeError(f"PX4 stand-in: no simulator listening on {host}:{port} "
                                      f"within {connect_timeout_s} s") from None
                time.sleep(0.01)
        self._sock = s
        self._sock.setblocking(False)
        self._send(self._mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4,
                                              mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0,
                                              mavlink2.MAV_STATE_STANDBY))

    def _send(self, msg: object) -> None:
        self._sock.setblocking(True)
        try:
            self._sock.sendall(msg.pack(self._mav))  # type: ignore[attr-defined]
        finally:
            self._sock.setblocking(False)

    def close(self) -> None:
        self._sock.close()

    def poll(self, timeout_s: float = 0.0) -> list[Any]:
        """Read what arrived (waiting up to ``timeout_s`` for the first bytes), answer HIL_SENSOR id 0."""
        r, _, _ = select.select([self._sock], [], [], max(timeout_s, 0.0))
        new: list[Any] = []
        while r:
            try:
                data = self._sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            if not data:
                raise BridgeError("PX4 stand-in: the simulator closed the connection")
            for m in self._rx.parse_buffer(data) or []:
                if m.get_type() in ("BAD_DATA",) or m.get_type().startswith("UNKNOWN_"):
                    continue
                new.append(m)
                if m.get_type() == "HIL_SENSOR" and m.id == 0:
                    self.clock_usec = m.time_usec
                    self._answer(m)
            r, _, _ = select.select([self._sock], [], [], 0.0)
        self.received += new
        return new

    def _answer(self, sensor: object) -> None:
        controls = [float(x) for x in self.controls(sensor)][:16]
        controls += [0.0] * (16 - len(controls))
        if not self.armed:
            controls = [0.0] * 16
        mode = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self._send(self._mav.hil_actuator_controls_encode(self.clock_usec, controls, mode, 1 if self.lockstep else 0))
        self.answered += 1

    def wait_for(self, kind: str, n: int = 1, timeout_s: float = 5.0) -> list[Any]:
        """Poll until ``n`` messages of type ``kind`` arrived in total (or the deadline passes)."""
        deadline = time.monotonic() + timeout_s
        while True:
            got = [m for m in self.received if m.get_type() == kind]
            if len(got) >= n or time.monotonic() > deadline:
                return got
            self.poll(0.02)
