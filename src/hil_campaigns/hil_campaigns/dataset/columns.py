"""The columns of the exported tables: name, type, unit, frame, meaning, and how each is taken from a bag.

One sensor table per sensor instance (``imu0``, ``mag0``, ...): one row per sample of the instance's
grid (the samples its ``/hil/<instance>/label`` topic labels, every sample the node measured),
columns in this order:

* ``case_id``, ``split``, ``t_ns`` (the sample time, sim time since the campaign start);
* the labels, from the bag's FaultLabel topic decoded by :func:`hil_campaigns.labels.read_labels`:
  ``fault_active`` (any fault acts on the sample), ``fault_id`` and ``fault_mode`` (the active
  faults' ids and modes joined by ``+`` in the label's order, ``''`` when none acts);
* ``delivered`` and the sensor's channels, from its faulted topics, matched to the sample by exact
  time (a sample whose faulted message the faults suppressed has NaN channels, ``delivered`` False);
* ``truth_*``: ``/hil/truth`` (hil_msgs/VehicleState) aligned **previous-in-time**: the latest truth
  message at or before the sample time (``truth_t_ns`` its stamp; with truth at every physics step
  and sensor grids on whole physics steps it is the sample time itself);
* ``dut_*``: ``/hil/dut/estimate`` (nav_msgs/Odometry) aligned previous-in-time the same way
  (``dut_t_ns`` its stamp, so ``t_ns - dut_t_ns`` is the estimate's age); NaN for open-loop cases
  (``dut: none``) and before the first estimate.

Frames are the bag's: sensor topics REP-103 (FLU body, ENU world), truth NED / FRD, the estimate map
ENU with the twist in base_link FLU. Units are in the names.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_campaigns.bag import BagData
from hil_campaigns.errors import CampaignError
from hil_campaigns.labels import LabelTable, read_labels
from hil_dynamics.models.state import TRUTH_FIELDS

__all__ = ["CASE_KEY_COLUMNS", "Column", "SENSOR_KINDS", "sensor_columns", "sensor_rows", "unit_of"]


@dataclass(frozen=True)
class Column:
    """One column of an exported table (what the dataset card lists)."""

    name: str
    dtype: str  # numpy dtype name, or "str"
    unit: str
    frame: str
    description: str


SENSOR_KINDS = ("imu", "mag", "baro", "gnss")

_HEAD = (
    Column("case_id", "str", "", "", "the case (the sweep's run id); the case index table has one row per case"),
    Column("split", "str", "", "", "train, validation or test (by case, stratified by fault type and flight status)"),
    Column("t_ns", "int64", "ns", "", "sample time, sim time since the campaign start (the label's and message's stamp)"),
    Column("fault_active", "bool", "", "", "a fault acts on this sample (the bag's FaultLabel lists at least one)"),
    Column("fault_id", "str", "", "", "ids of the faults acting on this sample, '+'-joined in label order; '' none"),
    Column("fault_mode", "str", "", "", "their modes, '+'-joined like fault_id; '' none"),
    Column("delivered", "bool", "", "", "the faulted topic has a message for this sample (False: suppressed, channels NaN)"),
)

# sensor channels: (column, topic suffix, message field, unit, frame, description)
_Channel = tuple[str, str, str, str, str, str]
_CHANNELS: dict[str, tuple[_Channel, ...]] = {
    "imu": tuple(
        [(f"accel_{a}_flu_mps2", "imu", f"linear_acceleration.{a}", "m/s^2", "FLU (sensor, REP-103)",
          f"specific force, faulted, axis {a}") for a in "xyz"]
        + [(f"gyro_{a}_flu_radps", "imu", f"angular_velocity.{a}", "rad/s", "FLU (sensor, REP-103)",
            f"angular rate, faulted, axis {a}") for a in "xyz"]
        + [("temp_degc", "temperature", "temperature", "degC", "",
            "die temperature (published every 10th sample; NaN on the others)")]),
    "mag": tuple((f"mag_{a}_flu_t", "mag", f"magnetic_field.{a}", "T", "FLU (sensor, REP-103)",
                  f"magnetic field, faulted, axis {a}") for a in "xyz"),
    "baro": (("pressure_pa", "pressure", "fluid_pressure", "Pa", "", "static pressure, faulted"),
             ("temp_degc", "temperature", "temperature", "degC", "", "the chip's temperature reading")),
    "gnss": (("lat_deg", "fix", "latitude", "deg", "WGS84", "latitude, faulted"),
             ("lon_deg", "fix", "longitude", "deg", "WGS84", "longitude, faulted"),
             ("alt_m", "fix", "altitude", "m", "WGS84 ellipsoid", "height above the WGS84 ellipsoid, faulted"),
             ("fix_status", "fix", "status.status", "", "",
              "sensor_msgs/NavSatStatus status (-1 no fix, 0 fix, 1 SBAS, 2 GBAS)"),
             ("vel_e_enu_mps", "vel", "twist.twist.linear.x", "m/s", "ENU", "velocity east, faulted"),
             ("vel_n_enu_mps", "vel", "twist.twist.linear.y", "m/s", "ENU", "velocity north, faulted"),
             ("vel_u_enu_mps", "vel", "twist.twist.linear.z", "m/s", "ENU", "velocity up, faulted")),
}
_GNSS_STATUS = (Column("fix_type", "float64", "", "", "hil_msgs/GnssStatus fix_type (0 none, 2 2D, 3 3D; NaN: no status)"),
                Column("satellites_used", "float64", "", "", "satellites in the solution (hil_msgs/GnssStatus)"))

_UNITS = {"m": "m", "mps": "m/s", "mps2": "m/s^2", "radps": "rad/s", "radps2": "rad/s^2", "rad": "rad", "deg": "deg",
          "degc": "degC", "pa": "Pa", "kgpm3": "kg/m^3", "t": "T"}


def unit_of(name: str) -> str:
    """The unit a name's suffix spells (``_m`` m, ``_mps`` m/s, ``_s`` s, ``_deg`` deg, ...); '' none."""
    return {**_UNITS, "s": "s", "ns": "ns", "hz": "Hz"}.get(name.rsplit("_", 1)[-1] if "_" in name else "", "")


