"""The closed loop offline: dynamics -> sensors (with the campaign's faults) -> DUT -> actuators.

``fly(campaign, dut_spec, sensors)`` co-simulates one campaign with the device under test in one
process, control period by control period (the DUT's rate, 250 Hz for the reference autopilot):

1. the dynamics advance one control period with the DUT's last command held (one compiled call,
   ``Simulator.run_commanded``), giving the truth rows of the period;
2. every sensor model measures the samples of its own grid that fall in the period (the models
   carry their state across calls, so these are the numbers of one long call), with the campaign's
   faults applied at the samples whose stamps fall in their windows;
3. the DUT gets exactly what the sensor nodes publish of those samples and runs its period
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

from hil_campaigns.campaign import Campaign
from hil_campaigns.dut import DutLog, DutSpec, ReferenceDut
from hil_campaigns.errors import CampaignError
from hil_dynamics.models.outcome import FlightEvent, FlightLimits, flight_events
from hil_dynamics.models.sim import Simulator
from hil_dynamics.models.state import TruthBatch

__all__ = ["ClosedLoopFlight", "fly"]

SensorFactory = Callable[[str], tuple[Any, np.random.Generator, int]]
"""``factory(instance) -> (model, generator, period_ns)``: a fresh sensor model as the runner builds it."""


@dataclass
class ClosedLoopFlight:
    """One closed-loop flight: truth (one row per physics step), the DUT's log, physical events."""

    truth: TruthBatch
    log: DutLog
    events: list[FlightEvent]
    period_ns: int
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
    dut = ReferenceDut(spec, c.vehicle, sim.task, targets)
    phys_ns = int(round(1e9 / sim.rate_hz))
    steps = dut.period_ns / phys_ns
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise CampaignError(f"field 'physics_rate_hz': {sim.rate_hz:g} Hz is not a multiple of the DUT's control "
                            f"rate {1e9 / dut.period_ns:g} Hz; allowed: an integer number of physics steps per period")
    n_steps = int(round(steps))
    models = {name: sensors(name) for name in c.sensors}
    first = sim.state_row()
    if not sim.task.start.on_ground:
        dut.airborne_start(0, first.pos_ned_m[0], first.vel_ned_mps[0], first.quat_wxyz[0])
    u: NDArray[np.float64] = sim.controls if not sim.task.start.on_ground else np.zeros(sim.airframe.n_act)
    armed = True
    n_periods = int(round(duration_s * 1e9)) // dut.period_ns
    total_steps = int(round(duration_s * sim.rate_hz))
    rows: list[TruthBatch] = []
    prev: TruthBatch | None = None
    seen: dict[str, list[Any]] = {n: [] for n in c.sensors} if keep_samples else {}
    next_t = {n: 0 for n in c.sensors}
    done = 0
    for k in range(n_periods + 1):
        n = min(n_steps, total_steps - done)
        if n <= 0:
            break
        part = sim.run_commanded(n, u, armed=armed)
        done += n
        rows.append(part)
        t_end = k * dut.period_ns + n * phys_ns  # this period's samples: the grid points before t_end
        window = part if prev is None else TruthBatch.concat([prev, part])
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
        prev = part.row(len(part) - 1)
        if n == n_steps:
            u, armed = dut.update(t_end)
        if progress is not None and k % 250 == 0:
            progress("closed loop", t_end * 1e-9, duration_s)
    truth = TruthBatch.concat(rows)
    return ClosedLoopFlight(truth, dut.log, flight_events(truth, limits), dut.period_ns, seen)
