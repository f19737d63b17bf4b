"""Campaign sweeps: one base campaign expanded over a grid or a seeded random sample of parameters.

One module per concern, bottom up (each imports only those above it in this list):

- :mod:`~hil_campaigns.sweep.paths`: dotted paths into a campaign document
  (``faults.0.magnitude``, ``faults[id=f1].onset_s``).
- :mod:`~hil_campaigns.sweep.spec`: the sweep file, read with ``hil_common.config.Doc`` and
  validated into a :class:`SweepSpec` (errors name the file, the line and the field).
- :mod:`~hil_campaigns.sweep.plan`: :func:`expand`, pure and deterministic: content-addressed run
  ids, derived seeds, one expanded campaign per :class:`RunPlan` that replays alone with ``hil run``.
- :mod:`~hil_campaigns.sweep.files`, :mod:`~hil_campaigns.sweep.deadline`: the sweep directory's
  files and bag digests; the per-run wall-clock limit.
- :mod:`~hil_campaigns.sweep.worker`: :func:`execute_run` of one :class:`RunTask` on a worker; any
  exception becomes a failed :class:`RunOutcome`, so one bad run never stops the sweep.
- :mod:`~hil_campaigns.sweep.executors`: serial, local process pool, Dask.
- :mod:`~hil_campaigns.sweep.manifest`, :mod:`~hil_campaigns.sweep.index`: each run's ``run.json``
  and its verification on resume; ``index.parquet`` + ``index.csv``.
- :mod:`~hil_campaigns.sweep.driver`: :func:`run_sweep`; only the calling process writes manifests
  and the index.

This module only re-exports the public names.
"""

from __future__ import annotations

from hil_campaigns.sweep.deadline import RunTimeout
from hil_campaigns.sweep.driver import SweepProgress, SweepResult, run_sweep
from hil_campaigns.sweep.files import bag_digest
from hil_campaigns.sweep.index import INDEX_COLUMNS, read_index, write_index
from hil_campaigns.sweep.manifest import VERIFY_MODES, verify_run
from hil_campaigns.sweep.paths import get_path, parse_path, set_path
from hil_campaigns.sweep.plan import RunPlan, derive_seed, expand, validate_plan
from hil_campaigns.sweep.spec import SEED_POLICIES, STRATEGIES, Param, SweepSpec, load_sweep, load_sweep_text
from hil_campaigns.sweep.worker import DEFAULT_RUN_FN, RunOutcome, RunTask, execute_run, resolve_run_fn

__all__ = [
    "DEFAULT_RUN_FN",
    "INDEX_COLUMNS",
    "STRATEGIES",
    "SEED_POLICIES",
    "VERIFY_MODES",
    "Param",
    "RunOutcome",
    "RunPlan",
    "RunTask",
    "RunTimeout",
    "SweepProgress",
    "SweepResult",
    "SweepSpec",
    "bag_digest",
    "derive_seed",
    "execute_run",
    "expand",
    "get_path",
    "load_sweep",
    "load_sweep_text",
    "parse_path",
    "read_index",
    "resolve_run_fn",
    "run_sweep",
    "set_path",
    "validate_plan",
    "verify_run",
    "write_index",
]
