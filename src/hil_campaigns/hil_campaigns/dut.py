"""The device under test (DUT) of a campaign: what flies the vehicle, and how it sees the platform.

A campaign's ``dut`` key picks it:

- ``reference`` (the default): hil_autopilot's reference autopilot (EKF per IMU, selector,
  failsafes, mission, cascaded control) flies the vehicle on the sensor data, so faults change
  flights. ``path: message`` feeds it the sensor samples the sensor nodes publish (the message
  path); ``path: chip``: its subclass
  ``closedloop_chip.ChipDut`` feeds chip emulators and the autopilot reads them through its drivers.
- ``none``: the truth-state controller of hil_dynamics flies the task (open loop: the flight does
  not depend on the faults; for data generation).

The schema is ``hil_campaigns.dut_spec.DutSpec``.
``ReferenceDut`` adapts the reference autopilot to the runner. It gets each sensor model's sample
batch as the nodes would publish it: hil_sensors' message columns say which samples are published
and with which REP-103 values, and hil_autopilot.conversions turns them into the core's inputs as
its node does (the GNSS epoch is built from the very NavSatFix/Twist/GnssStatus messages the GNSS
node publishes). It converts the campaign's flight task (hil_dynamics' leg table) into the autopilot's mission items, as a
ground station uploads a mission.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rclpy.serialization import deserialize_message, serialize_message

from hil_autopilot.conversions import gnss_from_msgs, imu_inputs, mag_inputs
from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_autopilot.models.mission import MissionItem
from hil_autopilot.models.params import load_params
from hil_campaigns.dut_spec import DutSpec, require_params_file
from hil_campaigns.errors import CampaignError
from hil_dynamics.models import core as dyn
from hil_dynamics.models.tasks import CompiledTask
from hil_sensors.conversions import baro_columns, gnss_msgs, imu_message_columns, mag_columns

__all__ = ["DutLog", "ReferenceDut", "mission_from_task"]


def _wire(msg: Any) -> Any:
    """``msg`` as a subscriber receives it (CDR and back: float32 fields rounded); None stays None."""
    return None if msg is None else deserialize_message(serialize_message(msg), type(msg))

def mission_from_task(task: CompiledTask) -> list[MissionItem]:
    """The autopilot's mission items of a compiled flight task (NED metres about home)."""
    kinds = {dyn.LEG_HOLD: "hold", dyn.LEG_GOTO: "goto", dyn.LEG_ORBIT: "orbit", dyn.LEG_TAKEOFF: "takeoff",
             dyn.LEG_LAND: "land"}
    items: list[MissionItem] = []
    for row in task.legs:
        kind = kinds[int(row[dyn.L_TYPE])]
        pos = (float(row[dyn.L_X]), float(row[dyn.L_X + 1]), float(row[dyn.L_X + 2]))
        speed = float(row[dyn.L_SPEED])
        common: dict[str, Any] = {"pos_ned_m": pos, "duration_s": float(row[dyn.L_DURATION]),
                                  "yaw_rad": float(row[dyn.L_YAW])}
        if kind == "goto":
            items.append(MissionItem("goto", speed_mps=speed, acceptance_m=float(row[dyn.L_RADIUS]), **common))
        elif kind == "orbit":
            items.append(MissionItem("orbit", speed_mps=speed, radius_m=float(row[dyn.L_RADIUS]),
                                     direction=float(row[dyn.L_DIR]), **common))
        elif kind in ("takeoff", "land"):
            items.append(MissionItem(kind, rate_mps=speed if speed > 0 else 1.0, **common))
        else:
            items.append(MissionItem("hold", **common))
    return items


@dataclass
class DutLog:
    """What the DUT did: commands per control period, estimates and status at the status rate, events."""

    cmd_t_ns: list[int] = field(default_factory=list)
    cmd_controls: list[NDArray[np.float64]] = field(default_factory=list)
    cmd_armed: list[bool] = field(default_factory=list)
    est: list[Any] = field(default_factory=list)  # Estimate of the selected instance
    status: list[Any] = field(default_factory=list)  # EstimatorStatus per instance
    events: list[Any] = field(default_factory=list)


