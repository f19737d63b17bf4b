"""Expansion: grid product and random samples, content-addressed run ids, derived seeds, validation of each point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep import derive_seed, expand, load_sweep, validate_plan


def test_a_grid_expands_to_the_product_with_each_point_in_its_campaign(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write(kit.grid + "replicates: 2\n"))
    plans = expand(spec)
    assert len(plans) == 2 * 3 * 2
    assert [p.index for p in plans] == list(range(12))
    points = {(p.params["faults.0.magnitude"], p.params["faults[fault_id=f1].onset_s"], p.replicate) for p in plans}
    assert points == {(m, o, r) for m in (0.1, 0.9) for o in (0.2, 0.6, 1.0) for r in (0, 1)}
    for plan in plans:
        doc = yaml.safe_load(plan.campaign_text)
        assert doc["faults"][0]["magnitude"] == plan.params["faults.0.magnitude"]
        assert doc["faults"][0]["onset_s"] == plan.params["faults[fault_id=f1].onset_s"]
        assert doc["seed"] == plan.seed == derive_seed(42, plan.run_id)
        assert plan.labels == f"imu0/accel/measurement/bias@{doc['faults'][0]['onset_s']}+0.5"
    assert len({p.seed for p in plans}) == len(plans)
    assert len({p.run_id for p in plans}) == len(plans)
    assert [p.campaign_text for p in expand(spec)] == [p.campaign_text for p in plans]  # deterministic


def test_growing_a_grid_keeps_the_ids_and_seeds_of_the_points_already_there(tmp_path: Path, kit) -> None:
    small = expand(load_sweep(kit.write(kit.grid)))
    grown = expand(load_sweep(kit.write(kit.grid.replace("[0.1, 0.9]", "[0.1, 0.5, 0.9]"))))
    by_id = {p.run_id: p for p in grown}
    assert len(grown) == 9
    for plan in small:
        assert by_id[plan.run_id].seed == plan.seed
        assert by_id[plan.run_id].campaign_text == plan.campaign_text


def test_the_sweep_seed_changes_every_run_seed(tmp_path: Path, kit) -> None:
    a = expand(load_sweep(kit.write(kit.grid)))
    b = expand(load_sweep(kit.write(kit.grid.replace("seed: 42", "seed: 43"))))
    assert [p.run_id for p in a] == [p.run_id for p in b]
    assert all(x.seed != y.seed for x, y in zip(a, b, strict=True))


def test_common_seed_policy_gives_every_point_the_same_seed_per_replicate(tmp_path: Path, kit) -> None:
    plans = expand(load_sweep(kit.write(kit.grid + "replicates: 2\nseed_policy: common\n")))
    for rep in (0, 1):
        assert {p.seed for p in plans if p.replicate == rep} == {derive_seed(42, f"replicate:{rep}")}


def test_seeds_given_as_a_parameter_are_used_as_they_are(tmp_path: Path, kit) -> None:
    plans = expand(load_sweep(kit.write("base: base.yaml\nseed: 5\nparameters:\n  seed: [7, 8, 9]\n")))
    assert [p.seed for p in plans] == [7, 8, 9]
    assert [yaml.safe_load(p.campaign_text)["seed"] for p in plans] == [7, 8, 9]


RANDOM = """\
name: rnd
base: base.yaml
seed: 7
strategy: random
samples: {n}
parameters:
  faults.0.magnitude: {{uniform: [0.1, 2.0], round: 4}}
  faults.0.onset_s: {{loguniform: [0.1, 1.0]}}
  'faults.0.target,faults.0.quantity': [[imu0, accel], [imu0, gyro], [mag0, mag]]
  wind.gust_std_mps: {{integers: [0, 3]}}
"""


def test_a_random_sample_is_seeded_bounded_and_keeps_its_prefix_when_grown(tmp_path: Path, kit) -> None:
    plans = expand(load_sweep(kit.write(RANDOM.format(n=40))))
    assert len(plans) == 40
    mags = np.array([p.params["faults.0.magnitude"] for p in plans])
    onsets = np.array([p.params["faults.0.onset_s"] for p in plans])
    assert np.all((mags >= 0.1) & (mags <= 2.0)) and np.all(np.round(mags, 4) == mags)
    assert np.all((onsets >= 0.1) & (onsets <= 1.0))
    pairs = {(p.params["faults.0.target"], p.params["faults.0.quantity"]) for p in plans}
    assert pairs == {("imu0", "accel"), ("imu0", "gyro"), ("mag0", "mag")}
    assert {p.params["wind.gust_std_mps"] for p in plans} == {0, 1, 2, 3}
    grown = expand(load_sweep(kit.write(RANDOM.format(n=50))))
    assert [p.campaign_text for p in grown[:40]] == [p.campaign_text for p in plans]
    other = expand(load_sweep(kit.write(RANDOM.format(n=40).replace("seed: 7", "seed: 8"))))
    assert [p.params for p in other] != [p.params for p in plans]


def test_a_repeated_grid_value_is_refused_at_expansion(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write("base: base.yaml\nseed: 1\nparameters:\n  faults.0.magnitude: [1, 1]\n"))
    with pytest.raises(CampaignError, match="runs 0 and 1 have the same parameters"):
        expand(spec)


def test_a_point_the_campaign_loader_refuses_is_reported_by_validate_plan(tmp_path: Path, kit) -> None:
    spec = load_sweep(kit.write("base: base.yaml\nseed: 3\nparameters:\n"
                                            "  faults.0.target: [imu0, baro7]\n"))
    errors = [validate_plan(p) for p in expand(spec)]
    assert errors[0] == "" and "baro7" in errors[1] and "target" in errors[1]
