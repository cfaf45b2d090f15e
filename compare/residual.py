"""The residual-vibration study: how much a rest-to-rest move leaves the tip vibrating, by profile
and duration.

For each solver, profile and duration T, the case's arm starts at rest in its static
equilibrium (the sag under gravity at the start pose), moves by the given amounts with the named
profile over [0, T] (:func:`flexarm.arm.motion.rest_to_rest`), and holds the final pose for
:data:`HOLD_PERIODS` periods of its lowest mode. The residual amplitude is the largest distance
of the tip from the static equilibrium at the final pose over that hold: in v, in w and as the
tip vector (v, w).

Why about the equilibrium, not half the peak-to-peak: nothing damps the arm, and after the move
every mode rings on at its own amplitude. For one mode both measures are that amplitude; for
several, the sum of incommensurate cosines swings further to one side than to the other over a
finite hold (cos wt + 0.5 cos 2wt reaches +1.5 but only -0.75), and half its peak-to-peak
(1.125) is neither the largest excursion nor the modes' sum (1.5). The distance from the
equilibrium is how far the tip strays from where it should stop, whatever the modes' phases.

For one mode, x'' + omega^2 x = -a(t) with a(t) the move's acceleration (times the mode's
participation) and x at rest before, the residual amplitude is |integral_0^T a(t) exp(i omega t)
dt| / omega (:func:`single_mode`): its zeros in T f1 are the profile's, 2, 3, ... for the
cycloidal one.

    >>> from flexarm.compare import residual
    >>> residual.HOLD_PERIODS
    3.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from ..arm import cases, motion, solvers as registry
from ..arm.cases import Case
from ..arm.errors import ParameterError, checked
from ..arm.motion import MAX_TIME, Motion, Profile
from ..arm.profiles import MAX_AMOUNT
from ..arm.response import Response
from ..arm.run import SMALL_DEFLECTION
from ..arm.spec import RunSpec
from .cache import opened
from .sweep import sweep

#: The hold after the move, in periods of the lowest mode at the final pose: the measure's window.
#: One period shows the first mode's amplitude; three let the higher modes ride on it through
#: their own phases, so that the largest excursion approaches the modes' sum.
HOLD_PERIODS = 3.0
#: The study's default time step (s), as the other studies': Newmark at 1e-3 s resolves the
#: lowest period of the paper's arm (0.25-0.31 s) in 250-310 steps and keeps its amplitude
#: exactly (it dissipates nothing).
DT = 1e-3
#: The coordinates a move may change, with their units.
COORDS = {"s": "m", "alpha": "rad", "theta": "rad"}
#: The table's columns, in order.
COLUMNS = ("solver", "profile", "T", "f1", "T_f1", "v", "w", "tip", "peak", "in_range", "seconds")

#: The longest move a study takes, in lowest periods (T f1): the residual vibration falls with T f1
#: (as 1/(T f1)^k, k by the profile's smoothness), and far past the design chart's range it is nil.
MAX_PERIODS = 1000.0


def default_move(case: Case) -> dict[str, float]:
    """The case's own net change of alpha and theta over [0, t_end] (rad), those that change.

    The mass stays where the case leaves it (its s at t_end): the final pose is the case's."""
    kin = case.motion.evaluate([0.0, case.t_end])
    move = {c: float(getattr(kin, c)[1] - getattr(kin, c)[0]) for c in ("alpha", "theta")}
    move = {c: v for c, v in move.items() if abs(v) > 1e-12}
    if not move:
        raise ParameterError("move", None, f"a mapping such as {{'alpha': 1.0}}: case {case.name} has no net "
                             "change of alpha or theta to move by")
    return move


