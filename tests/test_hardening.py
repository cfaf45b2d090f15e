"""Bad or meaningless input: refused in one line before any work, or computed and warned about."""

import os
import subprocess
import sys
import warnings

import numpy as np
import pandas as pd
import pytest

from flexarm import modal
from flexarm.arm import Formulation, ModelWarning, ParameterError, Response, cases
from flexarm.cli import main


def cli(*argv, **kwargs):
    return subprocess.run([sys.executable, "-m", "flexarm", *argv], capture_output=True, text=True, **kwargs)


@pytest.mark.parametrize("dt", [1e-9, 1e-300, 5e-324])
def test_a_run_that_cannot_fit_in_memory_is_refused_with_the_figure(dt):
    with pytest.raises(ParameterError) as e:
        modal.solve("case5", dt=dt)
    assert e.value.name == "dt" and "GiB" in str(e.value) and "steps" in str(e.value)


def test_a_time_step_past_the_lowest_mode_is_warned_about():
    with pytest.warns(ModelWarning, match="lowest mode"):
        modal.solve("case5", n_modes=2, dt=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        modal.solve("case3", n_modes=2, dt=0.01)               # 30 steps a period: no warning


def test_deflections_past_the_small_deflection_range_are_warned_about(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text("[[segment]]\nuntil = 1.0\nalpha_rate = 1e4\n")
    with pytest.warns(ModelWarning, match="small-deflection"):
        modal.solve(path, n_modes=2)
    p = cli("run", str(path), "--modes", "2")
    assert p.returncode == 0 and p.stderr.count("\n") == 1 and p.stderr.startswith("flexarm: warning: the tip")


def test_formulation_switches_flipped_twice_are_refused():
    for spec in ("paper+E1+E1", "consistent-E2-E2"):
        with pytest.raises(ParameterError) as e:
            Formulation.parse(spec)
        assert "more than once" in str(e.value)


def test_a_closed_pipe_ends_quietly():
    p = subprocess.run(f"'{sys.executable}' -m flexarm cases | head -1", shell=True, capture_output=True, text=True)
    assert p.stdout.startswith("case1") and p.stderr == ""


def test_cli_errors_name_the_flag():
    p = cli("run", "case1", "--modes", "0")
    assert p.returncode == 2 and p.stderr.startswith("flexarm: error: --modes = 0")
    p = cli("run", "case1", "--solver", "fem", "--elements", "9999")
    assert p.returncode == 2 and p.stderr.startswith("flexarm: error: --elements = 9999")


def test_an_interrupt_prints_one_line_and_exits_130(monkeypatch, capsys):
    def interrupted(spec, kernel="auto", progress=False, every=1):
        raise KeyboardInterrupt
    monkeypatch.setattr(modal, "run", interrupted)
    assert main(["run", "case1"]) == 130
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize("text, named", [
    ("# flexarm\nt,v_tip,w_tip,v_mass,w_mass\n", "data"),
    ("t,v_tip,w_tip,v_mass,w_mass\n0,1,2\n", "data"),
    ("t,v_tip,w_tip,v_mass,w_mass\n0,1,2,3,x\n", "data"),
    ("# dt = {bad\nt,v_tip,w_tip,v_mass,w_mass\n0,1,2,3,4\n", "line 1"),
    ("time,v\n0,1\n", "header"),
])
def test_a_file_that_is_not_a_response_is_refused(tmp_path, text, named):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ParameterError) as e:
            Response.from_csv(path)
    assert str(path) in e.value.name and named in e.value.name


def test_writing_names_the_users_path_and_keeps_read_only_files(tmp_path):
    r = modal.solve("case5", n_modes=1, dt=0.02)
    with pytest.raises(FileNotFoundError) as e:
        r.to_csv(tmp_path / "nodir" / "r.csv")
    assert e.value.filename == str(tmp_path / "nodir" / "r.csv")
    kept = tmp_path / "kept.csv"
    kept.write_text("precious")
    os.chmod(kept, 0o444)
    with pytest.raises(PermissionError):
        r.to_csv(kept)
    assert kept.read_text() == "precious"


def test_the_csv_is_plain_and_exact(tmp_path):
    r = modal.solve("case5", n_modes=2, dt=0.01)
    path = r.to_csv(tmp_path / "r.csv")
    lines = path.read_text().splitlines()
    assert "," not in lines[0] and "0.01," in lines[lines.index("t,v_tip,w_tip,v_mass,w_mass") + 2]
    data = np.loadtxt(path, delimiter=",", comments=("#", "t,"))          # the recipe of to_csv's docstring
    assert np.array_equal(data[:, 0], r.t) and np.array_equal(data[:, 2], r.tip_w)
    table = pd.read_csv(path, comment="#")
    assert list(table.columns) == lines[lines.index("t,v_tip,w_tip,v_mass,w_mass")].split(",")
    assert np.array_equal(table["w_tip"].to_numpy(), r.tip_w)


def test_the_summary_counts_steps_not_samples(capsys):
    assert main(["run", "case5", "--modes", "1", "--dt", "0.01"]) == 0
    assert capsys.readouterr().out.startswith("case5: 1200 steps to t = 12 s")


def test_a_case_given_as_a_toml_path_runs_through_the_api(tmp_path):
    path = tmp_path / "Mine.TOML"
    path.write_text("[[segment]]\nuntil = 0.2\nalpha_rate = 0.5\n")
    assert modal.solve(path, n_modes=1, dt=0.01).params.case.t_end == 0.2
    assert cases.get(str(path)).t_end == 0.2


@pytest.mark.parametrize("suffix", ["png", "eps", "svg"])
def test_plots_are_written_without_a_warning(tmp_path, suffix):
    path = tmp_path / f"r.{suffix}"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["run", "case2", "--modes", "2", "--dt", "0.01", "--ramp", "0.5", "--plot", str(path)]) == 0
    assert path.stat().st_size > 1000


