"""Pure models of hil_autopilot (numpy / numba, no rclpy, no message types, no platform packages).

- ``params``: the parameter files (config/autopilot/<vehicle>.yaml) -> frozen dataclasses -> arrays.
- ``mission``: mission items and their compiled array.
- ``core``: the numba core: array layouts, EKF, selector, failsafes, mission executor, controller,
  mixer, and the one per-period ``step``.
- ``events``: event rows -> named records.
- ``autopilot``: ``ReferenceAutopilot``, the Python API around ``core.step``.

Import the submodules directly (``core`` pulls in numba).
"""
