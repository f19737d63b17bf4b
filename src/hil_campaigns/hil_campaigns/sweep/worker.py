"""One run of a sweep, on the worker side: :func:`execute_run` of a picklable :class:`RunTask`.

An executor (:mod:`~hil_campaigns.sweep.executors`) hands tasks to workers; a worker calls the run
function (default ``hil_campaigns.runner.run_campaign``, or any ``module:function`` /
``/path/file.py:function``) under the sweep's ``timeout_s`` and returns a :class:`RunOutcome`: the
bag's digest, the result's numeric fields as metrics (plus the report's per-fault figures with
``report: true``) and a closed-loop bag's run summary (read here, so the caller needs no bag). Any exception becomes a failed outcome, so one bad run never stops the sweep.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import shutil
import socket
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hil_campaigns.bag.metadata import bag_custom_data
from hil_campaigns.campaign import parse_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.outcome import parse_run_summary
from hil_campaigns.report import fault_rows, load_run
from hil_campaigns.sweep.deadline import deadline
from hil_campaigns.sweep.files import CAMPAIGN_FILE, bag_digest

__all__ = ["DEFAULT_RUN_FN", "REPORT_FIELDS", "RunOutcome", "RunTask", "execute_run", "resolve_run_fn",
           "run_summary_of"]

_RUNNER = "hil_campaigns.runner:run_campaign"
DEFAULT_RUN_FN = _RUNNER
REPORT_FIELDS = ("labelled_samples", "peak_deviation", "detected", "detection_delay_s", "false_alarms")


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run (picklable; ``run_fn`` is a ``module:function`` or
    ``/path/file.py:function`` reference, or a picklable callable)."""

    run_id: str
    index: int
    campaign_text: str
    run_dir: str
    mode: str = "offline"
    run_fn: str | Callable[..., Any] = DEFAULT_RUN_FN
    transfer: str = "shared"  # shared: write in run_dir; gather: write in a worker temp dir, return files
    report: bool = False      # add the report's per-fault figures (hil_campaigns.report.fault_rows) as metrics
    checksum: bool = True     # SHA-256 of the bag (False with verify='quick': sizes and count only)
    timeout_s: float = 0.0    # the run fails with RunTimeout after this many wall seconds (0: no limit)


@dataclass
class RunOutcome:
    """What a worker returns for one run. ``bag_relpath`` is relative to the run directory."""

    run_id: str
    status: str
    error: str = ""
    traceback: str = ""
    wall_s: float = 0.0
    cpu_s: float = 0.0
    sim_s: float = float("nan")
    bag_relpath: str = ""
    message_count: int = -1
    bag_sha256: str = ""
    bag_sizes: dict[str, int] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    run_summary: dict[str, Any] | None = None  # the scalars of a closed-loop bag's hil.run_summary
    worker: str = ""
    files: dict[str, bytes] | None = None


_FN_CACHE: dict[str, Callable[..., Any]] = {}


def resolve_run_fn(ref: str | Callable[..., Any]) -> Callable[..., Any]:
    """``module:function`` or ``/path/to/file.py:function`` (loaded once per process) or a callable."""
    if callable(ref):
        return ref
    if ref in _FN_CACHE:
        return _FN_CACHE[ref]
    mod_name, sep, fn_name = ref.rpartition(":")
    if not sep or not mod_name or not fn_name:
        raise CampaignError(f"run function {ref!r}: use module:function or /path/file.py:function", field="run_fn")
    if mod_name.endswith(".py"):
        unique = "_hil_sweep_runfn_" + hashlib.sha256(mod_name.encode()).hexdigest()[:12]
        module = sys.modules.get(unique)
        if module is None:
            spec = importlib.util.spec_from_file_location(unique, mod_name)
            if spec is None or spec.loader is None:
                raise CampaignError(f"run function {ref!r}: cannot load {mod_name}", field="run_fn")
            module = importlib.util.module_from_spec(spec)
            sys.modules[unique] = module
            spec.loader.exec_module(module)
    else:
        module = importlib.import_module(mod_name)
    fn = getattr(module, fn_name, None)
    if not callable(fn):
        raise CampaignError(f"run function {ref!r}: {mod_name} has no function {fn_name}", field="run_fn")
    _FN_CACHE[ref] = fn
    return fn


def _result_bag(result: Any, out_dir: Path) -> Path:
    for attr in ("bag_path", "bag", "path"):
        value = result.get(attr) if isinstance(result, Mapping) else getattr(result, attr, None)
        if isinstance(value, str | os.PathLike) and str(value):
            p = Path(value)
            return p if p.is_absolute() else (out_dir / p if (out_dir / p).exists() else p.resolve())
    last = out_dir / "LAST_BAG"
    if last.is_file():
        return Path(last.read_text(encoding="utf-8").strip())
    bags = sorted(m.parent for m in out_dir.rglob("metadata.yaml"))
    if len(bags) == 1:
        return bags[0]
    raise CampaignError(f"run function result names no bag and {out_dir} holds {len(bags)} bags", field="bag_path")


