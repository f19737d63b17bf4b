"""``hil report BAG_A BAG_B [...]``: closed-loop runs side by side (FPGA paper Fig. 10 and its sequel:
one IMU crashes, two IMUs fail over and fly on).

What it writes into ``--out`` (default ``<BAG_A>_vs_<BAG_B>_report/`` beside the first bag):

* ``compare.md`` / ``compare.csv``: one summary table, a column per run: the campaign, every scalar of
  each bag's run summary (``hil.run_summary``: outcome, first fault onset, detection delay, time to
  failsafe, time to loss of control, max position / attitude error vs the twin and of the estimate
  vs truth; :func:`hil_campaigns.report_dut.summary_scalars`, the rows of the one-bag
  ``run_summary.md``), the impact's time and value, the first IMU failover and, for a chip-path bag,
  each driver's counters (:func:`hil_campaigns.report.driver_counters`); then per run its stage
  timeline: fault onsets, then the DUT's events (/hil/dut/events as the run summary holds them) and the
  physical events in time order, repeated events of one kind and source (a driver reset every cycle)
  folded into one row with their count and last time;
* ``compare.png``: a column per run on one shared time axis: altitude and the estimate's position
  error, roll and pitch (estimate vs truth), the IMU the estimator in control runs on, fault windows
  shaded and the impact marked.

The summary table is printed too. Each bag is read with :func:`hil_campaigns.report.load_run` and the
closed-loop helpers of :mod:`hil_campaigns.report_dut`; every bag is read before anything is written,
so a bad argument (a missing path, a directory that is not a bag) changes nothing.
"""

from __future__ import annotations

import csv
import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hil_campaigns import report_dut
from hil_campaigns.errors import CampaignError
from hil_campaigns.report import RunData, _fmt, _plt, _window_ns, driver_counters, load_run
from hil_dynamics.models.frames import quat_to_euler

__all__ = ["ComparedRun", "compare", "load_compared", "plot_compare", "summary_table", "timeline"]


@dataclass
class ComparedRun:
    """One bag of the comparison: its data, the DUT's side, the run summary and the estimate's errors."""

    path: Path
    run: RunData
    dut: report_dut.DutData | None
    summary: dict[str, Any]
    errors: dict[str, float]

    @property
    def label(self) -> str:
        return self.path.name

    @property
    def campaign(self) -> str:
        text = self.run.bag.custom_data.get("hil.campaign_yaml")
        if text:
            from hil_campaigns.campaign import parse_campaign
            try:
                return parse_campaign(text).name
            except CampaignError:
                pass
        return self.path.name


def load_compared(path: Path) -> ComparedRun:
    """Read one bag for the comparison; a CampaignError naming it when it is missing, not a bag, or open loop."""
    run = load_run(path)  # read_bag's CampaignError names the path
    summary = report_dut.run_summary(run)
    dut = report_dut.load_dut(run)
    if summary is None and dut is None:
        raise CampaignError(f"bag: {path} is an open-loop bag (no hil.run_summary, no /hil/dut/estimate); "
                            "the comparison needs closed-loop runs")
    if summary is None:
        summary = {"outcome": "unknown (no hil.run_summary in the bag metadata)"}
    errors = report_dut.estimate_errors(run, dut) if dut is not None else dict.fromkeys(report_dut.ERROR_KEYS, math.nan)
    return ComparedRun(path, run, dut, summary, errors)


def _first(events: Sequence[dict[str, Any]], kind: str) -> dict[str, Any] | None:
    return next((e for e in events if e.get("kind") == kind), None)


# the rows of the table in this order first (the run summary's JSON keys are sorted), the others after them
_FIRST_ROWS = ("campaign", "outcome", "first_fault_onset_s", "detection_delay_s", "time_to_failsafe_s",
               "time_to_loss_of_control_s", "impact_t_s", "impact", "imu_failover_t_s", "imu_failover",
               "max_pos_err_vs_twin_m", "max_att_err_vs_twin_deg", "max_est_pos_err_m", "max_est_att_err_deg")


