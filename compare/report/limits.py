"""Section 7, the limits of the model: the small-deflection range, the orders beyond the first
against the exact model, and the model's warnings of every run."""

import pandas as pd

from ...arm import cases
from ...arm.run import SMALL_DEFLECTION
from .exact import growth
from .words import NOT_INSTALLED, listing, pct

#: The cases whose rate steps are set against their ramped variants: rotation in one plane, the other, both.
RATE_STEP_CASES = ("case1", "case2", "case3")
#: What ``order = 2`` and ``order = 3`` add (docs/theory.md section 8).
ORDER_TERMS = ("`order = 2` adds those terms (the axial force of the first-order accelerations, the rotating frame's "
               "effects of the foreshortening, and the mass's axial inertia on the arm up to it), `order = 3` the "
               "sagged arm's own stiffening (docs/theory.md section 8).")


def limits_table(impact):
    """The peak tip deflection of every preset variant of the errata study, against L."""
    rows = []
    for r in impact[impact.switch == "all"].itertuples():
        L = cases.get(r.case).arm.L
        rows.append(dict(case=r.case, ramp=r.ramp, start=r.start, formulation=r.formulation, peak_tip=r.peak_tip,
                         peak_over_L=r.peak_tip / L, beyond=r.peak_tip / L > SMALL_DEFLECTION))
    return pd.DataFrame(rows).sort_values("peak_over_L", ascending=False)


def range_text(df):
    """The small-deflection range against what the printed equations reach here."""
    text = ("Both formulations are linear in the deflections: they hold while the deflection is small against "
            f"the arm's length L (flexarm warns past {100 * SMALL_DEFLECTION:g} % of L")
    paper = df[df.formulation == "paper"]
    if len(paper):
        top = paper.loc[paper.peak_over_L.idxmax()]
        text += (f"; the paper's printed equations reach {top.peak_over_L:.2g} L here at most ({top.case}), "
                 + ("within it" if top.peak_over_L <= SMALL_DEFLECTION else "past it"))
    return text + "). The peak tip deflection |(v, w)| of every variant of the errata study, per formulation:"


def limits_text(df):
    """Which variants leave the range, the Yau-Fung validation's, and the rate steps' share of the peak."""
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
    steps = df[df.case.isin(RATE_STEP_CASES) & (df.formulation == "consistent") & (df.start == "straight")]
    if len(steps):
        sharp, ramped = steps[steps.ramp.isna()], steps[steps.ramp.notna()]
        if len(sharp) and len(ramped):
            a, b = sharp.peak_tip.max(), ramped.peak_tip.max()
            ramps = listing([f"{r:g} s" for r in dict.fromkeys(ramped.ramp)])
            text.append(f"The rate steps of {listing(list(dict.fromkeys(steps.case)))} (velocities switched on and "
                        f"off at once) give up to {a:.3g} m at the tip in the consistent formulation; with {ramps} "
                        f"ramps {b:.3g} m, "
                        + (f"{a / b:.2g} times less" + (": the impulses of the idealized motion, not the motion itself, "
                                                        "set the peak." if a > 2 * b else ".")
                           if a >= b else f"{b / a:.2g} times more: the steps do not set the peak."))
    return " ".join(text)


def orders_intro(origin, n, dt):
    """The orders study's introduction: what section 6's fit (``origin``, None where not run)
    says of the gap, and what the orders add."""
    if origin is None:
        head = ("Where the gap of section 6 with the arm's weight comes from is not fitted in this report. The "
                "first-order equations leave out the product of the static sag and the motion: ")
    elif growth(origin.attrs["exponents"]) == "bilinear":
        head = ("The gap of section 6 with the arm's weight grows like g and like the turning: it is the product of "
                "the static sag and the motion, which the first-order equations leave out. ")
    else:
        e = origin.attrs["exponents"]
        head = (f"The gap of section 6 with the arm's weight grows like g^{e[('gravity', 'v')]:.2f} and the turning^"
                f"{e[('motion', 'v')]:.2f} (tip v): not like the product of the static sag and the motion alone, "
                "which the first-order equations leave out. ")
    return (head + ORDER_TERMS + f" Each against the exact model ({n} elements, dt = {dt:g} s), static start, "
            "the linear solvers at section 6's settings; `gravity` scales g in both models; `v_rel`, `w_rel` are "
            "max |linear - exact| over the run relative to the exact run's peak.")


