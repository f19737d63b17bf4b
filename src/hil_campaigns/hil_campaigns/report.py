"""``hil report BAG``: plots, a fault summary table and the credibility index from a campaign bag.

What it writes into ``--out`` (default ``<BAG>_report/``, beside the bag so the bag's own files and
checksum stay untouched):

* ``fig9_<fault>.png`` per fault and ``fig9_overview.png``: the faulted and the clean trace of the
  affected sensor axes with the fault window shaded (FPGA paper Fig. 9);
* ``fig10_flight.png``: the main IMU's acceleration with every fault window, the trajectory and the
  Euler attitude (FPGA paper Fig. 10);
* ``faults.md`` / ``faults.csv``: per fault its onset, duration, the samples labelled, the peak
  deviation faulted vs clean inside the window, and detection by a simple residual check with its
  delay;
* for a closed-loop bag (``dut`` flew the vehicle; :mod:`hil_campaigns.report_dut`): the outcome class
  and the stage times as the FIRST line printed and of ``run_summary.md`` / ``.csv`` (the run summary,
  the estimate's errors against truth, the events), ``dut_estimate.png`` (estimated vs true attitude
  and position), ``dut_status.png`` (innovations and test ratios per estimator instance, gate at 1),
  ``dut_timeline.png`` (fault windows, DUT and physical events);
* over a sweep directory (``index.parquet`` in it; :mod:`hil_campaigns.report_sweep`): the
  sensitivity of the estimate's errors to each swept parameter, ``sensitivity.png`` / ``.md`` / ``.csv``;
* with two or more bags (``hil report BAG_A BAG_B``; :mod:`hil_campaigns.report_compare`): the closed-loop
  runs side by side, ``compare.md`` / ``.csv`` (a summary column and a stage timeline per run) and
  ``compare.png`` (altitude, estimate errors, attitude, IMU in use on one time axis);
* with ``--compare BAG2 --topic T``: ``credibility.md`` / ``.csv``, the performance credibility index
  of FPGA paper eq. 28 per axis between a simulated trace (BAG) and a measured one (BAG2).

Residual check. The residual of a sample is the measurement minus what truth predicts for it
(specific force and body rate in the sensor's FLU axes, the Earth field rotated into the body, the
static pressure, the truth position and velocity); a healthy reference is the clean twin's
residual. A fault is detected at the first sample of its window from which ``n_consec`` samples in
a row (default 1) leave ``mean_clean +- (k * std_clean + floor)`` (default k = 6) on an affected
axis; the delay is that time minus the onset. It is an expert-model style check for the report, not a diagnosis algorithm.
Quantities with no truth prediction (die temperature) use the clean twin itself as reference with
the threshold set from the clean signal's sample-to-sample noise.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_campaigns.bag import BagData, read_bag
from hil_campaigns.bag.writer import incomplete_mark
from hil_campaigns.cli import one_line
from hil_campaigns.errors import CampaignError
from hil_campaigns.graph_events import describe, graph_events, recorder_loss
from hil_campaigns.labels import LabelTable, read_labels
from hil_campaigns.outcome import RUN_SUMMARY_KEY
from hil_common.errors import HilError
from hil_dynamics.models.frames import enu_to_ned, frd_to_flu, quat_to_dcm
from hil_faults.models import catalog

__all__ = [
    "FaultRow",
    "RunData",
    "Trace",
    "credibility_rows",
    "detect",
    "fault_rows",
    "load_run",
    "main",
    "trace",
]

EARTH_RADIUS_M = 6_371_000.0
WGS84_A = 6_378_137.0
WGS84_E2 = 6.69437999014e-3

# quantity -> (faulted topic suffix, clean topic suffix or None, field prefix, axis names, unit, plot scale)
_QUANTITY_TOPICS: dict[str, tuple[str, str | None, str, tuple[str, ...], str, float]] = {
    "accel": ("imu", "imu_clean", "linear_acceleration", ("x", "y", "z"), "m/s^2", 1.0),
    "gyro": ("imu", "imu_clean", "angular_velocity", ("x", "y", "z"), "rad/s", 1.0),
    "mag": ("mag", "mag_clean", "magnetic_field", ("x", "y", "z"), "uT", 1e6),
    "pressure": ("pressure", "pressure_clean", "fluid_pressure", ("p",), "Pa", 1.0),
    "temperature": ("temperature", None, "temperature", ("T",), "degC", 1.0),
    "position": ("fix", "fix_clean", "", ("N", "E", "D"), "m", 1.0),
    "velocity": ("vel", None, "twist.twist.linear", ("N", "E", "D"), "m/s", 1.0),
}


# ====================================================================== data
@dataclass
class Trace:
    """One sensor quantity over time: ``t_ns (N,)`` sample stamps, ``values (N, k)`` in SI units.

    Vector quantities are in the topic's axes (FLU for IMU and magnetometer, NED offsets from the
    first truth sample for GNSS position, NED for GNSS velocity).
    """

    t_ns: NDArray[np.int64]
    values: NDArray[np.float64]
    axes: tuple[str, ...]
    unit: str
    scale: float = 1.0

    @property
    def t_s(self) -> NDArray[np.float64]:
        return self.t_ns.astype(np.float64) * 1e-9


@dataclass
class RunData:
    """What a report needs from a bag: truth, faults, labels and access to the sensor topics."""

    bag: BagData
    faults: list[Any]  # rosbags hil_msgs/FaultCase objects, by fault id order of appearance
    truth: NDArray[np.void] | None
    labels: dict[str, LabelTable] = field(default_factory=dict)
    _tables: dict[str, NDArray[np.void] | None] = field(default_factory=dict)

    def table(self, topic: str) -> NDArray[np.void] | None:
        if topic not in self._tables:
            self._tables[topic] = self.bag.topics[topic].table() if topic in self.bag.topics else None
        return self._tables[topic]

    @property
    def duration_ns(self) -> int:
        ends = [int(td.t_ns[-1]) for td in self.bag.topics.values() if len(td)]
        return max(ends) if ends else 0

    @property
    def home_lla(self) -> tuple[float, float, float] | None:
        if self.truth is None or not len(self.truth):
            return None
        return float(self.truth["lat_deg"][0]), float(self.truth["lon_deg"][0]), float(self.truth["alt_m"][0])


def load_run(path: str | Path) -> RunData:
    """Read a campaign bag (any topic set; missing topics just leave parts of the report out)."""
    bag = read_bag(path)
    faults: dict[str, Any] = {}
    if "/hil/faults/set" in bag.topics:
        for msg in bag["/hil/faults/set"].messages():
            for f in msg.faults:
                faults[f.fault_id] = f
    if not faults and "hil.campaign_yaml" in bag.custom_data:
        from hil_campaigns.bag import blank
        from hil_campaigns.campaign import parse_campaign
        campaign = parse_campaign(bag.custom_data["hil.campaign_yaml"])
        for f in campaign.faults:
            faults[f.fault_id] = blank("hil_msgs/msg/FaultCase", **{
                k: getattr(f, k) for k in ("fault_id", "target", "quantity", "axes_mask", "layer", "mode",
                                           "magnitude", "onset_s", "duration_s")})
    truth = bag["/hil/truth"].table() if "/hil/truth" in bag.topics else None
    labels = {topic: read_labels(td) for topic, td in bag.topics.items()
              if td.msgtype == "hil_msgs/msg/FaultLabel" and len(td)}
    return RunData(bag, list(faults.values()), truth, labels)


def _stamps(table: NDArray[np.void]) -> NDArray[np.int64]:
    return table["header.stamp.sec"].astype(np.int64) * 1_000_000_000 + table["header.stamp.nanosec"].astype(np.int64)


def _lla_to_ned(lat: NDArray[np.float64], lon: NDArray[np.float64], alt: NDArray[np.float64],
                home: tuple[float, float, float]) -> NDArray[np.float64]:
    """Small-area NED offsets from ``home`` (lat, lon, alt) with the WGS84 radii of curvature."""
    lat0 = math.radians(home[0])
    s = math.sin(lat0)
    rn = WGS84_A / math.sqrt(1 - WGS84_E2 * s * s)
    rm = rn * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s)
    north = np.radians(lat - home[0]) * (rm + home[2])
    east = np.radians(lon - home[1]) * (rn + home[2]) * math.cos(lat0)
    return np.stack([north, east, -(alt - home[2])], axis=1)


def trace(run: RunData, target: str, quantity: str, *, clean: bool = False) -> Trace | None:
    """The faulted (or clean) trace of ``target``'s ``quantity``, None when the bag lacks it."""
    if quantity not in _QUANTITY_TOPICS:
        raise CampaignError(f"quantity: {quantity!r} is not one of {', '.join(_QUANTITY_TOPICS)}")
    faulted_sfx, clean_sfx, prefix, axes, unit, scale = _QUANTITY_TOPICS[quantity]
    sfx = clean_sfx if clean else faulted_sfx
    if sfx is None:
        return None
    tab = run.table(f"/hil/{target}/{sfx}")
    if tab is None or not len(tab):
        return None
    t = _stamps(tab)
    if quantity == "position":
        home = run.home_lla or (float(tab["latitude"][0]), float(tab["longitude"][0]), float(tab["altitude"][0]))
        values = _lla_to_ned(tab["latitude"], tab["longitude"], tab["altitude"], home)
    elif quantity == "velocity":
        values = enu_to_ned(np.stack([tab[f"{prefix}.{a}"] for a in "xyz"], axis=1))
    elif len(axes) == 3:
        values = np.stack([tab[f"{prefix}.{a}"] for a in "xyz"], axis=1)
    else:
        values = np.asarray(tab[prefix], dtype=np.float64).reshape(-1, 1)
    return Trace(t, np.asarray(values, dtype=np.float64), axes, unit, scale)


