"""The closed-loop part of ``hil report``: what the device under test (DUT) made of the faulted sensors.

A closed-loop bag (``dut`` other than ``none``) also holds the DUT's estimate (/hil/dut/estimate,
nav_msgs/Odometry, map ENU -> base_link FLU), its estimator status per instance (/hil/dut/status,
hil_msgs/EstimatorStatus), its decisions (/hil/dut/events) and the run summary
(``hil.run_summary`` in the bag metadata: ``hil_campaigns.outcome.RunSummary`` as JSON). From them
this module writes:

* the headline: the outcome class and the stage times (fault onset -> detection, -> failsafe, ->
  loss of control), the first line ``hil report`` prints and the first line of ``run_summary.md``,
  then a note per bus / receiver fault that left the DUT's sensor messages untouched (the reference
  DUT reads messages; such a fault needs the chip-level DUT path to act on the flight; a chip-path bag
  gets a note per bus fault with the drivers' counters instead);
* ``run_summary.md`` / ``.csv``: every scalar of the run summary, the estimate's errors against
  truth (:func:`estimate_errors`), then the physical and DUT events;
* ``dut_estimate.png``: estimated vs true roll/pitch/yaw and N/E/D position with the fault windows;
* ``dut_status.png``: per estimator instance the innovations and the test ratios (gate line at 1);
* ``dut_timeline.png``: fault windows, DUT events and physical events on one time line.

Frames: the bag's ENU/FLU estimate is turned back to NED/FRD here (the inverse of
``hil_autopilot.conversions.odometry_fields``), so it compares with ``/hil/truth`` (NED/FRD).
Errors: :func:`hil_campaigns.outcome.estimate_error_series`, the definition of the run summary's
``max_est_*`` too: attitude = the rotation angle between the estimated and the true attitude, tilt = the
angle between their body z axes (roll/pitch), heading = wrapped yaw difference, position = distance (and its horizontal / vertical parts), each estimate sample
against the truth sample at or after it.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_campaigns.outcome import estimate_error_series, parse_run_summary
from hil_campaigns.report import _fmt, _shade, _stamps, _window_ns
from hil_dynamics.models.frames import (
    Q_ENU_NED,
    Q_FLU_FRD,
    enu_to_ned,
    quat_conj,
    quat_mul,
    quat_normalize,
    quat_to_euler,
)

__all__ = ["DutData", "ERROR_KEYS", "StatusTrace", "estimate_errors", "headline", "load_dut", "plot_estimate",
           "plot_status", "plot_timeline", "run_summary", "summary_events", "summary_scalars", "write_summary_tables"]

# what estimate_errors returns (RMS and max over the window) [deg, deg, deg, deg, m, m, m]
ERROR_KEYS = ("att_rms_deg", "att_max_deg", "tilt_rms_deg", "tilt_max_deg", "heading_rms_deg", "heading_max_deg",
              "pos_rms_m", "pos_max_m", "hpos_rms_m", "vpos_rms_m")

_INNOV = (("innov_vel_ned_mps", ("vel N", "vel E", "vel D"), "m/s"), ("innov_pos_ne_m", ("pos N", "pos E"), "m"),
          ("innov_hgt_m", ("hgt",), "m"), ("innov_heading_rad", ("heading",), "rad"))
_RATIOS = ("test_ratio_vel", "test_ratio_pos", "test_ratio_hgt", "test_ratio_heading", "combined_test_ratio")


@dataclass
class StatusTrace:
    """One estimator instance's status over time (``t_ns (N,)``; arrays by field name, ``(N,)``/``(N, k)``)."""

    instance: int
    t_ns: NDArray[np.int64]
    fields: dict[str, NDArray[np.float64]]
    fault_flags: NDArray[np.int64]
    selected: NDArray[np.int64]

    @property
    def t_s(self) -> NDArray[np.float64]:
        return self.t_ns.astype(np.float64) * 1e-9


@dataclass
class DutData:
    """The DUT's side of a closed-loop bag: the estimate in NED/FRD, the status per instance, the events."""

    t_ns: NDArray[np.int64]
    pos_ned_m: NDArray[np.float64]
    quat_wxyz: NDArray[np.float64]  # body FRD -> NED
    status: dict[int, StatusTrace] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)

    @property
    def t_s(self) -> NDArray[np.float64]:
        return self.t_ns.astype(np.float64) * 1e-9


