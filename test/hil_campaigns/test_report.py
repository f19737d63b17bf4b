"""hil report: the fault table (peak deviation, residual detection), the figures, eq. 28."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from hil_campaigns.bag import BagWriter, blank, layout_of, stamp_fields
from hil_campaigns.labels import write_labels
from hil_campaigns.report import detect, fault_rows, load_run, main

G = 9.80665
RATE_NS = 1_000_000  # 1 kHz


def _write_bag(path, *, n=4_000, bias=0.5, onset_s=1.0, duration_s=1.0, noise=0.02, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=np.int64) * RATE_NS
    truth_t = blank("hil_msgs/msg/VehicleState", header=blank("std_msgs/msg/Header", frame_id="ned"))
    lt = layout_of("hil_msgs/msg/VehicleState", truth_t)
    pos = np.stack([0.01 * np.arange(n), np.zeros(n), -10.0 - 0.001 * np.arange(n)], axis=1)
    truth = lt.encode({**stamp_fields(t), "t_ns": t.astype(np.uint64), "pos_ned_m": pos,
                       "lat_deg": 47.0 + pos[:, 0] / 111_000.0, "lon_deg": np.full(n, 8.0), "alt_m": 500.0 - pos[:, 2],
                       "quat_wxyz": [1.0, 0, 0, 0], "specific_force_frd_mps2": [0.0, 0.0, -G],
                       "euler_rpy_rad": np.zeros((n, 3)), "ambient_pressure_pa": np.full(n, 95_000.0)})
    imu_t = blank("sensor_msgs/msg/Imu", header=blank("std_msgs/msg/Header", frame_id="imu0"))
    li = layout_of("sensor_msgs/msg/Imu", imu_t)
    clean_flu = np.array([0.0, 0.0, G]) + rng.normal(scale=noise, size=(n, 3))  # FLU: +g up at hover
    faulted = clean_flu.copy()
    win = (t >= onset_s * 1e9) & (t < (onset_s + duration_s) * 1e9)
    faulted[win, 0] += bias
    fault = blank("hil_msgs/msg/FaultCase", fault_id="f1-bias", target="imu0", quantity="accel", axes_mask=1,
                  layer="measurement", mode="bias", magnitude=bias, onset_s=onset_s, duration_s=duration_s)
    with BagWriter(path, custom_data={"hil.seed": str(seed)}) as bag:
        for topic, typ in (("/hil/truth", "hil_msgs/msg/VehicleState"), ("/hil/imu0/imu", "sensor_msgs/msg/Imu"),
                           ("/hil/imu0/imu_clean", "sensor_msgs/msg/Imu"), ("/hil/faults/set", "hil_msgs/msg/FaultSet")):
            bag.add_topic(topic, typ)
        bag.write_block("/hil/truth", t, truth)
        bag.write_block("/hil/imu0/imu", t, li.encode({**stamp_fields(t), "linear_acceleration": faulted}))
        bag.write_block("/hil/imu0/imu_clean", t, li.encode({**stamp_fields(t), "linear_acceleration": clean_flu}))
        bag.write("/hil/faults/set", 0, blank("hil_msgs/msg/FaultSet", revision=1, faults=[fault]))
        write_labels(bag, "/hil/imu0/label", t, ["f1-bias"], ["bias"], win[None, :], target="imu0",
                     quantity="accel", frame_id="imu0")
    return t, win


def test_the_summary_finds_the_bias_its_peak_and_a_short_detection_delay(tmp_path):
    _, win = _write_bag(tmp_path / "bag")
    rows = fault_rows(load_run(tmp_path / "bag"))
    assert len(rows) == 1
    r = rows[0]
    assert (r.fault_id, r.quantity, r.axes, r.onset_s, r.duration_s) == ("f1-bias", "accel", "x", 1.0, 1.0)
    assert r.labelled_samples == int(win.sum()) and r.first_label_s == pytest.approx(1.0)
    assert r.peak_deviation == pytest.approx(0.5, abs=1e-12)  # faulted - clean: exactly the bias
    assert r.detected and 0.0 <= r.detection_delay_s <= 0.01
    assert r.false_alarms == 0


def test_a_fault_below_the_noise_band_is_not_detected(tmp_path):
    _write_bag(tmp_path / "bag", bias=0.01, noise=0.05)
    r = fault_rows(load_run(tmp_path / "bag"))[0]
    assert r.peak_deviation == pytest.approx(0.01, abs=1e-12)
    assert not r.detected and math.isnan(r.detection_delay_s)


def test_detect_counts_out_of_band_runs_outside_the_window_as_false_alarms():
    t = np.arange(100, dtype=np.int64) * RATE_NS
    res = np.zeros((100, 1))
    res[10:14] = 1.0  # a 4-sample excursion before the window: a false alarm
    res[50:52] = 1.0  # 2 samples inside: shorter than n_consec
    res[60:70] = 1.0  # the detection, 10 ms after the onset at 50 ms
    healthy = np.random.default_rng(0).normal(scale=0.01, size=(500, 1))
    detected, delay, false_alarms = detect(t, res, healthy, (50 * RATE_NS, 80 * RATE_NS), n_consec=3)
    assert detected and delay == pytest.approx(0.010) and false_alarms == 1
    # inside another fault's window the excursion is that fault's, not a false alarm
    assert detect(t, res, healthy, (50 * RATE_NS, 80 * RATE_NS), n_consec=3, others=[(5 * RATE_NS, 20 * RATE_NS)])[2] == 0
    assert detect(t, res, healthy, (50 * RATE_NS, 80 * RATE_NS), n_consec=1)[1] == pytest.approx(0.0)


def test_the_report_command_writes_tables_and_figures(tmp_path, capsys):
    _write_bag(tmp_path / "bag")
    assert main([str(tmp_path / "bag"), "--out", str(tmp_path / "rep")]) == 0
    out = tmp_path / "rep"
    for name in ("faults.md", "faults.csv", "fig9_f1-bias.png", "fig9_overview.png", "fig10_flight.png"):
        assert (out / name).stat().st_size > 0, name
    with (out / "faults.csv").open() as fh:
        row = next(csv.DictReader(fh))
    assert row["fault_id"] == "f1-bias" and row["detected"] == "yes"
    assert "1 faults, 1 detected" in capsys.readouterr().out
    assert not (tmp_path / "bag" / "faults.md").exists()  # the bag directory stays as written


def test_a_missing_bag_is_reported_by_name(tmp_path, capsys):
    assert main([str(tmp_path / "nope")]) == 2
    assert "no metadata.yaml" in capsys.readouterr().err


def _imu_only_bag(path, sigma):
    """An IMU at rest whose accel axes have exactly the RMS deviations ``sigma`` (alternating +-)."""
    n = 2_000
    t = np.arange(n, dtype=np.int64) * RATE_NS
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[:, None]
    acc = np.array([0.0, 0.0, G]) + sign * np.asarray(sigma)
    li = layout_of("sensor_msgs/msg/Imu", blank("sensor_msgs/msg/Imu", header=blank("std_msgs/msg/Header",
                                                                                      frame_id="imu0")))
    with BagWriter(path) as bag:
        bag.add_topic("/hil/imu0/imu", "sensor_msgs/msg/Imu")
        bag.write_block("/hil/imu0/imu", t, li.encode({**stamp_fields(t), "linear_acceleration": acc}))


def test_the_credibility_index_of_table_2_inputs(tmp_path):
    # Table 2: e = 0.000900, 0.000744, 0.000759 and eps = 10 % of sigma_e = 0.002517, 0.002607, 0.002493
    eps = np.array([0.002517, 0.002607, 0.002493])
    sigma_e = eps / 0.1
    sigma_s = sigma_e - np.array([0.000900, 0.000744, 0.000759])
    _imu_only_bag(tmp_path / "sim", sigma_s)
    _imu_only_bag(tmp_path / "exp", sigma_e)
    assert main([str(tmp_path / "sim"), "--out", str(tmp_path / "rep"), "--no-plots",
                 "--compare", str(tmp_path / "exp"), "--topic", "/hil/imu0/imu"]) == 0
    with (tmp_path / "rep" / "credibility.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    eta = [float(r["eta"]) for r in rows]
    assert eta[:3] == pytest.approx([0.9026, 0.9346, 0.9265], abs=2e-4)  # the paper: 90.26, 93.46, 92.65 %
    assert eta[3] == pytest.approx(0.921, abs=1e-3)  # the mean, the paper: 92.1251 %
    assert "mean eta" in (tmp_path / "rep" / "credibility.md").read_text()


def test_a_truncated_bag_ends_in_one_line_naming_it(tmp_path, capsys):
    import shutil

    from hil_campaigns.report import main

    src = tmp_path / "bag"
    src.mkdir()
    mcap = src / "bag.mcap"
    mcap.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)  # a header and nothing else: no end magic
    (src / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
                                       "  relative_file_paths: [bag.mcap]\n  topics_with_message_count: []\n")
    assert main([str(src), "--no-plots", "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"hil report: {src}") and "hil bag repair" in err[0]
    shutil.rmtree(src)
