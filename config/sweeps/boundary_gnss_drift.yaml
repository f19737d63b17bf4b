# Boundary search: at which GNSS position drift rate (north) does the closed loop go from absorbed to
# degraded (the vehicle led away from its fault-free twin by more than 2 m, or estimator flags),
# failsafe and crash, at two onsets? gnss0 drift 0..10 m/s, bisection to 0.6 m/s.
# Short flights (12 s, onset at 4 s or 8 s) so the example runs in minutes on 2 shared cores; with
# the fault-free twin (the degraded class compares the flight with it).
#   bin/hil sweep config/sweeps/boundary_gnss_drift.yaml     # -> runs/sweeps/boundary_gnss_drift/boundary.png
name: boundary_gnss_drift
description: gnss0 position drift north 0..10 m/s at onsets 4 s and 8 s, closed-loop hover, bisection to 0.6 m/s
base: ../campaigns/sweep_closed_loop.yaml
seed: 20261218
seed_policy: common
strategy: boundary
boundary:
  parameter: faults.0.magnitude
  range: [0.0, 10.0]
  initial: 5
  tolerance: 0.6
  onset: {path: faults.0.onset_s, values: [4.0, 8.0]}
  max_runs: 80
parameters:
  duration_s: [12.0]
  faults.0.target,faults.0.quantity,faults.0.axes,faults.0.mode: [[gnss0, position, x, drift]]
