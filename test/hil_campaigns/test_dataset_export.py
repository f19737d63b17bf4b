"""`hil dataset export`: a real closed-loop sweep exported and read back with pandas / pyarrow / h5py only.

The references come from the bags through rosbags alone (the message definitions the bags carry),
so the export is checked against the recorded data, not against the exporter's own reading of it.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from hil_campaigns.cli import dataset as dataset_cli
from hil_campaigns.sweep import load_sweep, run_sweep
from hil_campaigns.sweep.executors import SerialExecutor

ROOT = Path(__file__).resolve().parents[2]
SENSORS = ("imu0", "mag0", "baro0", "gnss0")

BASE = f"""\
base: {ROOT / 'config' / 'campaigns' / 'default.yaml'}
name: tiny_cl
duration_s: 1.5
dut: {{name: reference, twin: false}}
record: {{profile: dataset, truth_rate_hz: 0, compression: zstd}}
faults:
  - {{fault_id: f1, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 2.0, onset_s: 0.5,
     duration_s: 0.5}}
"""
SWEEP = """\
name: tiny
base: base.yaml
seed: 5
replicates: 3
parameters:
  faults.0.mode: [bias, stuck]
  task:
    - {type: hover, alt_m: 5.0}
    - {type: climb, alt_m: 5.0, target_alt_m: 6.0, rate_mps: 1.0}
