"""Sweep files: a bad file names file, line and field; mode names and inherited bases survive loading."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep import expand, load_sweep, validate_plan


@pytest.mark.parametrize(("body", "message"), [
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: [1]\nbogus: 3\n",
     r"sweep.yaml:5: bogus: unknown key; allowed: name, description, base"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: {uniform: [0, 1]}\n",
     r"sweep.yaml:4: parameters.faults.0.magnitude: unknown kind 'uniform' for strategy grid; "
     r"allowed: values, linspace, logspace, integers \(random distributions need strategy: random\)"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.2.magnitude: [1]\n",
     r"sweep.yaml:4: parameters.faults.2.magnitude: .*index 2 out of range .*\(in the base campaign\)"),
    ("base: base.yaml\nseed: 1\nparameters:\n  'faults.0.target,faults.0.quantity': [[imu0, accel], [mag0]]\n",
     r"sweep.yaml:4: parameters.faults.0.target,faults.0.quantity\[1\]: linked paths need lists of 2 values"),
    ("base: base.yaml\nseed: -1\n", r"sweep.yaml:2: seed: must be an integer 0..2\*\*63-1"),
    ("base: base.yaml\nseed: 1\nstrategy: random\nparameters:\n  seed: [1]\n",
     r"sweep.yaml:1: samples: a random sweep needs samples"),
    ("base: missing.yaml\nseed: 1\n", r"sweep.yaml:1: base: cannot read .*missing.yaml"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.onset_s: {linspace: [0, 1, 2.5]}\n",
     r"sweep.yaml:4: parameters.faults.0.onset_s.linspace: n must be a positive integer"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.onset_s: [1]\n  faults[fault_id=f1].onset_s: [2]\n",
     r"sweep.yaml:5: parameters.faults\[fault_id=f1\].onset_s: path faults\[fault_id=f1\].onset_s addresses the same "
     r"value as faults.0.onset_s \(line 4\)"),
    ("base: base.yaml\nseed: [1\n", r"sweep.yaml:3: not valid YAML"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: [1]\n  faults.0.magnitude: [2]\n",
     r"sweep.yaml:5: field 'parameters.faults.0.magnitude': duplicate key"),
])
def test_a_bad_sweep_file_names_file_line_and_field(tmp_path: Path, body: str,
                                                    message: str, kit) -> None:
    (tmp_path / "bad_base.yaml").write_text(kit.base_text.replace("duration_s: 2.0", "duration_s: -2.0"))
    with pytest.raises(CampaignError, match=message):
        load_sweep(kit.write(body))


@pytest.mark.parametrize("value", [-1, "soon", True, 1e9])
def test_a_bad_timeout_is_rejected_naming_the_field(tmp_path: Path, value, kit) -> None:
    with pytest.raises(CampaignError, match="timeout_s"):
        load_sweep(kit.write(f"base: base.yaml\nseed: 1\ntimeout_s: {value}\nparameters: {{}}\n"))


def test_fault_modes_off_and_null_stay_mode_names_and_inherited_bases_are_flattened(
        tmp_path: Path, kit) -> None:
    (tmp_path / "child.yaml").write_text("base: base.yaml\nname: child\nduration_s: 3.0\n")
    spec = load_sweep(kit.write("base: child.yaml\nseed: 3\nparameters:\n"
                                            "  faults.0.mode: [off, null, stuck]\n"))
    plans = expand(spec)
    assert [p.params["faults.0.mode"] for p in plans] == ["off", "null", "stuck"]
    for plan in plans:
        assert validate_plan(plan) == ""
        doc = yaml.safe_load(plan.campaign_text)
        assert "base" not in doc and doc["duration_s"] == 3.0 and doc["sensors"]["imu0"]["chip"] == "icm20689"
    from hil_campaigns.campaign import parse_campaign

    assert [parse_campaign(p.campaign_text).faults[0].mode for p in plans] == ["off", "null", "stuck"]
