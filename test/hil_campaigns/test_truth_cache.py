"""Runs that fly the same flight share it (the runner's truth cache), and get the bag a fresh run gets."""

from __future__ import annotations

import dataclasses
import hashlib

import pytest

from hil_campaigns.bag import read_bag
from hil_campaigns.campaign import parse_campaign
from hil_campaigns.runner import run_campaign, truth_cache

CAMPAIGN = """\
name: cache_test
seed: 3
duration_s: 1.0
vehicle: quad_x_f450
dut: none  # open loop: these tests check the recording path, not the flight
task: {type: hover, alt_m: 2.0}
wind: {vel_ned_mps: [1.0, 0.0, 0.0], gust_std_mps: GUST}
sensors:
  imu0: {chip: icm20689}
faults:
  - {fault_id: f1, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5, onset_s: 0.2, duration_s: 0.3}
"""


def _campaign(gust: float, seed: int, magnitude: float = 0.5):
    c = parse_campaign(CAMPAIGN.replace("GUST", repr(gust)))
    return dataclasses.replace(c, seed=seed, faults=(dataclasses.replace(c.faults[0], magnitude=magnitude),))


def _digest(path):
    return hashlib.sha256(b"".join(p.name.encode() + p.read_bytes() for p in sorted(path.iterdir()))).hexdigest()


@pytest.fixture(autouse=True)
def _fresh_cache():
    truth_cache.clear()
    yield
    truth_cache.clear()


def test_a_fault_sweep_without_gusts_flies_once_and_each_bag_equals_a_fresh_run(tmp_path):
    first = run_campaign(_campaign(0.0, seed=3, magnitude=0.5), tmp_path / "a")
    second = run_campaign(_campaign(0.0, seed=4, magnitude=0.9), tmp_path / "b")
    assert (truth_cache.misses, truth_cache.hits) == (1, 1)
    a, b = read_bag(first.bag_path), read_bag(second.bag_path)
    assert a["/hil/truth"].raw == b["/hil/truth"].raw
    assert a["/hil/imu0/imu"].raw != b["/hil/imu0/imu"].raw  # other seed, other fault: other measurements
    truth_cache.clear()
    fresh = run_campaign(_campaign(0.0, seed=4, magnitude=0.9), tmp_path / "c")
    assert truth_cache.misses == 1 and truth_cache.hits == 0
    assert _digest(fresh.bag_path) == _digest(second.bag_path)


def test_with_gusts_the_seed_is_part_of_the_flight(tmp_path):
    run_campaign(_campaign(1.0, seed=3), tmp_path / "a")
    run_campaign(_campaign(1.0, seed=4), tmp_path / "b")
    assert (truth_cache.misses, truth_cache.hits) == (2, 0)
    run_campaign(_campaign(1.0, seed=3, magnitude=0.7), tmp_path / "c")
    assert truth_cache.hits == 1


def test_a_different_flight_is_a_miss_and_the_shared_truth_is_read_only(tmp_path):
    run_campaign(_campaign(0.0, seed=3), tmp_path / "a")
    c = _campaign(0.0, seed=3)
    run_campaign(dataclasses.replace(c, task={"type": "hover", "alt_m": 3.0}), tmp_path / "b")
    assert (truth_cache.misses, truth_cache.hits) == (2, 0)
    truth = truth_cache._entries[0][2]
    with pytest.raises(ValueError):
        truth.pos_ned_m[0, 0] = 1.0
