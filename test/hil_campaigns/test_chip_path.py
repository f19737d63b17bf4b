"""The chip path offline (``dut: {path: chip}``): the reference autopilot reads chip emulators through
PX4's drivers, so a communication fault changes the flight. FPGA paper Fig. 10 in short: an SPI MISO
open circuit on the only IMU crashes the vehicle; with a second IMU the selector fails over and the
mission goes on; the message path does not see the bus fault at all."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hil_campaigns.bag import read_bag
from hil_campaigns.campaign import parse_campaign
from hil_campaigns.closedloop_chip import CHIP_PATH_KEY
from hil_campaigns.outcome import RUN_SUMMARY_KEY
from hil_campaigns.report import main as report_main
from hil_campaigns.runner import run_campaign
from hil_campaigns.runner.offline import fly_campaign

CAMPAIGNS = Path(__file__).resolve().parents[2] / "config" / "campaigns"
OPEN_AT_S = 5.0
SHORT = f"""\
duration_s: 15.0
faults:
  - {{fault_id: bus-open, target: imu0, layer: communication, mode: open, params: {{line: miso}},
     onset_s: {OPEN_AT_S}, duration_s: 0.0}}
"""


def _campaign(base: str, dut: str = "{name: reference, path: chip, twin: false}", extra: str = SHORT):
    """``base`` (a config/campaigns file) shortened: 15 s, the MISO open on imu0 at 5 s, no twin."""
    return parse_campaign(f"base: {base}.yaml\nname: {base}_short\ndut: {dut}\n{extra}", base_dir=CAMPAIGNS)


@pytest.fixture(scope="module")
def single():
    return fly_campaign(_campaign("fpga_fig10_chip"))


@pytest.fixture(scope="module")
def redundant():
    return fly_campaign(_campaign("fpga_fig10_chip_redundant"))


def _events(flight, kind):
    return [e for e in flight.log.events if e.kind == kind]


def test_the_campaign_files_select_the_chip_path_and_the_sibling_has_two_imus():
    single = parse_campaign((CAMPAIGNS / "fpga_fig10_chip.yaml").read_text(), base_dir=CAMPAIGNS)
    twin = parse_campaign((CAMPAIGNS / "fpga_fig10_chip_redundant.yaml").read_text(), base_dir=CAMPAIGNS)
    assert single.dut.path == twin.dut.path == "chip"
    assert [n for n, s in single.sensors.items() if s.kind == "imu"] == ["imu0"]
    assert [n for n, s in twin.sensors.items() if s.kind == "imu"] == ["imu0", "imu1"]
    assert [f.fault_id for f in single.faults] == [f.fault_id for f in twin.faults] == \
        ["fig10-accel-noise", "fig10-bus-open"]


@pytest.mark.slow
def test_miso_open_on_the_only_imu_resets_the_driver_times_the_imu_out_and_the_vehicle_crashes(single):
    flight, summary = single
    assert summary.outcome == "crashed"
    onset_ns = int(OPEN_AT_S * 1e9)
    timeout, = _events(flight, "sensor_timeout")
    assert timeout.reason.startswith("imu0") and onset_ns < timeout.t_ns <= onset_ns + 150_000_000
    flag = [e for e in _events(flight, "ekf_flag") if e.reason == "imu_timeout"]
    assert flag and flag[0].t_ns >= timeout.t_ns  # the estimator sees the gap the driver left
    assert summary.time_to_loss_of_control_s is not None and summary.time_to_loss_of_control_s < 10.0
    imu = flight.log.drivers["imu0"]
    assert imu["resets"] >= 50 and imu["delivered"] == OPEN_AT_S * 1000 - 1  # no sample from the onset on
    assert flight.log.late_samples == 0


@pytest.mark.slow
def test_with_a_second_imu_the_selector_fails_over_and_the_vehicle_keeps_flying(redundant):
    flight, summary = redundant
    assert summary.outcome not in ("crashed", "lost-control", "failsafe-landed")
    timeout, = _events(flight, "sensor_timeout")
    failover, = _events(flight, "imu_failover")
    assert timeout.reason.startswith("imu0") and failover.instance == 1 and failover.t_ns >= timeout.t_ns
    assert flight.log.drivers["imu1"]["resets"] == 0 and flight.log.drivers["imu1"]["delivered"] == 15_000 - 1
    assert not _events(flight, "failsafe_estimator")
    final = np.asarray(summary.final_pos_ned_m)
    assert final[2] < -5.0  # still at mission altitude (NED down negative)


@pytest.mark.slow
def test_the_message_path_does_not_see_the_bus_fault():
    flight, summary = fly_campaign(_campaign("fpga_fig10", "{name: reference, path: message, twin: false}"))
    assert summary.outcome not in ("crashed", "lost-control")
    assert not _events(flight, "imu_failover") and not hasattr(flight.log, "drivers")


@pytest.mark.slow
def test_the_bag_records_the_board_events_and_the_driver_counters_and_the_report_names_them(tmp_path, capsys):
    c = _campaign("fpga_fig10_chip_redundant", extra=SHORT.replace("15.0", "6.0"))
    path = run_campaign(c, tmp_path / "run").bag_path
    bag = read_bag(path)
    counters = json.loads(bag.custom_data[CHIP_PATH_KEY])
    assert counters["drivers"]["imu0"]["resets"] >= 5 and counters["drivers"]["imu1"]["resets"] == 0
    kinds = [m.kind for m in bag["/hil/dut/events"].messages()]
    assert "sensor_timeout" in kinds and "imu_failover" in kinds
    summary = json.loads(bag.custom_data[RUN_SUMMARY_KEY])
    assert {"kind": "sensor_timeout"}.items() <= next(e for e in summary["dut_events"]
                                                      if e["kind"] == "sensor_timeout").items()
    assert report_main([str(path), "--out", str(tmp_path / "report"), "--no-plots"]) == 0
    note = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("note: fault bus-open"))
    assert "drivers read (dut path: chip)" in note and "imu0 " in note and "resets" in note


@pytest.mark.slow
def test_faults_on_the_i2c_uart_and_baro_spi_buses_reach_the_estimator_through_the_drivers():
    """SDA open on the magnetometer (3 s), bit noise on the GNSS TX line (6 s), MISO short on the
    barometer (10 s): each shows in the drivers' counters and then in the estimator's flags."""
    extra = """\
