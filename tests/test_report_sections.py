"""The report's sections, each fed fabricated results: every sentence that states a verdict, a
bound or a trend says what the numbers beside it say, and the other thing when they say otherwise.
No solver runs: the tables are made here, small."""

import doctest
import math
from dataclasses import replace

import numpy as np
import pandas as pd

from flexarm.arm import RunSpec
from flexarm.arm.response import Response
from flexarm.arm.run import SMALL_DEFLECTION
from flexarm.compare.cache import Cache
from flexarm.compare.document import Document
from flexarm.compare.report import PLANS, Results
from flexarm.compare.report import agreement, convergence, exact, figures, header, limits
from flexarm.compare.report.stages import ExactResults, Stages, Timing, cheapest, cost, model_warnings
from flexarm.compare.sweep import sweep

QUICK = PLANS["quick"]


def text(doc):
    """Every paragraph of a document, as one string."""
    return " ".join(block[1] for block in doc.blocks if block[0] == "text")


def written(section, results, plan=QUICK):
    doc = Document("test")
    section.write(doc, plan, results)
    return text(doc)


# -- section 2: agreement ----------------------------------------------------------------------

def _agreement(tips, limits=0.001, measured=None):
    rows = []
    limits = np.broadcast_to(limits, len(tips))
    measured = limits / 1.5 if measured is None else np.broadcast_to(measured, len(tips))
    for i, (tip, limit, m) in enumerate(zip(tips, limits, measured)):
        rows.append(dict(case="case5", ramp=None, formulation=("paper", "consistent")[i % 2], moving="mass",
                         start="straight", tip=tip, free=tip, v_rel=tip, w_rel=tip, measured=m, limit=limit,
                         ok=None if math.isnan(limit) else bool(tip <= limit)))
    df = pd.DataFrame(rows)
    df.attrs.update(run=dict(n_modes=10, n_elements=32, dt=0.002, integrator="newmark"))
    return df


def test_agreement_says_neither_slipped_only_when_every_variant_is_within():
    within = written(agreement, Results(agreement=_agreement([1e-4, 2e-4])))
    assert "2 of 2 variants are within their thresholds.**" in within and "neither transcription slipped" in within
    past = written(agreement, Results(agreement=_agreement([1e-4, 5e-3])))
    assert "1 of 2 variants are within their thresholds, 1 past them" in past
    assert "neither transcription slipped" not in past
    assert "Past its threshold: case5 consistent mass straight (0.5 % > 0.1 %)" in past
    none = written(agreement, Results(agreement=_agreement([1e-4, 2e-4], limits=math.nan)))
    assert "neither transcription slipped" not in none and "measured here, not checked" in none


def test_agreement_states_the_limits_margin_it_reads():
    assert "each limit is 1.5 times the error measured" in written(agreement, Results(agreement=_agreement([1e-4])))
    wider = _agreement([1e-4, 1e-4], limits=[0.001, 0.002], measured=[0.001 / 1.5, 0.001])
    assert "each limit is 1.5 to 2 times the error measured" in written(agreement, Results(agreement=wider))
    unchecked = written(agreement, Results(agreement=_agreement([1e-4], limits=math.nan)))
    assert "times the error measured" not in unchecked


# -- section 3: convergence --------------------------------------------------------------------

def _defaults(exact_tip=0.1):
    rows = [dict(case="case5", solver="modal", resolution=8, dt=1.25e-4, tip=0.0045, seconds=1.0,
                 reference_correction=0.004),
            dict(case="case3", solver="fem", resolution=32, dt=1.25e-4, tip=0.005, seconds=2.0,
                 reference_correction=0.004)]
    if exact_tip is not None:
        rows.append(dict(case="case3", solver="exudyn", resolution=16, dt=1.25e-4, tip=exact_tip, seconds=17.0,
                         reference_correction=0.004))
    return pd.DataFrame(rows)


def _summary(dt_orders=(1.2,), two_orders=(2.0,)):
    rows = [dict(case="case5", ramp=None, study="dt", finest=1e-3, finest_error=0.01, order=o, floor_at=math.nan,
                 reference_error=1e-3, dt_sensitivity=0.0) for o in dt_orders]
    rows += [dict(case="case5", ramp=None, study="dt-2-modes", finest=1e-3, finest_error=0.01, order=o,
                  floor_at=math.nan, reference_error=1e-3, dt_sensitivity=0.0) for o in two_orders]
    return pd.DataFrame(rows)


