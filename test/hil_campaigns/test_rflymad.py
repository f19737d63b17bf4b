"""The RflyMAD-style sweep (config/sweeps/rflymad_style.yaml) and the motor loss-of-effectiveness fault."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from hil_campaigns.campaign import load_campaign, parse_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.runner.models import sim_kwargs
from hil_campaigns.sweep import expand, load_sweep, load_sweep_text, read_index, run_sweep, validate_plan
from hil_campaigns.sweep.aggregate import case_keys
from hil_campaigns.sweep.executors import SerialExecutor
from hil_dynamics.models import core as C
from hil_dynamics.models.airframe import load_airframe, rotors_with_effectiveness
from hil_dynamics.models.sim import Simulator
from hil_faults.errors import FaultError
from hil_faults.models.actuator import actuator_faults, rotor_effectiveness
from hil_faults.models.fault import FaultCase

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "config" / "sweeps" / "rflymad_style.yaml"
STATUSES = {"hover", "climb", "descend", "cruise", "turn", "mission"}


def _loe(target: str = "motor0", magnitude: float = 0.5, **kw: float | str) -> FaultCase:
    return FaultCase(fault_id="loe", target=target, layer="actuator", mode="loe", magnitude=magnitude,
                     onset_s=1.0, **kw).validate()


def test_the_rflymad_sweep_expands_to_fault_types_x_magnitudes_x_six_statuses_x_seeds() -> None:
    spec = load_sweep(SWEEP)
    plans = expand(spec)
    cases = spec.parameters[-1].grid_values()
    assert len(plans) == len(cases) * 6 * spec.replicates == 31 * 6 * 5
    rows = [{"labels": p.labels, "p.task": json.dumps(p.params["task"]),
             "p.faults.0.magnitude": p.params["faults.0.magnitude"]} for p in plans]
    keys = case_keys(rows)
    fault_types = {k[0] for k in keys}
    assert len(fault_types) >= 11 and {"motor0/actuator/loe", "motors/actuator/loe"} <= fault_types
    assert {k[1] for k in keys} == STATUSES
    assert len(set(keys)) == 31 * 6  # every (fault type, magnitude, status) cell holds the 5 seeds
    assert len({p.seed for p in plans}) == spec.replicates  # common seeds: the fault is the only difference
    for plan in plans[:: len(plans) // 40]:  # a spread of the expanded campaigns passes the loader
        assert validate_plan(plan) == ""


def test_a_motor_fault_is_validated_as_an_actuator_target() -> None:
    assert _loe().target == "motor0" and _loe("motors", 0.0).magnitude == 0.0
    with pytest.raises(FaultError, match="unknown actuator target 'imu0'; allowed: motors, motor<i>") as exc:
        _loe("imu0")
    assert exc.value.field == "target"
    with pytest.raises(FaultError, match=r"magnitude.*allowed: \[0, 1\]"):
        _loe(magnitude=1.5)
    with pytest.raises(FaultError, match="must be empty for layer 'actuator'"):
        _loe(quantity="accel")
    with pytest.raises(FaultError, match="motor7.*allowed: motors, motor0..motor3"):
        actuator_faults([_loe("motor7")], 4)


def test_rotor_effectiveness_follows_the_fault_window_and_profile() -> None:
    faults = actuator_faults([_loe("motor1", 0.5, duration_s=2.0), _loe("motors", 0.8, profile="ramp",
                                                                       profile_time_s=1.0)], 4)
    assert rotor_effectiveness(faults, 4, 500_000_000).tolist() == [1.0, 1.0, 1.0, 1.0]
    assert rotor_effectiveness(faults, 4, 1_500_000_000) == pytest.approx([0.9, 0.45, 0.9, 0.9])
    assert rotor_effectiveness(faults, 4, 3_500_000_000) == pytest.approx([0.8, 0.8, 0.8, 0.8])


def test_the_rotor_model_scales_thrust_and_torque_and_the_vehicle_feels_it() -> None:
    af = load_airframe("quad_x_f450")
    act = rotors_with_effectiveness(af.ACT, [0.5, 1.0, 1.0, 1.0])
    assert act[0, C.A_KT] == 0.5 * af.ACT[0, C.A_KT] and act[0, C.A_KQ] == 0.5 * af.ACT[0, C.A_KQ]
    assert np.array_equal(act[1:], af.ACT[1:])
    with pytest.raises(Exception, match=r"effectiveness: expected 4 factors in \[0, 1\]"):
        rotors_with_effectiveness(af.ACT, [1.2, 1.0, 1.0, 1.0])
    kw = {"vehicle": "quad_x_f450", "task": {"type": "hover", "alt_m": 5.0}, "rate_hz": 1000.0, "seed": 1}
    runs = []
    for eff in (None, [1.0] * 4, [0.5, 1.0, 1.0, 1.0]):
        sim = Simulator(**kw)
        u = sim.controls.copy()
        runs.append(sim.run_commanded(500, u, effectiveness=eff))
    assert np.array_equal(runs[0].pos_ned_m, runs[1].pos_ned_m)  # factors of 1 change nothing
    tilt = np.abs(runs[2].quat_wxyz[-1, 1:3]).max() - np.abs(runs[0].quat_wxyz[-1, 1:3]).max()
    assert tilt > 0.01 and runs[2].pos_ned_m[-1, 2] > runs[0].pos_ned_m[-1, 2]  # rolls and sinks


def test_an_actuator_fault_in_an_open_loop_campaign_is_refused() -> None:
    c = parse_campaign("base: sweep_closed_loop.yaml\ndut: none\nfaults:\n  - {fault_id: f1, target: motor0, "
                       "layer: actuator, mode: loe, magnitude: 0.5, onset_s: 5.0}\n",
                       base_dir=ROOT / "config" / "campaigns")
    with pytest.raises(CampaignError, match=r"faults\[0\].layer.*closed loop.*dut: none"):
        sim_kwargs(c)
    assert sim_kwargs(load_campaign(ROOT / "config" / "campaigns" / "sweep_closed_loop.yaml"))["duration_s"] == 30.0


def test_an_actuator_fault_is_refused_in_mode_ros_before_anything_starts(tmp_path: Path) -> None:
    from hil_campaigns.runner.graph import run_ros
    from hil_campaigns.runner.result import StageClock

    c = parse_campaign("base: sweep_closed_loop.yaml\nfaults:\n  - {fault_id: f1, target: motors, layer: actuator, "
                       "mode: loe, magnitude: 0.5, onset_s: 5.0}\n", base_dir=ROOT / "config" / "campaigns")
    with pytest.raises(CampaignError, match=r"faults\[0\].layer.*offline only"):
        run_ros(c, tmp_path / "bag", "mcap", None, StageClock())
    assert not (tmp_path / "bag").exists()


@pytest.mark.slow
def test_a_small_subset_of_the_rflymad_sweep_runs_closed_loop(tmp_path: Path) -> None:
    text = SWEEP.read_text().replace("duration_s: [60.0]", "duration_s: [6.0]").replace(
        "faults.0.onset_s: [20.0]", "faults.0.onset_s: [2.0]")
    spec = load_sweep_text(text, source=str(SWEEP), base_dir=SWEEP.parent)
    plans = expand(spec)

    def pick(label: str, status: str, magnitude: float) -> str:
        return next(p.run_id for p in plans if p.labels.startswith(label) and p.replicate == 0
                    and p.params["task"]["type"] == status and p.params["faults.0.magnitude"] == magnitude)

    only = [pick("motor0/-/actuator/loe", "hover", 0.2), pick("gnss0/position/measurement/off", "waypoints", 0.0),
            pick("baro0/pressure/measurement/drift", "circle", 50.0)]
    out = tmp_path / "out"
    result = run_sweep(spec, out, SerialExecutor(), only=only)
    assert (result.ok, result.failed) == (3, 0)
    rows = {r["run_id"]: r for r in read_index(out) if r["status"] == "ok"}
    assert set(rows) == set(only)
    assert rows[only[0]]["s.outcome"] in ("lost-control", "crashed")  # 80 % thrust loss on one rotor
    assert all(rows[r]["s.outcome"] is not None for r in only)
    agg = pq.read_table(out / "aggregate.parquet").to_pylist()
    ran = {(a["fault_type"], a["flight_status"]) for a in agg if a["ok"]}
    assert ran == {("motor0/actuator/loe", "hover"), ("gnss0/position/off", "mission"),
                   ("baro0/pressure/drift", "turn")}
