"""What each error in the paper's printed equations changes, and the paper's own findings checked.

The switches E1-E6 (:data:`flexarm.arm.formulation.SWITCHES`) are flipped one at a time from
``paper`` towards ``consistent`` and reverted one at a time from ``consistent``; both presets
and all six together bracket them. Every study here runs one solver at one discretization
(default: modal, 8 modes, dt = 1e-3 s, Newmark), given as keyword arguments of RunSpec.
"""

import pandas as pd

from ..arm import cases
from ..arm.formulation import SWITCHES
from ..arm.spec import RunSpec
from . import measures
from .agreement import label
from .sweep import sweep

#: The discretization of the errata studies (RunSpec keywords): the paper's method.
RUN = dict(solver="modal", n_modes=8, dt=1e-3, integrator="newmark")


def _spec(name, formulation, ramp=None, start=None, moving="mass", run=None):
    case = cases.get(name, ramp=ramp, start=start)
    return RunSpec(case, formulation=formulation, moving=moving, **(RUN if run is None else run))


def flips():
    """(formulation, base, switch) of every run of the impact study: each switch flipped alone
    from each preset, and the other preset (all six at once)."""
    out = [("paper", "paper", None), ("consistent", "consistent", None),
           ("consistent", "paper", "all"), ("paper", "consistent", "all")]
    out += [(f"paper+{e}", "paper", e) for e in SWITCHES] + [(f"consistent-{e}", "consistent", e) for e in SWITCHES]
    return out


def impact(names=None, starts=("straight", "static"), ramps=(None, 0.5), moving="mass", run=None,
           **sweep_options):
    """The change each switch makes to the peak tip deflections and the free-vibration amplitude.

    Parameters
    ----------
    names : sequence of str, path or Case, optional
        Cases (default: every registered one): names, TOML case files or Cases, each run as
        defined (a user's case named like a registered one is labelled so); a ramp applies to
        the cases with rate steps.
    starts, ramps : sequences
        The variants of each case.
    run : dict, optional
        RunSpec keywords of the discretization (default :data:`RUN`).

    Returns
    -------
    pandas.DataFrame
        Per case, ramp, start and switch (``all``: the other preset; no row for the presets
        themselves): ``base`` (the preset it starts from), ``formulation``, the peaks
        (:func:`~flexarm.compare.measures.peaks`), their changes relative to the base's
        (``d_peak_tip``, ``d_peak_v``, ``d_peak_w``, ``d_free_v``, ``d_free_w``; +0.1 is 10 % larger) and
        ``tip``, the primary measure of the response against the base's.
    """
    given = [cases.get(n) for n in (cases.names() if names is None else names)]        # by content, not by name
    given = [(c.name if cases.registered(c) else c, label(c), c.motion.rate_steps) for c in given]
    variants = [(c, name, r, s) for c, name, steps in given for r in ramps if r is None or steps for s in starts]
    plan = flips()
    specs = [_spec(c, f, r, s, moving, run) for c, _, r, s in variants for f, _, _ in plan]
    done = iter(sweep(specs, **sweep_options))
    rows = []
    for _, name, r, s in variants:
        results = {f: next(done) for f, _, _ in plan}
        for f, base, switch in plan:
            if switch is None:
                continue
            p, b = measures.peaks(results[f]), measures.peaks(results[base])
            row = dict(case=name, ramp=r, start=s, switch=switch, base=base, formulation=f, **p)
            row.update({f"d_{k}": p[k] / b[k] - 1.0 if b[k] > 0 else float("nan")
                        for k in ("peak_tip", "peak_v", "peak_w", "free_v", "free_w")})
            row["tip"] = measures.errors(results[f], results[base])["tip"]
            rows.append(row)
    df = pd.DataFrame(rows)
    df.attrs.update(run=dict(RUN if run is None else run), moving=moving)
    return df


#: The paper's qualitative findings (its section 4.2 and conclusions 2-4): (claim, the runs it
#: compares as (case, moving), the quantity, and the order it asserts, largest first).
FINDINGS = (
    ("case 3's tip v is larger than cases 1 and 2's (Fig. 4)", "peak_v", [("case3", "mass")],
     [("case1", "mass"), ("case2", "mass")]),
    ("case 3's tip w is larger than cases 1 and 2's (Fig. 4)", "peak_w", [("case3", "mass")],
     [("case1", "mass"), ("case2", "mass")]),
    ("case 4, t > 8 s: tip w falls as theta grows (Fig. 5a)", "free_w", [("case4a", "mass")],
     [("case4b", "mass")], [("case4c", "mass")]),
    ("case 4, t > 8 s: tip v rises as theta grows (Fig. 5b)", "free_v", [("case4c", "mass")],
     [("case4b", "mass")], [("case4a", "mass")]),
    ("case 5, t > 8 s: tip w of the moving mass is larger than of the moving load (Fig. 6)", "free_w",
     [("case5", "mass")], [("case5", "load")]),
    ("case 5, t > 8 s: tip v of the moving load is larger than of the moving mass (Fig. 6)", "free_v",
     [("case5", "load")], [("case5", "mass")]),
)


def findings(formulations=("paper", "consistent"), starts=("straight", "static"), run=None, **sweep_options):
    """Each of :data:`FINDINGS` checked, never forced, for every formulation and start.

    Returns
    -------
    pandas.DataFrame
        Per finding, formulation and start: ``holds`` (bool) and ``values``, the quantity of
        each run in the claimed order (m), as text.
    """
    keys = sorted({k for _, _, *groups in FINDINGS for g in groups for k in g})
    combos = [(f, s) for f in formulations for s in starts]
    specs = [_spec(c, f, start=s, moving=m, run=run) for f, s in combos for c, m in keys]
    done = iter(sweep(specs, **sweep_options))
    rows = []
    for f, s in combos:
        peaks = {k: measures.peaks(next(done)) for k in keys}
        for claim, quantity, *groups in FINDINGS:
            values = [[peaks[k][quantity] for k in g] for g in groups]
            holds = all(min(a) > max(b) for a, b in zip(values[:-1], values[1:]))
            text = " > ".join(" / ".join(f"{c}{' load' if m == 'load' else ''} {peaks[(c, m)][quantity]:.4g}" for c, m in g) for g in groups)
            rows.append(dict(finding=claim, formulation=f, start=s, quantity=quantity, holds=holds, values=text))
    df = pd.DataFrame(rows)
    df.attrs.update(run=dict(RUN if run is None else run))
    return df
