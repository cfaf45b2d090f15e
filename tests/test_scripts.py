"""The scripts of scripts/ run as a researcher runs them (``python scripts/NAME.py``), on reduced
settings: their tables parse, their figures are written, bad input is one line naming the option
with exit status 2, and agreement_check's exit status follows its tolerance."""

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
NAMES = ["agreement_check", "mesh_mode_study", "sweep_theta_mass"]
CASE = '''name = "short-swing"
t_end = 2.0
[arm]
m = 0.5
[[segment]]
until = 1.0
alpha_accel = 0.5
s_rate = 0.2
[[segment]]
until = 2.0
alpha_accel = -0.5
'''


def run(name, *args, cwd):
    return subprocess.run([sys.executable, str(SCRIPTS / f"{name}.py"), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture
def case(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(CASE)
    return path


def test_the_scripts_are_there():
    assert sorted(p.stem for p in SCRIPTS.glob("*.py")) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_help(name, tmp_path):
    done = run(name, "--help", cwd=tmp_path)
    assert done.returncode == 0 and done.stdout.startswith("usage:") and "--out" in done.stdout
    assert list(tmp_path.iterdir()) == []                      # --help writes nothing


def written(folder, csv, plot):
    table = pd.read_csv(folder / csv)
    assert (folder / plot).stat().st_size > 1000 and (folder / plot).read_bytes()[:4] == b"\x89PNG"
    return table


def test_sweep_theta_mass(tmp_path):
    done = run("sweep_theta_mass", "--theta", "0,45", "--mass", "0.5,2", "--modes", "3", "--dt", "4e-3",
               "--workers", "2", "--out", "t.csv", "--plot", "t.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = written(tmp_path, "t.csv", "t.png")
    assert sorted(zip(table.theta_deg, table["mass"])) == [(0, 0.5), (0, 2), (45, 0.5), (45, 2)]
    assert (table.peak_tip > 0).all() and table.peak_tip.nunique() == 4


def test_a_script_writes_only_what_it_is_asked_to(tmp_path):
    done = run("sweep_theta_mass", "--theta", "0", "--mass", "0.5", "--modes", "2", "--dt", "4e-3",
               "--workers", "1", "--no-cache", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "peak tip deflection" in done.stdout and "wrote" not in done.stdout
    assert list(tmp_path.iterdir()) == []


def test_mesh_mode_study(tmp_path, case):
    done = run("mesh_mode_study", case, "--modes", "1,2,4", "--elements", "2,4", "--dt", "5e-3",
               "--out", "m.csv", "--plot", "m.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = written(tmp_path, "m.csv", "m.png")
    assert list(table.study) == ["modes"] * 3 + ["mesh"] * 2 and list(table.value) == [1, 2, 4, 2, 4]
    modes = table[table.study == "modes"].tip.to_numpy()
    assert modes[0] > modes[-1] > 0                             # more modes, closer to the reference


def test_agreement_check_exit_status_follows_the_tolerance(tmp_path, case):
    options = ["--modes", "4", "--elements", "8", "--dt", "5e-3", "--out", "a.csv", "--plot", "a.png"]
    first = run("agreement_check", case, "--tolerance", "0.5", *options, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    tip = written(tmp_path, "a.csv", "a.png").tip.iloc[0]
    assert 0 < tip < 0.5
    for tolerance, code in ((tip * 0.9, 1), (tip * 1.1, 0)):   # the same runs, from the cache
        done = run("agreement_check", case, "--tolerance", tolerance, *options, cwd=tmp_path)
        assert done.returncode == code, (tolerance, done.stdout, done.stderr)
        assert bool(pd.read_csv(tmp_path / "a.csv").ok.iloc[0]) == (code == 0)


@pytest.mark.parametrize("name,args,flag", [
    ("sweep_theta_mass", ["--mass", "1,x"], "--mass"),
    ("sweep_theta_mass", ["--theta", "100"], "--theta"),
    ("sweep_theta_mass", ["--workers", "0", "--theta", "0", "--mass", "1"], "--workers"),
    ("mesh_mode_study", ["case5", "--modes", "2,100"], "--modes"),
    ("mesh_mode_study", ["case5", "--elements", "8"], "--elements"),
    ("mesh_mode_study", ["case5", "--modes", "4,2,1"], "--modes"),
    ("mesh_mode_study", ["case5", "--elements", "2,2,4"], "--elements"),
    ("mesh_mode_study", ["missing.toml"], "case file"),
    ("agreement_check", ["case5", "--tolerance", "-1"], "--tolerance"),
    ("agreement_check", ["case5", "--formulation", "papr"], "--formulation"),
    ("agreement_check", ["case5", "--out", "no/such/dir/a.csv"], "--out"),
    ("agreement_check", ["case5", "--tolerance", "x"], "argument --tolerance"),
])
def test_bad_input_is_one_line_naming_the_option_and_exit_2(name, args, flag, tmp_path):
    done = run(name, *args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{name}.py: error: {flag}"), done.stderr
    assert list(tmp_path.iterdir()) == []                      # refused before any work


def test_a_run_gone_non_finite_is_one_line_and_its_own_exit_status(tmp_path):
    example = (SCRIPTS.parent / "examples" / "custom_case.toml").read_text()
    heavy = tmp_path / "heavy.toml"                      # a 1e7 kg mass: the step diverges
    heavy.write_text("\n".join("m = 1e7" if line.startswith("m =") else line for line in example.splitlines()))
    done = run("agreement_check", heavy, "--dt", "0.004", cwd=tmp_path)
    assert done.returncode == 3, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()            # a run that finished first may warn first, one line
    assert "non-finite at t =" in lines[-1] and "Traceback" not in done.stderr, done.stderr
