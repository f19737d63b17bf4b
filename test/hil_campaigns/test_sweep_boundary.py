"""Boundary search (strategy: boundary): bisection on the sweep engine against a stand-in with known
thresholds, resumability, the spec's errors, and one small real closed-loop search."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep import load_sweep, load_sweep_text, read_index
from hil_campaigns.sweep.boundary import LEVELS, level_of, run_boundary
from hil_campaigns.sweep.executors import SerialExecutor

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve()


def thresholds(onset_s: float) -> tuple[float, float, float]:
    """The stand-in's class changes: degraded from 2.0, failsafe from 4 + 0.1 onset, crash from 7.5 - 0.05 onset."""
    return 2.0, 4.0 + 0.1 * onset_s, 7.5 - 0.05 * onset_s


def threshold_run(campaign: Path, out_dir: Path, mode: str = "offline", progress=None):  # noqa: ANN201
    """A stand-in run: a tiny bag whose run summary's class is a known function of magnitude and onset."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    doc = yaml.safe_load(Path(campaign).read_text())
    f = doc["faults"][0]
    m, onset = float(f["magnitude"]), float(f["onset_s"])
    degraded, failsafe, crash = thresholds(onset)
    outcome = "crashed" if m >= crash else "failsafe-landed" if m >= failsafe else "degraded" if m >= degraded else "nominal"
    summary = {"outcome": outcome, "first_fault_onset_s": onset,
               "time_to_failsafe_s": 0.5 if outcome in ("failsafe-landed", "crashed") else None,
               "time_to_loss_of_control_s": 1.0 if outcome == "crashed" else None}
    store = get_typestore(Stores.ROS2_JAZZY)
    bag = Path(out_dir) / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.set_custom_data("hil.run_summary", json.dumps(summary))
        conn = writer.add_connection("/x", "std_msgs/msg/Float64", typestore=store)
        writer.write(conn, 0, store.serialize_cdr(store.types["std_msgs/msg/Float64"](data=m), "std_msgs/msg/Float64"))
    return {"bag_path": bag, "sim_s": float(doc["duration_s"])}


STAND_IN = f"{HERE}:threshold_run"

SEARCH = """\
name: search
base: base.yaml
seed: 5
seed_policy: common
strategy: boundary
boundary:
  parameter: faults.0.magnitude
  range: [0.0, 10.0]
  initial: 5
  tolerance: 0.05
  onset: {path: faults.0.onset_s, values: [0.5, 1.5]}
parameters:
  duration_s: [2.0]
