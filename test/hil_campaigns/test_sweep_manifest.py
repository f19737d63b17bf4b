"""Resume: a run is skipped only when its manifest and its bag verify (checksum or quick sizes)."""

from __future__ import annotations

from pathlib import Path

from hil_campaigns.sweep import expand, load_sweep, read_index, run_sweep, verify_run
from hil_campaigns.sweep.executors import SerialExecutor


def test_a_rerun_skips_verified_runs_and_redoes_tampered_or_failed_ones(tmp_path: Path, kit) -> None:
    body = kit.grid.replace("[0.1, 0.9]", "[0.1, explode_me]")
    spec = load_sweep(kit.write(body))
    out = tmp_path / "out"
    first = run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in)
    # explode_me is not a number: the stand-in's float() raises, the run is recorded as failed
    assert (first.ok, first.failed) == (3, 3)
    rows = {r["run_id"]: r for r in read_index(out)}
    failed = [r for r in rows.values() if r["status"] == "failed"]
    assert all("ValueError" in r["error"] for r in failed) and all(r["bag_path"] == "" for r in failed)
    ok_ids = [r for r, row in rows.items() if row["status"] == "ok"]
    mcap = next((out / rows[ok_ids[0]]["bag_path"]).glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-1] + b"\x00")  # same size, different bytes
    second = run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in)
    assert (second.skipped, second.ok, second.failed) == (2, 1, 3)
    resumed = {r["run_id"] for r in read_index(out) if r["resumed"]}
    assert resumed == set(ok_ids[1:])
    plan = next(p for p in expand(spec) if p.run_id == ok_ids[0])
    assert verify_run(out, plan) is not None
    mcap = next((out / rows[ok_ids[1]]["bag_path"]).glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-1] + b"\x00")
    assert verify_run(out, next(p for p in expand(spec) if p.run_id == ok_ids[1]), "quick") is not None
    assert verify_run(out, next(p for p in expand(spec) if p.run_id == ok_ids[1]), "checksum") is None


def test_a_quick_sweep_records_sizes_without_a_checksum_and_resumes_on_them(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write(kit.grid))
    out = tmp_path / "out"
    run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, verify="quick")
    rows = read_index(out)
    assert all(r["bag_sha256"] == "" and r["status"] == "ok" for r in rows)
    assert run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, verify="quick").skipped == 6
    mcap = next((out / rows[0]["bag_path"]).glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes() + b"\x00")  # a size change is caught by the quick check
    again = run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, verify="quick")
    assert (again.skipped, again.ok) == (5, 1)
    assert run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in).skipped == 0  # checksum: nothing to compare


def test_a_changed_base_campaign_invalidates_the_finished_runs(tmp_path: Path, base_file: Path, kit) -> None:
    spec = load_sweep(kit.write(kit.grid))
    out = tmp_path / "out"
    run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, only=[expand(spec)[0].run_id])
    base_file.write_text(kit.base_text.replace("duration_s: 2.0", "duration_s: 1.5"))
    spec2 = load_sweep(tmp_path / "sweep.yaml")
    result = run_sweep(spec2, out, SerialExecutor(), run_fn=kit.stand_in, only=[expand(spec2)[0].run_id])
    assert (result.skipped, result.ok) == (0, 1)
    assert read_index(out)[0]["message_count"] == 75
