"""Link statistics: sequence tracking per peer and the counters of bad datagrams.

A sender numbers every datagram with one 32-bit counter. The receiver keeps the highest number seen
(serial-number arithmetic, RFC 1982, so the counter may wrap) and a ring of the last ``window``
numbers it has seen. For each arriving number ``s`` with ``d = s - highest``:

- ``d == 1``: in order; ``d > 1``: ``d - 1`` numbers are counted as lost (for now);
- ``d <= 0`` inside the window: seen before -> duplicated; not seen -> reordered (a late arrival
  of a number counted as lost, so ``lost`` goes down by one);
- ``d <= -window``: a straggler too old to tell (counted as stale);
- a jump beyond ``restart_gap`` either way, or a new session id in a heartbeat: the peer restarted;
  the tracker starts over from ``s`` and counts a restart. A sender opens every session with a
  HEARTBEAT (sequence 0), so a restarted peer is recognised at its first datagram.

So ``lost`` is the number of sequence numbers never seen, at any moment. Datagrams from an address
that does not own the session (reason ``sender``) are counted apart, as ``foreign``: they say nothing
about the link's quality, so they are neither *malformed* nor *corrupted*; ``owner_changes`` counts
sessions taken over by a new address after the owner was released. Pure: no clock, no socket.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["LinkStats", "SequenceTracker"]

_MOD = 2**32


@dataclass
class SequenceTracker:
    """Counts lost, duplicated and reordered datagrams of one sender."""

    window: int = 1024
    restart_gap: int = 1 << 20
    received: int = 0
    lost: int = 0
    duplicated: int = 0
    reordered: int = 0
    restarts: int = 0
    stale: int = 0
    highest: int | None = None
    _ring: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._ring = np.full(self.window, -1, dtype=np.int64)

    def reset(self, seq: int | None = None) -> None:
        """Forget the history (a new session), optionally starting at ``seq``."""
        self._ring.fill(-1)
        self.highest = None
        if seq is not None:
            self._start(seq)

    def _start(self, seq: int) -> None:
        self.highest = seq
        self._ring[seq % self.window] = seq

    def update(self, seq: int) -> str:
        """Account one arriving number; returns ok, gap, duplicate, reordered, stale or restart."""
        seq &= 0xFFFFFFFF
        self.received += 1
        if self.highest is None:
            self._start(seq)
            return "ok"
        d = (seq - self.highest) % _MOD
        if d >= _MOD // 2:
            d -= _MOD
        slot = seq % self.window
        if d > 0:
            if d > self.restart_gap:
                self.restarts += 1
                self.reset(seq)
                return "restart"
            self.lost += d - 1
            self.highest = seq
            self._ring[slot] = seq
            return "ok" if d == 1 else "gap"
        if -d < self.window:
            if self._ring[slot] == seq:
                self.duplicated += 1
                return "duplicate"
            self._ring[slot] = seq
            self.reordered += 1
            self.lost = max(self.lost - 1, 0)
            return "reordered"
        if -d > self.restart_gap:
            self.restarts += 1
            self.reset(seq)
            return "restart"
        # Older than the window: a very late straggler, whether seen before is unknown.
        self.stale += 1
        return "stale"


@dataclass
class LinkStats:
    """All counters of one endpoint: datagrams by outcome and the sequence tracker of the peer."""

    rx_datagrams: int = 0
    rx_ok: int = 0
    tx_datagrams: int = 0
    tx_errors: int = 0
    rejected: dict[str, int] = field(default_factory=dict)  # reason -> count (check_datagram reasons)
    bad_payload: int = 0
    tracker: SequenceTracker = field(default_factory=SequenceTracker)
    last_seq: int = 0
    owner_changes: int = 0

    def reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    @property
    def corrupted(self) -> int:
        """Datagrams whose CRC failed."""
        return self.rejected.get("crc", 0)

    @property
    def foreign(self) -> int:
        """Datagrams from an address that does not own the session (dropped unread)."""
        return self.rejected.get("sender", 0)

    @property
    def malformed(self) -> int:
        """Datagrams of the owner rejected for any reason but the CRC, plus valid-CRC datagrams with
        a bad payload."""
        return sum(v for k, v in self.rejected.items() if k not in ("crc", "sender")) + self.bad_payload

    def counters(self) -> dict[str, int]:
        """The LINK_STATUS counters (protocol.LINK_COUNTERS) plus tx_errors, bad_payload, foreign and
        owner_changes (local only: not on the wire in version 1)."""
        t = self.tracker
        return {
            "rx_datagrams": self.rx_datagrams, "rx_ok": self.rx_ok, "lost": t.lost,
            "duplicated": t.duplicated, "reordered": t.reordered, "corrupted": self.corrupted,
            "malformed": self.malformed, "restarts": t.restarts, "tx_datagrams": self.tx_datagrams,
            "last_seq": self.last_seq, "tx_errors": self.tx_errors, "bad_payload": self.bad_payload,
            "foreign": self.foreign, "owner_changes": self.owner_changes,
        }
