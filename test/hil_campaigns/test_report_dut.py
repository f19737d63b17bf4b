"""hil report of a closed-loop bag: the outcome first, the run summary table, the DUT figures, the frames."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from hil_autopilot.conversions import odometry_fields
from hil_campaigns.campaign import load_campaign, parse_campaign
from hil_campaigns.outcome import RUN_SUMMARY_KEY
from hil_campaigns.report import load_run, main
from hil_campaigns.report_dut import _enu_flu_to_ned_frd, estimate_errors, headline, load_dut, run_summary
from hil_campaigns.runner import run_campaign
from hil_campaigns.sweep.manifest import run_summary_of

ROOT = Path(__file__).resolve().parents[2]

SHORT = f"""\
base: {ROOT / 'config' / 'campaigns' / 'default.yaml'}
name: report_dut_short
duration_s: 8.0
dut: {{name: reference, twin: false}}
faults:
  - {{fault_id: accel-bias-x, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,
     onset_s: 5.0, duration_s: 2.0}}
  - {{fault_id: bus-open, target: imu0, layer: communication, mode: open, params: {{line: miso}}, onset_s: 7.5,
     duration_s: 0.0}}
"""


@pytest.fixture(scope="module")
def closed_loop_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("closed")
    (d / "short.yaml").write_text(SHORT)
    result = run_campaign(load_campaign(d / "short.yaml"), d / "out")
    return result.bag_path


def test_the_estimate_frames_invert_what_the_autopilot_publishes():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    published = np.array([odometry_fields(np.zeros(3), np.zeros(3), qi)[2] for qi in q])  # xyzw, ENU/FLU
    back = _enu_flu_to_ned_frd(published)
    assert np.allclose(back, q, atol=1e-12)


def test_a_closed_loop_report_names_the_outcome_first_and_writes_the_dut_figures(closed_loop_bag, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main([str(closed_loop_bag), "--out", str(out)]) == 0
    first, second = capsys.readouterr().out.splitlines()[:2]
    summary = run_summary(load_run(closed_loop_bag))
    assert summary is not None
    assert first == headline(summary)
    assert first.startswith(f"outcome {summary['outcome']}: detection delay ")
    assert "time to failsafe" in first and "time to loss of control" in first
    md = (out / "run_summary.md").read_text().splitlines()
    assert md[0] == first
    # the bus fault never reaches the message-path DUT: the report says so instead of implying "no effect"
    assert second.startswith("note: fault bus-open (communication layer, open): the DUT reads the sensor messages")
    assert md[1] == "- " + second
    assert run_summary_of(closed_loop_bag)["outcome"] == summary["outcome"]  # what a sweep's index shows
    with (out / "run_summary.csv").open() as fh:
        kv = {r[0]: r[1] for r in csv.reader(fh) if len(r) == 2}
    assert kv["outcome"] == summary["outcome"] and float(kv["first_fault_onset_s"]) == 5.0
    for name in ("dut_estimate.png", "dut_status.png", "dut_timeline.png", "fig10_flight.png"):
        assert (out / name).stat().st_size > 10_000, name
    assert "accel-bias-x" in (out / "faults.md").read_text()


def test_the_estimate_of_a_nominal_hover_is_close_to_truth(closed_loop_bag):
    run = load_run(closed_loop_bag)
    dut = load_dut(run)
    assert dut is not None and len(dut.t_ns) > 100 and dut.status
    e = estimate_errors(run, dut, t0_s=2.0, t1_s=5.0)  # settled, before the fault
    # a frame mix-up (ENU vs NED, FLU vs FRD) shows as tens of degrees or metres
    assert e["att_rms_deg"] < 3.0 and e["tilt_rms_deg"] < 3.0 and e["heading_rms_deg"] < 10.0 and e["pos_rms_m"] < 2.0
    whole = estimate_errors(run, dut)
    summary = json.loads(run.bag.custom_data[RUN_SUMMARY_KEY])
    # one definition (outcome.estimate_error_series): the report's maxima over the whole run are the summary's
    # (the estimate went through the bag's ENU/FLU Odometry and back: rounding only)
    assert whole["att_max_deg"] == pytest.approx(summary["max_est_att_err_deg"], rel=1e-9, abs=1e-6)
    assert whole["pos_max_m"] == pytest.approx(summary["max_est_pos_err_m"], rel=1e-9, abs=1e-9)


def test_the_headline_says_never_for_stages_that_did_not_happen():
    line = headline({"outcome": "degraded", "first_fault_onset_s": 6.0, "detection_delay_s": 0.25,
                     "time_to_failsafe_s": None, "time_to_loss_of_control_s": None})
    assert line == ("outcome degraded: detection delay 0.25 s, time to failsafe never, time to loss of control "
                    "never after the first fault onset at 6 s")


def test_an_open_loop_bag_still_reports_without_a_run_summary(tmp_path, capsys):
    c = parse_campaign(SHORT.replace("dut: {name: reference, twin: false}", "dut: none").replace("8.0", "3.0")
                       .replace("onset_s: 5.0", "onset_s: 1.0").replace("onset_s: 7.5", "onset_s: 2.0"), source="open.yaml")
    bag = run_campaign(c, tmp_path / "out").bag_path
    assert main([str(bag), "--out", str(tmp_path / "rep")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"report of {bag}: 2 faults")
    assert (tmp_path / "rep" / "faults.md").is_file() and (tmp_path / "rep" / "fig10_flight.png").is_file()
    assert not (tmp_path / "rep" / "run_summary.md").exists()
    assert not (tmp_path / "rep" / "dut_estimate.png").exists()
    assert run_summary_of(bag) is None
