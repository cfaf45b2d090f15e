"""Error measures between Responses, observed orders and Richardson estimates: pure functions.

The primary measure compares the tip deflection *vector* d = (v, w):

    tip = max_t |d - d_ref| / max_t |d_ref|

Per-component relative errors are ill-conditioned where one component is tiny (in the paper
formulation of case 1, max |tip v| is 7.7e-5 m against 4.4e-3 m for w), so they are reported
beside it, never instead of it.

While a report computes, :func:`errors` and :func:`peaks` of runs read from (or stored in) the
run cache are kept there and read back (:func:`flexarm.compare.cache.remembered`): the same
numbers, derived once.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arm.cases import same_problem
from ..arm.errors import ParameterError
from ..arm.motion import FunctionProfile
from ..arm.response import Response
from .cache import remembered

#: Relative tolerance below which a rate or acceleration of the prescribed motion counts as zero.
REST_TOL = 1e-12


def on_common_grid(response: Response, reference: Response
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Both Responses' tip deflections at the times of the coarser one, within both runs.

    Returns ``t`` (shape (nt,)) and two arrays of shape (nt, 2), columns (v, w): the response's
    and the reference's. Where the two grids are the same nothing is interpolated; otherwise
    the finer one is interpolated linearly (its own step is the smaller error).
    """
    t, d, ref = _tips_on_common_grid(response, reference)
    return t, np.column_stack(d), np.column_stack(ref)


def _tips_on_common_grid(response, reference):
    """:func:`on_common_grid` with each deflection a pair of arrays (v, w), each (nt,)."""
    tip = lambda r: (np.asarray(r.tip_v, float), np.asarray(r.tip_w, float))
    if response.t.shape == reference.t.shape and np.array_equal(response.t, reference.t):
        return response.t, tip(response), tip(reference)
    coarse, fine = (response, reference) if response.t.size <= reference.t.size else (reference, response)
    t = coarse.t[(coarse.t >= fine.t[0]) & (coarse.t <= fine.t[-1])]

    def at_t(r):
        if r is coarse:
            rows = np.searchsorted(r.t, t)
            return tuple(d[rows] for d in tip(r))
        return tuple(np.interp(t, r.t, d) for d in tip(r))
    return t, at_t(response), at_t(reference)


def rest_time(response: Response) -> float:
    """The time (s) from which the prescribed motion is at rest to the end of the run (the free
    vibration), or ``inf`` if it never rests; a time of the response's grid."""
    if response.params is None:
        raise ParameterError("response.params", None, "a RunSpec: the motion's rest is read from its case")
    motion, t = response.params.case.motion, response.t
    if any(isinstance(p, FunctionProfile) for p in (motion.s, motion.alpha, motion.theta)):
        return _rest(t, motion.evaluate(t))                  # smooth, no breaks: look on the grid
    edges = _piecewise_rest(motion, float(t[-1]))
    if math.isinf(edges):
        return math.inf
    return float(t[min(int(np.searchsorted(t, edges * (1.0 - 1e-12))), t.size - 1)])


@lru_cache(maxsize=1024)
def _piecewise_rest(motion, t_end):
    """The time from which a motion of piecewise profiles rests up to t_end, or inf: between
    breaks a rate is linear or a ramp's cosine, so a piece at rest at its middle rests throughout."""
    edges = np.array([0.0] + [b for b in motion.breaks if 0.0 < b < t_end] + [t_end])
    return _rest(edges, motion.evaluate(0.5 * (edges[:-1] + edges[1:])), pieces=True)


def _rest(t, kin, pieces=False):
    """The first of times t (or piece edges t, kinematics at the pieces' middles) from which
    every rate and acceleration of kin is zero, or inf."""
    moving = np.zeros(kin.s.shape, bool)
    for name in ("ds", "dds", "dalpha", "ddalpha", "dtheta", "ddtheta"):
        rate = np.abs(getattr(kin, name))
        moving |= rate > REST_TOL * max(1.0, float(rate.max()))
    if moving[-1]:
        return math.inf
    last = np.flatnonzero(moving)
    return float(t[last[-1] + 1]) if last.size else float(t[0])


def _relative(num, den):
    return float(num / den) if den > 0 else (0.0 if num == 0 else math.inf)


