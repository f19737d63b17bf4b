"""Pure models of hil_dynamics (numpy / numba, no rclpy, no message types).

- ``frames``: the frame conventions (NED/FRD inside, ENU/FLU on topics) and quaternion helpers.
- ``environment``: flat earth <-> LLA, WGS84 gravity, ISA, WMM2025, ambient temperature.
- ``state``: ``TruthBatch``, the truth every sensor model measures.
- ``airframe``: vehicle files (config/vehicles) -> packed arrays; control-effectiveness matrix E.
- ``tasks``: flight tasks -> the leg table the built-in controller flies.
- ``jit``: numba settings shared by the kernel modules (no-NRT flag, one cache stamp for the group).
- ``core``: the array layouts and the 6DOF derivative (actuators, aerodynamics, contacts) in numba.
- ``guidance``: flight-task legs, profiles and path following; ``control``: the built-in controllers;
  ``integrator``: the RK4 loop and the output rows (numba kernels).
- ``sim``: ``simulate(...)`` (offline) and ``Simulator`` (stepping, for the node).

Import the submodules directly; this package imports nothing so that ``frames`` / ``environment`` /
``state`` stay light (``core`` pulls in numba).
"""
