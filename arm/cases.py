"""The paper's cases (section 4), the Yau-Fung validation, and users' cases from TOML files.

A :class:`Case` is an arm, a prescribed motion and an end time, with two options:
``start`` ("straight", the paper's, or "static": the static sag under gravity at the
t = 0 pose) and ``beam_weight`` (False: a weightless arm, the mass keeps its weight).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from functools import cache, lru_cache
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np

from .errors import ParameterError, one_of, positive
from .motion import MAX_TIME, Motion, Profile, segments, yau_fung
from .profiles import PROFILES, RestToRest
from .properties import EXTENSIONS, PAPER_ARM, Arm
from .trajectory import Tabulated, check_resolution, read_csv

if sys.version_info >= (3, 11):
    import tomllib
else:                                   # pragma: no cover
    import tomli as tomllib

STARTS = ("straight", "static")
PI = math.pi


@lru_cache(maxsize=4096)
def _mass_leaves_arm(coord: Any, t_end: float, L: float) -> tuple[float, float] | None:
    """The first (s, t) where the mass coordinate ``coord`` leaves [0, L] over [0, t_end], or None:
    sampled densely, and on both sides of the knots and breaks of s (and at its samples, if
    tabulated). Memoized: a report builds each of its cases hundreds of times."""
    samples = coord.t if isinstance(coord, Tabulated) else ()
    knots = [k for k in (*coord.knots, *coord.breaks, *samples) if k <= t_end]
    t = np.unique(np.concatenate([np.linspace(0.0, t_end, 20001), knots]))
    for left in (False, True):
        s = coord.evaluate(t, np.full(t.shape, left))[0]
        bad = (s < -1e-12 * L) | (s > L * (1 + 1e-12))
        if bad.any():
            i = int(np.argmax(bad))
            return float(s[i]), float(t[i])
    return None


@dataclass(frozen=True)
class Case:
    """A run's problem: an arm, its prescribed motion over [0, t_end], and options.

    Parameters
    ----------
    name : str
    arm : Arm
    motion : Motion
        The prescribed s(t), alpha(t), theta(t) (m, rad).
    t_end : float
        End time (s), > 0; the mass must stay on the arm, 0 <= s <= L, up to it.
    description : str
    start : {'straight', 'static'}
        The paper's straight arm at rest, or the static sag under gravity at the t = 0 pose.
    beam_weight : bool
        False: a weightless arm (the mass keeps its weight).
    ramp : float or None
        The duration (s) of the cosine ramps that replaced the rate steps, if any (a record:
        use :meth:`with_options` to ramp a case).
    """

    name: str
    arm: Arm
    motion: Motion
    t_end: float
    description: str = ""
    start: str = "straight"
    beam_weight: bool = True
    ramp: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_end", positive("t_end", self.t_end, " s"))
        one_of("start", self.start, STARTS)
        if not isinstance(self.beam_weight, bool):
            raise ParameterError("beam_weight", self.beam_weight, "true or false")
        check_resolution(self.motion, self.arm)
        self._check_mass_on_arm()

    def _check_mass_on_arm(self) -> None:
        """s(t) in [0, L] over the run (:func:`_mass_leaves_arm`)."""
        try:
            left = _mass_leaves_arm(self.motion.s, self.t_end, self.arm.L)
        except TypeError:                       # an unhashable coordinate (a table's arrays): not memoized
            left = _mass_leaves_arm.__wrapped__(self.motion.s, self.t_end, self.arm.L)
        if left is not None:
            s, t = left
            raise ParameterError("mass position s", s, f"0 <= s <= L = {self.arm.L:g} m for 0 <= t <= t_end "
                                 f"(the mass leaves the arm at t = {t:.6g} s)")

    def with_options(self, ramp: float | None = None, start: str | None = None,
                     beam_weight: bool | None = None) -> Case:
        """The same case with options changed.

        Parameters
        ----------
        ramp : float, optional
            Replace every rate step by a cosine ramp of this duration (s), at least
            :data:`flexarm.arm.motion.MIN_RAMP` and fitting in its segment; refused for a case
            already ramped or with no rate step.
        start : {'straight', 'static'}, optional
        beam_weight : bool, optional

        Returns
        -------
        Case
        """
        case = self
        if ramp is not None:
            if self.ramp is not None:
                raise ParameterError("ramp", ramp, "unset: this case is ramped already")
            if not self.motion.rate_steps:
                raise ParameterError("ramp", ramp, f"unset: case {self.name} has no rate step to ramp")
            case = replace(case, motion=case.motion.ramped(ramp), ramp=float(ramp))
        if start is not None:
            case = replace(case, start=start)
        if beam_weight is not None:
            case = replace(case, beam_weight=beam_weight)
        return case


    def with_arm(self, **changes: Any) -> Case:
        """The same motion on an arm with ``changes`` (:class:`Arm` fields, e.g. ``hub_radius=0.5,
        tip_mass=0.5``), each checked as :class:`Arm` checks it, the mass still on the arm. The
        name stays (a table names a registered case changed so "(user case)"); the description
        says what changed."""
        known = [f.name for f in fields(Arm)]
        for k in changes:
            if k not in known:
                raise ParameterError("arm property", k, "one of " + ", ".join(known))
        arm = replace(self.arm, **changes)
        said = ", ".join(f"{k} = {getattr(arm, k)}" for k in changes if getattr(arm, k) != getattr(self.arm, k))
        return replace(self, arm=arm, description=self.description + (f" (its arm changed: {said})" if said else ""))


#: What names a case wherever one is taken: a registered name, a TOML file's path, or a Case.
CaseLike: TypeAlias = "str | os.PathLike[str] | Case"


def _rates(t1, t_end, s, alpha, theta):
    return segments([(t1, {"s": ("rate", s), "alpha": ("rate", alpha), "theta": ("rate", theta)}),
                     (t_end, {k: ("rate", 0.0) for k in ("s", "alpha", "theta")})])


def _case4(theta0):
    m = _rates(8.0, 12.0, 0.25, PI / 8, 0.0)
    return replace(m, theta=replace(m.theta, q0=theta0))


def _case5():
    acc = {"s": 1 / 8, "alpha": PI / 16, "theta": PI / 48}
    return segments([(4.0, {k: ("accel", v) for k, v in acc.items()}),
                     (8.0, {k: ("accel", -v) for k, v in acc.items()}),
                     (12.0, {k: ("rate", 0.0) for k in acc})])


def _yau_fung():
    arm = replace(PAPER_ARM, m=0.5 * PAPER_ARM.rho_A * PAPER_ARM.L, g=0.0)
    tau0 = arm.L**2 * math.sqrt(arm.rho_A / arm.EI_z)
    return Case("yau-fung", arm, yau_fung(tau0, arm.L), 25.0 * tau0,
                "Yau & Fung (2002) validation: horizontal plane, no gravity, N = 0.5, mass from "
                "(0.025, 0.2) L to (0.8, 0.1) L in T = 5, run to T = 25")


_REGISTRY = {
    "case1": lambda: Case("case1", PAPER_ARM, _rates(5.0, 10.0, 0.25, 0.4 * PI, 0.0), 10.0,
                          "s' = 0.25 m/s, alpha' = 0.4 pi rad/s for 0 < t <= 5, then rest (horizontal rotation)"),
    "case2": lambda: Case("case2", PAPER_ARM, _rates(5.0, 10.0, 0.25, 0.0, 0.04 * PI), 10.0,
                          "s' = 0.25 m/s, theta' = 0.04 pi rad/s for 0 < t <= 5, then rest (vertical rotation)"),
    "case3": lambda: Case("case3", PAPER_ARM, _rates(5.0, 10.0, 0.25, 0.4 * PI, 0.04 * PI), 10.0,
                          "s' = 0.25 m/s, alpha' = 0.4 pi, theta' = 0.04 pi rad/s for 0 < t <= 5, then rest"),
    "case4a": lambda: Case("case4a", PAPER_ARM, _case4(0.0), 12.0,
                           "s' = 0.25 m/s, alpha' = pi/8 rad/s for 0 < t <= 8, theta = 0"),
    "case4b": lambda: Case("case4b", PAPER_ARM, _case4(PI / 8), 12.0,
                           "s' = 0.25 m/s, alpha' = pi/8 rad/s for 0 < t <= 8, theta = pi/8"),
    "case4c": lambda: Case("case4c", PAPER_ARM, _case4(PI / 4), 12.0,
                           "s' = 0.25 m/s, alpha' = pi/8 rad/s for 0 < t <= 8, theta = pi/4"),
    "case5": lambda: Case("case5", PAPER_ARM, _case5(), 12.0,
                          "s'' = 1/8, alpha'' = pi/16, theta'' = pi/48 for t <= 4, the negatives "
                          "for 4 < t <= 8, then rest"),
    "yau-fung": _yau_fung,
}


def names() -> tuple[str, ...]:
    """The registered case names."""
    return tuple(_REGISTRY)


@cache
def _registered(name: str, ramp: float | None, start: str | None, beam_weight: bool | None) -> Case:
    """The registered case ``name`` with its options, built once (a case checks its whole motion
    when built: studies ask for the same few cases thousands of times). Every argument is given,
    so that equal requests share one cache key."""
    if (ramp, start, beam_weight) != (None, None, None):
        return _registered(name, None, None, None).with_options(ramp=ramp, start=start, beam_weight=beam_weight)
    return _REGISTRY[name]()


def get(name: CaseLike, ramp: float | None = None, start: str | None = None,
        beam_weight: bool | None = None) -> Case:
    """A case by name, from a file, or as given, with options.

    Parameters
    ----------
    name : str, path or Case
        A registered name (:func:`names`), the path of a TOML case file (:func:`load`), or a
        :class:`Case`, which passes through.
    ramp : float, optional
        Replace the case's rate steps by cosine ramps of this duration (s).
    start : {'straight', 'static'}, optional
        Override the case's start.
    beam_weight : bool, optional
        Override the case's beam weight.

    Returns
    -------
    Case

    Examples
    --------
    >>> from flexarm.arm import cases
    >>> c = cases.get("case3", ramp=0.5, start="static")
    >>> c.t_end, c.ramp, c.start
    (10.0, 0.5, 'static')
    >>> sorted(c.motion.rate_steps)          # the ramps have replaced every rate step
    []
    """
    if isinstance(name, str) and name in _REGISTRY:
        try:
            return _registered(name, ramp, start, beam_weight)
        except TypeError:                 # an unhashable option: checked, and refused, uncached
            return _registered(name, None, None, None).with_options(ramp=ramp, start=start, beam_weight=beam_weight)
    if isinstance(name, Case):
        case = name
    elif _text_path(name) and Path(name).suffix.lower() == ".toml":
        case = load(name)
    else:
        raise ParameterError("case", name, "one of " + ", ".join(_REGISTRY) + ", a .toml case file, or a Case")
    return case.with_options(ramp=ramp, start=start, beam_weight=beam_weight)


def _text_path(value: object) -> bool:
    """Whether ``value`` is a path given as text: a str or an os.PathLike of str."""
    return isinstance(value, (str, os.PathLike)) and isinstance(os.fspath(value), str)


def same_problem(a: Case, b: Case) -> bool:
    """Whether two Cases define the same problem: equal in every field but their descriptions."""
    return a is b or all(getattr(a, f.name) == getattr(b, f.name) for f in fields(Case) if f.name != "description")


def registered(case):
    """Whether ``case`` is a registered case by its content (the registered case of its name
    with its options: arm, motion, end time; its description aside), not merely by its name."""
    if case.name not in _REGISTRY:
        return False
    try:
        return same_problem(case, _registered(case.name, case.ramp, case.start, case.beam_weight))
    except ParameterError:                # options the registered case cannot take (a ramp without rate steps)
        return False


def to_dict(case: Case) -> dict[str, Any]:
    """The case as JSON-ready data that :func:`from_dict` turns back into an equal Case.

    A registered case with its options is written by name; any other case (from a file, or
    built in Python) in full: arm, profiles (a rest-to-rest move by its parameters, a
    tabulated one by its samples and its file's SHA-256), end time and options. A case with a
    profile given by a function (other than the registered ones) is written with ``motion =
    None``, which :func:`from_dict` refuses.
    """
    if case.name in _REGISTRY:
        named = {"case": case.name, "ramp": case.ramp, "start": case.start, "beam_weight": case.beam_weight}
        if from_dict(named) == case:
            return named
    coords = [_coordinate_data(p) for p in (case.motion.s, case.motion.alpha, case.motion.theta)]
    motion = None
    if all(c is not None for c in coords):      # none a function
        motion = dict(zip(_COORDS, coords))
    return {"case": {"name": case.name, "description": case.description, "t_end": case.t_end, "start": case.start,
                     "beam_weight": case.beam_weight, "ramp": case.ramp, "arm": asdict(case.arm), "motion": motion}}


def from_dict(data: Mapping[str, Any]) -> Case:
    """The Case of :func:`to_dict`'s data."""
    case = data["case"]
    if isinstance(case, str):
        return get(case, ramp=data.get("ramp"), start=data.get("start"), beam_weight=data.get("beam_weight"))
    if case.get("motion") is None:
        raise ParameterError("case", case.get("name"), "a registered case or one of piecewise profiles: "
                             "this one's motion is given by functions and was not recorded")
    motion = Motion(*(_coordinate(case["motion"][c]) for c in _COORDS))
    return Case(case["name"], Arm(**case["arm"]), motion, case["t_end"], case["description"], case["start"],
                case["beam_weight"], case["ramp"])


_MOVE_FIELDS = ("profile", "amount", "duration", "start", "q0", "accel_time")


def _coordinate_data(p: Any) -> dict[str, Any] | None:
    """One coordinate as JSON-ready data (:func:`_coordinate` rebuilds it), None for a function."""
    if isinstance(p, Profile):
        out = {"q0": p.q0, "knots": list(p.knots), "accel": list(p.accel), "rate_steps": list(p.rate_steps),
               "ramps": [list(r) for r in p.ramps]}
        if p.moves:                              # only then: the records of cases without moves are unchanged
            out["moves"] = [[getattr(m, f) for f in _MOVE_FIELDS] for m in p.moves]
        return out
    if isinstance(p, RestToRest):
        return {"rest_to_rest": {f: getattr(p, f) for f in _MOVE_FIELDS}}
    if isinstance(p, Tabulated):
        return {"tabulated": {"t": list(p.t), "q": list(p.q), "sha256": p.sha256}}
    return None


def _coordinate(m: Mapping[str, Any]) -> Any:
    """The coordinate of :func:`_coordinate_data`'s data."""
    if "rest_to_rest" in m:
        return RestToRest(**m["rest_to_rest"])
    if "tabulated" in m:
        d = m["tabulated"]
        return Tabulated(tuple(d["t"]), tuple(d["q"]), d["sha256"])
    return Profile(m["q0"], tuple(m["knots"]), tuple(m["accel"]), tuple(m["rate_steps"]),
                   tuple(tuple(r) for r in m["ramps"]), tuple(RestToRest(*r) for r in m.get("moves", ())))


# -- users' cases in TOML -----------------------------------------------------------------

_TOP = {"name", "description", "t_end", "start", "beam_weight", "ramp", "arm", "initial", "segment", "motion"}
_ARM = {"E", "rho", "A", "I_y", "I_z", "L", "m", "g"} | set(EXTENSIONS)
_COORDS = ("s", "alpha", "theta")
_SEGMENT = {"until"} | {f"{c}_{k}" for c in _COORDS for k in ("rate", "accel", "move", "profile", "accel_time")}
_MOTION = {"file"}


def load(path: str | os.PathLike[str]) -> Case:
    """A case from a TOML file (format in the README; an example is examples/custom_case.toml).

    Parameters
    ----------
    path : str or os.PathLike
        The case file.

    Returns
    -------
    Case

    Raises
    ------
    ParameterError
        For an unreadable file, invalid TOML, an unknown key, or a value out of range; the
        message names the file and the key.
    """
    if not _text_path(path):
        raise ParameterError("case file", path, "a path (str or os.PathLike) of a .toml file")
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise ParameterError("case file", str(path), f"a readable TOML file ({e.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ParameterError("case file", str(path), f"valid TOML in UTF-8 ({e})") from None
    where = f"case file {path}"

    def within(build, *args, prefix="", **kwargs):
        """build(*args, **kwargs), its ParameterError naming the file (and the table, prefix)."""
        try:
            return build(*args, **kwargs)
        except ParameterError as e:
            raise ParameterError(f"{where}: {prefix}{e.name}", e.value, e.valid) from None

    def text(key):
        value = doc.get(key, "")
        if not isinstance(value, str):
            raise ParameterError(f"{where}: {key}", value, "a string")
        return value

    def keys(table, allowed, label):
        if not isinstance(table, dict):
            raise ParameterError(f"{where}: {label}", table, "a table")
        for k in table:
            if k not in allowed:
                raise ParameterError(f"{where}: key {label}.{k}" if label else f"{where}: key {k}",
                                     table[k], "one of the keys " + ", ".join(sorted(allowed)))

    def number(value, label):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"{where}: {label}", value, "a finite number")
        return float(value)

    keys(doc, _TOP, "")
    arm_table = doc.get("arm", {})
    keys(arm_table, _ARM, "arm")
    def arm_value(k, v):
        if k != "extensible":                     # the Arm checks the range, non-finite values included
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f"{where}: arm.{k}", v, "a number")
            return float(v)
        if not isinstance(v, bool):
            raise ParameterError(f"{where}: arm.extensible", v, "true or false (the axial stretch)")
        return v

    arm = within(replace, PAPER_ARM, **{k: arm_value(k, v) for k, v in arm_table.items()}, prefix="arm.")
    initial = doc.get("initial", {})
    keys(initial, set(_COORDS), "initial")
    q0 = (number(initial.get("s", 0.0), "initial.s"), number(initial.get("alpha", 0.0), "initial.alpha"),
          number(initial.get("theta", 0.0), "initial.theta"))
    description = text("description")
    if "motion" in doc:                          # a trajectory from a file
        keys(doc["motion"], _MOTION, "motion")
        if "segment" in doc:
            raise ParameterError(f"{where}: segment", "given with [motion] file",
                                 "no [[segment]] tables where [motion] file gives the trajectory")
        motion, digest, source = _trajectory(path, doc["motion"], q0, arm, where)
        description += f"{' ' if description else ''}(trajectory {source}, sha256 {digest})"
        last = max(p.t[-1] for p in (motion.s, motion.alpha, motion.theta) if isinstance(p, Tabulated))
        t_end = number(doc.get("t_end", last), "t_end")
        if not 0.0 < t_end <= MAX_TIME:
            raise ParameterError(f"{where}: t_end", t_end, f"0 < t_end <= {MAX_TIME:g} s")
    else:
        motion, last = _segments(doc.get("segment"), q0, arm, where, number)
        t_end = number(doc.get("t_end", last), "t_end")
        if not 0.0 < t_end <= last:
            raise ParameterError(f"{where}: t_end", t_end, f"0 < t_end <= the last segment's end, {last:g} s")
    beam_weight = doc.get("beam_weight", True)
    if not isinstance(beam_weight, bool):
        raise ParameterError(f"{where}: beam_weight", beam_weight, "true or false")
    name = text("name") or str(path)
    case = within(Case, name, arm, motion, t_end, description,
                  one_of(f"{where}: start", doc.get("start", "straight"), STARTS), beam_weight)
    ramp = doc.get("ramp")
    return within(case.with_options, number(ramp, "ramp")) if ramp is not None else case


