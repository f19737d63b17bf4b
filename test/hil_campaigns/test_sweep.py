"""Sweep engine: sweep files, expansion, seeds, resume, failures, process pool and Dask executors.

The executor tests use a stand-in run function defined here (``stand_in_run``: same signature as
``hil_campaigns.runner.run_campaign``) that writes a real rosbag2 whose payloads are a pure function of
the campaign's seed and parameters, so the engine is tested apart from the physics.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep import (
    RunTask,
    derive_seed,
    execute_run,
    expand,
    get_path,
    load_sweep,
    read_index,
    run_sweep,
    set_path,
    validate_plan,
    verify_run,
)
from hil_campaigns.sweep.executors import LocalPoolExecutor, SerialExecutor, make_executor

STAND_IN = f"{Path(__file__).resolve()}:stand_in_run"

BASE = """\
name: tiny
seed: 1
duration_s: 2.0
vehicle: quad_x_f450
wind: {vel_ned_mps: [0.0, 0.0, 0.0], gust_std_mps: 0.0}
task: {type: hover, alt_m: 5.0}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
faults:
  - fault_id: f1
    target: imu0
    quantity: accel
    mode: bias
    magnitude: 0.5
    onset_s: 1.0
    duration_s: 0.5
"""


@dataclass(frozen=True)
class StandInResult:
    bag_path: Path
    messages: int
    sim_s: float


def stand_in_run(campaign: Path, out_dir: Path, mode: str = "offline", progress=None) -> StandInResult:
    """Write a bag of std_msgs/Float64 whose values depend only on the campaign's seed and faults."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    doc = yaml.safe_load(Path(campaign).read_text())
    fault = doc["faults"][0]
    if fault.get("mode") == "explode":
        raise RuntimeError("stand-in: mode explode always fails")
    if fault.get("mode") == "crash":
        os._exit(3)
    if fault.get("mode") == "hang":  # a stuck run; bounded so a missing timeout fails the test, not CI
        give_up = time.monotonic() + 30.0
        while time.monotonic() < give_up:
            time.sleep(0.01)
    store = get_typestore(Stores.ROS2_JAZZY)
    float64 = store.types["std_msgs/msg/Float64"]
    rng = np.random.default_rng(doc["seed"])
    n = int(doc["duration_s"] * 50)
    t_ns = np.arange(n, dtype=np.int64) * 20_000_000
    active = (t_ns >= fault["onset_s"] * 1e9) & (t_ns < (fault["onset_s"] + fault["duration_s"]) * 1e9)
    values = rng.normal(0.0, 0.1, n) + active * float(fault["magnitude"]) + doc["wind"]["gust_std_mps"]
    bag = Path(out_dir) / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/hil/imu0/value", "std_msgs/msg/Float64", typestore=store)
        for t, v in zip(t_ns, values, strict=True):
            writer.write(conn, int(t), store.serialize_cdr(float64(data=float(v)), "std_msgs/msg/Float64"))
    return StandInResult(bag_path=bag, messages=n, sim_s=float(doc["duration_s"]))


