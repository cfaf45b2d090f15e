"""The report's runs: which studies it computes, in which stage, and their results by name.

Each stage first collects the runs of all its studies (:func:`~flexarm.compare.sweep.planned`)
and sweeps them at once, longest first, with one progress bar; its studies then read them from
memory (:class:`Held`) in front of the run cache. :func:`compute` runs the stages of a
:class:`~flexarm.compare.report.plan.Plan` and returns a :class:`Results`, which the sections
read by name.
"""

import multiprocessing
import os
import signal
import time
import warnings
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import pandas as pd

from ...arm import cases
from ...arm.errors import ModelWarning
from ...arm.run import check_model
from ...arm import solvers
from ...arm.spec import RunSpec
from .. import agreement, errata, exact, measures, own_arm, residual, studies
from ..cache import Cache, remembered
from ..sweep import kernel_key, planned, sweep
from .drafts import forks_beside
from .plan import EXACT_CONVERGENCE_CASE, EXACT_SOLVER, FEW_MODES, FIGURES, PRINTED


def cost(spec):
    """A rough relative cost of a run, to start the longest first: its steps times its solver's
    cost of a step (:attr:`~flexarm.arm.solvers.Solver.step_cost`)."""
    step_cost = solvers.get(spec.solver).step_cost
    return spec.case.t_end / spec.dt * (1.0 if step_cost is None else step_cost(spec))


class Held(Cache):
    """A cache that holds a stage's runs in memory in front of the disk cache ``store``: the
    stage's studies read them back without touching the disk (a Cache, so that ``sweep``
    takes it as one; it has no folder of its own). Every run read or stored through it stays
    in ``held``, so that the stage knows each run its studies used, cached or computed."""

    def __init__(self, store, responses):
        self.store, self.held = store, dict(responses)
        self.root = store.root

    def get(self, spec):
        r = self.held.get(spec)
        if r is None:
            r = self.store.get(spec)
            if r is not None:
                self.held[spec] = r
        return r

    def put(self, response):
        self.held[response.params] = response
        return self.store.put(response)


class Stages:
    """Runs each stage's studies (callables taking sweep options) with one sweep per stage.

    ``times`` holds the seconds of each stage, ``runs`` every run (spec: Response) the studies
    of all stages used.
    """

    def __init__(self, cache, executor=None, workers=None, progress=True):
        self.cache, self.times, self.runs = cache, {}, {}
        self.options = dict(cache=cache, executor=executor, workers=workers)
        self.progress = progress

    def __call__(self, name, *studies):
        """The results of ``studies``, in their order."""
        start = time.perf_counter()
        quiet = dict(self.options, progress=False)
        specs = sorted(planned_by(studies, quiet), key=cost, reverse=True)
        held = Held(self.cache, zip(specs, sweep(specs, desc=name, progress=self.progress, **self.options)))
        out = [study(**dict(quiet, cache=held)) for study in studies]
        self.runs.update(held.held)
        self.times[name] = time.perf_counter() - start
        return out

    def named(self, name, studies):
        """The results of ``studies`` (a dict, name: callable) by the same names."""
        return dict(zip(studies, self(name, *studies.values())))


def planned_by(studies, options):
    """The distinct specs that ``studies`` (callables taking sweep options) would sweep first,
    called with ``options`` (:func:`~flexarm.compare.sweep.planned`)."""
    return {s for study in studies for s in planned(partial(study, **options))}


def model_warnings(runs):
    """The distinct warnings of the model's range (:func:`~flexarm.arm.run.check_model`) of
    ``runs`` (spec: Response), each naming its run as a sweep names it: the same whether a run
    was computed here or read from the cache."""
    out = set()
    for spec, response in runs.items():
        said = remembered("model-warnings", (response,), lambda: _model_messages(spec, response))
        out |= {f"{spec.case.name} ({spec.solver} {spec.resolution}, {spec.formulation}, dt = {spec.dt:g} s): {m}"
                for m in said}
    return tuple(sorted(out))


