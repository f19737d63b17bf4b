"""run_sweep with the serial executor: one bag per run, the index tables, progress, replay, timeouts."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from hil_campaigns.sweep import expand, load_sweep, read_index, run_sweep
from hil_campaigns.sweep.executors import SerialExecutor


def test_a_serial_sweep_writes_one_bag_per_run_and_the_index_tables(tmp_path: Path, kit) -> None:
    import pyarrow.csv as pacsv

    spec = load_sweep(kit.write(kit.grid))
    out = tmp_path / "out"
    seen = []
    result = run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, progress=seen.append)
    assert (result.total, result.ok, result.failed, result.skipped) == (6, 6, 0, 0)
    assert result.sim_s_total == pytest.approx(12.0)
    rows = read_index(out)
    assert [r["index"] for r in rows] == list(range(6))
    for row, plan in zip(rows, expand(spec), strict=True):
        assert row["run_id"] == plan.run_id and row["seed"] == plan.seed and row["status"] == "ok"
        assert row["p.faults.0.magnitude"] == plan.params["faults.0.magnitude"]
        assert row["message_count"] == 100 and row["m.messages"] == 100.0 and row["sim_s"] == 2.0
        assert (out / row["bag_path"] / "metadata.yaml").is_file()
        assert (out / row["campaign_path"]).read_text() == plan.campaign_text
        assert row["labels"] == plan.labels and row["error"] == "" and row["wall_s"] > 0 and row["cpu_s"] > 0
    csv = pacsv.read_csv(out / "index.csv").to_pylist()
    assert [r["run_id"] for r in csv] == [r["run_id"] for r in rows]
    assert seen[-1].done == 6 and seen[-1].failed == 0 and seen[-1].eta_s == 0.0
    assert json.loads((out / "sweep.json").read_text())["ok"] == 6


def test_progress_reports_an_eta_from_the_runs_finished_so_far(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write(kit.grid))
    states = []
    t0 = time.perf_counter()
    run_sweep(spec, tmp_path / "out", SerialExecutor(), run_fn=kit.stand_in, progress=states.append)
    assert [s.done for s in states] == list(range(7))
    assert np.isnan(states[0].eta_s)
    for s in states[1:]:
        assert 0.0 <= s.eta_s <= (time.perf_counter() - t0) * (6 - s.done) / s.done + 1e-6
    assert "[3/6] ok 3 failed 0 skipped 0" in states[3].line()


def test_replaying_one_run_alone_from_its_recorded_campaign_gives_the_identical_bag(tmp_path: Path,
                                                                                   kit) -> None:
    spec = load_sweep(kit.write(kit.grid))
    out = tmp_path / "out"
    run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in)
    row = read_index(out)[4]
    alone = kit.run_stand_in(out / row["campaign_path"], tmp_path / "replay")
    assert kit.payloads(alone.bag_path) == kit.payloads(out / row["bag_path"])
    other = read_index(out)[3]
    assert kit.payloads(out / other["bag_path"]) != kit.payloads(alone.bag_path)


def test_a_run_past_the_timeout_fails_with_the_reason_and_the_sweep_goes_on(tmp_path: Path, kit) -> None:
    body = ("base: base.yaml\nseed: 42\ntimeout_s: 0.5\nparameters:\n"
            "  'faults.0.magnitude,faults.0.mode': [[0.1, bias], [0.5, hang], [0.9, bias]]\n")
    spec = load_sweep(kit.write(body))
    assert spec.timeout_s == 0.5
    result = run_sweep(spec, tmp_path / "out", SerialExecutor(), run_fn=kit.stand_in)
    assert (result.ok, result.failed) == (2, 1)
    rows = {r["p.faults.0.mode"]: r for r in read_index(tmp_path / "out")}
    assert rows["hang"]["status"] == "failed"
    assert "RunTimeout" in rows["hang"]["error"] and "timeout_s = 0.5 s" in rows["hang"]["error"]
    assert float(rows["hang"]["wall_s"]) < 5.0
    assert rows["bias"]["status"] == "ok"