def bag_payloads(bag: Path) -> list[tuple[str, int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


@pytest.fixture
def base_file(tmp_path: Path) -> Path:
    p = tmp_path / "base.yaml"
    p.write_text(BASE)
    return p


def write_sweep(tmp_path: Path, body: str, name: str = "sweep.yaml") -> Path:
    p = tmp_path / name
    p.write_text(body)
    return p


GRID = """\
name: grid
base: base.yaml
seed: 42
parameters:
  faults.0.magnitude: [0.1, 0.9]
  faults[fault_id=f1].onset_s: {linspace: [0.2, 1.0, 3]}
"""


# ------------------------------------------------------------------------------------ paths

def test_dotted_paths_get_and_set_keys_indices_and_selectors() -> None:
    doc = yaml.safe_load(BASE)
    set_path(doc, "faults.0.magnitude", 2.0)
    set_path(doc, "faults[fault_id=f1].onset_s", 3.0)
    set_path(doc, "faults[0].duration_s", 4.0)
    set_path(doc, "wind.gust_tau_s", 1.5)  # a new key in an existing mapping is allowed
    assert get_path(doc, "faults.0.magnitude") == 2.0
    assert doc["faults"][0]["onset_s"] == 3.0 and doc["faults"][0]["duration_s"] == 4.0
    assert doc["wind"] == {"vel_ned_mps": [0.0, 0.0, 0.0], "gust_std_mps": 0.0, "gust_tau_s": 1.5}


def test_a_path_that_does_not_exist_names_what_is_there() -> None:
    doc = yaml.safe_load(BASE)
    with pytest.raises(CampaignError, match=r"index 3 out of range for a list of 1 items \(0..0\)"):
        set_path(doc, "faults.3.magnitude", 1.0)
    with pytest.raises(CampaignError, match="no key 'windd' in a mapping with keys: name, seed"):
        set_path(doc, "windd.gust_std_mps", 1.0)
    with pytest.raises(CampaignError, match=r"\[fault_id=f9\] matches 0 items; allowed values of fault_id: f1"):
        get_path(doc, "faults[fault_id=f9].onset_s")
    with pytest.raises(CampaignError, match="ends with '.'"):
        get_path(doc, "faults.")


# ------------------------------------------------------------------------------------ sweep file

@pytest.mark.parametrize(("body", "message"), [
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: [1]\nbogus: 3\n",
     r"sweep.yaml:5: bogus: unknown key; allowed: name, description, base"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: {uniform: [0, 1]}\n",
     r"sweep.yaml:4: parameters.faults.0.magnitude: unknown kind 'uniform' for strategy grid; "
     r"allowed: values, linspace, logspace, integers \(random distributions need strategy: random\)"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.2.magnitude: [1]\n",
     r"sweep.yaml:4: parameters.faults.2.magnitude: .*index 2 out of range .*\(in the base campaign\)"),
    ("base: base.yaml\nseed: 1\nparameters:\n  'faults.0.target,faults.0.quantity': [[imu0, accel], [mag0]]\n",
     r"sweep.yaml:4: parameters.faults.0.target,faults.0.quantity\[1\]: linked paths need lists of 2 values"),
    ("base: base.yaml\nseed: -1\n", r"sweep.yaml:2: seed: must be an integer 0..2\*\*63-1"),
    ("base: base.yaml\nseed: 1\nstrategy: random\nparameters:\n  seed: [1]\n",
     r"sweep.yaml:1: samples: a random sweep needs samples"),
    ("base: missing.yaml\nseed: 1\n", r"sweep.yaml:1: base: cannot read .*missing.yaml"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.onset_s: {linspace: [0, 1, 2.5]}\n",
     r"sweep.yaml:4: parameters.faults.0.onset_s.linspace: n must be a positive integer"),
    ("base: base.yaml\nseed: 1\nparameters:\n  faults.0.onset_s: [1]\n  faults[fault_id=f1].onset_s: [2]\n",
     r"sweep.yaml:5: parameters.faults\[fault_id=f1\].onset_s: path faults\[fault_id=f1\].onset_s addresses the same "
     r"value as faults.0.onset_s \(line 4\)"),
    ("base: base.yaml\nseed: [1\n", r"sweep.yaml:3: not valid YAML"),
])
def test_a_bad_sweep_file_names_file_line_and_field(tmp_path: Path, base_file: Path, body: str,
                                                    message: str) -> None:
    (tmp_path / "bad_base.yaml").write_text(BASE.replace("duration_s: 2.0", "duration_s: -2.0"))
    with pytest.raises(CampaignError, match=message):
        load_sweep(write_sweep(tmp_path, body))


def test_a_repeated_grid_value_is_refused_at_expansion(tmp_path: Path, base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, "base: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: [1, 1]\n"))
    with pytest.raises(CampaignError, match="runs 0 and 1 have the same parameters"):
        expand(spec)


# ------------------------------------------------------------------------------------ expansion

