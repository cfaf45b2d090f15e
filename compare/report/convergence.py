"""Section 3, convergence: the mode, mesh and time-step studies, the cheapest settings of each
accuracy, and what flexarm's defaults give."""

import math
from functools import partial

import numpy as np
import pandas as pd

from ...arm.spec import RunSpec
from .. import plots, studies
from ..document import cell
from .plan import EXACT_SOLVER, FEW_MODES
from .words import integrator, label, listing, name, resolution, span, studied

#: The order each study should show once in its asymptotic range: cubic Hermite elements
#: (deflections converge at h^4 under smooth loads; the moving point mass is not one) and
#: Newmark (second order); the mode count has no fixed one.
EXPECTED = {"mesh": 4.0, "dt": 2.0, "dt-2-modes": 2.0}
#: The solvers as the text names them.
SOLVER_NAMES = {"fem": "FEM"}

#: The results this section reads (:mod:`.drafts` draws its figures once they are computed).
READS = ("convergence", "settings", "defaults")


def _modal(plan):
    """The time-step study's modal run of the first studied case, at its defaults."""
    return RunSpec(plan.convergence[0][0], "modal")


def study_names(default_modes):
    """What each study varies, for the text (``default_modes``: the modal default, in words)."""
    return {"modes": "mode count (h = 1/n)", "mesh": "mesh", "dt": f"time step, {default_modes}",
            "dt-2-modes": f"time step, {FEW_MODES} modes"}


def asymptotic(df):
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


def convergence_text(summary, default_modes="8 modes"):
    """What the studies' summary shows, from its numbers (``default_modes``: the mode count of
    the time-step study ``dt``, in words)."""
    names = study_names(default_modes)
    parts = []
    for study, what in names.items():
        s = summary[summary.study == study]
        orders = ", ".join(f"{name(r)} {r.order:.2g} "
                           f"(error {r.finest_error:.2g})" for r in s.itertuples())
        expected = f" (expected {EXPECTED[study]:g})" if study in EXPECTED else ""
        parts.append(f"{what}: {orders}{expected}")
    text = ("Observed order (the median over the last three refinements before the differences stop "
            "falling), and the finest row's error: " + "; ".join(parts) + ".")
    mesh = summary[summary.study == "mesh"]
    if len(mesh) and mesh.order.max() < 0.9 * EXPECTED["mesh"]:
        text += (f" No mesh study shows the order {EXPECTED['mesh']:g} of cubic Hermite elements under smooth loads "
                 f"(observed {span(mesh.order, '.2g')}): the moving mass is a point load, "
                 "not a smooth one" + (", and where halving dt changes the finest error much (below), the time "
                                       "error left at matched dt is mixed in" if
                                       (mesh.dt_sensitivity > studies.DT_SENSITIVITY).any() else "") + ".")
    floors = summary[summary.floor_at.notna()]
    if len(floors):
        text += (" The differences stop falling at " + ", ".join(f"{name(r)} "
                 f"{r.study} {cell(r.floor_at)}" for r in floors.itertuples()) + ": past that the refinement is "
                 "lost in a floor (round-off, or the time error left at matched dt), and the finer rows' orders "
                 "mean nothing.")
    timed = summary[summary.dt_sensitivity > studies.DT_SENSITIVITY]
    if len(timed):
        text += (" In " + ", ".join(f"{name(r)} {r.study} "
                                    f"({100 * r.dt_sensitivity:.2g} %)" for r in timed.itertuples())
                 + ", halving dt changes the finest error by more than "
                 f"{100 * studies.DT_SENSITIVITY:g} %: there the finest rows measure the time error left over at "
                 "matched dt as much as the refinement.")
    two, many = summary[summary.study == "dt-2-modes"], summary[summary.study == "dt"]
    if len(two) and len(many):
        orders = lambda s: span(s.order)
        if two.order.min() > 0.9 * EXPECTED["dt"] > many.order.max():
            text += (f" With {FEW_MODES} modes the time step shows Newmark's order 2 (observed {orders(two)}); with "
                     f"{default_modes} it is {orders(many)} down to the finest dt: the higher modes, excited by the "
                     "motion's breaks, are not yet resolved (omega dt is not small), so the "
                     f"{default_modes.replace(' modes', '-mode')} error is still pre-asymptotic and an error bound "
                     "from the last difference, not from an order, is the honest one.")
        else:
            text += (f" The time step's observed order is {orders(two)} with {FEW_MODES} modes and {orders(many)} with "
                     f"{default_modes.split()[0]}: "
                     + ("both near Newmark's 2." if min(two.order.min(), many.order.min()) > 0.9 * EXPECTED["dt"]
                        else "these steps are too coarse to show Newmark's asymptotic order 2, and an error bound "
                        "from the last difference, not from an order, is the honest one."))
    modes = summary[summary.study == "modes"]
    for case, rows in modes.groupby("case"):
        sharp, smooth = rows[rows.ramp.isna()], rows[rows.ramp.notna()]
        if len(sharp) and len(smooth):
            text += (f" On {case}, the finest mode count's error is {sharp.finest_error.iloc[0]:.2g} with the rate "
                     f"steps and {smooth.finest_error.iloc[0]:.2g} with {smooth.ramp.iloc[0]:g} s ramps: each step "
                     "of a rate is an impulse that excites every mode, and the modal amplitudes it leaves fall only "
                     "slowly with the mode number.")
    return text


