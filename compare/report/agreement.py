"""Section 2, modal vs FEM agreement on the thresholds' variants."""

from ..agreement import row_name
from .words import span, variants


def margins(df):
    """The thresholds' margins in words, computed: 'each limit is 1.5 times the error measured when
    it was set' (or '1.5 to 1.6 times' where they differ at two digits); '' where no row has one."""
    rows = df[df.limit.notna() & (df.measured > 0)]
    if not len(rows):
        return ""
    ratio = span(rows.limit / rows.measured, ".2g")
    return f"; each limit is {ratio} times the error measured when it was set"


def verdict(df):
    """The agreement's verdict, from the rows' ``ok``: within every threshold, past some, or none checked."""
    checked = df[df.ok.notna()]
    failed = checked[checked.ok == False]                    # noqa: E712
    worst = df.loc[df.tip.idxmax()]
    head = (f"**{len(checked) - len(failed)} of {len(checked)} variants are within their thresholds"
            + (f", {len(failed)} past them" if len(failed) else "") + f".** The largest difference is "
            f"{100 * worst.tip:.3g} % ({row_name(worst)}, {worst.formulation}, {worst.moving}, {worst.start} start); "
            f"the median is {100 * df.tip.median():.2g} %.")
    if not len(checked):
        return head + (" No variant has a threshold at these settings: the two discretizations' difference is "
                       "measured here, not checked.")
    if len(failed):
        past = ", ".join(f"{row_name(r)} {r.formulation} {r.moving} {r.start} ({100 * r.tip:.3g} % > {100 * r.limit:.3g} %)"
                         for r in failed.itertuples())
        return head + (f" Past its threshold: {past}. There the two discretizations of the same equations disagree "
                       "by more than when the threshold was set: one of them, or a setting, has changed since, and "
                       "a transcription slip is not ruled out until the difference is explained.")
    return head + (" Two independent discretizations of the same equations agree to this level, so neither "
                   "transcription slipped; the differences are each method's own truncation at these settings "
                   "(section 3).")


def write(doc, plan, results):
    """Section 2 from ``results.agreement``."""
    df = results.agreement
    doc.heading("2. Modal vs FEM agreement")
    run = df.attrs["run"]
    doc.text(f"The variants ({variants(df)}): the modal run ({run['n_modes']} modes) against the FEM run ({run['n_elements']} "
             f"elements), both {run['integrator']} at dt = {run['dt']:g} s, the settings of flexarm's agreement "
             f"thresholds (`thresholds.toml`, shared with `flexarm compare --check` and the tests{margins(df)}). "
             "The primary measure `tip` is max |d_modal - d_fem| / max |d_fem|, d = (tip v, tip w); `free` is the "
             "same over the free vibration after the motion stops.")
    doc.text(verdict(df))
    doc.table("agreement", df, ["case", "ramp", "arm", "formulation", "moving", "start", "tip", "free", "v_rel",
                                "w_rel", "limit", "ok"])