def run_summary(run: Any) -> dict[str, Any] | None:
    """The bag's ``hil.run_summary`` (a dict, :func:`hil_campaigns.outcome.parse_run_summary`), None for
    an open-loop bag or unreadable JSON."""
    return parse_run_summary(run.bag.custom_data)


def _enu_flu_to_ned_frd(q_xyzw: NDArray[np.float64]) -> NDArray[np.float64]:
    """``q_ned_frd = Q_ENU_NED^-1 * q_enu_flu * Q_FLU_FRD`` (wxyz), w >= 0: the inverse of
    ``frames.quat_ned_frd_to_enu_flu``, composed from the frames functions (frames has no inverse)."""
    q = np.stack([q_xyzw[:, 3], q_xyzw[:, 0], q_xyzw[:, 1], q_xyzw[:, 2]], axis=1)
    return quat_normalize(quat_mul(quat_conj(Q_ENU_NED), quat_mul(q, Q_FLU_FRD)))


def load_dut(run: Any) -> DutData | None:
    """The DUT's topics of ``run`` (a ``report.RunData``); None when the bag has no estimate (open loop)."""
    est = run.table("/hil/dut/estimate")
    if est is None or not len(est):
        return None
    t = _stamps(est)
    p = np.stack([est[f"pose.pose.position.{a}"] for a in "xyz"], axis=1).astype(np.float64)
    q = np.stack([est[f"pose.pose.orientation.{a}"] for a in "xyzw"], axis=1).astype(np.float64)
    dut = DutData(t, enu_to_ned(p), _enu_flu_to_ned_frd(q))
    if "/hil/dut/status" in run.bag.topics:
        rows: dict[int, list[Any]] = {}
        for m in run.bag["/hil/dut/status"].messages():
            rows.setdefault(int(m.instance), []).append(m)
        for inst, msgs in sorted(rows.items()):
            fields_: dict[str, NDArray[np.float64]] = {}
            for name, _, _ in _INNOV:
                fields_[name] = np.array([np.atleast_1d(np.asarray(getattr(m, name), dtype=np.float64)) for m in msgs])
            for name in _RATIOS:
                fields_[name] = np.array([float(getattr(m, name)) for m in msgs])
            dut.status[inst] = StatusTrace(
                inst, np.array([int(m.t_ns) for m in msgs], dtype=np.int64), fields_,
                np.array([int(m.fault_flags) for m in msgs], dtype=np.int64),
                np.array([int(m.selected) for m in msgs], dtype=np.int64))
    if "/hil/dut/events" in run.bag.topics:
        dut.events = [{"t_s": int(m.t_ns) * 1e-9, "kind": str(m.kind), "reason": str(m.reason),
                       "instance": int(m.instance), "value": float(m.value)}
                      for m in run.bag["/hil/dut/events"].messages()]
    return dut


def error_series(run: Any, dut: DutData) -> dict[str, NDArray[np.float64]]:
    """Per estimate sample: ``att_deg``, ``tilt_deg``, ``heading_deg``, ``pos_m``, ``hpos_m``, ``vpos_m``
    (:func:`hil_campaigns.outcome.estimate_error_series`, the run summary's definition)."""
    return estimate_error_series(run.truth["t_ns"], run.truth["pos_ned_m"], run.truth["quat_wxyz"],
                                 dut.t_ns, dut.pos_ned_m, dut.quat_wxyz)


