"""The campaign's ``record`` key: the dataset profile keeps what a detector needs, truth downsampled,
zstd / lz4 chunks readable by rosbags and the mcap library; bad values name file:line and the field."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

from hil_campaigns.bag import read_bag
from hil_campaigns.bag.check import check_bag
from hil_campaigns.bag.types import typestore
from hil_campaigns.campaign import parse_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.labels import read_labels
from hil_campaigns.record_spec import RecordSpec
from hil_campaigns.runner import run_campaign
from hil_campaigns.sweep import expand, load_sweep_text

ROOT = Path(__file__).resolve().parents[2]

SHORT = f"""\
base: {ROOT / 'config' / 'campaigns' / 'default.yaml'}
name: short
duration_s: 2.0
dut: {{name: reference, twin: false}}
faults:
  - {{fault_id: accel-bias-x, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 2.0,
     onset_s: 0.5, duration_s: 1.0}}
  - {{fault_id: baro-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 1.0, duration_s: 0.5}}
"""


def _campaign(record: str = "") -> object:
    return parse_campaign(SHORT + record, source="short.yaml", base_dir=ROOT / "config" / "campaigns")


@pytest.fixture(scope="module")
def full_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_campaign(_campaign(), tmp_path_factory.mktemp("full")).bag_path


def _strictly_readable(bag: Path) -> dict[str, int]:
    """Message counts per topic as rosbags reads the bag, after the mcap library's validating reader
    (CRCs checked, chunks decompressed) read every message and the per-topic order check passed."""
    (file,) = bag.glob("*.mcap")
    with file.open("rb") as f:
        n_mcap = sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages())
    assert check_bag(bag) == []
    counts: dict[str, int] = {}
    store = typestore()
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if counts[conn.topic] == 1:  # the first message of each topic deserialises
                store.deserialize_cdr(raw, conn.msgtype)
    assert sum(counts.values()) == n_mcap
    return counts


@pytest.mark.slow
@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_the_dataset_profile_keeps_the_detector_topics_with_the_full_bags_payloads(
        tmp_path: Path, full_bag: Path, compression: str) -> None:
    c = _campaign(f"record: {{profile: dataset, truth_rate_hz: 100, compression: {compression}}}\n")
    bag = run_campaign(c, tmp_path).bag_path
    counts = _strictly_readable(bag)
    full = read_bag(full_bag)
    ds = read_bag(bag)
    dropped = {t for t in full.topics if t.endswith(("_clean", "/batch"))}
    assert dropped and not dropped & set(ds.topics)
    assert set(ds.topics) == set(full.topics) - dropped
    assert {"/hil/dut/estimate", "/hil/dut/status", "/hil/dut/events", "/hil/faults/set", "/hil/imu0/label"} <= set(ds.topics)
    for topic in set(ds.topics) - {"/hil/truth"}:  # the same messages, byte for byte
        assert ds[topic].raw == full[topic].raw, topic
        np.testing.assert_array_equal(ds[topic].t_ns, full[topic].t_ns)
    # truth every 10th physics step (100 Hz of 1000 Hz), from t = 0, the same messages as the full bag's
    np.testing.assert_array_equal(ds["/hil/truth"].t_ns, full["/hil/truth"].t_ns[::10])
    assert ds["/hil/truth"].raw == full["/hil/truth"].raw[::10]
    assert counts["/hil/truth"] == 200
    lab, lab_full = read_labels(ds["/hil/imu0/label"]), read_labels(full["/hil/imu0/label"])
    np.testing.assert_array_equal(lab.of("accel-bias-x"), lab_full.of("accel-bias-x"))
    if compression != "none":
        assert sum(p.stat().st_size for p in bag.iterdir()) < 0.5 * sum(p.stat().st_size for p in full_bag.iterdir())


@pytest.mark.slow
def test_a_compressed_full_bag_holds_what_the_uncompressed_one_does(tmp_path: Path, full_bag: Path) -> None:
    bag = run_campaign(_campaign("record: {compression: lz4}\n"), tmp_path).bag_path
    _strictly_readable(bag)
    a, b = read_bag(full_bag), read_bag(bag)
    assert set(a.topics) == set(b.topics)
    for topic in a.topics:
        assert a[topic].raw == b[topic].raw, topic
    with Reader(bag) as reader:  # chunk compression is MCAP's own: no rosbag2-level compression
        assert reader.compression_format is None or reader.compression_format == ""


def test_the_record_key_defaults_to_the_full_profile_uncompressed() -> None:
    assert _campaign().record == RecordSpec("full", 0.0, "none")
    assert _campaign("record: dataset\n").record == RecordSpec("dataset", 0.0, "none")
    assert _campaign("record: {profile: dataset, truth_rate_hz: 250}\n").record.truth_step(1000.0) == 4


@pytest.mark.parametrize(("record", "match"), [
    ("record: {profile: small}", r"short.yaml:\d+: field 'record.profile': unknown profile 'small'; allowed: "
                                 r"full, dataset"),
    ("record: {compression: gzip}", r"short.yaml:\d+: field 'record.compression': unknown compression 'gzip'; "
                                    r"allowed: none, zstd, lz4"),
    ("record: {truth_rate_hz: 100}", r"field 'record.truth_rate_hz': 100 Hz with profile 'full'"),
    ("record: {profile: dataset, truth_rate_hz: 300}", r"'record.truth_rate_hz': 300 Hz does not divide "
                                                       r"physics_rate_hz 1000 Hz"),
    ("record: {profile: dataset, truth_rate_hz: -1}", r"'record.truth_rate_hz': -1 out of range"),
    ("record: {profile: dataset, rate: 5}", r"field 'record.rate': unknown key 'rate'; allowed: profile, "
                                            r"truth_rate_hz, compression"),
    ("record: [dataset]", r"field 'record': must be a profile name"),
])
def test_a_bad_record_key_names_the_line_the_field_and_the_allowed_values(record: str, match: str) -> None:
    with pytest.raises(CampaignError, match=match):
        _campaign(record + "\n")


def test_a_sweep_sets_the_record_profile_per_run(tmp_path: Path) -> None:
    (tmp_path / "base.yaml").write_text(SHORT + "record: {profile: full, compression: none}\n")
    spec = load_sweep_text("name: s\nseed: 3\nbase: base.yaml\nparameters:\n  record.profile: [full, dataset]\n"
                           "  record.compression: [zstd, lz4]\n", base_dir=tmp_path)
    got = sorted((r.profile, r.compression) for r in (parse_campaign(p.campaign_text).record for p in expand(spec)))
    assert got == [("dataset", "lz4"), ("dataset", "zstd"), ("full", "lz4"), ("full", "zstd")]


def test_the_graph_refuses_a_record_profile_it_cannot_honour(tmp_path: Path) -> None:
    c = dataclasses.replace(_campaign("record: {profile: dataset}\n"), dut=dataclasses.replace(
        _campaign().dut, name="none"))
    with pytest.raises(CampaignError, match="record: profile 'dataset', compression 'none' over the graph"):
        run_campaign(c, tmp_path, mode="ros")
    assert not any(tmp_path.iterdir())
