"""The index of a sweep: one row per planned run in ``index.parquet`` and ``index.csv``.

Fixed leading columns (:data:`INDEX_COLUMNS`), then ``p.<path>`` per parameter, then ``m.<metric>``
per metric any run reported, then ``s.<key>`` per scalar of a closed-loop run's summary
(``s.outcome``, ``s.detection_delay_s``, ``s.time_to_failsafe_s``, ... from the bag's
``hil.run_summary``; empty for open-loop runs); each column made type-consistent so the tables load
in any tool.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hil_campaigns.sweep.files import CAMPAIGN_FILE, write_parquet_csv
from hil_campaigns.sweep.plan import RunPlan, canonical_json
from hil_campaigns.sweep.spec import plain

__all__ = ["INDEX_COLUMNS", "read_index", "write_index"]

# Fixed leading columns of the index table; then p.<path> parameters, labels, m.<metric> metrics.
INDEX_COLUMNS: tuple[str, ...] = (
    "index", "run_id", "replicate", "seed", "status", "error", "wall_s", "cpu_s", "sim_s", "bag_path",
    "message_count", "bag_sha256", "campaign_path", "labels", "n_faults", "worker", "resumed",
)


def _column(values: list[Any]) -> list[Any]:
    """Make one index column type-consistent (ints+floats -> float, any other mix -> str)."""
    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return values
    if kinds <= {int, float} and float in kinds:
        return [None if v is None else float(v) for v in values]
    if len(kinds) == 1 and kinds <= {int, float, str, bool}:
        return values
    return [None if v is None else (v if isinstance(v, str) else canonical_json(v)) for v in values]


def _index_rows(plans: Sequence[RunPlan], manifests: Mapping[str, Mapping[str, Any]],
                resumed: set[str]) -> dict[str, list[Any]]:
    paths: list[str] = []
    for plan in plans:
        for p in plan.params:
            if p not in paths:
                paths.append(p)
    metric_names: list[str] = []
    for m in manifests.values():
        for k in m.get("metrics", {}):
            if k not in metric_names:
                metric_names.append(k)
    summary_names: list[str] = []
    for m in manifests.values():
        for k in m.get("run_summary") or {}:
            if k not in summary_names:
                summary_names.append(k)
    cols: dict[str, list[Any]] = {c: [] for c in INDEX_COLUMNS}
    cols.update({f"p.{p}": [] for p in paths})
    cols.update({f"m.{k}": [] for k in metric_names})
    cols.update({f"s.{k}": [] for k in summary_names})
    for plan in plans:
        m = manifests.get(plan.run_id, {})
        row = {
            "index": plan.index, "run_id": plan.run_id, "replicate": plan.replicate, "seed": plan.seed,
            "status": m.get("status", "pending"), "error": m.get("error", ""),
            "wall_s": m.get("wall_s"), "cpu_s": m.get("cpu_s"), "sim_s": m.get("sim_s"),
            "bag_path": m.get("bag_path", ""),
            "message_count": m.get("message_count"), "bag_sha256": m.get("bag_sha256", ""),
            "campaign_path": f"runs/{plan.run_id}/{CAMPAIGN_FILE}", "labels": plan.labels,
            "n_faults": plan.n_faults, "worker": m.get("worker", ""), "resumed": plan.run_id in resumed,
        }
        for c in INDEX_COLUMNS:
            cols[c].append(row[c])
        for p in paths:
            cols[f"p.{p}"].append(plain(plan.params.get(p)))
        for k in metric_names:
            cols[f"m.{k}"].append(m.get("metrics", {}).get(k))
        for k in summary_names:
            cols[f"s.{k}"].append((m.get("run_summary") or {}).get(k))
    for key in list(cols):
        cols[key] = _column(cols[key])
        if key in ("wall_s", "cpu_s", "sim_s") or key.startswith("m.") or (
                key.startswith("s.") and all(v is None or isinstance(v, int | float) for v in cols[key])):
            cols[key] = [None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)
                         for v in cols[key]]
    return cols


def write_index(out: str | os.PathLike[str], plans: Sequence[RunPlan],
                manifests: Mapping[str, Mapping[str, Any]], resumed: set[str] | None = None) -> tuple[Path, Path]:
    """Write ``index.parquet`` and ``index.csv`` (one row per planned run) atomically."""
    import pyarrow as pa

    return write_parquet_csv(pa.table(_index_rows(plans, manifests, resumed or set())), Path(out), "index")


def read_index(out: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of ``index.parquet`` as dicts, in run order."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "index.parquet").to_pylist()
