"""A thresholds file is checked whole before any run: every malformed one is one line naming the
file, the key and what is valid; `compare --check` fails when it checked nothing."""

import pytest

from flexarm.arm import ParameterError
from flexarm.cli import main
from flexarm.compare import agreement

RUN = '[run]\nn_modes = 2\nn_elements = 2\ndt = 0.02\nintegrator = "newmark"\n'
ENTRY = ('[[agreement]]\ncase = "case5"\nformulation = "paper"\nmoving = "mass"\nstart = "straight"\n'
         'measured = 1e-3\nlimit = 1.5e-3\n')


@pytest.mark.parametrize("text, named", [
    (RUN + ENTRY.replace("limit = 1.5e-3", 'limit = "big"'), "agreement[0].limit"),
    (RUN + ENTRY.replace("measured = 1e-3", "measured = true"), "agreement[0].measured"),
    (RUN + ENTRY.replace('case = "case5"', "case = 5"), "agreement[0].case"),
    (RUN + ENTRY + "tolerance = 1\n", "agreement[0].tolerance"),
    ('agreement = 3\n' + RUN, "agreement"),
    ('run = 5\n' + ENTRY, "run"),
    (RUN.replace('integrator = "newmark"\n', "") + ENTRY, "run.integrator"),
    (RUN + "workers = 2\n" + ENTRY, "run.workers"),
    (RUN.replace("n_modes = 2", 'n_modes = "two"') + ENTRY, "run.n_modes"),
    (RUN.replace("dt = 0.02", "dt = -1.0") + ENTRY, "run.dt"),
    ('title = "mine"\n' + RUN + ENTRY, "title"),
])
def test_a_malformed_thresholds_file_is_refused_naming_the_key(tmp_path, text, named):
    path = tmp_path / "t.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as e:
        agreement.thresholds(path)
    assert e.value.name == f"{path}: {named}"


def test_the_shipped_file_passes_its_own_checks():
    run, entries = agreement.thresholds()
    assert set(run) == set(agreement.RUN_KEYS) and entries


def test_compare_refuses_a_malformed_file_in_one_line_before_any_run(tmp_path, capsys):
    path = tmp_path / "t.toml"
    path.write_text(RUN.replace('integrator = "newmark"\n', "") + ENTRY)
    assert main(["compare", "case5", "--check", "--thresholds", str(path), "--cache", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "run.integrator" in err
    assert not (tmp_path / "c").exists()


def test_compare_check_fails_when_nothing_was_checked(tmp_path, capsys):
    path = tmp_path / "t.toml"
    path.write_text(RUN + ENTRY.replace('start = "straight"', 'start = "static"'))
    assert main(["compare", "case5", "--formulation", "paper", "--moving", "mass", "--start", "straight",
                 "--no-ramped", "--check", "--thresholds", str(path), "--no-cache", "--workers", "1"]) == 1
    assert "nothing was checked" in capsys.readouterr().err
