"""The ADAHRS-style sensitivity report over a sweep directory: one-at-a-time curves, errors vs level."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from hil_campaigns.report import main
from hil_campaigns.report_dut import ERROR_KEYS
from hil_campaigns.report_sweep import sensitivity, sensitivity_rows
from hil_campaigns.sweep import load_sweep, read_index, run_sweep
from hil_campaigns.sweep.executors import SerialExecutor

ROOT = Path(__file__).resolve().parents[2]
STD = "faults[fault_id=accel-noise].params.std"
BIAS = "faults[fault_id=accel-bias].magnitude"


def _errs(v):
    return {k: float(v) for k in ERROR_KEYS}


def test_the_curves_hold_the_runs_with_the_other_parameters_at_their_reference_level():
    points = [(0.0, 0.0, 1), (1.0, 0.0, 2), (1.0, 0.0, 3), (2.0, 0.0, 4), (0.0, 0.5, 5), (2.0, 0.5, 6)]
    index = [{"run_id": f"r{i}", "status": "ok", "seed": seed, f"p.{STD}": s, f"p.{BIAS}": b}
             for i, (s, b, seed) in enumerate(points)]
    errors = {f"r{i}": (_errs(10 * s + 100 * b + i), "nominal" if i < 4 else "degraded")
              for i, (s, b, _) in enumerate(points)}
    rows, notes = sensitivity_rows(index, errors)
    std = [(r.level, r.runs, r.errors["att_rms_deg"]) for r in rows if r.param == STD]
    bias = [(r.level, r.runs, r.errors["pos_rms_m"], r.outcomes) for r in rows if r.param == BIAS]
    # level 1.0 has two replicates (errors 11 and 12 -> mean 11.5); (2.0, 0.5) is off both curves
    assert std == [(0.0, 1, 0.0), (1.0, 2, 11.5), (2.0, 1, 23.0)]
    assert bias == [(0.0, 1, 0.0, "nominal"), (0.5, 1, 54.0, "degraded")]
    assert [r for r in rows if r.param == STD][1].spread["att_rms_deg"] == (11.0, 12.0)
    assert notes == []


def test_a_parameter_without_two_levels_on_its_curve_is_named():
    index = [{"run_id": "a", f"p.{STD}": 0.0, f"p.{BIAS}": 0.0}, {"run_id": "b", f"p.{STD}": 1.0, f"p.{BIAS}": 1.0}]
    rows, notes = sensitivity_rows(index, {"a": (_errs(1), "nominal"), "b": (_errs(2), "nominal")})
    assert rows == [] and len(notes) == 2 and STD in notes[0]


TINY = """\
name: tiny_sensitivity
base: short.yaml
seed: 5
seed_policy: common
parameters:
  faults[fault_id=accel-noise].params.std: [0.0, 6.0]
"""


def test_a_tiny_closed_loop_sweep_gives_errors_that_grow_with_the_noise_level(tmp_path, capsys):
    (tmp_path / "short.yaml").write_text(
        f"base: {ROOT / 'config' / 'campaigns' / 'adahrs_sensitivity.yaml'}\nname: tiny\nduration_s: 7.0\n"
        "faults:\n"
        "  - {fault_id: accel-noise, target: imu0, quantity: accel, mode: noise, magnitude: 1.0,\n"
        "     params: {std: 0.0}, onset_s: 3.0, duration_s: 0.0}\n")
    (tmp_path / "sweep.yaml").write_text(TINY)
    out = tmp_path / "sweep"
    result = run_sweep(load_sweep(tmp_path / "sweep.yaml"), out, SerialExecutor())
    assert result.ok == 2, [m.get("error") for m in result.manifests.values()]
    index = read_index(out)
    # the sweep index carries each closed-loop run's summary
    assert all(r["s.outcome"] in ("nominal", "degraded", "failsafe-landed", "lost-control", "crashed") for r in index)
    assert all(r["s.first_fault_onset_s"] == 3.0 for r in index)
    rows, written = sensitivity(out)
    assert [r.level for r in rows] == [0.0, 6.0]
    low, high = rows
    # accel noise reaches the tilt directly; in 4 s right after take-off the heading is still converging
    # either way and the position error is the GNSS's own, so those are only checked to be there
    for key in ("tilt_rms_deg", "tilt_max_deg"):
        assert high.errors[key] > 1.2 * low.errors[key], key
    assert all(math.isfinite(r.errors[k]) for r in rows for k in ("heading_rms_deg", "pos_rms_m"))
    assert (out / "report" / "sensitivity.png").stat().st_size > 10_000
    with (out / "report" / "sensitivity.csv").open() as fh:
        assert [float(r["level"]) for r in csv.DictReader(fh)] == [0.0, 6.0]
    # the same through the CLI, into another directory
    assert main([str(out), "--out", str(tmp_path / "rep"), "--no-plots"]) == 0
    assert capsys.readouterr().out.startswith(f"sensitivity of {out}: 1 parameters, 2 levels")
    assert (tmp_path / "rep" / "sensitivity.md").read_text().count("| accel-noise params.std |") == 2


def test_the_shipped_sensitivity_sweep_is_small_and_one_at_a_time():
    from hil_campaigns.sweep import expand

    spec = load_sweep(ROOT / "config" / "sweeps" / "adahrs_sensitivity.yaml")
    plans = expand(spec)
    assert 5 <= len(plans) <= 9
    pts = [(p.params[STD], p.params[BIAS]) for p in plans]
    assert all(s == 0.0 or b == 0.0 for s, b in pts)
    assert len({s for s, _ in pts}) >= 3 and len({b for _, b in pts}) >= 3
    assert len({p.seed for p in plans}) == 1  # common random numbers across the levels
    assert spec.base_doc()["duration_s"] <= 30.0


def test_a_directory_without_an_index_is_refused(tmp_path):
    from hil_campaigns.errors import CampaignError

    with pytest.raises(CampaignError, match="not a sweep directory"):
        sensitivity(tmp_path)


def test_the_index_shows_the_run_summary_scalars_and_leaves_open_loop_rows_empty(tmp_path):
    from hil_campaigns.sweep import RunPlan, write_index

    plans = [RunPlan(i, f"r{i}", 0, 1, {"faults.0.magnitude": float(i)}, "x", "", 1) for i in range(2)]
    manifests = {"r0": {"status": "ok", "run_summary": {"outcome": "crashed", "detection_delay_s": 0.25,
                                                        "time_to_failsafe_s": None}},
                 "r1": {"status": "ok"}}
    write_index(tmp_path, plans, manifests)
    rows = read_index(tmp_path)
    assert [r["s.outcome"] for r in rows] == ["crashed", None]
    assert [r["s.detection_delay_s"] for r in rows] == [0.25, None]
    assert [r["s.time_to_failsafe_s"] for r in rows] == [None, None]


def test_a_fault_parameter_is_labelled_by_the_fault_it_selects():
    from hil_campaigns.report_sweep import _label

    assert _label(STD) == "accel-noise params.std"
    assert _label("faults[0].magnitude") == "0 magnitude"
    assert _label("sensors.imu0.rate_hz") == "sensors.imu0.rate_hz"