_AXES = {"ned": "ned", "frd": "xyz", "flu": "xyz", "enu": "enu"}
_FRAMES = {"ned": "NED (world, at home)", "frd": "FRD (body)", "enu": "ENU", "flu": "FLU"}


def _truth_channels() -> list[tuple[str, str, int | None, str, str]]:
    """``(column, VehicleState field, component or None, unit, frame)`` of every truth channel."""
    out: list[tuple[str, str, int | None, str, str]] = []
    for name in TRUTH_FIELDS:
        if name == "t_ns":
            continue
        parts = name.split("_")
        unit = _UNITS.get(parts[-1], "")
        if name == "quat_wxyz":
            out += [(f"truth_quat_{a}", name, i, "", "body FRD relative to NED") for i, a in enumerate("wxyz")]
        elif name == "euler_rpy_rad":
            out += [(f"truth_{a}_rad", name, i, "rad", "FRD relative to NED (ZYX)")
                    for i, a in enumerate(("roll", "pitch", "yaw"))]
        elif any(p in _AXES for p in parts):
            k = next(i for i, p in enumerate(parts) if p in _AXES)
            frame = parts[k]
            for i, a in enumerate(_AXES[frame]):
                col = "_".join(["truth", *parts[:k], a, *parts[k:]])
                out.append((col, name, i, unit, _FRAMES[frame]))
        else:
            out.append((f"truth_{name}", name, None, "" if name == "on_ground" else unit,
                        "WGS84" if name in ("lat_deg", "lon_deg", "alt_m") else ""))
    return out


_TRUTH = _truth_channels()
# the DUT's estimate: (column, Odometry field, unit, frame)
_DUT = ([(f"dut_pos_{a}_enu_m", f"pose.pose.position.{f}", "m", "map ENU") for a, f in zip("enu", "xyz", strict=True)]
        + [(f"dut_quat_{a}", f"pose.pose.orientation.{a}", "", "base_link FLU relative to map ENU") for a in "wxyz"]
        + [(f"dut_vel_{a}_flu_mps", f"twist.twist.linear.{a}", "m/s", "base_link FLU") for a in "xyz"])

CASE_KEY_COLUMNS = ("case_id", "split")


def sensor_columns(kind: str) -> list[Column]:
    """The columns of a sensor table of ``kind``, in order."""
    if kind not in _CHANNELS:
        raise CampaignError(f"sensor kind {kind!r}: no dataset table; allowed: {', '.join(SENSOR_KINDS)}")
    cols = list(_HEAD)
    cols += [Column(c, "float64", u, fr, d) for c, _, _, u, fr, d in _CHANNELS[kind]]
    if kind == "gnss":
        cols += list(_GNSS_STATUS)
    cols.append(Column("truth_t_ns", "int64", "ns", "", "stamp of the truth row aligned to the sample "
                                                       "(previous-in-time; -1 none)"))
    cols += [Column(c, "bool" if f == "on_ground" else "float64", u, fr, f"truth {f}" + (f"[{i}]" if i is not None else ""))
             for c, f, i, u, fr in _TRUTH]
    cols.append(Column("dut_t_ns", "int64", "ns", "", "stamp of the DUT estimate aligned to the sample "
                                                     "(previous-in-time; -1 none: open loop or before the first)"))
    cols += [Column(c, "float64", u, fr, f"DUT estimate {f} (/hil/dut/estimate)") for c, f, u, fr in _DUT]
    return cols


