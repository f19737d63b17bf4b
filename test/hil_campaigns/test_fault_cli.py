"""hil fault CLI: argument parsing into FaultCase (the ROS round trip is in test_fault_injector)."""

from __future__ import annotations

import pytest

from hil_campaigns.cli.fault import build_fault, build_parser, main, parse_param
from hil_campaigns.errors import CampaignError


def test_the_issue_example_becomes_the_expected_fault_case():
    args = build_parser().parse_args(["inject", "imu0", "bias", "--axis", "x", "--value", "0.5", "--at", "10",
                                      "--for", "5"])
    f = build_fault(args)
    assert (f.target, f.mode, f.axes_mask, f.magnitude, f.onset_s, f.duration_s) == ("imu0", "bias", 1, 0.5,
                                                                                       10.0, 5.0)
    assert f.layer == "measurement" and f.quantity == "" and f.validate() is f


def test_params_profiles_and_intermittency_are_passed_through():
    args = build_parser().parse_args([
        "inject", "imu0", "noise", "--layer", "communication", "--param", "ber=1e-3", "--param", "line=sda",
        "--profile", "ramp", "--profile-time", "2", "--intermittency", "periodic", "--period", "1",
        "--duty", "0.5", "--seed", "7", "--id", "n1"])
    f = build_fault(args)
    assert dict(f.params) == {"ber": 1e-3, "line": 3.0}
    assert (f.profile, f.profile_time_s, f.intermittency, f.period_s, f.duty, f.seed, f.fault_id) == (
        "ramp", 2.0, "periodic", 1.0, 0.5, 7, "n1")


def test_bad_params_are_refused_locally():
    with pytest.raises(CampaignError, match="expected key=value"):
        parse_param("ber")
    with pytest.raises(CampaignError, match="value must be a number"):
        parse_param("ber=lots")
    with pytest.raises(CampaignError, match="unknown bus line 'can'"):
        parse_param("line=can")
    assert main(["inject", "imu0", "bias", "--param", "x"]) == 2


def test_clear_needs_an_id_or_all():
    with pytest.raises(SystemExit):
        build_parser().parse_args(["clear", "--bogus"])


def test_px4_form_refuses_bad_names_locally_naming_the_field_and_the_allowed_values(capsys):
    assert main(["px4", "gyros", "off"]) == 2
    assert "field 'unit': unknown unit 'gyros'; allowed: gyro (0), accel (1)" in capsys.readouterr().err
    assert main(["px4", "gyro", "broken"]) == 2
    assert "field 'type': unknown type 'broken'; allowed: ok (0), off (1)" in capsys.readouterr().err
    assert main(["px4", "gyro", "off", "--instance", "-1"]) == 2
    assert "param3 instance -1" in capsys.readouterr().err
    assert main(["px4", "battery", "off"]) == 1  # a pair without a mapping: refused, with the table's reason
    assert "unsupported: battery off: no battery model" in capsys.readouterr().err


def test_px4_instance_zero_reads_the_instances_off_the_graphs_sensor_topics():
    from hil_campaigns.cli.fault import graph_instances

    topics = ["/hil/imu1/batch", "/hil/imu0/batch", "/hil/imu10/imu", "/hil/gnss0/fix", "/hil/faults/set",
              "/hil/truth", "/rosout", "/hil/imu_x/imu"]
    assert graph_instances(topics) == {"imu": ["imu0", "imu1", "imu10"], "gnss": ["gnss0"]}


@pytest.mark.ros
@pytest.mark.slow
def test_px4_form_schedules_through_the_table_on_a_real_injector_and_ok_clears_it(monkeypatch, capsys):
    rclpy = pytest.importorskip("rclpy")
    import threading

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from ros_helpers import new_context

    from hil_faults.nodes.fault_injector import FaultInjector

    ctx = new_context()  # a private domain (test/ros_helpers.py)
    node = FaultInjector(context=ctx, parameter_overrides=[Parameter("time_base", value="start"),
                                                           Parameter("targets", value=["imu0", "baro0"])])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ctx.get_domain_id()))
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.02)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    try:
        assert main(["px4", "baro", "stuck", "--instance", "1"]) == 0
        assert capsys.readouterr().out.strip() == "px4-baro-baro0-stuck-1"
        assert [(f.target, f.layer, f.mode, f.quantity, f.duration_s) for f in node.schedule.faults] == [
            ("baro0", "measurement", "stuck", "pressure", 0.0)]
        assert main(["px4", "gyro", "off", "-i", "2"]) == 1  # imu1: unknown to this injector
        assert "refused: fault injector refused px4-gyro-imu1-off-1" in capsys.readouterr().err
        assert main(["px4", "baro", "ok", "-i", "1"]) == 0
        assert capsys.readouterr().out.strip() == "px4-baro-baro0-stuck-1"
        assert node.schedule.faults == ()
    finally:
        stop.set()
        th.join(timeout=5.0)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