def pre_asymptotic(summary):
    """Whether the time-step study at the default modes stays short of Newmark's order (None: not run)."""
    many = summary[summary.study == "dt"] if len(summary) else summary
    return None if not len(many) else bool(many.order.max() < 0.9 * EXPECTED["dt"])


def defaults_text(table, summary):
    """What the defaults give: the linear solvers' error (a discretization's) apart from the exact
    model's (the linear model's own gap), and how sure the reference is."""
    linear, exact = table[table.solver != EXACT_SOLVER], table[table.solver == EXACT_SOLVER]
    text = ""
    if len(linear):
        specs = [RunSpec(r.case, r.solver) for r in linear.drop_duplicates("solver").itertuples()]
        worst = linear.loc[linear.tip.idxmax()]
        runs = ", ".join(f"{SOLVER_NAMES.get(s.solver, s.solver)} {resolution(s)}" for s in specs)
        steps = listing(list(dict.fromkeys(f"dt = {s.dt:g} s, {integrator(s)}" for s in specs)))
        text += (f"A default run ({runs}, {steps}) on each case against the same reference: at most "
                 f"{100 * worst.tip:.2g} % ({worst.case}, {worst.solver}).")
    if len(exact):
        spec, worst = RunSpec(exact.case.iloc[0], EXACT_SOLVER), exact.loc[exact.tip.idxmax()]
        text += (f" The exact model's default run ({resolution(spec)}, dt = {spec.dt:g} s, {integrator(spec)}) is "
                 f"at most {100 * worst.tip:.2g} % ({worst.case}) from that linear reference: the gap between the "
                 "two models (section 6), not a discretization error.")
    uncertain = pre_asymptotic(summary)
    text += (f" `reference_correction` is the size of the Richardson correction, up to "
             f"{100 * table.reference_correction.max():.2g} %: "
             + ("since the time step is pre-asymptotic with the default modes (above), " if uncertain else "")
             + "the reference itself is uncertain by about that much, and so is each figure of this table.")
    return text.strip()


def settings_text(plan, reference):
    """The cheapest-settings grid in words (``reference``: the fine run of its reference)."""
    return (f"Modal runs ({integrator(reference)}) over a grid of mode counts {', '.join(map(str, plan.settings_modes))} "
            f"and time steps {', '.join(f'{d:g}' for d in plan.settings_dts)} s, each against the converged tip "
            f"deflection (Richardson's extrapolation in dt of {plan.reference_modes} modes at dt = "
            f"{2 * plan.reference_dt:g} s and {plan.reference_dt:g} s); the cheapest that reaches each tolerance by "
            "the cost model that orders the sweeps (steps times a step's relative cost at that mode count), not "
            "by the measured wall time (`seconds`), which for a worker's first run includes compiling its kernel.")