duration_s: 13.0
faults:
  - {fault_id: mag-open, target: mag0, layer: communication, mode: open, params: {line: sda}, onset_s: 3.0,
     duration_s: 0.0}
  - {fault_id: gps-noise, target: gnss0, layer: communication, mode: noise, params: {line: tx, ber: 0.002},
     onset_s: 6.0, duration_s: 0.0}
  - {fault_id: baro-short, target: baro0, layer: communication, mode: short, params: {line: miso},
     onset_s: 10.0, duration_s: 0.0}
"""
    flight, _ = fly_campaign(_campaign("fpga_fig10_chip", extra=extra))
    d = flight.log.drivers
    assert d["mag0"]["bad_transfer"] > 0 and d["mag0"]["delivered"] == 150 - 1  # 20 ms cycles up to 3 s
    assert d["gnss0"]["crc_errors"] > 0 and d["gnss0"]["delivered"] < d["gnss0"]["cycles"]
    assert d["imu0"]["delivered"] == 13_000 - 1
    mag_to = [e for e in _events(flight, "sensor_timeout") if e.reason.startswith("mag0")]
    assert len(mag_to) == 1 and 3.0e9 < mag_to[0].t_ns <= 3.4e9
    flags = {e.reason: e.t_ns for e in reversed(_events(flight, "ekf_flag"))}  # the first of each
    assert flags["mag_timeout"] > mag_to[0].t_ns
    assert flags["reject_baro_hgt"] >= 10.0e9  # 0xFFFFFF ADC words pass PX4's check as a wild pressure


@pytest.mark.slow
def test_without_faults_the_chip_path_flies_as_the_message_path():
    """The default hover (its sensor faults act on the physical samples, so on both paths): the drivers'
    quantisation and 1 ms FIFO reads leave the flight where the message path puts it."""
    runs = {}
    for path in ("message", "chip"):
        c = parse_campaign(f"base: default.yaml\nname: d\nduration_s: 20.0\n"
                           f"dut: {{name: reference, path: {path}, twin: false}}\n", base_dir=CAMPAIGNS)
        runs[path] = fly_campaign(c)
    (_, sm), (fc, sc) = runs["message"], runs["chip"]
    assert sm.outcome == sc.outcome == "nominal"
    assert np.linalg.norm(np.subtract(sm.final_pos_ned_m, sc.final_pos_ned_m)) < 0.5
    assert abs(sm.max_est_pos_err_m - sc.max_est_pos_err_m) < 0.3
    assert abs(sm.max_est_att_err_deg - sc.max_est_att_err_deg) < 1.0
    assert all(c["resets"] == c["bad_transfer"] == c["crc_errors"] == 0 for c in fc.log.drivers.values())
