"""Pure models of hil_dynamics (numpy / numba, no rclpy, no message types).

- ``frames``: the frame conventions (NED/FRD inside, ENU/FLU on topics) and quaternion helpers.
- ``environment``: flat earth <-> LLA, WGS84 gravity, ISA, WMM2025, ambient temperature.
- ``state``: ``TruthBatch``, the truth every sensor model measures.
- ``airframe``: vehicle files (config/vehicles) -> packed arrays; control-effectiveness matrix E.
- ``tasks``: flight tasks -> the leg table the built-in controller flies.
- ``core``: the numba kernels (6DOF derivative, RK4, contacts, controllers) and their array layouts.
- ``sim``: ``simulate(...)`` (offline) and ``Simulator`` (stepping, for the node).

Import the submodules directly; this package imports nothing so that ``frames`` / ``environment`` /
``state`` stay light (``core`` pulls in numba).
"""
