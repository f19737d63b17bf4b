"""Boundary search (``strategy: boundary``): where a fault's outcome changes class, by bisection.

For one fault kind, the search finds the magnitude (at each onset of ``boundary.onset``, optionally)
at which a closed-loop run's outcome moves between the classes (:data:`LEVELS`): ``absorbed``
(nominal), ``degraded``, ``failsafe`` (a failsafe decision of the DUT: ``failsafe-landed``, or any
run whose summary has a time to failsafe) and ``crash`` (``lost-control`` / ``crashed``).

1. Round 0 runs ``boundary.initial`` evenly spaced magnitudes over ``boundary.range`` (geometric
   with ``scale: log``) at every onset.
2. Each later round sorts the finished points of every onset by magnitude and adds the midpoint
   of every neighbouring pair whose classes differ and that is wider than ``boundary.tolerance``
   (no monotonicity assumed: every change is refined, in either direction).
3. It stops when no bracket is left to refine or ``boundary.max_runs`` is reached.

Every round is an ordinary sweep: the spec with one linked ``values`` axis holding all the points so
far, run by :func:`~hil_campaigns.sweep.driver.run_sweep` into the same directory. Run ids are
content addressed, so the points of earlier rounds are resumed, not re-run, and a restarted search
(after Ctrl-C or a crash) replays the rounds from the finished runs at no cost. The index holds
every evaluated point like any sweep. With replicates, a point's class is the most severe over its
replicates (a safety view: one crash in the seeds counts).

Writes ``boundary.csv`` / ``boundary.json`` (one row per bracket: onset, the classes either side,
magnitude lo/hi, the estimate = midpoint) and ``boundary.png`` (matplotlib, Agg).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep.driver import SweepProgress, SweepResult, run_sweep
from hil_campaigns.sweep.files import write_atomic
from hil_campaigns.sweep.index import read_index
from hil_campaigns.sweep.spec import BoundarySpec, Param, SweepSpec
from hil_campaigns.sweep.worker import DEFAULT_RUN_FN

__all__ = ["LEVELS", "Bracket", "BoundaryResult", "brackets", "level_of", "next_points", "plot_boundary",
           "run_boundary"]

LEVELS = ("absorbed", "degraded", "failsafe", "crash")


def level_of(row: Mapping[str, Any]) -> int | None:
    """The class index (into :data:`LEVELS`) of one index row; None for a failed run or no summary."""
    if row.get("status") != "ok":
        return None
    outcome = row.get("s.outcome")
    if outcome in ("lost-control", "crashed"):
        return 3
    ttf = row.get("s.time_to_failsafe_s")
    if outcome == "failsafe-landed" or (isinstance(ttf, int | float) and math.isfinite(ttf)):
        return 2
    if outcome == "degraded":
        return 1
    if outcome == "nominal":
        return 0
    return None


@dataclass(frozen=True)
class Bracket:
    """Two neighbouring magnitudes at one onset whose classes differ."""

    onset_s: float | None
    lo: float
    hi: float
    level_lo: int
    level_hi: int

    @property
    def estimate(self) -> float:
        return 0.5 * (self.lo + self.hi)

    def row(self) -> dict[str, Any]:
        return {"onset_s": self.onset_s, "magnitude_lo": self.lo, "magnitude_hi": self.hi,
                "estimate": self.estimate, "width": self.hi - self.lo,
                "class_lo": LEVELS[self.level_lo], "class_hi": LEVELS[self.level_hi]}


def _points_by_onset(b: BoundarySpec, rows: Sequence[Mapping[str, Any]]) -> dict[float | None, dict[float, int]]:
    """onset -> {magnitude: most severe class over its replicates} of the finished rows."""
    out: dict[float | None, dict[float, int]] = {}
    for r in rows:
        lv = level_of(r)
        mag = r.get(f"p.{b.path}")
        if lv is None or not isinstance(mag, int | float):
            continue
        onset = float(r[f"p.{b.onset_path}"]) if b.onset_path else None
        pts = out.setdefault(onset, {})
        pts[float(mag)] = max(lv, pts.get(float(mag), -1))
    return out


def brackets(b: BoundarySpec, rows: Sequence[Mapping[str, Any]]) -> list[Bracket]:
    """Every neighbouring pair of finished points with different classes, per onset."""
    out = []
    for onset, pts in sorted(_points_by_onset(b, rows).items(), key=lambda kv: -math.inf if kv[0] is None else kv[0]):
        mags = sorted(pts)
        for a, c in zip(mags, mags[1:], strict=False):
            if pts[a] != pts[c]:
                out.append(Bracket(onset, a, c, pts[a], pts[c]))
    return out


def _mid(b: BoundarySpec, lo: float, hi: float) -> float:
    m = math.sqrt(lo * hi) if b.scale == "log" else 0.5 * (lo + hi)
    return float(f"{m:.12g}")


def next_points(b: BoundarySpec, rows: Sequence[Mapping[str, Any]]) -> list[tuple[float, float | None]]:
    """The (magnitude, onset) midpoints of the brackets still wider than the tolerance."""
    new = []
    for br in brackets(b, rows):
        if br.hi - br.lo > b.tolerance:
            m = _mid(b, br.lo, br.hi)
            if br.lo < m < br.hi:
                new.append((m, br.onset_s))
    return new


def _round_spec(spec: SweepSpec, points: Sequence[tuple[float, float | None]]) -> SweepSpec:
    b = spec.boundary
    assert b is not None
    args: tuple[Any, ...] = tuple(m for m, _ in points) if b.onset_path is None else tuple(points)
    return dataclasses.replace(spec, parameters=spec.parameters[:-1] + (Param(paths=b.paths, kind="values", args=args),))


@dataclass(frozen=True)
class BoundaryResult:
    """The search's brackets, the rounds it took, the runs it evaluated and its last sweep result."""

    brackets: tuple[Bracket, ...]
    rounds: int
    points: int
    runs_executed: int
    sweep: SweepResult
    written: tuple[Path, ...]
    stopped_by_budget: bool
    failed: int = 0  # evaluated points whose run failed (left out of the brackets)


