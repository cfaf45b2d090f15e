"""What each property of an arm of your own does to a paper case (docs/theory.md section 9): the
case run with the paper's arm and with each arm variant of :mod:`.arms`, by modal and FEM (and
against the geometrically exact model, :func:`exact_gaps`).

Per variant and solver: the peak tip deflections, the residual vibration after the motion stops
(about the static equilibrium of the final pose, and how much of it the run's last second keeps),
the lowest frozen-time frequency of the final pose, and the two solvers' difference.
"""

import math
from dataclasses import replace

import numpy as np
import pandas as pd

from ..arm import cases, solvers
from ..arm.cases import Case
from ..arm.motion import Motion, Profile
from ..arm.spec import RunSpec
from . import arms, exact, measures
from .cache import opened
from .sweep import sweep

#: The variants of the study: the paper's arm (None), then every one of :data:`~.arms.ARMS`.
VARIANTS = (None, *arms.ARMS)
#: The solvers compared and their RunSpec fields: flexarm's defaults.
RUNS: dict[str, dict[str, object]] = {"modal": {}, "fem": {}}
#: The tail of the free vibration (s) whose amplitude, over that of the free vibration's first
#: ``TAIL`` seconds, is ``kept``: what the damping leaves of the residual vibration.
TAIL = 1.0


def final_pose(case):
    """``case``'s pose at its end held at rest, from its static equilibrium (a Case of 1 s)."""
    k = case.motion.evaluate(np.array([case.t_end]))
    end = Motion(*(Profile.constant(float(getattr(k, c)[0])) for c in ("s", "alpha", "theta")))
    return Case(f"{case.name} final pose", case.arm, end, 1.0, start="static", beam_weight=case.beam_weight)


def specs(case="case5", variants=VARIANTS, runs=None, start="static", formulation="consistent", moving="mass"):
    """The runs of :func:`effects` (its arguments): {(variant, solver): RunSpec}, the variants
    that every solver of ``runs`` models, in order."""
    runs = dict(RUNS if runs is None else runs)
    base = cases.get(case, start=start)
    return {(v, name): RunSpec(arms.with_arm(base, v), name, formulation=formulation, moving=moving, **fields)
            for v in modelled_by(runs, variants) for name, fields in runs.items()}


def _at_rest(spec, cache):
    """(lowest natural frequency (Hz), its damping ratio, the tip's static deflection (v, w) (m))
    of ``spec``'s final pose: its discretization's frozen-time modes at rest (``system(spec).modes``,
    docs/theory.md 9.6; the natural frequency ``|l|``, the damping ratio ``-Re(l) / |l|``) and its
    static equilibrium under gravity; kept in the run cache ``cache`` (a ``cache`` argument of
    :func:`effects`)."""
    store = opened(cache)
    kept = store.recalled("own-arm-at-rest", spec) if store is not None else None
    if kept is None:
        kept = _final_state(spec)
        if store is not None:
            store.keep("own-arm-at-rest", spec, kept)
    return kept


def _final_state(spec):
    from .residual import equilibrium
    pose = replace(spec, case=final_pose(spec.case))
    m = solvers.get(spec.solver).load("system")(pose).modes(0.0)
    lowest = int(np.flatnonzero(m.omega > 0.0)[0])
    return float(m.omega[lowest]) / (2.0 * math.pi), float(m.zeta[lowest]), equilibrium(pose)


def residual(response, rest, tail=TAIL):
    """The residual vibration of a run about ``rest`` (the tip's (v, w) at rest, m): its
    amplitude ``free`` (m, the largest |(v, w) - rest| after the motion stops) and ``kept``, the
    amplitude over the run's last ``tail`` seconds over that over the free vibration's first
    ``tail`` seconds (1: nothing damped; NaN if the free vibration is shorter than 2 ``tail``)."""
    t0, t = measures.rest_time(response), response.t
    d = np.hypot(response.tip_v - rest[0], response.tip_w - rest[1])
    free = d[t >= t0]
    if not free.size:
        return dict(free=math.nan, kept=math.nan)
    if t[-1] - t0 < 2 * tail:
        return dict(free=float(free.max()), kept=math.nan)
    first, last = d[(t >= t0) & (t <= t0 + tail)].max(), d[t >= t[-1] - tail].max()
    return dict(free=float(free.max()), kept=float(last / first) if first > 0 else math.nan)


