"""The one error type of hil_sensors.

Raised for bad configuration (naming the file, the key and the allowed values), bad arguments to a
model (naming the field and the valid range) and misuse of a stateful model (e.g. a different
random generator on a later call). It subclasses ``hil_common.errors.HilError`` (a ``ValueError``) so generic callers can catch it.
"""

from __future__ import annotations

from hil_common.errors import HilError

__all__ = ["SensorError"]


class SensorError(HilError):
    """A sensor model, chip file or sensor node was given input it cannot use."""
