"""Pure fault models of hil_faults (numpy only; no rclpy, no message types).

- ``fault``: ``FaultCase``, the fault as data; ``catalog``: modes, quantities, units, ranges;
- ``profile``: time window, intermittency, magnitude profile, counter-based randomness;
- ``measurement``: ``MeasurementFaults`` (eq. 18-22, 26) for the sensor chains;
- ``communication``: ``apply_bus_faults`` (eq. 23-25, 27) for the adapter bridge;
- ``receiver``: ``receiver_effects`` (ADAHRS Table 3) for the GNSS models;
- ``campaign``: campaign files into frozen dataclasses; ``credibility``: eq. 28.
"""

from hil_faults.models.communication import apply_bus_faults
from hil_faults.models.fault import FaultCase
from hil_faults.models.measurement import MeasurementFaults, PreEffects
from hil_faults.models.receiver import ReceiverEffects, receiver_effects

__all__ = [
    "FaultCase",
    "MeasurementFaults",
    "PreEffects",
    "ReceiverEffects",
    "apply_bus_faults",
    "receiver_effects",
]
