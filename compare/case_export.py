"""A case written down for another code: everything it needs to run the same problem, in SI units.

:func:`export` gives the arm, gravity, the start, the moving mass, the prescribed motion as
formulas (the case's record, :func:`flexarm.arm.cases.to_dict`, the one serialization of a
profile) and sampled at a chosen step, and the output convention (frame, signs, points, units)
in words and fields: as a dict, as JSON (a ``schema_version`` field), or as TOML, which is a case
file (:func:`flexarm.arm.cases.load`) that ``flexarm run case.toml`` runs to the same numbers,
the convention and the formulas in its comments.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..arm import cases
from ..arm.cases import Case, CaseLike
from ..arm.errors import ParameterError, checked, one_of
from ..arm.files import atomic_path
from ..arm.motion import Motion, Profile, Tabulated
from ..arm.profiles import RestToRest
from ..arm.system import MOVING

#: The JSON export's format: its name and version (a new version where a field changes meaning).
SCHEMA, SCHEMA_VERSION = "flexarm-case", 1
#: The default step (s) of the sampled motion: the paper's time step. The formulas give the
#: motion exactly between the samples.
EXPORT_DT = 1e-3
#: The most samples an export holds (a JSON of about 2 GB).
MAX_SAMPLES = 10**7
FORMATS = ("json", "toml")
COORDS = ("s", "alpha", "theta")
KINEMATICS = ("s", "ds", "dds", "alpha", "dalpha", "ddalpha", "theta", "dtheta", "ddtheta")

ARM_WORDS = {"E": ("Pa", "Young's modulus"), "rho": ("kg/m^3", "density"), "A": ("m^2", "section area"),
             "I_y": ("m^4", "second moment of area for bending in the vertical plane, w (along z)"),
             "I_z": ("m^4", "second moment of area for bending in the horizontal plane, v (along y)"),
             "L": ("m", "length, root (x = 0, clamped) to tip (x = L, free)"),
             "m": ("kg", "the moving mass, a point mass on the arm's axis at x = s(t)"),
             "g": ("m/s^2", "gravity, along -Z of the global frame"),
             "hub_radius": ("m", "the clamp's distance from the point where the rotation axes cross, along the "
                            "arm's axis: the material point x sits at hub_radius + x"),
             "tip_mass": ("kg", "a payload fixed at the tip, beside the moving mass"),
             "tip_inertia": ("kg m^2", "the payload's rotary inertia about the axes through the tip perpendicular "
                             "to the arm, the same in both bending planes"),
             "structural_damping": ("s", "Kelvin-Voigt retardation time tau: stress = E (strain + tau strain "
                                    "rate)"),
             "viscous_damping": ("N s/m^2", "a force of -c times the deflection rate per unit length, across the "
                                 "arm"),
             "extensible": ("true/false", "the axial stretch with its stiffness E A; false: an inextensible arm")}

FRAME = ("The deflections v and w are measured in the frame xyz that turns with the arm's root: x along "
         "the undeformed arm from the root, y and z across it. The global frame XYZ has Z up and gravity "
         "along -Z; A = A1(alpha) A2(theta) maps components in xyz to XYZ, A1 = [[cos a, sin a, 0], "
         "[-sin a, cos a, 0], [0, 0, 1]], A2 = [[cos t, 0, -sin t], [0, 1, 0], [sin t, 0, cos t]]: the "
         "arm's axis is (cos a cos t, -sin a cos t, sin t) in XYZ, its azimuth in the XY plane is -alpha "
         "and its elevation theta. At alpha = theta = 0, x, y, z are X, Y, Z. The frame's origin is where "
         "the rotation axes cross; the root sits at x = hub_radius on its x axis (0: at the origin), and a "
         "point of the arm at hub_radius + x.")
DEFLECTION = ("A deflection is the displacement of a point of the arm's axis from its place on the rigid "
              "(undeformed) arm, across the arm: v along y (bending in the horizontal plane, stiffness E I_z), "
              "w along z (the vertical plane, E I_y), in components of the turning frame xyz, never of the "
              "global frame. The rigid motion (the arm turning) is not part of it.")
SIGNS = ("v > 0 along +y and w > 0 along +z. At rest at theta = 0 the arm sags under gravity to w < 0 "
         "(down); a positive alpha' turns the arm towards -y (its azimuth is -alpha), and the tip, lagging "
         "behind, deflects to v > 0 on average.")
POINTS = ("v_tip, w_tip: at the tip, x = L. v_mass, w_mass: under the moving mass, x = s(t) (the material "
          "point the mass is on at that time).")
UNITS = ("SI: time t in s, deflections in m, angles in rad, rates in rad/s and m/s. A results file may give "
         "a column in other units by saying so in its header: `v_tip [mm]` (m, mm, cm, um; s, ms).")
START = {"straight": "The paper's start: the arm straight (v = w = 0) and at rest (v_t = w_t = 0) at t = 0, "
                     "gravity switched on at t = 0; the arm then vibrates about its sag for the whole run.",
         "static": "The arm at rest (v_t = w_t = 0) in its static equilibrium under gravity at the pose of "
                   "t = 0 (s(0), theta(0); all rates zero): the sag under its own weight (unless beam_weight "
                   "is false) and the mass's."}
RATE_STEP = ("A rate that steps (the motion's rate_steps, t = 0 included: the arm is at rest before t = 0) is "
             "an impulse: integrating the equations across it, the arm's deflections are continuous and "
             "their rates jump (docs/theory.md section 5.3; at t = 0 the arm's material stays at rest in "
             "the global frame while its root starts turning). A code without impulses can run the case "
             "with ramp = a short duration instead, or export the ramped case.")
PROFILE = ("Each coordinate q (s in m, alpha and theta in rad) is piecewise: q0 is q(0); on segment k, "
           "knots[k] <= t < knots[k + 1] (the last runs on), the acceleration is the constant accel[k], and "
           "at knots[k] the rate steps by rate_steps[k] (rate_steps[0] is the step from rest at t = 0). So "
           "q(t) = q_k + r_k (t - t_k) + accel[k] (t - t_k)^2 / 2 with t_k = knots[k], r_k the rate just "
           "after t_k (value_at_knots and rate_after_knots give q_k and r_k of this piecewise part). Each "
           "ramp (t_start, tau, step) then adds step (1 - cos(pi u)) / 2, u = (t - t_start) / tau, to the "
           "rate on 0 <= u < 1 and step after, with the exact integral for q and derivative for q'': a "
           "cosine ramp that replaced a rate step.")
FRACTION = ("f(u) is u - sin(2 pi u) / (2 pi) (cycloidal), 10 u^3 - 15 u^4 + 6 u^5 (quintic), (1 - cos(pi u)) "
            "/ 2 (harmonic), or for the trapezoid u^2 / (2 a (1 - a)) for u < a, (u - a/2) / (1 - a) to 1 - a, then "
            "1 - (1 - u)^2 / (2 a (1 - a)) (docs/theory.md section 5.6).")
MOVE = ("over t0 <= t <= t0 + T it adds q0 + A f(u), u = (t - t0) / T, with the rate A f'(u) / T and the "
        "acceleration A f''(u) / T^2; before t0 q0, after q0 + A; ")
MOVES = ("moves: rest-to-rest moves added on top of the piecewise part (value_at_knots and rate_after_knots "
         "leave them out), each [profile, amount A, duration T, start t0, q0, accel_time a]: " + MOVE + FRACTION)
REST_TO_REST = "rest_to_rest: the coordinate is one rest-to-rest move (profile, amount A, duration T, start t0, q0, accel_time a): " \
    + MOVE.replace("it adds ", "it is ") + FRACTION
TABULATED = ("tabulated: the samples q at times t; the coordinate is the quintic interpolating spline through "
             "them (scipy.interpolate.make_interp_spline, k = 5, no smoothing) with its first and second "
             "derivatives zero at the first and the last sample, its rate and acceleration the spline's "
             "derivatives; before the first sample it holds the first value, after the last the last "
             "(docs/theory.md section 5.6). sha256: the samples' file's SHA-256, if they came from one.")
SAMPLED = ("The motion at t = k dt (and at t_end): s (m), alpha and theta (rad), each with its first (d, "
           "per s) and second (dd, per s^2) time derivative. At a break (a rate step, a change of "
           "acceleration) a sample holds the value just after it.")


def export(case: CaseLike, path: str | os.PathLike[str] | None = None, dt: float = EXPORT_DT,
           moving: str = "mass") -> dict[str, Any]:
    """Everything another code needs to run ``case``, as a dict, written to ``path`` if given.

    Parameters
    ----------
    case : str, path or Case
        A registered case, a TOML case file or a Case (:func:`flexarm.arm.cases.get`).
    path : str or os.PathLike, optional
        A ``.json`` file (the whole dict) or a ``.toml`` file (a case file that
        :func:`flexarm.arm.cases.load` and ``flexarm run`` take, the rest in its comments); the
        format is the suffix. Written whole or not at all.
    dt : float
        The step (s) of the sampled motion, 0 < dt <= t_end (default :data:`EXPORT_DT`).
    moving : {'mass', 'load'}
        The moving mass (its inertia and weight), or its weight alone: a moving load.

    Returns
    -------
    dict
        JSON-ready: ``schema``, ``schema_version``, ``case`` (name, description, t_end (s), the
        options), ``arm`` (every property, SI, with units and meaning), ``gravity``, ``start``,
        ``moving``, ``motion`` (``formulas``: per coordinate the profile's record, or None for a
        motion given by functions; ``sampled``: ``dt`` and arrays ``t``, ``s``, ``ds``, ``dds``,
        ``alpha``, ... of shape (nt,)), ``output`` (the convention as fields: ``frame``, ``axes``,
        ``positive``, ``points``, ``units``, ``rotation``, ``columns``, ``csv_header``; and in
        ``words``: frame, deflection, signs, points, units) and ``record`` (the case's record,
        :func:`flexarm.arm.cases.to_dict`).

    Raises
    ------
    ParameterError
        Before any work: a bad case, dt, moving or path; a TOML export of a motion that a case
        file cannot hold (functions, a rate step and an acceleration at one knot).
    """
    case = cases.get(case)
    one_of("moving", moving, MOVING)
    dt = checked("dt", dt, lambda v: 0.0 < v <= case.t_end and case.t_end / v < MAX_SAMPLES,
                 f"0 < dt <= t_end = {case.t_end:g} s, and at most {MAX_SAMPLES:g} samples")
    fmt = None
    if path is not None:
        fmt = one_of("path suffix", Path(path).suffix.lower().lstrip("."), FORMATS)
    toml = to_toml(case, moving) if fmt == "toml" else None       # refused before anything is written
    data = describe(case, dt, moving)
    if path is not None:
        with atomic_path(path) as tmp:
            tmp.write_text(toml if toml is not None else json.dumps(data, indent=1) + "\n")
    return data


def describe(case: Case, dt: float, moving: str = "mass") -> dict[str, Any]:
    """The export's dict of ``case`` (see :func:`export`), its motion sampled every ``dt`` (s)."""
    arm = case.arm
    record = cases.to_dict(case)
    full = full_record(case)
    t = sample_times(case.t_end, dt)
    kin = case.motion.evaluate(t)
    return {
        "schema": SCHEMA, "schema_version": SCHEMA_VERSION, "flexarm_version": __version__,
        "units": "SI: s, m, kg, rad, Pa",
        "case": {"name": case.name, "description": case.description, "t_end": case.t_end, "start": case.start,
                 "beam_weight": case.beam_weight, "ramp": case.ramp},
        "arm": {**asdict(arm), "rho_A": arm.rho_A, "EI_y": arm.EI_y, "EI_z": arm.EI_z,
                "meaning": {k: f"{words} ({unit})" for k, (unit, words) in ARM_WORDS.items()}
                | {"rho_A": "mass per length (kg/m)", "EI_y": "bending stiffness for w (N m^2)",
                   "EI_z": "bending stiffness for v (N m^2)"},
                "model": "a uniform Euler-Bernoulli beam clamped at the root to the turning frame, free at "
                         "the tip, small deflections"},
        "gravity": {"g": arm.g, "direction": "-Z of the global frame", "beam_weight": case.beam_weight,
                    "meaning": "the arm's own weight acts" if case.beam_weight else
                    "a weightless arm: gravity acts on the moving mass only"},
        "start": {"option": case.start, "meaning": START[case.start]},
        "moving": {"kind": moving, "m": arm.m,
                   "meaning": "a point mass m on the arm's axis at x = s(t): its inertia (with the total time "
                   "derivative of the deflection under it, v_t + s' v_x) and its weight m g" if moving == "mass"
                   else "a moving load: the weight m g of the mass at x = s(t), without its inertia"},
        "motion": {"formulas": _formulas(case, full),
                   "meaning": PROFILE, "rate_steps": RATE_STEP,
                   "ramp": None if case.ramp is None else f"every rate step of the case was replaced by a cosine "
                   f"ramp of {case.ramp:g} s (the formulas' ramps)",
                   "sampled": {"dt": dt, "meaning": SAMPLED, "t": t.tolist(),
                               **{k: getattr(kin, k).tolist() for k in KINEMATICS}}},
        "output": {"frame": "turning", "axes": {"v": "y", "w": "z"}, "positive": {"v": "+y", "w": "+z"},
                   "points": {"v_tip": "x = L", "w_tip": "x = L", "v_mass": "x = s(t)", "w_mass": "x = s(t)"},
                   "units": {"t": "s", "v_tip": "m", "w_tip": "m", "v_mass": "m", "w_mass": "m"},
                   "rotation": {"A": "A1(alpha) A2(theta), xyz components to XYZ",
                                "A1": [["cos(alpha)", "sin(alpha)", "0"], ["-sin(alpha)", "cos(alpha)", "0"], ["0", "0", "1"]],
                                "A2": [["cos(theta)", "0", "-sin(theta)"], ["0", "1", "0"], ["sin(theta)", "0", "cos(theta)"]]},
                   "columns": {"t": "time (s)", "v_tip": "v(L, t) (m)", "w_tip": "w(L, t) (m)",
                               "v_mass": "v(s(t), t) (m), optional", "w_mass": "w(s(t), t) (m), optional"},
                   "csv_header": "t,v_tip,w_tip,v_mass,w_mass",
                   "words": {"frame": FRAME, "deflection": DEFLECTION, "signs": SIGNS, "points": POINTS,
                             "units": UNITS},
                   "check": f"flexarm validate results.csv --case {case.name if cases.registered(case) else 'CASE'}"},
        "record": record,
    }