def orders_text(df, rough=False):
    """What the orders study shows, from its numbers (``rough``: the paper's own runs)."""
    if rough:
        worst = df.groupby("order").tip.max()
        change = df[df.order > 1].peak_change.abs()
        big = df.loc[change.idxmax()] if len(change) else None
        return ("On the paper's own runs the largest gap (primary measure) is " + ", ".join(
            f"{pct(e)} at order {k}" for k, e in worst.items()) + "."
            + (f" The terms beyond first order change the peak tip deflection by at most {pct(change.max())} "
               f"({big.case}, {big.solver}, order {big.order})." if big is not None else ""))
    out = []
    for (weight, g), rows in df.groupby(["beam_weight", "gravity"]):
        worst = rows.groupby("order")[["v_rel", "w_rel"]].max().max(axis=1)
        title = f"{'with' if weight else 'without'} the arm's weight" + (f", g x{g:g}" if g != 1.0 else "")
        out.append(f"{title.capitalize()}, the largest gap is " + ", ".join(
            f"{pct(e)} at order {k}" for k, e in worst.items()) + ".")
    both = df.pivot_table(index=["case", "beam_weight", "gravity", "order"], columns="solver", values="tip").dropna()
    if {"modal", "fem"} <= set(both.columns) and len(both):
        apart = (both.modal - both.fem).abs().groupby(level="order").max()
        out.append("Where both ran, modal and FEM gaps differ by " + ", ".join(
            f"{pct(e)} at order {k}" for k, e in apart.items()) + " of the peak (primary measure).")
    cost = df.groupby(["solver", "order"]).linear_ms.median()
    for solver in cost.index.get_level_values(0).unique():
        c = cost[solver]
        if 1 in c and len(c) > 1:
            out.append(f"A {solver} step costs " + ", ".join(f"{c[k] / c[1]:.2g}x at order {k}" for k in c.index
                                                               if k != 1) + " that of order 1.")
    return " ".join(out)


def own_error_text(rough, own):
    """The paper's runs' gaps at the highest order against the exact model's own time error ``own``."""
    top = rough.order.max()
    at3 = rough[rough.order == top].tip.max()
    return (f" Halving the exact model's dt moves these runs by up to {pct(own)} (section 6), so at order {top} "
            f"the gaps (at most {pct(at3)}) are "
            + ("within the exact model's own time error." if at3 <= own else
               "of the size of the exact model's own time error: they no longer tell the two models apart."
               if at3 <= 2 * own else "still larger than its own error."))


def write_orders(doc, plan, results):
    """Section 7's orders study: the linear model at orders 1-3 against the exact one."""
    if not plan.exact.get("orders"):
        return
    o = plan.exact["orders"]
    doc.heading("Beyond first order", 3)
    r = results.exact
    if r is None:
        doc.text(NOT_INSTALLED)
        return
    df = r.orders
    doc.text(orders_intro(r.origin, o["settings"]["n_elements"], o["settings"]["dt"]))
    table = df.pivot_table(index=["case", "beam_weight", "gravity", "solver"], columns="order",
                           values=["v_rel", "w_rel"]).sort_index()
    table.columns = [f"{c} order {k}" for c, k in table.columns]
    doc.table("orders", table.reset_index())
    doc.text(orders_text(df))
    rough = r.rough_orders
    if rough is not None:
        none = f"{listing(list(o['no_exact']))} have none, so only their peaks appear" if o["no_exact"] else ""
        doc.text("The paper's own runs (straight start, rate steps, Yau-Fung), against section 6's exact runs of them "
                 f"(whose own time error there is given in section 6{'; ' + none if none else ''}): the gaps at "
                 "each order, and the peak tip deflection |(v, w)| of the linear model at each order relative to "
                 "order 1 (`peak_change`), modal.")
        first_order = rough[rough.order == 1].set_index(["case", "solver"]).peak_tip
        rough = rough.assign(peak_change=rough.peak_tip / first_order.loc[list(zip(rough.case, rough.solver))].values - 1)
        table = rough.pivot_table(index=["case", "solver"], columns="order", values=["tip", "peak_change"])
        table.columns = [f"{c} order {k}" for c, k in table.columns]
        table = table.drop(columns="peak_change order 1")
        doc.table("orders_paper_runs", table.reset_index())
        doc.text(orders_text(rough, rough=True) + own_error_text(rough, r.rough.exact_error.max()))


def write(doc, plan, results):
    """Section 7 from ``results.errata`` (its presets' peaks), ``results.exact`` and ``results.warned``."""
    doc.heading("7. Limits of the model")
    df = limits_table(results.errata)
    doc.text(range_text(df))
    doc.table("limits", df)
    doc.text(limits_text(df))
    write_orders(doc, plan, results)
    if results.warned:
        doc.text(f"The runs of this report raised {len(results.warned)} distinct warnings of the model's range "
                 "(each names its run):")
        doc.table("model_warnings", pd.DataFrame({"warning": list(results.warned)}))