def estimate_errors(run: Any, dut: DutData, t0_s: float | None = None, t1_s: float | None = None) -> dict[str, float]:
    """RMS and max of the estimate's errors against truth over ``t0_s .. t1_s`` (default: the whole run);
    keys :data:`ERROR_KEYS`, NaN when no estimate sample falls in the window or the bag has no truth."""
    if run.truth is None or not len(run.truth):
        return dict.fromkeys(ERROR_KEYS, math.nan)
    sel = np.ones(dut.t_ns.shape, bool)
    if t0_s is not None:
        sel &= dut.t_s >= t0_s
    if t1_s is not None:
        sel &= dut.t_s <= t1_s
    if not sel.any():
        return dict.fromkeys(ERROR_KEYS, math.nan)
    e = {k: v[sel] for k, v in error_series(run, dut).items()}

    def rms(v: NDArray[np.float64]) -> float:
        return float(np.sqrt(np.mean(v * v)))

    return {"att_rms_deg": rms(e["att_deg"]), "att_max_deg": float(e["att_deg"].max()),
            "tilt_rms_deg": rms(e["tilt_deg"]), "tilt_max_deg": float(e["tilt_deg"].max()),
            "heading_rms_deg": rms(e["heading_deg"]), "heading_max_deg": float(e["heading_deg"].max()),
            "pos_rms_m": rms(e["pos_m"]), "pos_max_m": float(e["pos_m"].max()),
            "hpos_rms_m": rms(e["hpos_m"]), "vpos_rms_m": rms(e["vpos_m"])}


def _t(v: Any) -> str:
    return "never" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{float(v):.3g} s"


def headline(summary: dict[str, Any]) -> str:
    """``outcome <class>: detection <t>, failsafe <t>, loss of control <t> after the first fault onset <t>``."""
    onset = summary.get("first_fault_onset_s")
    tail = f" after the first fault onset at {float(onset):g} s" if onset is not None else " (no faults)"
    return (f"outcome {summary.get('outcome', '?')}: detection delay {_t(summary.get('detection_delay_s'))}, "
            f"time to failsafe {_t(summary.get('time_to_failsafe_s'))}, time to loss of control "
            f"{_t(summary.get('time_to_loss_of_control_s'))}{tail}")


def summary_scalars(summary: dict[str, Any], errors: dict[str, float]) -> list[tuple[str, Any]]:
    """The rows of the run summary table: every scalar of the run summary (its events left out), then the
    estimate's errors against truth as ``est_<key>``."""
    scalars = [(k, v) for k, v in summary.items() if k not in ("physical_events", "dut_events")]
    return scalars + [(f"est_{k}", v) for k, v in errors.items()]


