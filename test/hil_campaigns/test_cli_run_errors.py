"""`hil run` turns only the project's errors into a one-line exit 2; any other exception is a bug and
keeps its traceback (issue 18: a bare ValueError from inside the run used to be flattened too)."""

from __future__ import annotations

import pytest

import hil_campaigns.runner as runner
from hil_campaigns.cli import run as run_cli
from hil_faults.errors import FaultError
from hil_faults.models.faultlist import campaigns_dir

DEFAULT = str(campaigns_dir() / "default.yaml")


def _raising(exc: BaseException):  # type: ignore[no-untyped-def]
    def run_campaign(*_a, **_kw):  # type: ignore[no-untyped-def]
        raise exc
    return run_campaign


def test_a_project_error_from_inside_the_run_is_one_line_exit_2(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(runner, "run_campaign", _raising(FaultError("faults[0].onset_s: 1e300 beyond the horizon")))
    assert run_cli.main([DEFAULT, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "hil run: faults[0].onset_s: 1e300 beyond the horizon"


def test_a_bad_argument_is_one_line_exit_2(capsys):
    assert run_cli.main([DEFAULT, "--duration", "-1", "--quiet"]) == 2
    assert capsys.readouterr().err.strip() == "hil run: --duration: -1.0 outside (0, 86400] s"


@pytest.mark.parametrize("bug", [ValueError("cannot reshape array of size 3"), KeyError("imu0"),
                                 TypeError("unsupported operand")])
def test_any_other_exception_keeps_its_traceback(monkeypatch, tmp_path, bug):
    monkeypatch.setattr(runner, "run_campaign", _raising(bug))
    with pytest.raises(type(bug)) as info:
        run_cli.main([DEFAULT, "--out", str(tmp_path / "o"), "--quiet"])
    assert info.value is bug
