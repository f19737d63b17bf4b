"""`hil run` / `hil fault` errors end in one line `hil <cmd>: <path or field>: <cause>` (issue 18 item 9).

The disk errors are real kernel errors, steered: a read-only file system (mkdir of --out raises
EROFS, as on a read-only mount) and a full disk (the bag's MCAP file is opened on /dev/full, whose
writes fail with ENOSPC).
"""

from __future__ import annotations

import errno
from pathlib import Path

from hil_campaigns.cli import fault as fault_cli
from hil_campaigns.cli import run as run_cli
from hil_faults.models.faultlist import campaigns_dir

DEFAULT = str(campaigns_dir() / "default.yaml")


def one_error_line(err: str, prefix: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.lstrip().startswith("[")]  # progress bars
    assert len(lines) == 1, err
    assert lines[0].startswith(prefix) and "Traceback" not in err, err
    return lines[0]


def test_read_only_out_is_one_line_naming_the_path(tmp_path, monkeypatch, capsys):
    ro = tmp_path / "ro"
    real_mkdir = Path.mkdir

    def mkdir(self: Path, *a, **kw):  # type: ignore[no-untyped-def]
        if str(self).startswith(str(ro)):
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return real_mkdir(self, *a, **kw)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    assert run_cli.main([DEFAULT, "--out", str(ro / "x"), "--duration", "0.1", "--quiet"]) == 1
    line = one_error_line(capsys.readouterr().err, "hil run: ")
    assert f"{ro / 'x'}" in line and "Read-only file system (EROFS)" in line


def test_full_disk_is_one_line_and_says_the_bag_is_incomplete(tmp_path, monkeypatch, capsys):
    real_open = Path.open

    def open_(self: Path, mode: str = "r", *a, **kw):  # type: ignore[no-untyped-def]
        if self.suffix == ".mcap" and "x" in mode:
            return open("/dev/full", "wb", buffering=0)  # every write: ENOSPC
        return real_open(self, mode, *a, **kw)

    monkeypatch.setattr(Path, "open", open_)
    out = tmp_path / "full"
    assert run_cli.main([DEFAULT, "--out", str(out), "--duration", "0.2", "--quiet"]) == 1
    line = one_error_line(capsys.readouterr().err, "hil run: ")
    assert "No space left on device (ENOSPC)" in line and f"the output under {out} is incomplete" in line


def test_control_characters_in_yaml_name_the_file(tmp_path, capsys):
    f = tmp_path / "ctl.yaml"
    f.write_text(open(DEFAULT).read().replace("name:", "name: \x01x\nxname:", 1))
    assert run_cli.main([str(f), "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err, f"hil run: {f}")
    assert "not valid YAML" in line


def test_a_directory_as_campaign_is_one_line(tmp_path, capsys):
    assert run_cli.main([str(tmp_path), "--quiet"]) == 2  # a bad argument (the loader's CampaignError), not a disk error
    line = one_error_line(capsys.readouterr().err, "hil run: ")
    assert str(tmp_path) in line


def test_fault_load_text_of_a_binary_file_is_one_line(tmp_path, capsys):
    f = tmp_path / "bin.yaml"
    f.write_bytes(b"\xff\xfe\x00garbage")
    assert fault_cli.main(["load", str(f), "--text"]) == 2
    line = one_error_line(capsys.readouterr().err, "hil fault load: ")
    assert str(f) in line and "not UTF-8 text" in line


def test_a_bad_discovery_range_is_one_line_and_starts_nothing(tmp_path, monkeypatch, capsys):
    from hil_campaigns.cli import main

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "bogus")
    out = tmp_path / "out"
    assert main(["run", DEFAULT, "--duration", "0.1", "--out", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err, "hil: ")
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" in line and "LOCALHOST" in line
    assert not out.exists()
