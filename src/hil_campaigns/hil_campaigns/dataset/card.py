"""The dataset card of an export: ``dataset_card.json`` (for tools) and ``dataset_card.md`` (for people).

Both say the same: every table and every column (type, unit, frame, meaning), how labels and the
truth / DUT channels are aligned to the samples, the split (fractions, seed, rule, cases per split),
what generated the data (the sweep file, its base campaign, the campaigns' names, the project version
and git commit) and which runs were left out and why.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from hil_campaigns.dataset.cases import Case
from hil_campaigns.dataset.columns import Column

__all__ = ["ALIGNMENT", "project_version", "write_card"]

ALIGNMENT = {
    "sensor channels": "the faulted topic's message with the sample's exact stamp (none: NaN, delivered False)",
    "labels": "the sample's hil_msgs/FaultLabel (hil_campaigns.labels.read_labels): fault_active, fault_id, fault_mode",
    "truth": "previous-in-time: the latest /hil/truth message at or before the sample time (truth_t_ns its stamp)",
    "dut": "previous-in-time: the latest /hil/dut/estimate at or before the sample time (dut_t_ns its stamp; "
           "-1 and NaN when there is none: open loop, or before the first estimate)",
}


def project_version() -> dict[str, Any]:
    """``{version, git_commit, git_dirty}`` of the installed hil_campaigns and the tree it runs from."""
    try:
        version = metadata.version("hil_campaigns")
    except metadata.PackageNotFoundError:
        version = ""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                                    capture_output=True, text=True, timeout=30, check=True).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        commit, dirty = "", False
    return {"version": version, "git_commit": commit, "git_dirty": dirty}


def _sweep_info(sweep: Path) -> dict[str, Any]:
    text = (sweep / "sweep.yaml").read_text(encoding="utf-8") if (sweep / "sweep.yaml").is_file() else ""
    try:
        doc = yaml.safe_load(text) if text else {}
    except yaml.YAMLError:
        doc = {}
    doc = doc if isinstance(doc, dict) else {}
    return {"dir": str(sweep.resolve()), "name": str(doc.get("name", "")), "base_campaign": str(doc.get("base", "")),
            "sweep_file": text}


def write_card(out: Path, sweep: Path, fmt: str, tables: Mapping[str, Sequence[Column]], kinds: Mapping[str, str],
               rows: Mapping[str, int], files: Sequence[Path], cases: Sequence[Case], splits: Mapping[str, str],
               fractions: Sequence[float], seed: int, skipped: Sequence[Mapping[str, Any]]) -> list[Path]:
    """Write ``dataset_card.json`` and ``dataset_card.md`` into ``out``; returns their paths."""
    per_split = {s: sum(1 for v in splits.values() if v == s) for s in ("train", "validation", "test")}
    strata: dict[str, dict[str, int]] = {}
    for c in cases:
        key = f"{c.fault_type} / {c.flight_status}"
        strata.setdefault(key, {"train": 0, "validation": 0, "test": 0})[splits[c.case_id]] += 1
    info = _sweep_info(sweep)
    card = {
        "dataset": info["name"] or sweep.name,
        "format": fmt,
        "files": [p.name for p in files],
        "tables": {name: {"kind": kinds.get(name, "") or ("case index" if name == "cases" else ""),
                          "rows": int(rows.get(name, 0)),
                          "columns": [{"name": c.name, "type": c.dtype, "unit": c.unit, "frame": c.frame,
                                       "description": c.description} for c in cols]}
                   for name, cols in tables.items()},
        "alignment": ALIGNMENT,
        "splits": {"fractions": dict(zip(("train", "validation", "test"), map(float, fractions), strict=True)),
                   "seed": int(seed), "by": "case", "stratified_by": ["fault_type", "flight_status"],
                   "cases": per_split, "strata": strata},
        "generated_by": {"sweep": {k: v for k, v in info.items()},
                         "campaigns": sorted({c.campaign.name for c in cases}),
                         "project": {"name": "hil-fault-lab", **project_version()},
                         "command": f"hil dataset export {sweep} --format {fmt}"},
        "cases": len(cases),
        "skipped": [{"run_id": str(r.get("run_id", "")), "reason": str(r.get("skip_reason", ""))} for r in skipped],
    }
    json_path, md_path = out / "dataset_card.json", out / "dataset_card.md"
    json_path.write_text(json.dumps(card, indent=1) + "\n", encoding="utf-8")
    md_path.write_text(_markdown(card), encoding="utf-8")
    return [json_path, md_path]


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _markdown(card: Mapping[str, Any]) -> str:
    gen = card["generated_by"]
    proj = gen["project"]
    sp = card["splits"]
    lines = [f"# Dataset card: {card['dataset']}", "",
             f"Exported from the sweep `{gen['sweep']['dir']}` (sweep `{gen['sweep']['name']}`, base campaign "
             f"`{gen['sweep']['base_campaign']}`; campaigns: {', '.join(gen['campaigns'])}) by hil-fault-lab "
             f"{proj['version']} at git commit `{proj['git_commit'] or 'unknown'}`"
             f"{' (with uncommitted changes)' if proj['git_dirty'] else ''}: `{gen['command']}`.", "",
             f"{card['cases']} cases; {len(card['skipped'])} runs left out (not finished or no bag). Format "
             f"{card['format']}: {', '.join(card['files'])}.", "",
             "## Splits", "",
             f"By case (no case in two splits), stratified by fault type and flight status, seed {sp['seed']}: "
             + ", ".join(f"{k} {v:g} ({sp['cases'][k]} cases)" for k, v in sp["fractions"].items()) + ".", "",
             "| fault type / flight status | train | validation | test |", "| --- | --- | --- | --- |"]
    lines += [f"| {_cell(k)} | {v['train']} | {v['validation']} | {v['test']} |" for k, v in sp["strata"].items()]
    lines += ["", "## Alignment", ""] + [f"- {k}: {v}" for k, v in card["alignment"].items()]
    for name, tab in card["tables"].items():
        lines += ["", f"## Table `{name}` ({tab['kind']}, {tab['rows']} rows)", "",
                  "| column | type | unit | frame | description |", "| --- | --- | --- | --- | --- |"]
        lines += [f"| `{c['name']}` | {c['type']} | {_cell(c['unit'])} | {_cell(c['frame'])} | {_cell(c['description'])} |"
                  for c in tab["columns"]]
    if gen["sweep"]["sweep_file"]:
        lines += ["", "## Sweep file", "", "```yaml", gen["sweep"]["sweep_file"].rstrip(), "```"]
    return "\n".join(lines) + "\n"