def sample_times(t_end: float, dt: float) -> np.ndarray:
    """t = k dt from 0 while within t_end, and t_end itself: shape (nt,), s."""
    n = math.floor(t_end / dt * (1.0 + 1e-12))
    t = np.arange(n + 1) * dt
    return t if t[-1] >= t_end * (1.0 - 1e-12) else np.append(t, t_end)


def full_record(case: Case) -> dict[str, Any] | None:
    """The case's record in full (:func:`flexarm.arm.cases.to_dict` writes a registered case by its
    name: this is the record of the same problem under another name, with its own name back), or
    None for a motion given by functions."""
    renamed = case if not cases.registered(case) else replace(case, name=case.name + "\0")
    data = cases.to_dict(renamed)
    if isinstance(data["case"], str) or data["case"]["motion"] is None:
        return None
    data["case"]["name"] = case.name
    return data


def _formulas(case, full):
    """Per coordinate the profile's record, and for a piecewise profile (:class:`Profile`) its
    piecewise part's value and rate at each knot; another kind of profile (one that the record
    writes) adds its own words, its ``meaning`` if it has one."""
    if full is None:
        return None
    out = {}
    for c, profile in zip(COORDS, (case.motion.s, case.motion.alpha, case.motion.theta)):
        rec = full["case"]["motion"][c]
        out[c] = {**rec, "unit": "m" if c == "s" else "rad"}
        if type(profile) is Profile:
            piecewise = replace(profile, ramps=(), moves=())
            q, dq, _ = piecewise.evaluate(np.asarray(profile.knots, float))
            out[c] |= {"value_at_knots": q.tolist(), "rate_after_knots": dq.tolist()}
            if profile.moves:
                out[c]["meaning"] = MOVES
        elif isinstance(profile, Tabulated):
            out[c]["meaning"] = TABULATED
        elif isinstance(profile, RestToRest):
            out[c]["meaning"] = REST_TO_REST
        elif getattr(profile, "meaning", None):
            out[c]["meaning"] = str(profile.meaning)
    return out