def _segments(rows: Any, q0: tuple[float, float, float], arm: Arm, where: str, number: Any) -> tuple[Motion, float]:
    """The motion of a case file's [[segment]] tables and the last one's end (s)."""
    if not isinstance(rows, list) or not rows:
        raise ParameterError(f"{where}: segment", rows, "one or more [[segment]] tables")
    motion_rows, moving_s = [], []
    for i, row in enumerate(rows, 1):
        if not isinstance(row, dict):
            raise ParameterError(f"{where}: segment[{i}]", row, "a table")
        for k in row:
            if k not in _SEGMENT:
                raise ParameterError(f"{where}: key segment[{i}].{k}", row[k],
                                     "one of the keys " + ", ".join(sorted(_SEGMENT)))
        if "until" not in row:
            raise ParameterError(f"{where}: segment[{i}].until", None, "the segment's end time (s)")
        spec: dict[str, tuple[str, Any]] = {}
        for c in _COORDS:
            given = [k for k in ("rate", "accel", "move") if f"{c}_{k}" in row]
            if len(given) > 1:
                raise ParameterError(f"{where}: segment[{i}]", " and ".join(f"{c}_{k}" for k in given),
                                     f"at most one of {c}_rate, {c}_accel" + (f", {c}_move (a move rests at both "
                                     "ends of its segment)" if "move" in given else f", {c}_move"))
            if given == ["move"]:
                spec[c] = ("move", _move_keys(row, c, f"segment[{i}]", where, number))
                if c == "s":
                    moving_s.append(i)
            else:
                for k in ("profile", "accel_time"):
                    if f"{c}_{k}" in row:
                        raise ParameterError(f"{where}: segment[{i}].{c}_{k}", row[f"{c}_{k}"],
                                             f"unset without {c}_move (a key of a move)")
                if given:
                    spec[c] = (given[0], number(row[f"{c}_{given[0]}"], f"segment[{i}].{c}_{given[0]}"))
        motion_rows.append((number(row["until"], f"segment[{i}].until"), spec))
    try:
        motion = segments(motion_rows, q0)
    except ParameterError as e:
        raise ParameterError(f"{where}: {e.name}", e.value, e.valid) from None
    ends = [0.0] + [t for t, _ in motion_rows]
    for i in moving_s:                           # a move is monotone: its ends keep it on the arm or not
        a, b = (float(motion.s.evaluate([t])[0][0]) for t in (ends[i - 1], ends[i]))
        if not (-1e-12 * arm.L <= min(a, b) and max(a, b) <= arm.L * (1 + 1e-12)):
            raise ParameterError(f"{where}: segment[{i}].s_move", motion_rows[i - 1][1]["s"][1][1],
                                 f"a move that keeps the mass on the arm, 0 <= s <= L = {arm.L:g} m "
                                 f"(from s = {a:g} m it ends at {b:g} m)")
    return motion, motion_rows[-1][0]


