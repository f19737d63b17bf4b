"""Campaign loader: validation with file:line, base files, seeds, and the shipped library."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from hil_campaigns.campaign import Campaign, campaigns_dir, load_campaign, parse_campaign
from hil_campaigns.errors import CampaignError
from hil_faults.models import catalog

LIB = campaigns_dir()
MINIMAL = textwrap.dedent("""\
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


def broken(line_no: int, new: str) -> str:
    lines = MINIMAL.splitlines()
    lines[line_no - 1] = new
    return "\n".join(lines) + "\n"


def test_minimal_campaign_loads_into_frozen_dataclasses():
    c = parse_campaign(MINIMAL)
    assert isinstance(c, Campaign) and c.name == "t" and c.seed == 3 and c.duration_s == 30.0
    assert c.targets == {"imu0": "imu", "gnss0": "gnss"}
    assert c.sensors["gnss0"].fidelity == "constellation" and c.sensors["gnss0"].rate_hz is None
    assert c.physics_rate_hz == 1000.0 and c.home.lat_deg == pytest.approx(47.397742)
    assert [f.fault_id for f in c.faults] == ["f1-bias", "f2-pll_loss"]
    assert c.faults[1].seed == 77
    assert c.text == MINIMAL and c.start_epoch_unix_s > 1.7e9


def test_fault_seeds_derive_from_the_campaign_seed_unless_given():
    a, b = parse_campaign(MINIMAL), parse_campaign(MINIMAL, seed=4)
    assert a.faults[0].seed != b.faults[0].seed and b.seed == 4
    assert a.faults[1].seed == b.faults[1].seed == 77
    assert parse_campaign(MINIMAL).faults == a.faults


@pytest.mark.parametrize("line_no, new, match", [
    (3, "duration_s: -1", r"<text>:3: field 'duration_s': -1 out of range"),
    (7, "  imu0: {chip: icm20689, rate_hz: fast}", r"<text>:7: field 'sensors.imu0.rate_hz': must be a number"),
    (10, "  - {target: imu0, mode: biass, magnitude: 0.5}",
     r"<text>:10: field 'faults\[0\].mode': unknown fault mode 'biass'.*allowed: scale, bias"),
    (10, "  - {target: imu9, mode: bias, magnitude: 0.5}",
     r"<text>:10: field 'faults\[0\].target': unknown target 'imu9'; allowed: gnss0, imu0"),
    (10, "  - {target: imu0, mode: bias, magnitude: 5000.0}",
     r"<text>:10: field 'faults\[0\].magnitude': 5000 out of range.*\[-2000, 2000\] m/s\^2"),
    (10, "  - {target: imu0, mode: bias, magnitude: 0.5, onset_s: 40.0}",
     r"field 'faults\[0\].onset_s': 40 s is not before the campaign end"),
    (10, "  - {target: imu0, mode: spike, magnitude: 9.0, params: {samples: 1.5}}",
     r"<text>:10: field 'faults\[0\].params.samples': must be an integer"),
    (8, "  gnss0: {chip: ublox_m8n, fidelity: perfect}",
     r"<text>:8: field 'sensors.gnss0.fidelity': unknown value 'perfect'; allowed: simple, constellation"),
    (1, "nmae: t", r"<text>:1: field 'nmae': unknown campaign key 'nmae'; allowed: name, description"),
    (5, "task: [hover]", r"<text>:5: field 'task': must be a mapping"),
    (5, "task: {type: hover, altitude: 5.0}", r"<text>:5: field 'task': task\(hover\): unknown keys \['altitude'\]"),
    (4, "vehicle: blimp", r"<text>:4: field 'vehicle': unknown vehicle 'blimp'; allowed: .*quad_x_f450"),
    (7, "  imu0: {chip: ist8310}", r"<text>:7: field 'sensors.imu0.chip': chip 'ist8310' is a mag sensor, not imu"),
    (7, "  imu0: {chip: bmi088}", r"<text>:7: field 'sensors.imu0.chip': unknown chip 'bmi088'; allowed: icm20689"),
])
def test_errors_name_file_line_and_field(line_no, new, match):
    with pytest.raises(CampaignError, match=match):
        parse_campaign(broken(line_no, new))


def test_yaml_syntax_errors_name_the_line(tmp_path: Path):
    p = tmp_path / "bad.yaml"
    p.write_text(broken(7, "  imu0: {chip: icm20689, rate_hz: 1000.0"))
    with pytest.raises(CampaignError, match=r"bad.yaml:8: not valid YAML"):
        load_campaign(p)


def test_a_field_error_deep_in_a_multi_line_fault_names_its_own_line():
    text = MINIMAL + ("  - target: imu0\n"
                      "    mode: noise\n"
                      "    magnitude: 2.0\n"
                      "    params:\n"
                      "      std: -1.0\n")
    with pytest.raises(CampaignError, match=r"<text>:16: field 'faults\[2\].params.std': -1 out of range"):
        parse_campaign(text)


def test_duplicate_keys_and_duplicate_fault_ids_are_refused():
    with pytest.raises(CampaignError, match=r"<text>:4: field 'seed': duplicate key"):
        parse_campaign("seed: 1\nduration_s: 3\nvehicle: q\nseed: 2\n")
    twice = broken(11, "  - {fault_id: f1-bias, target: imu0, mode: drift, magnitude: 0.1}")
    with pytest.raises(CampaignError, match=r"<text>:11: field 'faults\[1\].fault_id': duplicate fault id 'f1-bias'"):
        parse_campaign(twice)


