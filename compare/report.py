"""``flexarm reproduce``: the paper's runs redone and cross-checked, as one report folder.

The report runs in stages (the paper's figures, modal vs FEM agreement, convergence, the
errata, the paper's findings, the model's limits). Each stage first collects the runs of all
its studies (:func:`~flexarm.compare.sweep.planned`) and sweeps them at once, longest first,
with one progress bar; its studies then read them from the cache. An interrupted report,
rerun, resumes from the runs already cached; a second run is served from the cache whole.

    >>> from flexarm.compare import report
    >>> sorted(report.PLANS)
    ['full', 'quick']
"""

import math
import os
import platform
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from importlib import metadata

import numpy as np
import pandas as pd

from .. import __version__
from ..arm import cases
from ..arm.errors import ModelWarning
from ..arm.formulation import SWITCHES
from ..arm.run import SMALL_DEFLECTION
from ..arm.spec import DEFAULT_DT, SOLVERS, RunSpec
from . import agreement, errata, exact, measures, plots, studies
from .cache import Cache
from .document import Document, cell
from .sweep import _cache, planned, sweep

#: The paper's own run, as printed: its formulation, its central difference at dt = 1e-3 s, 5 modes.
PRINTED = dict(solver="modal", formulation="paper", integrator="central-difference", n_modes=5, dt=1e-3)
#: The paper's figures of responses: number, (case, moving) drawn, what they show.
FIGURES = {
    3: ([("yau-fung", "mass")], "the Yau-Fung validation: non-dimensional deflection u = v/L"),
    4: ([("case1", "mass"), ("case2", "mass"), ("case3", "mass")], "cases 1-3: rotation in one plane, the other, both"),
    5: ([("case4a", "mass"), ("case4b", "mass"), ("case4c", "mass")], "case 4: constant azimuth rate, theta = 0, pi/8, pi/4"),
    6: ([("case5", "mass"), ("case5", "load")], "case 5: moving mass vs moving load"),
}
#: The paper's cases (1 to 5: every registered case but the Yau-Fung validation), each with its
#: rate steps; and case 3, which combines the rotations of cases 1 and 2, also with 0.5 s ramps
#: in place of its rate steps. Measured on all six cases with rate steps, their ramped variants
#: behave alike (observed orders within 0.5 of case 3's, errors within a factor of 2), and the
#: five others would take the report past five minutes.
CONVERGENCE = tuple((name, None) for name in cases.names() if name != "yau-fung") + (("case3", 0.5),)
LIBRARIES = ("numpy", "scipy", "scikit-fem", "meshio", "matplotlib", "pandas", "tqdm", "numba", "exudyn")


@dataclass(frozen=True)
class Plan:
    """What a report runs.

    Attributes
    ----------
    name : str
    figures : tuple of int
        The paper's figures of responses redone (:data:`FIGURES`).
    figure_dt : float
        dt (s) of the converged runs drawn beside the printed ones (modal and FEM at their
        default resolutions, Newmark).
    agreement : dict
        Keywords of :func:`~flexarm.compare.agreement.variants`.
    convergence : tuple of (case, ramp)
        The cases of the mode, mesh and time-step studies (:data:`CONVERGENCE`: every case of
        the paper, 1 to 5, with its rate steps, and case 3 also with 0.5 s ramps).
    modes, mesh, dts : tuple
        The studies' values (mode and mesh studies at ``study_dt``; the time-step study with
        the default modes and with 2, whose highest frequency the steps resolve, so that
        Newmark's asymptotic order shows). The mesh study stops at 64 elements, against 128:
        run to 128 against 256, on every case the step from 128 to 256 elements either no
        longer fell (the round-off of 256 elements, docs/fem.md) or was dominated by the time
        error left at matched dt (halving dt changed it by 40 % or more).
    settings_modes, settings_dts : tuple
        The (n_modes, dt) tried for the cheapest settings of each accuracy, on every case of
        ``convergence``. No 12 modes: tried on every case 1-5, they were never the cheapest for
        1 % (4 or 6 modes were), and 0.1 % they reached only where 8 modes did too.
    defaults : tuple of str or None
        Cases whose default runs are checked against a converged reference (None: every one).
    reference_modes, reference_dt : int, float
        That reference: Richardson's extrapolation of modal runs at 2 dt and dt.
    errata : dict
        Keywords of :func:`~flexarm.compare.errata.impact`.
    exact : dict
        The geometrically exact model's section (run only where Exudyn is installed): ``smooth``
        (case, ramp) variants for :func:`~flexarm.compare.exact.gaps`, ``rough`` the paper's cases
        as it runs them, ``origin`` (case, ramp) for :func:`~flexarm.compare.exact.origin`,
        ``settings`` (the exact model's n_elements and dt), and its own convergence on case 5:
        ``mesh`` (elements, coarse to the reference) at ``mesh_dt`` and ``dts`` (to the
        reference); ``orders``, the orders study of section 7 (:func:`~flexarm.compare.exact.orders`):
        its (case, ramp) ``cases`` with the arm ``weights``, ``gravities``, ``orders``, the exact
        model's ``settings``, ``fem`` (the (case, ramp) the FEM runs, weighted at g x1 only; None:
        every variant) and ``no_exact`` (the paper's cases whose orders are run without an exact
        run, peaks only), or None.
    findings : dict
        The discretization of the paper's findings' runs (keywords of RunSpec; default
        :data:`~flexarm.compare.errata.RUN`).
    """

    name: str
    figures: tuple = tuple(FIGURES)
    figure_dt: float = DEFAULT_DT
    agreement: dict = field(default_factory=dict)
    convergence: tuple = CONVERGENCE
    study_dt: float = 1e-3
    modes: tuple = (1, 2, 3, 4, 6, 8, 12, 16)
    mode_reference: int = 24
    mesh: tuple = (2, 4, 8, 16, 32, 64)
    mesh_reference: int = 128
    dts: tuple = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4)
    settings_modes: tuple = (4, 6, 8)
    settings_dts: tuple = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
    defaults: tuple | None = None
    reference_modes: int = 16
    reference_dt: float = 1.25e-4
    errata: dict = field(default_factory=dict)
    findings: dict = field(default_factory=lambda: dict(errata.RUN))
    exact: dict = field(default_factory=lambda: dict(smooth=exact.SMOOTH, rough=exact.ROUGH, origin=("case5", None),
                                                     settings=exact.EXACT, linear=exact.LINEAR, mesh=(4, 8, 16),
                                                     mesh_dt=exact.EXACT["dt"], dts=(1e-3, 5e-4, 2.5e-4, 1.25e-4),
                                                     orders=dict(cases=exact.ORDER_CASES, weights=(False, True),
                                                                 gravities=(1.0, 2.0), orders=(1, 2, 3),
                                                                 settings=exact.ORDER_EXACT, fem=None,
                                                                 no_exact=("case4a", "case4b", "case4c"))))


