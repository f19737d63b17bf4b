"""Running a sweep (:func:`run_sweep`): plan, skip what verifies, execute the rest, record as runs finish.

The calling process hands :class:`~hil_campaigns.sweep.worker.RunTask` s to an executor
(:mod:`~hil_campaigns.sweep.executors`, default a local process pool) and is the only one that
writes: the bags a ``gather`` executor returns, each run's manifest as it finishes, and the index
(every ``index_every_s`` and at the end, also on error or Ctrl-C), so an interrupted sweep keeps
what finished; at the end also the outcome table (:mod:`~hil_campaigns.sweep.aggregate`).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep.aggregate import write_aggregate
from hil_campaigns.sweep.disk import DiskEstimate, check_disk
from hil_campaigns.sweep.executors import LocalPoolExecutor
from hil_campaigns.sweep.files import CAMPAIGN_FILE, MANIFEST, bag_digest, run_dir_of, write_atomic
from hil_campaigns.sweep.index import write_index
from hil_campaigns.sweep.manifest import VERIFY_MODES, manifest_of, verify_run
from hil_campaigns.sweep.plan import RunPlan, expand
from hil_campaigns.sweep.spec import SweepSpec
from hil_campaigns.sweep.worker import DEFAULT_RUN_FN, RunOutcome, RunTask

__all__ = ["SweepProgress", "SweepResult", "run_sweep"]

@dataclass(frozen=True)
class SweepProgress:
    """Progress after each finished run (``eta_s`` is NaN until one run of this session finished)."""

    total: int
    ok: int
    failed: int
    skipped: int
    elapsed_s: float
    eta_s: float
    last: RunOutcome | None = None

    @property
    def done(self) -> int:
        return self.ok + self.failed + self.skipped

    def line(self) -> str:
        eta = "--:--:--" if math.isnan(self.eta_s) else time.strftime("%H:%M:%S", time.gmtime(self.eta_s))
        last = ""
        if self.last is not None:
            last = f" | {self.last.run_id} {self.last.status} {self.last.wall_s:.1f} s"
            if self.last.error:
                last += f" ({self.last.error.splitlines()[0][:80]})"
        return (f"[{self.done}/{self.total}] ok {self.ok} failed {self.failed} skipped {self.skipped} "
                f"| {self.elapsed_s:.0f} s elapsed | ETA {eta}{last}")


@dataclass(frozen=True)
class SweepResult:
    """Counts, the index paths and one manifest per run id."""

    out_dir: Path
    total: int
    ok: int
    failed: int
    skipped: int
    wall_s: float
    sim_s_total: float
    index_parquet: Path
    index_csv: Path
    manifests: Mapping[str, Mapping[str, Any]]

    @property
    def aggregate_speed(self) -> float:
        """Simulated seconds per wall second over the runs executed in this session."""
        return self.sim_s_total / self.wall_s if self.wall_s > 0 else float("nan")


def run_sweep(spec: SweepSpec, out_dir: str | os.PathLike[str], executor: Any = None, *,
              run_fn: str | Callable[..., Any] = DEFAULT_RUN_FN, resume: bool = True, verify: str = "checksum",
              only: Iterable[str] | None = None, progress: Callable[[SweepProgress], None] | None = None,
              index_every_s: float = 10.0, force: bool = False,
              on_disk: Callable[[DiskEstimate], None] | None = None) -> SweepResult:
    """Run every planned run not already finished; returns counts and writes the index.

    ``executor`` is an object of ``hil_campaigns.sweep.executors`` (default: a local process pool on all
    cores). Runs are recorded as they finish; an interrupted sweep keeps what finished (the index is
    rewritten at the end, also on error or Ctrl-C, and every ``index_every_s`` seconds).
    Before any run starts, the disk use of the runs to do is estimated
    (:func:`~hil_campaigns.sweep.disk.check_disk`, given to ``on_disk``); a sweep that does not fit
    on the output volume is refused unless ``force``.
    """
    if verify not in VERIFY_MODES:
        raise CampaignError(f"verify: unknown {verify!r}; allowed: {', '.join(VERIFY_MODES)}", field="verify")
    out = Path(out_dir).resolve()
    plans = expand(spec)
    by_id = {p.run_id: p for p in plans}
    if only is not None:
        wanted = list(only)
        unknown = [r for r in wanted if r not in by_id]
        if unknown:
            raise CampaignError(f"only: unknown run ids {', '.join(unknown)}; the sweep has {len(plans)} runs "
                             f"(see index.csv or --dry-run)", field="only")
        selected = [by_id[r] for r in wanted]
    else:
        selected = plans
    manifests: dict[str, dict[str, Any]] = {}
    for plan in plans:
        try:
            m = json.loads((run_dir_of(out, plan.run_id) / MANIFEST).read_text(encoding="utf-8"))
            if m.get("spec_sha256") == plan.spec_sha256:
                manifests[plan.run_id] = m
        except (OSError, ValueError):
            pass
    resumed: set[str] = set()
    todo: list[RunPlan] = []
    for plan in selected:
        if resume and verify_run(out, plan, verify) is not None:
            resumed.add(plan.run_id)
        else:
            manifests.pop(plan.run_id, None)
            todo.append(plan)
    disk = check_disk(out, todo, [by_id[r] for r in resumed], force=force)
    if on_disk is not None:
        on_disk(disk)
    (out / "runs").mkdir(parents=True, exist_ok=True)  # only now: a refused sweep writes nothing
    write_atomic(out / "sweep.yaml", spec.text.encode("utf-8"))
    write_atomic(out / "base_campaign.yaml", spec.base_text.encode("utf-8"))
    transfer = getattr(executor, "transfer", "shared")
    tasks = []
    for plan in todo:
        run_dir = run_dir_of(out, plan.run_id)
        if run_dir.exists():
            shutil.rmtree(run_dir)
        run_dir.mkdir(parents=True)
        (run_dir / CAMPAIGN_FILE).write_text(plan.campaign_text, encoding="utf-8")
        tasks.append(RunTask(run_id=plan.run_id, index=plan.index, campaign_text=plan.campaign_text,
                             run_dir=str(run_dir), mode=spec.mode, run_fn=run_fn, transfer=transfer,
                             report=spec.report, checksum=verify == "checksum", timeout_s=spec.timeout_s))
    counts = {"ok": 0, "failed": 0}
    sim_total = 0.0
    t0 = time.perf_counter()
    last_index = t0
    own_executor = executor is None
    if own_executor:
        executor = LocalPoolExecutor()

    def on_outcome(outcome: RunOutcome) -> None:
        nonlocal sim_total, last_index
        plan = by_id[outcome.run_id]
        run_dir = run_dir_of(out, plan.run_id)
        if outcome.files is not None:
            for rel, data in outcome.files.items():
                dest = run_dir / rel
                dest.parent.mkdir(parents=True, exist_ok=True)
                dest.write_bytes(data)
            outcome.files = None
            if outcome.status == "ok":
                digest, _, _ = bag_digest(run_dir / outcome.bag_relpath)
                if digest != outcome.bag_sha256:
                    outcome.status = "failed"
                    outcome.error = "bag transferred from the worker does not match its checksum"
        m = manifest_of(plan, outcome, out)
        write_atomic(run_dir / MANIFEST, json.dumps(m, indent=1, sort_keys=True).encode())
        manifests[plan.run_id] = m
        counts[outcome.status] = counts.get(outcome.status, 0) + 1
        if outcome.status == "ok" and math.isfinite(outcome.sim_s):
            sim_total += outcome.sim_s
        now = time.perf_counter()
        finished = counts["ok"] + counts["failed"]
        remaining = len(tasks) - finished
        eta = (now - t0) / finished * remaining if finished else float("nan")
        if progress is not None:
            progress(SweepProgress(total=len(selected), ok=counts["ok"], failed=counts["failed"],
                                   skipped=len(resumed), elapsed_s=now - t0, eta_s=eta, last=outcome))
        if now - last_index >= index_every_s:
            write_index(out, plans, manifests, resumed)
            last_index = now

    if progress is not None:
        progress(SweepProgress(total=len(selected), ok=0, failed=0, skipped=len(resumed), elapsed_s=0.0,
                               eta_s=float("nan")))
    try:
        if tasks:
            executor.run(tasks, on_outcome)
    finally:
        if own_executor:
            executor.close()
        wall = time.perf_counter() - t0
        pq_path, csv_path = write_index(out, plans, manifests, resumed)
        write_aggregate(out)
        summary = {"name": spec.name, "seed": spec.seed, "strategy": spec.strategy, "runs": len(plans),
                   "selected": len(selected), "ok": counts["ok"], "failed": counts["failed"],
                   "skipped": len(resumed), "wall_s": wall, "sim_s_total": sim_total,
                   "disk_estimate_bytes": disk.bytes_needed, "disk_free_bytes": disk.bytes_free,
                   "executor": getattr(executor, "describe", lambda: type(executor).__name__)()}
        write_atomic(out / "sweep.json", json.dumps(summary, indent=1).encode())
    return SweepResult(out_dir=out, total=len(selected), ok=counts["ok"], failed=counts["failed"],
                       skipped=len(resumed), wall_s=wall, sim_s_total=sim_total, index_parquet=pq_path,
                       index_csv=csv_path, manifests=manifests)