def test_a_grid_expands_to_the_product_with_each_point_in_its_campaign(tmp_path: Path, base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, GRID + "replicates: 2\n"))
    plans = expand(spec)
    assert len(plans) == 2 * 3 * 2
    assert [p.index for p in plans] == list(range(12))
    points = {(p.params["faults.0.magnitude"], p.params["faults[fault_id=f1].onset_s"], p.replicate) for p in plans}
    assert points == {(m, o, r) for m in (0.1, 0.9) for o in (0.2, 0.6, 1.0) for r in (0, 1)}
    for plan in plans:
        doc = yaml.safe_load(plan.campaign_text)
        assert doc["faults"][0]["magnitude"] == plan.params["faults.0.magnitude"]
        assert doc["faults"][0]["onset_s"] == plan.params["faults[fault_id=f1].onset_s"]
        assert doc["seed"] == plan.seed == derive_seed(42, plan.run_id)
        assert plan.labels == f"imu0/accel/measurement/bias@{doc['faults'][0]['onset_s']}+0.5"
    assert len({p.seed for p in plans}) == len(plans)
    assert len({p.run_id for p in plans}) == len(plans)
    assert [p.campaign_text for p in expand(spec)] == [p.campaign_text for p in plans]  # deterministic


def test_growing_a_grid_keeps_the_ids_and_seeds_of_the_points_already_there(tmp_path: Path, base_file: Path) -> None:
    small = expand(load_sweep(write_sweep(tmp_path, GRID)))
    grown = expand(load_sweep(write_sweep(tmp_path, GRID.replace("[0.1, 0.9]", "[0.1, 0.5, 0.9]"))))
    by_id = {p.run_id: p for p in grown}
    assert len(grown) == 9
    for plan in small:
        assert by_id[plan.run_id].seed == plan.seed
        assert by_id[plan.run_id].campaign_text == plan.campaign_text


def test_the_sweep_seed_changes_every_run_seed(tmp_path: Path, base_file: Path) -> None:
    a = expand(load_sweep(write_sweep(tmp_path, GRID)))
    b = expand(load_sweep(write_sweep(tmp_path, GRID.replace("seed: 42", "seed: 43"))))
    assert [p.run_id for p in a] == [p.run_id for p in b]
    assert all(x.seed != y.seed for x, y in zip(a, b, strict=True))


def test_common_seed_policy_gives_every_point_the_same_seed_per_replicate(tmp_path: Path, base_file: Path) -> None:
    plans = expand(load_sweep(write_sweep(tmp_path, GRID + "replicates: 2\nseed_policy: common\n")))
    for rep in (0, 1):
        assert {p.seed for p in plans if p.replicate == rep} == {derive_seed(42, f"replicate:{rep}")}


def test_seeds_given_as_a_parameter_are_used_as_they_are(tmp_path: Path, base_file: Path) -> None:
    plans = expand(load_sweep(write_sweep(tmp_path, "base: base.yaml\nseed: 5\nparameters:\n  seed: [7, 8, 9]\n")))
    assert [p.seed for p in plans] == [7, 8, 9]
    assert [yaml.safe_load(p.campaign_text)["seed"] for p in plans] == [7, 8, 9]


RANDOM = """\
name: rnd
base: base.yaml
seed: 7
strategy: random
samples: {n}
parameters:
  faults.0.magnitude: {{uniform: [0.1, 2.0], round: 4}}
  faults.0.onset_s: {{loguniform: [0.1, 1.0]}}
  'faults.0.target,faults.0.quantity': [[imu0, accel], [imu0, gyro], [mag0, mag]]
  wind.gust_std_mps: {{integers: [0, 3]}}
"""


def test_a_random_sample_is_seeded_bounded_and_keeps_its_prefix_when_grown(tmp_path: Path, base_file: Path) -> None:
    plans = expand(load_sweep(write_sweep(tmp_path, RANDOM.format(n=40))))
    assert len(plans) == 40
    mags = np.array([p.params["faults.0.magnitude"] for p in plans])
    onsets = np.array([p.params["faults.0.onset_s"] for p in plans])
    assert np.all((mags >= 0.1) & (mags <= 2.0)) and np.all(np.round(mags, 4) == mags)
    assert np.all((onsets >= 0.1) & (onsets <= 1.0))
    pairs = {(p.params["faults.0.target"], p.params["faults.0.quantity"]) for p in plans}
    assert pairs == {("imu0", "accel"), ("imu0", "gyro"), ("mag0", "mag")}
    assert {p.params["wind.gust_std_mps"] for p in plans} == {0, 1, 2, 3}
    grown = expand(load_sweep(write_sweep(tmp_path, RANDOM.format(n=50))))
    assert [p.campaign_text for p in grown[:40]] == [p.campaign_text for p in plans]
    other = expand(load_sweep(write_sweep(tmp_path, RANDOM.format(n=40).replace("seed: 7", "seed: 8"))))
    assert [p.params for p in other] != [p.params for p in plans]