def _result_metrics(result: Any) -> dict[str, float]:
    """Numeric fields of the run result (dataclass, mapping or object), nested mappings flattened."""
    if is_dataclass(result) and not isinstance(result, type):
        items: Iterable[tuple[str, Any]] = ((f.name, getattr(result, f.name)) for f in fields(result))
    elif isinstance(result, Mapping):
        items = result.items()
    else:
        items = ((k, v) for k, v in vars(result).items() if not k.startswith("_")) if hasattr(result, "__dict__") else ()
    out: dict[str, float] = {}

    def put(prefix: str, value: Any) -> None:
        if isinstance(value, bool):
            out[prefix] = float(value)
        elif isinstance(value, int | float | np.integer | np.floating):
            out[prefix] = float(value)
        elif isinstance(value, Mapping) and len(out) < 500:
            for k, v in value.items():
                put(f"{prefix}.{k}", v)

    for k, v in items:
        put(str(k), v)
    return out


def run_summary_of(bag: Path) -> dict[str, Any] | None:
    """The scalars of a closed-loop bag's ``hil.run_summary`` (outcome class, stage times, errors; the
    event lists left out), None for an open-loop bag or one without readable metadata."""
    try:
        data = parse_run_summary(bag_custom_data(bag))
    except (OSError, ValueError, KeyError, TypeError):  # no metadata.yaml (CampaignError) or unreadable
        return None
    if data is None:
        return None
    return {k: v for k, v in data.items() if isinstance(v, str | int | float | type(None)) and not isinstance(v, bool)}


def _report_metrics(bag: Path) -> dict[str, float]:
    """``fault.<fault_id>.<field>`` per fault from the report's summary table (peak deviation of
    faulted vs clean, detection by the residual check and its delay, false alarms, labelled samples)."""
    out: dict[str, float] = {}
    for row in fault_rows(load_run(bag)):
        for name in REPORT_FIELDS:
            out[f"fault.{row.fault_id}.{name}"] = float(getattr(row, name))
    return out


def execute_run(task: RunTask) -> RunOutcome:
    """Run one expanded campaign; never raises for a failure of the run itself."""
    t0, c0 = time.perf_counter(), time.process_time()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    gather = task.transfer == "gather"
    work = Path(tempfile.mkdtemp(prefix=f"hil-sweep-{task.run_id}-")) if gather else Path(task.run_dir)
    outcome = RunOutcome(run_id=task.run_id, status="failed", worker=worker)
    try:
        work.mkdir(parents=True, exist_ok=True)
        campaign = work / CAMPAIGN_FILE
        if not campaign.is_file() or campaign.read_text(encoding="utf-8") != task.campaign_text:
            campaign.write_text(task.campaign_text, encoding="utf-8")
        out_dir = work / "out"
        if out_dir.exists():
            shutil.rmtree(out_dir)
        out_dir.mkdir()
        fn = resolve_run_fn(task.run_fn)
        arg: Any = campaign
        if task.run_fn == _RUNNER:
            # The runner records the campaign's source path in the bag metadata; name it relative to
            # the run directory so a run's bag bytes do not depend on where the worker wrote it.
            arg = parse_campaign(task.campaign_text, source=CAMPAIGN_FILE)
        with deadline(task.timeout_s):
            result = fn(arg, out_dir, mode=task.mode)
        bag = _result_bag(result, out_dir)
        if not bag.exists():
            raise CampaignError(f"the run reported bag {bag}, which does not exist", field="bag_path")
        outcome.bag_sha256, outcome.bag_sizes, outcome.message_count = bag_digest(
            bag, checksum=task.checksum or gather)  # gather: the caller re-checks the transferred bytes
        outcome.metrics = _result_metrics(result)
        outcome.run_summary = run_summary_of(bag)  # here, next to the bag: the caller may never see it
        try:
            outcome.bag_relpath = bag.resolve().relative_to(work.resolve()).as_posix()
        except ValueError:
            raise CampaignError(f"the run wrote its bag outside its directory: {bag}", field="bag_path") from None
        for name in ("sim_s", "duration_s", "sim_duration_s"):
            if name in outcome.metrics:
                outcome.sim_s = outcome.metrics[name]
                break
        if outcome.message_count < 0 and "messages" in outcome.metrics:
            outcome.message_count = int(outcome.metrics["messages"])
        if task.report:
            try:
                outcome.metrics.update(_report_metrics(bag))
            except Exception as exc:  # the bag is good; say why its figures are missing
                outcome.error = f"report metrics: {type(exc).__name__}: {exc}"[:2000]
        if gather:
            outcome.files = {p.relative_to(work).as_posix(): p.read_bytes()
                             for p in sorted(out_dir.rglob("*")) if p.is_file()}
        outcome.status = "ok"
    except Exception as exc:  # a run's failure is data, not a crash of the sweep
        outcome.status = "failed"
        outcome.error = f"{type(exc).__name__}: {exc}".strip()[:2000]
        outcome.traceback = traceback.format_exc()[-8000:]
    finally:
        outcome.wall_s = time.perf_counter() - t0
        outcome.cpu_s = time.process_time() - c0
        if gather:
            shutil.rmtree(work, ignore_errors=True)
    return outcome