def _checked_move(move: Mapping[str, float]) -> dict[str, float]:
    if not isinstance(move, Mapping) or not move:
        raise ParameterError("move", move, "a mapping of coordinates (s, alpha, theta) to amounts (m, rad)")
    out = {}
    for c, amount in move.items():
        if c not in COORDS:
            raise ParameterError("move", c, "coordinates among " + ", ".join(COORDS))
        out[c] = checked(f"move.{c}", amount, lambda v: v != 0.0 and abs(v) <= MAX_AMOUNT,
                         f"a finite amount != 0 ({COORDS[c]}), |amount| <= {MAX_AMOUNT:g}")
    return out


def start_pose(case: Case, move: Mapping[str, float]) -> dict[str, float]:
    """The pose the moves start from: each moving coordinate's value at t = 0, every other at
    its value at the case's t_end (m, rad)."""
    first, last = case.motion.evaluate([0.0]), case.motion.evaluate([case.t_end])
    return {c: float(getattr(first if c in move else last, c)[0]) for c in COORDS}


def study_case(case: Case, profile: str, duration: float, move: Mapping[str, float], hold: float,
               accel_time: float = 0.25) -> Case:
    """The case of one run: ``case``'s arm (and its beam weight) at rest in its static equilibrium
    at :func:`start_pose`, each coordinate of ``move`` moved by its amount with ``profile`` over
    [0, ``duration``] (s), then held for ``hold`` s."""
    return _study_case(case, profile, duration, tuple(move.items()), hold, accel_time)


@lru_cache(maxsize=4096)
def _study_case(case, profile, duration, items, hold, accel_time):
    """:func:`study_case`, built once: a Case checks its whole motion when built, and a report
    plans its studies before it runs them, building each case twice."""
    move = dict(items)
    pose = start_pose(case, move)
    coords = {c: motion.rest_to_rest(profile, move[c], duration, q0=pose[c], accel_time=accel_time)
              if c in move else Profile.constant(pose[c]) for c in COORDS}
    label = ", ".join(f"{c} {v:+.4g}" for c, v in move.items())
    return Case(f"{case.name} {profile} T={duration:g}", case.arm, Motion(**coords), duration + hold,
                f"{case.name}'s arm: {label} ({profile}, T = {duration:g} s), then held {hold:.4g} s",
                start="static", beam_weight=case.beam_weight)


def _final(case: Case, move: Mapping[str, float]) -> Case:
    """The final pose held at rest, for its frequencies and equilibrium."""
    pose = start_pose(case, move)
    end = {c: Profile.constant(pose[c] + move.get(c, 0.0)) for c in COORDS}
    return Case(f"{case.name} final pose", case.arm, Motion(**end), 1.0, start="static",
                beam_weight=case.beam_weight)


@lru_cache(maxsize=64)
def _final_state(spec):
    """(f1, equilibrium) of a final pose's spec, computed once in a process (a report plans,
    then runs); the study keeps it in the run cache too ("at-rest")."""
    return lowest_frequency(spec), equilibrium(spec)


def lowest_frequency(spec: RunSpec) -> float:
    """The lowest frozen-time natural frequency (Hz) of ``spec``'s discretization at t = 0 (its
    solver's ``frequencies``): of the final pose, for a spec of :func:`_final`'s case."""
    omega = np.asarray(registry.get(spec.solver).load("frequencies")(spec, 0.0))
    omega = omega[omega > 0.0]
    if not omega.size:
        raise ParameterError("case", spec.case.name, "an arm whose final pose vibrates (no mode oscillates)")
    return float(omega.min()) / (2.0 * math.pi)


def equilibrium(spec: RunSpec) -> tuple[float, float]:
    """The tip's static deflection (v, w) (m) of ``spec``'s discretization at t = 0: its solver's
    static equilibrium under gravity (``system(spec).static_state``), observed as a run is."""
    system = registry.get(spec.solver).load("system")(spec)
    x = system.static_state(0.0)
    tip_v, tip_w = system.observe(np.array([0.0]), np.array([False]), x[None, :])[0, :2]
    return float(tip_v), float(tip_w)


