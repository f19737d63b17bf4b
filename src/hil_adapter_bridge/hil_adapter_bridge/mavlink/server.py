"""MAVLink HIL TCP server for PX4 SITL (simulator_mavlink connects to it as the client).

PX4 connects to ``127.0.0.1:4560 + instance`` (the address is a parameter; loopback unless the user
configures another), sends a HEARTBEAT and SET_MESSAGE_INTERVAL, then gets HIL_SENSOR / HIL_GPS and
sends HIL_ACTUATOR_CONTROLS when its outputs update. The server is one non-blocking listening socket
and one session owner: the first client (or, with ``peer_host``, the first client from that
address). A second connection while the owner is active is accepted, closed at once and counted
(``refused``): it never replaces the owner, so a stray client cannot take a running PX4's link. An
owner whose connection ends (FIN, reset, error) is dropped and the next client becomes the owner (a
restarted PX4 is picked up). A half-open owner (its host died without closing: nothing more will
arrive) is found by TCP keep-alive on the owner's socket (probes after 2 s idle, 3 x 1 s) and dropped
like any other; silence alone never lets a newcomer in (PX4 in lockstep is silent while the
simulation pauses). Incoming bytes go through pymavlink's parser in
robust mode; bad frames (CRC, unknown message ids, garbage) are counted and dropped. Outgoing bytes
are queued and flushed without blocking; a client that stops reading for more than
``max_out_bytes`` is dropped rather than stalling the simulation. The caller drives it (``poll``);
``fileno``-style access (``sockets()``) lets a thread wait on it with select. Thread-safe.
"""

from __future__ import annotations

import errno
import select
import socket
import threading
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.endpoint import check_address
from hil_adapter_bridge.mavlink.px4 import HilGps, HilSensor

__all__ = ["DEFAULT_PORT", "HilServer", "ServerStats"]

DEFAULT_PORT = 4560
_RECV = 65536


@dataclass
class ServerStats:
    connections: int = 0
    disconnects: int = 0
    refused: int = 0
    rx_bytes: int = 0
    rx_messages: int = 0
    bad_data: int = 0
    unknown: int = 0
    tx_messages: int = 0
    tx_dropped: int = 0
    stalled_drops: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


def _keepalive(conn: socket.socket) -> None:
    """TCP keep-alive: a peer whose host vanished is found within ~5 s of silence (Linux options)."""
    try:
        conn.setsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE, 1)
        for name, value in (("TCP_KEEPIDLE", 2), ("TCP_KEEPINTVL", 1), ("TCP_KEEPCNT", 3)):
            if hasattr(socket, name):
                conn.setsockopt(socket.IPPROTO_TCP, getattr(socket, name), value)
    except OSError:
        pass


