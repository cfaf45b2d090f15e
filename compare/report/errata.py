"""Section 4, the errata: each switch flipped alone, its impact on the response."""

from functools import partial

import pandas as pd

from ...arm.formulation import SWITCHES
from .. import plots
from .words import change, label, share, variants

#: The results this section reads (:mod:`.drafts` draws its figures once they are computed).
READS = ("errata",)


def summary(df):
    """Per switch (and ``all``, the other preset): its largest and median impact and where."""
    lines = []
    for switch in list(SWITCHES) + ["all"]:
        s = df[df.switch == switch]
        if not len(s):
            continue
        row = s.loc[s.tip.idxmax()]
        where = f"{label(row.case, row.ramp)}, {row.start} start, from {row.base}"
        what = SWITCHES.get(switch, "all six at once (the other preset)")
        lines.append(dict(switch=switch, what=what, largest_tip=row.tip, d_peak_tip=row.d_peak_tip, where=where,
                          median_tip=s.tip.median()))
    return pd.DataFrame(lines)


def write(doc, plan, results):
    """Section 4 from ``results.errata``."""
    df = results.errata
    doc.heading("4. The errata")
    run = df.attrs["run"]
    doc.text(f"Each erratum switch flipped alone from `paper` (towards consistent) and reverted alone from "
             f"`consistent`, on {variants(df, ('case', 'start', 'ramp'))} (modal, {run['n_modes']} "
             f"modes, dt = {run['dt']:g} s, {run['integrator']}). `d_peak_tip` is the change of the peak tip "
             "deflection |(v, w)| relative to the preset's (+0.1: 10 % larger); `tip` the primary measure of the "
             "whole response against the preset's. `all` is the other preset.")
    doc.figure("errata", partial(plots.errata, df), "Each switch's ratio of the peak tip deflection to its preset's", ("svg",))
    table = summary(df)
    doc.table("errata_summary", table)
    for r in table.itertuples():
        if r.largest_tip == 0.0:
            doc.text(f"**{r.switch}** ({r.what}) changes nothing on these variants.")
            continue
        doc.text(f"**{r.switch}** ({r.what}) changes the response by up to {share(r.largest_tip)} "
                 f"({r.where}; the peak itself {change(r.d_peak_tip)}), the median over all variants "
                 f"{share(r.median_tip)}.")
    doc.table("errata_impact", df, ["case", "ramp", "start", "base", "switch", "d_peak_tip", "d_peak_v", "d_peak_w",
                                    "d_free_v", "d_free_w", "tip"])