def amplitudes(response: Response, settled: float, rest: tuple[float, float]) -> dict[str, float]:
    """The residual amplitudes (m) of a Response over t >= ``settled`` (s): the largest |tip v -
    v_rest|, |tip w - w_rest| and |(v, w) - rest| (``rest`` = (v_rest, w_rest), m)."""
    after = response.t >= settled - 1e-9 * max(1.0, settled)
    dv, dw = response.tip_v[after] - rest[0], response.tip_w[after] - rest[1]
    return dict(v=float(np.max(np.abs(dv))), w=float(np.max(np.abs(dw))), tip=float(np.max(np.hypot(dv, dw))))


def single_mode(profile: Any, omega: float, t0: float, t1: float, points: int = 4001) -> float:
    """The residual amplitude of one undamped mode, x'' + omega^2 x = -a(t), at rest before t0,
    after a motion whose acceleration a(t) (``profile.evaluate(t)[2]``) vanishes outside [t0, t1]
    (s): |integral a(t) exp(i omega t) dt| / omega, by Simpson's rule on ``points`` (odd) points
    in each piece between the profile's breaks. omega in rad/s; the amplitude in the profile's
    unit times s^0 (per unit participation)."""
    edges = sorted({t0, t1} | {b for b in getattr(profile, "breaks", ()) if t0 < b < t1})
    total = 0j
    for a, b in zip(edges[:-1], edges[1:]):
        t = np.linspace(a, b, points)
        left = np.arange(points) == points - 1              # each piece's end: the limit from inside it
        f = profile.evaluate(t, left)[2] * np.exp(1j * omega * t)
        h = (b - a) / (points - 1)
        total += h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())
    return abs(total) / omega


def _checked_names(name, values, allowed):
    values = [values] if isinstance(values, str) else list(values)
    for v in values:
        if v not in allowed:
            raise ParameterError(name, v, "one of " + ", ".join(allowed))
    if not values or len(set(values)) != len(values):
        raise ParameterError(name, values, "one or more distinct names among " + ", ".join(allowed))
    return values


def checked_durations(durations: Sequence[float] | float) -> list[float]:
    """The durations (s) checked: one or more distinct, each finite, > 0 and <= MAX_TIME."""
    given = [durations] if isinstance(durations, (int, float, str)) else list(durations)
    values = [checked("durations", d, lambda v: 0.0 < v <= MAX_TIME, f"durations > 0 s and <= {MAX_TIME:g} s")
              for d in given]
    if not values or len(set(values)) != len(values):
        raise ParameterError("durations", given, "one or more distinct durations (s)")
    return values


def suited() -> tuple[str, ...]:
    """The solvers the study runs: those whose record has a discretization (``system``, for the
    static equilibrium) and ``frequencies`` (for f1)."""
    return tuple(s.name for s in registry.records() if s.system is not None and s.frequencies is not None)


