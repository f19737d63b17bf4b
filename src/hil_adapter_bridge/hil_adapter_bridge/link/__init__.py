"""The FPGA link: versioned UDP protocol codec (pure), sequence statistics and a socket endpoint.

``protocol`` encodes and decodes datagrams (spec and golden vectors: docs/fpga_link.md),
``stats`` counts lost, duplicated, reordered and corrupted datagrams, ``endpoint`` is the small
non-blocking UDP socket class both the bridge and the software FPGA use, ``session`` the one rule of
who owns a session (the endpoint's and the software FPGA's PWM input).
"""

from hil_adapter_bridge.link.endpoint import LinkEndpoint, Received, check_address
from hil_adapter_bridge.link.protocol import Chip, Frame, FrameType, Role
from hil_adapter_bridge.link.stats import LinkStats, SequenceTracker

__all__ = ["Chip", "Frame", "FrameType", "LinkEndpoint", "LinkStats", "Received", "Role", "SequenceTracker",
           "check_address"]
