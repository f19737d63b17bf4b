"""The offline run: dynamics, sensor models and bag writer in one process, no middleware.

The dynamics fly the task (``hil_dynamics.models.sim.simulate``, through the truth cache), every
sensor model of the campaign measures the whole flight with the campaign's faults, in segments of
``segment_s`` sim seconds (the models carry their state, so segments give the numbers of one
call), and each segment's messages are serialised in bulk (:mod:`hil_campaigns.runner.messages`)
and written as blocks, then the bag is flushed, so chunks are in time order. The campaign's
``record`` key (:mod:`hil_campaigns.record_spec`) chooses the topics (the bag writer's ``keep``
filter; the sensor topics skip building what it drops), the truth rate and the chunk compression.
"""

from __future__ import annotations

import dataclasses
import json
from collections import OrderedDict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_campaigns.bag import BagWriter, blank, header_msg
from hil_campaigns.campaign import Campaign, SensorSpec
from hil_campaigns.closedloop import ClosedLoopFlight, fly, write_dut_topics
from hil_campaigns.outcome import RUN_SUMMARY_KEY, RunSummary, classify
from hil_campaigns.runner.faults import write_faults
from hil_campaigns.runner.messages import SensorTopics, layout
from hil_campaigns.runner.models import custom_data, sensor_with_stream, sim_kwargs, truth_cache
from hil_campaigns.runner.result import Progress, StageClock
from hil_dynamics.models.state import TruthBatch
from hil_faults.models.fault import FaultCase

__all__ = ["FrameHook", "SensorWriter", "run_offline"]

FrameHook = Callable[[str, str, Any, NDArray[np.int64]], Any]
"""``frames(instance, kind, sample, t_ns) -> iterable of raw frames`` for the offline run's bus frames.

Called once per sensor and segment with the model's sample batch; each frame has the fields of
``hil_msgs/RawFrame`` without the header as attributes (``t_ns, chip, instance, bus, direction,
sequence, data, clean_data, fault_mask, fault_ids``: hil_adapter_bridge's ``RawFrameRecord``). The
frames go to ``/hil/bridge/raw`` stamped with their ``t_ns``.
"""