def residual(case: Any, profiles: Sequence[str] | str | None, durations: Sequence[float] | float, *, move: Mapping[str, float] | None = None,
             solvers: Sequence[str] = ("modal", "fem"), accel_time: float = 0.25,
             hold_periods: float = HOLD_PERIODS, dt: float = DT, resolution: Mapping[str, int] | None = None,
             **sweep_options: Any) -> pd.DataFrame:
    """The tip's residual vibration after rest-to-rest moves, per solver, profile and duration.

    Parameters
    ----------
    case : str, path or Case
        Gives the arm (with its beam weight) and the poses: each coordinate of ``move`` starts
        at its value at t = 0, every other one stays at its value at the case's t_end. The case's
        own ``start`` is not used: every run starts at rest in the static equilibrium, so that
        all the vibration after the move is the move's.
    profiles : sequence of str or None
        Among :data:`flexarm.arm.motion.PROFILES` (None: every one).
    durations : sequence of float
        The move's durations T (s), distinct, each > 0.
    move : mapping, optional
        Coordinate (``s``, ``alpha``, ``theta``) to amount (m, rad), every one moved with the
        same profile over the same T. Default: the case's own net change of alpha and theta over
        [0, t_end] (:func:`default_move`; case 5: alpha by pi, theta by pi/3, the mass at the
        tip).
    solvers : sequence of str
        Those with a discretization and frequencies (:func:`suited`: modal, fem).
    accel_time : float
        The trapezoid's acceleration time as a fraction of T, in (0, 0.5].
    hold_periods : float
        The hold after the move, in periods 1/f1 of each solver's lowest mode at the final pose,
        >= 1 (default :data:`HOLD_PERIODS`).
    dt : float
        The time step (s) of every run (default :data:`DT`), Newmark, consistent formulation.
    resolution : mapping, optional
        Solver name to its resolution (n_modes, n_elements); default each solver's.
    **sweep_options
        ``executor``, ``cache``, ``workers``, ``progress`` of :func:`~flexarm.compare.sweep.sweep`.

    Returns
    -------
    pandas.DataFrame
        One row per solver x profile x duration (:data:`COLUMNS`): ``T`` (s), ``f1`` (Hz, the
        solver's lowest frozen-time frequency at the final pose), ``T_f1``, the residual
        amplitudes ``v``, ``w`` and ``tip`` (m, the largest distance from the final static
        equilibrium over the hold: module docstring) and the run's ``seconds``. ``attrs``:
        ``case``, ``move``, ``accel_time``, ``hold_periods``, ``dt``, ``equilibrium`` (solver:
        (v, w) m) and ``specs`` (solver: the final pose's RunSpec repr).
    """
    base = cases.get(case)
    profiles = _checked_names("profiles", motion.PROFILES if profiles is None else profiles, motion.PROFILES)
    durations = checked_durations(durations)
    names = _checked_names("solvers", solvers, suited())
    move = default_move(base) if move is None else _checked_move(move)
    if "s" in move:                                 # every profile is monotonic: its end is its extreme
        s0 = start_pose(base, move)["s"]
        if not 0.0 <= s0 + move["s"] <= base.arm.L:
            raise ParameterError("move.s", move["s"], f"a move that keeps the mass on the arm, 0 <= s <= L = "
                                 f"{base.arm.L:g} m (from s = {s0:g} m it ends at {s0 + move['s']:g} m)")
    hold_periods = checked("hold_periods", hold_periods, lambda v: 1.0 <= v <= 1e3,
                           "a number of periods from 1 to 1000 (one shows the lowest mode's amplitude)")
    dt = checked("dt", dt, lambda v: 0.0 < v <= min(durations), f"0 < dt <= the shortest move, {min(durations):g} s")
    resolution = dict(resolution or {})
    for name in resolution:
        if name not in names:
            raise ParameterError("resolution", name, "a solver of the study: " + ", ".join(names))

    def spec(solver, c):
        record = registry.get(solver)
        own = {record.resolution.name: resolution[solver]} if solver in resolution else {}
        return RunSpec(c, solver, dt=dt, **own)

    for profile in profiles:                        # the profiles' own checks, before any work
        study_case(base, profile, durations[0], move, 1.0, accel_time)
    final = _final(base, move)
    plan, equilibria, finals, computed = [], {}, {}, {}
    store = opened(sweep_options.get("cache", True))
    for solver in names:                            # every case built, and checked, before any run
        at_rest = spec(solver, final)
        rest = store.recalled("at-rest", at_rest) if store is not None else None
        if rest is None:
            rest = computed[at_rest] = _final_state(at_rest)
        (f1, equilibria[solver]), finals[solver] = rest, repr(at_rest)
        if max(durations) * f1 > MAX_PERIODS:
            raise ParameterError("durations", max(durations), f"moves of at most {MAX_PERIODS:g} lowest periods, "
                                 f"T <= {MAX_PERIODS / f1:.4g} s with f1 = {f1:.4g} Hz ({solver}); a longer move "
                                 "leaves no vibration worth a study")
        for profile in profiles:
            for T in durations:
                c = study_case(base, profile, T, move, hold_periods / f1, accel_time)
                plan.append((solver, profile, T, f1, spec(solver, c)))
    done = sweep([s for *_, s in plan], **sweep_options)
    if store is not None:                           # kept once the input is checked and the runs done
        for at_rest, rest in computed.items():
            store.keep("at-rest", at_rest, rest)
    rows = []
    for (solver, profile, T, f1, _), r in zip(plan, done):
        peak = float(np.max(np.hypot(r.tip_v, r.tip_w)))       # over the whole run, the move too
        rows.append(dict(solver=solver, profile=profile, T=T, f1=f1, T_f1=T * f1,
                         **amplitudes(r, T, equilibria[solver]), peak=peak,
                         in_range=bool(peak <= SMALL_DEFLECTION * base.arm.L or not registry.get(solver).small_deflection),
                         seconds=r.wall_time))
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    df.attrs.update(case=base.name, move=dict(move), accel_time=float(accel_time), hold_periods=float(hold_periods),
                    dt=float(dt), equilibrium=equilibria, specs=finals)
    return df


