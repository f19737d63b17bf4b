"""Who owns a session: a configured address, or the first valid sender (pure; times are arguments).

A fixed owner is never replaced. A learned one is taken by the first valid sender; while it is
active, other senders are refused. It is released when it has been silent for ``timeout_ns`` (0 =
never) or by :meth:`SessionOwner.release`; then the next valid sender, from any address, owns the
session. The FPGA link's endpoint and the soft FPGA's PWM input use it.
"""

from __future__ import annotations

__all__ = ["SessionOwner"]

Address = tuple[str, int]


class SessionOwner:
    """The owner of one session (see module docstring)."""

    def __init__(self, owner: Address | None = None, *, learn: bool, timeout_ns: int) -> None:
        if timeout_ns < 0:
            raise ValueError(f"timeout_ns: {timeout_ns} not allowed (allowed: >= 0, 0 = never)")
        self.owner = owner
        self.learn = learn
        self.timeout_ns = int(timeout_ns)
        self.last_rx_ns: int | None = None  # the owner's latest valid message
        self._released = False

    def released(self, now_ns: int) -> bool:
        """True when a sender other than the owner may take the session over."""
        if not self.learn:
            return False
        if self.owner is None or self._released or self.last_rx_ns is None:
            return True
        return self.timeout_ns > 0 and now_ns - self.last_rx_ns > self.timeout_ns

    def admits(self, sender: Address, now_ns: int) -> bool:
        """Whether a message from ``sender`` may be looked at (the owner, or anyone when released)."""
        return sender == self.owner or self.owner is None or self.released(now_ns)

    def take(self, sender: Address) -> tuple[bool, bool]:
        """A valid message from an admitted ``sender``: (a new session opened, another owner was
        replaced). A learned session opens anew on a claim or after a release."""
        opened = self.learn and (sender != self.owner or self._released)
        replaced = opened and self.owner is not None and sender != self.owner
        if opened:
            self.owner, self._released = sender, False
        return opened, replaced

    def heard(self, now_ns: int) -> None:
        """The owner's message was taken at ``now_ns`` (its silence counts from here)."""
        self.last_rx_ns = int(now_ns)

    def release(self) -> None:
        """Release a learned owner at once (a fixed one stays); it stays the address until replaced."""
        if self.learn:
            self._released = True