PLANS = {
    "full": Plan("full"),
    "quick": Plan("quick", figures=(6,), figure_dt=1e-3, agreement=dict(names=["case5"], starts=("straight",)),
                  convergence=(("case5", None),), study_dt=2e-3, modes=(2, 4, 8), mode_reference=16,
                  mesh=(4, 8, 16), mesh_reference=32, dts=(4e-3, 2e-3, 1e-3), settings_modes=(4, 8),
                  settings_dts=(2e-3, 1e-3), defaults=("case5",), reference_modes=12, reference_dt=5e-4,
                  errata=dict(names=["case5"], starts=("straight",)), findings=dict(errata.RUN, n_modes=5, dt=2e-3),
                  exact=dict(smooth=(("case5", None),), rough=(), origin=None, settings=dict(n_elements=8, dt=1e-3),
                             linear={"modal": dict(n_modes=8, dt=1e-3), "fem": dict(n_elements=16, dt=1e-3)},
                             mesh=(2, 4, 8), mesh_dt=2e-3, dts=(4e-3, 2e-3, 1e-3),
                             orders=dict(cases=(("case5", None),), weights=(True,), gravities=(1.0,), orders=(1, 2, 3),
                                         settings=dict(n_elements=8, dt=1e-3), fem=(("case5", None),), no_exact=()))),
}


def _cost(spec):
    """A rough relative cost of a run, to start the longest first: per step about the compiled
    linear step's, the exact model's 6-10 times the modal one's, and at orders 2 and 3 (measured,
    benchmarks/bench_orders.py) 3-10 times (modal) and 13-24 times (FEM) the linear one's."""
    steps = spec.case.t_end / spec.dt
    if spec.solver == "exudyn":
        return steps * 10.0 * spec.n_elements / 16
    order = spec.order - 1
    if spec.solver == "modal":
        return steps * (1.0 + (spec.n_modes / 8) ** 2) * (1.0 + 4.0 * order)
    return steps * (1.0 + spec.n_elements / 16) * (1.0 + 11.0 * order)


class _Held(Cache):
    """A cache that holds a stage's runs in memory in front of the disk cache ``store``: the
    stage's studies read them back without touching the disk (a Cache, so that ``sweep``
    takes it as one; it has no folder of its own)."""

    def __init__(self, store, responses):
        self.store, self.held = store, dict(responses)
        self.root = store.root

    def get(self, spec):
        r = self.held.get(spec)
        return r if r is not None else self.store.get(spec)

    def put(self, response):
        self.held[response.params] = response
        return self.store.put(response)


class _Stages:
    """Runs each stage's studies (callables taking sweep options) with one sweep per stage."""

    def __init__(self, cache, executor=None, workers=None, progress=True):
        self.cache, self.times = cache, {}
        self.options = dict(cache=cache, executor=executor, workers=workers)
        self.progress = progress

    def __call__(self, name, *studies):
        start = time.perf_counter()
        quiet = dict(self.options, progress=False)
        specs = sorted(set(s for study in studies for s in planned(partial(study, **quiet))), key=_cost, reverse=True)
        held = _Held(self.cache, zip(specs, sweep(specs, desc=name, progress=self.progress, **self.options)))
        out = [study(**dict(quiet, cache=held)) for study in studies]
        self.times[name] = time.perf_counter() - start
        return out


def _figure_runs(plan, number):
    """Per (case, moving) of the figure: the printed modal run and the paper FEM run, the
    consistent modal and FEM runs (specs)."""
    out = []
    for name, moving in FIGURES[number][0]:
        converged = dict(moving=moving, dt=plan.figure_dt)
        out.append(((name, moving), [RunSpec(name, moving=moving, **PRINTED),
                                     RunSpec(name, "fem", formulation="paper", **converged),
                                     RunSpec(name, "modal", **converged), RunSpec(name, "fem", **converged)]))
    return out


def _sweep_figures(plan, **options):
    specs = [s for n in plan.figures for _, runs in _figure_runs(plan, n) for s in runs]
    return dict(zip(specs, sweep(specs, **options)))


def _section_figures(doc, plan, runs):
    from ..modal import stability
    doc.heading("1. The paper's runs, redone")
    doc.text("Each figure is drawn twice. Left, **as printed**: the paper's own run (formulation `paper`, its "
             "central difference at dt = 1e-3 s with 5 modes, exactly as printed) and the FEM solving the same "
             f"printed equations converged (32 elements, Newmark, dt = {plan.figure_dt:g} s). Right, **consistent**: "
             f"the equations derived afresh, modal (8 modes) and FEM (32 elements) at dt = {plan.figure_dt:g} s, "
             "Newmark" + (" (flexarm's defaults: section 3 measures how close they are to converged)"
                          if plan.figure_dt == DEFAULT_DT else " (coarser than flexarm's defaults)")
             + ". Modal lines are thin and dark, FEM lines thick and light: where they coincide, the two methods "
             "agree.")
    critical = stability.critical_dt()
    dt = np.linspace(1e-4, 0.04, 400)
    doc.heading("Fig. 2: stability of the paper's central difference", 3)
    doc.figure("fig2_spectral_radius", plots.spectral_radius(dt, stability.spectral_radius(dt), critical),
               "Spectral radius of the amplification matrix against dt, the paper's single-DOF example", ("svg",))
    doc.text(f"The spectral radius first exceeds 1 at dt = {critical:.5f} s; the paper gives 0.0283 s. "
             "The amplification matrix is one step of the scheme applied to unit states, not the printed Eq. 44.")
    for number in plan.figures:
        groups = [(key, [runs[s] for s in specs]) for key, specs in _figure_runs(plan, number)]
        rows = []
        for (name, moving), (printed, paper_fem, modal, fem) in groups:
            for column, (m, f) in (("printed", (printed, paper_fem)), ("consistent", (modal, fem))):
                pm, pf = measures.peaks(m), measures.peaks(f)
                rows.append(dict(figure=number, case=name, moving=moving, column=column,
                                 modal_peak_v=pm["peak_v"], fem_peak_v=pf["peak_v"], modal_peak_w=pm["peak_w"],
                                 fem_peak_w=pf["peak_w"], modal_vs_fem=measures.errors(m, f)["tip"]))
        doc.heading(f"Fig. {number}: {FIGURES[number][1]}", 3)
        doc.figure(f"fig{number}", plots.paper_figure(groups, f"Fig. {number}: {FIGURES[number][1]}"),
                   f"Paper Fig. {number} redone: as printed (left) and consistent (right), modal and FEM", ("svg",))
        table = pd.DataFrame(rows)
        doc.table(f"fig{number}_peaks", table)
        doc.text(_figure_text(table))


