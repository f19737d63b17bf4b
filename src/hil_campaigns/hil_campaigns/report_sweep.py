"""Sensitivity of the DUT's estimate to swept sensor degradations: ``hil report SWEEP_DIR``.

The method of the ADAHRS paper (Brandl et al., sensitivity analysis by simulated fault and noise
injection): degrade one sensor input by levels (e.g. accelerometer noise std, accelerometer bias),
fly each level closed loop and compare the estimator's attitude, heading and position with truth.

Input: a sweep directory written by ``hil sweep`` (``index.parquet`` plus ``runs/<id>/``) over
closed-loop campaigns. For every finished run the estimate's errors against truth
(:func:`hil_campaigns.report_dut.estimate_errors`: tilt = roll/pitch, yaw = heading, 3-D position;
RMS and max) are taken over the window ``t0 .. t1`` (default: the run's first fault onset to its end,
so the take-off and the alignment before the degradation do not count).

One-at-a-time curves: each swept numeric parameter's *reference level* is its smallest value; the
curve of parameter ``p`` is made of the runs whose other parameters all sit at their reference
levels (a one-factor-at-a-time sweep written with linked paths, or any full grid, has them).
Replicates (several seeds per level) are averaged and their spread kept (min/max).

Writes ``sensitivity.csv`` / ``.md`` (parameter, level, runs, outcomes, mean errors) and
``sensitivity.png`` (rows: attitude, heading, position RMS error; columns: parameters); before
them, :func:`outcome_table` writes the sweep's outcome table (``aggregate.parquet`` / ``.csv``,
:mod:`hil_campaigns.sweep.aggregate`: from the index only, so it needs no bag).
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hil_campaigns.errors import CampaignError
from hil_campaigns.report_dut import ERROR_KEYS, estimate_errors, load_dut, run_summary
from hil_campaigns.sweep.paths import parse_path

__all__ = ["LevelRow", "QUANTITIES", "is_sweep_dir", "outcome_table", "plot_sensitivity", "run_errors",
           "sensitivity", "sensitivity_rows", "write_sensitivity"]

# (error key of the RMS curve, error key of the max, panel label)
QUANTITIES = (("tilt_rms_deg", "tilt_max_deg", "attitude (tilt) error [deg]"),
              ("heading_rms_deg", "heading_max_deg", "heading error [deg]"),
              ("pos_rms_m", "pos_max_m", "position error [m]"))


@dataclass
class LevelRow:
    """One level of one swept parameter: the mean errors of its runs (and min/max over replicates)."""

    param: str
    level: float
    runs: int
    outcomes: str
    errors: dict[str, float] = field(default_factory=dict)
    spread: dict[str, tuple[float, float]] = field(default_factory=dict)


def is_sweep_dir(path: str | Path) -> bool:
    return Path(path).is_dir() and (Path(path) / "index.parquet").is_file()


def run_errors(bag: str | Path, t0_s: float | None = None, t1_s: float | None = None) -> tuple[dict[str, float], str]:
    """``(errors, outcome)`` of one closed-loop bag; the window starts at the first fault onset by default."""
    from hil_campaigns.report import load_run

    run = load_run(bag)
    dut = load_dut(run)
    if dut is None:
        raise CampaignError(f"{bag}: no /hil/dut/estimate: not a closed-loop bag (campaign dut: none?)", field="dut")
    if t0_s is None and run.faults:
        t0_s = min(float(f.onset_s) for f in run.faults)
    summary = run_summary(run) or {}
    return estimate_errors(run, dut, t0_s, t1_s), str(summary.get("outcome", "?"))


def _numeric(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and v is not None and math.isfinite(float(v))


def sensitivity_rows(index_rows: Sequence[dict[str, Any]], errors: dict[str, tuple[dict[str, float], str]]
                     ) -> tuple[list[LevelRow], list[str]]:
    """The one-at-a-time curves (see the module doc) of the ``index_rows`` (``read_index``), with
    ``errors[run_id] = (errors, outcome)``; returns the rows and notes on what was left out."""
    notes: list[str] = []
    ok = [r for r in index_rows if r.get("run_id") in errors]
    params = [k[2:] for k in (index_rows[0] if index_rows else {}) if k.startswith("p.")]
    swept: list[str] = []
    for p in params:
        values = {r.get(f"p.{p}") for r in ok}
        if len(values) < 2:
            continue
        if not all(_numeric(v) for v in values):
            notes.append(f"{p}: not numeric, left out of the curves")
            continue
        if p == "seed" or p.endswith(".seed"):
            continue
        swept.append(p)
    ref = {p: min(float(r[f"p.{p}"]) for r in ok) for p in swept}
    out: list[LevelRow] = []
    for p in swept:
        by_level: dict[float, list[tuple[dict[str, float], str]]] = {}
        for r in ok:
            if all(float(r[f"p.{q}"]) == ref[q] for q in swept if q != p):
                by_level.setdefault(float(r[f"p.{p}"]), []).append(errors[r["run_id"]])
        if len(by_level) < 2:
            notes.append(f"{p}: fewer than 2 levels with the other parameters at their reference levels")
            continue
        for level in sorted(by_level):
            items = by_level[level]
            row = LevelRow(p, level, len(items), ", ".join(f"{k} x{n}" if n > 1 else k for k, n in
                                                           Counter(o for _, o in items).items()))
            for k in ERROR_KEYS:
                vals = np.array([e[k] for e, _ in items], dtype=np.float64)
                fin = vals[np.isfinite(vals)]
                row.errors[k] = float(fin.mean()) if fin.size else math.nan
                row.spread[k] = (float(fin.min()), float(fin.max())) if fin.size else (math.nan, math.nan)
            out.append(row)
    return out, notes


def _split(path: str) -> tuple[str | None, str]:
    """``faults[fault_id=imu0-noise].params.std`` -> ``('imu0-noise', 'params.std')`` (``faults[0]...``: ``'0'``),
    from :func:`hil_campaigns.sweep.paths.parse_path`'s tokens; ``(None, path)`` for a path without a
    bracket selector of a fault."""
    try:
        tokens = parse_path(path)
    except CampaignError:
        return None, path
    if len(tokens) > 2 and tokens[0] == ("key", "faults") and tokens[1][0] in ("select", "index"):
        return str(tokens[1][-1]), ".".join(str(t[-1]) for t in tokens[2:])
    return None, path


def _label(path: str) -> str:
    """``faults[fault_id=imu0-noise].params.std`` -> ``imu0-noise params.std``."""
    item, rest = _split(path)
    return path if item is None else f"{item} {rest}"


def write_sensitivity(rows: Sequence[LevelRow], notes: Sequence[str], out: Path, title: str) -> tuple[Path, Path]:
    csv_path, md_path = out / "sensitivity.csv", out / "sensitivity.md"
    keys = ("param", "level", "runs", "outcomes") + ERROR_KEYS
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow([r.param, f"{r.level:.6g}", r.runs, r.outcomes] + [f"{r.errors[k]:.6g}" for k in ERROR_KEYS])
    lines = [f"# Sensitivity of the DUT estimate: {title}", "",
             "| parameter | level | runs | outcomes | " + " | ".join(ERROR_KEYS) + " |",
             "|---|---|---|---|" + "---|" * len(ERROR_KEYS)]
    lines += [f"| {_label(r.param)} | {r.level:.6g} | {r.runs} | {r.outcomes} | "
              + " | ".join(f"{r.errors[k]:.4g}" for k in ERROR_KEYS) + " |" for r in rows]
    if not rows:
        lines.append("(no parameter with 2 or more levels at the reference levels of the others)")
    lines += ["", "Errors of the DUT's estimate against truth from the first fault onset to the end of each run "
              "(or --t0/--t1): att = attitude (rotation angle), tilt = its roll/pitch part, heading = yaw, "
              "pos = 3-D position, hpos / vpos its horizontal / vertical part; mean over the replicates of a "
              "level. A parameter's curve holds the runs with every other swept parameter at its smallest value."]
    lines += [f"- note: {n}" for n in notes]
    md_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return md_path, csv_path


def plot_sensitivity(rows: Sequence[LevelRow], path: Path, title: str) -> bool:
    """One figure: rows = attitude / heading / position error, columns = swept parameters; RMS with the
    replicate spread, max dashed."""
    params = list(dict.fromkeys(r.param for r in rows))
    if not params:
        return False
    from hil_campaigns.report import _plt

    plt = _plt()
    fig, axs = plt.subplots(len(QUANTITIES), len(params), figsize=(5.2 * len(params), 8.5), squeeze=False,
                            sharex="col")
    for c, p in enumerate(params):
        pr = [r for r in rows if r.param == p]
        x = np.array([r.level for r in pr])
        for q, (k_rms, k_max, label) in enumerate(QUANTITIES):
            ax = axs[q, c]
            y = np.array([r.errors[k_rms] for r in pr])
            lo = np.array([r.spread[k_rms][0] for r in pr])
            hi = np.array([r.spread[k_rms][1] for r in pr])
            ax.plot(x, y, "o-", color="tab:blue", label="RMS")
            if np.any(hi > lo):
                ax.fill_between(x, lo, hi, color="tab:blue", alpha=0.2, lw=0, label="RMS min..max (replicates)")
            ax.plot(x, [r.errors[k_max] for r in pr], "s--", color="tab:red", ms=4, lw=0.9, label="max")
            for xi, r in zip(x, pr, strict=True):
                if r.outcomes != "nominal" and q == 0:
                    ax.annotate(r.outcomes, (xi, y[list(x).index(xi)]), xytext=(3, 6), textcoords="offset points",
                                fontsize=7, color="tab:gray")
            top = np.nanmax([*hi, *[r.errors[k_max] for r in pr], 0.0])
            ax.set_ylim(0.0, 1.12 * top if np.isfinite(top) and top > 0 else 1.0)
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_ylabel(label)
            if q == 0:
                ax.set_title(_label(p), fontsize=10)
        axs[-1, c].set_xlabel(f"level ({_split(p)[1]})")
    axs[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"{title}: estimate error vs degradation level (one parameter at a time)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def sensitivity(sweep_dir: str | Path, out: str | Path | None = None, *, t0_s: float | None = None,
                t1_s: float | None = None, plots: bool = True) -> tuple[list[LevelRow], list[Path]]:
    """The sensitivity report of a sweep directory into ``out`` (default: ``<sweep_dir>/report``)."""
    from hil_campaigns.sweep.index import read_index

    sweep_dir = Path(sweep_dir)
    if not is_sweep_dir(sweep_dir):
        raise CampaignError(f"{sweep_dir}: not a sweep directory (no index.parquet; run hil sweep first)", field="sweep")
    out_dir = Path(out) if out is not None else sweep_dir / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    index = read_index(sweep_dir)
    errors: dict[str, tuple[dict[str, float], str]] = {}
    notes: list[str] = []
    for r in index:
        if r.get("status") != "ok" or not r.get("bag_path"):
            notes.append(f"run {r.get('run_id')}: status {r.get('status')}, left out")
            continue
        if not (sweep_dir / r["bag_path"]).exists():
            notes.append(f"run {r.get('run_id')}: its bag is not here ({r['bag_path']}), left out")
            continue
        errors[r["run_id"]] = run_errors(sweep_dir / r["bag_path"], t0_s, t1_s)
    rows, more = sensitivity_rows(index, errors)
    notes += more
    title = sweep_dir.name
    written = list(write_sensitivity(rows, notes, out_dir, title))
    if plots and plot_sensitivity(rows, out_dir / "sensitivity.png", title):
        written.append(out_dir / "sensitivity.png")
    return rows, written


def outcome_table(sweep_dir: str | Path, out: str | Path | None = None) -> tuple[str, list[Path]]:
    """The sweep's outcome table (``aggregate.parquet`` / ``.csv``) into ``out`` (default
    ``<sweep_dir>/report``) from the index alone; returns a one-line summary and the paths."""
    from hil_campaigns.outcome import OUTCOMES
    from hil_campaigns.sweep.aggregate import write_aggregate

    sweep_dir = Path(sweep_dir)
    if not is_sweep_dir(sweep_dir):
        raise CampaignError(f"{sweep_dir}: not a sweep directory (no index.parquet; run hil sweep first)", field="sweep")
    pq_path, csv_path, rows = write_aggregate(sweep_dir, Path(out) if out is not None else sweep_dir / "report")
    counts = {o: sum(r[f"n_{o}"] for r in rows) for o in OUTCOMES}
    runs = sum(r["runs"] for r in rows)
    line = (f"outcomes of {runs} runs in {len(rows)} cases (fault type x flight status x magnitude): "
            + ", ".join(f"{o} {n}" for o, n in counts.items())
            + f"; loss of control without a failsafe first: {sum(r['n_loss_without_failsafe'] for r in rows)}")
    return line, [pq_path, csv_path]