# ------------------------------------------------------------------------------------ running

def run_fields(out: Path) -> list[tuple]:
    """The run-for-run content of an index: everything but timing, worker and resume flags."""
    rows = read_index(out)
    keep = [k for k in rows[0] if k not in ("wall_s", "cpu_s", "worker", "resumed") and not k.startswith("m.")]
    return [tuple(row[k] for k in keep) for row in rows]


def test_a_serial_sweep_writes_one_bag_per_run_and_the_index_tables(tmp_path: Path, base_file: Path) -> None:
    import pyarrow.csv as pacsv

    spec = load_sweep(write_sweep(tmp_path, GRID))
    out = tmp_path / "out"
    seen = []
    result = run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN, progress=seen.append)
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


def test_a_rerun_skips_verified_runs_and_redoes_tampered_or_failed_ones(tmp_path: Path, base_file: Path) -> None:
    body = GRID.replace("[0.1, 0.9]", "[0.1, explode_me]")
    spec = load_sweep(write_sweep(tmp_path, body))
    out = tmp_path / "out"
    first = run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN)
    # explode_me is not a number: the stand-in's float() raises, the run is recorded as failed
    assert (first.ok, first.failed) == (3, 3)
    rows = {r["run_id"]: r for r in read_index(out)}
    failed = [r for r in rows.values() if r["status"] == "failed"]
    assert all("ValueError" in r["error"] for r in failed) and all(r["bag_path"] == "" for r in failed)
    ok_ids = [r for r, row in rows.items() if row["status"] == "ok"]
    mcap = next((out / rows[ok_ids[0]]["bag_path"]).glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-1] + b"\x00")  # same size, different bytes
    second = run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN)
    assert (second.skipped, second.ok, second.failed) == (2, 1, 3)
    resumed = {r["run_id"] for r in read_index(out) if r["resumed"]}
    assert resumed == set(ok_ids[1:])
    plan = next(p for p in expand(spec) if p.run_id == ok_ids[0])
    assert verify_run(out, plan) is not None
    mcap = next((out / rows[ok_ids[1]]["bag_path"]).glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-1] + b"\x00")
    assert verify_run(out, next(p for p in expand(spec) if p.run_id == ok_ids[1]), "quick") is not None
    assert verify_run(out, next(p for p in expand(spec) if p.run_id == ok_ids[1]), "checksum") is None


def test_a_changed_base_campaign_invalidates_the_finished_runs(tmp_path: Path, base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, GRID))
    out = tmp_path / "out"
    run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN, only=[expand(spec)[0].run_id])
    base_file.write_text(BASE.replace("duration_s: 2.0", "duration_s: 1.5"))
    spec2 = load_sweep(tmp_path / "sweep.yaml")
    result = run_sweep(spec2, out, SerialExecutor(), run_fn=STAND_IN, only=[expand(spec2)[0].run_id])
    assert (result.skipped, result.ok) == (0, 1)
    assert read_index(out)[0]["message_count"] == 75


def test_replaying_one_run_alone_from_its_recorded_campaign_gives_the_identical_bag(tmp_path: Path,
                                                                                   base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, GRID))
    out = tmp_path / "out"
    run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN)
    row = read_index(out)[4]
    alone = stand_in_run(out / row["campaign_path"], tmp_path / "replay")
    assert bag_payloads(alone.bag_path) == bag_payloads(out / row["bag_path"])
    other = read_index(out)[3]
    assert bag_payloads(out / other["bag_path"]) != bag_payloads(alone.bag_path)


def test_execute_run_records_a_run_function_that_cannot_be_found(tmp_path: Path) -> None:
    task = RunTask(run_id="rx", index=0, campaign_text=BASE, run_dir=str(tmp_path / "rx"),
                   run_fn="hil_faults.no_such_module:run")
    outcome = execute_run(task)
    assert outcome.status == "failed" and "ModuleNotFoundError" in outcome.error