def _figure_text(table):
    printed, consistent = table[table.column == "printed"], table[table.column == "consistent"]
    worst_p, worst_c = printed.loc[printed.modal_vs_fem.idxmax()], consistent.loc[consistent.modal_vs_fem.idxmax()]
    change = []
    for (p, c) in zip(printed.itertuples(), consistent.itertuples()):
        for comp in "vw":
            a, b = getattr(p, f"fem_peak_{comp}"), getattr(c, f"fem_peak_{comp}")
            if b > 0:
                change.append((abs(a / b - 1.0), f"{p.case}{' load' if p.moving == 'load' else ''} tip {comp}", a / b))
    big = max(change)
    return (f"As printed, the paper's own run is {100 * worst_p.modal_vs_fem:.3g} % from the converged FEM of the "
            f"same equations at worst ({worst_p.case}; primary measure, the tip deflection vector). In the "
            f"consistent formulation the two methods agree to {100 * worst_c.modal_vs_fem:.2g} % at worst "
            f"({worst_c.case}). The printed equations' peak deflections differ most from the consistent ones in "
            f"the {big[1]}: {big[2]:.3g} times the consistent peak (FEM, both).")


def _name(row):
    """A study's case as text, with ' ramped' if it has a ramp."""
    return _label(row.case, row.ramp)


def _label(case, ramp):
    return f"{case}{'' if ramp is None or ramp != ramp else ' ramped'}"


def _studied(convergence):
    """The convergence studies' cases in words: 'case1 and case3, with their rate steps; case5 (no
    rate step); case3 also with 0.5 s ramps'."""
    words = lambda v: v[0] if len(v) == 1 else ", ".join(v[:-1]) + " and " + v[-1]
    sharp = [n for n, r in convergence if r is None]
    steps = [n for n in sharp if cases.get(n).motion.rate_steps]
    smooth = [n for n in sharp if n not in steps]
    ramped = {}
    for n, r in convergence:
        if r is not None:
            ramped.setdefault(r, []).append(n)
    parts = [words(steps) + f", with {'their' if len(steps) > 1 else 'its'} rate steps"] if steps else []
    parts += [words(smooth) + f" (no rate step{'s' if len(smooth) > 1 else ''})"] if smooth else []
    parts += [f"{words(names)} {'also ' if set(names) <= set(sharp) else ''}with {r:g} s ramps"
              for r, names in ramped.items()]
    return "; ".join(parts)


def _variants(df, keys=("case", "formulation", "moving", "start", "ramp")):
    """What a table's variants cover, in words: 'case1, case2; paper and consistent; ...'."""
    words = {"case": lambda v: ", ".join(v), "formulation": lambda v: " and ".join(v) + " formulations",
             "moving": lambda v: " and ".join(f"moving {m}" for m in v), "start": lambda v: " and ".join(v) + (" start" if len(v) == 1 else " starts"),
             "ramp": lambda v: "each rate-step case also with ramps of " + ", ".join(f"{r:g} s" for r in v)}
    parts = []
    for key in keys:
        values = [v for v in dict.fromkeys(df[key]) if v is not None and v == v]
        if values:
            parts.append(words[key]([str(v) for v in values] if key != "ramp" else values))
    return "; ".join(parts)


def _section_agreement(doc, df):
    doc.heading("2. Modal vs FEM agreement")
    run = df.attrs["run"]
    checked = df[df.ok.notna()]
    failed = checked[checked.ok == False]                    # noqa: E712
    doc.text(f"The variants ({_variants(df)}): the modal run ({run['n_modes']} modes) against the FEM run ({run['n_elements']} "
             f"elements), both {run['integrator']} at dt = {run['dt']:g} s, the settings of flexarm's agreement "
             f"thresholds (`thresholds.toml`, shared with `flexarm compare --check` and the tests; each limit is "
             f"1.5 times the error measured when it was set). The primary measure `tip` is max |d_modal - d_fem| / "
             f"max |d_fem|, d = (tip v, tip w); `free` is the same over the free vibration after the motion stops.")
    worst = df.loc[df.tip.idxmax()]
    doc.text(f"**{len(checked) - len(failed)} of {len(checked)} variants are within their thresholds"
             + (f", {len(failed)} past them" if len(failed) else "") + f".** The largest difference is "
             f"{100 * worst.tip:.3g} % ({worst.case}, {worst.formulation}, {worst.moving}, {worst.start} start); "
             f"the median is {100 * df.tip.median():.2g} %. Two independent discretizations of the same equations "
             "agree to this level, so neither transcription slipped; the differences are each method's own "
             "truncation at these settings (section 3).")
    doc.table("agreement", df, ["case", "ramp", "formulation", "moving", "start", "tip", "free", "v_rel", "w_rel",
                                "limit", "ok"])


def _convergence_studies(plan):
    """(case, ramp, study, callable) of every convergence study."""
    out = []
    for name, ramp in plan.convergence:
        case = cases.get(name, ramp=ramp)
        out += [(name, ramp, "modes", partial(studies.convergence, RunSpec(case, "modal", dt=plan.study_dt), "modes",
                                               plan.modes, plan.mode_reference)),
                (name, ramp, "mesh", partial(studies.convergence, RunSpec(case, "fem", dt=plan.study_dt), "mesh",
                                              plan.mesh, plan.mesh_reference)),
                (name, ramp, "dt", partial(studies.convergence, RunSpec(case, "modal"), "dt", plan.dts)),
                (name, ramp, "dt-2-modes", partial(studies.convergence, RunSpec(case, "modal", n_modes=2), "dt",
                                                    plan.dts))]
    return out


def _references(plan):
    """Per case of the settings and defaults checks: the two modal runs of its reference."""
    names = cases.names() if plan.defaults is None else plan.defaults
    out = {}
    for name in dict.fromkeys(list(names) + [n for n, _ in plan.convergence]):
        scale = min(1.0, cases.get(name).t_end / 10.0)
        fine = RunSpec(name, "modal", n_modes=plan.reference_modes, dt=plan.reference_dt * scale)
        out[name] = (replace(fine, dt=2 * fine.dt), fine)
    return out


