"""The closed loop offline: dynamics -> sensors (with the campaign's faults) -> DUT -> actuators.

``fly(campaign, dut_spec, sensors)`` co-simulates one campaign with the device under test in one
process, control period by control period (the DUT's rate, 250 Hz for the reference autopilot):

1. the dynamics advance one control period with the DUT's last command held (one compiled call,
   ``Simulator.run_commanded``), giving the truth rows of the period; the campaign's actuator faults
   (motor/propeller loss of effectiveness) scale the rotors over the period by their value at its start;
2. every sensor model measures the samples of its own grid that fall in the period (the models
   carry their state across calls, so these are the numbers of one long call), with the campaign's
   faults applied at the samples whose stamps fall in their windows;
3. the DUT gets exactly what the sensor nodes publish of those samples (``dut: {path: chip}``: the
   chip emulators get them and the DUT's drivers read the buses, ``closedloop_chip``) and runs its period
   (estimators, selector, failsafes, mission, control) at the end of the period; its command
   applies from then on (one period of latency, as a command written at the end of a PX4 control
   cycle).

The result is the flight's truth, the DUT's log (commands, estimates, status, events) and the
physical events (impact, flip, geofence) read from the truth. The runner then records the bag from
that truth with the same sensor models and streams (a second, batched pass: the models are
deterministic and segment-invariant, so the bag holds the very samples the DUT saw; a test checks
it), so open- and closed-loop bags share one recording path.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_autopilot.conversions import command_fields, estimate_fields, event_fields, status_fields
from hil_campaigns.bag import BagWriter, blank, header_msg
from hil_campaigns.campaign import Campaign
from hil_campaigns.closedloop_chip import ChipDut
from hil_campaigns.dut import DutLog, DutSpec, ReferenceDut
from hil_campaigns.errors import CampaignError
from hil_dynamics.models.outcome import FlightEvent, FlightLimits, flight_events
from hil_dynamics.models.sim import Simulator
from hil_dynamics.models.state import TRUTH_FIELDS, TruthBatch
from hil_faults.models.actuator import actuator_faults, rotor_effectiveness

__all__ = ["ClosedLoopFlight", "fly", "write_dut_topics"]

LOOKBACK_S = 2.0  # truth the sensor models may read before a sample (the runner's recording margin)

SensorFactory = Callable[[str], tuple[Any, np.random.Generator, int]]
"""``factory(instance) -> (model, generator, period_ns)``: a fresh sensor model as the runner builds it."""


@dataclass
class ClosedLoopFlight:
    """One closed-loop flight: truth (one row per physics step), the DUT's log, physical events."""

    truth: TruthBatch
    log: DutLog
    events: list[FlightEvent]
    seen: dict[str, list[Any]] = field(default_factory=dict)  # samples given to the DUT (keep_samples)


def fly(c: Campaign, spec: DutSpec, sim_kwargs: Mapping[str, Any], sensors: SensorFactory, *,
        limits: FlightLimits | None = None, progress: Callable[[str, float, float], None] | None = None,
        keep_samples: bool = False) -> ClosedLoopFlight:
    """Fly campaign ``c`` with the DUT of ``spec`` (see the module doc).

    ``sim_kwargs``: the keyword arguments of ``hil_dynamics.models.sim.simulate`` for ``c`` (the
    runner's ``sim_kwargs``); ``sensors``: builds each instance's model, generator and sample period.
    """
    if not spec.closed_loop:
        raise CampaignError("fly: the campaign's dut is 'none' (open loop): nothing to fly")
    kw = dict(sim_kwargs)
    duration_s = float(kw.pop("duration_s"))
    sim = Simulator(**kw)
    targets = {n: s.kind for n, s in c.sensors.items()}
    if spec.path == "chip":  # the DUT reads the chip emulators through its drivers (closedloop_chip)
        dut: ReferenceDut = ChipDut(spec, c, sim.task, targets)
    else:
        dut = ReferenceDut(spec, c.vehicle, sim.task, targets)
    phys_ns = int(round(1e9 / sim.rate_hz))
    steps = dut.period_ns / phys_ns
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise CampaignError(f"field 'physics_rate_hz': {sim.rate_hz:g} Hz is not a multiple of the DUT's control "
                            f"rate {1e9 / dut.period_ns:g} Hz; allowed: an integer number of physics steps per period")
    n_steps = int(round(steps))
    loe = actuator_faults(c.faults, sim.airframe.n_act)  # motor/propeller loss of effectiveness
    models = {name: sensors(name) for name in c.sensors}
    first = sim.state_row()
    if not sim.task.start.on_ground:
        dut.airborne_start(0, first.pos_ned_m[0], first.vel_ned_mps[0], first.quat_wxyz[0])
    u0 = sim.controls if not sim.task.start.on_ground else np.zeros(sim.airframe.n_act)
    u: NDArray[np.float64] = u0.astype(np.float32).astype(np.float64)  # float32 on the wire, as in the graph
    armed = True
    n_periods = int(round(duration_s * 1e9)) // dut.period_ns
    total_steps = int(round(duration_s * sim.rate_hz))
    # the flight's truth in one preallocated block; each period's window is a view of it (no copies)
    store = {name: np.empty((total_steps,) + getattr(first, name).shape[1:], getattr(first, name).dtype)
             for name in TRUTH_FIELDS}
    frozen = {name: a.view() for name, a in store.items()}  # read-only views: a window's slices need no flag set
    for a in frozen.values():
        a.setflags(write=False)
    seen: dict[str, list[Any]] = {n: [] for n in c.sensors} if keep_samples else {}
    next_t = {n: 0 for n in c.sensors}
    done = 0
    lookback = int(round(LOOKBACK_S * sim.rate_hz)) + 1
    for k in range(n_periods + 1):
        n = min(n_steps, total_steps - done)
        if n <= 0:
            break
        eff = rotor_effectiveness(loe, sim.airframe.n_act, k * dut.period_ns) if loe else None  # held a period
        part = sim.run_commanded(n, u, armed=armed, effectiveness=eff)
        for name in TRUTH_FIELDS:
            store[name][done:done + n] = getattr(part, name)
        lo = max(done - lookback, 0)  # the models look back (the GNSS receiver's latency): as the recording pass
        done += n
        window = TruthBatch._trusted(**{name: frozen[name][lo:done] for name in TRUTH_FIELDS})
        t_end = k * dut.period_ns + n * phys_ns  # this period's samples: the grid points before t_end
        for name, (model, rng, period) in models.items():
            t_first = next_t[name]
            if t_first >= t_end:
                continue
            t = np.arange(t_first, t_end, period, dtype=np.int64)
            next_t[name] = int(t[-1]) + period
            sample = model.measure(window, t, rng)
            dut.push(name, sample, name)
            if keep_samples:
                seen[name].append(sample)
        if n == n_steps:
            u, armed = dut.update(t_end)
            # what the dynamics applies: ActuatorCommand.controls is float32 on the wire (graph == offline)
            u = u.astype(np.float32).astype(np.float64)
        if progress is not None and k % 250 == 0:
            progress("closed loop", t_end * 1e-9, duration_s)
    truth = TruthBatch._trusted(**{name: frozen[name][:done] for name in TRUTH_FIELDS})
    return ClosedLoopFlight(truth, dut.log, flight_events(truth, limits), seen)


