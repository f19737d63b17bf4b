"""The closed loop offline: the reference autopilot flies on the faulted sensors, and faults change flights."""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest

from hil_campaigns.campaign import parse_campaign
from hil_campaigns.closedloop import fly
from hil_campaigns.dut_spec import DutSpec
from hil_campaigns.errors import CampaignError
from hil_campaigns.runner.models import sim_kwargs
from hil_campaigns.runner.offline import fly_campaign, sensor_factory
from hil_dynamics.models.outcome import tilt_deg

HOVER = textwrap.dedent("""\
    name: cl
    seed: 3
    duration_s: 12.0
    vehicle: quad_x_f450
    task: {type: hover, alt_m: 8.0}
    sensors:
      imu0: {chip: icm20689, rate_hz: 1000.0}
      mag0: {chip: ist8310, rate_hz: 100.0}
      baro0: {chip: ms5611, rate_hz: 50.0}
      gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: simple}
    dut: {twin: false}
    """)


def _campaign(faults: str = "", **changes: object):
    c = parse_campaign(HOVER + (f"faults:\n  - {faults}\n" if faults else ""))
    return dataclasses.replace(c, **changes) if changes else c


@pytest.fixture(scope="module")
def nominal():
    c = _campaign()
    return c, fly(c, c.dut, sim_kwargs(c), sensor_factory(c), keep_samples=True)


def test_the_dut_is_the_default_for_the_quad_and_none_is_open_loop():
    assert parse_campaign(HOVER.replace("dut: {twin: false}\n", "")).dut == DutSpec()
    assert not parse_campaign(HOVER.replace("dut: {twin: false}", "dut: none")).dut.closed_loop
    with pytest.raises(CampaignError, match=r"field 'dut.name': unknown DUT 'px5'; allowed: reference, none"):
        parse_campaign(HOVER.replace("dut: {twin: false}", "dut: px5"))
    assert parse_campaign(HOVER.replace("dut: {twin: false}", "dut: {path: chip}")).dut.path == "chip"
    with pytest.raises(CampaignError, match=r"field 'dut.path': 'chip' needs the reference DUT"):
        parse_campaign(HOVER.replace("dut: {twin: false}", "dut: {name: none, path: chip}"))
    with pytest.raises(CampaignError, match=r"^<text>:11: field 'dut.params': no autopilot parameter file 'nope'; "
                                            r"allowed: hexa_x, quad_x_f450"):
        parse_campaign(HOVER.replace("dut: {twin: false}", "dut: {params: nope}"))
    boat = HOVER.replace("vehicle: quad_x_f450", "vehicle: boat").replace("task: {type: hover, alt_m: 8.0}",
                                                                          "task: {type: cruise, speed_mps: 2.0}")
    assert not parse_campaign(boat.replace("dut: {twin: false}\n", "")).dut.closed_loop  # no autopilot file


def test_a_nominal_hover_holds_position_on_the_estimated_state(nominal):
    _, flight = nominal
    tr = flight.truth
    settled = tr.t_ns >= 4_000_000_000
    horiz = np.hypot(tr.pos_ned_m[settled, 0], tr.pos_ned_m[settled, 1])
    height_err = np.abs(tr.pos_ned_m[settled, 2] + 8.0)
    assert horiz.max() < 3.0 and height_err.max() < 1.0  # GNSS-limited (M8N ~1-2 m); measured ~1.3 / 0.3
    assert tilt_deg(tr.quat_wxyz).max() < 10.0
    assert flight.events == []  # no impact, flip or geofence
    est = np.array([e.pos_ned_m for e in flight.log.est])
    idx = np.searchsorted(tr.t_ns, [e.t_ns for e in flight.log.est])
    assert np.abs(est - tr.pos_ned_m[np.clip(idx, 0, len(tr) - 1)]).max() < 3.0
    assert len(flight.log.cmd_t_ns) == 12 * 250 and all(flight.log.cmd_armed)


def test_the_dut_saw_exactly_the_samples_the_recording_pass_measures(nominal):
    c, flight = nominal
    make = sensor_factory(c)
    for name in ("imu0", "mag0", "baro0", "gnss0"):
        model, rng, period = make(name)
        seen = flight.seen[name]
        t = np.concatenate([s.t_ns for s in seen])
        again = model.measure(flight.truth, t, rng)
        if name == "imu0":
            got = np.concatenate([s.faulted.accel_frd_mps2 for s in seen])
            np.testing.assert_array_equal(got, again.faulted.accel_frd_mps2)
        elif name == "mag0":
            np.testing.assert_array_equal(np.concatenate([s.faulted for s in seen]), again.faulted)
        elif name == "baro0":
            np.testing.assert_array_equal(np.concatenate([s.pressure_pa_faulted for s in seen]),
                                          again.pressure_pa_faulted)
        else:  # the receiver looks back (its latency): the loop must give it the same truth as the recording
            for field in ("lat_deg", "alt_m", "vel_ned_mps", "h_acc_m"):
                np.testing.assert_array_equal(np.concatenate([getattr(s.faulted, field) for s in seen]),
                                              getattr(again.faulted, field))