def test_the_defaults_headline_is_the_linear_solvers_and_the_exact_gap_apart():
    words = convergence.defaults_text(_defaults(exact_tip=0.1), _summary())
    headline, rest = words.split(" The exact model's", 1)
    assert "at most 0.5 % (case3, fem)" in headline and "10 %" not in headline
    assert "modal 8 modes, FEM 32 elements, dt = 0.000125 s, Newmark" in headline
    assert "16 elements" in rest and "generalized-alpha" in rest and "at most 10 % (case3)" in rest
    alone = convergence.defaults_text(_defaults(exact_tip=None), _summary())
    assert "exact model" not in alone and "at most 0.5 % (case3, fem)" in alone


def test_the_reference_is_called_pre_asymptotic_only_where_the_time_step_study_is():
    assert "pre-asymptotic" in convergence.defaults_text(_defaults(), _summary(dt_orders=(1.2,)))
    assert "pre-asymptotic" not in convergence.defaults_text(_defaults(), _summary(dt_orders=(2.0,)))


def test_the_time_step_text_names_the_mode_counts_it_ran_and_follows_the_orders():
    shows = convergence.convergence_text(_summary((1.2,), (2.0,)), "10 modes")
    assert "With 2 modes the time step shows Newmark's order 2" in shows and "with 10 modes it is 1.2" in shows
    both = convergence.convergence_text(_summary((1.95,), (2.0,)), "10 modes")
    assert "shows Newmark's order 2" not in both and "both near Newmark's 2" in both and "with 10:" in both
    coarse = convergence.convergence_text(_summary((1.2,), (1.3,)), "8 modes")
    assert "too coarse to show Newmark's asymptotic order 2" in coarse


def test_the_cheapest_setting_is_chosen_by_cost_not_by_a_compile_polluted_wall_time():
    reference = RunSpec("case5", "modal", n_modes=12, dt=5e-4)
    tried = pd.DataFrame(dict(n_modes=[4, 4, 8], dt=[2e-3, 1e-3, 1e-3], tip=[0.005, 0.004, 0.0005],
                              seconds=[52.0, 1.0, 1.5]))          # the first run paid the compile
    best = cheapest(tried, reference)
    assert list(best.tolerance) == [1e-2, 1e-3]
    assert (best.n_modes[0], best.dt[0]) == (4, 2e-3) and best.seconds[0] == 52.0
    assert (best.n_modes[1], best.dt[1]) == (8, 1e-3)
    assert cost(replace(reference, n_modes=4, dt=2e-3)) < cost(replace(reference, n_modes=4, dt=1e-3))
    none = cheapest(tried.assign(tip=1.0), reference)
    assert none.n_modes.isna().all()
    assert "not by the measured wall time" in convergence.settings_text(QUICK, reference)


# -- section 1: the figures --------------------------------------------------------------------

def test_the_figures_runs_are_called_converged_only_where_section_3_measured_them():
    coarse = figures.describe(QUICK, _defaults())
    assert "converged" not in coarse and "coarser than flexarm's defaults" in coarse
    assert "its central difference at dt = 0.001 s with 5 modes" in coarse
    assert "modal (8 modes) and FEM (32 elements) at dt = 0.001 s, Newmark" in coarse
    at_defaults = replace(QUICK, figure_dt=1.25e-4)
    checked = _defaults().assign(case="case5")
    assert "within 0.5 % of converged on case5" in figures.describe(at_defaults, checked)
    unchecked = figures.describe(at_defaults, _defaults().assign(case="case1"))
    assert "converged" not in unchecked and "does not check them" in unchecked


def test_the_figure_text_does_not_call_the_printed_fem_converged():
    rows = []
    for column, error in (("printed", 0.01), ("consistent", 0.0009)):
        rows.append(dict(figure=6, case="case5", moving="mass", column=column, modal_peak_v=0.1, fem_peak_v=0.1,
                         modal_peak_w=0.2, fem_peak_w=0.2 if column == "printed" else 0.25, modal_vs_fem=error))
    words = figures.figure_text(pd.DataFrame(rows))
    assert "1 % from the FEM of the same equations" in words and "converged" not in words


# -- the header --------------------------------------------------------------------------------

