"""``hil report BAG_A BAG_B``: the Fig. 10 chip-path pair side by side (issue 15): the one-IMU run crashes,
the two-IMU run fails over to imu1 and flies on; the table's stage times are each bag's own run summary."""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import io
import json
import math
from pathlib import Path

import pytest

from hil_campaigns.bag import read_bag
from hil_campaigns.outcome import RUN_SUMMARY_KEY
from hil_campaigns.report import main as report_main
from hil_campaigns.runner import run_campaign

# the 15 s variants of test_chip_path (MISO open on imu0 at 5 s, no twin): its campaign builder, not a copy
_spec = importlib.util.spec_from_file_location("_chip_path_cases", Path(__file__).with_name("test_chip_path.py"))
assert _spec is not None and _spec.loader is not None
chip_cases = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(chip_cases)

STAGES = ("first_fault_onset_s", "detection_delay_s", "time_to_failsafe_s", "time_to_loss_of_control_s",
          "max_est_pos_err_m", "max_est_att_err_deg")


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("fig10_pair")
    return [run_campaign(chip_cases._campaign(base), root / base).bag_path
            for base in ("fpga_fig10_chip", "fpga_fig10_chip_redundant")]


@pytest.fixture(scope="module")
def compared(bags, tmp_path_factory):
    out = tmp_path_factory.mktemp("side_by_side")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = report_main([str(bags[0]), str(bags[1]), "--out", str(out)])
    with (out / "compare.csv").open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    blank = rows.index([])
    table = {r[0]: r[1:] for r in rows[1:blank]}
    stages = [dict(zip(rows[blank + 1], r, strict=True)) for r in rows[blank + 2:]]
    return rc, buf.getvalue(), out, table, stages


def _cell_value(cell: str) -> float | None:
    return None if cell == "" else float(cell)


@pytest.mark.slow
def test_the_table_puts_the_crash_beside_the_failover(compared, bags):
    rc, printed, out, table, _ = compared
    assert rc == 0
    single, redundant = table["outcome"]
    assert single == "crashed" and redundant not in ("crashed", "lost-control")
    assert table["campaign"] == ["fpga_fig10_chip_short", "fpga_fig10_chip_redundant_short"]
    assert table["impact"][0] != "none" and table["impact"][1] == "none"
    assert table["imu_failover"][0] == "none" and table["imu_failover"][1].startswith("to imu1")
    # the chip path's driver counters per run: imu0 reset on both, imu1 only in the redundant bag, never reset
    assert "resets" in table["driver imu0"][0] and "resets" in table["driver imu0"][1]
    assert table["driver imu1"][0] == "" and "resets" not in table["driver imu1"][1]
    # the printed table is the file's table, a column per bag
    header = next(line for line in printed.splitlines() if line.startswith("| key |"))
    assert header == f"| key | {bags[0].name} | {bags[1].name} |"
    assert next(line for line in printed.splitlines() if line.startswith("| outcome |")) == \
        f"| outcome | crashed | {redundant} |"
    assert (out / "compare.png").stat().st_size > 20_000 and (out / "compare.md").read_text().count("## Stage") == 2


@pytest.mark.slow
def test_the_stage_times_are_each_bags_own_run_summary(compared, bags):
    _, _, _, table, _ = compared
    for col, bag in enumerate(bags):
        summary = json.loads(read_bag(bag).custom_data[RUN_SUMMARY_KEY])
        for key in STAGES:
            got, want = _cell_value(table[key][col]), summary[key]
            assert (got is None) == (want is None), (bag.name, key, got, want)
            if want is not None:
                assert math.isclose(got, want, rel_tol=1e-5, abs_tol=1e-9), (bag.name, key, got, want)
    assert _cell_value(table["time_to_loss_of_control_s"][0]) is not None
    assert _cell_value(table["time_to_loss_of_control_s"][1]) is None


@pytest.mark.slow
def test_the_timelines_show_the_failover_only_in_the_redundant_run(compared, bags):
    _, _, _, _, stages = compared
    by_run = {bag.name: [s for s in stages if s["run"] == bag.name] for bag in bags}
    single, redundant = (by_run[b.name] for b in bags)
    assert [s["kind"] for s in single if s["kind"] == "imu_failover"] == []
    failover, = [s for s in redundant if s["kind"] == "imu_failover"]
    for run in (single, redundant):
        onset = next(s for s in run if s["detail"].startswith("bus-open"))
        timeout = next(s for s in run if s["kind"] == "sensor_timeout")
        assert float(onset["t_s"]) == chip_cases.OPEN_AT_S < float(timeout["t_s"])
        reset = next(s for s in run if s["kind"] == "driver_reset")
        assert reset["detail"].startswith("imu0") and float(onset["t_s"]) <= float(reset["t_s"]) < float(timeout["t_s"])
    assert float(failover["t_s"]) >= float(next(s for s in redundant if s["kind"] == "sensor_timeout")["t_s"])
    assert any(s["kind"] == "impact" for s in single) and not any(s["kind"] == "impact" for s in redundant)


def test_a_missing_bag_or_a_directory_that_is_not_a_bag_exits_2_naming_it(tmp_path, capsys):
    not_a_bag = tmp_path / "plain_dir"
    not_a_bag.mkdir()
    (not_a_bag / "notes.txt").write_text("no bag here\n")
    out = tmp_path / "out"
    for args in ([str(tmp_path / "missing_bag"), str(not_a_bag)], [str(not_a_bag), str(tmp_path / "missing_bag")]):
        assert report_main([*args, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and args[0] in err, err
    assert not out.exists()  # nothing written


@pytest.mark.slow
def test_a_bad_bag_after_a_good_one_exits_2_naming_it_and_writes_nothing(bags, tmp_path, capsys):
    out = tmp_path / "out"
    for bad in (tmp_path / "missing_bag", bags[0].parent):  # the run directory holds the bag, is not one
        assert report_main([str(bags[0]), str(bad), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(bad) in err, err
    assert not out.exists()
