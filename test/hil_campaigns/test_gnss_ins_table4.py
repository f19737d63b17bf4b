"""End to end: the ADAHRS Table 4 campaign through the campaign runner with the constellation receiver
(EKF and UKF, the two columns of Table 5), then ``hil gnss-ins`` on the bags gives the Table 5-style
report.

The campaign file is config/campaigns/adahrs_table4.yaml with its fault schedule unchanged; to keep
the test short the run is cut to 160 s (the last Table 4 onset is 150 s), the physics and IMU rates
are lowered and only imu0 and gnss0 are kept. The campaign's start epoch (2018-02-11, within the
almanac's valid days) reaches both the dynamics (whose field model is then WMM-2015v2) and the
receiver (the runner passes it on, and it overrides the chip file's ``constellation.start_epoch``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "config" / "campaigns" / "adahrs_table4.yaml"
CHIP = ROOT / "config" / "sensors" / "ublox_m8n.yaml"
FILTERS = ("ekf", "ukf")
GNSS_FAULTS = {"pll_loss": (16.0, 46.0), "sat_loss": (60.0, 90.0), "filter_freeze": (100.0, 130.0)}


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    runner = pytest.importorskip("hil_campaigns.runner")
    if not CAMPAIGN.is_file():
        pytest.skip(f"{CAMPAIGN} not present")
    tmp = tmp_path_factory.mktemp("table4")
    camp = yaml.safe_load(CAMPAIGN.read_text(encoding="utf-8"))
    assert camp["start_epoch"].startswith("2018-02-")
    camp.update(duration_s=160.0, physics_rate_hz=250.0, dut="none")  # the GNSS/INS analysis of one flight
    chip = yaml.safe_load(CHIP.read_text(encoding="utf-8"))
    chip["fidelity"] = "constellation"
    out = []
    for filt in FILTERS:
        chip["constellation"] = {"filter": filt}
        chip_path = tmp / f"m8n_{filt}.yaml"
        chip_path.write_text(yaml.safe_dump(chip), encoding="utf-8")
        camp["sensors"] = {"imu0": {"chip": "icm20689", "rate_hz": 50.0},
                           "gnss0": {"chip": str(chip_path), "rate_hz": 1.0, "fidelity": "constellation"}}
        camp_path = tmp / f"table4_{filt}.yaml"
        camp_path.write_text(yaml.safe_dump(camp), encoding="utf-8")
        res = runner.run_campaign(camp_path, tmp / "bags", bag_name=f"table4_{filt}")
        out.append(res.bag_path)
    return out


@pytest.mark.slow
def test_table4_schedule_runs_end_to_end_and_the_table5_report_is_produced(bags, tmp_path, capsys):
    from hil_campaigns.tools.gnss_ins import main

    report = tmp_path / "table5.json"
    assert main([str(b) for b in bags] + ["--json", str(report), "--ins-rate", "50"]) == 0
    text = capsys.readouterr().out
    for filt in FILTERS:
        assert f"| {filt}" in text
    for fid in ("t4-pll-down", "t4-sats-reduced", "t4-kf-down", "t4-accel-null", "t4-accel-temp", "no fault"):
        assert fid in text
    runs = json.loads(report.read_text(encoding="utf-8"))
    assert [r["receiver_filter"] for r in runs] == list(FILTERS)
    for r in runs:
        assert r["fidelity"] == "constellation" and r["gnss"] == "gnss0" and r["imu"] == "imu0"
        by_mode = {w["mode"]: w for w in r["faults"]}
        for mode, (onset, end) in GNSS_FAULTS.items():
            w = by_mode[mode]
            assert (w["onset_s"], w["onset_s"] + w["duration_s"]) == (onset, end)
            assert w["samples"] > 0 and np.isfinite(w["pos_rms_m"]) and np.isfinite(w["speed_rms_mps"])
        # PLL down: the receiver gives no fix, the INS bridges the 30 s
        assert by_mode["pll_loss"]["gnss_fixes"] == 0
        assert by_mode["pll_loss"]["pos_max_m"] < 200.0
        # satellites reduced: fixes continue, through a worse geometry
        assert by_mode["sat_loss"]["gnss_fixes"] > 20
        # filter frozen: dead-reckoning output only, not accepted as fixes (min fix 2D)
        assert by_mode["filter_freeze"]["gnss_fixes"] == 0
        # outside every fault the integration tracks within metres
        assert by_mode["none"]["pos_rms_m"] < 15.0 and by_mode["none"]["gnss_pos_rms_m"] < 10.0
