"""Closed-loop sweeps: the run summary in the index, the per-sweep outcome table, the disk-space estimate."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep import load_sweep, read_index, run_sweep
from hil_campaigns.sweep.aggregate import aggregate_rows, fault_type_of, flight_status_of
from hil_campaigns.sweep.disk import estimate_disk, table_rate
from hil_campaigns.sweep.executors import SerialExecutor
from hil_campaigns.sweep.plan import expand

ROOT = Path(__file__).resolve().parents[2]


def _row(labels: str, task: str, mag: float, outcome: str | None, status: str = "ok", **s: float | None) -> dict:
    r = {"status": status, "labels": labels, "p.task": task, "p.faults.0.magnitude": mag, "s.outcome": outcome}
    r.update({f"s.{k}": v for k, v in s.items()})
    return r


def test_the_outcome_table_groups_by_fault_type_flight_status_and_magnitude() -> None:
    bias = "imu0/accel[x]/measurement/bias@5.0+0.0"
    hover, turn = json.dumps({"type": "hover"}), json.dumps({"type": "circle", "radius_m": 5})
    rows = [
        _row(bias, hover, 0.5, "nominal", max_pos_err_vs_twin_m=0.2),
        _row(bias, hover, 0.5, "degraded", detection_delay_s=0.4, max_pos_err_vs_twin_m=3.0),
        _row(bias, hover, 30.0, "crashed", detection_delay_s=0.2, time_to_failsafe_s=1.2,
             time_to_loss_of_control_s=1.5),
        _row(bias, hover, 30.0, "lost-control", time_to_loss_of_control_s=0.9),  # no failsafe before the loss
        _row(bias, hover, 30.0, None, status="failed"),
        _row("gnss0/-/receiver/pll_loss@5+0", turn, 0.0, "failsafe-landed", time_to_failsafe_s=2.0),
    ]
    table = aggregate_rows(rows)
    keys = [(r["fault_type"], r["flight_status"], r["magnitude"]) for r in table]
    assert keys == [("gnss0/receiver/pll_loss", "turn", 0.0), ("imu0/accel[x]/bias", "hover", 0.5),
                    ("imu0/accel[x]/bias", "hover", 30.0)]
    _, low, high = table
    assert (low["runs"], low["ok"], low["n_nominal"], low["n_degraded"], low["n_detected"]) == (2, 2, 1, 1, 1)
    assert low["max_pos_err_vs_twin_m.mean"] == pytest.approx(1.6)
    assert low["max_pos_err_vs_twin_m.max"] == 3.0 and low["detection_delay_s.n"] == 1
    assert (high["runs"], high["ok"], high["failed"], high["n_crashed"], high["n_lost-control"]) == (3, 2, 1, 1, 1)
    assert high["n_failsafe"] == 1 and high["n_loss_without_failsafe"] == 1
    assert high["time_to_loss_of_control_s.min"] == 0.9 and high["time_to_failsafe_s.median"] == 1.2
    assert table[0]["n_failsafe-landed"] == 1 and table[0]["detection_delay_s.mean"] is None


def test_fault_type_and_flight_status_names() -> None:
    assert fault_type_of("") == "none"
    assert fault_type_of("motors/-/actuator/loe@10+0;imu0/accel/measurement/bias@1+2") == "motors/actuator/loe"
    assert flight_status_of({"p.task": json.dumps({"type": "waypoints"})}, "hover") == "mission"
    assert flight_status_of({}, "climb") == "climb"


def test_a_sweep_refuses_to_start_when_its_bags_will_not_fit_and_writes_nothing(tmp_path: Path, kit,
                                                                                 monkeypatch) -> None:
    spec = load_sweep(kit.write(kit.grid))
    est = estimate_disk(tmp_path / "out", expand(spec))
    assert est.sim_s == 6 * 2.0 and est.bytes_needed == pytest.approx(12.0 * 101.9e6 / 60 * 1.05)  # full, 5 % margin
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr("hil_campaigns.sweep.disk.shutil.disk_usage",
                        lambda p: usage._replace(free=int(est.bytes_needed) - 1))
    out = tmp_path / "out"
    with pytest.raises(CampaignError, match=r"disk: .*6 runs x 12 sim s.*not enough space.*--force") as exc:
        run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in)
    assert exc.value.field == "disk" and not out.exists()
    seen = []
    result = run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, force=True, on_disk=seen.append)
    assert result.ok == 6 and not seen[0].fits


def test_the_table_rate_follows_the_record_profile_truth_rate_and_compression(kit) -> None:
    kit.write(kit.base_text + "record: {profile: dataset, truth_rate_hz: 100.0, compression: none}\n", "rec.yaml")
    spec = load_sweep(kit.write(kit.grid.replace("base: base.yaml", "base: rec.yaml").replace(
        "parameters:\n", "parameters:\n  record.truth_rate_hz: [50.0]\n  record.compression: [zstd]\n")))
    est = estimate_disk("/nonexistent/out", expand(spec))  # a missing --out: the free space of its volume
    assert est.rates == {"dataset/100/zstd": pytest.approx(8.2e6 / 60 * 1.05)}
    assert table_rate("dataset/step/none") > table_rate("dataset/100/zstd")
    assert table_rate("dataset/10/brotli") == table_rate("dataset/step/none")  # unmeasured: an upper bound
    assert table_rate("tiny/step/none") == table_rate("full/step/none")


def test_a_resumed_sweep_estimates_from_its_own_finished_runs(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write(kit.grid))
    out = tmp_path / "out"
    plans = expand(spec)
    run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, only=[plans[0].run_id, plans[1].run_id])
    seen = []
    run_sweep(spec, out, SerialExecutor(), run_fn=kit.stand_in, on_disk=seen.append)
    bag = out / read_index(out)[0]["bag_path"]
    rate = sum(p.stat().st_size for p in bag.rglob("*") if p.is_file()) / 2.0
    assert seen[0].runs == 4 and seen[0].rates["full/step/none"] == pytest.approx(rate, rel=0.05)
    assert "measured on this sweep's finished runs" in seen[0].source
    assert seen[0].bytes_needed == pytest.approx(4 * 2.0 * seen[0].rates["full/step/none"])


@pytest.mark.slow
def test_a_real_closed_loop_sweep_indexes_and_aggregates_the_run_summaries(tmp_path: Path) -> None:
    (tmp_path / "sweep.yaml").write_text(
        f"name: cl\nbase: {ROOT / 'config' / 'campaigns' / 'sweep_closed_loop.yaml'}\nseed: 3\n"
        "parameters:\n  duration_s: [8.0]\n  faults.0.onset_s: [3.0]\n  faults.0.magnitude: [0.2, 30.0]\n")
    out = tmp_path / "out"
    result = run_sweep(load_sweep(tmp_path / "sweep.yaml"), out, SerialExecutor())
    assert result.ok == 2
    rows = read_index(out)
    small, big = sorted(rows, key=lambda r: r["p.faults.0.magnitude"])
    assert small["s.outcome"] in ("nominal", "degraded") and big["s.outcome"] in ("lost-control", "crashed")
    assert big["s.time_to_loss_of_control_s"] > 0 and big["s.max_pos_err_vs_twin_m"] > small["s.max_pos_err_vs_twin_m"]
    assert small["s.first_fault_onset_s"] == 3.0 and small["s.max_est_att_err_deg"] >= 0
    agg = pq.read_table(out / "aggregate.parquet").to_pylist()
    assert [(a["fault_type"], a["flight_status"], a["magnitude"], a["runs"]) for a in agg] == [
        ("imu0/accel[x]/bias", "hover", 0.2, 1), ("imu0/accel[x]/bias", "hover", 30.0, 1)]
    assert agg[1][f"n_{big['s.outcome']}"] == 1
    assert agg[1]["time_to_loss_of_control_s.max"] == pytest.approx(big["s.time_to_loss_of_control_s"])
    assert pacsv.read_csv(out / "aggregate.csv").num_rows == 2
    from hil_campaigns.report import main as report_main

    assert report_main([str(out), "--out", str(tmp_path / "report"), "--no-plots"]) == 0  # hil report SWEEP_DIR
    assert pq.read_table(tmp_path / "report" / "aggregate.parquet").to_pylist() == agg
    assert (tmp_path / "report" / "sensitivity.csv").is_file()
    # the table needs only the index: it is rewritten the same with every bag gone
    for r in rows:
        shutil.rmtree(out / r["bag_path"])
    from hil_campaigns.sweep.aggregate import write_aggregate

    assert write_aggregate(out, tmp_path / "again")[2] == agg


@pytest.mark.slow
def test_on_a_dask_cluster_the_workers_write_the_outputs_and_the_outcome_table_needs_no_bags(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kit) -> None:
    pytest.importorskip("distributed")
    import os

    from distributed import LocalCluster

    from hil_campaigns.sweep.aggregate import write_aggregate
    from hil_campaigns.sweep.executors import make_executor

    monkeypatch.setenv("DASK_DISTRIBUTED__DIAGNOSTICS__NVML", "False")
    stand_in = f"{Path(__file__).with_name('test_sweep_boundary.py')}:threshold_run"  # known outcome classes
    spec = load_sweep(kit.write("name: d\nbase: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: [1.0, 5.0, 9.0]\n"))
    with LocalCluster(host="127.0.0.1", dashboard_address=None, processes=True, n_workers=2,
                      threads_per_worker=1, silence_logs=40) as cluster:
        for transfer in ("shared", "gather"):
            out = tmp_path / transfer
            seen = []
            ex = make_executor("dask", address=cluster.scheduler_address, transfer=transfer)
            try:
                result = run_sweep(spec, out, ex, run_fn=stand_in, progress=seen.append)
            finally:
                ex.close()
            assert result.ok == 3
            outcomes = [s.last for s in seen if s.last is not None]
            # each run's summary was read on its worker, next to the bag it wrote
            assert all(o.run_summary is not None and o.worker.split(":")[1] != str(os.getpid()) for o in outcomes)
            assert sorted(o.run_summary["outcome"] for o in outcomes) == ["crashed", "failsafe-landed", "nominal"]
            table = pq.read_table(out / "aggregate.parquet").to_pylist()
            assert [(r["magnitude"], r["n_nominal"], r["n_failsafe-landed"], r["n_crashed"]) for r in table] == [
                (1.0, 1, 0, 0), (5.0, 0, 1, 0), (9.0, 0, 0, 1)]
            for r in read_index(out):  # the bags gone (elsewhere): the index and the table need only manifests
                shutil.rmtree(out / r["bag_path"])
            assert write_aggregate(out, tmp_path / f"again-{transfer}")[2] == table


@pytest.mark.slow
def test_runs_that_differ_only_in_their_faults_share_one_fault_free_twin_flight(tmp_path: Path) -> None:
    import dataclasses

    import numpy as np

    from hil_campaigns.campaign import load_campaign
    from hil_campaigns.closedloop import fly
    from hil_campaigns.runner import offline
    from hil_campaigns.runner.models import sim_kwargs

    c = load_campaign(ROOT / "config" / "campaigns" / "sweep_closed_loop.yaml")
    c = dataclasses.replace(c, duration_s=3.0, faults=(c.faults[0].replace(onset_s=1.0),))
    offline._TWINS.clear()
    twin = offline.fault_free_twin(c)
    other = dataclasses.replace(c, name="other", faults=(c.faults[0].replace(magnitude=3.0),))
    assert offline.fault_free_twin(other) is twin and len(offline._TWINS) == 1  # cached: not flown again
    clean = dataclasses.replace(c, faults=())
    fresh = fly(clean, c.dut, sim_kwargs(clean), offline.sensor_factory(clean))
    assert np.array_equal(fresh.truth.pos_ned_m, twin.truth.pos_ned_m)  # the cached twin is the twin
    reseeded = dataclasses.replace(c, seed=c.seed + 1)
    assert offline.fault_free_twin(reseeded) is not twin and len(offline._TWINS) == 2  # another seed: its own
    longer = dataclasses.replace(c, duration_s=4.0)
    assert len(offline.fault_free_twin(longer).truth) > len(twin.truth)  # another flight: its own


def test_the_cli_prints_the_disk_estimate_refuses_what_does_not_fit_and_force_overrides(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, kit) -> None:
    import hil_campaigns.sweep as sweep_mod
    from hil_campaigns.cli import sweep as sweep_cli

    monkeypatch.setattr(sweep_mod, "DEFAULT_RUN_FN", kit.stand_in)
    sweep, out = kit.write(kit.grid), tmp_path / "cli"
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr("hil_campaigns.sweep.disk.shutil.disk_usage", lambda p: usage._replace(free=1000))
    assert sweep_cli.main([str(sweep), "--out", str(out), "--executor", "serial"]) == 2
    err = capsys.readouterr().err
    assert "hil sweep: disk: " in err and "1000 B" not in err and "not enough space" in err and "--force" in err
    assert not out.exists()
    assert sweep_cli.main([str(sweep), "--out", str(out), "--executor", "serial", "--force", "--quiet"]) == 0
    text = capsys.readouterr()
    assert "hil sweep: disk: 6 runs x 12 sim s in all need about 21.4 MB (full/step/none 1.78 MB/sim-s" in text.err
    assert "ok 6" in text.out and "aggregate.csv" in text.out and (out / "aggregate.csv").is_file()