# -- the case file (TOML) -------------------------------------------------------------------

def to_toml(case: Case, moving: str = "mass") -> str:
    """``case`` as a TOML case file (:func:`flexarm.arm.cases.load` gives the same problem back),
    with the output convention and the motion's meaning in its comments; ``moving``, an option of
    the run and not of the case, is said there too.

    Raises
    ------
    ParameterError
        A motion that a case file cannot hold: given by functions, with ramps but no ``ramp``
        option, a rate step and a non-zero acceleration at one knot, or not at rest past its last
        knot before t_end.
    """
    motion = _unramped(case)
    rows, initial = _segments(case, motion)
    lines = [f"# flexarm case {case.name}, exported by flexarm {__version__}: a case file (flexarm run "
             "THIS.toml). SI units: m, s, rad, kg, Pa.", "#"]
    lines += _comment("Output convention. " + FRAME + " " + DEFLECTION + " " + SIGNS + " " + POINTS + " " + UNITS
                      + " A results file: a CSV with the header t,v_tip,w_tip (and v_mass,w_mass); check it with "
                      "flexarm validate results.csv --case THIS.toml.")
    lines += _comment("Start: " + START[case.start] + " " + RATE_STEP)
    if moving == "load":
        lines += _comment("Moving: a moving load, the weight of the mass without its inertia: run it with "
                          "flexarm run THIS.toml --moving load (a case file holds no such option).")
    lines += _comment("The motion: consecutive segments from t = 0, each to `until` (s); <coord>_rate is a "
                      "constant rate (the rate steps to it at the segment's start), <coord>_accel a constant "
                      "acceleration (the rate continuous); <coord>_move an amount (m or rad) moved from rest to "
                      "rest over the whole segment along <coord>_profile (docs/theory.md section 5.6); a coordinate "
                      "left out keeps its rate; after the last segment every coordinate rests. The sampled motion: "
                      "flexarm export CASE --out case.json.")
    lines += ["", f"name = {_string(case.name)}", f"description = {_string(case.description)}",
              f"t_end = {_number(case.t_end)}", f"start = {_string(case.start)}",
              f"beam_weight = {'true' if case.beam_weight else 'false'}"]
    if case.ramp is not None:
        lines.append(f"ramp = {_number(case.ramp)}                # s: every rate step as a cosine ramp of this duration")
    lines += ["", "[arm]"]
    for k, (unit, words) in ARM_WORDS.items():
        value = getattr(case.arm, k)
        text = ("true" if value else "false") if isinstance(value, bool) else _number(value)
        lines.append(f"{k} = {text}".ljust(28) + f"# {unit}: {words}")
    lines += ["", "[initial]"] + [f"{c} = {_number(q)}".ljust(28) + f"# {'m' if c == 's' else 'rad'} at t = 0"
                                  for c, q in zip(COORDS, initial)]
    for until, spec in rows:
        lines += ["", "[[segment]]", f"until = {_number(until)}"]
        lines += [f"{c}{'_' * bool(kind)}{kind} = {_string(value) if isinstance(value, str) else _number(value)}"
                  for c, (kind, value) in spec.items()]
    return "\n".join(lines) + "\n"


