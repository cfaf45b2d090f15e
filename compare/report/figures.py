"""Section 1, the paper's runs redone: its figures of responses as printed and consistent, and
its stability limit (Fig. 2)."""

from functools import partial

import numpy as np
import pandas as pd

from ...arm.spec import DEFAULT_DT
from .. import measures, plots
from .plan import FIGURES
from .stages import figure_runs
from .words import integrator, listing, pct, resolution

#: The critical time step of the paper's central difference on its single-DOF example, as it prints it (s).
PAPER_CRITICAL_DT = 0.0283

#: The results this section's figures read (:mod:`.drafts` draws them once they are computed; its
#: text reads ``defaults`` too, which a drawer, whose text is not used, may not have yet).
READS = ("figures",)


def describe(plan, defaults):
    """The runs of the figures in words, from their specs; the consistent runs are called near
    converged only where section 3's defaults check measured those runs (``defaults``: its table;
    None, in a drawer of the figures alone: nothing said of the check)."""
    (_, moving), (printed, paper_fem, modal, fem) = figure_runs(plan, plan.figures[0])[0]
    names = list(dict.fromkeys(n for number in plan.figures for (n, _), _ in figure_runs(plan, number)))
    if defaults is None:
        settings = ""
    elif plan.figure_dt == DEFAULT_DT:
        checked = defaults[defaults.solver.isin([modal.solver, fem.solver]) & defaults.case.isin(names)]
        solvers = {(r.case, r.solver) for r in checked.itertuples()}
        if solvers >= {(n, s) for n in names for s in (modal.solver, fem.solver)}:
            settings = (f" (flexarm's defaults: section 3 measures them, with the moving mass, within "
                        f"{pct(checked.tip.max())} of converged on {listing(names)})")
        else:
            settings = " (flexarm's defaults; section 3 does not check them on these cases)"
    else:
        settings = f" ({'coarser' if plan.figure_dt > DEFAULT_DT else 'finer'} than flexarm's defaults)"
    return (f"Each figure is drawn twice. Left, **as printed**: the paper's own run (formulation `{printed.formulation}`, "
            f"its {integrator(printed)} at dt = {printed.dt:g} s with {resolution(printed)}, exactly as printed) and "
            f"the FEM solving the same printed equations ({resolution(paper_fem)}, {integrator(paper_fem)}, dt = "
            f"{paper_fem.dt:g} s). Right, **consistent**: the equations derived afresh, modal ({resolution(modal)}) and "
            f"FEM ({resolution(fem)}) at dt = {modal.dt:g} s, {integrator(modal)}{settings}. Modal lines are thin and "
            "dark, FEM lines thick and light: where they coincide, the two methods agree.")


def write(doc, plan, results):
    """Section 1 from ``results.figures`` (and ``results.defaults``, for what it says of the runs)."""
    from ...modal import stability
    doc.heading("1. The paper's runs, redone")
    doc.text(describe(plan, results.defaults))
    critical = stability.critical_dt()
    dt = np.linspace(1e-4, 0.04, 400)
    doc.heading("Fig. 2: stability of the paper's central difference", 3)
    doc.figure("fig2_spectral_radius", partial(plots.spectral_radius, dt, stability.spectral_radius(dt), critical),
               "Spectral radius of the amplification matrix against dt, the paper's single-DOF example", ("svg",))
    doc.text(f"The spectral radius first exceeds 1 at dt = {critical:.5f} s; the paper gives {PAPER_CRITICAL_DT:g} s. "
             "The amplification matrix is one step of the scheme applied to unit states, not the printed Eq. 44.")
    for number in plan.figures:
        groups = [(key, [results.figures[s] for s in specs]) for key, specs in figure_runs(plan, number)]
        rows = []
        for (name, moving), (printed, paper_fem, modal, fem) in groups:
            for column, (m, f) in (("printed", (printed, paper_fem)), ("consistent", (modal, fem))):
                pm, pf = measures.peaks(m), measures.peaks(f)
                rows.append(dict(figure=number, case=name, moving=moving, column=column,
                                 modal_peak_v=pm["peak_v"], fem_peak_v=pf["peak_v"], modal_peak_w=pm["peak_w"],
                                 fem_peak_w=pf["peak_w"], modal_vs_fem=measures.errors(m, f)["tip"]))
        doc.heading(f"Fig. {number}: {FIGURES[number][1]}", 3)
        doc.figure(f"fig{number}", partial(plots.paper_figure, groups, f"Fig. {number}: {FIGURES[number][1]}"),
                   f"Paper Fig. {number} redone: as printed (left) and consistent (right), modal and FEM", ("svg",))
        table = pd.DataFrame(rows)
        doc.table(f"fig{number}_peaks", table)
        doc.text(figure_text(table))


def figure_text(table):
    """What a figure's peaks table shows: the printed run against the FEM of its equations, the two
    methods on the consistent ones, and where the printed equations' peaks differ most."""
    printed, consistent = table[table.column == "printed"], table[table.column == "consistent"]
    worst_p, worst_c = printed.loc[printed.modal_vs_fem.idxmax()], consistent.loc[consistent.modal_vs_fem.idxmax()]
    change = []
    for (p, c) in zip(printed.itertuples(), consistent.itertuples()):
        for comp in "vw":
            a, b = getattr(p, f"fem_peak_{comp}"), getattr(c, f"fem_peak_{comp}")
            if b > 0:
                change.append((abs(a / b - 1.0), f"{p.case}{' load' if p.moving == 'load' else ''} tip {comp}", a / b))
    big = max(change)
    return (f"As printed, the paper's own run is {100 * worst_p.modal_vs_fem:.3g} % from the FEM of the "
            f"same equations at worst ({worst_p.case}; primary measure, the tip deflection vector). In the "
            f"consistent formulation the two methods agree to {100 * worst_c.modal_vs_fem:.2g} % at worst "
            f"({worst_c.case}). The printed equations' peak deflections differ most from the consistent ones in "
            f"the {big[1]}: {big[2]:.3g} times the consistent peak (FEM, both).")
