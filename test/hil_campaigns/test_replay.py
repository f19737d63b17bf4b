"""A bag replays: its metadata alone (campaign text + seed) reproduces it byte for byte."""

from __future__ import annotations

import hashlib

from hil_campaigns.bag import bag_custom_data
from hil_campaigns.campaign import parse_campaign
from hil_campaigns.runner import run_campaign

CAMPAIGN = """\
name: replay_test
seed: 21
duration_s: 0.6
physics_rate_hz: 1000.0
vehicle: quad_x_f450
dut: none  # open loop: these tests check the recording path, not the flight
task: {type: hover, alt_m: 2.0}
sensors:
  imu0: {chip: icm20689, rate_hz: 1000.0}
  mag0: {chip: ist8310, rate_hz: 100.0}
faults:
  - {target: imu0, quantity: gyro, mode: noise, magnitude: 3.0, params: {std: 0.01}, onset_s: 0.2, duration_s: 0.2}
  - {target: mag0, quantity: mag, mode: spike, magnitude: 1.0e-4, onset_s: 0.3, duration_s: 0.1}
"""


def _digest(bag):
    return hashlib.sha256(b"".join(p.name.encode() + p.read_bytes() for p in sorted(bag.iterdir()))).hexdigest()


def test_the_campaign_text_and_seed_in_the_bag_reproduce_the_bag(tmp_path):
    first = run_campaign(parse_campaign(CAMPAIGN, seed=5), tmp_path / "first")  # a seed override, too
    meta = bag_custom_data(first.bag_path)
    assert meta["hil.seed"] == "5" and "seed: 21" in meta["hil.campaign_yaml"]
    replay = parse_campaign(meta["hil.campaign_yaml"], seed=int(meta["hil.seed"]))
    second = run_campaign(replay, tmp_path / "second")
    assert _digest(second.bag_path) == _digest(first.bag_path)
