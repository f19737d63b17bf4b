"""Pure measurement models (numpy/scipy/numba, no ROS): FPGA paper eq. 6-17, ADAHRS Fig. 4.

``stages`` (composable chain stages), ``normal`` (the white-noise generator), ``chain`` (one
quantity's chain with the eq. 26 fault hooks), ``config`` (chip files), ``imu``, ``mag``, ``baro``, ``gnss`` (receiver interface + simple
fidelity), ``synthetic`` (truth trajectories for tests and benchmarks).
"""

__all__ = ["baro", "chain", "config", "gnss", "imu", "mag", "normal", "stages", "synthetic"]
