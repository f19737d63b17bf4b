"""ROS 2 node of hil_autopilot: a thin shell over hil_autopilot.models.autopilot.ReferenceAutopilot.

Importing this package applies the lab's loopback-only DDS discovery default before any node calls
rclpy.init (see hil_common.rosenv).
"""

from hil_common.rosenv import ensure_loopback_discovery

ensure_loopback_discovery()