class SensorWriter:
    """One sensor instance offline: its model, generator, sample grid and topics (as its node publishes)."""

    def __init__(self, name: str, spec: SensorSpec, faults: Sequence[FaultCase], seed: int, bag: BagWriter,
                 temperature_decimation: int = 10, start_epoch_utc: str | None = None) -> None:
        self.name, self.kind = name, spec.kind
        self.model, self.rng = sensor_with_stream(name, spec, faults, seed, start_epoch_utc)
        self.rate_hz = float(self.model.rate_hz)
        self.period_ns = int(round(1e9 / self.rate_hz))
        self.bag = bag
        self.topics = SensorTopics(name, spec.kind, self.model, bag, temperature_decimation)

    def grid(self, last_truth_ns: int) -> NDArray[np.int64]:
        """The node's sample times: ``k * period`` from t = 0 up to the last truth sample."""
        return np.arange(0, last_truth_ns // self.period_ns + 1, dtype=np.int64) * self.period_ns

    def write(self, truth: TruthBatch, t: NDArray[np.int64], clock: StageClock, frames: FrameHook | None = None) -> None:
        """Measure at ``t`` and write every topic of the segment (stages ``<name> model`` / ``messages``)."""
        with clock(f"{self.name} model"):
            sample = self.model.measure(truth, t, self.rng)
        if frames is not None:
            with clock("bus frames"):
                write_frames(self.bag, frames(self.name, self.kind, sample, t))
        with clock(f"{self.name} messages"):
            self.topics.write(sample, t)


def write_frames(bag: BagWriter, frames: Any) -> None:
    """Record the frames of a FrameHook on /hil/bridge/raw (hil_msgs/RawFrame)."""
    bag.add_topic("/hil/bridge/raw", "hil_msgs/msg/RawFrame")
    s = bag.store
    for f in frames:
        t = int(f.t_ns)
        bag.write("/hil/bridge/raw", t, blank(
            "hil_msgs/msg/RawFrame", s, header=header_msg(t, "", s), t_ns=t,
            chip=str(f.chip), instance=int(f.instance), bus=str(f.bus), direction=int(f.direction),
            sequence=int(f.sequence), data=np.frombuffer(bytes(f.data), np.uint8),
            clean_data=np.frombuffer(bytes(f.clean_data), np.uint8),
            fault_mask=np.frombuffer(bytes(f.fault_mask), np.uint8), fault_ids=[str(x) for x in f.fault_ids]))


def sensor_factory(c: Campaign) -> Callable[[str], tuple[Any, np.random.Generator, int]]:
    """Fresh sensor models with the run's generators, as the recording pass builds them (``SensorWriter``)."""
    def make(name: str) -> tuple[Any, np.random.Generator, int]:
        model, rng = sensor_with_stream(name, c.sensors[name], c.faults, c.seed, c.start_epoch or None)
        return model, rng, int(round(1e9 / float(model.rate_hz)))
    return make


_TWINS: OrderedDict[str, ClosedLoopFlight] = OrderedDict()  # per process: a sweep's runs share their twins
_TWINS_KEPT = 8


def fault_free_twin(c: Campaign) -> ClosedLoopFlight:
    """The closed-loop flight of ``c`` without its faults (same seed, task, sensors, DUT), flown once per
    process for every campaign that differs from it only in faults, name, description or record
    profile (the last ``_TWINS_KEPT``; the flight is deterministic, so a cached twin is the same twin)."""
    clean = dataclasses.replace(c, faults=())
    key = json.dumps([sim_kwargs(clean), {n: dataclasses.asdict(s) for n, s in c.sensors.items()},
                      dataclasses.asdict(c.dut)], sort_keys=True, default=str)
    twin = _TWINS.get(key)
    if twin is None:
        twin = fly(clean, c.dut, sim_kwargs(clean), sensor_factory(clean))
        _TWINS[key] = twin
        while len(_TWINS) > _TWINS_KEPT:
            _TWINS.popitem(last=False)
    else:
        _TWINS.move_to_end(key)
    return twin


def fly_campaign(c: Campaign, progress: Progress | None = None) -> tuple[ClosedLoopFlight, RunSummary]:
    """The closed-loop flight of ``c`` and its summary (against the fault-free twin when asked)."""
    flight = fly(c, c.dut, sim_kwargs(c), sensor_factory(c), progress=progress)
    twin = None
    if c.dut.twin and c.faults:
        twin = fault_free_twin(c)
    elif c.dut.twin:
        twin = flight
    return flight, classify(flight, twin, c.faults)


def run_offline(c: Campaign, bag_path: Path, storage: str, progress: Progress | None, segment_s: float,
                clock: StageClock, frames: FrameHook | None = None) -> BagWriter:
    """Run ``c`` offline into a new bag at ``bag_path`` (the module docstring); returns the closed writer."""
    duration_ns = int(round(c.duration_s * 1e9))
    flight = None
    if c.dut.closed_loop:
        with clock("closed loop"):
            flight, summary = fly_campaign(c, progress)
        truth = flight.truth
    else:
        with clock("dynamics"):
            truth = truth_cache.simulate(sim_kwargs(c))
    if progress:
        progress("dynamics", c.duration_s, c.duration_s)
    rec = c.record
    bag = BagWriter(bag_path, storage=storage, custom_data=custom_data(c, "offline"),
                    compression=rec.chunk_compression, keep=None if rec.profile == "full" else rec.keeps).open()
    truth_step = rec.truth_step(c.physics_rate_hz)
    try:
        if flight is not None:
            bag.set_custom_data(RUN_SUMMARY_KEY, summary.to_json())
            with clock("dut messages"):
                write_dut_topics(bag, flight)
        with clock("faults"):
            write_faults(bag, c, duration_ns)
        bag.add_topic("/hil/truth", "hil_msgs/msg/VehicleState")
        truth_layout = layout("hil_msgs/msg/VehicleState", "ned", bag.store)
        with clock("sensor setup"):
            sensors = [SensorWriter(name, spec, c.faults, c.seed, bag, start_epoch_utc=c.start_epoch or None)
                       for name, spec in c.sensors.items()]
            grids = [s.grid(int(truth.t_ns[-1])) for s in sensors]
        seg_ns = max(int(round(segment_s * 1e9)), 1)
        for s0 in range(0, duration_ns, seg_ns):
            s1 = min(s0 + seg_ns, duration_ns)
            i0, i1 = np.searchsorted(truth.t_ns, [s0, s1])
            with clock("truth messages"):
                payload = truth_cache.encoded(truth, i0, i1, truth_layout)
                if truth_step == 1:
                    bag.write_block("/hil/truth", truth.t_ns[i0:i1], payload)
                else:  # every truth_step-th physics step, counted from t = 0
                    sel = np.flatnonzero(np.arange(i0, i1) % truth_step == 0)
                    bag.write_block("/hil/truth", truth.t_ns[i0:i1][sel], payload[sel])
            lo = int(np.searchsorted(truth.t_ns, s0 - 2_000_000_000))  # truth margin for the models' look-back
            hi = int(np.searchsorted(truth.t_ns, s1, side="right"))
            part = truth.slice(lo, hi)
            for sensor, grid in zip(sensors, grids, strict=True):
                t = grid[(grid >= s0) & (grid < s1)]
                if t.size:
                    sensor.write(part, t, clock, frames)
            with clock("bag write"):
                bag.flush()
            if progress:
                progress("offline", s1 * 1e-9, c.duration_s)
        with clock("bag write"):
            bag.close()
    except BaseException:
        bag.abort()
        raise
    return bag