def _comment(text, width=100):
    words, lines, line = text.split(), [], "#"
    for w in words:
        if len(line) + 1 + len(w) > width:
            lines.append(line)
            line = "#"
        line += " " + w
    return lines + [line, "#"]


def _string(text):
    return json.dumps(text)             # a JSON string in ASCII is a TOML basic string


def _number(x):
    return repr(float(x))               # the shortest exact form, valid TOML


def _toml_refused(case, why):
    return ParameterError("case for a TOML file", case.name, f"a case a TOML case file can hold ({why}); the "
                          "JSON export (--out case.json) has it")


def _unramped(case: Case) -> Motion:
    """The case's motion before its ``ramp`` option replaced the rate steps (the ramps' steps put
    back at their knots, checked by ramping again), or its motion if it has no ramp."""
    given = (case.motion.s, case.motion.alpha, case.motion.theta)
    profiles = [p for p in given if type(p) is Profile]
    if any(isinstance(p, Tabulated) for p in given):
        raise _toml_refused(case, "its motion is a tabulated trajectory: run the case file that names its CSV "
                            "([motion] file), or take the samples from the JSON")
    if len(profiles) < 3:
        raise _toml_refused(case, "its motion is given by functions, or by profiles other than piecewise constant "
                            "accelerations and segment moves")
    if case.ramp is None:
        if any(p.ramps for p in profiles):
            raise _toml_refused(case, "cosine ramps without the case's ramp option")
        return case.motion
    tau = case.ramp
    out = []
    for p in profiles:
        choices = []                     # for each ramp: (knot index, step) it may have come from
        for t0, _, step in p.ramps:
            options = [i for i, k in enumerate(p.knots) if math.isclose(k, t0, abs_tol=1e-12)
                       or math.isclose(k, t0 + tau, abs_tol=1e-12)]
            choices.append([(i, step) for i in options])
        for pick in itertools.product(*choices):
            steps = list(p.rate_steps)
            for i, step in pick:
                steps[i] += step
            candidate = replace(p, rate_steps=tuple(steps), ramps=())
            try:
                if candidate.ramped(tau) == p:
                    out.append(candidate)
                    break
            except ParameterError:
                continue
        else:
            raise _toml_refused(case, "ramps that are not the ramp option's")
    return Motion(*out)