def test_a_flight_is_deterministic(nominal):
    c, flight = nominal
    again = fly(c, c.dut, sim_kwargs(c), sensor_factory(c))
    np.testing.assert_array_equal(again.truth.pos_ned_m, flight.truth.pos_ned_m)
    np.testing.assert_array_equal(np.array(again.log.cmd_controls), np.array(flight.log.cmd_controls))


def test_a_stuck_accelerometer_is_noticed_by_the_estimator_and_changes_the_flight():
    c = _campaign("{target: imu0, quantity: accel, mode: stuck, onset_s: 5.0, duration_s: 0.0}",
                  dut=DutSpec(twin=True))
    flight, summary = fly_campaign(c)
    assert summary.detection_delay_s is not None and summary.detection_delay_s < 2.0
    assert summary.outcome != "nominal"
    kinds = {e.kind for e in flight.log.events}
    assert kinds & {"ekf_flag", "failsafe_estimator"}


def test_a_small_vertical_accel_bias_is_absorbed_by_the_bias_state():
    # a vertical bias is observable in a hover (baro and GNSS height); a horizontal one trades against tilt
    c = _campaign("{target: imu0, quantity: accel, axes: z, mode: bias, magnitude: 0.3, onset_s: 3.0, duration_s: 0.0}",
                  dut=DutSpec(twin=True))
    flight, summary = fly_campaign(c)
    assert summary.outcome in ("nominal", "degraded") and summary.time_to_loss_of_control_s is None
    assert summary.max_pos_err_vs_twin_m is not None and summary.max_pos_err_vs_twin_m < 3.0
    bias = flight.log.est[-1].accel_bias_frd_mps2[2]
    assert bias == pytest.approx(0.3, abs=0.12)  # the EKF learned the bias it was given


def test_the_offline_bag_carries_the_node_s_dut_messages_byte_for_byte(nominal, tmp_path):
    """/hil/actuators and /hil/dut/* of the offline runner are the autopilot node's messages (one field
    builder, hil_autopilot.conversions): the CDR the node would publish for the same log (padding
    zeroed: Fast CDR leaves it uninitialised, the recorder canonicalises it)."""
    rclpy_serialization = pytest.importorskip("rclpy.serialization")
    from hil_autopilot.nodes.autopilot_node import command_msg, estimate_msg, event_msg, status_msg
    from hil_campaigns.bag import BagWriter, canonical_cdr, read_bag
    from hil_campaigns.closedloop import write_dut_topics
    from hil_common.frames import quat_to_dcm

    _, flight = nominal
    log = flight.log
    with BagWriter(tmp_path / "dut") as bag:
        write_dut_topics(bag, flight)
    data = read_bag(tmp_path / "dut")
    want = {
        "/hil/actuators": [command_msg(t, u, a) for t, u, a in zip(log.cmd_t_ns, log.cmd_controls, log.cmd_armed,
                                                                     strict=True)],
        "/hil/dut/estimate": [estimate_msg(e, e.t_ns) for e in log.est],
        "/hil/dut/status": [status_msg(st, st.t_ns) for st in log.status],
        "/hil/dut/events": [event_msg(ev) for ev in log.events],
    }
    for topic, msgs in want.items():
        td = data.topics[topic]
        assert len(td.raw) == len(msgs) > 0, topic
        for k, (raw, m) in enumerate(zip(td.raw, msgs, strict=True)):
            node_cdr = canonical_cdr(rclpy_serialization.serialize_message(m), td.msgtype)
            assert bytes(raw) == node_cdr, f"{topic}[{k}] differs from the node's message"
    # the REP-103 choices: twist in base_link FLU, the EKF's variances, lockstep as the node sends it
    est = data.topics["/hil/dut/estimate"].messages()[-1]
    q = est.pose.pose.orientation
    v_enu = np.array([log.est[-1].vel_ned_mps[1], log.est[-1].vel_ned_mps[0], -log.est[-1].vel_ned_mps[2]])
    v_flu = quat_to_dcm([q.w, q.x, q.y, q.z]).T @ v_enu
    lin = est.twist.twist.linear
    np.testing.assert_allclose([lin.x, lin.y, lin.z], v_flu, atol=1e-12)
    assert est.child_frame_id == "base_link" and est.pose.covariance[0] > 0.0 and est.twist.covariance[21] == -1.0
    assert all(m.lockstep and m.source == 3 for m in data.topics["/hil/actuators"].messages())
