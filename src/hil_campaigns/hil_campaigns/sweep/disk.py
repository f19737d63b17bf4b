"""The disk-space estimate a sweep makes before it starts (:func:`estimate_disk`, :func:`check_disk`).

Bytes a run's bag takes per simulated second, per record setting (the campaign's ``record``:
profile, truth rate, compression; ``full`` when absent), times the planned sim seconds (each run's
``duration_s``) of the runs still to do. The rate comes from the sweep's own finished runs when it
has some (their bag sizes over their sim seconds: the measured figure of this very campaign), else
from :data:`MB_PER_MIN`, measured on this project's bags (upper bounds where not measured). :func:`check_disk` refuses with a ``CampaignError`` naming the numbers when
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

__all__ = ["BYTES_PER_SIM_S", "MB_PER_MIN", "DiskEstimate", "check_disk", "estimate_disk", "measured_rate",
           "table_rate"]

# Bag sizes of the default campaign, 60 s closed loop (imu 1 kHz, mag 100 Hz, baro 50 Hz, GNSS 5 Hz),
# MB per minute, per (profile, truth, compression): the README's record-profile table
# (bench/bench_record_profiles.py). truth "step": every physics step; "100": 100 Hz, an upper bound
# for any lower rate. A cell not measured falls back to the same profile's every-step uncompressed
# size, an unknown profile to full's: upper bounds, which the sweep's finished runs then correct.
MB_PER_MIN: Mapping[tuple[str, str, str], float] = {
    ("full", "step", "none"): 101.9, ("full", "step", "zstd"): 31.0, ("full", "step", "lz4"): 42.3,
    ("dataset", "step", "none"): 63.5, ("dataset", "step", "zstd"): 24.0, ("dataset", "step", "lz4"): 29.5,
    ("dataset", "100", "none"): 39.5, ("dataset", "100", "zstd"): 8.2, ("dataset", "100", "lz4"): 11.3,
}
MARGIN = 1.05  # the table's bags are one campaign's; sensors at other rates write more or less
BYTES_PER_SIM_S: Mapping[str, float] = {
    "/".join(k): v * 1e6 / 60.0 * MARGIN for k, v in MB_PER_MIN.items()}  # "profile/truth/compression"


def table_rate(key: str) -> float:
    """Bytes per sim second of a ``profile/truth/compression`` key from :data:`BYTES_PER_SIM_S`."""
    profile, _, _ = key.split("/")
    fallback = f"{profile}/step/none" if f"{profile}/step/none" in BYTES_PER_SIM_S else "full/step/none"
    return BYTES_PER_SIM_S.get(key, BYTES_PER_SIM_S[fallback])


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
    """(``profile/truth/compression`` key, duration_s) of an expanded campaign."""
    doc = yaml.safe_load(plan.campaign_text)
    doc = doc if isinstance(doc, Mapping) else {}
    record = doc.get("record") if isinstance(doc.get("record"), Mapping) else {}
    truth_hz = record.get("truth_rate_hz") or 0.0
    truth = "100" if isinstance(truth_hz, int | float) and 0 < truth_hz <= 100.0 else "step"
    key = f"{record.get('profile', 'full')}/{truth}/{record.get('compression', 'none')}"
    duration = doc.get("duration_s", 0.0)
    return key, float(duration) if isinstance(duration, int | float) else 0.0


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
            rates[profile] = table_rate(profile)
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