def _exact(t_src: NDArray[np.int64], t: NDArray[np.int64]) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """Rows of ``t_src`` (sorted) stamped exactly ``t``: ``(index, found)``."""
    if not t_src.size:
        return np.zeros(t.shape[0], np.intp), np.zeros(t.shape[0], bool)
    idx = np.clip(np.searchsorted(t_src, t), 0, t_src.size - 1)
    return idx, t_src[idx] == t


def _previous(t_src: NDArray[np.int64], t: NDArray[np.int64]) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """Rows of ``t_src`` (sorted) at or before ``t``: ``(index, found)``."""
    idx = np.searchsorted(t_src, t, side="right") - 1
    return np.clip(idx, 0, max(t_src.size - 1, 0)), idx >= 0


def _take(values: NDArray[Any], idx: NDArray[np.intp], ok: NDArray[np.bool_]) -> NDArray[np.float64]:
    out = np.full(idx.shape[0], np.nan)
    if values.size:
        out[ok] = values[idx[ok]].astype(np.float64)
    return out


def _joined(labels: LabelTable, which: Sequence[str]) -> tuple[NDArray[np.intp], list[str]]:
    """Per sample, the index of its '+'-joined string in the returned list (one per distinct active set)."""
    act = labels.active
    n = labels.t_ns.shape[0]
    if not act.shape[0]:
        return np.zeros(n, np.intp), [""]
    keys, inverse = np.unique(act.T, axis=0, return_inverse=True)
    strings = ["+".join(w for w, a in zip(which, key, strict=True) if a) for key in keys]
    return inverse.reshape(-1).astype(np.intp), strings


def sensor_rows(bag: BagData, instance: str, kind: str, table: Callable[[str], NDArray[np.void] | None]
                ) -> dict[str, Any] | None:
    """The columns of one case's sensor table (without ``case_id`` / ``split``) as arrays; string
    columns as ``(codes, strings)``. None when the bag has no label topic for ``instance``.
    ``table(topic)``: the decoded structured array of a fixed-layout topic (None when absent)."""
    base = f"/hil/{instance}"
    if f"{base}/label" not in bag.topics:
        return None
    labels = read_labels(bag[f"{base}/label"])
    order = np.argsort(labels.t_ns, kind="stable")
    labels = LabelTable(labels.target, labels.quantity, labels.t_ns[order], labels.fault_ids, labels.modes,
                        labels.active[:, order])
    t = labels.t_ns
    ids, id_strings = _joined(labels, labels.fault_ids)
    out: dict[str, Any] = {"t_ns": t, "fault_active": labels.active.any(axis=0) if labels.active.shape[0]
                           else np.zeros(t.shape[0], bool),
                           "fault_id": (ids, id_strings), "fault_mode": (ids, _joined(labels, labels.modes)[1])}
    main = _CHANNELS[kind][0][1]
    decoded: dict[str, tuple[NDArray[np.void] | None, NDArray[np.int64]]] = {}
    for col, sfx, fld, *_ in _CHANNELS[kind]:
        if sfx not in decoded:
            topic = f"{base}/{sfx}"
            decoded[sfx] = (table(topic), bag.topics[topic].t_ns if topic in bag.topics else np.zeros(0, np.int64))
        tab, t_src = decoded[sfx]
        idx, ok = _exact(t_src, t)
        out[col] = _take(tab[fld] if tab is not None else np.zeros(0), idx, ok)
        if sfx == main:
            out["delivered"] = ok & (tab is not None)
    if kind == "gnss":
        topic = f"{base}/status"
        msgs = bag.topics[topic].messages() if topic in bag.topics else []
        t_src = bag.topics[topic].t_ns if msgs else np.zeros(0, np.int64)
        idx, ok = _exact(t_src, t)
        out["fix_type"] = _take(np.array([m.fix_type for m in msgs]), idx, ok)
        out["satellites_used"] = _take(np.array([m.satellites_used for m in msgs]), idx, ok)
    truth = table("/hil/truth")
    t_truth = bag.topics["/hil/truth"].t_ns if truth is not None else np.zeros(0, np.int64)
    idx, ok = _previous(t_truth, t)
    out["truth_t_ns"] = np.where(ok, t_truth[idx] if t_truth.size else -1, -1).astype(np.int64)
    for col, fld, i, *_ in _TRUTH:
        vals = np.zeros(0) if truth is None else (truth[fld] if i is None else truth[fld][:, i])
        out[col] = _take(vals, idx, ok) if fld != "on_ground" else (
            np.where(ok, vals[idx].astype(bool), False) if vals.size else np.zeros(t.shape[0], bool))
    est = table("/hil/dut/estimate")
    t_est = bag.topics["/hil/dut/estimate"].t_ns if est is not None else np.zeros(0, np.int64)
    idx, ok = _previous(t_est, t)
    out["dut_t_ns"] = np.where(ok, t_est[idx] if t_est.size else -1, -1).astype(np.int64)
    for col, fld, *_ in _DUT:
        out[col] = _take(est[fld] if est is not None else np.zeros(0), idx, ok)
    return out
