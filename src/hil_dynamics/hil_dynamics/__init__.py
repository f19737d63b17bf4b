"""hil_dynamics: vehicle truth for hil-fault-lab.

Pure models (``hil_dynamics.models``: frames, environment, truth batch, rigid body, airframes,
controller, flight tasks, offline ``simulate``) and a thin ROS node (``hil_dynamics.nodes``).
"""

from hil_dynamics.errors import DynamicsError

__all__ = ["DynamicsError"]