def _section_convergence(doc, plan, results, defaults):
    doc.heading("3. Convergence")
    doc.text(f"Mode count and mesh at dt = {plan.study_dt:g} s (Newmark): every error is against a reference run "
             "at the same dt, so the time error, which both share, cancels; each study also reruns its finest "
             "value and its reference at dt/2 and reports how much that changes the finest error (`dt_sensitivity`). "
             "The time-step study runs the default 8 modes. `order` is observed from successive differences; the "
             "reference's own error is estimated by Richardson's extrapolation from the last observed order. "
             f"Each study runs on {_studied(plan.convergence)}; one figure per study draws the primary "
             "measure of every case, and each case's table follows it.")
    rows = []
    for study, what in STUDY_NAMES.items():
        done = [(name, ramp, df) for (name, ramp, kind, _), df in results if kind == study]
        if not done:
            continue
        values = done[0][2].columns[0]
        reference = (f"{plan.mesh_reference}" if study == "mesh" else f"{plan.mode_reference}" if study == "modes"
                     else f"{min(plan.dts) / 2:g} s")
        where = "every case studied" if len(done) > 1 else done[0][0]
        dashed = "; dashed: with ramps" if any(r is not None for _, r, _ in done) else ""
        doc.heading(what[0].upper() + what[1:], 3)
        doc.figure(f"converge_{study}", plots.convergence_set([(_label(n, r), df) for n, r, df in done]),
                   f"{what[0].upper() + what[1:]}: the tip deflection's error against the reference ({values} = "
                   f"{reference}) on {where}{dashed}")
        for name, ramp, df in done:
            label = f"{name}{'' if ramp is None else f' ramp {ramp:g} s'}"
            file = f"converge_{name}{'' if ramp is None else '_ramped'}_{study}"
            doc.heading(f"{label}: {study}", 4)
            doc.table(file, df, [values, "tip", "free", "v_rel", "w_rel", "difference", "order", "seconds"])
            order, floor = _asymptotic(df)
            rows.append(dict(case=name, ramp=ramp, study=study, finest=df[values].iloc[-1],
                             finest_error=df["tip"].iloc[-1], order=order, floor_at=floor,
                             reference_error=df.attrs["reference_error"], dt_sensitivity=df.attrs["dt_sensitivity"]))
    summary = pd.DataFrame(rows)
    doc.heading("Summary of the studies", 3)
    doc.table("convergence_summary", summary)
    doc.text(_convergence_text(summary))
    doc.heading("The cheapest settings for 1 % and 0.1 %", 3)
    doc.text(f"Modal runs (Newmark) over a grid of mode counts {', '.join(map(str, plan.settings_modes))} and time "
             f"steps {', '.join(f'{d:g}' for d in plan.settings_dts)} s, each against the converged tip deflection "
             f"(Richardson's extrapolation in dt of {plan.reference_modes} modes at dt = "
             f"{2 * plan.reference_dt:g} s and {plan.reference_dt:g} s); the cheapest by measured wall time that "
             "reaches each tolerance.")
    for name, tried, best in defaults["settings"]:
        doc.table(f"settings_{name}", best.assign(case=name), ["case", "tolerance", "n_modes", "dt", "tip", "seconds"])
        missed = best[best.n_modes.isna()]
        if len(missed):
            doc.text(f"On {name}, no setting of the grid reaches " + " or ".join(f"{100 * t:g} %" for t in
                     missed.tolerance) + f": the best is {100 * tried.tip.min():.2g} %.")
        doc.table(f"settings_{name}_grid", tried.assign(case=name), ["case", "n_modes", "dt", "tip", "seconds"])
    doc.heading("What the defaults give", 3)
    table = defaults["defaults"]
    worst = table.loc[table.tip.idxmax()]
    doc.text(f"A default run (modal {SOLVERS['modal'][1]} modes, FEM {SOLVERS['fem'][1]} elements, dt = "
             f"{DEFAULT_DT:g} s, Newmark) on each case against the same reference: at most "
             f"{100 * worst.tip:.2g} % ({worst.case}, {worst.solver}). `reference_correction` is the size of the "
             f"Richardson correction, up to {100 * table.reference_correction.max():.2g} %: since the time step "
             "is pre-asymptotic with many modes (above), the reference itself is uncertain by about that much, "
             "and so is each figure of this table.")
    doc.table("defaults", table)


#: The order each study should show once in its asymptotic range: cubic Hermite elements
#: (deflections converge at h^4 under smooth loads; the moving point mass is not one) and
#: Newmark (second order); the mode count has no fixed one.
EXPECTED = {"mesh": 4.0, "dt": 2.0, "dt-2-modes": 2.0}
#: What each study varies, for the text.
STUDY_NAMES = {"modes": "mode count (h = 1/n)", "mesh": "mesh", "dt": "time step, 8 modes",
               "dt-2-modes": "time step, 2 modes"}


def _asymptotic(df):
    """A study's order over its asymptotic range, and where that range ends: the median of the
    observed orders of the last three refinements before the finest differences stop falling
    (the value from which they do, or NaN if the finest still falls)."""
    d, orders = df["difference"].to_numpy(), df["order"].to_numpy()
    end = len(d)
    while end > 2 and d[end - 1] >= d[end - 2]:
        end -= 1
    window = orders[max(1, end - 3):end]
    window = window[np.isfinite(window)]
    return float(np.median(window)) if window.size else math.nan, df.iloc[end, 0] if end < len(d) else math.nan


def _span(values, form=".3g"):
    """'1.2 to 2.3', or '1.2' if every value reads the same."""
    low, high = format(min(values), form), format(max(values), form)
    return low if low == high else f"{low} to {high}"


def _convergence_text(summary):
    parts = []
    for study, what in STUDY_NAMES.items():
        s = summary[summary.study == study]
        orders = ", ".join(f"{_name(r)} {r.order:.2g} "
                           f"(error {r.finest_error:.2g})" for r in s.itertuples())
        expected = f" (expected {EXPECTED[study]:g})" if study in EXPECTED else ""
        parts.append(f"{what}: {orders}{expected}")
    text = ("Observed order (the median over the last three refinements before the differences stop "
            "falling), and the finest row's error: " + "; ".join(parts) + ".")
    mesh = summary[summary.study == "mesh"]
    if len(mesh) and mesh.order.max() < 0.9 * EXPECTED["mesh"]:
        text += (f" No mesh study shows the order {EXPECTED['mesh']:g} of cubic Hermite elements under smooth loads "
                 f"(observed {_span(mesh.order, '.2g')}): the moving mass is a point load, "
                 "not a smooth one" + (", and where halving dt changes the finest error much (below), the time "
                                       "error left at matched dt is mixed in" if
                                       (mesh.dt_sensitivity > studies.DT_SENSITIVITY).any() else "") + ".")
    floors = summary[summary.floor_at.notna()]
    if len(floors):
        text += (" The differences stop falling at " + ", ".join(f"{_name(r)} "
                 f"{r.study} {cell(r.floor_at)}" for r in floors.itertuples()) + ": past that the refinement is "
                 "lost in a floor (round-off, or the time error left at matched dt), and the finer rows' orders "
                 "mean nothing.")
    timed = summary[summary.dt_sensitivity > studies.DT_SENSITIVITY]
    if len(timed):
        text += (" In " + ", ".join(f"{_name(r)} {r.study} "
                                    f"({100 * r.dt_sensitivity:.2g} %)" for r in timed.itertuples())
                 + ", halving dt changes the finest error by more than "
                 f"{100 * studies.DT_SENSITIVITY:g} %: there the finest rows measure the time error left over at "
                 "matched dt as much as the refinement.")
    two, eight = summary[summary.study == "dt-2-modes"], summary[summary.study == "dt"]
    if len(two) and len(eight):
        span = lambda s: _span(s.order)
        if two.order.min() > 0.9 * EXPECTED["dt"] > eight.order.max():
            text += (f" With 2 modes the time step shows Newmark's order 2 (observed {span(two)}); with 8 modes it "
                     f"is {span(eight)} down to the finest dt: the higher modes, excited by the motion's breaks, are "
                     "not yet resolved (omega dt is not small), so the 8-mode error is still pre-asymptotic and an "
                     "error bound from the last difference, not from an order, is the honest one.")
        else:
            text += (f" The time step's observed order is {span(two)} with 2 modes and {span(eight)} with 8: "
                     + ("both near Newmark's 2." if min(two.order.min(), eight.order.min()) > 0.9 * EXPECTED["dt"]
                        else "these steps are too coarse to show Newmark's asymptotic order 2, and an error bound "
                        "from the last difference, not from an order, is the honest one."))
    modes = summary[summary.study == "modes"]
    for case, rows in modes.groupby("case"):
        sharp, smooth = rows[rows.ramp.isna()].finest_error, rows[rows.ramp.notna()].finest_error
        if len(sharp) and len(smooth):
            sharp, smooth = sharp.iloc[0], smooth.iloc[0]
            text += (f" On {case}, the finest mode count's error is {sharp:.2g} with the rate steps and {smooth:.2g} "
                     "with 0.5 s ramps: each step of a rate is an impulse that excites every mode, and the "
                     "modal amplitudes it leaves fall only slowly with the mode number.")
    return text


