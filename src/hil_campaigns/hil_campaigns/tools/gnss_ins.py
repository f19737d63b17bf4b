"""``hil gnss-ins BAG [BAG ...]``: loosely coupled GNSS/INS analysis of recorded runs (ADAHRS Table 5).

For each bag (one run, one receiver filter): the IMU topic (``/hil/<imu>/imu``, sensor_msgs/Imu in
FLU, the faulted samples by default) drives the strapdown INS of
:mod:`hil_sensors.models.gnss_constellation.ins`, the receiver's ``/hil/<gnss>/fix`` (NavSatFix,
with its covariance), ``/vel`` (ENU twist) and ``/status`` (GnssStatus: fix type, receiver filter)
update it, and ``/hil/truth`` (VehicleState) gives the reference. The INS is aligned from the truth
at the first IMU sample (a fault-sensitivity analysis starts from an aligned system). The faults
come from ``/hil/faults/set``; each one's active samples are evaluated with ``FaultCase.active``
(windows and intermittency as the models applied them).

Report: per fault and receiver filter, the RMS and maximum of the integrated solution's 3D
position error and speed error over the fault's active samples (at the INS rate), the same for the
receiver alone (at its fixes), and a ``no fault`` row (samples with no fault active). ``--json``
writes the numbers. Frames: everything in the flat-earth NED frame about the first truth sample.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_sensors.errors import SensorError
from hil_sensors.models.gnss_constellation.ins import GnssFixes, InsParams, LooselyCoupledIns

__all__ = ["FaultWindow", "RunAnalysis", "analyse_bag", "format_table", "main"]

_FLU_TO_FRD = np.array([1.0, -1.0, -1.0])


@dataclass
class FaultWindow:
    """One fault's statistics in one run."""

    fault_id: str
    target: str
    mode: str
    onset_s: float
    duration_s: float
    samples: int = 0
    pos_rms_m: float = math.nan
    pos_max_m: float = math.nan
    speed_rms_mps: float = math.nan
    speed_max_mps: float = math.nan
    gnss_pos_rms_m: float = math.nan
    gnss_fixes: int = 0

    def label(self) -> str:
        end = "end" if self.duration_s == 0 else f"{self.onset_s + self.duration_s:g} s"
        return f"{self.fault_id} ({self.mode}, {self.onset_s:g} s-{end})"


@dataclass
class RunAnalysis:
    """The analysis of one bag."""

    bag: str
    receiver_filter: str
    fidelity: str
    gnss: str
    imu: str
    duration_s: float
    windows: list[FaultWindow] = field(default_factory=list)
    t_ns: NDArray[np.int64] | None = None
    pos_err_m: NDArray[np.float64] | None = None  # (K,) 3D error of the integrated solution
    speed_err_mps: NDArray[np.float64] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"bag": self.bag, "receiver_filter": self.receiver_filter, "fidelity": self.fidelity,
                "gnss": self.gnss, "imu": self.imu, "duration_s": self.duration_s,
                "faults": [dict(w.__dict__) for w in self.windows]}


def _stamps(table: Any) -> NDArray[np.int64]:
    return (table["header.stamp.sec"].astype(np.int64) * 1_000_000_000
            + table["header.stamp.nanosec"].astype(np.int64))


def _find(topics: dict[str, str], suffix: str, msgtype: str, name: str | None) -> str:
    if name is not None:
        topic = f"/hil/{name}/{suffix}"
        if topic not in topics:
            raise SensorError(f"bag: no topic {topic}; topics: {', '.join(sorted(topics))}")
        return topic
    cands = sorted(t for t, ty in topics.items() if ty == msgtype and t.endswith(f"/{suffix}") and t.startswith("/hil/"))
    if not cands:
        raise SensorError(f"bag: no /hil/<sensor>/{suffix} topic of type {msgtype}")
    if len(cands) > 1:
        raise SensorError(f"bag: several {suffix} topics {cands}; choose one with --gnss/--imu")
    return cands[0]