def summary_table(runs: Sequence[ComparedRun]) -> list[tuple[str, list[str]]]:
    """``(key, cell per run)`` rows: campaign, the run summary's scalars and est_* errors (union of keys in
    order of appearance), impact, first IMU failover, then ``driver <name>`` rows of chip-path bags."""
    per_run: list[dict[str, Any]] = []
    for r in runs:
        row: dict[str, Any] = {"campaign": r.campaign}
        row.update(report_dut.summary_scalars(r.summary, r.errors))
        impact = _first(r.summary.get("physical_events", []), "impact")
        row["impact_t_s"] = impact.get("t_s") if impact else None
        row["impact"] = (impact.get("detail") or _fmt(impact.get("value"))) if impact else "none"
        failover = _first(r.summary.get("dut_events", []), "imu_failover")
        row["imu_failover_t_s"] = failover.get("t_s") if failover else None
        row["imu_failover"] = (f"to imu{failover.get('instance')}: {failover.get('reason', '')}" if failover
                               else "none")
        for name, counts in (driver_counters(r.run.bag.custom_data.get("hil.chip_path")) or {}).items():
            row[f"driver {name}"] = counts
        per_run.append(row)
    keys = [k for k in dict.fromkeys([*_FIRST_ROWS, *(k for row in per_run for k in row)])
            if any(k in row for row in per_run)]
    return [(k, [_fmt(row.get(k)) for row in per_run]) for k in keys]


def timeline(r: ComparedRun) -> list[dict[str, Any]]:
    """The stages of one run in time order: ``{t_s, source, kind, detail, count, last_t_s}``; fault onsets from
    the bag's faults, events from the run summary (DUT events from /hil/dut/events when it has none); events of
    one source, kind and subject (the reason up to its first ':') folded into their first with a count."""
    rows: list[dict[str, Any]] = []
    end_ns = r.run.duration_ns
    for f in r.run.faults:
        a, b = _window_ns(f, end_ns)
        until = "until the end" if b > end_ns else f"until {b * 1e-9:g} s"
        rows.append({"t_s": a * 1e-9, "source": "fault", "kind": "fault_onset", "count": 1, "last_t_s": a * 1e-9,
                     "detail": f"{f.fault_id}: {f.target} {f.layer} {f.mode} {until}"})
    events = report_dut.summary_events(r.summary)
    if not r.summary.get("dut_events") and r.dut is not None:
        events = sorted(events + [("dut", e) for e in r.dut.events], key=lambda x: float(x[1].get("t_s", 0.0)))
    folded: dict[tuple[str, str, str], dict[str, Any]] = {}
    for src, e in events:
        detail = str(e.get("reason") or e.get("detail") or "")
        key = (src, str(e.get("kind", "")), detail.split(":")[0])
        t = float(e.get("t_s", math.nan))
        if key in folded:
            folded[key]["count"] += 1
            folded[key]["last_t_s"] = t
            continue
        folded[key] = {"t_s": t, "source": src, "kind": key[1], "count": 1, "last_t_s": t,
                       "detail": detail + (f" (instance {e['instance']})" if e.get("instance") not in (None, "") and
                                           key[1] == "imu_failover" else "")}
        rows.append(folded[key])
    return sorted(rows, key=lambda x: x["t_s"])


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(c.replace("|", "/") for c in row) + " |" for row in rows])


def compare(paths: Sequence[Path], out: Path | None, *, plots: bool = True) -> tuple[str, list[Path]]:
    """Read every bag of ``paths`` (two or more), then write the comparison into ``out``; returns the summary
    table as markdown (what ``hil report`` prints) and the files written."""
    if len(paths) < 2:
        raise CampaignError(f"bags: a comparison needs two or more bags, got {len(paths)}")
    runs = [load_compared(Path(p)) for p in paths]
    out = out or runs[0].path.with_name("_vs_".join(r.label for r in runs) + "_report")
    out.mkdir(parents=True, exist_ok=True)
    rows = summary_table(runs)
    labels = [r.label for r in runs]
    table = "\n".join(_md_table(["key", *labels], [[k, *cells] for k, cells in rows]))
    md_path, csv_path = out / "compare.md", out / "compare.csv"
    lines = [f"# Side by side: {', '.join(str(r.path) for r in runs)}", "",
             " | ".join(f"{r.label}: {report_dut.headline(r.summary)}" for r in runs), "", table, "",
             "Times are sim seconds; the stage times (detection_delay_s, time_to_failsafe_s, "
             "time_to_loss_of_control_s) count from first_fault_onset_s. est_*: the DUT's estimate against "
             "truth over the whole run (as run_summary.md). driver rows: the chip-path drivers' counters "
             "(hil.chip_path)."]
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(("key", *labels))
        for k, cells in rows:
            w.writerow((k, *cells))
        w.writerow(())
        w.writerow(("run", "t_s", "source", "kind", "detail", "count", "last_t_s"))
        for r in runs:
            stages = timeline(r)
            for s in stages:
                w.writerow((r.label, _fmt(s["t_s"]), s["source"], s["kind"], s["detail"], s["count"],
                            _fmt(s["last_t_s"])))
            lines += ["", f"## Stage timeline: {r.label}", ""]
            lines += _md_table(["t [s]", "source", "kind", "detail", "count", "last t [s]"],
                               [[_fmt(s["t_s"]), s["source"], s["kind"], s["detail"], str(s["count"]),
                                 _fmt(s["last_t_s"]) if s["count"] > 1 else ""] for s in stages])
            if not stages:
                lines.append("(no events)")
    md_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    written = [md_path, csv_path]
    if plots and plot_compare(runs, out / "compare.png"):
        written.append(out / "compare.png")
    return table, written


