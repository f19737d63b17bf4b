"""A run's manifest (``runs/<id>/run.json``): written by the caller as each run finishes, checked on resume.

A run is skipped on resume when its manifest says ``ok``, its expanded campaign is unchanged
(``spec_sha256``) and its bag verifies: files present, the message count in ``metadata.yaml`` and
the stored SHA-256 of the bag files, or their sizes with ``verify='quick'``. A closed-loop run's manifest
also holds ``run_summary``: the scalars of the bag's ``hil.run_summary`` (outcome class, stage times,
max errors), read by the worker next to the bag (``RunOutcome.run_summary``), so the index (``s.<key>``
columns) and the outcome table never need the bags where the manifests are.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep.files import CAMPAIGN_FILE, MANIFEST, bag_digest, message_count, run_dir_of
from hil_campaigns.sweep.plan import RunPlan
from hil_campaigns.sweep.spec import plain
from hil_campaigns.sweep.worker import RunOutcome, run_summary_of

__all__ = ["VERIFY_MODES", "manifest_of", "run_summary_of", "verify_run"]

VERIFY_MODES: tuple[str, ...] = ("checksum", "quick")


def verify_run(out: str | os.PathLike[str], plan: RunPlan, verify: str = "checksum") -> dict[str, Any] | None:
    """The stored manifest of ``plan`` when its outputs verify (else None)."""
    if verify not in VERIFY_MODES:
        raise CampaignError(f"verify: unknown {verify!r}; allowed: {', '.join(VERIFY_MODES)}", field="verify")
    out = Path(out)
    run_dir = run_dir_of(out, plan.run_id)
    try:
        manifest = json.loads((run_dir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if manifest.get("status") != "ok" or manifest.get("spec_sha256") != plan.spec_sha256:
        return None
    bag = out / manifest.get("bag_path", "\0")
    if not manifest.get("bag_path") or not bag.exists():
        return None
    if message_count(bag) != manifest.get("message_count", -2):
        return None
    if verify == "quick":
        files = sorted(p for p in bag.rglob("*") if p.is_file()) if bag.is_dir() else [bag]
        sizes = {(p.relative_to(bag).as_posix() if bag.is_dir() else p.name): p.stat().st_size for p in files}
        return manifest if sizes == manifest.get("bag_sizes") else None
    if not manifest.get("bag_sha256"):
        return None  # recorded by a quick sweep: no checksum to verify against
    digest, _, _ = bag_digest(bag)
    return manifest if digest == manifest.get("bag_sha256") else None


def manifest_of(plan: RunPlan, outcome: RunOutcome, out: Path) -> dict[str, Any]:
    run_dir = run_dir_of(out, plan.run_id)
    bag_path = (run_dir / outcome.bag_relpath).relative_to(out).as_posix() if outcome.bag_relpath else ""
    d = asdict(outcome)
    d.pop("files", None)
    summary = d.pop("run_summary", None)  # read on the worker, next to the bag
    if summary is None and bag_path and outcome.status == "ok" and (out / bag_path).exists():
        summary = run_summary_of(out / bag_path)  # an outcome of an older worker
    if summary is not None:
        d["run_summary"] = summary
    d.update(index=plan.index, replicate=plan.replicate, seed=plan.seed, params=plain(dict(plan.params)),
             labels=plan.labels, n_faults=plan.n_faults, spec_sha256=plan.spec_sha256, bag_path=bag_path,
             campaign_path=(run_dir / CAMPAIGN_FILE).relative_to(out).as_posix())
    return d
