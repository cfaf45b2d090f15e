"""The arm of your own in compare and the report: the arm variants of the agreement table run within
their thresholds, a variant a solver does not model is left out by name, the section's verdicts say
what their numbers say (and the other thing when they say otherwise), and the example case file
with an arm of your own loads and runs."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flexarm.arm import ParameterError, cases, solvers
from flexarm.cli import main
from flexarm.compare import agreement, arms, own_arm
from flexarm.compare.document import Document
from flexarm.compare.report import PLANS, Results
from flexarm.compare.report import own_arm as section
from flexarm.compare.report.stages import OwnArmResults

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "own_arm.toml"
RUN, ENTRIES = agreement.thresholds()


def text(doc):
    return " ".join(block[1] for block in doc.blocks if block[0] == "text")


# -- the arm variants --------------------------------------------------------------------------

def test_an_arm_variant_is_the_case_with_its_fields_and_nothing_else():
    case = arms.with_arm("case5", "payload", start="static")
    base = cases.get("case5", start="static")
    assert case.name == "case5+payload" and case.motion == base.motion and case.start == "static"
    assert case.arm.extensions == arms.ARMS["payload"] == {"tip_mass": 0.5, "tip_inertia": 0.5 * 0.05**2}
    assert replace(case.arm, tip_mass=0.0, tip_inertia=0.0) == base.arm
    assert arms.with_arm("case5", None) is cases.get("case5")
    assert set(arms.ARMS["all"]) == {k for name, v in arms.ARMS.items() if name != "all" for k in v}
    with pytest.raises(ParameterError, match="arm = 'wings'.*one of hub, payload"):
        arms.with_arm("case5", "wings")


def test_every_arm_variant_both_solvers_model_is_in_the_agreement_table():
    """No arm variant drops out of `flexarm compare` silently: each that modal and FEM model is a
    variant of case 5 in every formulation, moving and start, and each has its threshold."""
    modelled = [a for a in arms.ARMS if all(arms.modelled(a, s) for s in agreement.PAIR)]
    assert set(modelled) == set(arms.ARMS)                         # modal and FEM model all six properties
    table = [v for v in agreement.variants() if v["arm"] is not None]
    assert {v["arm"] for v in table} == set(modelled) and len(table) == 8 * len(modelled)
    assert {v["case"] for v in table} == set(arms.CASES)
    assert {agreement._key(v) for v in table} <= {agreement._key(e) for e in ENTRIES}
    # a named case gets none unless asked: `flexarm compare case5` is case 5 alone, as before
    assert all(v["arm"] is None for v in agreement.variants(["case5"]))
    assert {v["arm"] for v in agreement.variants(["case5"], arms=["hub"])} == {None, "hub"}


@pytest.fixture(scope="module")
def arm_table():
    """The arm variants of case 5 from its static sag, consistent, moving mass: modal vs FEM at the
    thresholds' settings (2 processes)."""
    variants = agreement.variants(["case5"], formulations=("consistent",), movings=("mass",), starts=("static",),
                                  arms=arms.ARMS)
    return agreement.agreement([v for v in variants if v["arm"] is not None], cache=False, workers=2, progress=False)


def test_the_arm_variants_agree_within_their_thresholds(arm_table):
    assert len(arm_table) >= 4 and arm_table["ok"].notna().all()
    assert agreement.check(arm_table) == [] and arm_table["ok"].all()
    # each one differs from the paper's arm (the property is in both runs, not dropped by either); measured:
    # 1.7e-2 (hub) to 0.21 (payload, all), damping 6e-4. The stretch of the paper's arm is 2e-8 of the peak
    # (its root strain 1.2e-7, docs/theory.md 9.7): the solvers' own tests check it
    paper = agreement.agreement(agreement.variants(["case5"], formulations=("consistent",), movings=("mass",),
                                                   starts=("static",)), cache=False, workers=1, progress=False)
    changed = np.abs(arm_table.fem_peak_tip / paper.fem_peak_tip.item() - 1)
    assert (changed[arm_table.arm != "stretch"] > 1e-4).all()


