"""``export_dataset``: a finished sweep directory -> sensor tables, case index, splits and dataset card.

Case by case (:mod:`.cases`), each bag is read once (only the topics the tables use), each sensor
instance's rows are built (:func:`.columns.sensor_rows`) and appended to that instance's table
(:mod:`.sinks`), so memory holds one case at a time. The case index (``cases.<fmt>``) and the
dataset card (``dataset_card.md`` and ``dataset_card.json``, :mod:`.card`) are written last.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from hil_campaigns.bag import read_bag
from hil_campaigns.dataset.card import write_card
from hil_campaigns.dataset.cases import Case, assign_splits, case_table, read_cases
from hil_campaigns.dataset.columns import Column, sensor_columns, sensor_rows, unit_of
from hil_campaigns.dataset.sinks import Sinks, arrow_schema
from hil_campaigns.errors import CampaignError

__all__ = ["CASE_TABLE", "ExportResult", "export_dataset"]

CASE_TABLE = "cases"
_CASE_DESCRIPTIONS = {
    "case_id": "the case: the sweep's run id (content-addressed), the key of every sensor table's rows",
    "split": "train, validation or test",
    "fault_type": "<sensor kind>.<quantity or layer>.<mode> of each fault, '+'-joined; none: fault-free",
    "flight_status": "the flight task type (hover, climb, cruise, circle, waypoints, mission, ...)",
    "magnitude": "magnitude of the first fault (by onset), in the fault mode's unit; NaN: no fault",
    "onset_s": "onset of the first fault [s since the campaign start]; NaN: no fault",
    "seed": "the run's campaign seed",
    "outcome": "closed-loop outcome class (s.outcome: nominal, degraded, failsafe-landed, lost-control, "
               "crashed); open-loop for dut: none",
    "campaign": "the campaign name", "n_faults": "faults in the case", "fault_ids": "their ids, '+'-joined",
    "labels": "the sweep's fault label of the run (target/quantity/layer/mode@onset+duration; ...)",
    "sim_s": "simulated seconds of the run", "bag_path": "the bag, relative to the sweep directory",
    "replicate": "the sweep replicate",
}


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote: the files, rows per table, cases per split, bytes and wall seconds."""

    out: Path
    files: list[Path]
    rows: dict[str, int]
    splits: dict[str, int]
    skipped: int
    bytes: int
    wall_s: float


def _dtype(values: Sequence[Any]) -> str:
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present) and len(present) == len(values):
        return "bool"
    if present and len(present) == len(values) and all(isinstance(v, int) and not isinstance(v, bool)
                                                       for v in present):
        return "int64"
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return "float64"
    return "str"


def _case_columns(cols: dict[str, list[Any]]) -> tuple[list[Column], pa.Table]:
    specs: list[Column] = []
    arrays: dict[str, Any] = {}
    for name, values in cols.items():
        dtype = "int64" if name in ("seed", "n_faults") else _dtype(values)
        if name.startswith("p."):
            desc = f"swept parameter {name[2:]} (sweep file)"
        elif name.startswith("s."):
            desc = f"closed-loop run summary {name[2:]} (hil_campaigns.outcome.RunSummary)"
        else:
            desc = _CASE_DESCRIPTIONS.get(name, name)
        specs.append(Column(name, dtype, unit_of(name.split(".")[-1]), "", desc))
        if dtype == "float64":
            arrays[name] = pa.array([math.nan if v is None else float(v) for v in values], pa.float64())
        elif dtype == "str":
            arrays[name] = pa.array(["" if v is None else str(v) for v in values], pa.string()).dictionary_encode()
        else:
            arrays[name] = pa.array(values, pa.bool_() if dtype == "bool" else pa.int64())
    return specs, pa.table(arrays, schema=arrow_schema(specs))


