"""The one error type of hil_adapter_bridge.

Bad input (an unknown register width, a rotation that is not a rotation, a socket address that is
not loopback, a malformed virtual-bus request) raises :class:`BridgeError` with a message naming
the field and the allowed values. It subclasses ``hil_common.errors.HilError`` (a ``ValueError``) so callers that only know the
standard library still catch it.
"""

from __future__ import annotations

from hil_common.errors import HilError

__all__ = ['BridgeError']


class BridgeError(HilError):
    """Invalid argument or protocol violation in the chip emulators, buses or links."""
