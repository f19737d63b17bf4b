"""The one error type of hil_autopilot.

``AutopilotError`` subclasses ``ValueError``; every message names the field (or file and key) and
the allowed values.
"""

from __future__ import annotations

__all__ = ["AutopilotError"]


class AutopilotError(ValueError):
    """Bad input to the reference autopilot: parameter file, mission item, sensor push or call."""