class ReferenceDut:
    """The reference autopilot behind the runner's DUT interface (see the module doc)."""

    def __init__(self, spec: DutSpec, vehicle: str | Mapping[str, Any], task: CompiledTask,
                 sensors: Mapping[str, str]) -> None:
        self.spec = spec
        self.params = load_params(require_params_file(spec, vehicle))
        self.index: dict[str, int] = {}
        counts = {"imu": 0, "mag": 0, "baro": 0, "gnss": 0}
        for name, kind in sensors.items():
            self.index[name] = counts[kind]
            counts[kind] += 1
        if counts["imu"] == 0:
            raise CampaignError("field 'sensors': the reference autopilot needs at least one IMU")
        self.kinds = MappingProxyType(dict(sensors))
        self.ap = ReferenceAutopilot(self.params, mission_from_task(task), n_imu=counts["imu"],
                                     n_mag=counts["mag"], n_baro=counts["baro"], n_gnss=counts["gnss"])
        rate = float(self.params.control.rate_hz)
        self.period_ns = int(round(1e9 / rate))
        self.status_every = max(1, int(round(rate / spec.status_rate_hz)))
        self.log = DutLog()
        self._k = 0

    def airborne_start(self, t_ns: int, pos_ned_m: Sequence[float], vel_ned_mps: Sequence[float],
                       quat_wxyz: Sequence[float]) -> None:
        self.ap.airborne_start(t_ns, pos_ned_m, vel_ned_mps, quat_wxyz)

    # ------------------------------------------------------------------ sensor samples in
    def push(self, name: str, sample: Any, frame_id: str) -> None:
        """One sensor model's sample batch as its node publishes it (hil_sensors' message columns: which
        samples, which values), through the autopilot's own message conversions."""
        kind, i = self.kinds[name], self.index[name]
        if kind == "imu":
            imu = imu_message_columns(sample, 0.0, 0.0)  # the published messages only (no clean twin)
            if len(imu):
                gyro, accel = imu_inputs(imu.fields["angular_velocity"], imu.fields["linear_acceleration"])
                self.ap.push_imu(i, imu.t_ns, gyro, accel)
        elif kind == "mag":
            mag, _ = mag_columns(sample, 0.0)
            if len(mag):
                self.ap.push_mag(i, mag.t_ns, mag_inputs(mag.fields["magnetic_field"]))
        elif kind == "baro":
            p, _, temp = baro_columns(sample, 0.0, 0.0)
            if len(p):  # each pressure with its own sample's temperature message (NaN when none came)
                temp_of = np.full(len(sample), np.nan)
                temp_of[temp.rows] = temp.fields["temperature"]
                self.ap.push_baro(i, p.t_ns, p.fields["fluid_pressure"], temp_of[p.rows])
        elif kind == "gnss":
            for msgs in gnss_msgs(sample, frame_id):
                # through the wire as the node gets them: serialisation rounds the float32 fields
                # (GnssStatus accuracies); the offline loop skips the middleware, so it is done here
                fix, _, vel, status = (_wire(m) for m in msgs)
                epoch = gnss_from_msgs(fix, vel, status)
                if epoch is not None:
                    self.ap.push_gnss(i, **epoch)

    # ------------------------------------------------------------------ one control period
    def update(self, t_ns: int) -> tuple[NDArray[np.float64], bool]:
        u = self.ap.update(t_ns)
        armed = self.ap.armed
        log = self.log
        log.cmd_t_ns.append(t_ns)
        log.cmd_controls.append(u)
        log.cmd_armed.append(armed)
        if self._k % self.status_every == 0:
            log.est.append(self.ap.estimate())
            log.status.extend(self.ap.status(i) for i in range(self.ap.n_imu))
        self._k += 1
        log.events.extend(self.ap.drain_events())
        return u, armed
