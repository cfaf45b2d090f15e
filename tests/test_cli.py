"""The flexarm command: outputs, and one-line refusals with exit code 2."""

import os
import subprocess
from pathlib import Path
import sys

import numpy as np
import pytest

from flexarm.arm import Response
from flexarm.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_cases_lists_the_registry(capsys):
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    for name in ("case1", "case4c", "case5", "yau-fung"):
        assert name in out


def test_run_writes_csv_and_plot(tmp_path, capsys):
    csv, png = tmp_path / "r.csv", tmp_path / "r.png"
    assert main(["run", "case2", "--modes", "3", "--dt", "0.005", "--formulation", "paper+E1",
                 "--integrator", "generalized-alpha", "--rho-inf", "0.7", "--out", str(csv), "--plot", str(png)]) == 0
    r = Response.from_csv(csv)
    assert str(r.params.formulation) == "paper+E1" and r.params.rho_inf == 0.7 and r.params.n_modes == 3
    assert len(r.t) == 2001 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_options_reach_the_solver(tmp_path):
    csv = tmp_path / "r.csv"
    assert main(["run", "case3", "--modes", "2", "--dt", "0.01", "--ramp", "0.5", "--start", "static",
                 "--no-beam-weight", "--moving", "load", "--out", str(csv)]) == 0
    p = Response.from_csv(csv).params
    assert (p.case.ramp, p.case.start, p.case.beam_weight, p.moving) == (0.5, "static", False, "load")


