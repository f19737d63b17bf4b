"""FaultCase: fields, windows, validation messages, dict round trip."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest

from hil_faults.errors import FaultError
from hil_faults.models.fault import FaultCase, Params, axes_mask_from, axes_names, cut, shown

MSG_FIELDS = ["fault_id", "target", "quantity", "axes_mask", "layer", "mode", "magnitude", "params",
              "profile", "profile_time_s", "onset_s", "duration_s", "intermittency", "period_s", "duty",
              "rate_hz", "seed"]


def bias(**kw: object) -> FaultCase:
    base = dict(fault_id="f1", target="imu0", mode="bias", magnitude=0.5, onset_s=10.0, duration_s=5.0)
    base.update(kw)
    return FaultCase(**base)  # type: ignore[arg-type]


def test_fields_match_the_message_with_params_in_place_of_the_key_value_arrays():
    assert [f.name for f in dataclasses.fields(FaultCase)] == MSG_FIELDS


def test_fault_case_is_frozen_hashable_and_picklable():
    f = bias(params={"std": 0.1})
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.magnitude = 1.0  # type: ignore[misc]
    assert hash(f) == hash(bias(params={"std": 0.1}))
    assert pickle.loads(pickle.dumps(f)) == f
    assert isinstance(f.params, Params) and dict(f.params) == {"std": 0.1}


def test_window_is_sample_exact_in_integer_nanoseconds():
    f = bias(onset_s=10.0, duration_s=5.0)
    t = np.array([9_999_999_999, 10_000_000_000, 14_999_999_999, 15_000_000_000])
    assert f.active(t).tolist() == [False, True, True, False]
    assert f.onset_ns == 10_000_000_000 and f.end_ns == 15_000_000_000


def test_zero_duration_is_permanent():
    f = bias(duration_s=0.0)
    assert f.end_ns is None
    assert f.active([10**9 * 10, 10**9 * 10**6]).all()


def test_state_at_reports_armed_active_inactive_expired():
    f = bias(intermittency="periodic", period_s=2.0, duty=0.5)
    assert f.state_at(9 * 10**9) == "armed"
    assert f.state_at(10 * 10**9) == "active"
    assert f.state_at(11 * 10**9 + 1) == "inactive"
    assert f.state_at(15 * 10**9) == "expired"


@pytest.mark.parametrize("kw, field, match", [
    (dict(mode="biass"), "mode", "unknown fault mode 'biass'.*allowed: scale, bias"),
    (dict(layer="bus"), "layer", "unknown layer 'bus'.*allowed: measurement, communication, receiver"),
    (dict(magnitude=math.nan), "magnitude", "must be finite"),
    (dict(onset_s=math.inf), "onset_s", "must be finite"),
    (dict(duration_s=-1.0), "duration_s", "must be >= 0"),
    (dict(magnitude=1e6), "magnitude", r"out of range.*allowed: \[-2000, 2000\] m/s\^2"),
    (dict(quantity="pressure"), "quantity", "not measured by 'imu0'.*accel, gyro, temperature"),
    (dict(target=""), "target", "must name a sensor instance"),
    (dict(params={"ber": 0.1}), "params.ber", "unknown parameter 'ber' for mode 'bias'; allowed: [(]none[)]"),
    (dict(profile="square"), "profile", "allowed: step, ramp, sine"),
    (dict(profile="ramp"), "profile_time_s", "must be > 0 for profile 'ramp'"),
    (dict(intermittency="periodic", period_s=1.0, duty=1.5), "duty", r"allowed: \(0, 1\]"),
    (dict(intermittency="random"), "rate_hz", "out of range for random"),
    (dict(mode="intermittent", magnitude=0.0), "intermittency", "needs an intermittency"),
    (dict(axes_mask=9), "axes_mask", "allowed: 0..7"),
    (dict(seed=-1), "seed", "allowed: 0..2"),
    (dict(layer="receiver", mode="pll_loss", magnitude=0.0), "target", "need a GNSS target"),
    (dict(layer="communication", mode="open", quantity="accel"), "quantity", "must be empty"),
])
def test_validate_names_the_field_and_the_allowed_values(kw, field, match):
    with pytest.raises(FaultError, match=match) as err:
        bias(**kw).validate()
    assert err.value.field == field
    assert f"field '{field}'" in str(err.value)


def test_validate_checks_targets_and_onset_in_the_past():
    f = bias()
    assert f.validate(targets=["imu0", "gnss0"]) is f
    with pytest.raises(FaultError, match="unknown target 'imu0'; allowed: baro0, mag0"):
        f.validate(targets={"mag0": "mag", "baro0": "baro"})
    with pytest.raises(FaultError, match=r"in the past \(now 12 s\)"):
        f.validate(now_s=12.0)
    assert f.validate(now_s=10.0) is f


def test_params_of_the_right_mode_are_range_checked():
    bias(mode="spike", magnitude=100.0, params={"samples": 3}).validate()
    with pytest.raises(FaultError, match="field 'params.samples': must be an integer"):
        bias(mode="spike", magnitude=100.0, params={"samples": 2.5}).validate()
    with pytest.raises(FaultError, match=r"field 'params.ber': 2 out of range; allowed: \[0, 1\]"):
        FaultCase(target="imu0", layer="communication", mode="noise", params={"ber": 2.0}).validate()


def test_axes_mask_helpers_accept_letters_lists_and_all():
    assert axes_mask_from("x") == 1 and axes_mask_from("xz") == 5 and axes_mask_from(["y"]) == 2
    assert axes_mask_from("all") == 0 and axes_names(0) == "all" and axes_names(6) == "yz"
    assert bias(axes_mask=5).axes(3).tolist() == [True, False, True]
    with pytest.raises(FaultError, match="unknown axis 'w'"):
        axes_mask_from("w")


def test_dict_round_trip_and_aliases():
    f = bias(params={"std": 0.2}, seed=7, intermittency="random", rate_hz=2.0, mode="noise", magnitude=3.0)
    assert FaultCase.from_dict(f.to_dict()) == f
    g = FaultCase.from_dict({"target": "imu0", "layer": "communication", "mode": "open",
                             "params": {"line": "miso", "bit_mask": 1}, "axes": "x"})
    assert g.params["line"] == 1.0 and g.axes_mask == 1
    with pytest.raises(FaultError, match="field 'onset': unknown fault field"):
        FaultCase.from_dict({"target": "imu0", "mode": "bias", "onset": 3})
    with pytest.raises(FaultError, match="field 'magnitude': must be a number"):
        FaultCase.from_dict({"target": "imu0", "mode": "bias", "magnitude": "big"})


def test_empty_quantity_means_the_main_quantity_except_for_temperature():
    assert bias(quantity="").applies_to("imu0", "accel")
    assert not bias(quantity="").applies_to("imu0", "gyro")
    temp = bias(mode="temperature", magnitude=1.0, quantity="")
    assert temp.applies_to("imu0", "gyro") and temp.applies_to("imu0", "temperature")
    assert bias(quantity="gyro").applies_to("imu0", "gyro")


def test_the_cached_hash_is_not_pickled_because_string_hashes_differ_between_processes():
    f = bias()
    hash(f)
    assert "_hash" in f.__dict__ and "_hash" not in f.__getstate__()
    g = pickle.loads(pickle.dumps(f))
    assert "_hash" not in g.__dict__ and g == f and {f: 1}[g] == 1


def test_cut_and_shown_mark_a_cut_with_dots_within_the_limit():
    assert cut("abcdef", 6) == "abcdef" and cut("abcdefg", 6) == "abc..."
    assert shown("x" * 100, 10) == "'xxxxxx..." and shown(1.5) == "1.5"