def _defaults_and_settings(plan, references, **options):
    """The converged references, the defaults check and the cheapest-settings grids."""
    names = cases.names() if plan.defaults is None else plan.defaults
    pairs = [s for pair in references.values() for s in pair]
    defaults_runs = [RunSpec(n, solver) for n in names for solver in SOLVERS]
    settings_cases = list(dict.fromkeys(n for n, _ in plan.convergence))
    grids = [replace(references[n][1], n_modes=m, dt=dt) for n in settings_cases
             for m in plan.settings_modes for dt in plan.settings_dts]
    done = sweep(pairs + defaults_runs + grids, **options)          # one sweep: planned as a whole
    runs = dict(zip(pairs, done))
    converged = {n: studies.richardson_reference(runs[c], runs[f]) for n, (c, f) in references.items()}
    rows = []
    for spec, r in zip(defaults_runs, done[len(pairs):]):
        ref = converged[spec.case.name]
        rows.append(dict(case=spec.case.name, solver=spec.solver, resolution=spec.resolution, dt=spec.dt,
                         tip=measures.errors(r, ref)["tip"], seconds=r.wall_time,
                         reference_correction=measures.errors(runs[references[spec.case.name][1]], ref)["tip"]))
    settings = [(name, *studies.settings(converged[name], plan.settings_modes, plan.settings_dts, **options))
                for name in settings_cases]
    return dict(defaults=pd.DataFrame(rows), settings=settings)


def _section_errata(doc, df):
    doc.heading("4. The errata")
    run = df.attrs["run"]
    doc.text(f"Each erratum switch flipped alone from `paper` (towards consistent) and reverted alone from "
             f"`consistent`, on {_variants(df, ('case', 'start', 'ramp'))} (modal, {run['n_modes']} "
             f"modes, dt = {run['dt']:g} s, {run['integrator']}). `d_peak_tip` is the change of the peak tip "
             "deflection |(v, w)| relative to the preset's (+0.1: 10 % larger); `tip` the primary measure of the "
             "whole response against the preset's. `all` is the other preset.")
    doc.figure("errata", plots.errata(df), "Each switch's ratio of the peak tip deflection to its preset's", ("svg",))
    lines = []
    for switch in list(SWITCHES) + ["all"]:
        s = df[df.switch == switch]
        if not len(s):
            continue
        row = s.loc[s.tip.idxmax()]
        where = (f"{row.case}{'' if row.ramp is None or row.ramp != row.ramp else ' ramped'}, {row.start} start, "
                 f"from {row.base}")
        what = SWITCHES.get(switch, "all six at once (the other preset)")
        lines.append(dict(switch=switch, what=what, largest_tip=row.tip, d_peak_tip=row.d_peak_tip, where=where,
                          median_tip=s.tip.median()))
    summary = pd.DataFrame(lines)
    doc.table("errata_summary", summary)
    for r in summary.itertuples():
        if r.largest_tip == 0.0:
            doc.text(f"**{r.switch}** ({r.what}) changes nothing on these variants.")
            continue
        doc.text(f"**{r.switch}** ({r.what}) changes the response by up to {_share(r.largest_tip)} "
                 f"({r.where}; the peak itself {_change(r.d_peak_tip)}), the median over all variants "
                 f"{_share(r.median_tip)}.")
    doc.table("errata_impact", df, ["case", "ramp", "start", "base", "switch", "d_peak_tip", "d_peak_v", "d_peak_w",
                                    "d_free_v", "d_free_w", "tip"])


def _share(x):
    """A fraction of the preset's peak as text: '3.5 % of ...', or from 2 on '12 times ...'."""
    return f"{100 * x:.3g} % of the preset's peak" if x < 2 else f"{x:.3g} times the preset's peak"


def _change(d):
    """A relative change as text: 'by +7.4 %', or from +100 % on '12 times as large'."""
    return f"by {100 * d:+.3g} %" if d < 1 else f"{1 + d:.3g} times as large"


def _section_findings(doc, df):
    doc.heading("5. The paper's findings")
    run = df.attrs["run"]
    holds = df.groupby("formulation")["holds"].agg(["sum", "count"])
    doc.text(f"Each qualitative claim of the paper's section 4.2 and conclusions, checked (never forced) for both "
             f"formulations and both starts (modal, {run['n_modes']} modes, dt = {run['dt']:g} s, "
             f"{run['integrator']}); `values` are the compared quantities in the claimed order (m). "
             + "; ".join(f"{f}: {int(r['sum'])} of {int(r['count'])} hold" for f, r in holds.iterrows()) + ".")
    doc.table("findings", df, ["finding", "formulation", "start", "holds", "values"])


