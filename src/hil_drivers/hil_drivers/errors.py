"""The one error type of hil_drivers: bad driver arguments (a period that is not > 0, a rotation that
is not a rotation, a PROM of the wrong length). A ``ValueError``, so callers that know only the
standard library catch it; the packages above wrap it in their own error where they re-export."""

from __future__ import annotations

__all__ = ["DriverError"]


class DriverError(ValueError):
    """Invalid argument to a driver (the message names the field and what is allowed)."""
