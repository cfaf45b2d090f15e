"""Section 6, against the geometrically exact model: the linear model's gaps, where they come
from, and the exact model's own convergence."""

import math

import numpy as np

from ...arm.spec import RunSpec
from .plan import EXACT_CONVERGENCE_CASE, EXACT_SOLVER
from .words import NOT_INSTALLED, integrator, pct

#: A gap is the model's, not a discretization's, where modal and FEM agree on it to this fraction of it.
SAME_GAP = 0.1


def error_at(df, name, value):
    """A convergence study's error at ``value`` of its parameter: its row's, or the reference's
    own estimate if ``value`` is the reference (NaN if neither)."""
    rows = df[np.isclose(df[name].astype(float), value)]
    if len(rows):
        return float(rows.tip.iloc[0])
    return df.attrs["reference_error"] if f"{name}={value!r}" in df.attrs["reference"] else math.nan


def gaps_text(df):
    """What the smooth cases' gaps show, from their numbers."""
    parts = []
    for weight, title in ((False, "Without the arm's weight"), (True, "With the arm's weight")):
        rows = df[df.beam_weight == weight]
        if not len(rows):
            continue
        v, w = rows.loc[rows.v_rel.idxmax()], rows.loc[rows.w_rel.idxmax()]
        parts.append(f"{title} the linear model is within {pct(v.v_rel)} (tip v, {v.case}) and {pct(w.w_rel)} "
                     f"(tip w, {w.case}) of the exact peaks.")
    text = " ".join(parts)
    weightless, weighing = df[~df.beam_weight], df[df.beam_weight]
    if len(weightless) and len(weighing):
        a, b = weightless.tip.max(), weighing.tip.max()
        text += (f" The arm's weight makes the largest gap {b / a:.2g} times as large: the first-order equations "
                 f"describe the sagged arm {'less well than' if b > a else 'as well as or better than'} the "
                 f"weightless one (largest primary measure {pct(b)} against {pct(a)}).")
    modal, fem = df[df.solver == "modal"], df[df.solver == "fem"]
    if len(modal) and len(fem):
        both = df.pivot_table(index=["case", "beam_weight"], columns="solver", values="tip").dropna()
        apart = float(np.max(np.abs(both.modal - both.fem))) if len(both) else math.nan
        if apart <= SAME_GAP * both[["modal", "fem"]].min(axis=1).min():
            text += f" Modal and FEM give the same gaps to {pct(apart)} of the peak: the gap is the model's, not a discretization's."
        else:
            text += (f" Modal and FEM gaps differ by up to {pct(apart)} of the peak, more than {SAME_GAP:g} of the "
                     "smallest gap: part of the gap is a discretization's, not the model's.")
        text += (f" A step of the exact model costs {df.exact_ms.median():.2g} ms (median), against "
                 f"{modal.linear_ms.median():.2g} ms for the modal and {fem.linear_ms.median():.2g} ms for the FEM "
                 "solver at this section's settings.")
    return text


def origin_text(df):
    """The fit of the gap's growth with g and the turning, and what it says."""
    e = df.attrs["exponents"]
    text = (f"The absolute gap of tip v grows like g^{e[('gravity', 'v')]:.2f} and like the turning^"
            f"{e[('motion', 'v')]:.2f}; that of tip w like g^{e[('gravity', 'w')]:.2f} and the turning^"
            f"{e[('motion', 'w')]:.2f} (fitted over the factors in the table).")
    kind = growth(e)
    if kind == "bilinear":
        text += (" For tip v both are near 1: the gap is a term the first-order equations leave out that is bilinear in the "
                 "static sag and the motion (second order in the deflections, but growing like g, not g^2): the "
                 "axial force of the turning acting on the sagged slopes and the Coriolis effects of the arm's "
                 "foreshortening. It is not a geometric nonlinearity of the motion alone, which would grow like the "
                 "turning squared.")
    elif kind == "motion":
        text += " The gap grows faster than the motion: a nonlinearity in the motion itself."
    elif kind == "gravity":
        text += " The gap grows like g squared: the sagged arm's own geometric stiffening."
    else:
        text += " Neither a term bilinear in sag and motion nor a pure nonlinearity of either explains it alone."
    return text


def growth(exponents):
    """What the fitted exponents of tip v's gap say: 'bilinear' (both near 1: the product of the sag
    and the motion), 'motion' (faster than the motion), 'gravity' (like g squared) or None."""
    g, m = exponents[("gravity", "v")], exponents[("motion", "v")]
    if 0.7 < g < 1.4 and 0.7 < m < 1.4:
        return "bilinear"
    return "motion" if m >= 1.6 else "gravity" if g >= 1.6 else None


