"""hil_autopilot: the reference flight stack, a device under test for hil-fault-lab.

It sees the platform only as a real autopilot does: sensor samples in (IMU, magnetometer,
barometer, GNSS), normalised actuator commands out. Pure models in ``hil_autopilot.models``
(parameters, mission items, the compiled estimator/controller/failsafe core and the
``ReferenceAutopilot`` class); it imports no other hil-fault-lab package.
"""

from hil_autopilot.errors import AutopilotError

__all__ = ["AutopilotError"]