def test_the_quick_header_names_the_cases_each_section_ran():
    spec = RunSpec("case5", "modal")
    results = Results(figures={spec: None}, agreement=pd.DataFrame(dict(case=["case5"])),
                      convergence={("case5", None, "dt"): None}, errata=pd.DataFrame(dict(case=["case5"])),
                      exact=ExactResults(smooth=pd.DataFrame(dict(case=["case5"])), mesh=None, dt=None))
    words = header.coverage(results)
    assert words.startswith("case5 in sections 1-4 and 6, case1, case2, case3, case4a") and words.endswith(" in section 5")
    assert "case 5 only" not in words
    assert header.coverage(Results(figures={spec: None}, agreement=pd.DataFrame(dict(case=["case1"])),
                                   convergence={}, errata=pd.DataFrame(dict(case=["case5"])))).startswith(
        "case5 in sections 1 and 4, case1 in section 2")


# -- section 6: the exact model ----------------------------------------------------------------

def _gaps(modal=(0.001, 0.002), fem=(0.001, 0.002)):
    rows = []
    for solver, tips in (("modal", modal), ("fem", fem)):
        for weight, tip in zip((False, True), tips):
            rows.append(dict(case="case5", beam_weight=weight, solver=solver, tip=tip, v_rel=tip, w_rel=tip / 2,
                             v_peak=0.1, w_peak=0.1, exact_ms=0.25, linear_ms=0.02))
    return pd.DataFrame(rows)


def test_the_gap_is_called_the_models_only_where_modal_and_fem_agree_on_it():
    same = exact.gaps_text(_gaps())
    assert "the gap is the model's, not a discretization's" in same
    apart = exact.gaps_text(_gaps(fem=(0.0015, 0.003)))
    assert "the gap is the model's" not in apart and "part of the gap is a discretization's" in apart


def test_the_weights_effect_is_stated_from_the_gaps():
    more = exact.gaps_text(_gaps())
    assert "2 times as large" in more and "describe the sagged arm less well than the weightless one (largest primary measure 0.2 % against 0.1 %)" in more
    less = exact.gaps_text(_gaps(modal=(0.002, 0.001), fem=(0.002, 0.001)))
    assert "less well" not in less and "as well as or better than the weightless one" in less


def test_the_exact_section_names_the_case_of_its_own_convergence():
    def study(name, values, reference):
        df = pd.DataFrame({name: values, "tip": [1e-3, 2.5e-4]})
        df.attrs.update(reference=f"RunSpec(case5, {name}={reference!r})", reference_error=1e-5)
        return df
    r = ExactResults(smooth=_gaps(), mesh=study("n_elements", [2, 4], 8), dt=study("dt", [4e-3, 2e-3], 1e-3))
    words = written(exact, Results(exact=r))
    assert "(measured on case5 only)" in words and "case 5 only" not in words
    assert "at this section's settings" in words and "converged settings" not in words
    assert "Every gap above is more than ten times larger" in words
    assert "Not run" in written(exact, Results(exact=None))


# -- section 7: the limits ---------------------------------------------------------------------

def _impact(paper_peak, consistent_peak=0.1):
    rows = [dict(case="case5", ramp=None, start="straight", formulation=f, switch="all", peak_tip=p)
            for f, p in (("paper", paper_peak), ("consistent", consistent_peak))]
    return pd.DataFrame(rows)


def test_the_small_deflection_line_is_set_against_what_the_printed_equations_reach():
    L = 2.0                                                  # case 5's arm
    within = written(limits, Results(errata=_impact(0.1 * L), exact=None), QUICK)
    assert f"warns past {100 * SMALL_DEFLECTION:g} % of L" in within and "just above" not in within
    assert "the paper's printed equations reach 0.1 L here at most (case5), within it" in within
    assert "Every variant stays within it" in within
    past = written(limits, Results(errata=_impact(0.38 * L), exact=None), QUICK)
    assert "reach 0.38 L here at most (case5), past it" in past and "1 of 2 variants leave that range" in past


def test_the_rate_steps_comparison_reads_its_ramps_and_its_ratio():
    rows = [dict(case="case1", ramp=r, start="straight", formulation="consistent", peak_tip=p, peak_over_L=p / 2,
                 beyond=False) for r, p in ((None, 0.3), (0.5, 0.1))]
    df = pd.DataFrame(rows)
    words = limits.limits_text(df)
    assert "The rate steps of case1" in words and "with 0.5 s ramps 0.1 m, 3 times less: the impulses" in words
    flat = limits.limits_text(df.assign(peak_tip=[0.1, 0.2]))
    assert "the impulses" not in flat and "2 times more" in flat