def test_a_past_threshold_line_names_the_arm(arm_table):
    row = arm_table.iloc[[0]].assign(limit=1e-12, ok=False)
    (line,) = agreement.check(row)
    assert line.startswith(f"case5+{row.arm.item()} consistent mass static: modal vs fem")


def test_a_variant_a_solver_does_not_model_is_left_out_by_name():
    plain = solvers.register(replace(solvers.get("modal"), name="plain", arm_properties=()))
    try:
        variants = agreement.variants(["case5"], formulations=("consistent",), movings=("mass",),
                                      starts=("straight",), arms=["hub"])
        # built for modal and FEM, compared with a third solver that models none of it
        df = agreement.agreement(variants, run=dict(n_modes=2, n_elements=2, dt=0.02, integrator="newmark"),
                                 solvers_=("modal", "fem", plain.name), cache=False, workers=1, progress=False)
        assert set(df.arm.dropna()) == set() and len(df) == 3
        assert df.attrs["left_out"] == ["case5+hub: plain does not model hub_radius"]
        assert agreement.variants(["case5"], arms=["hub"], solvers_=("modal", "plain")) == \
            agreement.variants(["case5"])
    finally:
        solvers.unregister("plain")


def test_a_thresholds_entry_with_an_unknown_arm_is_refused_naming_it(tmp_path):
    path = tmp_path / "t.toml"
    path.write_text('[run]\nn_modes = 2\nn_elements = 2\ndt = 0.02\nintegrator = "newmark"\n[[agreement]]\n'
                    'case = "case5"\nformulation = "paper"\nmoving = "mass"\nstart = "straight"\narm = "wings"\n'
                    'measured = 1e-3\nlimit = 1.5e-3\n')
    with pytest.raises(ParameterError) as e:
        agreement.thresholds(path)
    assert e.value.name == f"{path}: agreement[0].arm" and "hub" in e.value.valid


def test_written_thresholds_keep_the_arm_and_read_back(arm_table, tmp_path):
    path = agreement.write_thresholds(agreement.entries_from(arm_table), RUN, tmp_path / "t.toml")
    _, entries = agreement.thresholds(path)
    assert [e["arm"] for e in entries] == list(arm_table.arm)


# -- what each property does: the study -------------------------------------------------------

@pytest.fixture(scope="module")
def effects():
    """Case 5 with the paper's arm, viscous damping and the payload, coarse (a few seconds)."""
    runs = {"modal": dict(n_modes=3, dt=0.01), "fem": dict(n_elements=4, dt=0.01)}
    return own_arm.effects("case5", (None, "viscous", "payload"), runs, cache=False, workers=1, progress=False)


def test_the_study_measures_what_each_property_does(effects):
    fem = effects[effects.solver == "fem"].set_index(effects[effects.solver == "fem"].arm.fillna("paper"))
    assert fem.loc["paper", ["peak_change", "free_change"]].tolist() == [0.0, 0.0]
    # measured: undamped the last second keeps 1.00 of the first's amplitude, damped 0.57 (c = 2 N s/m^2,
    # zeta_1 = 1.2 %, exp(-zeta omega 3 s) = 0.38 on one mode): bounds far from either
    assert fem.loc["paper", "kept"] > 0.9 and fem.loc["viscous", "kept"] < 0.8
    assert fem.loc["viscous", "free_change"] < -0.2
    # the payload lowers the lowest natural frequency: measured -8.8 % (the closed form, 9.6: -13 % bare)
    assert fem.loc["payload", "f1"] < 0.95 * fem.loc["paper", "f1"]
    # viscous damping keeps the natural frequency |l| (exactly where the damping is proportional to the mass;
    # the moving mass is not damped, so not quite)
    assert fem.loc["viscous", "f1"] == pytest.approx(fem.loc["paper", "f1"], rel=1e-5)      # measured 9e-7
    assert (effects[effects.solver == "fem"].vs == 0).all() and (effects[effects.solver == "modal"].vs > 0).all()