def test_stability_prints_the_critical_dt_and_draws_fig2(tmp_path, capsys):
    png = tmp_path / "s.png"
    assert main(["stability", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert abs(float(out.split(": ")[1].split(" s")[0]) - 0.0283) < 5e-5 and png.exists()


@pytest.mark.parametrize("argv, named", [
    (["run", "case9"], "case"),
    (["run", "case1", "--formulation", "papper"], "formulation"),
    (["run", "case1", "--integrator", "rk4"], "--integrator"),
    (["run", "case1", "--modes", "0"], "--modes"),
    (["run", "case1", "--dt", "-1"], "dt"),
    (["run", "case1", "--integrator", "central-difference", "--modes", "8", "--dt", "1e-3"], "dt"),
    (["run", "case1", "--ramp", "4"], "ramp"),
    (["run", "case1", "--solver", "modal", "--elements", "8"], "--elements"),
    (["run", "case5", "--order", "2", "--formulation", "paper"], "order"),
    (["run", "case5", "--order", "4"], "order"),
    (["run", "case5", "--order", "2", "--integrator", "central-difference"], "integrator"),
    (["run", "case5", "--solver", "exudyn", "--order", "2"], "order"),
    (["run", "case5", "--fixed-point"], "--fixed-point"),
])
def test_bad_input_is_one_line_and_exit_code_2(argv, named):
    p = subprocess.run([sys.executable, "-m", "flexarm", *argv], capture_output=True, text=True)
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0] and "Traceback" not in p.stderr


def test_nothing_is_written_when_the_input_is_refused(tmp_path):
    csv = tmp_path / "r.csv"
    assert main(["run", "case1", "--dt", "-1", "--out", str(csv)]) == 2
    assert not csv.exists()


def test_run_fem_writes_an_xdmf_series(tmp_path):
    import meshio
    path = tmp_path / "arm.xdmf"
    case = tmp_path / "short.toml"
    case.write_text("t_end = 0.3\n[[segment]]\nuntil = 0.3\ns_rate = 0.25\nalpha_rate = 1.0\n")
    csv = tmp_path / "r.csv"
    assert main(["run", str(case), "--solver", "fem", "--elements", "4", "--dt", "0.002",
                 "--xdmf", str(path), "--snapshots", "0.1", "--out", str(csv)]) == 0
    r = Response.from_csv(csv)
    with meshio.xdmf.TimeSeriesReader(str(path)) as reader:
        reader.read_points_cells()
        assert reader.num_steps == 4
        for k in range(4):
            t, data, _ = reader.read_data(k)
            i = int(np.argmin(np.abs(r.t - t)))
            assert abs(t - r.t[i]) < 1e-12 and data["w"][-1] == r.tip_w[i] and data["v"][-1] == r.tip_v[i]


@pytest.mark.parametrize("fmt, files, said", [(None, ["arm.xdmf"], "data inline, XML"), ("xml", ["arm.xdmf"], "data inline, XML"),
                                              ("hdf", ["arm.h5", "arm.xdmf"], "data in HDF5, arm.h5 beside it")])
def test_run_fem_writes_xdmf_data_inline_or_in_hdf5(tmp_path, capsys, fmt, files, said):
    import meshio
    case = tmp_path / "short.toml"
    case.write_text("t_end = 0.2\n[[segment]]\nuntil = 0.2\nalpha_rate = 1.0\n")
    (out := tmp_path / "out").mkdir()
    assert main(["run", str(case), "--solver", "fem", "--elements", "2", "--dt", "0.01", "--snapshots", "0.1",
                 "--xdmf", str(out / "arm.xdmf")] + (["--xdmf-format", fmt] if fmt else [])) == 0
    assert f"(3 snapshots; {said}" in capsys.readouterr().out and sorted(os.listdir(out)) == files
    with meshio.xdmf.TimeSeriesReader(str(out / "arm.xdmf")) as reader:
        reader.read_points_cells()
        assert reader.num_steps == 3 and reader.read_data(2)[1]["v"].shape == (3,)


def test_run_refuses_an_h5_it_could_not_replace_before_any_work(tmp_path):
    (tmp_path / "arm.h5").write_text("kept")
    os.chmod(tmp_path / "arm.h5", 0o444)
    p = subprocess.run([sys.executable, "-m", "flexarm", "run", "case3", "--solver", "fem", "--xdmf", "arm.xdmf"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 2 and p.stdout == "" and len(p.stderr.strip().splitlines()) == 1
    assert "arm.h5" in p.stderr and "read-only" in p.stderr and "--xdmf-format xml" in p.stderr
    assert os.listdir(tmp_path) == ["arm.h5"]


def test_a_case_files_options_are_kept_unless_overridden(tmp_path, capsys):
    case = tmp_path / "opts.toml"
    case.write_text('start = "static"\nbeam_weight = false\n[[segment]]\nuntil = 0.2\nalpha_rate = 0.5\n')
    csv = tmp_path / "r.csv"
    assert main(["run", str(case), "--modes", "2", "--dt", "0.01", "--out", str(csv)]) == 0
    p = Response.from_csv(csv).params
    assert (p.case.start, p.case.beam_weight) == ("static", False)
    assert main(["run", str(case), "--modes", "2", "--dt", "0.01", "--out", str(csv),
                 "--start", "straight", "--beam-weight"]) == 0
    p = Response.from_csv(csv).params
    assert (p.case.start, p.case.beam_weight) == ("straight", True)


@pytest.mark.parametrize("argv, named", [
    (["run", "case1", "--plot", "r.xyz"], "--plot"),
    (["run", "case1", "--out", "no_such_dir/r.csv"], "--out"),
    (["run", "case1", "--out", "."], "--out"),
    (["stability", "--plot", "s.txt"], "--plot"),
    (["stability", "--dt-max", "-1"], "--dt-max"),
    (["run", "case1", "--rho-inf", "0.5"], "--rho-inf"),
    (["run", "case1.csv"], "case"),
    (["run", "case1", "--solver", "fem", "--xdmf", "a.xdmf", "--xdmf-format", "h5"], "--xdmf-format"),
    (["run", "case1", "--solver", "fem", "--xdmf-format", "hdf"], "--xdmf-format"),
    (["run", "case1", "--solver", "fem", "--xdmf", "a:b.xdmf"], "--xdmf"),
])
def test_outputs_and_options_are_checked_before_any_work(tmp_path, argv, named):
    p = subprocess.run([sys.executable, "-m", "flexarm", *argv], capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 2 and p.stdout == "" and named in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flag", [["--xdmf", "a.xdmf"], ["--xdmf-format", "hdf"], ["--snapshots", "0.1"],
                                  ["--elements", "4"]])
def test_fem_options_are_refused_for_the_modal_solver(flag):
    p = subprocess.run([sys.executable, "-m", "flexarm", "run", "case1", *flag], capture_output=True, text=True)
    assert p.returncode == 2 and flag[0] in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_fem_does_not_import_modal():
    """The FEM is an independent second opinion: it shares arm/ with modal, nothing else."""
    code = "import sys; from flexarm import fem; fem.solve('case1', n_elements=2, dt=0.01); print('flexarm.modal' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == "False"


def test_another_modal_package_does_not_matter(tmp_path):
    """A package importable as bare 'modal' (the Modal cloud client's name) is not flexarm's
    concern: flexarm's solver is flexarm.modal, and the command line runs beside the other."""
    fake = tmp_path / "modal"
    fake.mkdir()
    (fake / "__init__.py").write_text("NAME = 'a cloud client'\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    run = lambda *argv: subprocess.run([sys.executable, *argv], capture_output=True, text=True, env=env, cwd=tmp_path)
    p = run("-c", "import modal; import flexarm.modal as m; print(modal.NAME); print(m.solve.__module__)")
    assert p.stdout.split("\n")[:2] == ["a cloud client", "flexarm.modal.solver"], p.stderr
    p = run("-m", "flexarm", "run", "case5", "--modes", "2", "--dt", "0.01")
    assert p.returncode == 0 and "max |tip w|" in p.stdout, p.stderr


@pytest.mark.parametrize("where", ["root", "elsewhere"])
def test_flexarm_imports_from_the_repository_root_and_from_elsewhere(tmp_path, where):
    """The repository's top-level folders (modal/, fem/, ...) are installed as flexarm.modal, ...;
    run from the root, where those folders sit on sys.path, the package is still flexarm's."""
    cwd = ROOT if where == "root" else tmp_path
    code = ("import flexarm, flexarm.arm, flexarm.timestep, flexarm.modal, flexarm.fem, flexarm.compare; "
            "from flexarm import modal; print(modal.solve('case5', n_modes=1, dt=0.1).params.solver)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd)
    assert p.returncode == 0 and p.stdout.strip() == "modal", p.stderr