def errors(response: Response, reference: Response, phase: str = "all") -> dict[str, float]:
    """How far ``response`` is from ``reference``, on their common grid (:func:`on_common_grid`).

    Parameters
    ----------
    response, reference : Response
    phase : {'all', 'free'}
        The whole run, or the free vibration after the motion stops (:func:`rest_time` of the
        reference).

    Returns
    -------
    dict
        ``tip`` (the primary measure, relative), ``tip_rms`` (RMS of |d - d_ref| over RMS of
        |d_ref|), ``v_abs``, ``w_abs`` (max |difference|, m), ``v_rel``, ``w_rel`` (each over
        its own component's peak).
    """
    _same_problem(response, reference)
    if phase not in ("all", "free"):
        raise ParameterError("phase", phase, "'all' or 'free'")
    return remembered(f"errors-{phase}", (response, reference), lambda: _errors(response, reference, phase))


def _errors(response, reference, phase):
    """:func:`errors`, computed."""
    t, d, ref = _tips_on_common_grid(response, reference)
    if phase == "free":
        keep = t >= rest_time(reference)
        t, d, ref = t[keep], tuple(x[keep] for x in d), tuple(x[keep] for x in ref)
    if t.size == 0:
        return dict.fromkeys(("tip", "tip_rms", "v_abs", "w_abs", "v_rel", "w_rel"), math.nan)
    diff = (d[0] - ref[0], d[1] - ref[1])
    size, gap = np.hypot(*ref), np.hypot(*diff)
    out = {"tip": _relative(gap.max(), size.max()),
           "tip_rms": _relative(math.sqrt(np.mean(gap**2)), math.sqrt(np.mean(size**2)))}
    for k, name in enumerate("vw"):
        out[f"{name}_abs"] = float(np.abs(diff[k]).max())
        out[f"{name}_rel"] = _relative(out[f"{name}_abs"], np.abs(ref[k]).max())
    return out


def _same_problem(response, reference):
    """Refuse to measure one Response against another of a different problem: not Responses,
    or (where both record their RunSpec) of different cases or end times."""
    for name, r in (("response", response), ("reference", reference)):
        if not isinstance(r, Response):
            raise ParameterError(name, type(r).__name__, "a flexarm.arm.Response")
    a, b = response.params, reference.params
    if a is None or b is None:
        return
    ca, cb = a.case, b.case
    if not same_problem(ca, cb):
        raise ParameterError("reference", f"a run of {cb.name!r} ({_options(cb)})",
                             f"a run of the response's own case, {ca.name!r} ({_options(ca)}): errors between "
                             "different problems measure nothing")


def _options(case):
    return f"start {case.start}, ramp {case.ramp}, beam weight {case.beam_weight}, t_end {case.t_end:g} s"


def peaks(response: Response) -> dict[str, float]:
    """A response's peaks (m): max |tip v|, max |tip w|, max |tip d| over the run, and the same
    over the free vibration (``free_v``, ``free_w``; NaN if the motion never stops)."""
    return remembered("peaks", (response,), lambda: _peaks(response))


def _peaks(response):
    """:func:`peaks`, computed."""
    v, w, t = np.abs(response.tip_v), np.abs(response.tip_w), response.t
    free = t >= rest_time(response)
    out = {"peak_v": float(v.max()), "peak_w": float(w.max()), "peak_tip": float(np.hypot(v, w).max())}
    out["free_v"], out["free_w"] = (float(v[free].max()), float(w[free].max())) if free.any() else (math.nan,) * 2
    return out


def observed_orders(h: ArrayLike, e: ArrayLike) -> NDArray[np.float64]:
    """Observed orders of convergence between successive refinements: log(e_i / e_i+1) /
    log(h_i / h_i+1), shape (n - 1,); NaN where an error is zero or not finite."""
    h, e = np.asarray(h, float), np.asarray(e, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])
    return np.where(np.isfinite(p), p, np.nan)


def richardson(coarse: ArrayLike, fine: ArrayLike, ratio: float, order: float
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Richardson's estimate from two results at steps h and h/ratio converging at ``order``:
    the extrapolated value and the error estimate of ``fine``, (fine - coarse) / (ratio^order - 1)."""
    error = (np.asarray(fine) - np.asarray(coarse)) / (ratio**order - 1.0)
    return fine + error, error