@pytest.mark.slow
def test_a_process_pool_sweep_equals_the_serial_one_and_a_dying_worker_fails_only_its_run(
        tmp_path: Path, base_file: Path) -> None:
    body = ("base: base.yaml\nseed: 42\nparameters:\n"
            "  'faults.0.magnitude,faults.0.mode': [[0.1, bias], [0.5, crash], [0.9, bias]]\n"
            "  faults.0.onset_s: [0.2, 0.6]\n")
    spec = load_sweep(write_sweep(tmp_path, body))
    healthy = [p.run_id for p in expand(spec) if p.params["faults.0.mode"] == "bias"]
    serial = run_sweep(spec, tmp_path / "serial", SerialExecutor(), run_fn=STAND_IN, only=healthy)
    assert serial.ok == 4
    pool = LocalPoolExecutor(workers=2)
    try:
        result = run_sweep(spec, tmp_path / "pool", pool, run_fn=STAND_IN)
    finally:
        pool.close()
    assert (result.ok, result.failed) == (4, 2)
    rows = read_index(tmp_path / "pool")
    for row in rows:
        if row["p.faults.0.mode"] == "crash":
            assert row["status"] == "failed" and "worker process died" in row["error"]
        else:
            assert row["status"] == "ok"
    ok_rows = [r for r in run_fields(tmp_path / "pool") if "ok" in r]
    assert ok_rows == [r for r in run_fields(tmp_path / "serial") if "ok" in r]
    workers = {r["worker"] for r in rows if r["status"] == "ok"}
    assert all(w.split(":")[1] != str(os.getpid()) for w in workers)


def loopback_only(pids: list[int]) -> list[str]:
    import psutil

    bad = []
    for pid in pids:
        for conn in psutil.Process(pid).net_connections(kind="inet"):
            for addr in (conn.laddr, conn.raddr):
                if addr and addr.ip not in ("127.0.0.1", "::1"):
                    bad.append(f"{pid}: {conn}")
    return bad


