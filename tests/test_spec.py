"""The run specification: built and checked before the run, recorded with the Response, and
enough to recompute it exactly."""

import math
from dataclasses import replace

import numpy as np
import pytest

import flexarm
from flexarm.arm import Case, ParameterError, Response, RunSpec, cases
from flexarm.arm.spec import DEFAULT_DT
from flexarm.arm.motion import FunctionProfile, Motion

CASE_FILE = """name = "lift"
t_end = 0.3
start = "static"
[arm]
m = 0.5
[initial]
s = 0.2
[[segment]]
until = 0.3
s_rate = 0.3
theta_accel = 0.1
"""


def test_defaults_are_the_solvers_own():
    modal, fem = RunSpec("case3"), RunSpec("case3", "fem")
    assert (modal.n_modes, modal.n_elements, modal.grading, modal.rho_inf) == (8, None, None, None)
    assert modal.dt == fem.dt == DEFAULT_DT
    assert (fem.n_modes, fem.n_elements, fem.grading) == (None, 32, 1.0)
    assert RunSpec("case3", integrator="generalized-alpha").rho_inf == 0.9
    assert modal.resolution == 8 and fem.resolution == 32


@pytest.mark.parametrize("kwargs, named", [
    (dict(solver="abaqus"), "solver"),
    (dict(solver="exudyn", grading=2.0), "grading"),     # a fem option with the exudyn solver
    (dict(solver="exudyn", n_elements=129), "n_elements"),
    (dict(n_elements=8), "n_elements"),                 # a fem option with the modal solver
    (dict(solver="fem", n_modes=5), "n_modes"),
    (dict(grading=2.0), "grading"),
    (dict(n_modes=41), "n_modes"),
    (dict(n_modes=2.0), "n_modes"),
    (dict(solver="fem", n_elements=0), "n_elements"),
    (dict(solver="fem", grading=-1.0), "grading"),
    (dict(dt=0.0), "dt"),
    (dict(dt=11.0), "dt"),                              # past t_end = 10 s
    (dict(dt=math.nan), "dt"),
    (dict(rho_inf=0.5), "rho_inf"),                     # only with generalized-alpha
    (dict(integrator="generalized-alpha", rho_inf=1.5), "rho_inf"),
    (dict(integrator="rk4"), "integrator"),
    (dict(formulation="paper+E7"), "formulation"),
    (dict(moving="wave"), "moving"),
])
def test_a_bad_spec_is_refused_when_built(kwargs, named):
    with pytest.raises(ParameterError) as e:
        RunSpec("case3", **kwargs)
    assert e.value.name == named


def _user_case(tmp_path):
    path = tmp_path / "lift.toml"
    path.write_text(CASE_FILE)
    return cases.load(path)


@pytest.mark.filterwarnings("ignore::flexarm.arm.ModelWarning")     # a moving load on yau-fung deflects far
@pytest.mark.parametrize("which", ["registered", "options", "modified", "file", "yau-fung"])
def test_the_spec_round_trips_and_recomputes_the_same_numbers(tmp_path, which):
    """Through to_dict, JSON in the CSV header and back: an equal spec, whose run gives the very
    same numbers (a registered case by name, any other case written in full)."""
    case = {"registered": lambda: "case5", "options": lambda: cases.get("case2", ramp=0.5, start="static"),
            "modified": lambda: replace(cases.get("case3"), t_end=0.25),
            "file": lambda: _user_case(tmp_path), "yau-fung": lambda: "yau-fung"}[which]()
    spec = RunSpec(case, "fem", n_elements=3, grading=1.5, dt=0.01, formulation="paper+E6",
                   integrator="generalized-alpha", rho_inf=0.7, moving="load")
    data = spec.to_dict()
    assert isinstance(data["case"], str) == (which in ("registered", "options", "yau-fung"))
    assert RunSpec.from_dict(data) == spec
    path = tmp_path / "r.csv"
    first = flexarm.run(spec)
    first.to_csv(path)
    back = Response.from_csv(path)
    assert back.params == spec
    again = flexarm.run(back.params)
    for name in ("t", "tip_v", "tip_w", "mass_v", "mass_w"):
        assert np.array_equal(getattr(again, name), getattr(first, name))
        assert np.array_equal(getattr(back, name), getattr(first, name))      # 17 digits round-trip


def test_a_case_of_functions_is_written_but_cannot_be_recomputed():
    arm = cases.get("case5").arm
    motion = Motion(s=FunctionProfile(lambda t: (0.5 + 0 * t, 0 * t, 0 * t)))
    spec = RunSpec(Case("mine", arm, motion, 1.0))
    assert spec.to_dict()["case"]["motion"] is None
    with pytest.raises(ParameterError) as e:
        RunSpec.from_dict(spec.to_dict())
    assert e.value.name == "case" and "functions" in str(e.value)


def test_unknown_keys_are_refused():
    data = RunSpec("case1").to_dict()
    with pytest.raises(ParameterError) as e:
        RunSpec.from_dict({**data, "n_mode": 5})
    assert e.value.value == "n_mode"


def test_the_response_carries_its_spec():
    spec = RunSpec(cases.get("case5"), dt=0.02)
    r = flexarm.run(spec)
    assert r.params is spec or r.params == spec
    assert repr(spec).startswith("RunSpec(case='case5', ") and "dt=0.02" in repr(spec)


def test_flexarm_run_refuses_an_option_of_the_other_solver():
    with pytest.raises(ParameterError, match=r"snapshots = 0.1 .*unset with solver modal"):
        flexarm.run(RunSpec("case5", "modal", dt=0.01), snapshots=0.1)


@pytest.mark.parametrize("options", [{}, {"start": "static"}, {"ramp": 0.5, "beam_weight": False}])
def test_a_registered_case_is_built_once_and_written_by_name(options):
    for name in ("case3", "yau-fung"):
        if name == "yau-fung" and "ramp" in options:
            continue
        case = cases.get(name, **options)
        assert cases.get(name, **options) is case            # built (and its motion checked) once
        data = cases.to_dict(case)
        assert data["case"] == name and cases.from_dict(data) == case
