"""Section 8, motion design: the residual vibration that rest-to-rest moves of each profile and
duration leave on a paper-like arm."""

from functools import partial

from .. import plots
from ..residual import least, verdict
from .words import listing, span

#: The results this section reads (:mod:`.drafts` draws its figures once they are computed).
READS = ("residual",)


def agreement(df):
    """How far the solvers' tip amplitudes differ, in words: the largest relative difference of a
    row to the first solver's same row, or '' with one solver."""
    names = list(dict.fromkeys(df.solver))
    if len(names) < 2:
        return ""
    key = ["profile", "T"]
    first = df[df.solver == names[0]].set_index(key).tip
    parts = []
    for name in names[1:]:
        other = df[df.solver == name].set_index(key).tip
        both = first.index.intersection(other.index)
        rel = (other[both] - first[both]).abs() / first[both]
        at = rel.idxmax()
        parts.append(f"{name}'s tip amplitudes are within {100 * rel.max():.3g} % of {names[0]}'s (the largest "
                     f"difference at the {at[0]} move over T = {at[1]:g} s)")
    return "; ".join(parts) + "."


def ranking(df):
    """The profiles from least to most residual vibration at the longest duration, per the first
    solver, in words."""
    own = df[df.solver == df.solver.iloc[0]]
    longest = own[own["T"] == own["T"].max()].sort_values("tip")
    order = " < ".join(f"{r.profile} ({r.tip:.2g} m)" for r in longest.itertuples())
    return f"At the longest move, T = {longest['T'].iloc[0]:g} s, the profiles rank {order}."


def write(doc, plan, results):
    """Section 8 from ``results.residual``."""
    df = results.residual
    doc.heading("8. Motion design: residual vibration")
    a = df.attrs
    move = listing([f"{c} by {v:+.4g} {'m' if c == 's' else 'rad'}" for c, v in a["move"].items()])
    best = least(df)
    f1 = {r.solver: r.f1 for r in best.itertuples()}
    doc.text(f"How to move the arm: {a['case']}'s arm and its own net move ({move}, the mass where the case leaves "
             f"it) made rest to rest with each profile ({listing(list(dict.fromkeys(df.profile)))}) over T = "
             f"{span(df['T'], 'g')} s, from rest in the static equilibrium, with "
             f"{listing([f'{s} (f1 = {v:.4g} Hz)' for s, v in f1.items()])}, Newmark at dt = {a['dt']:g} s. The "
             f"residual amplitude is the largest distance of the tip from the static equilibrium at the final pose "
             f"over a hold of {a['hold_periods']:g} lowest periods (m): in v, in w and as the tip vector; f1 is the "
             "lowest frozen-time frequency at the final pose. For one mode it is |integral of a(t) exp(i omega t) "
             "dt| / omega, a(t) the move's acceleration: the cycloidal profile's zeros at T f1 = 2, 3, ..., the "
             "harmonic's at 1.5, 2.5, ..., the trapezoid's (acceleration time r T) at T f1 = k / r and k / (1 - r) "
             "(docs/compare.md).")
    doc.text(verdict(df) + " " + ranking(df) + (" " + agreement(df) if agreement(df) else ""))
    doc.figure("residual", partial(plots.residual, df), "Residual amplitude of the tip against T f1, per profile and solver")
    doc.table("residual", df, ["solver", "profile", "T", "T_f1", "v", "w", "tip"])
