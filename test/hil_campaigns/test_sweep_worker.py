"""One run on a worker: a failure is an outcome, and the timeout stops a run in any thread."""

from __future__ import annotations

from pathlib import Path

from hil_campaigns.sweep import RunTask, execute_run


def test_execute_run_records_a_run_function_that_cannot_be_found(tmp_path: Path, kit) -> None:
    task = RunTask(run_id="rx", index=0, campaign_text=kit.base_text, run_dir=str(tmp_path / "rx"),
                   run_fn="hil_faults.no_such_module:run")
    outcome = execute_run(task)
    assert outcome.status == "failed" and "ModuleNotFoundError" in outcome.error


def test_the_timeout_also_stops_a_run_in_a_worker_thread(tmp_path: Path, kit) -> None:
    # Dask runs tasks in worker threads, where no signal can be used. The same thread then runs a
    # second task: an exception left pending by the first run's watchdog would fail it.
    import threading

    hang = RunTask(run_id="rh", index=0, campaign_text=kit.base_text.replace("mode: bias", "mode: hang"),
                   run_dir=str(tmp_path / "rh"), run_fn=kit.stand_in, timeout_s=0.3)
    quick = RunTask(run_id="rq", index=1, campaign_text=kit.base_text, run_dir=str(tmp_path / "rq"), run_fn=kit.stand_in,
                    timeout_s=30.0)
    outcomes = []
    worker = threading.Thread(target=lambda: outcomes.extend(execute_run(t) for t in (hang, quick)))
    worker.start()
    worker.join(timeout=60.0)
    assert not worker.is_alive() and len(outcomes) == 2
    assert outcomes[0].status == "failed" and "RunTimeout" in outcomes[0].error and outcomes[0].wall_s < 5.0
    assert outcomes[1].status == "ok", outcomes[1].error
