"""The one error type of hil_faults.

``FaultError`` subclasses ``ValueError`` so callers guarding numeric input with ``except ValueError``
keep working. Every message names the field and, where there is a closed set, the allowed values;
``field`` carries the field name for callers (the injector's service replies) that want it apart.
"""

from __future__ import annotations

__all__ = ["FaultError"]


class FaultError(ValueError):
    """Bad fault case, campaign file, service request or model input in hil_faults."""

    def __init__(self, message: str, *, field: str = "") -> None:
        super().__init__(message)
        self.field = field