def write(doc, plan, results):
    """Section 3 from ``results.convergence`` (by (case, ramp, study)), ``results.settings`` and
    ``results.defaults``."""
    modal = _modal(plan)
    default_modes = resolution(modal)
    names = study_names(default_modes)
    doc.heading("3. Convergence")
    doc.text(f"Mode count and mesh at dt = {plan.study_dt:g} s ({integrator(modal)}): every error is against a "
             "reference run at the same dt, so the time error, which both share, cancels; each study also reruns its "
             "finest value and its reference at dt/2 and reports how much that changes the finest error "
             f"(`dt_sensitivity`). The time-step study runs the default {default_modes}. `order` is observed from "
             "successive differences; the reference's own error is estimated by Richardson's extrapolation from the "
             f"last observed order. Each study runs on {studied(plan.convergence)}; one figure per study draws the "
             "primary measure of every case, and each case's table follows it.")
    rows = []
    for study, what in names.items():
        done = [(n, ramp, df) for (n, ramp, kind), df in results.convergence.items() if kind == study]
        if not done:
            continue
        values = done[0][2].columns[0]
        reference = (f"{plan.mesh_reference}" if study == "mesh" else f"{plan.mode_reference}" if study == "modes"
                     else f"{min(plan.dts) / 2:g} s")
        where = "every case studied" if len(done) > 1 else done[0][0]
        dashed = "; dashed: with ramps" if any(r is not None for _, r, _ in done) else ""
        doc.heading(what[0].upper() + what[1:], 3)
        doc.figure(f"converge_{study}", partial(plots.convergence_set, [(label(n, r), df) for n, r, df in done]),
                   f"{what[0].upper() + what[1:]}: the tip deflection's error against the reference ({values} = "
                   f"{reference}) on {where}{dashed}")
        for n, ramp, df in done:
            title = f"{n}{'' if ramp is None else f' ramp {ramp:g} s'}"
            file = f"converge_{n}{'' if ramp is None else '_ramped'}_{study}"
            doc.heading(f"{title}: {study}", 4)
            doc.table(file, df, [values, "tip", "free", "v_rel", "w_rel", "difference", "order", "seconds"])
            order, floor = asymptotic(df)
            rows.append(dict(case=n, ramp=ramp, study=study, finest=df[values].iloc[-1],
                             finest_error=df["tip"].iloc[-1], order=order, floor_at=floor,
                             reference_error=df.attrs["reference_error"], dt_sensitivity=df.attrs["dt_sensitivity"]))
    summary = pd.DataFrame(rows)
    doc.heading("Summary of the studies", 3)
    doc.table("convergence_summary", summary)
    doc.text(convergence_text(summary, default_modes))
    tolerances = results.settings[0][2].tolerance if results.settings else ()
    doc.heading("The cheapest settings for " + " and ".join(f"{100 * t:g} %" for t in tolerances), 3)
    doc.text(settings_text(plan, RunSpec(plan.convergence[0][0], "modal", n_modes=plan.reference_modes,
                                         dt=plan.reference_dt)))
    for case, tried, best in results.settings:
        doc.table(f"settings_{case}", best.assign(case=case), ["case", "tolerance", "n_modes", "dt", "tip", "seconds"])
        missed = best[best.n_modes.isna()]
        if len(missed):
            doc.text(f"On {case}, no setting of the grid reaches " + " or ".join(f"{100 * t:g} %" for t in
                     missed.tolerance) + f": the best is {100 * tried.tip.min():.2g} %.")
        doc.table(f"settings_{case}_grid", tried.assign(case=case), ["case", "n_modes", "dt", "tip", "seconds"])
    doc.heading("What the defaults give", 3)
    doc.text(defaults_text(results.defaults, summary))
    doc.table("defaults", results.defaults)