@pytest.mark.slow
def test_a_dask_local_cluster_sweep_equals_the_serial_one_run_for_run_on_loopback_only(
        tmp_path: Path, base_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # serial == process pool is the test above; the real-runner file compares pool and Dask directly
    pytest.importorskip("distributed")
    import psutil
    from distributed import LocalCluster

    monkeypatch.setenv("DASK_DISTRIBUTED__DIAGNOSTICS__NVML", "False")
    body = GRID.replace("[0.1, 0.9]", "[0.1, 0.9, explode]")
    spec = load_sweep(write_sweep(tmp_path, body))
    run_sweep(spec, tmp_path / "serial", SerialExecutor(), run_fn=STAND_IN)
    with LocalCluster(host="127.0.0.1", dashboard_address=None, processes=True, n_workers=2,
                      threads_per_worker=1, silence_logs=40) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        for transfer in ("shared", "gather"):  # gather: bags come back through Dask, as from a remote cluster
            dask_ex = make_executor("dask", address=cluster.scheduler_address, transfer=transfer)
            try:
                result = run_sweep(spec, tmp_path / f"dask-{transfer}", dask_ex, run_fn=STAND_IN)
                children = psutil.Process().children(recursive=True)
                assert loopback_only([os.getpid()] + [c.pid for c in children]) == []
            finally:
                dask_ex.close()
            assert (result.ok, result.failed) == (6, 3)
            assert run_fields(tmp_path / f"dask-{transfer}") == run_fields(tmp_path / "serial")
            pids = {r["worker"].split(":")[1] for r in read_index(tmp_path / f"dask-{transfer}")}
            assert str(os.getpid()) not in pids


@pytest.mark.slow
def test_the_dask_executor_starts_its_own_loopback_cluster_without_an_address(tmp_path: Path,
                                                                             base_file: Path) -> None:
    pytest.importorskip("distributed")
    spec = load_sweep(write_sweep(tmp_path, "base: base.yaml\nseed: 1\nreplicates: 2\n"))
    dask_ex = make_executor("dask", workers=1)
    try:
        result = run_sweep(spec, tmp_path / "out", dask_ex, run_fn=STAND_IN)
        assert dask_ex.client().scheduler.address.startswith("tcp://127.0.0.1:")
        assert "local cluster on 127.0.0.1" in dask_ex.describe()
    finally:
        dask_ex.close()
    assert result.ok == 2


# ------------------------------------------------------------------------------------ CLI

def test_the_cli_runs_resumes_and_reports_bad_files(tmp_path: Path, base_file: Path,
                                                    capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import hil_campaigns.sweep as sweep_mod
    from hil_campaigns.cli import sweep as sweep_cli

    sweep = write_sweep(tmp_path, GRID)
    assert sweep_cli.main([str(sweep), "--dry-run"]) == 0
    listing = capsys.readouterr()
    assert listing.out.count("\n") == 7 and "faults.0.magnitude" in listing.out
    assert listing.out.count("\tok\n") == 6 and "0 refused by the campaign loader" in listing.err
    monkeypatch.setattr(sweep_mod, "DEFAULT_RUN_FN", STAND_IN)  # the CLI reads it at call time
    out = tmp_path / "cli"
    assert sweep_cli.main([str(sweep), "--out", str(out), "--executor", "serial"]) == 0
    text = capsys.readouterr()
    assert "ok 6, failed 0, skipped 0" in text.out and "[6/6] ok 6 failed 0" in text.err and "ETA" in text.err
    assert sweep_cli.main([str(sweep), "--out", str(out), "--executor", "serial"]) == 0
    assert "ok 0, failed 0, skipped 6" in capsys.readouterr().out
    bad = write_sweep(tmp_path, "base: base.yaml\nseed: 1\nstrategy: exhaustive\n", "bad.yaml")
    assert sweep_cli.main([str(bad)]) == 2
    assert "bad.yaml:3: strategy: unknown 'exhaustive'; allowed: grid, random" in capsys.readouterr().err


def test_an_unknown_executor_or_address_without_dask_is_refused() -> None:
    with pytest.raises(CampaignError, match="executor: unknown 'ray'; allowed: process, dask, serial"):
        make_executor("ray")
    with pytest.raises(CampaignError, match="address: only with executor dask"):
        make_executor("process", address="tcp://127.0.0.1:8786")
    with pytest.raises(CampaignError, match="workers: must be an integer >= 1"):
        LocalPoolExecutor(workers=0)


def test_progress_reports_an_eta_from_the_runs_finished_so_far(tmp_path: Path, base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, GRID))
    states = []
    t0 = time.perf_counter()
    run_sweep(spec, tmp_path / "out", SerialExecutor(), run_fn=STAND_IN, progress=states.append)
    assert [s.done for s in states] == list(range(7))
    assert np.isnan(states[0].eta_s)
    for s in states[1:]:
        assert 0.0 <= s.eta_s <= (time.perf_counter() - t0) * (6 - s.done) / s.done + 1e-6
    assert "[3/6] ok 3 failed 0 skipped 0" in states[3].line()


def test_fault_modes_off_and_null_stay_mode_names_and_inherited_bases_are_flattened(
        tmp_path: Path, base_file: Path) -> None:
    (tmp_path / "child.yaml").write_text("base: base.yaml\nname: child\nduration_s: 3.0\n")
    spec = load_sweep(write_sweep(tmp_path, "base: child.yaml\nseed: 3\nparameters:\n"
                                            "  faults.0.mode: [off, null, stuck]\n"))
    plans = expand(spec)
    assert [p.params["faults.0.mode"] for p in plans] == ["off", "null", "stuck"]
    for plan in plans:
        assert validate_plan(plan) == ""
        doc = yaml.safe_load(plan.campaign_text)
        assert "base" not in doc and doc["duration_s"] == 3.0 and doc["sensors"]["imu0"]["chip"] == "icm20689"
    from hil_campaigns.campaign import parse_campaign

    assert [parse_campaign(p.campaign_text).faults[0].mode for p in plans] == ["off", "null", "stuck"]


def test_a_point_the_campaign_loader_refuses_is_reported_by_validate_plan(tmp_path: Path, base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, "base: base.yaml\nseed: 3\nparameters:\n"
                                            "  faults.0.target: [imu0, baro7]\n"))
    errors = [validate_plan(p) for p in expand(spec)]
    assert errors[0] == "" and "baro7" in errors[1] and "target" in errors[1]


def domain_run(campaign: Path, out_dir: Path, mode: str = "offline", progress=None) -> StandInResult:
    """Stand-in that records the worker's ROS domain and pid in a bag-shaped file."""
    bag = Path(out_dir) / "bag"
    bag.mkdir()
    (bag / "domain.txt").write_text(f"{os.environ.get('ROS_DOMAIN_ID')} {os.getpid()}")
    return StandInResult(bag_path=bag, messages=0, sim_s=0.0)