def test_yaml_12_scalars_mode_off_and_null_stay_modes_and_1e_5_is_a_number():
    text = broken(10, "  - {target: imu0, mode: off, onset_s: 1.0}").replace(
        "  - {target: gnss0", "  - {target: imu0, mode: null, onset_s: 2.0}\n  - {target: gnss0")
    c = parse_campaign(text.replace("rate_hz: 1000.0", "rate_hz: 1e3"))
    assert [f.mode for f in c.faults] == ["off", "null", "pll_loss"]
    assert c.sensors["imu0"].rate_hz == 1000.0


def test_base_file_keys_are_overridden_key_by_key(tmp_path: Path):
    (tmp_path / "base.yaml").write_text(MINIMAL)
    child = tmp_path / "child.yaml"
    child.write_text("base: base.yaml\nname: child\nduration_s: 12.0\nfaults:\n"
                     "  - {target: imu0, mode: stuck, onset_s: 3.0, duration_s: 1.0}\n")
    c = load_campaign(child)
    assert c.name == "child" and c.duration_s == 12.0 and c.seed == 3
    assert [f.mode for f in c.faults] == ["stuck"] and "imu0" in c.sensors
    child.write_text("base: base.yaml\nfaults:\n  - {target: imu0, mode: stuck, onset_s: 50.0}\n")
    with pytest.raises(CampaignError, match=r"child.yaml:3: field 'faults\[0\].onset_s'"):
        load_campaign(child)
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: base.yaml\nsensors: {imu0: {chip: icm20689, rate_hz: 0.0}}\n")
    with pytest.raises(CampaignError, match=r"bad.yaml:2: field 'sensors.imu0.rate_hz'"):
        load_campaign(bad)


def test_missing_file_is_named():
    with pytest.raises(CampaignError, match="campaign file 'nope.yaml' not found"):
        load_campaign("nope.yaml")


# ---- the shipped library ------------------------------------------------------------------------
ALL_FILES = sorted(LIB.rglob("*.yaml"))


@pytest.mark.parametrize("path", ALL_FILES, ids=lambda p: str(p.relative_to(LIB)))
def test_every_shipped_campaign_loads(path: Path):
    c = load_campaign(path)
    assert c.faults and c.description


def test_the_library_has_one_campaign_per_sensor_and_mode():
    names = {p.stem for p in (LIB / "modes").glob("*.yaml")}
    for sensor in ("imu0", "mag0", "baro0", "gnss0"):
        for mode in catalog.modes("measurement"):
            assert f"{sensor}_{mode}" in names
        for mode in catalog.modes("communication"):
            assert f"{sensor}_bus_{mode}" in names
    for mode in catalog.modes("receiver"):
        assert f"gnss0_rx_{mode}" in names


def test_default_campaign_is_a_short_hover_with_three_faults():
    c = load_campaign("default")
    assert c.duration_s <= 30.0 and len(c.faults) == 3


def test_fig9_campaign_has_every_fault_of_fig_9_on_accel_x_without_overlap():
    c = load_campaign(LIB / "fpga_fig9_accel_x.yaml")
    meas = [f for f in c.faults if f.layer == "measurement"]
    assert [f.mode for f in meas] == ["scale", "bias", "drift", "noise", "spike", "open", "short"]
    assert all(f.target == "imu0" and f.quantity == "accel" and f.axes_mask == 1 for f in meas)
    assert {f.mode for f in c.faults if f.layer == "communication"} == {"open", "short"}
    ends = [(f.onset_s, f.onset_s + f.duration_s) for f in c.faults]
    assert all(a[1] <= b[0] for a, b in zip(ends, ends[1:], strict=False))


def test_fig10_campaign_is_accel_noise_then_bus_open_circuit():
    c = load_campaign(LIB / "fpga_fig10.yaml")
    assert [(f.layer, f.mode) for f in c.faults] == [("measurement", "noise"), ("communication", "open")]
    assert c.faults[0].onset_s + c.faults[0].duration_s <= c.faults[1].onset_s


def test_adahrs_table_4_schedule():
    c = load_campaign(LIB / "adahrs_table4.yaml")
    sched = {(f.target, f.mode): (f.onset_s, f.duration_s) for f in c.faults}
    assert sched[("gnss0", "pll_loss")] == (16.0, 30.0)
    assert sched[("gnss0", "sat_loss")] == (60.0, 30.0)
    assert sched[("gnss0", "filter_freeze")] == (100.0, 30.0)
    assert sched[("imu0", "null")][0] == 150.0
    assert sched[("imu0", "temperature")][0] == 50.0
    assert c.sensors["gnss0"].fidelity == "constellation"


def test_the_text_of_a_campaign_with_a_base_file_replays_without_the_files():
    c = load_campaign("modes/baro0_off")
    assert "base:" not in c.text
    again = parse_campaign(c.text)
    assert again.faults == c.faults and again.sensors == c.sensors and again.duration_s == c.duration_s
    assert again.task == c.task and again.seed == c.seed
    for path in ALL_FILES:
        one = load_campaign(path)
        assert parse_campaign(one.text).faults == one.faults
