"""Shared fixtures of the hil_campaigns tests: sweep files and stand-in runs, IMU blocks for bags."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from hil_campaigns.bag import blank, layout_of, stamp_fields
from hil_campaigns.sweep import read_index, resolve_run_fn

ROOT = Path(__file__).resolve().parents[2]
STAND_INS = Path(__file__).resolve().with_name("sweep_stand_ins.py")

BASE = """\
name: tiny
seed: 1
duration_s: 2.0
vehicle: quad_x_f450
dut: none  # open loop: these tests check the recording path, not the flight
wind: {vel_ned_mps: [0.0, 0.0, 0.0], gust_std_mps: 0.0}
task: {type: hover, alt_m: 5.0}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
faults:
  - fault_id: f1
    target: imu0
    quantity: accel
    mode: bias
    magnitude: 0.5
    onset_s: 1.0
    duration_s: 0.5
"""

GRID = """\
name: grid
base: base.yaml
seed: 42
parameters:
  faults.0.magnitude: [0.1, 0.9]
  faults[fault_id=f1].onset_s: {linspace: [0.2, 1.0, 3]}
"""


@dataclass(frozen=True)
class SweepKit:
    """A test's sweep directory (``base.yaml`` written from :data:`BASE`) and the sweep helpers."""

    dir: Path
    base_text: str = BASE
    grid: str = GRID
    stand_in: str = f"{STAND_INS}:stand_in_run"
    domain_stand_in: str = f"{STAND_INS}:domain_run"

    def write(self, body: str, name: str = "sweep.yaml") -> Path:
        p = self.dir / name
        p.write_text(body)
        return p

    def run_stand_in(self, campaign: Path, out_dir: Path) -> Any:
        """``stand_in_run`` called in this process (a ``StandInResult``)."""
        return resolve_run_fn(self.stand_in)(campaign, out_dir)

    @staticmethod
    def payloads(bag: Path) -> list[tuple[str, int, bytes]]:
        """Every message of a bag as (topic, log time, CDR bytes), read by rosbags."""
        from rosbags.rosbag2 import Reader

        with Reader(bag) as reader:
            return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]

    @staticmethod
    def index_fields(out: Path) -> list[tuple]:
        """The run-for-run content of an index: everything but timing, worker and resume flags."""
        rows = read_index(out)
        keep = [k for k in rows[0] if k not in ("wall_s", "cpu_s", "worker", "resumed") and not k.startswith("m.")]
        return [tuple(row[k] for k in keep) for row in rows]


@pytest.fixture
def base_file(tmp_path: Path) -> Path:
    p = tmp_path / "base.yaml"
    p.write_text(BASE)
    return p


@pytest.fixture
def kit(tmp_path: Path, base_file: Path) -> SweepKit:
    return SweepKit(dir=tmp_path)


@pytest.fixture
def real_sweep_file(tmp_path: Path) -> Path:
    """A sweep of two accel-bias magnitudes over a 3 s version of the default campaign (for the real runner)."""
    (tmp_path / "short.yaml").write_text(
        f"base: {ROOT / 'config' / 'campaigns' / 'default.yaml'}\nname: sweep_e2e\nduration_s: 3.0\n"
        "faults:\n"
        "  - {fault_id: accel-bias-x, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,\n"
        "     onset_s: 1.0, duration_s: 1.0}\n"
        "  - {fault_id: baro-stuck, target: baro0, quantity: pressure, mode: stuck, onset_s: 1.5, duration_s: 1.0}\n")
    path = tmp_path / "sweep.yaml"
    path.write_text("name: e2e\nbase: short.yaml\nseed: 77\nparameters:\n"
                    "  faults[fault_id=accel-bias-x].magnitude: [0.2, 0.8]\n")
    return path


ImuBlock = tuple[NDArray[np.int64], NDArray[np.uint8], NDArray[np.float64]]
IMU_TEMPLATE = blank("sensor_msgs/msg/Imu", header=blank("std_msgs/msg/Header", frame_id="imu0"))


@pytest.fixture
def imu_block() -> Callable[..., ImuBlock]:
    """``imu_block(n, t0_ns=0, dt_ns=1_000_000)``: stamps, n encoded Imu messages, their accelerations."""

    def make(n: int, t0_ns: int = 0, dt_ns: int = 1_000_000) -> ImuBlock:
        layout = layout_of("sensor_msgs/msg/Imu", IMU_TEMPLATE)
        t = t0_ns + np.arange(n, dtype=np.int64) * dt_ns
        acc = np.random.default_rng(1).normal(size=(n, 3))
        return t, layout.encode({**stamp_fields(t), "linear_acceleration": acc}), acc

    return make