"""


def test_the_search_brackets_every_known_threshold_within_the_tolerance_in_few_runs(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write(SEARCH))
    rounds = []
    res = run_boundary(spec, tmp_path / "out", SerialExecutor(), run_fn=STAND_IN,
                       on_round=lambda k, new, total: rounds.append((k, new, total)))
    assert rounds[0] == (0, 10, 10)
    for onset in (0.5, 1.5):
        found = [br for br in res.brackets if br.onset_s == onset]
        assert [(LEVELS[br.level_lo], LEVELS[br.level_hi]) for br in found] == [
            ("absorbed", "degraded"), ("degraded", "failsafe"), ("failsafe", "crash")]
        for br, true in zip(found, thresholds(onset), strict=True):
            assert br.lo < true <= br.hi and br.hi - br.lo <= 0.05
    # bisection: ~log2(10 / 0.05) = 8 midpoints per change, far fewer than a 0.05-step grid (2 x 201)
    assert res.points == res.runs_executed <= 10 + 2 * 3 * 8
    rows = read_index(tmp_path / "out")
    assert len(rows) == res.points and all(r["status"] == "ok" for r in rows) and res.failed == 0
    table = (tmp_path / "out" / "boundary.csv").read_text().splitlines()
    assert table[0].startswith("onset_s,class_lo,class_hi,magnitude_lo") and len(table) == 1 + 6
    assert (tmp_path / "out" / "boundary.png").stat().st_size > 10_000


def test_a_restarted_search_reuses_every_finished_run(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write(SEARCH.replace("values: [0.5, 1.5]", "values: [1.0]")))
    out = tmp_path / "out"
    first = run_boundary(spec, out, SerialExecutor(), run_fn=STAND_IN, plots=False)
    again = run_boundary(spec, out, SerialExecutor(), run_fn=STAND_IN, plots=False)
    assert again.runs_executed == 0 and again.brackets == first.brackets and again.points == first.points
    # an interrupted search (its last round's runs lost) runs only what is missing
    rows = read_index(out)
    last = max(rows, key=lambda r: r["index"])
    (out / "runs" / last["run_id"] / "run.json").unlink()
    resumed = run_boundary(spec, out, SerialExecutor(), run_fn=STAND_IN, plots=False)
    assert resumed.runs_executed == 1 and resumed.brackets == first.brackets


def test_max_runs_stops_the_search(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write(SEARCH.replace("  initial: 5\n", "  initial: 5\n  max_runs: 14\n")))
    res = run_boundary(spec, tmp_path / "out", SerialExecutor(), run_fn=STAND_IN, plots=False)
    assert res.stopped_by_budget and res.points == 14


def test_level_of_reads_the_run_summary_columns() -> None:
    assert level_of({"status": "ok", "s.outcome": "degraded", "s.time_to_failsafe_s": 3.0}) == 2
    assert level_of({"status": "ok", "s.outcome": "lost-control"}) == 3
    assert level_of({"status": "failed", "s.outcome": None}) is None


@pytest.mark.parametrize(("old", "new", "pattern"), [
    ("  range: [0.0, 10.0]\n", "", r"sweep.yaml:\d+: boundary: needs parameter \(the magnitude path\) and range"),
    ("  range: [0.0, 10.0]", "  range: [10.0, 0.0]", r"sweep.yaml:\d+: boundary.range: needs lo < hi"),
    ("  parameter: faults.0.magnitude", "  parameter: faults.0.target", r"boundary.parameter: .*numeric field"),
    ("  duration_s: [2.0]", "  duration_s: [2.0, 3.0]", r"parameters.duration_s: a boundary search varies only"),
    ("  tolerance: 0.05", "  tolerance: 0.05\n  step: 3", r"boundary.step: unknown key"),
    ("  tolerance: 0.05", "  tolerance: 0.05\n  scale: log", r"boundary.range: scale log needs lo > 0"),
    ("strategy: boundary", "strategy: grid", r"boundary: only used with strategy: boundary"),
])
def test_bad_boundary_files_are_refused_naming_the_field(kit, old: str, new: str, pattern: str) -> None:
    with pytest.raises(CampaignError, match=pattern):
        load_sweep(kit.write(SEARCH.replace(old, new)))


@pytest.mark.slow
def test_a_small_real_closed_loop_search_finds_where_an_accel_bias_crashes(tmp_path: Path) -> None:
    text = (f"name: cl_boundary\nbase: {ROOT / 'config' / 'campaigns' / 'sweep_closed_loop.yaml'}\nseed: 9\n"
            "seed_policy: common\nstrategy: boundary\n"
            "boundary: {parameter: faults.0.magnitude, range: [0.0, 40.0], initial: 3, tolerance: 6.0}\n"
            "parameters:\n  duration_s: [7.0]\n  faults.0.onset_s: [3.0]\n  dut.twin: [false]\n")
    spec = load_sweep_text(text, source=str(tmp_path / "b.yaml"))
    res = run_boundary(spec, tmp_path / "out", SerialExecutor(), plots=False)
    rows = read_index(tmp_path / "out")
    assert all(r["status"] == "ok" for r in rows) and res.points == len(rows) <= 7
    levels = {r["p.faults.0.magnitude"]: level_of(r) for r in rows}
    assert levels[0.0] in (0, 1) and levels[40.0] == 3  # no bias flies; 4 g of bias does not
    crash = [br for br in res.brackets if br.level_hi == 3 or br.level_lo == 3]
    assert crash and crash[0].hi - crash[0].lo <= 6.0
    assert all(levels[m] < 3 for m in levels if m <= crash[0].lo) and all(levels[m] == 3 for m in levels if m >= crash[0].hi)


def test_the_cli_runs_a_boundary_search_and_prints_the_brackets(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                                 monkeypatch: pytest.MonkeyPatch, kit) -> None:
    import hil_campaigns.sweep as sweep_mod
    from hil_campaigns.cli import sweep as sweep_cli

    monkeypatch.setattr(sweep_mod, "DEFAULT_RUN_FN", STAND_IN)
    sweep = kit.write(SEARCH.replace("values: [0.5, 1.5]", "values: [1.0]").replace("tolerance: 0.05", "tolerance: 0.5"))
    assert sweep_cli.main([str(sweep), "--dry-run"]) == 0
    assert capsys.readouterr().out.count("\tok\n") == 5  # the first round
    assert sweep_cli.main([str(sweep), "--out", str(tmp_path / "b"), "--executor", "serial", "--quiet"]) == 0
    text = capsys.readouterr()
    assert "hil sweep: boundary round 0: 5 new points, 5 in all" in text.err
    lines = [ln for ln in text.out.splitlines() if "->" in ln]
    assert [ln.split(":")[0].strip() for ln in lines] == ["absorbed -> degraded at faults.0.onset_s = 1",
                                                         "degraded -> failsafe at faults.0.onset_s = 1",
                                                         "failsafe -> crash at faults.0.onset_s = 1"]
    assert "between 1.875 and 2.1875" in lines[0] and "boundary.png" in text.out