def effects(case="case5", variants=VARIANTS, runs=None, start="static", formulation="consistent", moving="mass",
            **sweep_options):
    """``case`` with the paper's arm and each arm variant, by each solver of ``runs``.

    Parameters
    ----------
    case : str, path or Case
        The paper case (default case 5: no rate step, its free vibration from t = 8 s).
    variants : sequence of str or None
        Arm variants (:data:`~.arms.ARMS`; None: the paper's arm), the paper's arm first; those
        that a solver of ``runs`` does not model are left out (``attrs['left_out']``).
    runs : dict, optional
        Per solver its RunSpec fields (default :data:`RUNS`, flexarm's defaults).
    start, formulation, moving
        The case's start and the runs' formulation and moving.
    **sweep_options
        For :func:`~flexarm.compare.sweep.sweep`.

    Returns
    -------
    pandas.DataFrame
        One row per variant and solver: ``arm`` (None for the paper's arm), ``solver``, the
        peaks ``peak_v``, ``peak_w``, ``peak_tip`` (m), the residual vibration ``free`` (m) and
        ``kept`` (:func:`residual`), ``f1`` (Hz) and ``zeta1``, the final pose's lowest natural
        frequency and its damping ratio (frozen-time, at rest),
        ``peak_change`` and ``free_change`` (relative to the same solver's run of the paper's
        arm), ``vs`` (the primary measure of this solver's run against the last solver's,
        0 for the last); ``attrs``: ``case``, ``start``, ``formulation``, ``moving``, ``runs``
        (the RunSpecs' resolutions and dt, per solver), ``left_out`` and ``tail``.
    """
    runs = dict(RUNS if runs is None else runs)
    planned = specs(case, variants, runs, start, formulation, moving)
    left_out = [v for v in variants if v not in modelled_by(runs, variants)]
    variants, n = modelled_by(runs, variants), len(runs)
    done = sweep(list(planned.values()), **sweep_options)
    listed = list(planned.values())
    rows = []
    for i, v in enumerate(variants):
        group, group_specs = done[i * n:(i + 1) * n], listed[i * n:(i + 1) * n]
        for spec, r in zip(group_specs, group):
            f1, zeta1, rest = _at_rest(spec, sweep_options.get("cache", True))
            p = measures.peaks(r)
            rows.append(dict(arm=v, solver=spec.solver, peak_v=p["peak_v"], peak_w=p["peak_w"],
                             peak_tip=p["peak_tip"], **residual(r, rest), f1=f1, zeta1=zeta1,
                             vs=measures.errors(r, group[-1])["tip"]))
    df = pd.DataFrame(rows)
    paper = df[df.arm.isna()].set_index("solver")
    for column, of in (("peak_change", "peak_tip"), ("free_change", "free")):
        df[column] = [r[of] / paper.loc[r.solver, of] - 1.0 if len(paper) else math.nan for _, r in df.iterrows()]
    df.attrs.update(case=cases.get(case).name, start=start, formulation=formulation, moving=moving,
                    runs={s.solver: (s.resolution, s.dt) for s in listed[:n]}, left_out=left_out, tail=TAIL)
    return df


def exact_variants(case="case5", variants=VARIANTS, solver=exact.EXACT_SOLVER):
    """The weightless ``case`` (static start) with the paper's arm and each arm variant of
    ``variants`` that ``solver`` models: list of Case."""
    base = cases.get(case, start="static", beam_weight=False)
    return [arms.with_arm(base, v) for v in variants if arms.modelled(v, solver)]


def exact_gaps(case="case5", variants=VARIANTS, exact_settings=exact.EXACT, linear=exact.LINEAR, **sweep_options):
    """The linear solvers against the geometrically exact model on the weightless ``case`` with
    each arm variant the exact model models (:func:`exact_variants`): :func:`~.exact.gaps`'
    table with the column ``arm`` (None: the paper's arm) first."""
    chosen = [v for v in variants if arms.modelled(v, exact.EXACT_SOLVER)]
    variants_ = exact_variants(case, chosen)
    df = exact.gaps(variants_, exact=exact_settings, linear=linear, **sweep_options)
    per = len(linear)
    df.insert(0, "arm", [v for v in chosen for _ in range(per)])
    df.attrs.update(left_out=[v for v in variants if v not in chosen])
    return df


def modelled_by(names, variants=VARIANTS):
    """The variants every solver of ``names`` models, in their order."""
    return tuple(v for v in variants if all(arms.modelled(v, s) for s in names))

