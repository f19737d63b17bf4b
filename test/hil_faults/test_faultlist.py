"""The fault-list schema: bare lists, {faults, seed} mappings, campaign-shaped documents, base files."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from hil_faults.errors import FaultError
from hil_faults.models.faultlist import load_fault_file, parse_fault_source, parse_faults

CAMPAIGN = textwrap.dedent("""\
    name: t
    seed: 3
    duration_s: 30.0
    vehicle: quad_x_f450
    task: {type: hover, alt_m: 5.0}
    sensors:
      imu0: {chip: icm20689, rate_hz: 1000.0}
      gnss0: {chip: ublox_m8n, fidelity: constellation}
    faults:
      - {target: imu0, mode: bias, magnitude: 0.5, onset_s: 10.0, duration_s: 5.0}
      - {target: gnss0, layer: receiver, mode: pll_loss, onset_s: 2.0, duration_s: 1.0, seed: 77}
    """)
BARE = "- {target: mag0, mode: bias, magnitude: 1.0e-5, onset_s: 1.0}\n"


def test_parse_faults_accepts_a_campaign_a_faults_mapping_or_a_bare_list():
    faults, targets = parse_fault_source(CAMPAIGN)
    assert [f.fault_id for f in faults] == ["f1-bias", "f2-pll_loss"]
    assert targets == {"imu0": "imu", "gnss0": "gnss"}
    (f,) = parse_faults(BARE)
    assert f.fault_id == "f1-bias" and f.magnitude == 1e-5
    (g,) = parse_faults("seed: 5\nfaults:\n" + "  " + BARE, targets={"mag0": "mag"})
    assert g.seed != f.seed
    with pytest.raises(FaultError, match=r"<text>:1: field '\[0\].target': unknown target 'mag0'"):
        parse_faults(BARE, targets={"imu0": "imu"})


def test_a_campaigns_own_sensors_are_the_targets_and_its_duration_bounds_the_onsets():
    with pytest.raises(FaultError, match=r"field 'faults\[0\].target': unknown target 'mag0'"):
        parse_faults(CAMPAIGN.replace("target: imu0", "target: mag0"))
    with pytest.raises(FaultError, match=r"<text>:10: field 'faults\[0\].onset_s': 40 s is not before the campaign end"):
        parse_faults(CAMPAIGN.replace("onset_s: 10.0", "onset_s: 40.0"))


def test_a_bare_null_mode_is_the_null_fault_also_in_a_base_file(tmp_path: Path):
    (tmp_path / "base.yaml").write_text(CAMPAIGN.replace("mode: bias, magnitude: 0.5", "mode: null"))
    child = "base: base.yaml\nname: child\n"
    faults, _ = parse_fault_source(child, source=str(tmp_path / "child.yaml"), base_dir=tmp_path)
    assert faults[0].mode == "null"


def test_a_base_file_outside_the_roots_is_refused_without_saying_whether_it_exists(tmp_path: Path):
    inside = tmp_path / "lib"
    inside.mkdir()
    (tmp_path / "secret.yaml").write_text(CAMPAIGN)
    msgs = []
    for base in ("../secret.yaml", "../missing.yaml"):
        with pytest.raises(FaultError) as exc:
            parse_fault_source(f"base: {base}\n", source="<yaml_text>", base_dir=inside, roots=[inside])
        msgs.append(str(exc.value).replace(base, "X"))
    assert msgs[0] == msgs[1] and "not inside the allowed directories" in msgs[0]


def test_a_named_campaign_file_is_found_in_the_library():
    faults, targets, name = load_fault_file("default")
    assert name == "default" and len(faults) == 3 and targets == {"imu0": "imu", "mag0": "mag", "baro0": "baro",
                                                                  "gnss0": "gnss"}
    with pytest.raises(FaultError, match="campaign file 'nope.yaml' not found"):
        load_fault_file("nope.yaml")


def test_a_fault_file_is_named_by_its_own_name_key_else_its_stem(tmp_path):
    (tmp_path / "base.yaml").write_text("name: the-base\nsensors: {imu0: {}}\n")
    (tmp_path / "named.yaml").write_text("base: base.yaml\nname: my-run\n"
                                         "faults: [{target: imu0, mode: bias, onset_s: 1}]\n")
    (tmp_path / "plain.yaml").write_text("base: base.yaml\nfaults: [{target: imu0, mode: bias, onset_s: 1}]\n")
    (tmp_path / "list.yaml").write_text("- {target: imu0, mode: bias, onset_s: 1}\n")
    got = {n: load_fault_file(tmp_path / f"{n}.yaml") for n in ("named", "plain", "list")}
    assert {n: g[2] for n, g in got.items()} == {"named": "my-run", "plain": "plain", "list": "list"}
    assert got["named"][1] == {"imu0": "imu"} and got["list"][1] is None
    assert [f.fault_id for f in got["plain"][0]] == ["f1-bias"]