def _origin(g, m):
    df = pd.DataFrame(dict(factor=["gravity"], value=[1.0], v=[1e-3], w=[1e-3]))
    df.attrs.update(case="case5", exponents={("gravity", "v"): g, ("motion", "v"): m, ("gravity", "w"): g,
                                             ("motion", "w"): m})
    return df


def test_the_orders_introduction_follows_section_6s_fit():
    bilinear = limits.orders_intro(_origin(1.0, 1.05), 16, 1.25e-4)
    assert "grows like g and like the turning" in bilinear
    other = limits.orders_intro(_origin(2.0, 1.0), 16, 1.25e-4)
    assert "grows like g and like the turning" not in other and "g^2.00" in other
    unfitted = limits.orders_intro(None, 8, 1e-3)
    assert "grows like" not in unfitted and "not fitted in this report" in unfitted
    assert "(8 elements, dt = 0.001 s)" in unfitted
    assert "For tip v both are near 1" in exact.origin_text(_origin(1.0, 1.05))
    assert "For tip v both are near 1" not in exact.origin_text(_origin(2.0, 1.0))


def test_the_paper_runs_gaps_are_set_against_the_exact_models_own_error():
    rough = pd.DataFrame(dict(case="case1", solver="modal", order=[1, 2, 3], tip=[0.05, 0.01, 0.004]))
    assert "within the exact model's own time error" in limits.own_error_text(rough, 0.005)
    assert "still larger than its own error" in limits.own_error_text(rough, 0.001)


# -- the model's warnings, cold or warm --------------------------------------------------------

def _deflected(spec, tip):
    t = np.linspace(0.0, spec.case.t_end, 5)
    return Response(t, np.full(5, tip), np.zeros(5), np.zeros(5), np.zeros(5), params=spec, wall_time=0.1)


def test_the_model_warnings_come_from_the_runs_themselves():
    spec, fine = RunSpec("case5", "modal", n_modes=2, dt=0.01), RunSpec("case5", "modal", n_modes=3, dt=0.01)
    warned = model_warnings({spec: _deflected(spec, 0.9), fine: _deflected(fine, 0.01)})
    assert len(warned) == 1 and warned[0].startswith("case5 (modal 2, consistent, dt = 0.01 s): the tip deflects")


def test_a_stage_served_from_the_cache_still_knows_its_runs_and_their_warnings(tmp_path):
    """A warm stage (every run read from the cache, none computed) holds the runs its studies
    read, so that their warnings are the same as when they were computed."""
    spec = RunSpec("case5", "modal", n_modes=2, dt=0.01)
    cache = Cache(tmp_path)
    cache.put(_deflected(spec, 0.9))
    warm = Cache(tmp_path)
    stage = Stages(warm, progress=False)
    stage("warm", lambda **options: sweep([spec], **options))
    assert warm.stores == 0 and set(stage.runs) == {spec}
    assert len(model_warnings(stage.runs)) == 1
    assert "model_warnings" in _limits_tables(Results(errata=_impact(0.2), exact=None,
                                                      warned=model_warnings(stage.runs)))
    assert "model_warnings" not in _limits_tables(Results(errata=_impact(0.2), exact=None))


def _limits_tables(results):
    doc = Document("test")
    limits.write(doc, QUICK, results)
    return [block[1] for block in doc.blocks if block[0] == "table"]


def test_every_section_is_written_by_its_own_module_in_reading_order():
    from flexarm.compare import report
    assert [s.__name__.rsplit(".", 1)[1] for s in report.SECTIONS] == [
        "header", "figures", "agreement", "convergence", "errata", "findings", "exact", "limits", "residual", "outside",
        "own_arm"]


