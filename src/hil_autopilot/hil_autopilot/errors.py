"""The one error type of hil_autopilot.

``AutopilotError`` is a ``hil_common.errors.HilError`` (a ``ValueError``); every message names the
field (with ``file:line`` when it comes from a file) and the allowed values.
"""

from __future__ import annotations

from hil_common.errors import HilError

__all__ = ["AutopilotError"]


class AutopilotError(HilError):
    """Bad input to the reference autopilot: parameter file, mission item, sensor push or call."""
