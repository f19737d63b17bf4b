"""What a fault did to a flight: the run's outcome class and the metrics a safety case needs.

``classify(flight, twin, faults)`` reads a closed-loop flight (its truth, the DUT's log and the
physical events) next to its fault-free twin (same campaign and seed, no faults) and returns a
``RunSummary``:

- ``outcome``: ``crashed`` (a ground impact), ``lost-control`` (a flip or a geofence breach without
  impact), ``failsafe-landed`` (a DUT failsafe fired and the vehicle came down without impact),
  ``degraded`` (the mission went on but the vehicle strayed from the twin by more than
  ``degraded_pos_m`` or ``degraded_att_deg``, the estimate's attitude was off the truth by more than
  ``degraded_att_deg``, or the estimator raised fault flags), ``nominal``;
- ``detection_delay_s``: first fault onset -> first estimator fault flag (EKF flag / IMU failover);
- ``time_to_failsafe_s``: first fault onset -> first failsafe decision of the DUT;
- ``time_to_loss_of_control_s``: first fault onset -> first flip, geofence breach or impact;
- ``max_pos_err_vs_twin_m`` / ``max_att_err_vs_twin_deg``: the largest distance / attitude angle
  between the flight and its twin at the same sim times;
- ``max_est_pos_err_m`` / ``max_est_att_err_deg``: the DUT's estimate against the truth
  (:func:`estimate_error_series`, the one definition ``hil report`` uses too).

Times are sim seconds (None when the stage never happened). Pure: numpy only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_dynamics.models.frames import quat_rotate, quat_to_euler
from hil_faults.models.fault import FaultCase

__all__ = ["OUTCOMES", "RUN_SUMMARY_KEY", "RunSummary", "classify", "estimate_error_series", "parse_run_summary",
           "quat_angle_deg"]

OUTCOMES = ("nominal", "degraded", "failsafe-landed", "lost-control", "crashed")
_FAILSAFE_KINDS = ("failsafe_estimator", "failsafe_gnss_loss", "failsafe_motor_cut")
_DETECT_KINDS = ("ekf_flag", "imu_failover")
RUN_SUMMARY_KEY = "hil.run_summary"  # the bag custom_data key of a closed-loop run's RunSummary.to_json()


@dataclass
class RunSummary:
    """The machine-readable summary of one closed-loop run (JSON in the bag metadata, sweeps aggregate it)."""

    outcome: str
    first_fault_onset_s: float | None
    detection_delay_s: float | None
    time_to_failsafe_s: float | None
    time_to_loss_of_control_s: float | None
    max_pos_err_vs_twin_m: float | None
    max_att_err_vs_twin_deg: float | None
    max_est_pos_err_m: float
    max_est_att_err_deg: float
    final_pos_ned_m: list[float]
    physical_events: list[dict[str, Any]] = field(default_factory=list)
    dut_events: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> str:
        """The text stored under :data:`RUN_SUMMARY_KEY` in the bag's custom data."""
        return json.dumps(asdict(self), sort_keys=True, allow_nan=False, default=float)


def parse_run_summary(custom_data: Mapping[str, str]) -> dict[str, Any] | None:
    """The run summary a bag's ``custom_data`` holds under :data:`RUN_SUMMARY_KEY` (the dict of
    :meth:`RunSummary.to_json`), None for an open-loop bag or text that is not a JSON object."""
    text = custom_data.get(RUN_SUMMARY_KEY)
    if not text:
        return None
    try:
        data = json.loads(text)
    except ValueError:
        return None
    return data if isinstance(data, dict) else None


def quat_angle_deg(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation angle between attitude quaternions ``(N, 4)`` (wxyz), sign-insensitive [deg]."""
    na = np.linalg.norm(qa, axis=1)
    nb = np.linalg.norm(qb, axis=1)
    dot = np.abs(np.sum(qa * qb, axis=1)) / np.where(na * nb > 0, na * nb, 1.0)
    return np.asarray(np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0))))



def tilt_between_deg(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle between the body z axes of attitude quaternions ``(N, 4)`` (wxyz): the roll/pitch part
    of their difference, blind to heading [deg]."""
    z_frd = np.array([0.0, 0.0, 1.0])
    za, zb = quat_rotate(qa, z_frd), quat_rotate(qb, z_frd)
    cos = np.sum(za * zb, axis=1) / (np.linalg.norm(za, axis=1) * np.linalg.norm(zb, axis=1))
    return np.asarray(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))