def _in_range(df: pd.DataFrame) -> pd.DataFrame:
    """The rows whose run stays in the solver's model (all, for a table without ``in_range``)."""
    return df[df.in_range.astype(bool)] if "in_range" in df else df


def least(df: pd.DataFrame) -> pd.DataFrame:
    """Per solver, the row of least tip amplitude (its profile and duration) among the rows in the
    model's range, in the table's order of solvers."""
    df = _in_range(df)
    return df.loc[df.groupby("solver", sort=False)["tip"].idxmin()].reset_index(drop=True)


def verdict(df: pd.DataFrame) -> str:
    """Which profile and duration leave the least vibration, computed from the table's rows in the
    model's range, in words; the rows left out are said."""
    out = df[~df.in_range.astype(bool)] if "in_range" in df else df.iloc[:0]
    left_out = ("" if out.empty else
                f" Left out: {len(out)} of {len(df)} rows (T = {_listed(sorted(set(out['T'])))} s), whose tip deflects by more "
                f"than {100 * SMALL_DEFLECTION:g} % of the arm's length during the move, outside the small-deflection model.")
    if len(out) == len(df):
        return "No row is in the model's range, so no profile or duration is named." + left_out
    return _verdict(_in_range(df)) + left_out


def _listed(values, most=6):
    return ", ".join(f"{v:g}" for v in values[:most]) + (", ..." if len(values) > most else "")


def _verdict(df: pd.DataFrame) -> str:
    best = least(df)
    first = best.iloc[0]
    where = lambda r: f"{r.profile} move over T = {r['T']:g} s (T f1 = {r.T_f1:.3g})"
    text = (f"The least residual vibration is left by the {where(first)}: a tip amplitude of {first.tip:.3g} m "
            f"with {first.solver}")
    others = best.iloc[1:]
    same = [r.solver for _, r in others.iterrows() if (r.profile, r["T"]) == (first.profile, first["T"])]
    differ = [r for _, r in others.iterrows() if (r.profile, r["T"]) != (first.profile, first["T"])]
    if same:
        text += ", and " + " and ".join(same) + (" agrees" if len(same) == 1 else " agree")
    for r in differ:
        text += f"; {r.solver} finds the {where(r)} least ({r.tip:.3g} m)"
    own = df[df.solver == first.solver]
    if len(own) == 1:                               # one profile at one duration: nothing to rank it against
        return text + "."
    worst = own.loc[own.tip.idxmax()]
    ratio = f", {worst.tip / first.tip:.3g} times as much" if first.tip > 0 else ""
    return text + f". The most is left by the {worst.profile} over T = {worst['T']:g} s ({worst.tip:.3g} m{ratio})."
