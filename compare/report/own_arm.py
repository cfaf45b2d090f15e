"""Section 9 (10 after the solvers named by ``--solvers``), the arm of your own: what each of the
arm's own properties (docs/theory.md section 9) does to a paper case, by modal and FEM, and the
linear model against the geometrically exact one with each."""

from functools import partial

from .. import arms, plots
from .words import NOT_INSTALLED, change, listing, pct

#: Modal and FEM carry a property alike where they agree to this fraction of the peak on its variant.
AGREE = 0.01
#: A damped variant damps the residual vibration where its run's last second keeps less than this
#: fraction of what the paper's arm's keeps.
DAMPS = 0.95
#: A frequency is kept where it moves by less than this fraction.
SAME_F = 1e-3
#: A property keeps the case within the linear model's reach where its gap to the exact model is at
#: most this many times the paper's arm's.
SAME_REACH = 2.0
#: The variants that damp (each sets a damping property).
DAMPED = tuple(v for v, fields in arms.ARMS.items() if {"structural_damping", "viscous_damping"} & set(fields))

#: The results this section reads (:mod:`.drafts` draws its figures once they are computed).
READS = ("own_arm",)


def name(arm):
    """A variant in words: 'the paper's arm', or the arm variant's words."""
    return "the paper's arm" if arm is None or arm != arm else arms.WORDS.get(arm, arm)


def number(results):
    """The section's number: 9, or 10 after section 9 of the solvers named by ``--solvers``."""
    return 10 if getattr(results, "outside", None) is not None else 9


def _reference(df):
    """The rows of the last solver (the reference of ``vs``), indexed by arm (None: 'paper')."""
    last = df[df.solver == df.solver.iloc[-1]]
    return last.set_index(last.arm.fillna("paper"))


def effects_text(df):
    """What each property alone does to the case, from the reference solver's rows."""
    ref = _reference(df)
    if "paper" not in ref.index:
        return ""
    paper, solver = ref.loc["paper"], df.solver.iloc[-1]
    parts = []
    for arm, r in ref.drop("paper").iterrows():
        shift = r.f1 / paper.f1 - 1.0
        f1 = (f"keeps the frequency (within {pct(SAME_F)})" if abs(shift) < SAME_F else
              f"{'lowers' if shift < 0 else 'raises'} the frequency by {100 * abs(shift):.3g} % to {r.f1:.4g} Hz")
        parts.append(f"{name(arm)} changes the peak tip deflection {change(r.peak_change)} and the residual vibration "
                     f"{change(r.free_change)}, and {f1}")
    if not parts:
        return ""
    return (f"Against the paper's arm ({solver}; the final pose's lowest natural frequency {paper.f1:.4g} Hz): "
            + "; ".join(parts) + ".")


def damping_text(df):
    """Whether each damped variant damps the residual vibration, from ``kept`` against the paper's arm's."""
    ref = _reference(df)
    damped = [a for a in DAMPED if a in ref.index]
    if "paper" not in ref.index or not damped:
        return ""
    paper = ref.loc["paper"].kept
    if not paper == paper:
        return ""
    parts, none = [], []
    for arm in damped:
        kept = ref.loc[arm].kept
        zeta = ref.loc[arm].zeta1
        (parts if kept < DAMPS * paper else none).append(f"{name(arm)} ({kept:.2g}; the lowest mode's damping "
                                                         f"ratio {pct(zeta)})")
    tail = df.attrs.get("tail", 1.0)
    text = (f"In the run's last {tail:g} s the residual vibration keeps {paper:.2f} of its amplitude in the free "
            f"vibration's first {tail:g} s with the paper's arm")
    if parts:
        text += f"; the damping lowers that to {listing(parts)}"
    if none:
        text += f"; {listing(none)} {'does' if len(none) == 1 else 'do'} not damp it measurably (within " \
                f"{100 * (1 - DAMPS):g} % of the paper's arm's)"
    return text + "."


def agreement_text(df):
    """How far modal and FEM are apart on each variant, and whether they carry every property alike."""
    solvers = list(dict.fromkeys(df.solver))
    if len(solvers) < 2:
        return ""
    first = df[df.solver == solvers[0]]
    own = first[first.arm.notna()]
    paper = first[first.arm.isna()]
    text = f"The {solvers[0]} and {solvers[-1]} runs are " + (f"{pct(paper.vs.iloc[0])} of the peak apart on the "
                                                              "paper's arm" if len(paper) else "")
    if not len(own):
        return text + " (primary measure)."
    worst = own.loc[own.vs.idxmax()]
    text += f"{' and' if len(paper) else ''} at most {pct(worst.vs)} with an arm of your own ({name(worst.arm)}; primary measure)."
    past = own[own.vs > AGREE]
    if len(past):
        text += (f" On {listing([name(a) for a in past.arm])} they differ by more than {pct(AGREE)}: the two "
                 "discretizations carry that property differently, and a transcription slip is not ruled out "
                 "until the difference is explained.")
    else:
        text += (f" Within {pct(AGREE)} on every arm of your own: the two discretizations of each property's terms, "
                 "written independently, carry the same physics.")
    return text