def _model_messages(spec, response):
    """The messages of the ModelWarnings of ``check_model(spec, response)``, in order."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ModelWarning)
        check_model(spec, response)
    return tuple(str(w.message) for w in caught if issubclass(w.category, ModelWarning))


def figure_runs(plan, number):
    """Per (case, moving) of the figure: the printed modal run and the paper FEM run, the
    consistent modal and FEM runs (specs)."""
    out = []
    for name, moving in FIGURES[number][0]:
        converged = dict(moving=moving, dt=plan.figure_dt)
        out.append(((name, moving), [RunSpec(name, moving=moving, **PRINTED),
                                     RunSpec(name, "fem", formulation="paper", **converged),
                                     RunSpec(name, "modal", **converged), RunSpec(name, "fem", **converged)]))
    return out


def sweep_figures(plan, **options):
    specs = [s for n in plan.figures for _, runs in figure_runs(plan, n) for s in runs]
    return dict(zip(specs, sweep(specs, **options)))


def convergence_studies(plan):
    """(case, ramp, study, callable) of every convergence study."""
    out = []
    for name, ramp in plan.convergence:
        case = cases.get(name, ramp=ramp)
        out += [(name, ramp, "modes", partial(studies.convergence, RunSpec(case, "modal", dt=plan.study_dt), "modes",
                                               plan.modes, plan.mode_reference)),
                (name, ramp, "mesh", partial(studies.convergence, RunSpec(case, "fem", dt=plan.study_dt), "mesh",
                                              plan.mesh, plan.mesh_reference)),
                (name, ramp, "dt", partial(studies.convergence, RunSpec(case, "modal"), "dt", plan.dts)),
                (name, ramp, "dt-2-modes", partial(studies.convergence, RunSpec(case, "modal", n_modes=FEW_MODES), "dt",
                                                    plan.dts))]
    return out


def references(plan):
    """Per case of the settings and defaults checks: the two modal runs of its reference."""
    names = cases.names() if plan.defaults is None else plan.defaults
    out = {}
    for name in dict.fromkeys(list(names) + [n for n, _ in plan.convergence]):
        scale = min(1.0, cases.get(name).t_end / 10.0)
        fine = RunSpec(name, "modal", n_modes=plan.reference_modes, dt=plan.reference_dt * scale)
        out[name] = (replace(fine, dt=2 * fine.dt), fine)
    return out


def cheapest(tried, reference, tolerances=(1e-2, 1e-3)):
    """Per tolerance, the row of a settings grid (``tried``: n_modes, dt, tip, seconds) of the
    least :func:`cost` that reaches it (NaN where none does).

    By the cost model, not the measured wall time: a worker's first run of a kernel includes its
    compile time, tens of times a short run's own, and a run read from the cache keeps the wall
    time it was computed with.
    """
    costs = np.array([cost(replace(reference, n_modes=int(r.n_modes), dt=float(r.dt))) for r in tried.itertuples()])
    rows = []
    for tol in tolerances:
        ok = np.flatnonzero(tried["tip"].to_numpy() <= tol)
        row = tried.iloc[ok[np.argmin(costs[ok])]] if len(ok) else pd.Series(
            {"n_modes": np.nan, "dt": np.nan, "tip": np.nan, "seconds": np.nan})
        rows.append({"tolerance": tol, **row.to_dict()})
    return pd.DataFrame(rows)


def defaults_and_settings(plan, references, **options):
    """The converged references, the defaults check and the cheapest-settings grids."""
    names = cases.names() if plan.defaults is None else plan.defaults
    pairs = [s for pair in references.values() for s in pair]
    defaults_runs = [RunSpec(n, s.name) for n in names for s in solvers.BUILTIN]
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
    settings = []
    for name in settings_cases:
        tried, best = studies.settings(converged[name], plan.settings_modes, plan.settings_dts, **options)
        settings.append((name, tried, cheapest(tried, references[name][1], tuple(best.tolerance))))
    return dict(defaults=pd.DataFrame(rows), settings=settings)


def has_exudyn():
    return solvers.get(EXACT_SOLVER).available()


def exact_studies(plan):
    """The exact model's studies by name: the gaps on the smooth variants (``smooth``) and on the
    paper's own runs (``rough``), the origin of the gap (``origin``), section 7's orders study
    (``orders``, and ``rough_orders`` on the paper's own runs), and the exact model's mesh and
    time-step convergence on :data:`~.plan.EXACT_CONVERGENCE_CASE` (``mesh``, ``dt``); those
    the plan leaves out are absent."""
    x = plan.exact
    settings, linear = x["settings"], x["linear"]
    out = {"smooth": partial(exact.gaps, exact.variants(x["smooth"]), exact=settings, linear=linear)}
    if x["rough"]:
        out["rough"] = partial(exact.gaps, [cases.get(n) for n in x["rough"]], exact=settings, linear=linear,
                               time_check=True)
    if x["origin"]:
        out["origin"] = partial(exact.origin, cases.get(x["origin"][0], ramp=x["origin"][1], start="static"),
                                exact=settings, linear=linear["modal"])
    own = cases.get(EXACT_CONVERGENCE_CASE, start="static")
    if x["orders"]:
        o = x["orders"]
        # modal on every variant; FEM, whose steps beyond first order cost the most, on o["fem"]
        out["orders"] = partial(exact.orders, exact.variants(o["cases"], o["weights"]), o["orders"], o["gravities"],
                                exact=o["settings"], linear=linear,
                                only=None if o["fem"] is None else {"fem": exact.variants(o["fem"], (True,))})
        if x["rough"]:          # the paper's own runs, against section 6's exact runs of them, and case 4's
            out["rough_orders"] = partial(rough_orders, [cases.get(n) for n in x["rough"]],
                                          [cases.get(n) for n in o["no_exact"]], o["orders"], settings,
                                          {"modal": linear["modal"]})
    out["mesh"] = partial(studies.convergence, RunSpec(own, EXACT_SOLVER, dt=x["mesh_dt"]), "mesh", x["mesh"][:-1],
                          x["mesh"][-1], time_check=False)
    out["dt"] = partial(studies.convergence, RunSpec(own, EXACT_SOLVER, n_elements=settings["n_elements"]), "dt",
                        x["dts"][:-1], x["dts"][-1])
    return out


def rough_orders(variants, others, orders, settings, linear, **options):
    """The orders study on the paper's own runs: against the exact runs of ``variants``, and on
    ``others`` without an exact run (their peaks only); one sweep, one table."""
    with_exact = [RunSpec(c, EXACT_SOLVER, **settings) for c in variants]
    linear_runs = [RunSpec(c, s, order=o, **r) for c in list(variants) + list(others) for s, r in linear.items()
                   for o in orders]
    sweep(with_exact + linear_runs, **options)              # all at once; the two calls below read them back
    return pd.concat([exact.orders(variants, orders, (1.0,), exact=settings, linear=linear, **options),
                      exact.orders(others, orders, (1.0,), exact=None, linear=linear, **options)], ignore_index=True)


def residual_study(plan):
    """Section 8's study (the plan's ``residual``), a callable taking sweep options."""
    r = dict(plan.residual)
    return partial(residual.residual, r.pop("case"), r.pop("profiles"), r.pop("durations"), **r)


def own_arm_studies(plan, run_exact):
    """The section on the arm of your own's studies by name: ``effects`` and, where the plan has
    exact runs and ``run_exact``, ``exact`` (absent otherwise); {} without the section."""
    o = plan.own_arm
    if not o:
        return {}
    out = {"effects": partial(own_arm.effects, o["case"], o["variants"], o["runs"], o["start"])}
    if o.get("exact") and run_exact:
        x = o["exact"]
        out["exact"] = partial(own_arm.exact_gaps, o["case"], x["variants"], x["settings"], x["linear"])
    return out


@dataclass(frozen=True)
class OwnArmResults:
    """The section on the arm of your own: ``effects`` (:func:`~flexarm.compare.own_arm.effects`),
    its ``runs`` ((arm, solver): Response) and ``exact`` (:func:`~flexarm.compare.own_arm.exact_gaps`;
    None where not run)."""

    effects: pd.DataFrame
    runs: dict
    exact: pd.DataFrame | None = None


@dataclass(frozen=True)
class ExactResults:
    """The exact model's tables (:func:`exact_studies`' names); None where the plan left one out."""

    smooth: pd.DataFrame
    mesh: pd.DataFrame
    dt: pd.DataFrame
    rough: pd.DataFrame | None = None
    origin: pd.DataFrame | None = None
    orders: pd.DataFrame | None = None
    rough_orders: pd.DataFrame | None = None


@dataclass(frozen=True)
class Timing:
    """How the report ran: ``computed`` runs (the rest read from the cache at ``cache``; None:
    no cache, every run computed and none kept), ``seconds`` of wall time, and the seconds of
    each stage."""

    computed: int
    seconds: float
    stages: dict
    cache: str | None


@dataclass(frozen=True)
class Results:
    """Everything a report's sections read, by name; a section reads only its own.

    Attributes
    ----------
    figures : dict
        RunSpec: Response of the paper's figures' runs (:func:`figure_runs`).
    agreement : pandas.DataFrame
        :func:`~flexarm.compare.agreement.agreement`'s table.
    convergence : dict
        (case, ramp, study): the convergence study's table (:func:`convergence_studies`).
    defaults : pandas.DataFrame
        The default runs against the converged reference (case, solver, resolution, dt, tip, ...).
    settings : list of (case, tried, cheapest)
        The cheapest-settings grids (:func:`cheapest`).
    errata, findings : pandas.DataFrame
        :func:`~flexarm.compare.errata.impact`'s and :func:`~flexarm.compare.errata.findings`'.
    exact : ExactResults or None
        None where Exudyn is not installed.
    residual : pandas.DataFrame
        :func:`~flexarm.compare.residual.residual`'s table (:func:`residual_study`).
    own_arm : OwnArmResults or None
        The section on the arm of your own (:func:`own_arm_studies`); None where the plan has none.
    warned : tuple of str
        The model's warnings of every run (:func:`model_warnings`).
    timing : Timing
    """

    figures: dict | None = None
    agreement: pd.DataFrame | None = None
    convergence: dict | None = None
    defaults: pd.DataFrame | None = None
    settings: list | None = None
    errata: pd.DataFrame | None = None
    findings: pd.DataFrame | None = None
    exact: ExactResults | None = None
    residual: pd.DataFrame | None = None
    own_arm: OwnArmResults | None = None
    warned: tuple = ()
    timing: Timing | None = None


def stage_studies(plan, run_exact):
    """The report's stages in their order, each its studies by name (callables taking sweep
    options); the exact model's stage only with ``run_exact``, the own arm's where the plan has it."""
    convergence = {(n, r, kind): study for n, r, kind, study in convergence_studies(plan)}
    out = {"figures": {"figures": partial(sweep_figures, plan)},
           "agreement": {"agreement": partial(agreement.agreement, agreement.variants(**plan.agreement))},
           "convergence": {**convergence, "defaults": partial(defaults_and_settings, plan, references(plan))},
           "errata": {"impact": partial(errata.impact, **plan.errata),
                      "findings": partial(errata.findings, run=plan.findings)}}
    if run_exact:
        out["exact"] = exact_studies(plan)
    out["residual"] = {"residual": residual_study(plan)}
    if plan.own_arm:
        out["own arm"] = own_arm_studies(plan, run_exact)
    return out


#: The steps of a run that compiles a kernel ahead of its stage (:func:`compile_ahead`).
AHEAD_STEPS = 4


def compile_ahead(stages, workers=None, executor=None):
    """Compile the time loops of the later ``stages`` (:func:`stage_studies`) ahead, in a forked
    process of low priority (nice 10) that takes the cores the stages' workers leave idle (a
    worker waiting for another's compile, the last runs of a stage): per kernel
    (:func:`~flexarm.compare.sweep.kernel_key`) that the first stage does not take, a run of
    :data:`AHEAD_STEPS` steps of its stage's costliest run, whose numbers are not kept. The
    stages' workers then load those loops from numba's cache (:func:`flexarm.timestep.jit.compile_once`:
    a worker that needs one being compiled waits for it). Returns the process, or None where
    there is no idle core to take: one core, ``workers=1``, or the runs computed by an
    ``executor`` (its own machines), or not on Linux (no fork). At its low priority, a stage's
    worker waiting for a loop it is compiling waits longer while the other processes keep
    both cores busy (a drafter's figures, :mod:`.drafts`, a few seconds)."""
    if workers == 1 or not forks_beside(executor):
        return None
    process = multiprocessing.get_context("fork").Process(target=_compile_ahead, args=(stages,), daemon=True)
    try:
        process.start()
    except OSError:                                         # no process to be had: the stages compile
        return None
    return process


def _compile_ahead(stages):
    from ... import run
    signal.signal(signal.SIGINT, signal.SIG_IGN)            # Ctrl-C is the report's: it stops this process
    os.nice(10)
    quiet = dict(cache=False, progress=False)
    names = list(stages)
    taken = {kernel_key(s) for s in planned_by(stages[names[0]].values(), quiet)}
    for name in names[1:]:
        for spec in sorted(planned_by(stages[name].values(), quiet), key=cost, reverse=True):
            record = solvers.get(spec.solver)
            if kernel_key(spec) in taken or not record.builtin or record.system is None:
                continue                                    # taken, or no flexarm time loop
            taken.add(kernel_key(spec))
            short = replace(spec, case=replace(spec.case, t_end=min(spec.case.t_end, AHEAD_STEPS * spec.dt)))
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    run(short)
            except Exception:                               # the stage's own run will say what is wrong
                pass


def compute(plan, stage, exudyn=None, ready=None):
    """Every study of ``plan``, run by ``stage`` (a :class:`Stages`), as :class:`Results` (without
    ``timing``). ``exudyn``: run the exact model's studies (default: where Exudyn is installed).
    ``ready``: called after each stage with the Results computed so far (the later fields None).
    The later stages' time loops are compiled ahead on the idle cores (:func:`compile_ahead`)."""
    run_exact = has_exudyn() if exudyn is None else exudyn
    stages = stage_studies(plan, run_exact)
    fields = {}

    def got(**more):
        fields.update(more)
        if ready is not None:
            ready(Results(**fields))

    ahead = compile_ahead(stages, stage.options["workers"], stage.options["executor"])
    try:
        got(figures=stage.named("figures", stages["figures"])["figures"])
        got(agreement=stage.named("agreement", stages["agreement"])["agreement"])
        convergence = stage.named("convergence", stages["convergence"])
        defaults = convergence.pop("defaults")
        got(convergence=convergence, defaults=defaults["defaults"], settings=defaults["settings"])
        errata_tables = stage.named("errata", stages["errata"])
        got(errata=errata_tables["impact"], findings=errata_tables["findings"])
        got(exact=ExactResults(**stage.named("exact", stages["exact"])) if run_exact else None)
        got(residual=stage.named("residual", stages["residual"])["residual"])
        if plan.own_arm:
            o = plan.own_arm
            own_tables = stage.named("own arm", stages["own arm"])
            runs = {key: stage.runs[spec] for key, spec in own_arm.specs(o["case"], o["variants"], o["runs"],
                                                                          o["start"]).items()}
            got(own_arm=OwnArmResults(own_tables["effects"], runs, own_tables.get("exact")))
    finally:
        if ahead is not None:
            ahead.terminate()
            ahead.join()
    return Results(**fields, warned=model_warnings(stage.runs))
