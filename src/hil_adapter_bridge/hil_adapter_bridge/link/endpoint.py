"""A UDP endpoint of the FPGA link: numbers and sends frames, receives, checks and counts them.

One non-blocking socket, bound to 127.0.0.1 unless the caller names another address. Sending
stamps each datagram with the next sequence number; the first datagram of a session is always a
HEARTBEAT carrying the session id, so the peer recognises a restart at once. Receiving drains the
socket: every datagram is checked (``protocol.check_datagram``) and its payload decoded; rejects
are counted by reason and dropped, duplicates and stale stragglers are counted and dropped,
reordered datagrams are counted and delivered.

A session has one owner, the peer: either fixed (``peer`` given, ``learn_peer`` False: the host
side, or an FPGA told its host) or learned, the sender of the first valid datagram. Datagrams from
any other address are counted (reason ``sender``) and dropped before they are parsed, so they can
neither redirect the replies nor reach the caller. The owner restarting on the same address (a new
session id in its HEARTBEAT, sequence from 0) is accepted and counted as a restart. A learned owner
silent for ``owner_timeout_s`` (the protocol's 3 s "gone" rule; 0 = never) is released: the next
valid datagram, from any address, opens a new session with a new owner; :meth:`reset_owner` releases
it at once. An optional ``corrupt`` hook rewrites each datagram just before it goes on the wire
(communication faults on the ``udp`` line). The caller drives everything (``receive``, ``send``);
there is no thread.
"""

from __future__ import annotations

import errno
import os
import select
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.protocol import (
    MAX_DATAGRAM,
    Frame,
    FrameType,
    Heartbeat,
    Role,
    check_datagram,
    decode_payload,
    encode_datagram,
)
from hil_adapter_bridge.link.session import SessionOwner
from hil_adapter_bridge.link.stats import LinkStats

__all__ = ["LinkEndpoint", "Received", "check_address"]

Address = tuple[str, int]


def check_address(host: str, port: int, *, field_name: str = "address") -> Address:
    """Validate ``(host, port)``; the host is used as given (default callers pass 127.0.0.1)."""
    if not isinstance(port, int) or not 0 <= port <= 65535:
        raise BridgeError(f"{field_name}: port {port!r} is not allowed (allowed: 0..65535)")
    try:
        socket.inet_aton(host)
    except OSError:
        raise BridgeError(f"{field_name}: host {host!r} is not an IPv4 address (e.g. 127.0.0.1)") from None
    return host, port


@dataclass(frozen=True, slots=True)
class Received:
    """One accepted datagram: its frame, the decoded payload, the sender and the tracker verdict."""

    frame: Frame
    payload: object
    sender: Address
    verdict: str  # ok | gap | reordered | restart