def exact_text(df):
    """The linear model's gaps to the exact one with each property, against the paper's arm's."""
    if df is None or not len(df):
        return ""
    worst = df.groupby("arm", dropna=False).tip.max()
    index = worst.index.to_series().fillna("paper")
    worst.index = index
    if "paper" not in worst.index:
        return ""
    paper = worst["paper"]
    others = worst.drop("paper")
    text = f"Without the arm's weight the linear model is within {pct(paper)} of the exact peaks on the paper's arm"
    if not len(others):
        return text + "."
    top = others.idxmax()
    text += f" and within {pct(others.max())} with each property (the largest with {name(top)})."
    wide = others[others > SAME_REACH * paper]
    if len(wide):
        text += (f" {listing([name(a) for a in wide.index]).capitalize()} {'widens' if len(wide) == 1 else 'widen'} "
                 f"the gap past {SAME_REACH:g} times the paper's arm's: there the first-order equations describe the "
                 "arm less well.")
    else:
        text += (f" No property widens the gap past {SAME_REACH:g} times the paper's arm's: the linear model "
                 "describes each as well as it does the paper's arm.")
    return text


def table(df):
    """The section's table: the variants in words."""
    view = df.copy()
    view.insert(0, "variant", [name(a) for a in view.arm])
    return view


def write(doc, plan, results):
    """The section from ``results.own_arm`` (None: the plan has no such section)."""
    r = getattr(results, "own_arm", None)
    if r is None:
        return
    doc.heading(f"{number(results)}. The arm of your own")
    df = r.effects
    a = df.attrs
    runs = listing([f"{s} ({n} {'modes' if s == 'modal' else 'elements'}, dt = {dt:g} s)"
                    for s, (n, dt) in a["runs"].items()])
    own = [f"{name(v)} (`{v}`)" for v in dict.fromkeys(df.arm) if v is not None and v == v]
    variants = "the paper's arm" + (f", then {listing(own)}" if own else " only")
    doc.text(f"What each of the arm's own properties (docs/theory.md section 9) does to {a['case']} ({a['start']} "
             f"start, {a['formulation']} formulation, moving {a['moving']}): {variants}; "
             f"{runs}, Newmark. `peak_tip` is the largest tip deflection |(v, w)| (m); `free` the residual vibration, "
             "the largest distance of the tip from the final pose's static equilibrium after the motion stops (m); "
             "`kept` the amplitude in the run's last second over that in the free vibration's first; `f1` and "
             "`zeta1` the final pose's lowest natural frequency (Hz) and its damping ratio (frozen-time, at rest); "
             "`peak_change` and `free_change` against the same solver's "
             "run of the paper's arm; `vs` the primary measure against the FEM run.")
    if a.get("left_out"):
        doc.text(f"Not run: {listing([name(v) for v in a['left_out']])} (a solver here does not model "
                 "its properties).")
    doc.text(" ".join(t for t in (effects_text(df), damping_text(df), agreement_text(df)) if t))
    if r.runs:
        groups = {}
        for (arm, solver), response in r.runs.items():
            groups.setdefault(arm, []).append(response)
        doc.figure("own_arm", partial(plots.own_arm, [(name(arm), rs) for arm, rs in groups.items()],
                                                    f"{a['case']}, {a['start']} start: each arm variant against the "
                                                    "paper's arm (grey), " + " (thin) and ".join(a["runs"]) + " (thick)"),
                   f"{a['case']} with each arm of your own: tip deflections, modal thin, FEM thick")
    doc.table("own_arm", table(df), ["variant", "solver", "peak_v", "peak_w", "peak_tip", "free", "kept", "f1",
                                     "zeta1", "peak_change", "free_change", "vs"])
    doc.heading("Against the geometrically exact model", 3)
    if r.exact is None:
        doc.text(NOT_INSTALLED if (plan.own_arm or {}).get("exact") else "Not run in this report (its plan leaves "
                 "out the exact model's runs: `flexarm reproduce` without `--quick` has them).")
        return
    doc.text(f"The weightless {a['case']} (static start) with the paper's arm and each property the exact model "
             "models, against the exact model as in section 6 (its settings there).")
    doc.table("own_arm_exact", table(r.exact), ["variant", "solver", "tip", "v_rel", "w_rel", "v_peak", "w_peak"])
    doc.text(exact_text(r.exact))
    if r.exact.attrs.get("left_out"):
        doc.text(f"Not run against it: {listing([name(v) for v in r.exact.attrs['left_out']])} (the exact model does "
                 "not model its properties).")

