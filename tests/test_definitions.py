"""Formulation switches, the Response file, users' TOML cases, and refusals of bad input."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flexarm import modal
from flexarm.arm import CONSISTENT, PAPER, PAPER_ARM, Formulation, ParameterError, Response, cases

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "custom_case.toml"


# -- Formulation --------------------------------------------------------------------------

def test_formulation_presets_and_mixes():
    assert Formulation.parse("paper") == PAPER and Formulation.parse("consistent") == CONSISTENT
    mix = Formulation.parse("paper+E1+E4")
    assert (mix.E1, mix.E2, mix.E3, mix.E4, mix.E5, mix.E6) == (True, False, False, True, False, False)
    assert Formulation.parse("consistent-E5") == replace(CONSISTENT, E5=False)
    for spec in ("paper", "consistent", "paper+E1+E4", "consistent-E5", "consistent-E2-E6"):
        assert str(Formulation.parse(spec)) == spec
        assert Formulation.parse(str(Formulation.parse(spec))) == Formulation.parse(spec)


@pytest.mark.parametrize("spec", ["Paper", "paper+E7", "paper-E1", "consistent+E2", "paper+E1+E1x", "", "exact"])
def test_formulation_refuses_unknown_specs(spec):
    with pytest.raises(ParameterError) as e:
        Formulation.parse(spec)
    assert e.value.name == "formulation" and "paper+E1+E4" in str(e.value)


@pytest.mark.parametrize("switch, case", [("E1", "case5"), ("E2", "case5"), ("E3", "case5"), ("E4", "case5"),
                                          ("E5", "case5"), ("E6", "case3")])
def test_every_switch_changes_a_run(switch, case):
    """Each erratum, flipped alone from the paper preset, changes the tip response where it acts."""
    base = modal.solve(case, formulation="paper", dt=2e-3, n_modes=3)
    r = modal.solve(case, formulation=f"paper+{switch}", dt=2e-3, n_modes=3)
    assert np.max(np.abs(r.tip_w - base.tip_w) + np.abs(r.tip_v - base.tip_v)) > 1e-7


def test_e3_is_silent_where_alpha_has_no_acceleration():
    """The rate cases have alpha'' = 0 but at their steps; with E6 off they never see it."""
    base = modal.solve("case3", formulation="paper", dt=2e-3, n_modes=3)
    r = modal.solve("case3", formulation="paper+E3", dt=2e-3, n_modes=3)
    assert np.array_equal(r.tip_w, base.tip_w)


# -- Response -----------------------------------------------------------------------------

def test_response_csv_round_trip(tmp_path):
    r = modal.solve("case2", n_modes=3, dt=5e-3)
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "r.csv"
    r.to_csv(path)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# flexarm response") and "t,v_tip,w_tip,v_mass,w_mass" in lines
    back = Response.from_csv(path)
    for name in ("t", "tip_v", "tip_w", "mass_v", "mass_w"):
        assert np.array_equal(getattr(back, name), getattr(r, name))
    assert back.params == r.params and str(back.params.formulation) == "consistent"
    assert [p.name for p in path.parent.iterdir()] == ["r.csv"]           # no temporary left


def test_response_write_is_atomic(tmp_path, monkeypatch):
    r = modal.solve("case2", n_modes=2, dt=1e-2)
    path = tmp_path / "r.csv"
    path.write_text("precious\n")

    def broken(*a, **k):
        raise OSError("disk full")
    from flexarm.arm import response
    monkeypatch.setattr(response, "repr", broken, raising=False)       # fails while writing the rows
    with pytest.raises(OSError):
        r.to_csv(path)
    assert path.read_text() == "precious\n" and [p.name for p in tmp_path.iterdir()] == ["r.csv"]


def test_from_csv_refuses_another_header(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ParameterError):
        Response.from_csv(path)


# -- TOML cases ---------------------------------------------------------------------------

def test_example_case_file_loads_as_documented():
    c = cases.load(EXAMPLE)
    assert c.name == "lift-and-swing" and c.t_end == 9.0 and c.start == "static" and c.arm.m == 0.5
    kin = c.motion.evaluate(np.array([3.0, 3.0, 4.5]), np.array([True, False, False]))
    assert np.allclose(kin.theta, math.pi / 6) and np.isclose(kin.dtheta[0], math.pi / 9) and kin.dtheta[1] == 0
    assert np.isclose(kin.dalpha[2], math.pi / 3) and kin.s[2] == pytest.approx(0.2 + 0.9)
    r = modal.solve(c, n_modes=3, dt=5e-3)
    assert np.all(np.isfinite(r.tip_w)) and r.t[-1] == 9.0


BAD_FILES = {
    "syntax": ("t_end = \n", "case file"),
    "unknown key": ("t_end = 1.0\ncolour = 'red'\n[[segment]]\nuntil = 1.0\n", "colour"),
    "unknown arm key": ("[arm]\nEE = 1.0\n[[segment]]\nuntil = 1.0\n", "arm.EE"),
    "no segment": ("t_end = 1.0\n", "segment"),
    "no until": ("[[segment]]\ns_rate = 0.1\n", "until"),
    "rate and accel": ("[[segment]]\nuntil = 1.0\ns_rate = 0.1\ns_accel = 0.1\n", "s_rate and s_accel"),
    "not a number": ("[[segment]]\nuntil = 1.0\ns_rate = 'fast'\n", "s_rate"),
    "backwards": ("[[segment]]\nuntil = 2.0\n[[segment]]\nuntil = 1.0\n", "segment[2].until"),
    "mass leaves": ("[[segment]]\nuntil = 10.0\ns_rate = 0.25\n", "mass position"),
    "negative E": ("[arm]\nE = -1.0\n[[segment]]\nuntil = 1.0\n", "E = -1.0"),
    "t_end too long": ("t_end = 5.0\n[[segment]]\nuntil = 1.0\n", "t_end"),
    "bad start": ("start = 'bent'\n[[segment]]\nuntil = 1.0\n", "start"),
    "nan initial": ("[initial]\nalpha = nan\n[[segment]]\nuntil = 1.0\n", "initial.alpha"),
    "nan rate": ("[[segment]]\nuntil = 1.0\n[[segment]]\nuntil = 2.0\nalpha_rate = nan\n", "segment[2].alpha_rate"),
    "inf accel": ("[[segment]]\nuntil = 1.0\ntheta_accel = inf\n", "segment[1].theta_accel"),
    "huge rate": ("[[segment]]\nuntil = 1.0\nalpha_rate = 1e300\n", "segment[1].alpha_rate"),
    "inf until": ("[[segment]]\nuntil = inf\n", "segment[1].until"),
    "huge until": ("[[segment]]\nuntil = 1e300\n", "segment[1].until"),
    "nan E": ("[arm]\nE = nan\n[[segment]]\nuntil = 1.0\n", "arm.E"),
    "nan ramp": ("ramp = nan\n[[segment]]\nuntil = 1.0\ns_rate = 0.1\n", "ramp"),
    "name a number": ("name = 42\n[[segment]]\nuntil = 1.0\n", "name"),
    "name a table": ("name = {a = 1}\n[[segment]]\nuntil = 1.0\n", "name"),
    "description a list": ("description = [1, 2]\n[[segment]]\nuntil = 1.0\n", "description"),
    "not UTF-8": (b"name = '\xff\xfe'\n[[segment]]\nuntil = 1.0\n", "UTF-8"),
}


@pytest.mark.parametrize("label", BAD_FILES)
def test_malformed_case_files_are_refused_with_the_key_named(tmp_path, label):
    text, named = BAD_FILES[label]
    path = tmp_path / "bad.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(ParameterError) as e:
        cases.load(path)
    assert named in str(e.value) and str(path) in str(e.value)


def test_a_case_file_path_must_be_a_path():
    with pytest.raises(ParameterError) as e:
        cases.load(None)
    assert e.value.name == "case file"


# -- bad input ----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["E", "rho", "A", "I_y", "I_z", "L"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf"), "x"])
def test_arm_refuses_non_positive_properties(name, value):
    with pytest.raises(ParameterError) as e:
        replace(PAPER_ARM, **{name: value})
    assert e.value.name == name and "> 0" in str(e.value)


@pytest.mark.parametrize("name", ["E", "rho", "A", "I_y", "I_z", "L", "m", "g"])
def test_arm_refuses_properties_past_any_physical_arm(name):
    from flexarm.arm.properties import LIMITS
    replace(PAPER_ARM, **{name: LIMITS[name][0]})                  # the limit itself is accepted
    with pytest.raises(ParameterError) as e:
        replace(PAPER_ARM, **{name: 1e300})
    assert e.value.name == name and f"{LIMITS[name][0]:g}" in str(e.value)


def test_mass_may_be_zero_but_not_negative():
    assert replace(PAPER_ARM, m=0.0).m == 0.0
    with pytest.raises(ParameterError) as e:
        replace(PAPER_ARM, m=-0.1)
    assert e.value.name == "m" and ">= 0" in str(e.value)


def test_a_mass_leaving_the_arm_is_refused_before_any_work():
    short = replace(PAPER_ARM, L=1.0)
    with pytest.raises(ParameterError) as e:
        cases.get(cases.Case("short", short, cases.get("case1").motion, 10.0))
    assert "mass position s" in str(e.value) and "t = 4" in str(e.value)


@pytest.mark.parametrize("call, name", [
    (lambda: cases.get("case6"), "case"),
    (lambda: modal.solve("case1", integrator="rk4"), "integrator"),
    (lambda: modal.solve("case1", formulation="both"), "formulation"),
    (lambda: modal.solve("case1", moving="spring"), "moving"),
    (lambda: modal.solve("case1", n_modes=0), "n_modes"),
    (lambda: modal.solve("case1", n_modes=41), "n_modes"),
    (lambda: modal.solve("case1", n_modes=2.5), "n_modes"),
    (lambda: modal.solve("case1", dt=-1e-3), "dt"),
    (lambda: modal.solve("case1", dt=20.0), "dt"),
    (lambda: modal.solve("case1", integrator="generalized-alpha", rho_inf=1.5), "rho_inf"),
    (lambda: cases.get("case1", start="bent"), "start"),
    (lambda: cases.get("case1", ramp=-0.5), "ramp"),
    (lambda: modal.frequencies("case1", 11.0), "t"),
])
def test_unknown_names_and_out_of_range_values(call, name):
    with pytest.raises(ParameterError) as e:
        call()
    assert e.value.name == name and "valid" in str(e.value)
