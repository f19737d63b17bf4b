"""Messages <-> hil_dynamics dataclasses: the one place hil_dynamics touches ROS message types.

- ``truth_to_msg`` / ``truth_from_msg`` / ``truth_from_msgs``: TruthBatch rows <-> ``hil_msgs/VehicleState``
  (same field names, NED/FRD, SI; header.stamp = sim time, frame_id ``ned``).
- ``odometry_from_truth`` / ``transform_from_truth``: the REP-103/105 view for RViz and Foxglove:
  ``nav_msgs/Odometry`` and a ``geometry_msgs/TransformStamped`` ``map`` (ENU) -> ``base_link`` (FLU),
  converted with ``hil_dynamics.models.frames`` (no other axis flips here). The odometry twist is in
  the child frame (base_link FLU), as REP-105 prescribes.
- ``actuators_from_msg``: ``hil_msgs/ActuatorCommand`` -> (controls array, armed, t_ns, source).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from numpy.typing import NDArray

from hil_common.stamps import stamp_from_ns
from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.frames import frd_to_flu, ned_to_enu, quat_ned_frd_to_enu_flu
from hil_dynamics.models.state import TRUTH_FIELDS, TruthBatch
from hil_msgs.msg import ActuatorCommand, VehicleState

__all__ = [
    "FRAME_BASE_LINK",
    "FRAME_MAP",
    "FRAME_NED",
    "actuators_from_msg",
        "odometry_from_truth",
    "stamp_from_ns",
    "transform_from_truth",
    "truth_from_msg",
    "truth_from_msgs",
    "truth_to_msg",
]

FRAME_NED = "ned"
FRAME_MAP = "map"
FRAME_BASE_LINK = "base_link"
_VEC_FIELDS = tuple(n for n in TRUTH_FIELDS if n not in ("t_ns", "lat_deg", "lon_deg", "alt_m", "ambient_temp_degc",
                                                          "ambient_pressure_pa", "air_density_kgpm3", "on_ground"))
_SCALAR_FIELDS = ("lat_deg", "lon_deg", "alt_m", "ambient_temp_degc", "ambient_pressure_pa", "air_density_kgpm3")




def truth_to_msg(truth: TruthBatch, i: int = 0, msg: VehicleState | None = None) -> VehicleState:
    """Row ``i`` of ``truth`` as ``VehicleState`` (``msg`` is filled in place when given)."""
    m = msg if msg is not None else VehicleState()
    t = int(truth.t_ns[i])
    m.header.stamp = stamp_from_ns(t)
    m.header.frame_id = FRAME_NED
    m.t_ns = t
    for name in _VEC_FIELDS:
        setattr(m, name, getattr(truth, name)[i])
    for name in _SCALAR_FIELDS:
        setattr(m, name, float(getattr(truth, name)[i]))
    m.on_ground = bool(truth.on_ground[i])
    return m


def truth_from_msgs(msgs: Sequence[VehicleState]) -> TruthBatch:
    """VehicleState messages (in time order) as one TruthBatch."""
    if len(msgs) == 0:
        raise DynamicsError("truth_from_msgs: msgs must hold at least one VehicleState")
    data: dict[str, Any] = {"t_ns": np.array([m.t_ns for m in msgs], dtype=np.int64)}
    for name in _VEC_FIELDS:
        data[name] = np.array([np.asarray(getattr(m, name), dtype=float) for m in msgs])
    for name in _SCALAR_FIELDS:
        data[name] = np.array([getattr(m, name) for m in msgs], dtype=float)
    data["on_ground"] = np.array([m.on_ground for m in msgs], dtype=bool)
    return TruthBatch(**data)


def truth_from_msg(msg: VehicleState) -> TruthBatch:
    """One VehicleState as a one-row TruthBatch."""
    return truth_from_msgs([msg])


def odometry_from_truth(truth: TruthBatch, i: int = 0) -> Odometry:
    """``nav_msgs/Odometry`` map (ENU) -> base_link (FLU); twist in base_link; covariances zero (truth)."""
    m = Odometry()
    m.header.stamp = stamp_from_ns(int(truth.t_ns[i]))
    m.header.frame_id = FRAME_MAP
    m.child_frame_id = FRAME_BASE_LINK
    p = ned_to_enu(truth.pos_ned_m[i])
    q = quat_ned_frd_to_enu_flu(truth.quat_wxyz[i])
    v = frd_to_flu(truth.vel_frd_mps[i])
    w = frd_to_flu(truth.omega_frd_radps[i])
    m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = (float(p[0]), float(p[1]), float(p[2]))
    o = m.pose.pose.orientation
    o.w, o.x, o.y, o.z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = (float(v[0]), float(v[1]), float(v[2]))
    m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z = (float(w[0]), float(w[1]),
                                                                                 float(w[2]))
    return m


def transform_from_truth(truth: TruthBatch, i: int = 0) -> TransformStamped:
    """``geometry_msgs/TransformStamped`` map -> base_link (the pose of ``odometry_from_truth``)."""
    t = TransformStamped()
    t.header.stamp = stamp_from_ns(int(truth.t_ns[i]))
    t.header.frame_id = FRAME_MAP
    t.child_frame_id = FRAME_BASE_LINK
    p = ned_to_enu(truth.pos_ned_m[i])
    q = quat_ned_frd_to_enu_flu(truth.quat_wxyz[i])
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(p[0]), float(p[1]),
                                                                                       float(p[2]))
    r = t.transform.rotation
    r.w, r.x, r.y, r.z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    return t


def actuators_from_msg(msg: ActuatorCommand, n_act: int) -> tuple[NDArray[np.float64], bool, int, int]:
    """(controls ``(n_act,)``, armed, t_ns, source) of an ActuatorCommand; a wrong channel count raises."""
    u = np.asarray(msg.controls, dtype=float)
    if u.shape != (n_act,):
        raise DynamicsError(f"ActuatorCommand.controls: {u.shape[0]} channels, the airframe has {n_act}")
    if not np.all(np.isfinite(u)):
        raise DynamicsError("ActuatorCommand.controls: values must be finite")
    return u, bool(msg.armed), int(msg.t_ns), int(msg.source)