def estimate_error_series(truth_t_ns: NDArray[np.int64], truth_pos_ned_m: NDArray[np.float64],
                          truth_quat_wxyz: NDArray[np.float64], est_t_ns: NDArray[np.int64],
                          est_pos_ned_m: NDArray[np.float64], est_quat_wxyz: NDArray[np.float64]
                          ) -> dict[str, NDArray[np.float64]]:
    """The errors of an estimate against truth, per estimate sample ``(M,)``.

    Truth ``t_ns (N,)`` (sorted), ``pos_ned_m (N, 3)``, ``quat_wxyz (N, 4)`` (body FRD -> NED); the
    estimate the same with ``M`` samples. Each estimate sample is compared with the truth sample at
    or after its time (the last one past the end). Keys: ``att_deg`` (the rotation angle between
    the estimated and the true attitude, :func:`quat_angle_deg`), ``tilt_deg`` (the angle between the
    estimated and the true body z axis, :func:`tilt_between_deg`), ``heading_deg`` (|wrapped yaw
    difference|), ``pos_m`` (3-D distance), ``hpos_m`` / ``vpos_m`` (its horizontal / vertical part).
    """
    tt = np.asarray(truth_t_ns, dtype=np.int64)
    idx = np.clip(np.searchsorted(tt, np.asarray(est_t_ns, dtype=np.int64)), 0, len(tt) - 1)
    q_true = np.asarray(truth_quat_wxyz, dtype=np.float64)[idx]
    q_est = np.asarray(est_quat_wxyz, dtype=np.float64)
    d = np.asarray(est_pos_ned_m, dtype=np.float64) - np.asarray(truth_pos_ned_m, dtype=np.float64)[idx]
    dyaw = quat_to_euler(q_est)[:, 2] - quat_to_euler(q_true)[:, 2]
    return {"att_deg": quat_angle_deg(q_est, q_true), "tilt_deg": tilt_between_deg(q_est, q_true),
            "heading_deg": np.abs(np.degrees(np.angle(np.exp(1j * dyaw)))),
            "pos_m": np.linalg.norm(d, axis=1), "hpos_m": np.linalg.norm(d[:, :2], axis=1), "vpos_m": np.abs(d[:, 2])}


def _rel(t_ns: int | None, t0_s: float | None) -> float | None:
    if t_ns is None or t0_s is None:
        return None
    return max(0.0, t_ns * 1e-9 - t0_s)


def classify(flight: Any, twin: Any | None, faults: Sequence[FaultCase], *, degraded_pos_m: float = 2.0,
             degraded_att_deg: float = 10.0) -> RunSummary:
    """The outcome and metrics of ``flight`` (a ``closedloop.ClosedLoopFlight``) against ``twin``."""
    truth = flight.truth
    onsets = sorted(f.onset_s for f in faults)
    t_fault = onsets[0] if onsets else None
    t_fault_ns = int(round(t_fault * 1e9)) if t_fault is not None else None
    after = (lambda t: t >= t_fault_ns) if t_fault_ns is not None else (lambda t: False)  # noqa: E731
    phys = list(flight.events)
    dut_ev = list(flight.log.events)
    impact = next((e for e in phys if e.kind == "impact"), None)
    loss = next((e for e in phys if e.kind in ("impact", "flip", "geofence")), None)
    failsafe = next((e for e in dut_ev if e.kind in _FAILSAFE_KINDS and after(e.t_ns)), None)
    detect = next((e for e in dut_ev if e.kind in _DETECT_KINDS and after(e.t_ns)), None)
    pos_err = att_err = None
    if twin is not None:
        n = min(len(truth), len(twin.truth))
        pos_err = float(np.max(np.linalg.norm(truth.pos_ned_m[:n] - twin.truth.pos_ned_m[:n], axis=1)))
        att_err = float(np.max(quat_angle_deg(truth.quat_wxyz[:n], twin.truth.quat_wxyz[:n])))
    est_t = np.array([e.t_ns for e in flight.log.est], dtype=np.int64)
    if est_t.size:
        err = estimate_error_series(truth.t_ns, truth.pos_ned_m, truth.quat_wxyz, est_t,
                                    np.array([e.pos_ned_m for e in flight.log.est]),
                                    np.array([e.quat_wxyz for e in flight.log.est]))
        est_pos_err = float(np.max(err["pos_m"]))
        est_att_err = float(np.max(err["att_deg"]))
    else:
        est_pos_err = est_att_err = math.nan
    landed = any(e.kind == "touchdown" for e in phys) or any(e.kind == "landed" for e in dut_ev)
    if impact is not None:
        outcome = "crashed"
    elif loss is not None:
        outcome = "lost-control"
    elif failsafe is not None and landed:
        outcome = "failsafe-landed"
    elif ((pos_err is not None and pos_err > degraded_pos_m) or (att_err is not None and att_err > degraded_att_deg)
          or est_att_err > degraded_att_deg or detect is not None or failsafe is not None):
        outcome = "degraded"
    else:
        outcome = "nominal"
    return RunSummary(
        outcome=outcome, first_fault_onset_s=t_fault,
        detection_delay_s=_rel(detect.t_ns if detect else None, t_fault),
        time_to_failsafe_s=_rel(failsafe.t_ns if failsafe else None, t_fault),
        time_to_loss_of_control_s=_rel(loss.t_ns if loss else None, t_fault),
        max_pos_err_vs_twin_m=pos_err, max_att_err_vs_twin_deg=att_err,
        max_est_pos_err_m=est_pos_err, max_est_att_err_deg=est_att_err,
        final_pos_ned_m=[float(v) for v in truth.pos_ned_m[-1]],
        physical_events=[{"t_s": e.t_ns * 1e-9, "kind": e.kind, "value": e.value, "detail": e.detail} for e in phys],
        dut_events=[{"t_s": e.t_ns * 1e-9, "kind": e.kind, "reason": e.reason, "instance": e.instance,
                     "value": e.value if math.isfinite(e.value) else None} for e in dut_ev])