def write_dut_topics(bag: BagWriter, flight: ClosedLoopFlight) -> None:
    """The DUT's outputs as the autopilot node publishes them, field for field (hil_autopilot.conversions'
    builders, the node's): /hil/actuators (every control period; ``lockstep`` True, what the node sends
    in lockstep), /hil/dut/estimate (nav_msgs/Odometry: pose in map ENU, twist in base_link FLU, the
    EKF's variances), /hil/dut/status (one hil_msgs/EstimatorStatus per estimator instance) at the
    status rate, /hil/dut/events."""
    s = bag.store
    log = flight.log
    for key, value in getattr(log, "custom_data", dict)().items():  # the chip path's driver counters
        bag.set_custom_data(key, value)
    bag.add_topic("/hil/actuators", "hil_msgs/msg/ActuatorCommand")
    bag.add_topic("/hil/dut/estimate", "nav_msgs/msg/Odometry")
    bag.add_topic("/hil/dut/status", "hil_msgs/msg/EstimatorStatus")
    bag.add_topic("/hil/dut/events", "hil_msgs/msg/AutopilotEvent")

    def vec3(v: Any) -> Any:
        return blank("geometry_msgs/msg/Vector3", s, x=v[0], y=v[1], z=v[2])

    for t, u, armed in zip(log.cmd_t_ns, log.cmd_controls, log.cmd_armed, strict=True):
        f = command_fields(t, u, armed)
        f["t_ns"] = np.uint64(f["t_ns"])
        f["controls"] = np.asarray(f["controls"], dtype=np.float32)
        bag.write("/hil/actuators", t, blank("hil_msgs/msg/ActuatorCommand", s, header=header_msg(t, "", s), **f))
    for e in log.est:
        f = estimate_fields(e)
        (px, py, pz), (qx, qy, qz, qw) = f["position"], f["orientation"]
        pose = blank("geometry_msgs/msg/PoseWithCovariance", s, pose=blank(
            "geometry_msgs/msg/Pose", s, position=blank("geometry_msgs/msg/Point", s, x=px, y=py, z=pz),
            orientation=blank("geometry_msgs/msg/Quaternion", s, x=qx, y=qy, z=qz, w=qw)),
            covariance=np.asarray(f["pose_covariance"], dtype=np.float64))
        twist = blank("geometry_msgs/msg/TwistWithCovariance", s, twist=blank(
            "geometry_msgs/msg/Twist", s, linear=vec3(f["linear"])),
            covariance=np.asarray(f["twist_covariance"], dtype=np.float64))
        bag.write("/hil/dut/estimate", e.t_ns, blank(
            "nav_msgs/msg/Odometry", s, header=header_msg(e.t_ns, f["frame_id"], s),
            child_frame_id=f["child_frame_id"], pose=pose, twist=twist))
    for st in log.status:
        f = status_fields(st)
        f["t_ns"] = np.uint64(f["t_ns"])
        f["innov_vel_ned_mps"] = np.asarray(f["innov_vel_ned_mps"], dtype=np.float32)
        f["innov_pos_ne_m"] = np.asarray(f["innov_pos_ne_m"], dtype=np.float32)
        bag.write("/hil/dut/status", st.t_ns, blank("hil_msgs/msg/EstimatorStatus", s,
                                                    header=header_msg(st.t_ns, "", s), **f))
    for ev in log.events:
        f = event_fields(ev)
        f["t_ns"] = np.uint64(f["t_ns"])
        bag.write("/hil/dut/events", ev.t_ns, blank("hil_msgs/msg/AutopilotEvent", s,
                                                    header=header_msg(ev.t_ns, "", s), **f))