def test_the_study_leaves_out_what_a_solver_does_not_model():
    plain = solvers.register(replace(solvers.get("modal"), name="plain", arm_properties=()))
    try:
        assert own_arm.modelled_by(("modal", "plain"), (None, "hub")) == (None,)
        assert list(own_arm.specs("case5", (None, "hub"), {"plain": {}, "fem": {}})) == [(None, "plain"), (None, "fem")]
    finally:
        solvers.unregister("plain")


# -- the section's verdicts -----------------------------------------------------------------------

def _effects(f1=(3.2, 2.9), kept=(1.0, 0.5), vs=(1e-4, 2e-4), arm="viscous"):
    """A fabricated study: the paper's arm and one variant, modal and FEM."""
    rows = []
    for i, a in enumerate((None, arm)):
        for solver in ("modal", "fem"):
            rows.append(dict(arm=a, solver=solver, peak_v=0.01, peak_w=0.02, peak_tip=0.022, free=0.002 * kept[i],
                             kept=kept[i], f1=f1[i], zeta1=0.012 * i, peak_change=0.1 * i, free_change=(kept[i] - 1) * i,
                             vs=vs[i] if solver == "modal" else 0.0))
    df = pd.DataFrame(rows)
    df.attrs.update(case="case5", start="static", formulation="consistent", moving="mass",
                    runs={"modal": (8, 2e-3), "fem": (16, 2e-3)}, left_out=[], tail=1.0)
    return df


def test_the_frequency_verdict_follows_the_numbers():
    assert "lowers the frequency by 9.38 % to 2.9 Hz" in section.effects_text(_effects(f1=(3.2, 2.9)))
    assert "raises the frequency by 9.38 % to 3.5 Hz" in section.effects_text(_effects(f1=(3.2, 3.5)))
    kept = section.effects_text(_effects(f1=(3.2, 3.2001)))
    assert "keeps the frequency (within 0.1 %)" in kept and "lowers" not in kept and "raises" not in kept


def test_the_damping_verdict_follows_the_numbers():
    damped = section.damping_text(_effects(kept=(1.0, 0.5)))
    assert "the damping lowers that to viscous damping c = 2 N s/m^2 (0.5; the lowest mode's damping ratio 1.2 %)" \
        in damped
    same = section.damping_text(_effects(kept=(1.0, 0.99)))
    assert "lowers" not in same and "does not damp it measurably" in same
    assert section.damping_text(_effects(arm="hub")) == ""                  # no damped variant: nothing said


def test_the_agreement_verdict_follows_the_numbers():
    within = section.agreement_text(_effects(vs=(1e-4, 2e-3)))
    assert "at most 0.2 % with an arm of your own" in within and "carry the same physics" in within
    past = section.agreement_text(_effects(vs=(1e-4, 0.03)))
    assert "differ by more than 1 %" in past and "carry the same physics" not in past
    assert "viscous damping" in past


def _gaps(paper=0.01, other=0.015):
    df = pd.DataFrame([dict(arm=a, case="case5", solver=s, tip=t, v_rel=t, w_rel=t, v_peak=0.1, w_peak=0.1)
                       for a, t in ((None, paper), ("hub", other)) for s in ("modal", "fem")])
    df.attrs.update(left_out=[])
    return df


def test_the_exact_verdict_follows_the_numbers():
    same = section.exact_text(_gaps(0.01, 0.015))
    assert "within 1 % of the exact peaks on the paper's arm and within 1.5 % with each property" in same
    assert "No property widens the gap" in same
    wide = section.exact_text(_gaps(0.01, 0.05))
    assert "Hub radius 0.5 m widens the gap past 2 times" in wide and "No property" not in wide


def test_the_section_is_9_or_10_after_the_named_solvers_and_absent_without_results():
    results = Results(own_arm=OwnArmResults(_effects(), {}, None))
    doc = Document("t")
    section.write(doc, PLANS["quick"], results)
    headings = [b[2] for b in doc.blocks if b[0] == "heading"]
    assert headings[0] == "9. The arm of your own"
    assert "quick" in text(doc) and "Not run in this report" in text(doc)        # the quick plan has no exact runs
    doc = Document("t")
    section.write(doc, PLANS["full"], results)
    assert "Not run in this report" not in text(doc)                              # the full one does: not installed
    from flexarm.compare.report.outside import WithOutside
    assert section.number(WithOutside(outside=object())) == 10
    doc = Document("t")
    section.write(doc, PLANS["quick"], Results())
    assert doc.blocks == []


