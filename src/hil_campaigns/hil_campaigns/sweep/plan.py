"""Expansion of a sweep into :class:`RunPlan` s: pure and deterministic.

- grid = cartesian product in file order; random = ``samples`` points, point ``i`` drawn from its
  own generator keyed by ``SeedSequence(sweep_seed, spawn_key=(SAMPLE_KEY, i))`` so adding samples
  keeps the earlier ones. Each point is repeated ``replicates`` times.
- Run ids are content addressed: ``r`` + 10 hex digits of SHA-256 over the canonical JSON of the
  run's parameters and replicate index. Editing a grid therefore keeps the ids (and seeds, and the
  finished outputs) of the points that did not change.
- Each run's seed is derived and written into the campaign document (``seed_path``, default
  ``seed``): ``SeedSequence(sweep_seed, spawn_key=<4 words of SHA-256(run id)>)`` (policy
  ``per_run``) or of the replicate index only (policy ``common``: common random numbers across the
  parameter points). The expanded campaign replays alone with ``hil run`` to the identical bag.
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from hil_campaigns.campaign import parse_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep.files import CAMPAIGN_FILE
from hil_campaigns.sweep.paths import get_path, set_path
from hil_campaigns.sweep.spec import SweepSpec, plain
from hil_common.errors import HilError

__all__ = ["SAMPLE_KEY", "RunPlan", "canonical_json", "derive_seed", "expand", "validate_plan"]

SAMPLE_KEY = 0x5357  # spawn-key word of the parameter-sampling streams ("SW")


@dataclass(frozen=True)
class RunPlan:
    """One expanded run: its id, seed, parameters and the expanded campaign YAML."""

    index: int
    run_id: str
    replicate: int
    seed: int
    params: Mapping[str, Any]
    campaign_text: str
    labels: str
    n_faults: int

    @property
    def spec_sha256(self) -> str:
        return hashlib.sha256(self.campaign_text.encode("utf-8")).hexdigest()


def canonical_json(obj: Any) -> str:
    return json.dumps(plain(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=True, default=str)


def derive_seed(sweep_seed: int, key: str) -> int:
    """A 63-bit run seed: ``SeedSequence(sweep_seed, spawn_key=<4 words of SHA-256(key)>)``."""
    digest = hashlib.sha256(key.encode("utf-8")).digest()
    words = tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4))
    state = np.random.SeedSequence(int(sweep_seed), spawn_key=words).generate_state(1, dtype=np.uint64)
    return int(state[0]) >> 1


def _fault_labels(doc: Any) -> tuple[str, int]:
    """``target/quantity[axes]/layer/mode@onset+duration`` per fault of the document, ``;``-joined."""
    faults = doc.get("faults") if isinstance(doc, Mapping) else None
    if not isinstance(faults, list):
        return "", 0
    out = []
    for f in faults:
        if not isinstance(f, Mapping):
            continue
        target = f.get("target", f.get("sensor", "?"))
        quantity = str(f.get("quantity") or "-")
        if f.get("axes") not in (None, "", "xyz"):
            quantity += f"[{f['axes']}]"
        parts = [str(target), quantity, str(f.get("layer") or "measurement"), str(f.get("mode", "?"))]
        onset = f.get("onset_s", f.get("at", 0))
        duration = f.get("duration_s", f.get("for", 0))
        out.append(f"{'/'.join(parts)}@{onset}+{duration}")
    return ";".join(out), len(out)


def _points(spec: SweepSpec) -> list[dict[str, Any]]:
    if spec.strategy in ("grid", "boundary"):  # boundary: its current round's points, one linked axis
        axes = [p.grid_values() for p in spec.parameters]
        combos: list[list[tuple[Any, ...]]] = [[]]
        for axis in axes:
            combos = [c + [v] for c in combos for v in axis]
        points = []
        for combo in combos:
            pt: dict[str, Any] = {}
            for param, value in zip(spec.parameters, combo, strict=True):
                pt.update(zip(param.paths, value, strict=True))
            points.append(pt)
        return points
    points = []
    for i in range(spec.samples):
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(SAMPLE_KEY, i)))
        pt = {}
        for param in spec.parameters:
            pt.update(zip(param.paths, param.draw(rng), strict=True))
        points.append(pt)
    return points


def expand(spec: SweepSpec) -> list[RunPlan]:
    """Every run of the sweep, in order (points x replicates); pure and deterministic."""
    plans: list[RunPlan] = []
    seen: dict[str, int] = {}
    base = spec.base_doc()
    index = 0
    for point in _points(spec):
        for rep in range(spec.replicates):
            ident = {"params": point, "replicate": rep}
            if spec.strategy == "random":
                ident["sample"] = index // spec.replicates
            run_id = "r" + hashlib.sha256(canonical_json(ident).encode()).hexdigest()[:10]
            if run_id in seen:
                raise CampaignError(f"{spec.source}: parameters: runs {seen[run_id]} and {index} have the same "
                                 f"parameters {canonical_json(point)}; remove the duplicate value", field="parameters")
            seen[run_id] = index
            doc = copy.deepcopy(base)
            for path, value in point.items():
                set_path(doc, path, plain(value))
            if spec.seed_policy == "explicit":
                seed = get_path(doc, spec.seed_path)
                if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                    raise CampaignError(f"{spec.source}: parameters.{spec.seed_path}: seeds must be integers >= 0, "
                                     f"got {seed!r}", field="parameters")
            else:
                key = run_id if spec.seed_policy == "per_run" else f"replicate:{rep}"
                seed = derive_seed(spec.seed, key)
                set_path(doc, spec.seed_path, seed)
            header = (f"# expanded by `hil sweep` from {spec.base_path.name}: sweep {spec.name}, run {run_id}, "
                      f"seed {seed}\n# params: {canonical_json(point)}\n")
            text = header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, allow_unicode=True)
            labels, n_faults = _fault_labels(doc)
            plans.append(RunPlan(index=index, run_id=run_id, replicate=rep, seed=seed, params=dict(point),
                                 campaign_text=text, labels=labels, n_faults=n_faults))
            index += 1
    return plans


def validate_plan(plan: RunPlan) -> str:
    """'' when the expanded campaign passes the campaign loader, else its error message."""
    try:
        parse_campaign(plan.campaign_text, source=f"runs/{plan.run_id}/{CAMPAIGN_FILE}")
    except HilError as exc:
        return str(exc)
    return ""