def _quat_rotate_inv(q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotate NED vectors ``v (N,3)`` into body axes with ``q (N,4)`` wxyz (body -> NED)."""
    return np.einsum("nji,nj->ni", quat_to_dcm(q), v)


def _truth_at(run: RunData, name: str, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:
    assert run.truth is not None
    tt = run.truth["t_ns"].astype(np.float64)
    col = np.asarray(run.truth[name], dtype=np.float64)
    tq = t_ns.astype(np.float64)
    if col.ndim == 1:
        return np.interp(tq, tt, col)
    return np.stack([np.interp(tq, tt, col[:, i]) for i in range(col.shape[1])], axis=1)


def predicted(run: RunData, quantity: str, t_ns: NDArray[np.int64]) -> NDArray[np.float64] | None:
    """What truth predicts for ``quantity`` at ``t_ns`` in the trace's axes; None without truth/model."""
    if run.truth is None or not len(run.truth):
        return None
    if quantity == "accel":
        return frd_to_flu(_truth_at(run, "specific_force_frd_mps2", t_ns))
    if quantity == "gyro":
        return frd_to_flu(_truth_at(run, "omega_frd_radps", t_ns))
    if quantity == "mag":
        q = _truth_at(run, "quat_wxyz", t_ns)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        return frd_to_flu(_quat_rotate_inv(q, _truth_at(run, "mag_field_ned_t", t_ns)))
    if quantity == "pressure":
        return _truth_at(run, "ambient_pressure_pa", t_ns).reshape(-1, 1)
    if quantity == "position":
        home = run.home_lla
        assert home is not None
        return _lla_to_ned(_truth_at(run, "lat_deg", t_ns), _truth_at(run, "lon_deg", t_ns),
                           _truth_at(run, "alt_m", t_ns), home)
    if quantity == "velocity":
        return _truth_at(run, "vel_ned_mps", t_ns)
    return None


# ====================================================================== summary table
@dataclass
class FaultRow:
    """One line of the fault summary."""

    fault_id: str
    target: str
    quantity: str
    layer: str
    mode: str
    axes: str
    magnitude: float
    onset_s: float
    duration_s: float
    labelled_samples: int
    first_label_s: float
    peak_deviation: float
    unit: str
    detected: bool
    detection_delay_s: float
    false_alarms: int
    note: str = ""


def _axes_idx(mask: int, n_axes: int) -> list[int]:
    if n_axes == 1:
        return [0]
    idx = [i for i in range(n_axes) if mask & (1 << i)]
    return idx or list(range(n_axes))


def _quantity_of(f: Any) -> str:
    if f.quantity:
        return str(f.quantity)
    kind = catalog.kind_of_target(f.target)
    return catalog.MAIN_QUANTITY.get(kind or "", "")


def _window_ns(f: Any, end_ns: int) -> tuple[int, int]:
    onset = int(round(float(f.onset_s) * 1e9))
    dur = float(f.duration_s)
    return onset, (onset + int(round(dur * 1e9)) if dur > 0 else end_ns + 1)


def detect(t_ns: NDArray[np.int64], residual: NDArray[np.float64], healthy: NDArray[np.float64],
           window: tuple[int, int], *, k: float = 6.0, floor: float = 0.0, n_consec: int = 1,
           others: Sequence[tuple[int, int]] = ()) -> tuple[bool, float, int]:
    """Residual check: ``(detected, delay_s, false_alarms)`` for one fault window.

    ``residual (N, a)`` of the faulted samples, ``healthy (M, a)`` the clean twin's residual that sets
    the band ``mean +- (k std + floor)`` per axis. A detection is ``n_consec`` out-of-band samples in a
    row; the first one inside ``window`` gives the delay. Runs starting outside ``window`` and outside
    the ``others`` windows (the other faults on the same signal) count as false alarms.
    """
    if residual.size == 0 or healthy.size == 0:
        return False, math.nan, 0
    mu = np.nanmean(healthy, axis=0)
    band = k * np.nanstd(healthy, axis=0) + floor
    out = np.any(np.abs(residual - mu) > band, axis=1)
    # run_len[i]: out-of-band samples in a row starting at i
    n = out.shape[0]
    idx = np.arange(n)
    false_at = np.flatnonzero(~out)
    nxt = np.searchsorted(false_at, idx, side="left")
    next_false = np.where(nxt < false_at.size, false_at[np.minimum(nxt, max(false_at.size - 1, 0))], n) \
        if false_at.size else np.full(n, n)
    run_len = np.where(out, next_false - idx, 0)
    starts = np.flatnonzero((run_len >= n_consec) & np.concatenate(([True], ~out[:-1])))
    # a run that is already going when the window opens is detected at the onset
    inside = (t_ns >= window[0]) & (t_ns < window[1])
    hit = np.flatnonzero(inside & (run_len >= n_consec))
    detected = hit.size > 0
    delay = float(t_ns[hit[0]] - window[0]) * 1e-9 if detected else math.nan
    faulty = inside.copy()
    for a, b in others:
        faulty |= (t_ns >= a) & (t_ns < b)
    false_alarms = int(np.count_nonzero(~faulty[starts]))
    return detected, delay, false_alarms


def _pair(a: Trace, b: Trace) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    t, ia, ib = np.intersect1d(a.t_ns, b.t_ns, assume_unique=False, return_indices=True)
    return t, a.values[ia], b.values[ib]


def fault_rows(run: RunData, *, k: float = 6.0, n_consec: int = 1) -> list[FaultRow]:
    """The summary table: one :class:`FaultRow` per fault of the run."""
    rows: list[FaultRow] = []
    end_ns = run.duration_ns
    # the windows of every measurement fault per signal, padded by 50 ms (sensor dynamics, averaging)
    pad = 50_000_000
    windows: dict[tuple[str, str], list[tuple[str, int, int]]] = {}
    for g in run.faults:
        a, b = _window_ns(g, end_ns)
        windows.setdefault((g.target, _quantity_of(g)), []).append((g.fault_id, a - pad, b + pad))
    for f in run.faults:
        quantity = _quantity_of(f)
        window = _window_ns(f, end_ns)
        label = run.labels.get(f"/hil/{f.target}/label")
        lab = label.of(f.fault_id) if label is not None else np.zeros(0, bool)
        first_label = float(label.t_ns[lab][0]) * 1e-9 if label is not None and lab.any() else math.nan
        row = FaultRow(f.fault_id, f.target, quantity, f.layer, f.mode, _axes_names(f.axes_mask), float(f.magnitude),
                       float(f.onset_s), float(f.duration_s), int(lab.sum()), first_label, math.nan,
                       _QUANTITY_TOPICS.get(quantity, ("", None, "", (), "", 1.0))[4], False, math.nan, 0)
        rows.append(row)
        if quantity not in _QUANTITY_TOPICS:
            row.note = f"quantity {quantity!r} not traced"
            continue
        faulted = trace(run, f.target, quantity)
        clean = trace(run, f.target, quantity, clean=True)
        if faulted is None:
            row.note = "no faulted topic in the bag"
            continue
        axes = _axes_idx(int(f.axes_mask), faulted.values.shape[1])
        if clean is not None:
            t, u_f, u_c = _pair(faulted, clean)
            sel = (t >= window[0]) & (t < window[1])
            if sel.any():
                row.peak_deviation = float(np.max(np.abs(u_f[sel][:, axes] - u_c[sel][:, axes])))
        ref_f = predicted(run, quantity, faulted.t_ns)
        if ref_f is not None and clean is not None:
            ref_c = predicted(run, quantity, clean.t_ns)
            assert ref_c is not None
            res_f = (faulted.values - ref_f)[:, axes]
            res_c = (clean.values - ref_c)[:, axes]
            floor = 0.0
        elif clean is not None:  # no truth model: the clean twin is the reference
            t, u_f, u_c = _pair(faulted, clean)
            res_f, res_c = (u_f - u_c)[:, axes], np.diff(u_c[:, axes], axis=0) / math.sqrt(2)
            faulted = Trace(t, u_f, faulted.axes, faulted.unit)
            floor = 0.0
        else:
            row.note = "no clean twin: no residual reference"
            continue
        if f.layer != "measurement":
            row.note = f"{f.layer} fault: acts on {'bus frames' if f.layer == 'communication' else 'the receiver'}"
        others = [(a, b) for fid, a, b in windows.get((f.target, quantity), []) if fid != f.fault_id]
        row.detected, row.detection_delay_s, row.false_alarms = detect(
            faulted.t_ns, res_f, res_c, window, k=k, floor=floor, n_consec=n_consec, others=others)
    return rows


def _axes_names(mask: int) -> str:
    names = "".join(a for i, a in enumerate("xyz") if int(mask) & (1 << i))
    return names or "all"


_COLUMNS = ("fault_id", "target", "quantity", "layer", "mode", "axes", "magnitude", "onset_s", "duration_s",
            "labelled_samples", "first_label_s", "peak_deviation", "unit", "detected", "detection_delay_s",
            "false_alarms", "note")


def _fmt(v: Any) -> str:
    """A table cell: '' for None and NaN, yes/no, 6 significant digits, lists in brackets."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def write_tables(rows: Sequence[FaultRow], out: Path, title: str) -> tuple[Path, Path]:
    """``faults.md`` and ``faults.csv`` in ``out``."""
    csv_path, md_path = out / "faults.csv", out / "faults.md"
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(_COLUMNS)
        for r in rows:
            w.writerow([_fmt(getattr(r, c)) for c in _COLUMNS])
    lines = [f"# Fault summary: {title}", "",
             "| " + " | ".join(_COLUMNS) + " |", "|" + "---|" * len(_COLUMNS)]
    lines += ["| " + " | ".join(_fmt(getattr(r, c)) for c in _COLUMNS) + " |" for r in rows]
    if not rows:
        lines.append("(no faults in this run)")
    lines += ["", "peak_deviation: max |faulted - clean| on the fault's axes inside its window. detected / "
              "detection_delay_s: residual check (measurement - truth prediction outside the clean twin's "
              "mean +- k std, k = 6 by default; see hil_campaigns.report). false_alarms: out-of-band runs "
              "outside every fault window of the signal (windows padded by 50 ms)."]
    md_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return md_path, csv_path


# ====================================================================== credibility (eq. 28)
def credibility_rows(sim: Trace, exp: Trace, t0_s: float | None = None,
                     t1_s: float | None = None) -> list[dict[str, float | str]]:
    """Eq. 28 per axis between a simulated trace and a measured (experimental) one.

    Both traces are cut to ``t0_s .. t1_s`` (default: their common time span);
    ``hil_campaigns.credibility.credibility`` computes the performance parameter (RMS deviation
    about the mean), the error, the 10 % threshold and eta per axis.
    """
    from hil_campaigns.credibility import credibility

    lo = max(sim.t_s[0], exp.t_s[0]) if t0_s is None else t0_s
    hi = min(sim.t_s[-1], exp.t_s[-1]) if t1_s is None else t1_s
    s_sel = (sim.t_s >= lo) & (sim.t_s <= hi)
    e_sel = (exp.t_s >= lo) & (exp.t_s <= hi)
    if s_sel.sum() < 2 or e_sel.sum() < 2:
        raise CampaignError(f"credibility: the traces do not overlap in {lo:g}..{hi:g} s (check --t0/--t1)")
    res = credibility(sim.values[s_sel], exp.values[e_sel])
    return [{"axis": axis, "sigma_sim": float(res.sigma_sim[i]), "sigma_exp": float(res.sigma_meas[i]),
             "error": float(res.error[i]), "threshold": float(res.threshold[i]), "eta": float(res.index[i])}
            for i, axis in enumerate(sim.axes)]


# ====================================================================== plots
def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _shade(ax: Any, f: Any, end_ns: int, color: str = "tab:orange") -> None:
    a, b = _window_ns(f, end_ns)
    ax.axvspan(a * 1e-9, min(b, end_ns) * 1e-9, color=color, alpha=0.2, lw=0)


def plot_fault(run: RunData, f: Any, path: Path, *, margin_s: float = 2.0) -> bool:
    """Fig. 9 style plot of one fault; False when its quantity has no trace in the bag."""
    quantity = _quantity_of(f)
    if quantity not in _QUANTITY_TOPICS:
        return False
    faulted = trace(run, f.target, quantity)
    if faulted is None:
        return False
    clean = trace(run, f.target, quantity, clean=True)
    plt = _plt()
    axes = _axes_idx(int(f.axes_mask), faulted.values.shape[1])
    end_ns = run.duration_ns
    a, b = _window_ns(f, end_ns)
    pad = max(margin_s, 0.5 * (min(b, end_ns) - a) * 1e-9)
    lo, hi = a * 1e-9 - pad, min(b, end_ns) * 1e-9 + pad
    fig, axs = plt.subplots(len(axes), 1, figsize=(8, 2.2 * len(axes) + 0.6), sharex=True, squeeze=False)
    for row, i in enumerate(axes):
        ax = axs[row, 0]
        for tr, style in ((clean, dict(color="tab:blue", lw=0.8, label="clean")),
                          (faulted, dict(color="tab:red", lw=0.8, label="faulted"))):
            if tr is None:
                continue
            sel = (tr.t_s >= lo) & (tr.t_s <= hi)
            ax.plot(tr.t_s[sel], tr.values[sel, i] * tr.scale, **style)
        _shade(ax, f, end_ns)
        ax.set_ylabel(f"{quantity} {faulted.axes[i]} [{faulted.unit}]")
        ax.grid(alpha=0.3)
    axs[0, 0].legend(loc="upper right", fontsize=8)
    axs[0, 0].set_title(f"{f.fault_id}: {f.target} {quantity} {f.mode} ({f.layer}), magnitude {f.magnitude:g}")
    axs[-1, 0].set_xlabel("sim time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def plot_overview(run: RunData, path: Path) -> bool:
    """All faults on one page, one panel each (the layout of FPGA paper Fig. 9 a-h)."""
    items = []
    for f in run.faults:
        q = _quantity_of(f)
        tr = trace(run, f.target, q) if q in _QUANTITY_TOPICS else None
        if tr is not None:
            items.append((f, q, tr, trace(run, f.target, q, clean=True)))
    if not items:
        return False
    plt = _plt()
    cols = 2 if len(items) > 1 else 1
    nrows = math.ceil(len(items) / cols)
    fig, axs = plt.subplots(nrows, cols, figsize=(6 * cols, 2.4 * nrows + 0.4), squeeze=False)
    end_ns = run.duration_ns
    for n, (f, q, tr, clean) in enumerate(items):
        ax = axs[n // cols, n % cols]
        i = _axes_idx(int(f.axes_mask), tr.values.shape[1])[0]
        a, b = _window_ns(f, end_ns)
        pad = max(2.0, 0.5 * (min(b, end_ns) - a) * 1e-9)
        lo, hi = a * 1e-9 - pad, min(b, end_ns) * 1e-9 + pad
        for trace_, color in ((clean, "tab:blue"), (tr, "tab:red")):
            if trace_ is None:
                continue
            sel = np.flatnonzero((trace_.t_s >= lo) & (trace_.t_s <= hi))
            sel = sel[::max(1, sel.size // 20_000)]
            ax.plot(trace_.t_s[sel], trace_.values[sel, i] * trace_.scale, color=color, lw=0.6)
        _shade(ax, f, end_ns)
        ax.set_xlim(lo, hi)
        ax.set_title(f"({chr(97 + n) if n < 26 else n}) {f.mode} - {f.target} {q} {tr.axes[i]}", fontsize=9)
        ax.set_ylabel(tr.unit, fontsize=8)
        ax.grid(alpha=0.3)
    for n in range(len(items), nrows * cols):
        axs[n // cols, n % cols].axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def plot_flight(run: RunData, path: Path) -> bool:
    """Fig. 10 style: (a) main IMU acceleration with the fault windows, (b) trajectory, (c) attitude."""
    if run.truth is None or not len(run.truth):
        return False
    plt = _plt()
    t_s = run.truth["t_ns"].astype(np.float64) * 1e-9
    pos = np.asarray(run.truth["pos_ned_m"], dtype=np.float64)
    rpy = np.degrees(np.asarray(run.truth["euler_rpy_rad"], dtype=np.float64))
    imus = sorted({t.split("/")[2] for t in run.bag.topics if t.endswith("/imu") and t.count("/") == 3})
    fig = plt.figure(figsize=(12, 8))
    ax_a = fig.add_subplot(2, 2, (1, 2))
    end_ns = run.duration_ns
    if imus:
        acc = trace(run, imus[0], "accel")
        if acc is not None:
            stride = max(1, acc.t_ns.size // 30_000)
            for i, c in enumerate(("tab:red", "tab:green", "tab:blue")):
                ax_a.plot(acc.t_s[::stride], acc.values[::stride, i], color=c, lw=0.6, label=f"a_{acc.axes[i]}")
            ax_a.legend(loc="upper right", fontsize=8)
            ax_a.set_ylabel(f"{imus[0]} accel [m/s^2]")
    for f in run.faults:
        _shade(ax_a, f, end_ns)
    ax_a.set_title("(a) acceleration with the fault windows shaded")
    ax_a.set_xlabel("sim time [s]")
    ax_a.grid(alpha=0.3)
    ax_b = fig.add_subplot(2, 2, 3, projection="3d")
    ax_b.plot(pos[:, 1], pos[:, 0], -pos[:, 2], color="k", lw=1)
    ax_b.set_xlabel("E [m]")
    ax_b.set_ylabel("N [m]")
    ax_b.set_zlabel("up [m]")
    ax_b.set_title("(b) trajectory")
    ax_c = fig.add_subplot(2, 2, 4)
    for i, name in enumerate(("roll", "pitch", "yaw")):
        ax_c.plot(t_s, rpy[:, i], lw=0.8, label=name)
    for f in run.faults:
        _shade(ax_c, f, end_ns)
    ax_c.set_title("(c) Euler attitude")
    ax_c.set_xlabel("sim time [s]")
    ax_c.set_ylabel("[deg]")
    ax_c.legend(fontsize=8)
    ax_c.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


# ====================================================================== CLI
def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil report", description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", type=Path, nargs="+", help="rosbag2 directory written by hil run (or any bag with /hil "
                    "topics), or a sweep directory written by hil sweep (the sensitivity report); two or more "
                    "closed-loop bags: the runs side by side (hil_campaigns.report_compare)")
    ap.add_argument("--out", type=Path, default=None, help="output directory (default: <BAG>_report)")
    ap.add_argument("--compare", type=Path, default=None, metavar="BAG2",
                    help="measured/experimental bag for the credibility index (eq. 28)")
    ap.add_argument("--topic", default=None, help="topic to compare, e.g. /hil/imu0/imu (with --compare)")
    ap.add_argument("--topic2", default=None, help="topic in BAG2 (default: --topic)")
    ap.add_argument("--quantity", default=None, help="quantity on the topic: accel|gyro|mag|pressure|... "
                    "(default: the topic's main one)")
    ap.add_argument("--t0", type=float, default=None, help="compare (sweep: take the errors) from this sim time [s]")
    ap.add_argument("--t1", type=float, default=None, help="compare (sweep: take the errors) up to this sim time [s]")
    ap.add_argument("--k", type=float, default=6.0, help="residual check band in clean-twin std (default 6)")
    ap.add_argument("--n-consec", type=int, default=1, help="out-of-band samples in a row for a detection (default 1)")
    ap.add_argument("--no-plots", action="store_true", help="tables only")
    args = ap.parse_args(list(argv) if argv is not None else None)
    if len(args.bag) > 1:
        return _side_by_side(args)
    args.bag = args.bag[0]
    try:
        from hil_campaigns import report_sweep

        if report_sweep.is_sweep_dir(args.bag):
            rows_s, paths = report_sweep.sensitivity(args.bag, args.out, t0_s=args.t0, t1_s=args.t1,
                                                     plots=not args.no_plots)
            print(f"sensitivity of {args.bag}: {len({r.param for r in rows_s})} parameters, {len(rows_s)} levels; "
                  "wrote " + ", ".join(str(p) for p in paths))
            line, table = report_sweep.outcome_table(args.bag, args.out)  # from the index alone
            print(f"{line}; wrote " + ", ".join(str(p) for p in table))
            return 0
        run = load_run(args.bag)  # an unreadable bag: read_bag's CampaignError naming it
        mark = incomplete_mark(run.bag.custom_data)
        if mark is not None:  # first line of the report: results past the time reached mean nothing
            print(f"INCOMPLETE bag: the run stopped at t = {mark.get('t_reached_s')} s ({mark.get('reason')}); "
                  "faults after that time were not run")
        for event in graph_events(run.bag.custom_data):  # a node of the launched graph died: say so first too
            print(f"GRAPH EVENT: {describe(event)}; data after that time lack that node")
        lost = recorder_loss(run.bag.custom_data)
        if lost:  # the recorder could not keep up (no flow control): the data have holes
            print(f"LOSSY bag: {sum(lost.values())} samples missing from their topics' grids ("
                  + ", ".join(f"{t}: {n}" for t, n in sorted(lost.items())) + ")")
        out = args.out or args.bag.with_name(args.bag.name + "_report")
        out.mkdir(parents=True, exist_ok=True)
        if args.n_consec < 1 or not args.k > 0:
            raise CampaignError(f"--k must be > 0 and --n-consec >= 1, got {args.k}, {args.n_consec}")
        rows = fault_rows(run, k=args.k, n_consec=args.n_consec)
        written = list(write_tables(rows, out, str(args.bag)))
        first = _closed_loop(run, out, str(args.bag), written, rows, plots=not args.no_plots)
        if not args.no_plots:
            for f in run.faults:
                p = out / f"fig9_{_safe(f.fault_id)}.png"
                if plot_fault(run, f, p):
                    written.append(p)
            for p, fn in ((out / "fig9_overview.png", plot_overview), (out / "fig10_flight.png", plot_flight)):
                if fn(run, p):
                    written.append(p)
        if args.compare is not None:
            written += _compare(run, args, out)
    except HilError as exc:
        print(f"hil report: {one_line(str(exc))}", file=sys.stderr)
        return 2
    if first:
        print(first)
    print(f"report of {args.bag}: {len(rows)} faults, {sum(r.detected for r in rows)} detected; wrote "
          + ", ".join(str(p) for p in written))
    return 0


def _side_by_side(args: argparse.Namespace) -> int:
    """``hil report BAG_A BAG_B [...]``: :func:`hil_campaigns.report_compare.compare`, the table printed."""
    from hil_campaigns import report_compare

    if args.compare is not None or args.topic is not None:
        print("hil report: --compare/--topic take one bag (BAG --compare BAG2); several bags are put side by side",
              file=sys.stderr)
        return 2
    try:
        table, written = report_compare.compare(args.bag, args.out, plots=not args.no_plots)
    except HilError as exc:
        print(f"hil report: {one_line(str(exc))}", file=sys.stderr)
        return 2
    print(table)
    print(f"side by side: {len(args.bag)} runs; wrote " + ", ".join(str(p) for p in written))
    return 0


def _closed_loop(run: RunData, out: Path, title: str, written: list[Path], rows: Sequence[FaultRow], *,
                 plots: bool) -> str:
    """The closed-loop part (``hil_campaigns.report_dut``): the headline ('' for an open-loop bag) and the
    notes on faults the DUT cannot see, the run summary tables and the DUT figures (appended to ``written``)."""
    from hil_campaigns import report_dut

    summary = report_dut.run_summary(run)
    dut = report_dut.load_dut(run)
    if summary is None and dut is None:
        return ""
    errors = report_dut.estimate_errors(run, dut) if dut is not None else dict.fromkeys(report_dut.ERROR_KEYS, math.nan)
    if summary is None:
        summary = {"outcome": f"unknown (no {RUN_SUMMARY_KEY} in the bag metadata)"}
    # dut path message: the reference DUT reads the sensor messages, so a bus or receiver fault that leaves
    # them untouched (peak deviation 0) cannot change the flight; dut path chip (the bag has the drivers'
    # counters, closedloop_chip.CHIP_PATH_KEY): a bus fault acts on the bytes the DUT's drivers read
    chip = run.bag.custom_data.get("hil.chip_path")
    if chip is None:
        notes = [f"fault {r.fault_id} ({r.layer} layer, {r.mode}): the DUT reads the sensor messages (dut path: "
                 f"message) and they carry no trace of it (peak deviation 0 in its window); its effect on the "
                 f"flight needs the chip-level DUT path (dut path: chip)"
                 for r in rows if r.layer != "measurement" and r.peak_deviation == 0.0]
    else:
        notes = [f"fault {r.fault_id} ({r.layer} layer, {r.mode}): acts on the bus bytes the DUT's drivers read "
                 f"(dut path: chip); drivers: {_driver_note(chip)}" for r in rows if r.layer == "communication"]
    written += report_dut.write_summary_tables(summary, errors, out, title, notes)
    if plots and dut is not None:
        plt = _plt()
        for name, fn in (("dut_estimate.png", report_dut.plot_estimate), ("dut_status.png", report_dut.plot_status)):
            if fn(run, dut, out / name, plt):
                written.append(out / name)
        if report_dut.plot_timeline(run, dut, summary, out / "dut_timeline.png", plt):
            written.append(out / "dut_timeline.png")
    return "\n".join([report_dut.headline(summary)] + [f"note: {n}" for n in notes])


def driver_counters(text: str | None) -> dict[str, str] | None:
    """Per driver instance of a chip-path bag's ``hil.chip_path`` entry, its non-zero counters as text
    (``'999/15000 delivered (resets 60, timeouts 1)'``); None for a message-path bag or unreadable JSON."""
    if text is None:
        return None
    try:
        drivers = json.loads(text).get("drivers", {})
    except (ValueError, AttributeError):
        return None
    rows = {}
    for name, c in drivers.items():
        errs = ", ".join(f"{k} {v}" for k, v in c.items() if v and k not in ("cycles", "delivered"))
        rows[str(name)] = f"{c.get('delivered', 0)}/{c.get('cycles', 0)} delivered" + (f" ({errs})" if errs else "")
    return rows


def _driver_note(text: str) -> str:
    """The non-zero driver counters of a chip-path bag's ``hil.chip_path`` entry, one instance after another."""
    rows = driver_counters(text)
    if rows is None:
        return "counters unreadable"
    return "; ".join(f"{name} {counts}" for name, counts in rows.items())


def _compare(run: RunData, args: argparse.Namespace, out: Path) -> list[Path]:
    if not args.topic:
        raise CampaignError("--compare needs --topic (e.g. /hil/imu0/imu)")
    other = load_run(args.compare)
    topic2 = args.topic2 or args.topic
    parts = args.topic.strip("/").split("/")
    parts2 = topic2.strip("/").split("/")
    if len(parts) != 3 or len(parts2) != 3:
        raise CampaignError(f"--topic: {args.topic!r} must read /hil/<sensor>/<name>")
    by_suffix = {v[0]: q for q, v in reversed(_QUANTITY_TOPICS.items())}
    by_suffix.update({v[1]: q for q, v in _QUANTITY_TOPICS.items() if v[1]})
    quantity = args.quantity or by_suffix.get(parts[2])
    if quantity not in _QUANTITY_TOPICS:
        raise CampaignError(f"--quantity: cannot tell the quantity of {args.topic}; one of {', '.join(_QUANTITY_TOPICS)}")
    clean_s, clean_e = parts[2].endswith("_clean"), parts2[2].endswith("_clean")
    sim = trace(run, parts[1], quantity, clean=clean_s)
    exp = trace(other, parts2[1], quantity, clean=clean_e)
    if sim is None or exp is None:
        raise CampaignError(f"credibility: {args.topic} or {topic2} is missing from its bag")
    rows = credibility_rows(sim, exp, args.t0, args.t1)
    mean_eta = float(np.mean([float(r["eta"]) for r in rows]))
    csv_path, md_path = out / "credibility.csv", out / "credibility.md"
    keys = ("axis", "sigma_sim", "sigma_exp", "error", "threshold", "eta")
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow([_fmt(r[k]) for k in keys])
        w.writerow(["mean", "", "", "", "", _fmt(mean_eta)])
    lines = [f"# Credibility index (FPGA paper eq. 28): {args.topic} in {args.bag} vs {topic2} in {args.compare}",
             "", "| axis | sigma sim | sigma exp | error e_p | threshold eps_p | eta_p |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['axis']} | {_fmt(r['sigma_sim'])} | {_fmt(r['sigma_exp'])} | {_fmt(r['error'])} | "
              f"{_fmt(r['threshold'])} | {float(r['eta']) * 100:.4f} % |" for r in rows]
    lines += ["", f"mean eta = {mean_eta * 100:.4f} % (passing mark 60 %)"]
    md_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [md_path, csv_path]


if __name__ == "__main__":
    sys.exit(main())