# -- the example file ---------------------------------------------------------------------------

def test_the_example_case_file_with_an_arm_of_its_own_loads_and_runs(tmp_path, capsys):
    case = cases.load(EXAMPLE)
    assert set(case.arm.extensions) == {"hub_radius", "tip_mass", "tip_inertia", "structural_damping",
                                        "viscous_damping"}
    for solver in ("modal", "fem"):
        out = tmp_path / f"{solver}.csv"
        assert main(["run", str(EXAMPLE), "--solver", solver, "--dt", "0.01", "--out", str(out)]) == 0
        df = pd.read_csv(out, comment="#")
        assert len(df) == 601 and np.isfinite(df.select_dtypes("number").to_numpy()).all()
    assert "gripper-quarter-turn" in capsys.readouterr().out


def test_the_example_refuses_an_order_the_theory_does_not_derive(tmp_path, capsys):
    out = tmp_path / "order2.csv"
    assert main(["run", str(EXAMPLE), "--order", "2", "--dt", "0.01", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tip_inertia" in err
    assert not out.exists()                                                 # nothing written


def test_the_quick_report_runs_no_exact_model_for_the_section_and_the_full_one_does():
    from flexarm.compare.report.stages import own_arm_studies
    assert set(own_arm_studies(PLANS["quick"], run_exact=True)) == {"effects"}
    assert set(own_arm_studies(PLANS["full"], run_exact=True)) == {"effects", "exact"}
    assert set(own_arm_studies(PLANS["full"], run_exact=False)) == {"effects"}
    assert own_arm_studies(replace(PLANS["full"], own_arm=None), run_exact=True) == {}
    # the full report's exact runs: one per property alone, weightless, the paper's arm's shared with section 6
    exact_cases = own_arm.exact_variants("case5", PLANS["full"].own_arm["exact"]["variants"])
    assert [c.name for c in exact_cases] == ["case5"] + [f"case5+{a}" for a in arms.ARMS if a != "all"]
    assert exact_cases[0] == cases.get("case5", start="static", beam_weight=False)


def test_the_named_solvers_section_says_which_arm_variants_it_left_out():
    from flexarm.compare.report import outside
    df = pd.DataFrame([dict(case="case5", ramp=None, arm=None, formulation="paper", moving="mass", start="straight",
                            pair="modal vs plain", tip=1e-3, free=1e-3, v_rel=1e-3, w_rel=1e-3, limit=math.nan,
                            ok=None)])
    df.attrs.update(run=RUN, failed=[], left_out=["case5+hub: plain does not model hub_radius"])
    doc = Document("t")
    outside.write(doc, PLANS["quick"], outside.WithOutside(outside=outside.Outside(("modal", "plain"), df)))
    assert "**Left out** (an arm of your own that a solver does not model): case5+hub: plain does not model " \
           "hub_radius." in text(doc)
    df.attrs.update(left_out=[])
    doc = Document("t")
    outside.write(doc, PLANS["quick"], outside.WithOutside(outside=outside.Outside(("modal", "plain"), df)))
    assert "Left out" not in text(doc)


def test_the_full_section_writes_the_exact_models_table_and_its_verdict():
    doc = Document("t")
    section.write(doc, PLANS["full"], Results(own_arm=OwnArmResults(_effects(), {}, _gaps(0.01, 0.05))))
    tables = {b[1]: b[2] for b in doc.blocks if b[0] == "table"}
    assert set(tables) == {"own_arm", "own_arm_exact"}
    assert list(tables["own_arm_exact"].variant.unique()) == ["the paper's arm", "hub radius 0.5 m"]
    assert "widens the gap" in text(doc) and "Not run" not in text(doc)
