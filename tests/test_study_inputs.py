"""Studies refuse what would make their numbers meaningless, before any run: values that do not
refine, a reference no finer than them, errors between runs of different problems."""

import pytest

import flexarm
from flexarm.arm import ParameterError, RunSpec, cases
from flexarm.cli import main
from flexarm.compare import measures, studies

BASE = RunSpec("case5", "modal", dt=0.02)


@pytest.mark.parametrize("study, values, reference, named", [
    ("modes", (8, 4, 2), 16, "values"),
    ("modes", (4, 4), 16, "values"),
    ("modes", (2, 4), 3, "reference"),
    ("modes", (2, 4), 4, "reference"),
    ("dt", (0.01, 0.02), 0.005, "values"),
    ("dt", (0.02, 0.01), 0.02, "reference"),
])
def test_a_study_that_does_not_refine_is_refused_before_any_run(study, values, reference, named, monkeypatch):
    monkeypatch.setattr(studies, "sweep", lambda *a, **k: pytest.fail("ran"))
    with pytest.raises(ParameterError) as e:
        studies.convergence(BASE, study, values=values, reference=reference, cache=False)
    assert e.value.name == named


def test_a_refining_study_still_runs():
    df = studies.convergence(BASE, "modes", values=(1, 2), reference=3, time_check=False, cache=False, workers=1)
    assert list(df["n_modes"]) == [1, 2]


@pytest.mark.parametrize("values, flag", [("8,4,2", "--values"), ("4,4", "--values")])
def test_converge_refuses_values_that_do_not_refine_in_one_line(values, flag, capsys, tmp_path):
    assert main(["converge", "case5", "--study", "modes", "--values", values, "--dt", "0.02",
                 "--cache", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and flag in err
    assert not any(tmp_path.iterdir())


def test_errors_between_different_problems_are_refused():
    a = flexarm.run(RunSpec("case5", "modal", n_modes=2, dt=0.02))
    b = flexarm.run(RunSpec(cases.get("case5", start="static"), "modal", n_modes=2, dt=0.02))
    c = flexarm.run(RunSpec("case5", "fem", n_elements=2, dt=0.02))
    assert measures.errors(a, c)["tip"] > 0                           # the same problem, two solvers
    with pytest.raises(ParameterError, match="different problems"):
        measures.errors(a, b)
    with pytest.raises(ParameterError, match="Response"):
        measures.errors(a, a.tip_w)
    with pytest.raises(ParameterError, match="phase"):
        measures.errors(a, c, phase="late")