def _rms(x: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def analyse_bag(path: str | Path, gnss: str | None = None, imu: str | None = None, clean_imu: bool = False,
                params: InsParams | None = None) -> RunAnalysis:
    """Run the GNSS/INS filter on one bag and evaluate it per fault (see the module docstring)."""
    from hil_campaigns.bag import read_bag
    from hil_dynamics.models.environment import gravity_wgs84_mps2, lla_to_ned
    from hil_faults.models.fault import FaultCase

    p = Path(path)
    params = params or InsParams()
    try:
        head = read_bag(p, topics=["/hil/faults/set"])
    except Exception as exc:  # rosbags / FaultError: name the bag
        raise SensorError(f"bag {p}: cannot read: {exc}") from None
    from rosbags.highlevel import AnyReader  # topic list without loading messages

    with AnyReader([p]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
    g_base = _find(topics, "status", "hil_msgs/msg/GnssStatus", gnss).rsplit("/", 1)[0]
    i_topic = _find(topics, "imu", "sensor_msgs/msg/Imu", imu)
    if clean_imu:
        i_topic += "_clean"
    want = ["/hil/truth", i_topic, f"{g_base}/fix", f"{g_base}/vel", f"{g_base}/status"]
    missing = [t for t in want if t not in topics]
    if missing:
        raise SensorError(f"bag {p}: missing topics {missing}")
    data = read_bag(p, topics=want)
    truth = data["/hil/truth"].table()
    imu_tab = data[i_topic].table()
    fix = data[f"{g_base}/fix"].table()
    vel = data[f"{g_base}/vel"].table()
    if truth is None or imu_tab is None or fix is None or vel is None:
        raise SensorError(f"bag {p}: truth, IMU, fix and vel messages must have fixed layouts")
    status = data[f"{g_base}/status"].messages()
    # ---- reference frame: flat-earth NED about the first truth sample
    ref = np.array([truth["lat_deg"][0], truth["lon_deg"][0], truth["alt_m"][0]])
    t_truth = _stamps(truth)
    truth_ned = lla_to_ned(np.column_stack([truth["lat_deg"], truth["lon_deg"], truth["alt_m"]]), ref)
    # ---- IMU (FLU -> FRD)
    t_imu = _stamps(imu_tab)
    f_frd = np.column_stack([imu_tab[f"linear_acceleration.{a}"] for a in "xyz"]) * _FLU_TO_FRD
    w_frd = np.column_stack([imu_tab[f"angular_velocity.{a}"] for a in "xyz"]) * _FLU_TO_FRD
    # ---- receiver fixes
    t_fix = _stamps(fix)
    lla = np.column_stack([fix["latitude"], fix["longitude"], fix["altitude"]])
    ok_lla = np.all(np.isfinite(lla), axis=1)
    pos_ned = np.full((t_fix.size, 3), np.nan)
    if ok_lla.any():
        pos_ned[ok_lla] = lla_to_ned(lla[ok_lla], ref)
    cov = np.asarray(fix["position_covariance"], float).reshape(-1, 9)
    known = np.asarray(fix["position_covariance_type"]) > 0
    pos_sig = np.where(known[:, None], np.sqrt(np.abs(cov[:, [0, 4, 8]])), np.nan)
    t_vel = _stamps(vel)
    v_enu = np.column_stack([vel[f"twist.twist.linear.{a}"] for a in "xyz"])
    v_ned = np.column_stack([v_enu[:, 1], v_enu[:, 0], -v_enu[:, 2]])
    vcov = np.asarray(vel["twist.covariance"], float).reshape(-1, 36)
    v_sig = np.where(vcov[:, [0, 7, 14]] >= 0, np.sqrt(np.abs(vcov[:, [0, 7, 14]])), np.nan)
    fix_vel = np.full((t_fix.size, 3), np.nan)
    fix_vsig = np.full((t_fix.size, 3), np.nan)
    idx = np.searchsorted(t_vel, t_fix)
    hit = (idx < t_vel.size) & (t_vel[np.minimum(idx, t_vel.size - 1)] == t_fix)
    fix_vel[hit] = v_ned[idx[hit]]
    fix_vsig[hit] = v_sig[idx[hit]]
    st_t = np.array([int(m.t_ns) for m in status], dtype=np.int64)
    st_fix = np.array([int(m.fix_type) for m in status], dtype=np.int64)
    fix_type = np.zeros(t_fix.size, np.int64)
    j = np.searchsorted(st_t, t_fix)
    hit = (j < st_t.size) & (st_t[np.minimum(j, st_t.size - 1)] == t_fix)
    fix_type[hit] = st_fix[j[hit]]
    receiver_filter = status[0].receiver_filter if status else "?"
    fidelity = status[0].fidelity if status else "?"
    fixes = GnssFixes(t_fix, pos_ned, fix_vel, pos_sig, fix_vsig, fix_type)
    # ---- align and run
    k0 = int(np.searchsorted(t_truth, t_imu[0]))
    k0 = min(k0, t_truth.size - 1)
    g = float(gravity_wgs84_mps2(ref[0], ref[2]))
    ins = LooselyCoupledIns(params, g, truth_ned[k0], truth["vel_ned_mps"][k0], truth["quat_wxyz"][k0])
    res = ins.run(t_imu, f_frd, w_frd, fixes)
    # ---- errors against the truth at the INS epochs
    tt = res.t_ns.astype(np.float64)
    tr_pos = np.column_stack([np.interp(tt, t_truth, truth_ned[:, i]) for i in range(3)])
    tr_vel = np.column_stack([np.interp(tt, t_truth, truth["vel_ned_mps"][:, i]) for i in range(3)])
    pos_err = np.linalg.norm(res.pos_ned_m - tr_pos, axis=1)
    spd_err = np.linalg.norm(res.vel_ned_mps - tr_vel, axis=1)
    fx_tr = np.column_stack([np.interp(t_fix.astype(float), t_truth, truth_ned[:, i]) for i in range(3)])
    gnss_err = np.linalg.norm(pos_ned - fx_tr, axis=1)
    gnss_ok = fix_type >= 2
    # ---- fault windows
    faults: list[Any] = []
    fs = head.topics.get("/hil/faults/set")
    if fs is not None and len(fs):
        for m in fs.messages()[-1].faults:
            faults.append(FaultCase(
                fault_id=m.fault_id, target=m.target, quantity=m.quantity, axes_mask=int(m.axes_mask), layer=m.layer,
                mode=m.mode, magnitude=float(m.magnitude),
                params=dict(zip(list(m.param_keys), [float(v) for v in m.param_values], strict=True)),
                profile=m.profile or "step", profile_time_s=float(m.profile_time_s), onset_s=float(m.onset_s),
                duration_s=float(m.duration_s), intermittency=m.intermittency or "none", period_s=float(m.period_s),
                duty=float(m.duty), rate_hz=float(m.rate_hz), seed=int(m.seed)))
    out = RunAnalysis(str(p), receiver_filter, fidelity, g_base.rsplit("/", 1)[-1], i_topic.split("/")[2],
                      float((res.t_ns[-1] - res.t_ns[0]) * 1e-9), t_ns=res.t_ns, pos_err_m=pos_err,
                      speed_err_mps=spd_err)
    any_active = np.zeros(res.t_ns.size, bool)
    any_fix = np.zeros(t_fix.size, bool)
    for f in faults:
        act = np.asarray(f.active(res.t_ns), bool)
        act_fix = np.asarray(f.active(t_fix), bool)
        any_active |= act
        any_fix |= act_fix
        out.windows.append(_window(f.label(), f.target, f.mode, f.onset_s, f.duration_s, act, pos_err, spd_err,
                                   act_fix & gnss_ok, gnss_err))
    out.windows.append(_window("no fault", "", "none", 0.0, 0.0, ~any_active, pos_err, spd_err,
                               ~any_fix & gnss_ok, gnss_err))
    return out


def _window(fid: str, target: str, mode: str, onset: float, dur: float, act: NDArray[np.bool_],
            pos_err: NDArray[np.float64], spd_err: NDArray[np.float64], act_fix: NDArray[np.bool_],
            gnss_err: NDArray[np.float64]) -> FaultWindow:
    w = FaultWindow(fid, target, mode, onset, dur, samples=int(act.sum()), gnss_fixes=int(act_fix.sum()))
    if act.any():
        w.pos_rms_m, w.pos_max_m = _rms(pos_err[act]), float(pos_err[act].max())
        w.speed_rms_mps, w.speed_max_mps = _rms(spd_err[act]), float(spd_err[act].max())
    if act_fix.any():
        w.gnss_pos_rms_m = _rms(gnss_err[act_fix])
    return w


def format_table(runs: list[RunAnalysis]) -> str:
    """Table 5-style text: one row per fault, per run the RMS (max) of the position and speed errors."""
    if not runs:
        return "(no runs)"
    heads = []
    for r in runs:
        name = r.receiver_filter
        if sum(1 for q in runs if q.receiver_filter == r.receiver_filter) > 1:
            name += f" [{Path(r.bag).name}]"
        heads.append(name)
    labels: list[str] = []
    for r in runs:
        for w in r.windows:
            lab = w.label() if w.mode != "none" else "no fault"
            if lab not in labels:
                labels.append(lab)
    cell = 40
    lines = ["GNSS/INS loosely coupled: error of the integrated solution over each fault's active samples",
             "  (RMS, max in brackets; 'GNSS' = the receiver alone at its 2D/3D fixes, RMS)", ""]
    lines.append(f"{'fault':<52}" + "".join(f"| {h:<{cell}}" for h in heads))
    lines.append(f"{'':<52}" + "".join(f"| {'position [m]':<16}{'speed [m/s]':<14}{'GNSS [m]':<10}" for _ in heads))
    lines.append("-" * (52 + (cell + 2) * len(heads)))

    def fmt(v: float, m: float | None = None) -> str:
        if not math.isfinite(v):
            return "-"
        return f"{v:.2f}" if m is None or not math.isfinite(m) else f"{v:.2f} ({m:.1f})"

    for lab in labels:
        row = f"{lab:<52}"
        for r in runs:
            w = next((x for x in r.windows if (x.label() if x.mode != "none" else "no fault") == lab), None)
            if w is None:
                row += f"| {'':<{cell}}"
            else:
                row += f"| {fmt(w.pos_rms_m, w.pos_max_m):<16}{fmt(w.speed_rms_mps, w.speed_max_mps):<14}" \
                       f"{fmt(w.gnss_pos_rms_m):<10}"
        lines.append(row)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil gnss-ins", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bags", nargs="+", help="rosbag2 directories (one run each, e.g. one per receiver filter)")
    ap.add_argument("--gnss", help="GNSS instance (default: the one /hil/<name>/status in the bag)")
    ap.add_argument("--imu", help="IMU instance (default: the one /hil/<name>/imu in the bag)")
    ap.add_argument("--clean-imu", action="store_true", help="use the fault-free IMU twin (imu_clean)")
    ap.add_argument("--ins-rate", type=float, default=100.0, help="mechanisation rate [Hz] (default 100)")
    ap.add_argument("--min-fix", type=int, default=2, choices=(0, 1, 2, 3),
                    help="lowest receiver fix type used (0 any, 1 dead reckoning, 2 2D, 3 3D; default 2)")
    ap.add_argument("--gate", type=float, default=0.0, help="innovation gate [sigma], 0 = off (default)")
    ap.add_argument("--accel-noise", type=float, default=InsParams.accel_noise_mps2_rthz,
                    help="accelerometer noise density [m/s^2/sqrt(Hz)]")
    ap.add_argument("--gyro-noise", type=float, default=InsParams.gyro_noise_radps_rthz,
                    help="gyro noise density [rad/s/sqrt(Hz)]")
    ap.add_argument("--json", type=Path, help="write the numbers to this JSON file")
    args = ap.parse_args(argv)
    try:
        params = InsParams(ins_rate_hz=args.ins_rate, min_fix_type=args.min_fix, gate_sigma=args.gate,
                           accel_noise_mps2_rthz=args.accel_noise, gyro_noise_radps_rthz=args.gyro_noise)
        runs = [analyse_bag(b, args.gnss, args.imu, args.clean_imu, params) for b in args.bags]
    except SensorError as exc:
        print(f"hil gnss-ins: {exc}", file=sys.stderr)
        return 2
    print(format_table(runs))
    if args.json is not None:
        args.json.write_text(json.dumps([r.to_dict() for r in runs], indent=2, allow_nan=True), encoding="utf-8")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