def _section_limits(doc, impact, warned, plan=None, exact_results=None):
    doc.heading("7. Limits of the model")
    presets = impact[impact.switch == "all"]
    rows = []
    for r in presets.itertuples():
        L = cases.get(r.case).arm.L
        rows.append(dict(case=r.case, ramp=r.ramp, start=r.start, formulation=r.formulation, peak_tip=r.peak_tip,
                         peak_over_L=r.peak_tip / L, beyond=r.peak_tip / L > SMALL_DEFLECTION))
    df = pd.DataFrame(rows).sort_values("peak_over_L", ascending=False)
    doc.text(f"Both formulations are linear in the deflections: they hold while the deflection is small against "
             f"the arm's length L (flexarm warns past {100 * SMALL_DEFLECTION:g} % of L, just above what the paper "
             "itself computes with this model). The peak tip deflection |(v, w)| of every variant of the errata "
             "study, per formulation:")
    doc.table("limits", df)
    text = []
    beyond = df[df.beyond]
    if len(beyond):
        text.append(f"{len(beyond)} of {len(df)} variants leave that range, the largest "
                    f"{beyond.peak_over_L.iloc[0]:.2g} L ({beyond.case.iloc[0]}, {beyond.formulation.iloc[0]}).")
    else:
        text.append(f"Every variant stays within it (largest {df.peak_over_L.iloc[0]:.2g} L).")
    yf = df[df.case == "yau-fung"]
    if len(yf):
        c, p = (yf[yf.formulation == f].peak_over_L.max() for f in ("consistent", "paper"))
        text.append(f"The Yau-Fung validation reaches |u_tip| = {c:.2g} L in the consistent formulation and "
                    f"{p:.2g} L in the paper's, {p / c:.2g} times as much. "
                    + ("Both are " if min(c, p) > SMALL_DEFLECTION else "The paper's is " if p > SMALL_DEFLECTION
                       else "Neither is ") + "past the small-deflection range: a match with Yau and Fung's curve "
                    "there does not test the linear equations where they hold, so the paper's validation says "
                    "little about its printed equations, which differ from the consistent ones by that factor.")
    steps = df[df.case.isin(["case1", "case2", "case3"]) & (df.formulation == "consistent") & (df.start == "straight")]
    if len(steps):
        sharp, ramped = steps[steps.ramp.isna()], steps[steps.ramp.notna()]
        if len(sharp) and len(ramped):
            a, b = sharp.peak_tip.max(), ramped.peak_tip.max()
            text.append(f"The rate steps of cases 1-3 (velocities switched on and off at once) give up to {a:.3g} m "
                        f"at the tip in the consistent formulation; with 0.5 s ramps {b:.3g} m, {a / b:.2g} times "
                        + ("less: the impulses of the idealized motion, not the motion itself, set the peak."
                           if a > 2 * b else "less."))
    doc.text(" ".join(text))
    _section_orders(doc, plan, exact_results)
    if warned:
        doc.text(f"The runs of this report raised {len(warned)} distinct warnings of the model's range "
                 "(each names its run):")
        doc.table("model_warnings", pd.DataFrame({"warning": warned}))


def _rough_orders(variants, others, orders, settings, linear, **options):
    """The orders study on the paper's own runs: against the exact runs of ``variants``, and on
    ``others`` without an exact run (their peaks only); one sweep, one table."""
    from .sweep import sweep
    with_exact = [RunSpec(c, "exudyn", **settings) for c in variants]
    linear_runs = [RunSpec(c, s, order=o, **r) for c in list(variants) + list(others) for s, r in linear.items()
                   for o in orders]
    sweep(with_exact + linear_runs, **options)              # all at once; the two calls below read them back
    return pd.concat([exact.orders(variants, orders, (1.0,), exact=settings, linear=linear, **options),
                      exact.orders(others, orders, (1.0,), exact=None, linear=linear, **options)], ignore_index=True)


def _section_orders(doc, plan, exact_results):
    """Section 7's orders study: the linear model at orders 1-3 against the exact one."""
    if plan is None or not plan.exact.get("orders"):
        return
    o = plan.exact["orders"]
    doc.heading("Beyond first order", 3)
    if exact_results is None:
        doc.text("Not run: Exudyn is not installed (`pip install \"flexarm[exudyn]\"` adds it).")
        return
    first = 1 + bool(plan.exact["rough"]) + bool(plan.exact["origin"])
    df = exact_results[first]
    rough = exact_results[first + 1] if plan.exact["rough"] else None
    n, dt = o["settings"]["n_elements"], o["settings"]["dt"]
    doc.text("The gap of section 6 with the arm's weight grows like g and like the turning: it is the product of the "
             "static sag and the motion, which the first-order equations leave out. `order = 2` adds those terms "
             "(the axial force of the first-order accelerations, the rotating frame's effects of the foreshortening, "
             "and the mass's axial inertia on the arm up to it), `order = 3` the sagged arm's own stiffening "
             f"(docs/theory.md section 8). Each against the exact model ({n} elements, dt = {dt:g} s), static start, "
             "the linear solvers at section 6's settings; `gravity` scales g in both models; `v_rel`, `w_rel` are "
             "max |linear - exact| over the run relative to the exact run's peak.")
    table = df.pivot_table(index=["case", "beam_weight", "gravity", "solver"], columns="order",
                           values=["v_rel", "w_rel"]).sort_index()
    table.columns = [f"{c} order {k}" for c, k in table.columns]
    doc.table("orders", table.reset_index())
    doc.text(_orders_text(df))
    if rough is not None:
        doc.text("The paper's own runs (straight start, rate steps, Yau-Fung), against section 6's exact runs of them "
                 "(whose own time error there is given in section 6; case 4's have none, so only their peaks "
                 "appear): the gaps at each order, and the peak tip deflection |(v, w)| of the linear model at each "
                 "order relative to order 1 (`peak_change`), modal.")
        first_order = rough[rough.order == 1].set_index(["case", "solver"]).peak_tip
        rough = rough.assign(peak_change=rough.peak_tip / first_order.loc[list(zip(rough.case, rough.solver))].values - 1)
        table = rough.pivot_table(index=["case", "solver"], columns="order", values=["tip", "peak_change"])
        table.columns = [f"{c} order {k}" for c, k in table.columns]
        table = table.drop(columns="peak_change order 1")
        doc.table("orders_paper_runs", table.reset_index())
        own = exact_results[1].exact_error.max()            # section 6's: halving the exact model's dt
        at3 = rough[rough.order == rough.order.max()].tip.max()
        doc.text(_orders_text(rough, rough=True) + f" Halving the exact model's dt moves these runs by up to {_pct(own)} "
                 f"(section 6), so at order {rough.order.max()} the gaps (at most {_pct(at3)}) are "
                 + ("within the exact model's own time error." if at3 <= own else
                    "of the size of the exact model's own time error: they no longer tell the two models apart."
                    if at3 <= 2 * own else "still larger than its own error."))


def _orders_text(df, rough=False):
    """What the orders study shows, from its numbers (``rough``: the paper's own runs)."""
    if rough:
        worst = df.groupby("order").tip.max()
        change = df[df.order > 1].peak_change.abs()
        big = df.loc[change.idxmax()] if len(change) else None
        return ("On the paper's own runs the largest gap (primary measure) is " + ", ".join(
            f"{_pct(e)} at order {k}" for k, e in worst.items()) + "."
            + (f" The terms beyond first order change the peak tip deflection by at most {_pct(change.max())} "
               f"({big.case}, {big.solver}, order {big.order})." if big is not None else ""))
    out = []
    for (weight, g), rows in df.groupby(["beam_weight", "gravity"]):
        worst = rows.groupby("order")[["v_rel", "w_rel"]].max().max(axis=1)
        label = f"{'with' if weight else 'without'} the arm's weight" + (f", g x{g:g}" if g != 1.0 else "")
        out.append(f"{label.capitalize()}, the largest gap is " + ", ".join(
            f"{_pct(e)} at order {k}" for k, e in worst.items()) + ".")
    both = df.pivot_table(index=["case", "beam_weight", "gravity", "order"], columns="solver", values="tip").dropna()
    if {"modal", "fem"} <= set(both.columns) and len(both):
        apart = (both.modal - both.fem).abs().groupby(level="order").max()
        out.append("Where both ran, modal and FEM gaps differ by " + ", ".join(
            f"{_pct(e)} at order {k}" for k, e in apart.items()) + " of the peak (primary measure).")
    cost = df.groupby(["solver", "order"]).linear_ms.median()
    for solver in cost.index.get_level_values(0).unique():
        c = cost[solver]
        if 1 in c and len(c) > 1:
            out.append(f"A {solver} step costs " + ", ".join(f"{c[k] / c[1]:.2g}x at order {k}" for k in c.index
                                                               if k != 1) + " that of order 1.")
    return " ".join(out)