def write(doc, plan, results):
    """Section 6 from ``results.exact`` (None: Exudyn not installed)."""
    doc.heading("6. Against the geometrically exact model")
    r = results.exact
    if r is None:
        doc.text(NOT_INSTALLED)
        return
    x = plan.exact
    n, dt = x["settings"]["n_elements"], x["settings"]["dt"]
    case = r.smooth.case.iloc[0]
    exact_spec, linear = RunSpec(case, EXACT_SOLVER, **x["settings"]), RunSpec(case, "modal", **x["linear"]["modal"])
    doc.text("The modal and FEM solvers share one linear, small-deflection model; their agreement (section 2) "
             "proves the discretizations, not the model. Here the same cases run in a geometrically exact flexible "
             f"multibody model (`flexarm.multibody`: Exudyn's ANCF cable elements, {n} of them, extensible, exact "
             "kinematics, the moving mass a point mass jointed to the material point under it; "
             f"{integrator(exact_spec)}, dt = {dt:g} s), against the consistent linear model (modal "
             f"{x['linear']['modal']['n_modes']} modes, FEM {x['linear']['fem']['n_elements']} elements, "
             f"{integrator(linear)}, dt = {x['linear']['modal']['dt']:g} s). The exact run is the reference: `v_rel`, "
             "`w_rel` are max |linear - exact| over the run relative to the exact run's peak, `tip` the primary measure.")
    doc.heading("The smooth cases, static start", 3)
    doc.table("exact_gaps", r.smooth, ["case", "beam_weight", "solver", "tip", "v_rel", "w_rel", "v_peak", "w_peak",
                                       "exact_ms", "linear_ms"])
    doc.text(gaps_text(r.smooth))
    if r.origin is not None:
        doc.heading(f"Where the gap comes from ({r.origin.attrs['case']}, the arm's weight)", 3)
        doc.table("exact_origin", r.origin)
        doc.text(origin_text(r.origin))
    if r.rough is not None:
        rough = r.rough
        doc.heading("The paper's own runs: rate steps, the straight start, Yau-Fung", 3)
        doc.table("exact_paper_runs", rough, ["case", "start", "solver", "tip", "v_rel", "w_rel", "v_peak", "w_peak",
                                              "exact_error"])
        worst = rough.loc[rough.tip.idxmax()]
        doc.text(f"As the paper runs them (straight start, the arm's weight, the rate steps' impulses), the linear "
                 f"model is {pct(rough.tip.min())} to {pct(rough.tip.max())} of the exact peak away "
                 f"(primary measure; worst {worst.case}, whose exact peak tip v is {worst.v_peak:.3g} m, "
                 f"w {worst.w_peak:.3g} m). The impulses excite every mode, and the exact model's own time error "
                 f"is larger here: halving its dt changes it by up to {pct(rough.exact_error.max())} "
                 "(`exact_error`), so these gaps hold to about that.")
    doc.heading(f"The exact model's own convergence ({EXACT_CONVERGENCE_CASE}, the arm's weight, static start)", 3)
    for name, df in (("exact_mesh", r.mesh), ("exact_dt", r.dt)):
        doc.table(name, df, [c for c in ("n_elements", "dt", "tip", "v_rel", "w_rel", "difference", "order",
                                         "seconds") if c in df])
    doc.text(own_error_text(r.smooth, error_at(r.mesh, "n_elements", n), error_at(r.dt, "dt", dt)))


def own_error_text(smooth, mesh_error, dt_error):
    """The exact model's own error at the section's settings against the gaps it measures."""
    worst = max(mesh_error, dt_error)
    close = smooth[smooth.tip < 10 * worst].drop_duplicates(["case", "beam_weight"])
    return (f"At the section's settings the exact model's own error is about {mesh_error:.2g} of its peak from the "
            f"elements and {dt_error:.2g} from the time step (measured on {EXACT_CONVERGENCE_CASE} only). "
            + ("Every gap above is more than ten times larger: the gaps are the linear model's, not the exact "
               "model's discretization." if not len(close) else
               "The gaps of " + ", ".join(f"{r.case} ({'with' if r.beam_weight else 'without'} the arm's weight, "
                                          f"{r.tip:.2g})" for r in close.itertuples())
               + " are less than ten times that: they carry the exact model's own error."))