"""


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("sweep")
    (d / "base.yaml").write_text(BASE)
    (d / "sweep.yaml").write_text(SWEEP)
    out = d / "out"
    result = run_sweep(load_sweep(d / "sweep.yaml"), out, SerialExecutor())
    assert result.failed == 0
    return out


@pytest.fixture(scope="module")
def parquet_dir(sweep_dir: Path) -> Path:
    assert dataset_cli.main(["export", str(sweep_dir), "--format", "parquet", "--seed", "3", "--quiet"]) == 0
    return sweep_dir / "dataset-parquet"


def _bag_messages(bag: Path, topic: str) -> list[tuple[int, object]]:
    """(log time, message) of ``topic``, deserialised by rosbags from the definition the bag carries."""
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for c in conns:
            if c.msgtype not in store.fielddefs:
                store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        return [(t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]


@pytest.mark.slow
def test_labels_and_channels_match_the_bags_sample_for_sample(sweep_dir: Path, parquet_dir: Path) -> None:
    cases = pd.read_parquet(parquet_dir / "cases.parquet")
    assert len(cases) == 12
    checked = 0
    for sensor in SENSORS:
        table = pd.read_parquet(parquet_dir / f"{sensor}.parquet")
        for case_id, rows in table.groupby("case_id", observed=True):
            bag = sweep_dir / cases.loc[cases.case_id == case_id, "bag_path"].item()
            labels = _bag_messages(bag, f"/hil/{sensor}/label")
            assert rows.t_ns.tolist() == [m.t_ns for _, m in labels]
            assert rows.fault_id.astype(str).tolist() == ["+".join(m.fault_ids) for _, m in labels]
            assert rows.fault_mode.astype(str).tolist() == ["+".join(m.modes) for _, m in labels]
            assert rows.fault_active.tolist() == [bool(m.fault_ids) for _, m in labels]
            checked += len(rows)
            if sensor == "imu0":  # the faulted channel, message for message; the fault acts in its window
                imu = {t: m for t, m in _bag_messages(bag, "/hil/imu0/imu")}
                got = rows.set_index("t_ns")
                assert got.delivered.sum() == len(imu)
                t_imu = np.array(sorted(imu))
                np.testing.assert_array_equal(got.loc[t_imu, "accel_x_flu_mps2"].to_numpy(),
                                              [imu[t].linear_acceleration.x for t in t_imu])
                mode = cases.loc[cases.case_id == case_id, "p.faults.0.mode"].item()
                assert set(rows.loc[rows.fault_active, "fault_mode"].astype(str)) == {mode}
                on = rows.loc[rows.fault_active, "t_ns"]
                assert on.min() == 500_000_000 and on.max() <= 1_000_000_000  # the window [onset, onset + duration]
    assert checked == sum(len(pd.read_parquet(parquet_dir / f"{s}.parquet")) for s in SENSORS)


@pytest.mark.slow
def test_truth_and_estimate_are_aligned_previous_in_time(sweep_dir: Path, parquet_dir: Path) -> None:
    imu = pd.read_parquet(parquet_dir / "imu0.parquet")
    cases = pd.read_parquet(parquet_dir / "cases.parquet")
    assert (imu.truth_t_ns == imu.t_ns).all()  # truth at every physics step, the grid on physics steps
    has = imu.dut_t_ns >= 0
    assert has.mean() > 0.9 and (imu.dut_t_ns[has] <= imu.t_ns[has]).all()
    assert ((imu.t_ns - imu.dut_t_ns)[has] < 20_000_000).all()  # 50 Hz estimate: never older than a period
    assert imu.loc[~has, "dut_pos_e_enu_m"].isna().all()
    row = imu[imu.t_ns == 1_234_000_000].iloc[-1]
    bag = sweep_dir / cases.loc[cases.case_id == row.case_id, "bag_path"].item()
    truth = dict(_bag_messages(bag, "/hil/truth"))[row.truth_t_ns]
    assert row.truth_pos_d_ned_m == truth.pos_ned_m[2] and row.truth_quat_w == truth.quat_wxyz[0]
    est = dict(_bag_messages(bag, "/hil/dut/estimate"))[row.dut_t_ns]
    assert row.dut_pos_u_enu_m == est.pose.pose.position.z


@pytest.mark.slow
def test_splits_are_by_case_disjoint_seeded_and_stratified(sweep_dir: Path, parquet_dir: Path, tmp_path: Path) -> None:
    cases = pd.read_parquet(parquet_dir / "cases.parquet")
    split_of = dict(zip(cases.case_id, cases.split.astype(str), strict=True))
    assert set(split_of.values()) <= {"train", "validation", "test"}
    for sensor in SENSORS:
        t = pq.read_table(parquet_dir / f"{sensor}.parquet", columns=["case_id", "split"]).to_pandas()
        pairs = t.drop_duplicates()
        assert pairs.case_id.is_unique  # never one case in two splits
        assert dict(zip(pairs.case_id.astype(str), pairs.split.astype(str), strict=True)) == {
            c: split_of[c] for c in pairs.case_id.astype(str)}
    strata = Counter(zip(cases.fault_type.astype(str), cases.flight_status.astype(str), strict=True))
    assert sorted(strata) == [("imu.accel.bias", "climb"), ("imu.accel.bias", "hover"),
                              ("imu.accel.stuck", "climb"), ("imu.accel.stuck", "hover")]
    for (ft, fs), n in strata.items():
        sub = cases[(cases.fault_type == ft) & (cases.flight_status == fs)]
        counts = sub.split.astype(str).value_counts()
        for name, frac in (("train", 0.7), ("validation", 0.15), ("test", 0.15)):
            assert abs(counts.get(name, 0) - n * frac) <= 1, (ft, fs, name, counts.to_dict())
    # the same seed gives the same split; another seed another one
    assert dataset_cli.main(["export", str(sweep_dir), "--out", str(tmp_path / "a"), "--split", "0.5,0.25,0.25",
                             "--seed", "3", "--format", "csv", "--quiet"]) == 0
    assert dataset_cli.main(["export", str(sweep_dir), "--out", str(tmp_path / "b"), "--split", "0.5,0.25,0.25",
                             "--seed", "3", "--format", "csv", "--quiet"]) == 0
    assert dataset_cli.main(["export", str(sweep_dir), "--out", str(tmp_path / "c"), "--split", "0.5,0.25,0.25",
                             "--seed", "4", "--format", "csv", "--quiet"]) == 0
    a, b, c = (pd.read_csv(tmp_path / x / "cases.csv").set_index("case_id").split for x in "abc")
    assert a.equals(b) and not a.equals(c)
    assert set(a) == {"train", "validation", "test"}


@pytest.mark.slow
def test_the_card_lists_every_column_of_every_table(parquet_dir: Path) -> None:
    card = json.loads((parquet_dir / "dataset_card.json").read_text())
    md = (parquet_dir / "dataset_card.md").read_text()
    assert set(card["tables"]) == {*SENSORS, "cases"}
    for name, tab in card["tables"].items():
        schema = pq.read_schema(parquet_dir / f"{name}.parquet")
        assert [c["name"] for c in tab["columns"]] == schema.names
        assert tab["rows"] == pq.read_metadata(parquet_dir / f"{name}.parquet").num_rows
        for c in tab["columns"]:
            assert f"| `{c['name']}` |" in md
    units = {c["name"]: c["unit"] for c in card["tables"]["imu0"]["columns"]}
    assert units["accel_x_flu_mps2"] == "m/s^2" and units["truth_omega_z_frd_radps"] == "rad/s"
    gen = card["generated_by"]
    assert gen["campaigns"] == ["tiny_cl"] and gen["sweep"]["name"] == "tiny" and "faults.0.mode" in gen["sweep"]["sweep_file"]
    assert len(gen["project"]["git_commit"]) == 40 and gen["project"]["version"]
    assert card["splits"]["seed"] == 3 and sum(card["splits"]["cases"].values()) == 12


@pytest.mark.slow
def test_hdf5_and_csv_hold_the_parquet_tables(sweep_dir: Path, parquet_dir: Path, tmp_path: Path) -> None:
    import h5py

    assert dataset_cli.main(["export", str(sweep_dir), "--format", "hdf5", "--out", str(tmp_path / "h"),
                             "--seed", "3", "--quiet"]) == 0
    assert dataset_cli.main(["export", str(sweep_dir), "--format", "csv", "--out", str(tmp_path / "c"),
                             "--seed", "3", "--quiet"]) == 0
    ref = pd.read_parquet(parquet_dir / "mag0.parquet")
    csv = pd.read_csv(tmp_path / "c" / "mag0.csv", dtype={"case_id": str, "fault_id": str, "fault_mode": str,
                                                          "split": str})
    with h5py.File(tmp_path / "h" / "dataset.h5", "r") as f:
        g = f["mag0"]
        assert list(g) == sorted(ref.columns) or set(g) == set(ref.columns)
        assert g["mag_x_flu_t"].attrs["unit"] == "T"
        for col in ("t_ns", "mag_x_flu_t", "fault_active", "truth_pos_d_ned_m"):
            np.testing.assert_array_equal(g[col][:], ref[col].to_numpy())
            np.testing.assert_array_equal(csv[col].to_numpy(), ref[col].to_numpy())
        for col in ("case_id", "fault_id", "split"):
            assert [s.decode() for s in g[col][:]] == ref[col].astype(str).tolist()
            assert csv[col].fillna("").astype(str).tolist() == ref[col].astype(str).tolist()


def test_bad_input_is_refused_with_the_reason_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                                                   ) -> None:
    assert dataset_cli.main(["export", str(tmp_path), "--quiet"]) == 2
    assert "has no index.parquet" in capsys.readouterr().err
    assert dataset_cli.main(["export", str(tmp_path), "--split", "0.7,0.7,0.1", "--quiet"]) == 2
    assert "--split: '0.7,0.7,0.1'; allowed: three fractions >= 0 summing to 1" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_downsampled_truth_is_the_latest_truth_at_or_before_each_sample(tmp_path: Path) -> None:
    from hil_campaigns.bag import read_bag
    from hil_campaigns.campaign import parse_campaign
    from hil_campaigns.dataset.columns import sensor_rows
    from hil_campaigns.runner import run_campaign

    c = parse_campaign(BASE.replace("truth_rate_hz: 0", "truth_rate_hz: 100"), source="t.yaml")
    bag = read_bag(run_campaign(c, tmp_path).bag_path)
    rows = sensor_rows(bag, "imu0", "imu", lambda topic: bag.topics[topic].table() if topic in bag.topics else None)
    assert rows is not None
    t = rows["t_ns"]
    np.testing.assert_array_equal(rows["truth_t_ns"], t // 10_000_000 * 10_000_000)  # 100 Hz truth, held
    truth = dict(_bag_messages(bag.path, "/hil/truth"))
    k = int(np.flatnonzero(t == 1_234_000_000)[0])
    assert rows["truth_pos_d_ned_m"][k] == truth[1_230_000_000].pos_ned_m[2]