class LinkEndpoint:
    """UDP endpoint speaking the link protocol (see module docstring)."""

    def __init__(self, bind: Address = ("127.0.0.1", 0), peer: Address | None = None, *,
                 role: Role = Role.HOST, learn_peer: bool | None = None, session_id: int | None = None,
                 rcvbuf_bytes: int = 4 << 20, clock_ns: Callable[[], int] = time.monotonic_ns,
                 owner_timeout_s: float = 3.0) -> None:
        bind = check_address(*bind, field_name="bind")
        if not 0.0 <= float(owner_timeout_s) <= 86400.0:
            raise BridgeError(f"owner_timeout_s: {owner_timeout_s!r} not allowed (allowed: 0..86400 s, 0 = never)")
        self.session = SessionOwner(check_address(*peer, field_name="peer") if peer else None,
                                    learn=(peer is None) if learn_peer is None else learn_peer,
                                    timeout_ns=int(float(owner_timeout_s) * 1e9))
        self.role = Role(role)
        self.session_id = (int.from_bytes(os.urandom(4), "little") if session_id is None
                           else int(session_id) & 0xFFFFFFFF)
        self.stats = LinkStats()
        # corrupt(datagram, chip, instance, t_ns) -> datagram as it goes on the wire
        self.corrupt: Callable[[bytes, int, int, int], bytes] | None = None
        self.peer_session: int | None = None
        self._clock_ns = clock_ns
        self._t0_ns = clock_ns()
        self._seq = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf_bytes)
            self._sock.bind(bind)
        except OSError as exc:
            self._sock.close()
            raise BridgeError(f"bind: cannot bind UDP {bind[0]}:{bind[1]} ({exc.strerror})") from None
        self._sock.setblocking(False)

    # ---------------------------------------------------------------- plumbing
    @property
    def address(self) -> Address:
        """The bound (host, port)."""
        return self._sock.getsockname()

    def fileno(self) -> int:
        return self._sock.fileno()

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> LinkEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def next_seq(self) -> int:
        return self._seq

    @property
    def peer(self) -> Address | None:
        """Where frames go: the session's owner (None until a learned one is known)."""
        return self.session.owner

    @property
    def last_rx_ns(self) -> int | None:
        """When the latest valid datagram was taken (this endpoint's clock)."""
        return self.session.last_rx_ns

    def reset_owner(self) -> None:
        """Forget a learned owner: the next valid datagram, from any address, opens the session."""
        self.session.release()

    def owner_released(self) -> bool:
        """True when a datagram from another address than the peer may take the session over."""
        return self.session.released(self._clock_ns())

    def new_session(self, session_id: int | None = None) -> None:
        """Start a new session (as a restarted device would): sequence from 0, a new id."""
        self.session_id = (int.from_bytes(os.urandom(4), "little") if session_id is None
                           else int(session_id) & 0xFFFFFFFF)
        self._seq = 0

    # ---------------------------------------------------------------- sending
    def send(self, frame_type: FrameType, payload: object, *, chip: int = 0, instance: int = 0,
             t_ns: int = 0) -> int | None:
        """Encode and send one frame to the peer; returns its sequence number, or None when no peer
        is known yet or the send failed (counted in ``stats.tx_errors``)."""
        if self.peer is None:
            return None
        if self._seq == 0 and frame_type != FrameType.HEARTBEAT:
            self.send_heartbeat(t_ns)
        body = payload if isinstance(payload, (bytes, bytearray)) else payload.encode()  # type: ignore[attr-defined]
        seq = self._seq
        datagram = encode_datagram(frame_type, bytes(body), chip=chip, instance=instance, seq=seq, t_ns=t_ns)
        self._seq = (self._seq + 1) & 0xFFFFFFFF
        if self.corrupt is not None:
            datagram = self.corrupt(datagram, int(chip), int(instance), int(t_ns))
        try:
            self._sock.sendto(datagram, self.peer)
        except OSError as exc:
            # ECONNREFUSED (ICMP from an earlier datagram), ENOBUFS, EAGAIN: the datagram is gone,
            # exactly as on a wire; the peer counts the gap.
            if exc.errno not in (errno.ECONNREFUSED, errno.ENOBUFS, errno.EAGAIN, errno.EWOULDBLOCK,
                                 errno.EHOSTUNREACH, errno.ENETUNREACH):
                raise
            self.stats.tx_errors += 1
            return None
        self.stats.tx_datagrams += 1
        return seq

    def send_heartbeat(self, t_ns: int = 0) -> int | None:
        hb = Heartbeat(self.session_id, ((self._clock_ns() - self._t0_ns) // 1_000_000) & 0xFFFFFFFF, self.role)
        return self.send(FrameType.HEARTBEAT, hb, t_ns=t_ns)

    # ---------------------------------------------------------------- receiving
    def wait(self, timeout_s: float) -> bool:
        """Block until a datagram is ready or the timeout passes; True if one is ready."""
        r, _, _ = select.select([self._sock], [], [], max(timeout_s, 0.0))
        return bool(r)

    def receive(self, max_datagrams: int = 1024) -> list[Received]:
        """Drain up to ``max_datagrams`` pending datagrams (never blocks)."""
        out: list[Received] = []
        st = self.stats
        for _ in range(max_datagrams):
            try:
                data, sender = self._sock.recvfrom(MAX_DATAGRAM + 64)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue  # ICMP port unreachable for an earlier send: the peer is away
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    break
                raise
            st.rx_datagrams += 1
            if not self.session.admits(sender, self._clock_ns()):
                st.reject("sender")   # not the owner: never parsed, never answered
                continue
            frame, reason = check_datagram(data)
            if frame is None:
                st.reject(reason)
                continue
            try:
                payload = decode_payload(frame)
            except BridgeError:
                st.bad_payload += 1
                continue
            opened, replaced = self.session.take(sender)
            if opened:
                st.owner_changes += int(replaced)
                st.tracker.reset()
                self.peer_session = None
            if isinstance(payload, Heartbeat) and payload.session_id != self.peer_session:
                if self.peer_session is not None:
                    st.tracker.restarts += 1
                self.peer_session = payload.session_id
                st.tracker.reset()
            verdict = st.tracker.update(frame.seq)
            if verdict in ("duplicate", "stale"):
                continue
            st.rx_ok += 1
            st.last_seq = frame.seq
            self.session.heard(self._clock_ns())
            out.append(Received(frame, payload, sender, verdict))
        return out

    def peer_alive(self, timeout_s: float) -> bool:
        """True when a valid datagram arrived within the last ``timeout_s`` seconds."""
        return self.last_rx_ns is not None and (self._clock_ns() - self.last_rx_ns) <= timeout_s * 1e9