def summary_events(summary: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """The run summary's physical and DUT events as ``(source, event)`` in time order."""
    return sorted([("physical", e) for e in summary.get("physical_events", [])]
                  + [("dut", e) for e in summary.get("dut_events", [])], key=lambda x: float(x[1].get("t_s", 0.0)))


def write_summary_tables(summary: dict[str, Any], errors: dict[str, float], out: Path, title: str,
                         notes: Sequence[str] = ()) -> tuple[Path, Path]:
    """``run_summary.md`` (headline first, then the scalars, the errors and the events) and ``run_summary.csv``
    (``key,value`` rows, then ``event,t_s,source,kind,reason/detail,instance,value`` rows)."""
    scalars = summary_scalars(summary, errors)
    events = summary_events(summary)
    md_path, csv_path = out / "run_summary.md", out / "run_summary.csv"
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(("key", "value"))
        for k, v in scalars:
            w.writerow((k, _fmt(v)))
        w.writerow(())
        w.writerow(("event", "t_s", "source", "kind", "reason", "instance", "value"))
        for i, (src, e) in enumerate(events):
            w.writerow((i, _fmt(float(e.get("t_s", math.nan))), src, e.get("kind", ""),
                        e.get("reason", e.get("detail", "")), _fmt(e.get("instance", "")), _fmt(e.get("value"))))
    lines = [headline(summary)] + [f"- note: {n}" for n in notes]
    lines += ["", f"# Run summary: {title}", "", "| key | value |", "|---|---|"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in scalars]
    lines += ["", "est_*: the DUT's estimate against truth over the whole run: att = attitude error (rotation "
              "angle, as max_est_att_err_deg), tilt = roll/pitch error, heading = yaw error [deg]; pos / hpos / vpos "
              "= 3-D / horizontal / vertical position error [m].",
              "", "## Events", "", "| t [s] | source | kind | reason / detail | instance | value |",
              "|---|---|---|---|---|---|"]
    lines += [f"| {_fmt(float(e.get('t_s', math.nan)))} | {src} | {e.get('kind', '')} | "
              f"{e.get('reason', e.get('detail', ''))} | {_fmt(e.get('instance', ''))} | {_fmt(e.get('value'))} |"
              for src, e in events]
    if not events:
        lines.append("(no events)")
    md_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return md_path, csv_path


# ====================================================================== plots
def _shade_faults(ax: Any, run: Any) -> None:
    end_ns = run.duration_ns
    for f in run.faults:
        _shade(ax, f, end_ns)


def _keep_truth_visible(ax: Any, truth: NDArray[np.float64], est: NDArray[np.float64], unit: str) -> None:
    """When a diverged estimate would flatten the truth to a line, zoom on the truth and say how far off it went."""
    lo, hi = float(np.nanmin(truth)), float(np.nanmax(truth))
    span = max(hi - lo, 1.0)
    elo, ehi = float(np.nanmin(est)), float(np.nanmax(est))
    if (max(ehi, hi) - min(elo, lo)) > 8.0 * span:
        ax.set_ylim(lo - 1.5 * span, hi + 1.5 * span)
        ax.text(0.99, 0.04, f"estimate off scale: {elo:.4g} .. {ehi:.4g} {unit}", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=8, color="tab:red")


def plot_estimate(run: Any, dut: DutData, path: Path, plt: Any) -> bool:
    """Estimated vs true roll, pitch, yaw [deg] and N, E, D [m], fault windows shaded."""
    if run.truth is None or not len(run.truth):
        return False
    tt = run.truth["t_ns"].astype(np.float64) * 1e-9
    stride = max(1, tt.size // 5000)
    rpy_true = np.degrees(np.asarray(run.truth["euler_rpy_rad"], dtype=np.float64))[::stride]
    pos_true = np.asarray(run.truth["pos_ned_m"], dtype=np.float64)[::stride]
    tt = tt[::stride]
    rpy_est = np.degrees(quat_to_euler(dut.quat_wxyz))
    fig, axs = plt.subplots(3, 2, figsize=(12, 7.5), sharex=True)
    for i, name in enumerate(("roll", "pitch", "yaw")):
        ax = axs[i, 0]
        true_i, est_i = rpy_true[:, i], rpy_est[:, i]
        if name == "yaw":  # unwrap both so a heading through +-180 deg does not draw vertical lines
            true_i = np.degrees(np.unwrap(np.radians(true_i)))
            est_i = np.degrees(np.unwrap(np.radians(est_i)))
        ax.plot(tt, true_i, color="k", lw=1.0, label="truth")
        ax.plot(dut.t_s, est_i, color="tab:red", lw=0.9, ls="--", label="DUT estimate")
        _keep_truth_visible(ax, true_i, est_i, "deg")
        ax.set_ylabel(f"{name} [deg]")
        _shade_faults(ax, run)
        ax.grid(alpha=0.3)
    for i, name in enumerate(("N", "E", "D")):
        ax = axs[i, 1]
        ax.plot(tt, pos_true[:, i], color="k", lw=1.0, label="truth")
        ax.plot(dut.t_s, dut.pos_ned_m[:, i], color="tab:red", lw=0.9, ls="--", label="DUT estimate")
        _keep_truth_visible(ax, pos_true[:, i], dut.pos_ned_m[:, i], "m")
        ax.set_ylabel(f"{name} [m]")
        _shade_faults(ax, run)
        ax.grid(alpha=0.3)
    axs[0, 0].legend(loc="best", fontsize=8)
    axs[0, 0].set_title("attitude (Euler ZYX, body FRD -> NED)")
    axs[0, 1].set_title("position (NED about home)")
    for ax in axs[-1]:
        ax.set_xlabel("sim time [s]")
    fig.suptitle("DUT estimate vs truth (fault windows shaded)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def plot_status(run: Any, dut: DutData, path: Path, plt: Any) -> bool:
    """Per estimator instance (columns): innovations (4 rows) and test ratios (last row, log scale, gate at 1)."""
    if not dut.status:
        return False
    insts = sorted(dut.status)
    fig, axs = plt.subplots(len(_INNOV) + 1, len(insts), figsize=(max(10.0, 6.5 * len(insts)), 11), sharex=True,
                            squeeze=False)
    for c, inst in enumerate(insts):
        st = dut.status[inst]
        for r, (name, labels, unit) in enumerate(_INNOV):
            ax = axs[r, c]
            v = st.fields[name]
            for k, lab in enumerate(labels):
                ax.plot(st.t_s, v[:, k], lw=0.8, label=lab)
            ax.set_ylabel(f"innovation [{unit}]")
            ax.legend(loc="upper left", fontsize=7, ncol=len(labels))
            _shade_faults(ax, run)
            ax.grid(alpha=0.3)
        ax = axs[-1, c]
        top = 1.0
        for name in _RATIOS:
            v = np.where(np.isfinite(st.fields[name]), st.fields[name], np.nan)
            if np.isfinite(v).any():
                top = max(top, float(np.nanmax(v)))
            ax.plot(st.t_s, np.clip(v, 1e-3, None), lw=0.9 if name != "combined_test_ratio" else 1.4,
                    label=name.replace("test_ratio_", "").replace("_test_ratio", ""))
        ax.axhline(1.0, color="k", ls="--", lw=1.0, label="gate (1)")
        flagged = st.fault_flags != 0
        if flagged.any():
            ax.plot(st.t_s[flagged], np.full(int(flagged.sum()), 1e-3), "|", color="tab:red", ms=8,
                    label="fault flags set")
        ax.set_yscale("log")
        ax.set_ylim(5e-4, top * 300.0)  # head room for the legend above the curves
        ax.set_ylabel("test ratio [-]")
        ax.legend(loc="upper left", fontsize=7, ncol=7)
        _shade_faults(ax, run)
        ax.grid(alpha=0.3, which="both")
        ax.set_xlabel("sim time [s]")
        share = float(np.mean(st.selected == inst)) if st.selected.size else 0.0
        sel = "selected all run" if share == 1.0 else "never selected" if share == 0.0 else f"selected {share:.0%} of the run"
        axs[0, c].set_title(f"estimator instance {inst} ({sel})")
    fig.suptitle("DUT estimator status: innovations, test ratios (> 1: rejected); fault windows shaded")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def plot_timeline(run: Any, dut: DutData, summary: dict[str, Any] | None, path: Path, plt: Any) -> bool:
    """Fault windows, DUT events and physical events as three lanes of one time line."""
    end_ns = run.duration_ns
    end_s = end_ns * 1e-9
    wins: list[tuple[str, float, float]] = []
    for f in run.faults:
        a_ns, b_ns = _window_ns(f, end_ns)
        wins.append((str(f.fault_id), a_ns * 1e-9, min(b_ns, end_ns) * 1e-9))
    phys = list((summary or {}).get("physical_events", []))
    if not wins and not dut.events and not phys:
        return False
    fig, ax = plt.subplots(figsize=(12, 4.6))
    for i, (fid, a, b) in enumerate(wins):
        y = 2.0 + 0.25 * (i % 3) - 0.25
        ax.plot([a, b], [y, y], lw=6, color="tab:orange", solid_capstyle="butt")
        ax.annotate(fid, (a, y), xytext=(2, 4), textcoords="offset points", fontsize=7)
    lanes = ((1.0, dut.events, "tab:blue"), (0.0, phys, "tab:red"))
    tol = 0.04 * max(end_s, 1e-9)
    for y0, evs, color in lanes:
        # events closer than tol share one label (their kinds, one a line), labels alternate above/below
        clusters: list[list[dict[str, Any]]] = []
        for e in sorted(evs, key=lambda e: float(e.get("t_s", 0.0))):
            if clusters and float(e.get("t_s", 0.0)) - float(clusters[-1][0].get("t_s", 0.0)) < tol:
                clusters[-1].append(e)
            else:
                clusters.append([e])
        for n, cl in enumerate(clusters):
            xs = [float(e.get("t_s", 0.0)) for e in cl]
            ax.plot(xs, [y0] * len(xs), "o", color=color, ms=5)
            kinds = list(dict.fromkeys(str(e.get("kind", "")) for e in cl))
            up = n % 2 == 0
            ax.annotate("\n".join(kinds), (xs[0], y0), xytext=(3, 6 if up else -6), textcoords="offset points",
                        fontsize=7, va="bottom" if up else "top")
    ax.set_yticks([0.0, 1.0, 2.0], ["physical", "DUT", "faults"])
    ax.set_ylim(-0.9, 2.8)
    ax.set_xlim(0.0, end_s)
    ax.set_xlabel("sim time [s]")
    ax.grid(alpha=0.3, axis="x")
    title = headline(summary) if summary else "events"
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True
