"""The per-sweep outcome table: ``aggregate.parquet`` + ``aggregate.csv``, from the index alone.

One row per (fault type, flight status, magnitude) case group of a sweep, read from ``index.parquet``
and ``base_campaign.yaml`` only (never the bags, so it works when the bags live on the workers or
were deleted):

- ``fault_type``: the first fault's ``target/quantity[axes]/mode`` (``target/layer/mode`` off the
  measurement layer) from the index's ``labels`` column, ``none`` for a fault-free run;
- ``flight_status``: the task type of the run (a swept ``task`` / ``task.type``, else the base
  campaign's), named as RflyMAD names its flight statuses: ``circle`` -> ``turn``, ``waypoints`` /
  ``mission`` -> ``mission``;
- ``magnitude``: the first swept ``...magnitude`` parameter, else the base campaign's first fault's.

Columns: ``runs``, ``ok``, ``failed``, one ``n_<outcome>`` per outcome class
(:data:`hil_campaigns.outcome.OUTCOMES`), ``n_detected`` (an estimator flag after the onset),
``n_failsafe``, ``n_loss_without_failsafe`` (lost control or crashed with no failsafe decision
before it: the cases a safety engineer looks for), then per metric of the run summary
(:data:`METRICS`) its ``<metric>.n`` (runs where the stage happened / the value exists),
``.mean``, ``.median``, ``.min``, ``.max`` over the ok runs of the group. Open-loop runs have no
outcome (``n_unknown``) and empty metrics.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hil_campaigns.outcome import OUTCOMES
from hil_campaigns.sweep.files import write_parquet_csv
from hil_campaigns.sweep.paths import parse_path

__all__ = ["AGGREGATE_KEYS", "METRICS", "STATUS_NAMES", "aggregate_rows", "case_keys", "fault_type_of",
           "flight_status_of", "write_aggregate"]

AGGREGATE_KEYS = ("fault_type", "flight_status", "magnitude")
METRICS = ("detection_delay_s", "time_to_failsafe_s", "time_to_loss_of_control_s", "max_pos_err_vs_twin_m",
           "max_att_err_vs_twin_deg", "max_est_pos_err_m", "max_est_att_err_deg")
# task type -> flight status (RflyMAD's names: hover, climb, descend, cruise/straight, turn/circle, waypoints)
STATUS_NAMES: Mapping[str, str] = {"circle": "turn", "waypoints": "mission", "mission": "mission"}
_LOSS = ("lost-control", "crashed")


def fault_type_of(labels: str | None) -> str:
    """``imu0/accel[x]/measurement/bias@5+0;...`` (the index's labels) -> ``imu0/accel[x]/bias``."""
    if not labels:
        return "none"
    first = labels.split(";")[0].split("@")[0]
    parts = first.split("/")
    if len(parts) != 4:
        return first
    target, quantity, layer, mode = parts
    return f"{target}/{quantity}/{mode}" if layer == "measurement" else f"{target}/{layer}/{mode}"


def _task_type(value: Any) -> str | None:
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except ValueError:
            return value or None
    if isinstance(value, Mapping):
        t = value.get("type")
        return str(t) if t is not None else None
    return None


def flight_status_of(row: Mapping[str, Any], base_task_type: str | None) -> str:
    """The flight status of one index row (see the module doc)."""
    t = None
    if "p.task" in row:
        t = _task_type(row["p.task"])
    elif row.get("p.task.type") is not None:
        t = str(row["p.task.type"])
    t = t or base_task_type or "?"
    return STATUS_NAMES.get(t, t)


def _magnitude_column(columns: Sequence[str]) -> str | None:
    for c in columns:
        if not c.startswith("p."):
            continue
        try:
            tokens = parse_path(c[2:])
        except Exception:  # noqa: BLE001 - a column that is not a path has no magnitude
            continue
        if tokens and tokens[-1][-1] == "magnitude":
            return c
    return None


def _base_info(sweep_dir: Path) -> tuple[str | None, float | None]:
    """(task type, first fault's magnitude) of the sweep's ``base_campaign.yaml`` (None when absent)."""
    try:
        doc = yaml.safe_load((sweep_dir / "base_campaign.yaml").read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return None, None
    if not isinstance(doc, Mapping):
        return None, None
    task = _task_type(doc.get("task"))
    faults = doc.get("faults")
    mag = None
    if isinstance(faults, list) and faults and isinstance(faults[0], Mapping):
        m = faults[0].get("magnitude")
        mag = float(m) if isinstance(m, int | float) and not isinstance(m, bool) else None
    return task, mag


def case_keys(rows: Sequence[Mapping[str, Any]], base_task_type: str | None = None,
              base_magnitude: float | None = None) -> list[tuple[str, str, float]]:
    """``(fault_type, flight_status, magnitude)`` of each index row (magnitude NaN when unknown)."""
    mag_col = _magnitude_column(list(rows[0]) if rows else [])
    out = []
    for r in rows:
        mag = r.get(mag_col) if mag_col else base_magnitude
        mag_f = float(mag) if isinstance(mag, int | float) and not isinstance(mag, bool) else math.nan
        out.append((fault_type_of(r.get("labels")), flight_status_of(r, base_task_type), mag_f))
    return out


def _num(v: Any) -> float | None:
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(float(v)):
        return float(v)
    return None


def aggregate_rows(rows: Sequence[Mapping[str, Any]], base_task_type: str | None = None,
                   base_magnitude: float | None = None) -> list[dict[str, Any]]:
    """The aggregate table (module doc) of index rows (``read_index``), sorted by its keys."""
    keys = case_keys(rows, base_task_type, base_magnitude)
    groups: dict[tuple[str, str, float], list[Mapping[str, Any]]] = {}
    for k, r in zip(keys, rows, strict=True):
        groups.setdefault(k, []).append(r)
    out = []
    for k in sorted(groups, key=lambda k: (k[0], k[1], -math.inf if math.isnan(k[2]) else k[2])):
        items = groups[k]
        ok = [r for r in items if r.get("status") == "ok"]
        row: dict[str, Any] = dict(zip(AGGREGATE_KEYS, k, strict=True))
        row.update(runs=len(items), ok=len(ok), failed=sum(r.get("status") == "failed" for r in items))
        outcomes = [r.get("s.outcome") for r in ok]
        for o in OUTCOMES:
            row[f"n_{o}"] = sum(x == o for x in outcomes)
        row["n_unknown"] = sum(x not in OUTCOMES for x in outcomes)
        row["n_detected"] = sum(_num(r.get("s.detection_delay_s")) is not None for r in ok)
        row["n_failsafe"] = sum(_num(r.get("s.time_to_failsafe_s")) is not None for r in ok)
        row["n_loss_without_failsafe"] = sum(
            r.get("s.outcome") in _LOSS and not (
                _num(r.get("s.time_to_failsafe_s")) is not None
                and _num(r.get("s.time_to_loss_of_control_s")) is not None
                and r["s.time_to_failsafe_s"] <= r["s.time_to_loss_of_control_s"]) for r in ok)
        for m in METRICS:
            vals = np.array([v for r in ok if (v := _num(r.get(f"s.{m}"))) is not None], dtype=np.float64)
            row[f"{m}.n"] = int(vals.size)
            for stat, fn in (("mean", np.mean), ("median", np.median), ("min", np.min), ("max", np.max)):
                row[f"{m}.{stat}"] = float(fn(vals)) if vals.size else None
        out.append(row)
    return out


def write_aggregate(sweep_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str] | None = None
                    ) -> tuple[Path, Path, list[dict[str, Any]]]:
    """Write ``aggregate.parquet`` / ``aggregate.csv`` of a sweep directory (into ``out_dir``, default
    the sweep directory) from its index; returns the paths and the rows."""
    import pyarrow as pa

    from hil_campaigns.sweep.index import read_index

    sweep_dir = Path(sweep_dir)
    out = Path(out_dir) if out_dir is not None else sweep_dir
    out.mkdir(parents=True, exist_ok=True)
    task, mag = _base_info(sweep_dir)
    rows = aggregate_rows(read_index(sweep_dir), task, mag)
    names = list(rows[0]) if rows else list(AGGREGATE_KEYS)
    cols: dict[str, list[Any]] = {n: [r[n] for r in rows] for n in names}
    schema = pa.schema([(n, pa.string() if n in ("fault_type", "flight_status") else
                         pa.float64() if n == "magnitude" or ("." in n and not n.endswith(".n")) else pa.int64())
                        for n in names])
    pq_path, csv_path = write_parquet_csv(pa.table(cols, schema=schema), out, "aggregate")
    return pq_path, csv_path, rows
