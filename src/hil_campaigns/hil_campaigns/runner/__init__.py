"""Campaign runner: one campaign, one rosbag2, offline in one process or over the ROS graph.

``run_campaign(campaign, out_dir, mode='offline'|'ros', progress=callable) -> RunResult``.

Offline (:mod:`.offline`, no middleware): the dynamics fly the task, every sensor model of the
campaign measures the whole flight with the campaign's faults in segments of ``segment_s`` sim
seconds, and each segment's messages are serialised in bulk and written as blocks. Over the graph
(:mod:`.graph`): the recorder, fault_injector, the sensor nodes and dynamics_node in one process.
The bag holds:

* ``/hil/truth`` (hil_msgs/VehicleState, every physics step, frame ``ned``);
* per sensor the faulted and clean topics of docs/contracts.md (``/hil/<imu>/imu`` and
  ``imu_clean``, ``temperature``; ``/hil/<mag>/mag`` and ``mag_clean``; ``/hil/<baro>/pressure``
  and ``pressure_clean``, ``temperature``; ``/hil/<gnss>/fix`` and ``fix_clean``, ``vel``,
  ``status``) and the per-sample ``/hil/<sensor>/label`` (hil_msgs/FaultLabel);
* ``/hil/faults/set`` (the campaign's FaultSet, revision 1, at t = 0) and ``/hil/faults/events``
  (``armed`` at 0, ``active`` at each onset, ``inactive`` at each window end; intermittent faults
  at every switch), as the fault_injector node publishes them (:mod:`.faults`);
* bag metadata (``custom_data``): ``hil.campaign_yaml`` (the campaign file text),
  ``hil.campaign_name``, ``hil.campaign_source``, ``hil.seed``, ``hil.mode``, ``hil.duration_s``,
  ``hil.sensor_seeds``.

Nothing in the bag depends on the wall clock or the host, so the same campaign and seed give the
same bag bytes. Message conventions (frames, covariances, which samples are published) are those of
the sensor nodes (:mod:`.messages`), so both modes give the same payloads. Seeds and models of a
campaign: :mod:`.models`.
"""

from __future__ import annotations

import time
from pathlib import Path

from hil_campaigns.bag import STORAGES
from hil_campaigns.campaign import Campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.runner.faults import fault_events
from hil_campaigns.runner.graph import run_ros
from hil_campaigns.runner.models import load, safe_name, sensor_seed, sim_kwargs, truth_cache
from hil_campaigns.runner.offline import FrameHook, run_offline
from hil_campaigns.runner.result import Progress, RunResult, StageClock

__all__ = [
    "MODES",
    "FrameHook",
    "Progress",
    "RunResult",
    "fault_events",
    "load",
    "run_campaign",
    "sensor_seed",
    "sim_kwargs",
    "truth_cache",
]

MODES = ("offline", "ros")


def run_campaign(campaign: Campaign | str | Path, out_dir: str | Path, mode: str = "offline",
                 progress: Progress | None = None, *, storage: str = "mcap", segment_s: float = 10.0,
                 bag_name: str | None = None, domain_id: int | None = None,
                 frames: FrameHook | None = None) -> RunResult:
    """Run ``campaign`` and record ``out_dir/<bag_name or campaign name>`` (a new rosbag2 directory).

    ``segment_s``: offline batch length; ``domain_id``: ROS domain of a ROS-mode run (default:
    ``ROS_DOMAIN_ID``). ``progress(stage, done_s, total_s)`` is called as sim time advances.
    ``frames``: an offline bus-frame hook (:data:`FrameHook`, e.g. a chip emulator of
    hil_adapter_bridge); its frames are recorded on ``/hil/bridge/raw``.
    """
    t_start = time.perf_counter()
    if mode not in MODES:
        raise CampaignError(f"mode: {mode!r} is not one of {', '.join(MODES)}")
    if storage not in STORAGES:
        raise CampaignError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
    if not segment_s > 0:
        raise CampaignError(f"segment_s: {segment_s} must be > 0 s")
    clock = StageClock()
    with clock("campaign"):
        c = load(campaign)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag_path = out / (bag_name or safe_name(c.name))
    if bag_path.exists():
        raise CampaignError(f"bag path: {bag_path} exists already; choose another --out or remove it")
    if frames is not None and mode != "offline":
        raise CampaignError("frames: the bus-frame hook is for offline runs; over the graph the bridge node "
                            "publishes /hil/bridge/raw")
    if mode == "ros" and c.dut.closed_loop:
        raise CampaignError(f"dut: {c.dut.name!r} over the graph: start it with `hil launch "
                            "config/launch/closed_loop.yaml` (the autopilot node in the graph); `hil run --mode ros` "
                            "records open-loop campaigns (dut: none)")
    if mode == "ros" and not c.record.is_default:
        raise CampaignError(f"record: profile {c.record.profile!r}, compression {c.record.compression!r} over the graph: the recorder node records every /hil topic "
                            "uncompressed; record profiles are for offline runs (allowed with --mode ros: "
                            "profile full, compression none)")
    if mode == "offline":
        bag = run_offline(c, bag_path, storage, progress, segment_s, clock, frames)
    else:
        bag = run_ros(c, bag_path, storage, progress, clock, domain_id=domain_id)
    return RunResult(bag_path=bag_path, mode=mode, campaign=c.name, seed=int(c.seed), sim_s=float(c.duration_s),
                     wall_s=time.perf_counter() - t_start, messages=sum(bag.counts.values()), faults=len(c.faults),
                     topics=dict(bag.counts), stages=dict(clock.stages))
