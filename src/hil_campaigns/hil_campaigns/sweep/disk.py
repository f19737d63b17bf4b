"""The disk-space estimate a sweep makes before it starts (:func:`estimate_disk`, :func:`check_disk`).

Bytes a run's bag takes per simulated second, per record profile (the campaign's
``record.profile``, ``full`` when absent), times the planned sim seconds (each run's
``duration_s``) of the runs still to do. The rate comes from the sweep's own finished runs when it
has some (their bag sizes over their sim seconds: the measured figure of this very campaign), else
from :data:`BYTES_PER_SIM_S`, measured on this project's bags (an unknown profile counts as
``full``, the largest). :func:`check_disk` refuses with a ``CampaignError`` naming the numbers when
the estimate exceeds the free space of the output volume, unless ``force``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep.files import MANIFEST
from hil_campaigns.sweep.plan import RunPlan

__all__ = ["BYTES_PER_SIM_S", "DiskEstimate", "check_disk", "estimate_disk", "measured_rate"]

# Bag bytes per simulated second, MCAP, the default sensor set (imu 1 kHz, mag 100 Hz, baro 50 Hz,
# GNSS 5 Hz): `full` measured on the closed-loop default campaign (20.0 MB for 12 s, with the DUT
# topics; open loop 98 MB per minute), rounded up. Profiles not listed count as `full`.
BYTES_PER_SIM_S: Mapping[str, float] = {"full": 1.75e6}


@dataclass(frozen=True)
class DiskEstimate:
    """Planned bytes of the runs to do, and the free bytes of the output volume."""

    runs: int
    sim_s: float
    bytes_needed: float
    bytes_free: int
    rates: Mapping[str, float]  # profile -> bytes per sim second used
    source: str  # where the rates come from

    @property
    def fits(self) -> bool:
        return self.bytes_needed <= self.bytes_free

    def line(self) -> str:
        rates = ", ".join(f"{p} {r / 1e6:.2f} MB/sim-s" for p, r in sorted(self.rates.items()))
        return (f"{self.runs} runs x {self.sim_s:.0f} sim s in all need about {_gb(self.bytes_needed)} "
                f"({rates}, {self.source}); {_gb(self.bytes_free)} free")


def _gb(n: float) -> str:
    return f"{n / 1e9:.2f} GB" if n >= 1e8 else f"{n / 1e6:.1f} MB"


def _plan_profile(plan: RunPlan) -> tuple[str, float]:
    """(record profile, duration_s) of an expanded campaign."""
    doc = yaml.safe_load(plan.campaign_text)
    record = doc.get("record") if isinstance(doc, Mapping) else None
    profile = record.get("profile", "full") if isinstance(record, Mapping) else "full"
    duration = doc.get("duration_s", 0.0) if isinstance(doc, Mapping) else 0.0
    return str(profile), float(duration) if isinstance(duration, int | float) else 0.0


def measured_rate(out: Path, plans: Sequence[RunPlan]) -> dict[str, float]:
    """Bytes per sim second per profile over the finished (ok) runs of the sweep directory ``out``."""
    by_profile: dict[str, list[float]] = {}
    for plan in plans:
        try:
            m = json.loads((out / "runs" / plan.run_id / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        sim_s = m.get("sim_s")
        if m.get("status") != "ok" or not isinstance(sim_s, int | float) or not sim_s > 0:
            continue
        size = float(sum(m.get("bag_sizes", {}).values()))
        acc = by_profile.setdefault(_plan_profile(plan)[0], [0.0, 0.0])
        acc[0] += size
        acc[1] += float(sim_s)
    return {p: b / s for p, (b, s) in by_profile.items() if s > 0 and b > 0}


def estimate_disk(out: str | Path, todo: Sequence[RunPlan], finished: Sequence[RunPlan] = ()) -> DiskEstimate:
    """The estimate for the runs ``todo`` into ``out``; ``finished`` runs of the sweep lend their rate."""
    out = Path(out)
    measured = measured_rate(out, finished) if finished else {}
    sim_by_profile: dict[str, float] = {}
    for plan in todo:
        profile, duration = _plan_profile(plan)
        sim_by_profile[profile] = sim_by_profile.get(profile, 0.0) + duration
    rates: dict[str, float] = {}
    sources = set()
    for profile in sim_by_profile:
        if profile in measured:
            rates[profile] = measured[profile]
            sources.add("measured on this sweep's finished runs")
        else:
            rates[profile] = BYTES_PER_SIM_S.get(profile, BYTES_PER_SIM_S["full"])
            sources.add("the measured table of hil_campaigns.sweep.disk")
    needed = sum(rates[p] * s for p, s in sim_by_profile.items())
    probe = out
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    free = shutil.disk_usage(probe).free
    return DiskEstimate(runs=len(todo), sim_s=sum(sim_by_profile.values()), bytes_needed=needed, bytes_free=free,
                        rates=rates, source=" and ".join(sorted(sources)) or "no runs")


def check_disk(out: str | Path, todo: Sequence[RunPlan], finished: Sequence[RunPlan] = (), *,
               force: bool = False) -> DiskEstimate:
    """:func:`estimate_disk`, refused (``CampaignError`` on field ``disk``) when it does not fit, unless ``force``."""
    est = estimate_disk(out, todo, finished)
    if not est.fits and not force:
        raise CampaignError(f"disk: {Path(out)}: {est.line()}: not enough space; free some, run fewer runs "
                            "(--only), record a smaller profile, or pass --force", field="disk")
    return est
