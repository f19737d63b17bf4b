"""Nominal quality bars of the closed loop: the reference autopilot on the default quad and sensors, no faults.

Hover at 10 m for 60 s with seeds 1-3 (vehicle horizontal and height error after 5 s, the estimate's
attitude and position error against truth) and an 80 m square of waypoints at 3 m/s (cross-track
error from the planned legs). Writes the figures as JSON to stdout's last line.

    .venv/bin/python bench/closed_loop_quality.py
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    sys.path.insert(0, str(ROOT / "src" / pkg))

import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from hil_campaigns.campaign import parse_campaign  # noqa: E402
from hil_campaigns.outcome import quat_angle_deg  # noqa: E402
from hil_campaigns.runner.offline import fly_campaign  # noqa: E402

SENS = """sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
  baro0: {chip: ms5611, rate_hz: 50.0}
  gnss0: {chip: ublox_m8n, rate_hz: 5.0, fidelity: simple}
dut: {twin: false}
"""


def est_errors(f):
    tr = f.truth
    t_est = np.array([e.t_ns for e in f.log.est])
    idx = np.clip(np.searchsorted(tr.t_ns, t_est), 0, len(tr) - 1)
    q = np.array([e.quat_wxyz for e in f.log.est])
    p = np.array([e.pos_ned_m for e in f.log.est])
    att = quat_angle_deg(q, tr.quat_wxyz[idx])
    pos = np.linalg.norm(p - tr.pos_ned_m[idx], axis=1)
    late = t_est > 5e9
    return att[late], pos[late]


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def main() -> int:
    out = {}
    for seed in (1, 2, 3):
        c = parse_campaign(f"name: hover\nseed: {seed}\nduration_s: 60.0\nvehicle: quad_x_f450\n"
                           f"task: {{type: hover, alt_m: 10.0}}\n" + SENS)
        t0 = time.process_time()
        f, _ = fly_campaign(c)
        cpu = time.process_time() - t0
        tr = f.truth
        late = tr.t_ns > 5e9
        h = np.hypot(tr.pos_ned_m[late, 0], tr.pos_ned_m[late, 1])
        v = np.abs(tr.pos_ned_m[late, 2] + 10.0)
        att, pos = est_errors(f)
        out[f"hover{seed}"] = {"horiz_rms_m": rms(h), "horiz_max_m": float(h.max()), "vert_rms_m": rms(v),
                               "est_att_rms_deg": rms(att), "est_att_max_deg": float(att.max()),
                               "est_pos_rms_m": rms(pos), "cpu_s": cpu}
        print(seed, out[f"hover{seed}"], flush=True)
    wps = [[20.0, 0.0], [20.0, 20.0], [0.0, 20.0], [0.0, 0.0]]
    c = parse_campaign("name: wp\nseed: 1\nduration_s: 60.0\nvehicle: quad_x_f450\n"
                       "task: {type: waypoints, alt_m: 10.0, speed_mps: 3.0, waypoints: " + json.dumps(wps) + "}\n" + SENS)
    f, s = fly_campaign(c)
    tr = f.truth
    xy = tr.pos_ned_m[:, :2]
    pts = np.array([[0.0, 0.0], *wps])
    d = np.full(len(xy), np.inf)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        ab = b - a
        t = np.clip(((xy - a) @ ab) / (ab @ ab), 0, 1)
        d = np.minimum(d, np.linalg.norm(xy - (a + t[:, None] * ab), axis=1))
    late = tr.t_ns > 3e9
    att, _ = est_errors(f)
    out["waypoints"] = {"cross_track_rms_m": rms(d[late]), "cross_track_max_m": float(d[late].max()),
                        "alt_rms_m": rms(tr.pos_ned_m[late, 2] + 10.0), "est_att_rms_deg": rms(att),
                        "outcome": s.outcome}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
