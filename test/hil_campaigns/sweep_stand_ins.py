"""Stand-in run functions for the sweep tests (same signature as ``hil_campaigns.runner.run_campaign``).

Loaded by file path (``<this file>:stand_in_run``) in the calling process and in pool and Dask
workers alike, so this module imports nothing of the test tooling. ``stand_in_run`` writes a real
rosbag2 whose payloads are a pure function of the campaign's seed and parameters, so the sweep
engine is tested apart from the physics; fault modes ``explode``, ``crash`` and ``hang`` make it
raise, kill its process and hang.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml


@dataclass(frozen=True)
class StandInResult:
    bag_path: Path
    messages: int
    sim_s: float


def stand_in_run(campaign: Path, out_dir: Path, mode: str = "offline", progress=None) -> StandInResult:
    """Write a bag of std_msgs/Float64 whose values depend only on the campaign's seed and faults."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    doc = yaml.safe_load(Path(campaign).read_text())
    fault = doc["faults"][0]
    if fault.get("mode") == "explode":
        raise RuntimeError("stand-in: mode explode always fails")
    if fault.get("mode") == "crash":
        os._exit(3)
    if fault.get("mode") == "hang":  # a stuck run; bounded so a missing timeout fails the test, not CI
        give_up = time.monotonic() + 30.0
        while time.monotonic() < give_up:
            time.sleep(0.01)
    store = get_typestore(Stores.ROS2_JAZZY)
    float64 = store.types["std_msgs/msg/Float64"]
    rng = np.random.default_rng(doc["seed"])
    n = int(doc["duration_s"] * 50)
    t_ns = np.arange(n, dtype=np.int64) * 20_000_000
    active = (t_ns >= fault["onset_s"] * 1e9) & (t_ns < (fault["onset_s"] + fault["duration_s"]) * 1e9)
    values = rng.normal(0.0, 0.1, n) + active * float(fault["magnitude"]) + doc["wind"]["gust_std_mps"]
    bag = Path(out_dir) / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/hil/imu0/value", "std_msgs/msg/Float64", typestore=store)
        for t, v in zip(t_ns, values, strict=True):
            writer.write(conn, int(t), store.serialize_cdr(float64(data=float(v)), "std_msgs/msg/Float64"))
    return StandInResult(bag_path=bag, messages=n, sim_s=float(doc["duration_s"]))


def domain_run(campaign: Path, out_dir: Path, mode: str = "offline", progress=None) -> StandInResult:
    """Stand-in that records the worker's ROS domain and pid in a bag-shaped file."""
    bag = Path(out_dir) / "bag"
    bag.mkdir()
    (bag / "domain.txt").write_text(f"{os.environ.get('ROS_DOMAIN_ID')} {os.getpid()}")
    return StandInResult(bag_path=bag, messages=0, sim_s=0.0)
