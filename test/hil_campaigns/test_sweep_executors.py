"""Executors: a process pool and Dask (local cluster, on loopback only) equal the serial sweep run for run;
a dying worker fails only its run; each pool worker has a ROS domain of its own."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep import expand, load_sweep, read_index, run_sweep
from hil_campaigns.sweep.executors import LocalPoolExecutor, SerialExecutor, make_executor


@pytest.mark.slow
def test_a_process_pool_sweep_equals_the_serial_one_and_a_dying_worker_fails_only_its_run(
        tmp_path: Path, kit) -> None:
    body = ("base: base.yaml\nseed: 42\nparameters:\n"
            "  'faults.0.magnitude,faults.0.mode': [[0.1, bias], [0.5, crash], [0.9, bias]]\n"
            "  faults.0.onset_s: [0.2, 0.6]\n")
    spec = load_sweep(kit.write(body))
    healthy = [p.run_id for p in expand(spec) if p.params["faults.0.mode"] == "bias"]
    serial = run_sweep(spec, tmp_path / "serial", SerialExecutor(), run_fn=kit.stand_in, only=healthy)
    assert serial.ok == 4
    pool = LocalPoolExecutor(workers=2)
    try:
        result = run_sweep(spec, tmp_path / "pool", pool, run_fn=kit.stand_in)
    finally:
        pool.close()
    assert (result.ok, result.failed) == (4, 2)
    rows = read_index(tmp_path / "pool")
    for row in rows:
        if row["p.faults.0.mode"] == "crash":
            assert row["status"] == "failed" and "worker process died" in row["error"]
        else:
            assert row["status"] == "ok"
    ok_rows = [r for r in kit.index_fields(tmp_path / "pool") if "ok" in r]
    assert ok_rows == [r for r in kit.index_fields(tmp_path / "serial") if "ok" in r]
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
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kit) -> None:
    # serial == process pool is the test above; the real-runner file compares pool and Dask directly
    pytest.importorskip("distributed")
    import psutil
    from distributed import LocalCluster

    monkeypatch.setenv("DASK_DISTRIBUTED__DIAGNOSTICS__NVML", "False")
    body = kit.grid.replace("[0.1, 0.9]", "[0.1, 0.9, explode]")
    spec = load_sweep(kit.write(body))
    run_sweep(spec, tmp_path / "serial", SerialExecutor(), run_fn=kit.stand_in)
    # sockets this test process held before (a DDS participant of an earlier in-process ROS test binds
    # 0.0.0.0 by Fast DDS' design, issue 18): the check is about what Dask and the sweep open
    before = set(loopback_only([os.getpid()]))
    older_children = {c.pid for c in psutil.Process().children(recursive=True)}  # not Dask's
    with LocalCluster(host="127.0.0.1", dashboard_address=None, processes=True, n_workers=2,
                      threads_per_worker=1, silence_logs=40) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        for transfer in ("shared", "gather"):  # gather: bags come back through Dask, as from a remote cluster
            dask_ex = make_executor("dask", address=cluster.scheduler_address, transfer=transfer)
            try:
                result = run_sweep(spec, tmp_path / f"dask-{transfer}", dask_ex, run_fn=kit.stand_in)
                children = [c.pid for c in psutil.Process().children(recursive=True) if c.pid not in older_children]
                assert [b for b in loopback_only([os.getpid()] + children) if b not in before] == []
            finally:
                dask_ex.close()
            assert (result.ok, result.failed) == (6, 3)
            assert kit.index_fields(tmp_path / f"dask-{transfer}") == kit.index_fields(tmp_path / "serial")
            pids = {r["worker"].split(":")[1] for r in read_index(tmp_path / f"dask-{transfer}")}
            assert str(os.getpid()) not in pids


@pytest.mark.slow
def test_the_dask_executor_starts_its_own_loopback_cluster_without_an_address(tmp_path: Path,
                                                                             kit) -> None:
    pytest.importorskip("distributed")
    spec = load_sweep(kit.write("base: base.yaml\nseed: 1\nreplicates: 2\n"))
    dask_ex = make_executor("dask", workers=1)
    try:
        result = run_sweep(spec, tmp_path / "out", dask_ex, run_fn=kit.stand_in)
        assert dask_ex.client().scheduler.address.startswith("tcp://127.0.0.1:")
        assert "local cluster on 127.0.0.1" in dask_ex.describe()
    finally:
        dask_ex.close()
    assert result.ok == 2


def test_an_unknown_executor_or_address_without_dask_is_refused() -> None:
    with pytest.raises(CampaignError, match="executor: unknown 'ray'; allowed: process, dask, serial"):
        make_executor("ray")
    with pytest.raises(CampaignError, match="address: only with executor dask"):
        make_executor("process", address="tcp://127.0.0.1:8786")
    with pytest.raises(CampaignError, match="workers: must be an integer >= 1"):
        LocalPoolExecutor(workers=0)


def test_each_pool_worker_has_its_own_ros_domain(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write("base: base.yaml\nseed: 1\nreplicates: 8\n"))
    pool = LocalPoolExecutor(workers=2)
    try:
        run_sweep(spec, tmp_path / "out", pool, run_fn=kit.domain_stand_in)
    finally:
        pool.close()
    seen = {}
    for row in read_index(tmp_path / "out"):
        domain, pid = (tmp_path / "out" / row["bag_path"] / "domain.txt").read_text().split()
        seen.setdefault(pid, set()).add(domain)
    assert all(len(d) == 1 for d in seen.values())
    domains = [next(iter(d)) for d in seen.values()]
    assert len(set(domains)) == len(domains) and set(domains) <= {"40", "41"}


@pytest.mark.slow
def test_a_dask_cluster_sweep_equals_the_process_pool_sweep_run_for_run_with_the_real_runner(
        tmp_path: Path, real_sweep_file: Path, monkeypatch: pytest.MonkeyPatch, kit) -> None:
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    monkeypatch.setenv("DASK_DISTRIBUTED__DIAGNOSTICS__NVML", "False")
    real_sweep_file.write_text(real_sweep_file.read_text() + "replicates: 2\n")
    spec = load_sweep(real_sweep_file)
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
        assert kit.payloads(tmp_path / "pool" / a["bag_path"]) == kit.payloads(tmp_path / "dask" / b["bag_path"])
    assert len({r["bag_sha256"] for r in pool_rows}) == 4
