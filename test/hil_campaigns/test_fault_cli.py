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
