"""A refusal names the parameter as the command line spells it, for every flag that sets an API
parameter."""

from dataclasses import fields

import pytest

from flexarm.arm import RunSpec
from flexarm.cli import FLAGS, main, parser


def _options():
    """Every option string of every subcommand."""
    sub = next(a for a in parser()._actions if a.dest == "command" or hasattr(a, "choices") and isinstance(a.choices, dict))
    return {o for p in sub.choices.values() for a in p._actions for o in a.option_strings}


def test_every_runspec_field_with_a_flag_is_named_by_its_flag():
    options = _options()
    for f in fields(RunSpec):
        flag = "--" + f.name.replace("_", "-")
        if flag in options:
            assert FLAGS.get(f.name) == flag, f.name
    assert all(flag in options for flag in FLAGS.values())


@pytest.mark.parametrize("argv, named", [
    (["run", "case5", "--order", "4"], "--order = 4"),
    (["run", "case5", "--order", "2", "--formulation", "paper"], "--order = 2"),
    (["run", "case5", "--fixed-point"], "--fixed-point"),
])
def test_run_refuses_naming_the_flag(argv, named, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err and "order = 4" not in err.replace("--order = 4", "")


def test_a_parameter_is_named_by_a_flag_only_where_the_command_has_it(capsys):
    """``case`` is validate's ``--case`` but run's positional argument."""
    assert main(["run", "case9"]) == 2
    err = capsys.readouterr().err
    assert "case = 'case9'" in err and "--case" not in err
    assert main(["validate", "results.csv", "--case", "case9"]) == 2
    assert "--case = 'case9'" in capsys.readouterr().err


def test_compare_check_names_the_flag_and_its_own_value(capsys):
    """--check measures at the thresholds file's settings: a different --modes is refused as that
    flag and value, not the dict of every given setting."""
    assert main(["compare", "case5", "--check", "--modes", "6", "--dt", "5e-3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--modes = 6 is invalid" in err and "{" not in err
