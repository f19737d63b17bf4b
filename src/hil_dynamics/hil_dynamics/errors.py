"""The one error type of hil_dynamics.

``DynamicsError`` subclasses ``hil_common.errors.HilError`` (a ``ValueError``) so callers that guard numeric input with
``except ValueError`` keep working; every message names the field and the allowed values.
"""

from __future__ import annotations

from hil_common.errors import HilError

__all__ = ["DynamicsError"]


class DynamicsError(HilError):
    """Bad input to a hil_dynamics model, config file, task or node parameter."""
