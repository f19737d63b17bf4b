"""`hil sweep`: dry run, run, resume and bad files with the stand-in; with the real runner, and one run replayed alone."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_campaigns.sweep import expand, load_sweep, read_index


def test_the_cli_runs_resumes_and_reports_bad_files(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch, kit) -> None:
    import hil_campaigns.sweep as sweep_mod
    from hil_campaigns.cli import sweep as sweep_cli

    sweep = kit.write(kit.grid)
    assert sweep_cli.main([str(sweep), "--dry-run"]) == 0
    listing = capsys.readouterr()
    assert listing.out.count("\n") == 7 and "faults.0.magnitude" in listing.out
    assert listing.out.count("\tok\n") == 6 and "0 refused by the campaign loader" in listing.err
    monkeypatch.setattr(sweep_mod, "DEFAULT_RUN_FN", kit.stand_in)  # the CLI reads it at call time
    out = tmp_path / "cli"
    assert sweep_cli.main([str(sweep), "--out", str(out), "--executor", "serial"]) == 0
    text = capsys.readouterr()
    assert "ok 6, failed 0, skipped 0" in text.out and "[6/6] ok 6 failed 0" in text.err and "ETA" in text.err
    assert sweep_cli.main([str(sweep), "--out", str(out), "--executor", "serial"]) == 0
    assert "ok 0, failed 0, skipped 6" in capsys.readouterr().out
    bad = kit.write("base: base.yaml\nseed: 1\nstrategy: exhaustive\n", "bad.yaml")
    assert sweep_cli.main([str(bad)]) == 2
    assert "bad.yaml:3: strategy: unknown 'exhaustive'; allowed: grid, random" in capsys.readouterr().err


@pytest.mark.slow
def test_the_cli_sweeps_with_the_real_runner_and_one_run_replays_alone_to_the_same_payloads(
        tmp_path: Path, real_sweep_file: Path, capsys: pytest.CaptureFixture[str], kit) -> None:
    from hil_campaigns.cli import run as runner_cli
    from hil_campaigns.cli import sweep as sweep_cli

    real_sweep_file.write_text(real_sweep_file.read_text() + "report: true\n")
    out = tmp_path / "out"
    assert sweep_cli.main([str(real_sweep_file), "--out", str(out), "--executor", "serial", "--quiet"]) == 0
    assert "ok 2, failed 0" in capsys.readouterr().out
    rows = read_index(out)
    plans = expand(load_sweep(real_sweep_file))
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
    assert kit.payloads(replay) == kit.payloads(out / rows[1]["bag_path"])
    assert kit.payloads(out / rows[0]["bag_path"]) != kit.payloads(out / rows[1]["bag_path"])
    # and a second sweep resumes: nothing to run
    assert sweep_cli.main([str(real_sweep_file), "--out", str(out), "--executor", "serial", "--quiet"]) == 0
    assert "ok 0, failed 0, skipped 2" in capsys.readouterr().out