class HilServer:
    """The simulator side of PX4's MAVLink HIL link (see module docstring)."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, *, system_id: int = 1,
                 component_id: int = 51, max_out_bytes: int = 1 << 20, peer_host: str | None = None) -> None:
        host, port = check_address(host, port, field_name="mavlink address")
        if peer_host:
            check_address(peer_host, 1, field_name="mavlink peer")
        self.peer_host = peer_host or None
        self.stats = ServerStats()
        self._lock = threading.RLock()
        self._listen = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._listen.bind((host, port))
        except OSError as exc:
            self._listen.close()
            raise BridgeError(f"mavlink address: cannot listen on TCP {host}:{port} ({exc.strerror})") from None
        self._listen.listen(4)
        self._listen.setblocking(False)
        self._client: socket.socket | None = None
        self._peer: tuple[str, int] | None = None
        self._out = bytearray()
        self._max_out = max_out_bytes
        self._ids = (system_id, component_id)
        self._tx = mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._rx = self._new_parser()
        self.heartbeat_seen = False
        self._text_id = 0

    @staticmethod
    def _new_parser() -> mavlink2.MAVLink:
        p = mavlink2.MAVLink(None)
        p.robust_parsing = True
        return p

    # ------------------------------------------------------------------ state
    @property
    def address(self) -> tuple[str, int]:
        return self._listen.getsockname()

    @property
    def connected(self) -> bool:
        return self._client is not None

    @property
    def peer(self) -> tuple[str, int] | None:
        return self._peer

    def sockets(self) -> list[socket.socket]:
        """The sockets to wait on (listening socket, client if any)."""
        with self._lock:
            return [self._listen] + ([self._client] if self._client is not None else [])

    def close(self) -> None:
        with self._lock:
            self._drop_client()
            self._listen.close()

    def _drop_client(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            except OSError:
                pass
            self._client = None
            self._peer = None
            self._out.clear()
            self.stats.disconnects += 1

    # ------------------------------------------------------------------ I/O
    def poll(self, timeout_s: float = 0.0) -> list[object]:
        """Accept, read and flush; return the valid messages that arrived (pymavlink objects)."""
        if timeout_s > 0.0:
            try:
                select.select(self.sockets(), [], [], timeout_s)
            except (OSError, ValueError):
                pass
        with self._lock:
            self._accept()
            msgs = self._read()
            self._flush()
            return msgs

    def _accept(self) -> None:
        while True:
            try:
                conn, addr = self._listen.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.ECONNABORTED, errno.EMFILE, errno.ENFILE):
                    return
                raise
            if self._client is not None or (self.peer_host is not None and addr[0] != self.peer_host):
                self._refuse(conn)
                continue
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            _keepalive(conn)
            self._client, self._peer = conn, addr
            self._rx = self._new_parser()
            self.heartbeat_seen = False
            self.stats.connections += 1

    def _refuse(self, conn: socket.socket) -> None:
        """A connection that is not the session owner: closed at once (the owner keeps the link)."""
        self.stats.refused += 1
        try:
            conn.close()
        except OSError:
            pass

    def _read(self) -> list[object]:
        out: list[object] = []
        while self._client is not None:
            try:
                data = self._client.recv(_RECV)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self._drop_client()
                break
            if not data:
                self._drop_client()
                break
            self.stats.rx_bytes += len(data)
            try:
                msgs = self._rx.parse_buffer(data) or []
            except Exception:  # pymavlink raises assorted errors on some garbage; drop and resync
                self.stats.bad_data += 1
                self._rx = self._new_parser()
                continue
            for m in msgs:
                kind = m.get_type()
                if kind == "BAD_DATA":
                    self.stats.bad_data += 1
                elif kind.startswith("UNKNOWN_"):
                    self.stats.unknown += 1
                else:
                    if kind == "HEARTBEAT":
                        self.heartbeat_seen = True
                    self.stats.rx_messages += 1
                    out.append(m)
            if len(data) < _RECV:
                break
        return out

    def _flush(self) -> None:
        while self._client is not None and self._out:
            try:
                n = self._client.send(self._out)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self._drop_client()
                return
            del self._out[:n]

    def send_message(self, msg: object) -> bool:
        """Queue and flush one pymavlink message; False when no client is connected (dropped)."""
        with self._lock:
            if self._client is None:
                self.stats.tx_dropped += 1
                return False
            self._out += msg.pack(self._tx)  # type: ignore[attr-defined]
            if len(self._out) > self._max_out:
                self.stats.stalled_drops += 1
                self._drop_client()
                return False
            self.stats.tx_messages += 1
            self._flush()
            return True

    # ------------------------------------------------------------------ messages
    def send_hil_sensor(self, s: HilSensor) -> bool:
        return self.send_message(self._tx.hil_sensor_encode(*s.args()))

    def send_hil_gps(self, g: HilGps) -> bool:
        return self.send_message(self._tx.hil_gps_encode(*g.args()))

    def send_command_ack(self, command: int, result: int, target_system: int = 0, target_component: int = 0) -> bool:
        return self.send_message(self._tx.command_ack_encode(int(command) & 0xFFFF, int(result), 0, 0,
                                                             int(target_system) & 0xFF, int(target_component) & 0xFF))

    def send_statustext(self, text: str, severity: int = mavlink2.MAV_SEVERITY_WARNING, max_chunks: int = 4) -> bool:
        """``text`` as STATUSTEXT: 50-byte chunks of one ``id`` (MAVLink 2; a text that fills its last
        chunk gets an empty one, the end mark), at most ``max_chunks`` (the rest is cut)."""
        data = text.encode("utf-8")[:50 * max_chunks]
        with self._lock:
            self._text_id = self._text_id % 0xFFFF + 1
            text_id = self._text_id
        chunks = [data[i:i + 50] for i in range(0, len(data), 50)] or [b""]
        if len(chunks[-1]) == 50 and len(chunks) < max_chunks:
            chunks.append(b"")
        ok = True
        for seq, chunk in enumerate(chunks):
            ok = self.send_message(self._tx.statustext_encode(int(severity), chunk, text_id, seq)) and ok
        return ok

    def send_heartbeat(self) -> bool:
        return self.send_message(self._tx.heartbeat_encode(mavlink2.MAV_TYPE_GENERIC, mavlink2.MAV_AUTOPILOT_INVALID,
                                                           0, 0, 0))

    def send_hil_state_quaternion(self, time_usec: int, quat_wxyz: tuple[float, float, float, float],
                                  omega_frd_radps: tuple[float, float, float], lat_deg: float, lon_deg: float,
                                  alt_m: float, vel_ned_mps: tuple[float, float, float],
                                  accel_frd_mps2: tuple[float, float, float]) -> bool:
        """Ground truth for PX4's *_groundtruth topics (PX4 requests it at 200 Hz)."""
        def clip16(x: float) -> int:
            return int(max(-32768, min(32767, round(x))))

        return self.send_message(self._tx.hil_state_quaternion_encode(
            int(time_usec), [float(q) for q in quat_wxyz], float(omega_frd_radps[0]), float(omega_frd_radps[1]),
            float(omega_frd_radps[2]), int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), int(round(alt_m * 1e3)),
            clip16(vel_ned_mps[0] * 100), clip16(vel_ned_mps[1] * 100), clip16(vel_ned_mps[2] * 100), 0, 0,
            clip16(accel_frd_mps2[0] / 9.80665 * 1000), clip16(accel_frd_mps2[1] / 9.80665 * 1000),
            clip16(accel_frd_mps2[2] / 9.80665 * 1000)))
