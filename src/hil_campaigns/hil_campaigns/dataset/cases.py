"""The case index of an exported sweep and its train / validation / test split.

A case is one finished run of the sweep (``status`` ok, its bag present): its row in the sweep index
(:func:`hil_campaigns.sweep.index.read_index`; ``p.*`` parameters, ``s.*`` the closed-loop run
summary) and its expanded campaign (``runs/<id>/campaign.yaml``, read by the campaign loader), from
which come the fault type (``<sensor kind>.<quantity or layer>.<mode>`` per fault, ``+``-joined;
``none`` for a fault-free case), the flight status (the task type), the first fault's magnitude and
onset, and the campaign name.

The split is by case, never by sample: the cases are grouped by (fault type, flight status), each
group ordered by case id and shuffled with ``numpy.random.default_rng(seed)`` (the groups in sorted
order), and the i-th of a group's n cases goes to the first split whose cumulative fraction exceeds
``(i + u) / n``, ``u`` a uniform draw per group (systematic sampling): each split gets ``n * fraction``
of every group to within one case, and of the whole set in expectation even when the groups are small.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hil_campaigns.campaign import Campaign, parse_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep.index import read_index

__all__ = ["SPLITS", "Case", "assign_splits", "fault_type", "parse_fractions", "read_cases"]

SPLITS = ("train", "validation", "test")


@dataclass(frozen=True)
class Case:
    """One case: its index row, campaign and bag."""

    case_id: str
    row: Mapping[str, Any]
    campaign: Campaign
    bag: Path

    @property
    def fault_type(self) -> str:
        return fault_type(self.campaign)

    @property
    def flight_status(self) -> str:
        return str(self.campaign.task.get("type", ""))


def fault_type(c: Campaign) -> str:
    """``<sensor kind>.<quantity or layer>.<mode>`` of each fault of ``c``, ``+``-joined (sorted, unique);
    ``none`` when it has no fault."""
    kinds = c.targets
    names = sorted({f"{kinds.get(f.target, f.target)}.{f.quantity or f.layer}.{f.mode}" for f in c.faults})
    return "+".join(names) or "none"


def read_cases(sweep_dir: Path) -> tuple[list[Case], list[dict[str, Any]]]:
    """The exportable cases of a sweep directory (in index order) and the index rows left out (failed,
    pending, or without a bag), each with the reason in ``skip_reason``."""
    if not (sweep_dir / "index.parquet").is_file():
        raise CampaignError(f"SWEEP_DIR: {sweep_dir} has no index.parquet (not a sweep directory, or a sweep "
                            "that has not written its index yet)", field="sweep_dir")
    cases: list[Case] = []
    skipped: list[dict[str, Any]] = []
    for row in read_index(sweep_dir):
        bag = sweep_dir / str(row.get("bag_path") or "\0")
        if row.get("status") != "ok" or not row.get("bag_path") or not (bag / "metadata.yaml").is_file():
            skipped.append({**row, "skip_reason": f"status {row.get('status')!r}" if row.get("status") != "ok"
                            else "bag missing"})
            continue
        path = sweep_dir / str(row["campaign_path"])
        campaign = parse_campaign(path.read_text(encoding="utf-8"), source=str(path))
        cases.append(Case(str(row["run_id"]), row, campaign, bag))
    return cases, skipped


def parse_fractions(text: str) -> tuple[float, float, float]:
    """``--split 0.7,0.15,0.15`` -> fractions of train, validation, test (each >= 0, sum 1)."""
    try:
        parts = tuple(float(x) for x in text.split(","))
    except ValueError:
        parts = ()
    if len(parts) != 3 or any(not math.isfinite(p) or p < 0 for p in parts) or abs(sum(parts) - 1.0) > 1e-6:
        raise CampaignError(f"--split: {text!r}; allowed: three fractions >= 0 summing to 1 (train,validation,test), "
                            "e.g. 0.7,0.15,0.15", field="split")
    return parts  # type: ignore[return-value]


def assign_splits(cases: Sequence[Case], fractions: Sequence[float], seed: int) -> dict[str, str]:
    """case id -> split name (the module doc's rule)."""
    cum = np.cumsum(np.asarray(fractions, dtype=np.float64))
    cum[-1] = 1.0 + 1e-12
    groups: dict[tuple[str, str], list[str]] = {}
    for c in cases:
        groups.setdefault((c.fault_type, c.flight_status), []).append(c.case_id)
    rng = np.random.default_rng(seed)
    out: dict[str, str] = {}
    for key in sorted(groups):
        ids = sorted(groups[key])
        perm = rng.permutation(len(ids))
        u = float(rng.random())
        for i, j in enumerate(perm.tolist()):
            k = int(np.searchsorted(cum, (i + u) / len(ids), side="right"))
            out[ids[j]] = SPLITS[min(k, len(SPLITS) - 1)]
    return out


def case_table(cases: Sequence[Case], splits: Mapping[str, str]) -> dict[str, list[Any]]:
    """The case index columns: ``case_id, split, fault_type, flight_status, magnitude, onset_s, seed,
    outcome, campaign, n_faults, fault_ids``, then the sweep index's ``labels``, ``p.*`` and ``s.*``."""
    extra: list[str] = []
    for c in cases:
        for k in c.row:
            if (k.startswith(("p.", "s.")) or k in ("labels", "sim_s", "bag_path", "replicate")) and k not in extra:
                extra.append(k)
    cols: dict[str, list[Any]] = {k: [] for k in ("case_id", "split", "fault_type", "flight_status", "magnitude",
                                                  "onset_s", "seed", "outcome", "campaign", "n_faults", "fault_ids")}
    cols.update({k: [] for k in extra})
    for c in cases:
        first = min(c.campaign.faults, key=lambda f: f.onset_s) if c.campaign.faults else None
        cols["case_id"].append(c.case_id)
        cols["split"].append(splits[c.case_id])
        cols["fault_type"].append(c.fault_type)
        cols["flight_status"].append(c.flight_status)
        cols["magnitude"].append(float(first.magnitude) if first else math.nan)
        cols["onset_s"].append(float(first.onset_s) if first else math.nan)
        cols["seed"].append(int(c.row.get("seed", c.campaign.seed)))
        cols["outcome"].append(str(c.row.get("s.outcome") or ("open-loop" if not c.campaign.dut.closed_loop else "")))
        cols["campaign"].append(c.campaign.name)
        cols["n_faults"].append(len(c.campaign.faults))
        cols["fault_ids"].append("+".join(f.fault_id for f in c.campaign.faults))
        for k in extra:
            cols[k].append(c.row.get(k))
    return cols