def plot_compare(runs: Sequence[ComparedRun], path: Path) -> bool:
    """A column per run, one shared time axis: altitude, the estimate's position error, roll, pitch (estimate
    vs truth) and the IMU in use (the instance the selector put in control), fault windows shaded."""
    runs = [r for r in runs if r.run.truth is not None and len(r.run.truth)]
    if not runs:
        return False
    plt = _plt()
    n_imus = max([max(r.dut.status) + 1 for r in runs if r.dut is not None and r.dut.status] or [1])
    fig, axs = plt.subplots(5, len(runs), figsize=(6.5 * len(runs), 11), sharex=True, squeeze=False)
    for c, r in enumerate(runs):
        truth = r.run.truth
        assert truth is not None
        tt = truth["t_ns"].astype(np.float64) * 1e-9
        stride = max(1, tt.size // 5000)
        tt = tt[::stride]
        alt_true = -np.asarray(truth["pos_ned_m"], dtype=np.float64)[::stride, 2]
        rpy_true = np.degrees(np.asarray(truth["euler_rpy_rad"], dtype=np.float64))[::stride]
        col = axs[:, c]
        col[0].plot(tt, alt_true, color="k", lw=1.0, label="truth")
        if r.dut is not None:
            col[0].plot(r.dut.t_s, -r.dut.pos_ned_m[:, 2], color="tab:red", lw=0.9, ls="--", label="DUT estimate")
            col[1].plot(r.dut.t_s, report_dut.error_series(r.run, r.dut)["pos_m"], color="tab:red", lw=0.9)
            rpy_est = np.degrees(quat_to_euler(r.dut.quat_wxyz))
            for i, ax in ((0, col[2]), (1, col[3])):
                ax.plot(tt, rpy_true[:, i], color="k", lw=1.0, label="truth")
                ax.plot(r.dut.t_s, rpy_est[:, i], color="tab:red", lw=0.9, ls="--", label="DUT estimate")
                report_dut._keep_truth_visible(ax, rpy_true[:, i], rpy_est[:, i], "deg")
            if r.dut.status:
                st = r.dut.status[min(r.dut.status)]
                col[4].step(st.t_s, st.selected, where="post", color="tab:blue", lw=1.2)
                col[4].set_yticks(range(n_imus), [f"imu{i}" for i in range(n_imus)])
                col[4].set_ylim(-0.5, n_imus - 0.5)
            for e in r.dut.events:
                if e["kind"] == "imu_failover":
                    col[4].axvline(e["t_s"], color="tab:green", lw=1.0, ls=":")
                    col[4].annotate(f"failover to imu{e['instance']}", (e["t_s"], e["instance"]), xytext=(4, -12),
                                    textcoords="offset points", fontsize=8, color="tab:green")
        impact = _first(r.summary.get("physical_events", []), "impact")
        for ax in col:
            report_dut._shade_faults(ax, r.run)
            if impact is not None:
                ax.axvline(float(impact["t_s"]), color="tab:red", lw=1.0)
            ax.grid(alpha=0.3)
        if impact is not None:
            col[0].annotate("impact", (float(impact["t_s"]), 0.0), xytext=(4, 4), textcoords="offset points",
                            fontsize=8, color="tab:red")
        col[0].set_title(f"{r.label}\n{textwrap.fill(report_dut.headline(r.summary), 80)}", fontsize=8)
        if c:  # altitude and IMU in use on one scale across the runs
            col[0].sharey(axs[0, 0])
            col[4].sharey(axs[4, 0])
        for ax, name in zip(col, ("altitude [m]", "estimate position error [m]", "roll [deg]", "pitch [deg]",
                                  "IMU in use"), strict=True):
            ax.set_ylabel(name)
        col[0].legend(loc="best", fontsize=7)
        col[-1].set_xlabel("sim time [s]")
    fig.suptitle("side by side: estimate vs truth, IMU in use; fault windows shaded, impact in red")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True