def _move_keys(row: Mapping[str, Any], c: str, segment: str, where: str, number: Any) -> tuple[str, float, float]:
    """A segment's ``(profile, amount, accel_time)`` for coordinate c, its keys checked."""
    label = f"{where}: {segment}"
    amount = number(row[f"{c}_move"], f"{segment}.{c}_move")
    profile = row.get(f"{c}_profile")
    if profile not in PROFILES:
        raise ParameterError(f"{label}.{c}_profile", profile,
                             f"one of {', '.join(PROFILES)} (the profile of {c}_move)")
    if f"{c}_accel_time" in row and profile != "trapezoid":
        raise ParameterError(f"{label}.{c}_accel_time", row[f"{c}_accel_time"],
                             f"unset unless {c}_profile = 'trapezoid' (a {profile} move has no coast)")
    accel_time = number(row.get(f"{c}_accel_time", 0.25), f"{segment}.{c}_accel_time")
    if not 0.0 < accel_time <= 0.5:
        raise ParameterError(f"{label}.{c}_accel_time", accel_time,
                             "a fraction of the segment's duration in (0, 0.5] (0.5: no coast)")
    return profile, amount, accel_time


def _trajectory(path: Any, table: Mapping[str, Any], q0: tuple[float, float, float], arm: Arm,
                where: str) -> tuple[Motion, str, str]:
    """The motion of a case file's [motion] table (its ``file``, relative to the case file), the
    trajectory file's SHA-256 and its name as given."""
    file = table.get("file")
    if not isinstance(file, str) or not file:
        raise ParameterError(f"{where}: motion.file", file, "the path of a CSV file of samples (relative to the case file)")
    label = f"{where}: motion.file "
    shown = os.fspath(Path(path).parent / file)
    motion, digest = read_csv(shown, q0, label)
    if isinstance(motion.s, Tabulated):
        s = np.asarray(motion.s.q)
        bad = (s < 0.0) | (s > arm.L)
        if bad.any():
            i = int(np.argmax(bad))
            raise ParameterError(f"{label}{shown}: row {i + 1}: s", float(s[i]),
                                 f"0 <= s <= L = {arm.L:g} m (the mass on the arm)")
    try:
        check_resolution(motion, arm)
    except ParameterError as e:
        raise ParameterError(f"{label}{shown}: {e.name}", e.value, e.valid) from None
    return motion, digest, file