def _has_exudyn():
    import importlib.util
    return importlib.util.find_spec("exudyn") is not None


def _exact_studies(plan):
    """The exact model's studies: the gaps on the smooth variants and on the paper's own runs,
    the origin of the gap, and the exact model's mesh and time-step convergence on case 5."""
    x = plan.exact
    settings, linear = x["settings"], x["linear"]
    out = [partial(exact.gaps, exact.variants(x["smooth"]), exact=settings, linear=linear)]
    if x["rough"]:
        out.append(partial(exact.gaps, [cases.get(n) for n in x["rough"]], exact=settings, linear=linear,
                           time_check=True))
    if x["origin"]:
        out.append(partial(exact.origin, cases.get(x["origin"][0], ramp=x["origin"][1], start="static"),
                           exact=settings, linear=linear["modal"]))
    case5 = cases.get("case5", start="static")
    if x["orders"]:
        o = x["orders"]
        # modal on every variant; FEM, whose steps beyond first order cost the most, on o["fem"]
        out.append(partial(exact.orders, exact.variants(o["cases"], o["weights"]), o["orders"], o["gravities"],
                           exact=o["settings"], linear=linear,
                           only=None if o["fem"] is None else {"fem": exact.variants(o["fem"], (True,))}))
        if x["rough"]:          # the paper's own runs, against section 6's exact runs of them, and case 4's
            out.append(partial(_rough_orders, [cases.get(n) for n in x["rough"]],
                               [cases.get(n) for n in o["no_exact"]], o["orders"], settings, {"modal": linear["modal"]}))
    out += [partial(studies.convergence, RunSpec(case5, "exudyn", dt=x["mesh_dt"]), "mesh", x["mesh"][:-1],
                    x["mesh"][-1], time_check=False),
            partial(studies.convergence, RunSpec(case5, "exudyn", n_elements=settings["n_elements"]), "dt",
                    x["dts"][:-1], x["dts"][-1])]
    return out


def _section_exact(doc, plan, results):
    doc.heading("6. Against the geometrically exact model")
    if results is None:
        doc.text("Not run: Exudyn is not installed (`pip install \"flexarm[exudyn]\"` adds it).")
        return
    x = plan.exact
    smooth, *rest = results
    rough = rest.pop(0) if x["rough"] else None
    origin = rest.pop(0) if x["origin"] else None
    if x["orders"]:                                 # section 7's
        del rest[:1 + bool(x["rough"])]
    mesh, dts = rest
    n, dt = x["settings"]["n_elements"], x["settings"]["dt"]
    doc.text("The modal and FEM solvers share one linear, small-deflection model; their agreement (section 2) "
             "proves the discretizations, not the model. Here the same cases run in a geometrically exact flexible "
             f"multibody model (`flexarm.multibody`: Exudyn's ANCF cable elements, {n} of them, extensible, exact "
             "kinematics, the moving mass a point mass jointed to the material point under it; generalized-alpha, "
             f"dt = {dt:g} s), against the consistent linear model (modal {x['linear']['modal']['n_modes']} modes, FEM "
             f"{x['linear']['fem']['n_elements']} elements, Newmark, dt = {x['linear']['modal']['dt']:g} s). The exact run is the reference: `v_rel`, `w_rel` are max |linear - exact| over the run "
             "relative to the exact run's peak, `tip` the primary measure.")
    doc.heading("The smooth cases, static start", 3)
    doc.table("exact_gaps", smooth, ["case", "beam_weight", "solver", "tip", "v_rel", "w_rel", "v_peak", "w_peak",
                                     "exact_ms", "linear_ms"])
    doc.text(_exact_text(smooth))
    if origin is not None:
        doc.heading(f"Where the gap comes from ({origin.attrs['case']}, the arm's weight)", 3)
        doc.table("exact_origin", origin)
        doc.text(_origin_text(origin))
    if rough is not None:
        doc.heading("The paper's own runs: rate steps, the straight start, Yau-Fung", 3)
        doc.table("exact_paper_runs", rough, ["case", "start", "solver", "tip", "v_rel", "w_rel", "v_peak", "w_peak",
                                              "exact_error"])
        worst = rough.loc[rough.tip.idxmax()]
        doc.text(f"As the paper runs them (straight start, the arm's weight, the rate steps' impulses), the linear "
                 f"model is {_pct(rough.tip.min())} to {_pct(rough.tip.max())} of the exact peak away "
                 f"(primary measure; worst {worst.case}, whose exact peak tip v is {worst.v_peak:.3g} m, "
                 f"w {worst.w_peak:.3g} m). The impulses excite every mode, and the exact model's own time error "
                 f"is larger here: halving its dt changes it by up to {_pct(rough.exact_error.max())} "
                 "(`exact_error`), so these gaps hold to about that.")
    doc.heading("The exact model's own convergence (case 5, the arm's weight, static start)", 3)
    for name, df in (("exact_mesh", mesh), ("exact_dt", dts)):
        doc.table(name, df, [c for c in ("n_elements", "dt", "tip", "v_rel", "w_rel", "difference", "order",
                                         "seconds") if c in df])
    errs = [_error_at(mesh, "n_elements", n), _error_at(dts, "dt", dt)]
    close = smooth[smooth.tip < 10 * max(errs)].drop_duplicates(["case", "beam_weight"])
    doc.text(f"At the section's settings the exact model's own error is about {errs[0]:.2g} of its peak from the "
             f"elements and {errs[1]:.2g} from the time step (measured on case 5 only). "
             + ("Every gap above is more than ten times larger: the gaps are the linear model's, not the exact "
                "model's discretization." if not len(close) else
                "The gaps of " + ", ".join(f"{r.case} ({'with' if r.beam_weight else 'without'} the arm's weight, "
                                           f"{r.tip:.2g})" for r in close.itertuples())
                + " are less than ten times that: they carry the exact model's own error."))


def _error_at(df, name, value):
    """A convergence study's error at ``value`` of its parameter: its row's, or the reference's
    own estimate if ``value`` is the reference (NaN if neither)."""
    rows = df[np.isclose(df[name].astype(float), value)]
    if len(rows):
        return float(rows.tip.iloc[0])
    return df.attrs["reference_error"] if f"{name}={value!r}" in df.attrs["reference"] else math.nan


def _pct(x):
    return f"{100 * x:.2g} %"