def run_boundary(spec: SweepSpec, out_dir: str | os.PathLike[str], executor: Any = None, *,
                 run_fn: str | Callable[..., Any] = DEFAULT_RUN_FN, resume: bool = True, verify: str = "checksum",
                 progress: Callable[[SweepProgress], None] | None = None, force: bool = False,
                 on_round: Callable[[int, int, int], None] | None = None, plots: bool = True) -> BoundaryResult:
    """Run the boundary search of ``spec`` (module doc) into ``out_dir``; ``on_round(round, new points,
    total points)`` is told as each round starts."""
    b = spec.boundary
    if b is None:
        raise CampaignError(f"{spec.source}: strategy: {spec.strategy}: not a boundary search", field="strategy")
    out = Path(out_dir)
    points: list[tuple[float, float | None]] = [
        (a, None) if b.onset_path is None else (a[0], a[1]) for a in spec.parameters[-1].args]
    executed = 0
    budget_hit = False
    round_no = 0
    new = list(points)
    while True:
        if on_round is not None:
            on_round(round_no, len(new), len(points))
        result = run_sweep(_round_spec(spec, points), out, executor, run_fn=run_fn, resume=resume or round_no > 0,
                           verify=verify if round_no == 0 else "quick", progress=progress, force=force)
        executed += result.ok + result.failed
        rows = read_index(out)
        new = [p for p in next_points(b, rows) if p not in points]
        if not new:
            break
        room = b.max_runs - len(points) * spec.replicates
        if room < len(new) * spec.replicates:
            new = new[: max(room // spec.replicates, 0)]
            budget_hit = True
            if not new:
                break
        points += new
        round_no += 1
    found = tuple(brackets(b, rows))
    written = write_boundary(out, spec, found, rows, plots=plots)
    return BoundaryResult(brackets=found, rounds=round_no + 1, points=len(points), runs_executed=executed,
                          sweep=result, written=written, stopped_by_budget=budget_hit,
                          failed=sum(r.get("status") == "failed" for r in rows))


def write_boundary(out: Path, spec: SweepSpec, found: Sequence[Bracket], rows: Sequence[Mapping[str, Any]], *,
                   plots: bool = True) -> tuple[Path, ...]:
    """``boundary.csv`` / ``boundary.json`` (and ``boundary.png``) of a finished search."""
    import csv
    import io

    b = spec.boundary
    assert b is not None
    keys = ("onset_s", "class_lo", "class_hi", "magnitude_lo", "magnitude_hi", "estimate", "width")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    for br in found:
        w.writerow({k: br.row()[k] for k in keys})
    write_atomic(out / "boundary.csv", buf.getvalue().encode())
    doc = {"sweep": spec.name, "parameter": b.path, "range": [b.lo, b.hi], "tolerance": b.tolerance,
           "onset_path": b.onset_path, "classes": list(LEVELS), "brackets": [br.row() for br in found],
           "points": [{"magnitude": m, "onset_s": o, "class": LEVELS[lv]}
                      for o, pts in _points_by_onset(b, rows).items() for m, lv in sorted(pts.items())]}
    write_atomic(out / "boundary.json", json.dumps(doc, indent=1).encode())
    written = [out / "boundary.csv", out / "boundary.json"]
    if plots:
        written.append(plot_boundary(out / "boundary.png", spec, found, rows))
    return tuple(written)


_COLOURS = ("tab:green", "tab:olive", "tab:orange", "tab:red")


def plot_boundary(path: Path, spec: SweepSpec, found: Sequence[Bracket], rows: Sequence[Mapping[str, Any]],
                  title: str | None = None) -> Path:
    """Every evaluated point coloured by class (x: magnitude, y: onset, or the class without an onset
    axis) and the boundary estimates (a line through them per class change)."""
    from hil_campaigns.report import _plt

    b = spec.boundary
    assert b is not None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    by_onset = _points_by_onset(b, rows)
    for lv, name in enumerate(LEVELS):
        xs, ys = [], []
        for onset, pts in by_onset.items():
            for m, level in pts.items():
                if level == lv:
                    xs.append(m)
                    ys.append(lv if onset is None else onset)
        if xs:
            ax.scatter(xs, ys, s=28, color=_COLOURS[lv], label=name, zorder=3, edgecolors="k", linewidths=0.3)
    changes = sorted({(br.level_lo, br.level_hi) for br in found})
    for lo_lv, hi_lv in changes:
        sel = sorted((br for br in found if (br.level_lo, br.level_hi) == (lo_lv, hi_lv)),
                     key=lambda br: -math.inf if br.onset_s is None else br.onset_s)
        label = f"{LEVELS[lo_lv]} -> {LEVELS[hi_lv]}"
        if b.onset_path is None:
            for br in sel:
                ax.axvspan(br.lo, br.hi, color=_COLOURS[max(lo_lv, hi_lv)], alpha=0.15, lw=0)
                ax.axvline(br.estimate, color=_COLOURS[max(lo_lv, hi_lv)], ls="--", lw=1.0)
                ax.annotate(f"{label}\n{br.estimate:.3g}", (br.estimate, 0.5 * (lo_lv + hi_lv)), xytext=(4, 0),
                            textcoords="offset points", fontsize=7)
        else:
            ax.errorbar([br.estimate for br in sel], [br.onset_s for br in sel],
                        xerr=[[br.estimate - br.lo for br in sel], [br.hi - br.estimate for br in sel]],
                        color=_COLOURS[max(lo_lv, hi_lv)], ls="--", lw=1.0, capsize=3, label=label, zorder=2)
    if b.scale == "log":
        ax.set_xscale("log")
    ax.set_xlabel(f"{b.path} (magnitude)")
    if b.onset_path is None:
        ax.set_yticks(range(len(LEVELS)), LEVELS)
        ax.set_ylim(-0.5, len(LEVELS) - 0.5)
    else:
        ax.set_ylabel(f"{b.onset_path} [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    n = len({(r.get(f"p.{b.path}"), r.get(f"p.{b.onset_path}") if b.onset_path else None) for r in rows})
    ax.set_title(title or f"{spec.name}: outcome class boundary ({n} points)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