def test_the_full_plans_exact_sections_read_every_study_by_name():
    """Sections 6 and 7 of the full plan, with the paper's own runs, the origin fit and the
    orders on both: each table is read by its name, whatever the plan leaves out."""
    full = PLANS["full"]
    n, dt = full.exact["settings"]["n_elements"], full.exact["settings"]["dt"]

    def study(name, values, reference):
        df = pd.DataFrame({name: values, "tip": np.geomspace(1e-3, 1e-5, len(values))})
        df.attrs.update(reference=f"RunSpec(case5, {name}={reference!r})", reference_error=1e-6)
        return df

    rough = pd.DataFrame(dict(case=["case1", "yau-fung"], start="straight", solver="modal", tip=[0.05, 0.02],
                              v_rel=0.05, w_rel=0.01, v_peak=0.1, w_peak=0.1, exact_error=[0.002, 0.001]))
    orders = pd.DataFrame([dict(case="case5", beam_weight=True, gravity=1.0, solver=s, order=k, v_rel=0.01 / 4 ** k,
                                w_rel=0.001, tip=0.01 / 4 ** k, linear_ms=0.02 * k) for s in ("modal", "fem")
                           for k in (1, 2, 3)])
    rough_orders = pd.DataFrame([dict(case=c, solver="modal", order=k, tip=0.05 / 3 ** k, peak_tip=0.2 + 0.01 * k)
                                 for c in ("case1", "case4a") for k in (1, 2, 3)])
    r = ExactResults(smooth=_gaps(), mesh=study("n_elements", list(full.exact["mesh"][:-1]), full.exact["mesh"][-1]),
                     dt=study("dt", list(full.exact["dts"][:-1]), full.exact["dts"][-1]), rough=rough,
                     origin=_origin(2.0, 1.0), orders=orders, rough_orders=rough_orders)
    six = written(exact, Results(exact=r), full)
    assert f"{n} of them" in six and f"dt = {dt:g} s" in six and "2 % to 5 % of the exact peak away" in six
    assert "The gap grows like g squared" in six and "halving its dt changes it by up to 0.2 %" in six
    seven = written(limits, Results(errata=_impact(0.1), exact=r), full)
    assert "g^2.00" in seven and "grows like g and like the turning" not in seven
    assert "case4a, case4b and case4c have none" in seven
    assert "moves these runs by up to 0.2 % (section 6), so at order 3 the gaps (at most 0.19 %) are within" in seven


def test_the_packages_docstring_example_runs():
    from flexarm.compare import report
    result = doctest.testmod(report, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def test_the_header_names_the_run_cache_only_where_there_is_one():
    spec = RunSpec("case5", "modal")
    results = Results(figures={spec: None}, agreement=pd.DataFrame(dict(case=["case5"])), convergence={},
                      errata=pd.DataFrame(dict(case=["case5"])), timing=Timing(3, 1.0, {"figures": 1.0}, "/cache"))
    assert "the rest read from the run cache `/cache`" in written(header, results)
    uncached = written(header, replace(results, timing=Timing(3, 1.0, {"figures": 1.0}, None)))
    assert "run cache `" not in uncached and "3 runs computed, none kept (no run cache)" in uncached


def test_the_later_stages_kernels_are_compiled_ahead_by_one_short_run_each(monkeypatch):
    """compile_ahead's process runs, for each kernel key a later stage takes and the first does not,
    the costliest run of that stage cut to AHEAD_STEPS steps, once; none of a solver without a
    flexarm time loop."""
    import flexarm
    from flexarm.compare.report import stages
    from flexarm.compare.sweep import kernel_key
    ran = []
    monkeypatch.setattr(flexarm, "run", ran.append)
    monkeypatch.setattr(stages.os, "nice", lambda increment: None)
    monkeypatch.setattr(stages.signal, "signal", lambda *args: None)               # pytest's Ctrl-C stays
    first = RunSpec("case5", "modal", n_modes=4, dt=0.01)
    fem, finer = RunSpec("case5", "fem", n_elements=8, dt=0.01), RunSpec("case5", "fem", n_elements=16, dt=0.002)
    third = RunSpec("case5", "modal", n_modes=4, dt=0.01, order=3)
    exact = RunSpec("case5", "exudyn", n_elements=4, dt=0.01)
    study = lambda *specs: (lambda **options: sweep(list(specs), **options))
    stages._compile_ahead({"a": {"x": study(first)}, "b": {"y": study(fem, finer), "z": study(third, first)},
                           "c": {"w": study(exact, finer, third)}})
    assert sorted(kernel_key(s) for s in ran) == [("fem", "newmark", False), ("modal", "newmark", True)]
    assert [s.n_elements for s in ran if s.solver == "fem"] == [16]               # the costliest of its key
    assert all(math.isclose(s.case.t_end, stages.AHEAD_STEPS * s.dt) for s in ran)
    assert stages.compile_ahead({}, workers=1) is None
