"""Sweeps end to end with the real offline runner (hil_campaigns.runner.run_campaign).

Tiny sweeps (3 s hover campaigns) so the file stays well under a minute: the CLI with the real
runner, replaying one run alone from its recorded campaign (identical message payloads), and a
process-pool sweep against a Dask LocalCluster sweep on loopback, run for run.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("hil_campaigns.runner")

from hil_campaigns.sweep import expand, load_sweep, read_index, run_sweep  # noqa: E402
from hil_campaigns.sweep.executors import make_executor  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ROOT / "config" / "campaigns" / "default.yaml"


def payloads(bag: Path) -> list[tuple[str, int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


@pytest.fixture
def sweep_file(tmp_path: Path) -> Path:
    (tmp_path / "short.yaml").write_text(
        f"base: {DEFAULT}\nname: sweep_e2e\nduration_s: 3.0\n"
        "faults:\n"
        "  - {fault_id: accel-bias-x, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,\n"
        "     onset_s: 1.0, duration_s: 1.0}\n"
        "  - {fault_id: baro-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 1.5, duration_s: 1.0}\n")
    path = tmp_path / "sweep.yaml"
    path.write_text("name: e2e\nbase: short.yaml\nseed: 77\nparameters:\n"
                    "  faults[fault_id=accel-bias-x].magnitude: [0.2, 0.8]\n")
    return path


@pytest.mark.slow
def test_the_cli_sweeps_with_the_real_runner_and_one_run_replays_alone_to_the_same_payloads(
        tmp_path: Path, sweep_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from hil_campaigns.cli import run as runner_cli
    from hil_campaigns.cli import sweep as sweep_cli

    sweep_file.write_text(sweep_file.read_text() + "report: true\n")
    out = tmp_path / "out"
    assert sweep_cli.main([str(sweep_file), "--out", str(out), "--executor", "serial", "--quiet"]) == 0
    assert "ok 2, failed 0" in capsys.readouterr().out
    rows = read_index(out)
    plans = expand(load_sweep(sweep_file))
    for row, plan in zip(rows, plans, strict=True):
        assert row["status"] == "ok" and row["sim_s"] == 3.0 and row["seed"] == plan.seed
        assert row["message_count"] == row["m.messages"] > 0
        assert row["labels"].startswith("imu0/accel[x]/measurement/bias@1.0+1.0;baro0/pressure/")
        magnitude = plan.params["faults[fault_id=accel-bias-x].magnitude"]
        assert row["m.fault.accel-bias-x.peak_deviation"] == pytest.approx(magnitude, rel=0.05)
        assert row["m.fault.accel-bias-x.detected"] == 1.0 and row["m.fault.accel-bias-x.labelled_samples"] > 0
    # `hil run` on the recorded expanded campaign, alone: the same messages, byte for byte
    capsys.readouterr()
    assert runner_cli.main([str(out / rows[1]["campaign_path"]), "--out", str(tmp_path / "replay"), "--quiet"]) == 0
    assert f"seed {rows[1]['seed']}" in capsys.readouterr().out
    (replay,) = [m.parent for m in (tmp_path / "replay").rglob("metadata.yaml")]
    assert payloads(replay) == payloads(out / rows[1]["bag_path"])
    assert payloads(out / rows[0]["bag_path"]) != payloads(out / rows[1]["bag_path"])
    # and a second sweep resumes: nothing to run
    assert sweep_cli.main([str(sweep_file), "--out", str(out), "--executor", "serial", "--quiet"]) == 0
    assert "ok 0, failed 0, skipped 2" in capsys.readouterr().out


@pytest.mark.slow
def test_a_dask_cluster_sweep_equals_the_process_pool_sweep_run_for_run_with_the_real_runner(
        tmp_path: Path, sweep_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    monkeypatch.setenv("DASK_DISTRIBUTED__DIAGNOSTICS__NVML", "False")
    sweep_file.write_text(sweep_file.read_text() + "replicates: 2\n")
    spec = load_sweep(sweep_file)
    pool = make_executor("process", workers=2)
    try:
        by_pool = run_sweep(spec, tmp_path / "pool", pool)
    finally:
        pool.close()
    with LocalCluster(host="127.0.0.1", dashboard_address=None, processes=True, n_workers=2,
                      threads_per_worker=1, silence_logs=40) as cluster:
        dask_ex = make_executor("dask", address=cluster.scheduler_address, transfer="gather")
        try:
            by_dask = run_sweep(spec, tmp_path / "dask", dask_ex)
        finally:
            dask_ex.close()
    assert by_pool.ok == by_dask.ok == 4
    pool_rows, dask_rows = read_index(tmp_path / "pool"), read_index(tmp_path / "dask")
    for a, b in zip(pool_rows, dask_rows, strict=True):
        assert (a["run_id"], a["seed"], a["message_count"]) == (b["run_id"], b["seed"], b["message_count"])
        assert a["bag_sha256"] == b["bag_sha256"]  # the bag files are byte-identical
        assert payloads(tmp_path / "pool" / a["bag_path"]) == payloads(tmp_path / "dask" / b["bag_path"])
    assert len({r["bag_sha256"] for r in pool_rows}) == 4