def _segments(case, motion):
    """The case file's segments ``[(until, {coord: (kind, value)})]`` and initial values of a
    motion of piecewise profiles: a segment from each knot of any coordinate before t_end to the
    next knot (the last to t_end if there is none; past the last, where a case file's motion
    rests, the run has ended)."""
    profiles = (motion.s, motion.alpha, motion.theta)
    knots = sorted(set().union(*(p.knots for p in profiles)))
    for p in profiles:                          # a move's ends are segment ends (a case file's move spans one)
        for move in p.moves:
            knots += [t for t in (move.start, move.start + move.duration)
                      if not any(math.isclose(t, k, rel_tol=1e-12, abs_tol=1e-12) for k in knots)]
    knots.sort()
    starts = [k for k in knots if k < case.t_end]
    ends = starts[1:] + [knots[len(starts)] if len(starts) < len(knots) else case.t_end]
    rows = [(end, {}) for end in ends]          # (until, {coord: (kind, value)})
    for c, p in zip(COORDS, profiles):
        _, rate, _ = p.evaluate(np.asarray(starts, float))
        own = dict(zip(p.knots, zip(p.accel, p.rate_steps)))
        accel = 0.0
        for n, start in enumerate(starts):
            accel, step = own.get(start, (accel, 0.0))        # between its own knots the acceleration holds
            if step != 0.0 and accel != 0.0:
                raise _toml_refused(case, f"{c} has a rate step and an acceleration at t = {start:g} s")
            if step != 0.0:
                rows[n][1][c] = ("rate", float(rate[n]))
            elif accel != 0.0:
                rows[n][1][c] = ("accel", float(accel))
        for move in p.moves:
            n = next((i for i, k in enumerate(starts) if math.isclose(k, move.start, rel_tol=1e-12, abs_tol=1e-12)), None)
            if n is None or not math.isclose(ends[n], move.start + move.duration, rel_tol=1e-12, abs_tol=1e-12):
                raise _toml_refused(case, f"{c} has a move that is not one whole segment")
            if rows[n][1].get(c, ("rate", 0.0)) != ("rate", 0.0):     # the move's own stop is implied
                raise _toml_refused(case, f"{c} has a move and a rate or an acceleration at t = {move.start:g} s")
            rows[n][1][c] = ("move", float(move.amount))
            rows[n][1][f"{c}_profile"] = ("", move.profile)
            if move.profile == "trapezoid":
                rows[n][1][f"{c}_accel_time"] = ("", float(move.accel_time))
    initial = tuple(float(p.evaluate(np.zeros(1))[0][0]) for p in profiles)
    return rows, initial
