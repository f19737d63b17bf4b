"""The offline campaign runner: a labelled, repeatable bag with the campaign and seed inside."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from hil_campaigns.bag import read_bag
from hil_campaigns.campaign import parse_campaign
from hil_campaigns.cli.run import main as cli_main
from hil_campaigns.errors import CampaignError
from hil_campaigns.labels import read_labels
from hil_campaigns.runner import fault_events, run_campaign, sensor_seed

CAMPAIGN = """\
name: runner_test
seed: 7
duration_s: 1.5
physics_rate_hz: 1000.0
vehicle: quad_x_f450
dut: none  # open loop: these tests check the recording path, not the flight
task: {type: hover, alt_m: 2.0}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
faults:
  - {fault_id: accel-bias-x, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,
     onset_s: 0.4, duration_s: 0.3}
  - {fault_id: baro-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 0.9, duration_s: 0.4}
"""


@pytest.fixture(scope="module")
def campaign():
    return parse_campaign(CAMPAIGN)


@pytest.fixture(scope="module")
def bag(campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    result = run_campaign(campaign, out, segment_s=0.5)
    return result, read_bag(result.bag_path)


def _digest(path):
    h = hashlib.sha256()
    for p in sorted(path.iterdir()):
        h.update(p.name.encode() + p.read_bytes())
    return h.hexdigest()


def test_the_bag_holds_truth_sensors_faults_labels_and_the_campaign(bag, campaign):
    result, data = bag
    assert result.bag_path.name == "runner_test" and result.mode == "offline" and result.faults == 2
    for topic in ("/hil/truth", "/hil/imu0/imu", "/hil/imu0/imu_clean", "/hil/imu0/batch", "/hil/imu0/temperature",
                  "/hil/imu0/label", "/hil/baro0/pressure", "/hil/baro0/pressure_clean", "/hil/baro0/label",
                  "/hil/faults/set", "/hil/faults/events"):
        assert len(data[topic]) > 0, topic
    assert len(data["/hil/truth"]) == 1500  # one per physics step, t = 0 .. 1.499 s
    assert len(data["/hil/imu0/imu_clean"]) == 1500 and len(data["/hil/baro0/pressure_clean"]) == 75
    assert data.custom_data["hil.campaign_yaml"] == CAMPAIGN
    assert data.custom_data["hil.seed"] == "7" and data.custom_data["hil.mode"] == "offline"
    assert f"imu0={sensor_seed(7, 'imu0')}" in data.custom_data["hil.sensor_seeds"]
    assert result.messages == sum(len(td) for td in data.topics.values())


def test_labels_and_the_faulted_trace_change_exactly_inside_the_fault_window(bag):
    _, data = bag
    labels = read_labels(data["/hil/imu0/label"])
    # a 1 kHz sample at t averages the 4 kHz chip samples in (t - 1 ms, t]: the fault [0.4, 0.7) s
    # reaches the samples 0.400 (chip sample 0.400 only) .. 0.700 (chip samples 0.69925 .. 0.69975)
    touched = (labels.t_ns >= 400_000_000) & (labels.t_ns <= 700_000_000)
    np.testing.assert_array_equal(labels.of("accel-bias-x"), touched)
    faulted, clean = data["/hil/imu0/imu"].table(), data["/hil/imu0/imu_clean"].table()
    dx = faulted["linear_acceleration.x"] - clean["linear_acceleration.x"]
    inside = (labels.t_ns > 400_000_000) & (labels.t_ns < 700_000_000)
    np.testing.assert_allclose(dx[inside], 0.5, atol=0.02)  # the bias, up to the ADC quantisation
    np.testing.assert_allclose(dx[[400, 700]], [0.125, 0.375], atol=0.02)  # 1 and 3 of 4 chip samples
    assert np.all(dx[~touched] == 0.0)  # same noise draws: the clean twin equals the faulted outside
    np.testing.assert_array_equal(faulted["linear_acceleration.y"], clean["linear_acceleration.y"])
    baro = read_labels(data["/hil/baro0/label"])
    p = data["/hil/baro0/pressure"].table()["fluid_pressure"]
    stuck = baro.of("baro-stuck")
    assert stuck.sum() == 20 and np.all(p[stuck] == p[np.flatnonzero(stuck)[0]])


def test_fault_events_are_armed_at_zero_and_switch_at_the_window_edges(bag):
    _, data = bag
    events = [(int(m.t_ns), int(m.event), m.fault_id, m.detail) for m in data["/hil/faults/events"].messages()]
    assert events == [
        (0, 0, "accel-bias-x", "from campaign runner_test"), (0, 0, "baro-stuck", "from campaign runner_test"),
        (400_000_000, 1, "accel-bias-x", "window open"), (700_000_000, 2, "accel-bias-x", "window closed"),
        (900_000_000, 1, "baro-stuck", "window open"), (1_300_000_000, 2, "baro-stuck", "window closed")]
    fault_set = data["/hil/faults/set"].messages()
    assert len(fault_set) == 1 and fault_set[0].revision == 1
    assert [f.fault_id for f in fault_set[0].faults] == ["accel-bias-x", "baro-stuck"]


def test_intermittent_faults_report_every_switch(campaign):
    f = dataclasses.replace(campaign.faults[0], intermittency="periodic", period_s=0.1, duty=0.5)
    ev = fault_events([f], 2_000_000_000, armed_detail="x")
    assert [(t, e) for t, e, _, _ in ev] == [
        (0, "armed"), (400_000_000, "active"), (450_000_000, "inactive"), (500_000_000, "active"),
        (550_000_000, "inactive"), (600_000_000, "active"), (650_000_000, "inactive"), (700_000_000, "inactive")]


def test_the_same_campaign_and_seed_give_the_same_bag_bytes_and_another_seed_does_not(bag, campaign, tmp_path):
    result, data = bag
    again = run_campaign(campaign, tmp_path / "a", segment_s=0.5)
    assert _digest(again.bag_path) == _digest(result.bag_path)
    resegmented = read_bag(run_campaign(campaign, tmp_path / "c", segment_s=0.3).bag_path)  # chunks differ,
    for topic, td in data.topics.items():  # the models carry their state: the messages do not
        assert resegmented[topic].raw == td.raw, topic
    other = run_campaign(dataclasses.replace(campaign, seed=8), tmp_path / "b")
    a = read_bag(result.bag_path)["/hil/imu0/imu_clean"].raw
    b = read_bag(other.bag_path)["/hil/imu0/imu_clean"].raw
    assert len(a) == len(b) and a != b


def test_sqlite3_storage_gives_the_same_payloads(bag, campaign, tmp_path):
    result, data = bag
    lite = read_bag(run_campaign(campaign, tmp_path, storage="sqlite3").bag_path)
    assert lite.storage == "sqlite3"
    for topic in ("/hil/imu0/imu", "/hil/baro0/label", "/hil/faults/events"):
        assert lite[topic].raw == data[topic].raw


def test_a_bus_frame_hook_records_its_frames_on_the_raw_topic(campaign, tmp_path):
    from types import SimpleNamespace

    def frames(name, kind, sample, t):  # a stand-in bridge: one SPI read per IMU sample, byte 1 forced low
        if kind != "imu":
            return []
        return [SimpleNamespace(t_ns=int(ti), chip="icm20689", instance=0, bus="spi", direction=1, sequence=i,
                                data=bytes([0x3B, 0x00]), clean_data=bytes([0x3B, 0x12]), fault_mask=bytes([0, 0x12]),
                                fault_ids=("bus-open",)) for i, ti in enumerate(t[:3])]

    data = read_bag(run_campaign(campaign, tmp_path, frames=frames, segment_s=10.0).bag_path)
    raw = data["/hil/bridge/raw"].messages()
    assert [int(m.t_ns) for m in raw] == [0, 1_000_000, 2_000_000]
    assert bytes(raw[0].clean_data) == b"\x3b\x12" and list(raw[0].fault_ids) == ["bus-open"]


def test_bad_requests_are_refused_by_name(campaign, tmp_path):
    with pytest.raises(CampaignError, match="mode: 'live' is not one of offline, ros"):
        run_campaign(campaign, tmp_path, mode="live")
    with pytest.raises(CampaignError, match="storage: 'bag1'"):
        run_campaign(campaign, tmp_path, storage="bag1")
    (tmp_path / "runner_test").mkdir()
    with pytest.raises(CampaignError, match="exists already"):
        run_campaign(campaign, tmp_path)


def test_the_cli_prints_a_one_line_summary(tmp_path, capsys):
    f = tmp_path / "c.yaml"
    f.write_text(CAMPAIGN)
    assert cli_main([str(f), "--out", str(tmp_path / "out"), "--seed", "3", "--duration", "1.0"]) == 0
    out, err = capsys.readouterr()
    assert out.count("\n") == 1 and "messages" in out and "1 s sim" in out and "2 faults" in out and "seed 3" in out
    assert "100.0 %" in err
    assert cli_main([str(tmp_path / "missing.yaml")]) == 2
    assert "not found" in capsys.readouterr().err
