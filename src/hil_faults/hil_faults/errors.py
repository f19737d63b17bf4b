"""The one error type of hil_faults.

``FaultError`` subclasses ``hil_common.errors.HilError`` (a ``ValueError``) so callers guarding numeric input with ``except ValueError``
keep working. Every message names the field and, where there is a closed set, the allowed values;
``field`` carries the field name for callers (the injector's service replies) that want it apart.
"""

from __future__ import annotations

from hil_common.errors import HilError

__all__ = ["FaultError"]


class FaultError(HilError):
    """Bad fault case, campaign file, service request or model input in hil_faults."""

