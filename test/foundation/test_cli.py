"""The `hil` command line dispatches to a module that exists and has main(argv) for every command."""

from __future__ import annotations

import pytest

from hil_campaigns.cli import COMMANDS, main


def test_help_lists_every_command(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert f"  {name} " in out


def test_an_unknown_command_is_refused_with_the_list_of_commands(capsys):
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'frobnicate'" in err and "run, report, fault" in err


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_exists_and_answers_help(name, capsys):
    command_main = COMMANDS[name][0]()
    assert callable(command_main)
    with pytest.raises(SystemExit) as exc:
        command_main(["--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out.lower()
