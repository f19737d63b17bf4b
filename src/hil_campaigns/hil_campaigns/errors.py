"""The one error type of hil_campaigns.

``CampaignError`` (a ``hil_common.errors.HilError``, so a ``ValueError``) is raised for a bad
campaign, sweep or launch file (naming ``file:line`` and the field), a bad command-line argument,
and a bag that cannot be read or written (naming the path and the cause).
"""

from __future__ import annotations

from hil_common.errors import HilError

__all__ = ["CampaignError"]


class CampaignError(HilError):
    """Bad campaign, sweep, launch file, argument or bag in hil_campaigns."""