def _sensor_table(columns: Sequence[Column], rows: dict[str, Any], case_id: str, split: str) -> pa.Table:
    n = int(rows["t_ns"].shape[0])
    arrays = []
    for c in columns:
        if c.name in ("case_id", "split"):
            value = case_id if c.name == "case_id" else split
            arrays.append(pa.DictionaryArray.from_arrays(pa.array(np.zeros(n, np.int32)), pa.array([value])))
        elif c.dtype == "str":
            codes, strings = rows[c.name]
            arrays.append(pa.DictionaryArray.from_arrays(pa.array(codes.astype(np.int32)), pa.array(strings)))
        else:
            arrays.append(pa.array(np.asarray(rows[c.name], dtype=c.dtype)))
    return pa.Table.from_arrays(arrays, schema=arrow_schema(columns))


def _topics(case: Case) -> list[str]:
    out = ["/hil/truth", "/hil/dut/estimate"]
    for name in case.campaign.sensors:
        out += [f"/hil/{name}/{sfx}" for sfx in ("label", "imu", "temperature", "mag", "pressure", "fix", "vel",
                                                   "status")]
    return out


def export_dataset(sweep_dir: str | Path, fmt: str = "parquet", out: str | Path | None = None, *,
                   fractions: Sequence[float] = (0.7, 0.15, 0.15), seed: int = 0,
                   progress: Callable[[int, int, str], None] | None = None) -> ExportResult:
    """Export the sweep in ``sweep_dir`` as ``fmt`` (parquet, hdf5, csv) into ``out`` (default
    ``<sweep_dir>/dataset-<fmt>``, which must not hold an export yet); ``progress(done, total, case_id)``."""
    t0 = time.perf_counter()
    sweep = Path(sweep_dir)
    dest = Path(out) if out is not None else sweep / f"dataset-{fmt}"
    cases, skipped = read_cases(sweep)
    if not cases:
        raise CampaignError(f"SWEEP_DIR: {sweep} has no finished run to export ({len(skipped)} runs not ok)",
                            field="sweep_dir")
    if dest.exists() and any(dest.iterdir()):
        raise CampaignError(f"--out: {dest} is not empty; choose a new directory", field="out")
    kinds: dict[str, str] = {}
    for c in cases:
        for name, spec in c.campaign.sensors.items():
            if kinds.setdefault(name, spec.kind) != spec.kind:
                raise CampaignError(f"sensor {name}: a {kinds[name]} in one case, a {spec.kind} in case {c.case_id}; "
                                    "one table per instance needs one kind", field="sensors")
    splits = assign_splits(cases, fractions, seed)
    dest.mkdir(parents=True, exist_ok=True)
    sinks = Sinks(dest, fmt)
    columns = {name: sensor_columns(kind) for name, kind in kinds.items()}
    try:
        for k, case in enumerate(cases):
            bag = read_bag(case.bag, topics=_topics(case))
            cache: dict[str, Any] = {}

            def table(topic: str, bag: Any = bag, cache: dict[str, Any] = cache) -> Any:
                if topic not in cache:
                    cache[topic] = bag.topics[topic].table() if topic in bag.topics else None
                return cache[topic]

            for name in case.campaign.sensors:
                rows = sensor_rows(bag, name, kinds[name], table)
                if rows is not None:
                    sinks.write(name, columns[name], _sensor_table(columns[name], rows, case.case_id,
                                                                   splits[case.case_id]))
            if progress:
                progress(k + 1, len(cases), case.case_id)
        case_specs, cases_tab = _case_columns(case_table(cases, splits))
        sinks.write(CASE_TABLE, case_specs, cases_tab)
    finally:
        sinks.close()
    tables = {name: columns[name] for name in sinks.rows if name != CASE_TABLE}
    tables[CASE_TABLE] = case_specs
    per_split = {s: sum(1 for v in splits.values() if v == s) for s in ("train", "validation", "test")}
    files = sinks.files()
    card = write_card(dest, sweep, fmt, tables, {n: kinds.get(n, "") for n in tables}, dict(sinks.rows), files,
                      cases, splits, fractions, seed, skipped)
    size = sum(p.stat().st_size for p in files)
    return ExportResult(dest, files + card, dict(sinks.rows), per_split, len(skipped), size,
                        time.perf_counter() - t0)