def test_each_pool_worker_has_its_own_ros_domain(tmp_path: Path, base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, "base: base.yaml\nseed: 1\nreplicates: 8\n"))
    pool = LocalPoolExecutor(workers=2)
    try:
        run_sweep(spec, tmp_path / "out", pool, run_fn=f"{Path(__file__).resolve()}:domain_run")
    finally:
        pool.close()
    seen = {}
    for row in read_index(tmp_path / "out"):
        domain, pid = (tmp_path / "out" / row["bag_path"] / "domain.txt").read_text().split()
        seen.setdefault(pid, set()).add(domain)
    assert all(len(d) == 1 for d in seen.values())
    domains = [next(iter(d)) for d in seen.values()]
    assert len(set(domains)) == len(domains) and set(domains) <= {"40", "41"}


def test_a_quick_sweep_records_sizes_without_a_checksum_and_resumes_on_them(tmp_path: Path, base_file: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path, GRID))
    out = tmp_path / "out"
    run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN, verify="quick")
    rows = read_index(out)
    assert all(r["bag_sha256"] == "" and r["status"] == "ok" for r in rows)
    assert run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN, verify="quick").skipped == 6
    mcap = next((out / rows[0]["bag_path"]).glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes() + b"\x00")  # a size change is caught by the quick check
    again = run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN, verify="quick")
    assert (again.skipped, again.ok) == (5, 1)
    assert run_sweep(spec, out, SerialExecutor(), run_fn=STAND_IN).skipped == 0  # checksum: nothing to compare


def test_a_run_past_the_timeout_fails_with_the_reason_and_the_sweep_goes_on(tmp_path: Path, base_file: Path) -> None:
    body = ("base: base.yaml\nseed: 42\ntimeout_s: 0.5\nparameters:\n"
            "  'faults.0.magnitude,faults.0.mode': [[0.1, bias], [0.5, hang], [0.9, bias]]\n")
    spec = load_sweep(write_sweep(tmp_path, body))
    assert spec.timeout_s == 0.5
    result = run_sweep(spec, tmp_path / "out", SerialExecutor(), run_fn=STAND_IN)
    assert (result.ok, result.failed) == (2, 1)
    rows = {r["p.faults.0.mode"]: r for r in read_index(tmp_path / "out")}
    assert rows["hang"]["status"] == "failed"
    assert "RunTimeout" in rows["hang"]["error"] and "timeout_s = 0.5 s" in rows["hang"]["error"]
    assert float(rows["hang"]["wall_s"]) < 5.0
    assert rows["bias"]["status"] == "ok"


def test_the_timeout_also_stops_a_run_in_a_worker_thread(tmp_path: Path) -> None:
    # Dask runs tasks in worker threads, where no signal can be used. The same thread then runs a
    # second task: an exception left pending by the first run's watchdog would fail it.
    import threading

    hang = RunTask(run_id="rh", index=0, campaign_text=BASE.replace("mode: bias", "mode: hang"),
                   run_dir=str(tmp_path / "rh"), run_fn=STAND_IN, timeout_s=0.3)
    quick = RunTask(run_id="rq", index=1, campaign_text=BASE, run_dir=str(tmp_path / "rq"), run_fn=STAND_IN,
                    timeout_s=30.0)
    outcomes = []
    worker = threading.Thread(target=lambda: outcomes.extend(execute_run(t) for t in (hang, quick)))
    worker.start()
    worker.join(timeout=60.0)
    assert not worker.is_alive() and len(outcomes) == 2
    assert outcomes[0].status == "failed" and "RunTimeout" in outcomes[0].error and outcomes[0].wall_s < 5.0
    assert outcomes[1].status == "ok", outcomes[1].error


@pytest.mark.parametrize("value", [-1, "soon", True, 1e9])
def test_a_bad_timeout_is_rejected_naming_the_field(tmp_path: Path, base_file: Path, value) -> None:
    with pytest.raises(CampaignError, match="timeout_s"):
        load_sweep(write_sweep(tmp_path, f"base: base.yaml\nseed: 1\ntimeout_s: {value}\nparameters: {{}}\n"))