def _exact_text(df):
    parts = []
    for weight, label in ((False, "Without the arm's weight"), (True, "With the arm's weight")):
        rows = df[df.beam_weight == weight]
        if not len(rows):
            continue
        v, w = rows.loc[rows.v_rel.idxmax()], rows.loc[rows.w_rel.idxmax()]
        parts.append(f"{label} the linear model is within {_pct(v.v_rel)} (tip v, {v.case}) and {_pct(w.w_rel)} "
                     f"(tip w, {w.case}) of the exact peaks.")
    text = " ".join(parts)
    weightless, weighing = df[~df.beam_weight], df[df.beam_weight]
    if len(weightless) and len(weighing):
        ratio = weighing.tip.max() / weightless.tip.max()
        text += (f" The arm's weight makes the largest gap {ratio:.2g} times as large: the first-order equations "
                 "describe the weightless arm to a few tenths of a percent, the sagged arm less well.")
    modal, fem = df[df.solver == "modal"], df[df.solver == "fem"]
    if len(modal) and len(fem):
        text += (f" Modal and FEM give the same gaps to {_pct(np.max(np.abs(modal.tip.values - fem.tip.values)))} "
                 "of the peak: the gap is the model's, not a discretization's.")
    text += (f" A step of the exact model costs {df.exact_ms.median():.2g} ms (median), against "
             f"{modal.linear_ms.median():.2g} ms for the modal and {fem.linear_ms.median():.2g} ms for the FEM "
             "solver at their converged settings.") if len(modal) and len(fem) else ""
    return text


def _origin_text(df):
    e = df.attrs["exponents"]
    text = (f"The absolute gap of tip v grows like g^{e[('gravity', 'v')]:.2f} and like the turning^"
            f"{e[('motion', 'v')]:.2f}; that of tip w like g^{e[('gravity', 'w')]:.2f} and the turning^"
            f"{e[('motion', 'w')]:.2f} (fitted over the factors in the table).")
    g, m = e[("gravity", "v")], e[("motion", "v")]
    if 0.7 < g < 1.4 and 0.7 < m < 1.4:
        text += (" For tip v both are near 1: the gap is a term the first-order equations leave out that is bilinear in the "
                 "static sag and the motion (second order in the deflections, but growing like g, not g^2): the "
                 "axial force of the turning acting on the sagged slopes and the Coriolis effects of the arm's "
                 "foreshortening. It is not a geometric nonlinearity of the motion alone, which would grow like the "
                 "turning squared.")
    elif m >= 1.6:
        text += " The gap grows faster than the motion: a nonlinearity in the motion itself."
    elif g >= 1.6:
        text += " The gap grows like g squared: the sagged arm's own geometric stiffening."
    else:
        text += " Neither a term bilinear in sag and motion nor a pure nonlinearity of either explains it alone."
    return text


def _versions():
    out = {"flexarm": __version__, "python": platform.python_version()}
    for lib in LIBRARIES:
        try:
            out[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            pass
    return out


def reproduce(out="flexarm-report", quick=False, cache=True, executor=None, workers=None, progress=True):
    """Run the report's studies and write the report folder.

    Parameters
    ----------
    out : path
        The folder (made if needed); existing files of the report's names are replaced whole.
    quick : bool
        The reduced plan (:data:`PLANS` ``quick``: case 5 only, coarse settings; under a minute).
    cache : bool, path or Cache
        As :func:`~flexarm.compare.sweep.sweep`'s; False computes every run into a temporary cache
        (the studies read their runs back from it) and keeps none.
    executor, workers, progress
        As :func:`~flexarm.compare.sweep.sweep`'s.

    Returns
    -------
    dict
        ``folder``, ``plan`` (the Plan), ``computed`` (runs computed, not read from the cache),
        ``seconds`` (wall time) and ``stages`` (seconds per stage).
    """
    start = time.perf_counter()
    plan = PLANS["quick" if quick else "full"]
    with tempfile.TemporaryDirectory() as scratch:
        store = _cache(cache) or Cache(scratch)
        stores = store.stores
        stage = _Stages(store, executor, workers, progress)
        doc = Document("flexarm: the paper reproduced and cross-checked")
        references, studies_ = _references(plan), _convergence_studies(plan)
        with warnings.catch_warnings(record=True) as caught:     # the model's warnings go into section 6
            warnings.simplefilter("always", ModelWarning)
            figure_runs, = stage("figures", partial(_sweep_figures, plan))
            agree, = stage("agreement", partial(agreement.agreement, agreement.variants(**plan.agreement)))
            *results, defaults = stage("convergence", *[s for *_, s in studies_],
                                       partial(_defaults_and_settings, plan, references))
            impact, found = stage("errata", partial(errata.impact, **plan.errata),
                                  partial(errata.findings, run=plan.findings))
            exact_results = stage("exact", *_exact_studies(plan)) if _has_exudyn() else None
        for w in caught:
            if not issubclass(w.category, ModelWarning):
                warnings.warn(w.message, w.category)
        warned = sorted({str(w.message) for w in caught if issubclass(w.category, ModelWarning)})
        computed = store.stores - stores
        seconds = time.perf_counter() - start
        _header(doc, plan, computed, seconds, stage.times, store)
        _section_figures(doc, plan, figure_runs)
        _section_agreement(doc, agree)
        _section_convergence(doc, plan, list(zip(studies_, results)), defaults)
        _section_errata(doc, impact)
        _section_findings(doc, found)
        _section_exact(doc, plan, exact_results)
        _section_limits(doc, impact, warned, plan, exact_results)
        folder = doc.write(out)
    return dict(folder=folder, plan=plan, computed=computed, seconds=time.perf_counter() - start, stages=stage.times)


def _header(doc, plan, computed, seconds, times, store):
    doc.heading("What was run")
    if plan.name == "quick":
        doc.text("**This is the reduced report (`--quick`)**: case 5 only, at coarse settings, for a first look and "
                 "for the tests. Run `flexarm reproduce` without `--quick` for the whole report.")
    doc.text("L. Zhao, \"Dynamic response of a space flexible arm with a moving mass\", Journal of "
             "Vibroengineering 25(3), 2023 (doi:10.21595/jve.2023.22227): its runs redone with the paper's "
             "assumed-mode method as printed (`paper`) and as derived afresh (`consistent`), each checked by an "
             "independent finite-element solution of the same equations; the equations, the two formulations and "
             "the six errata E1-E6 are in flexarm's `docs/theory.md`.")
    settings = pd.DataFrame([dict(setting=k, value=cell(v) if not isinstance(v, (tuple, list, dict)) else str(v))
                             for k, v in asdict(plan).items()])
    versions = pd.DataFrame([dict(package=k, version=v) for k, v in _versions().items()])
    doc.text(f"Wall time of the runs {seconds:.1f} s on {os.cpu_count()} cores ({platform.machine()}, "
             f"{platform.system()}); {computed} runs computed, the rest read from the run cache "
             f"`{store.root}`. Per stage: " + ", ".join(f"{k} {v:.1f} s" for k, v in times.items()) + ".")
    doc.table("settings", settings)
    doc.table("versions", versions)
