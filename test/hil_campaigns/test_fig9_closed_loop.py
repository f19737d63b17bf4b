"""FPGA paper Fig. 9's accelerometer fault kinds flown closed loop: each has its own, explained effect.

One 14 s hover of the quad per kind, the fault on imu0's accelerometer from 5 s, the reference
autopilot flying on the faulted data (its EKF, failsafes and controller), against the fault-free
twin. What the reference autopilot does (measured, and the reason):

- bias 0.5 m/s^2 on x, drift 0.25 m/s^2/s on x: absorbed by the accel bias state (no flag,
  no failsafe, the vehicle stays within a few metres of its twin);
- noise x30 + 2 m/s^2: absorbed (GNSS and baro fusion bound the velocity error; the rate loop runs
  on the gyro);
- spike 60 m/s^2 on x (2 samples at a time): absorbed (a few samples in the 250 Hz deltas);
- scale x1.8 on every axis: the predicted specific force is 1.8 g, GNSS velocity is rejected, the
  estimator failsafe lands on a diverged estimate, the tilt limit cuts the motors: crash;
- null and stuck: the IMU stuck check flags within a few samples, the estimator failsafe descends
  at fixed attitude without a usable accelerometer; the touchdown is too fast: crash.
"""

from __future__ import annotations

import textwrap

import pytest

from hil_campaigns.campaign import parse_campaign
from hil_campaigns.runner.offline import fly_campaign

pytestmark = pytest.mark.slow

BASE = textwrap.dedent("""\
    name: fig9
    seed: 9
    duration_s: 14.0
    vehicle: quad_x_f450
    task: {type: hover, alt_m: 8.0}
    sensors:
      imu0: {chip: icm20689, rate_hz: 1000.0}
      mag0: {chip: ist8310, rate_hz: 100.0}
      baro0: {chip: ms5611, rate_hz: 50.0}
      gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: simple}
    faults:
      - {target: imu0, quantity: accel, onset_s: 5.0, %s}
    """)
KINDS = {
    "bias": "axes: x, mode: bias, magnitude: 0.5, duration_s: 0.0",
    "drift": "axes: x, mode: drift, magnitude: 0.25, duration_s: 6.0",
    "noise": "mode: noise, magnitude: 30.0, params: {std: 2.0}, duration_s: 6.0",
    "spike": "axes: x, mode: spike, magnitude: 60.0, duration_s: 6.0",
    "scale": "mode: scale, magnitude: 1.8, duration_s: 6.0",
    "null": "mode: null, duration_s: 0.0",
    "stuck": "mode: stuck, duration_s: 0.0",
}
ABSORBED = ("bias", "drift", "noise", "spike")


@pytest.fixture(scope="module")
def summaries():
    return {k: fly_campaign(parse_campaign(BASE % v))[1] for k, v in KINDS.items()}


@pytest.mark.parametrize("kind", ABSORBED)
def test_small_and_white_accel_faults_are_absorbed(summaries, kind):
    s = summaries[kind]
    assert s.outcome in ("nominal", "degraded"), s
    assert s.time_to_loss_of_control_s is None and s.time_to_failsafe_s is None
    assert s.max_pos_err_vs_twin_m is not None and s.max_pos_err_vs_twin_m < 4.0


@pytest.mark.parametrize("kind", ("null", "stuck"))
def test_a_dead_accelerometer_is_flagged_at_once_and_the_failsafe_fires(summaries, kind):
    s = summaries[kind]
    assert s.detection_delay_s is not None and s.detection_delay_s < 0.5
    assert s.time_to_failsafe_s is not None and s.time_to_failsafe_s < 0.5
    assert any(e["kind"] == "failsafe_estimator" for e in s.dut_events)
    assert s.outcome in ("crashed", "failsafe-landed", "lost-control")


def test_a_scale_fault_makes_the_estimate_diverge_and_the_vehicle_crash(summaries):
    s = summaries["scale"]
    assert s.outcome in ("crashed", "lost-control")
    assert s.detection_delay_s is not None and s.time_to_loss_of_control_s is not None
    assert s.detection_delay_s < s.time_to_loss_of_control_s  # flagged before the loss, too late to save it


def test_every_kind_leaves_its_own_trace(summaries):
    traces = {(s.outcome, round(s.max_pos_err_vs_twin_m or 0.0, 3), round(s.max_est_att_err_deg, 2))
              for s in summaries.values()}
    assert len(traces) == len(KINDS)