@pytest.mark.parametrize("solver", ["modal", "fem"])
def test_keeping_every_kth_step_keeps_the_same_numbers(solver):
    """every=k thins the output (t = 0, every k-th step, the last), not the steps: the kept
    samples equal the full run's to the last bit."""
    import flexarm
    from flexarm.arm import RunSpec
    spec = RunSpec("case3", solver, **({"n_modes": 3} if solver == "modal" else {"n_elements": 4}), dt=2e-3)
    full, thin = flexarm.run(spec), flexarm.run(spec, every=7)
    index = np.unique(np.concatenate([np.arange(0, len(full.t), 7), [len(full.t) - 1]]))
    assert np.array_equal(thin.t, full.t[index]) and np.array_equal(thin.tip_w, full.tip_w[index])
    assert np.array_equal(thin.mass_v, full.mass_v[index])


def test_thinning_does_not_hide_a_grid_that_cannot_fit_in_memory():
    with pytest.raises(ParameterError) as e:
        modal.solve("case3", n_modes=2, dt=1e-12, every=10**6)
    assert e.value.name == "dt" and "GiB" in str(e.value)


@pytest.mark.parametrize("argv, named", [
    (["stability", "case3", "--plot", "h.png"], "--plot"),
    (["stability", "case3", "--dt-max", "0.5"], "--dt-max"),
    (["stability", "--formulation", "bogus"], "--formulation"),
    (["stability", "--modes", "3"], "--modes"),
])
def test_stability_refuses_options_that_cannot_act(argv, named, capsys):
    assert main(argv) == 2
    assert capsys.readouterr().err.startswith(f"flexarm: error: {named} = ")


def test_outputs_are_checked_before_any_work(tmp_path, capsys):
    kept = tmp_path / "kept.csv"
    kept.write_text("old")
    os.chmod(kept, 0o444)
    assert main(["run", "case5", "--modes", "1", "--dt", "0.02", "--out", str(kept)]) == 2
    assert capsys.readouterr().out == "" and kept.read_text() == "old"
    device = tmp_path / "full.csv"
    device.symlink_to("/dev/null")
    assert main(["run", "case5", "--modes", "1", "--dt", "0.02", "--out", str(device)]) == 2
    target, link = tmp_path / "target.csv", tmp_path / "link.csv"
    target.write_text("old")
    link.symlink_to(target)
    assert main(["run", "case5", "--modes", "1", "--dt", "0.02", "--out", str(link)]) == 0
    assert link.is_symlink() and target.read_text().startswith("# flexarm response")


@pytest.mark.parametrize("edit, named", [
    (lambda lines: lines[:-1] + ["12.0,nan,0,0,0"], "non-finite"),
    (lambda lines: lines[:-2] + [lines[-1], lines[-2]], "not increasing"),
    (lambda lines: [lines[0], "# dt = 0.5"] + lines[1:], "twice"),
])
def test_a_hand_edited_response_file_is_refused(tmp_path, edit, named):
    path = modal.solve("case5", n_modes=1, dt=0.02).to_csv(tmp_path / "r.csv")
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    with pytest.raises(ParameterError) as e:
        Response.from_csv(path)
    assert named in str(e.value)


@pytest.mark.parametrize("kwargs", [dict(dt="0.01"), dict(integrator="generalized-alpha", rho_inf="0.5")])
def test_numbers_given_as_text_are_refused(kwargs):
    from flexarm.arm import RunSpec
    with pytest.raises(ParameterError):
        RunSpec("case3", **kwargs)
    with pytest.raises(ParameterError):
        cases.get("case3", ramp="0.5")
