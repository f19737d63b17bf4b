"""The base error type of hil-fault-lab.

Every package has its own error (``DynamicsError``, ``SensorError``, ``FaultError``, ``BridgeError``,
``CampaignError``, ...) derived from ``HilError``, itself a ``ValueError``, so a caller that only cares
about "bad input" catches one type. ``field`` names the offending field (dotted path) when known.
"""

from __future__ import annotations

__all__ = ["HilError"]


class HilError(ValueError):
    """Bad input or state, with a message a user can act on; ``field`` is the dotted field path."""

    def __init__(self, message: str, field: str = "") -> None:
        super().__init__(message)
        self.field = field
