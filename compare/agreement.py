"""Modal vs FEM on the registered cases, and the agreement thresholds of ``thresholds.toml``.

The two discretizations share the equations, not their transcription (DESIGN.md): where they
agree, neither slipped. Each threshold bounds the primary measure (the tip deflection vector,
:func:`~flexarm.compare.measures.errors`) of the modal run against the FEM run, both at the
file's ``[run]`` settings, for one case x formulation x moving x start (x ramp) (x arm: the
case with an arm of your own, :mod:`.arms`).
"""

import itertools
import math
import warnings
from importlib import resources

import pandas as pd

from ..arm import cases, solvers
from ..arm.cases import tomllib
from ..arm.errors import ParameterError
from ..arm.spec import RunSpec
from . import arms as arms_
from . import measures
from .sweep import Failed, sweep

#: The variants a case is compared in, as the thresholds file names them (``ramp`` and ``arm``
#: optional there: None, the case's own motion and arm).
KEYS = ("case", "ramp", "formulation", "moving", "start", "arm")
#: The largest margin a threshold may have over the error measured when it was set.
MAX_MARGIN = 2.0
#: The two solvers compared: the first's run against the second's, each at its resolution of the
#: file's ``[run]`` (their records' resolution fields); the table's peaks are named after them.
PAIR = ("modal", "fem")


def thresholds(path=None):
    """The thresholds file: ``(run, entries)``, the ``[run]`` settings (a dict of RunSpec
    fields) and one dict per entry (:data:`KEYS`, ``measured``, ``limit``).

    Default: the ``thresholds.toml`` that ships with flexarm. Refused (ParameterError, naming
    the file and the entry) if an entry lacks a key or its limit is not between its measured
    value and :data:`MAX_MARGIN` times it.
    """
    where = path or "thresholds.toml"
    try:
        text = (resources.files(__package__) / "thresholds.toml").read_text() if path is None else open(path).read()
        data = tomllib.loads(text)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ParameterError("thresholds file", str(where), f"a readable TOML file ({error})") from None
    unknown = sorted(set(data) - {"run", "agreement"})
    if unknown:
        raise ParameterError(f"{where}: {unknown[0]}", data[unknown[0]], "a [run] table and [[agreement]] entries only")
    run, entries = data.get("run", {}), data.get("agreement", [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise ParameterError(f"{where}: agreement", entries, "[[agreement]] tables (an array of tables)")
    for i, e in enumerate(entries):
        _entry(e, f"{where}: agreement[{i}]")
    _run(run, f"{where}: run")
    return run, entries


#: The [run] keys of a thresholds file: the discretization both solvers run at.
RUN_KEYS = ("n_modes", "n_elements", "dt", "integrator")
ENTRY_KEYS = ("case", "formulation", "moving", "start", "measured", "limit")
#: The keys an entry may leave out (None: no ramp, the case's own arm).
OPTIONAL_KEYS = ("ramp", "arm")


def _number(where, value, ok, valid):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or not ok(value):
        raise ParameterError(where, value, valid)
    return float(value)


def _entry(e, where):
    """One [[agreement]] entry checked in place (ParameterError naming it and the key)."""
    missing = [k for k in ENTRY_KEYS if k not in e]
    if missing:
        raise ParameterError(where, e, "an entry with " + ", ".join(missing))
    unknown = sorted(set(e) - set(ENTRY_KEYS) - set(OPTIONAL_KEYS))
    if unknown:
        raise ParameterError(f"{where}.{unknown[0]}", e[unknown[0]], "one of the keys " + ", ".join(ENTRY_KEYS + OPTIONAL_KEYS))
    for key in ("case", "formulation", "moving", "start"):
        if not isinstance(e[key], str):
            raise ParameterError(f"{where}.{key}", e[key], "a string")
    measured = _number(f"{where}.measured", e["measured"], lambda v: v > 0, "a number > 0")
    _number(f"{where}.limit", e["limit"], lambda v: measured <= v <= MAX_MARGIN * measured,
            f"from measured = {measured:g} to {MAX_MARGIN:g} x measured")
    e.setdefault("ramp", None)
    if e["ramp"] is not None:
        _number(f"{where}.ramp", e["ramp"], lambda v: v > 0, "a duration > 0 (s)")
    e.setdefault("arm", None)
    if e["arm"] is not None:
        try:
            arms_.check(e["arm"])
        except ParameterError as error:
            raise ParameterError(f"{where}.arm", error.value, error.valid) from None


def _run(run, where):
    """The [run] table checked: every key of :data:`RUN_KEYS`, each valid for both solvers."""
    if not isinstance(run, dict):
        raise ParameterError(where, run, "a table [run] with " + ", ".join(RUN_KEYS))
    missing, unknown = [k for k in RUN_KEYS if k not in run], sorted(set(run) - set(RUN_KEYS))
    if missing or unknown:
        raise ParameterError(f"{where}.{(missing or unknown)[0]}", run.get((missing or unknown)[0], "absent"),
                             "a [run] table of exactly " + ", ".join(RUN_KEYS))
    try:
        for solver in PAIR:
            resolution = solvers.get(solver).resolution.name
            RunSpec("case5", solver, dt=run["dt"], integrator=run["integrator"], **{resolution: run[resolution]})
    except ParameterError as e:
        raise ParameterError(f"{where}.{e.name}", e.value, e.valid) from None


def variants(names=None, formulations=("paper", "consistent"), movings=("mass", "load"),
             starts=("straight", "static"), ramps=(None, 0.5), arms=None, solvers_=PAIR):
    """Every (case, ramp, formulation, moving, start, arm) of the given cases (default: all
    registered); a ramp applies to the cases with rate steps only.

    ``arms`` are arm variants (names of :data:`~flexarm.compare.arms.ARMS`) that the registered
    cases of :data:`~flexarm.compare.arms.CASES` among ``names`` are also compared with, each
    that every solver of ``solvers_`` models (its record's ``arm_properties``); default: every
    one of them where ``names`` is None (every registered case), none where cases are named.
    A variant's ``arm`` is None for the case's own arm.

    ``names`` may hold registered names, TOML case files and Cases. A case that is not a
    registered one by its content (:func:`~flexarm.arm.cases.registered`) is carried whole, as
    the variant's ``definition``, and no registered case's threshold applies to it, whatever its
    name; one named like a registered case is labelled so (:func:`label`) and warned about.
    """
    arms = (tuple(arms_.ARMS) if names is None else ()) if arms is None else tuple(arms)
    for name in arms:
        arms_.check(name)
    out = []
    for item in cases.names() if names is None else names:
        case = cases.get(item)
        own = {} if cases.registered(case) else {"definition": case}
        case_ramps = [r for r in ramps if r is None or case.motion.rate_steps]
        case_arms = [None] + [a for a in arms if not own and case.name in arms_.CASES
                              and all(arms_.modelled(a, s) for s in solvers_)]
        out += [dict(zip(KEYS, (label(case), *v, arm)), **own)
                for arm in case_arms for v in itertools.product(case_ramps, formulations, movings, starts)]
    return out


def label(case):
    """The name a case goes by in a table: its own, or, for a case named like a registered one
    that defines another problem, that name marked as not the registered case (with a warning)."""
    if case.name in cases.names() and not cases.registered(case):
        warnings.warn(f"case {case.name!r} is not the registered {case.name} (its arm, motion or options differ): "
                      f"it runs as defined, as '{case.name} (user case)', and no registered threshold applies",
                      UserCaseWarning, stacklevel=3)
        return f"{case.name} (user case)"
    return case.name


class UserCaseWarning(UserWarning):
    """A user's case is named like a registered one but defines another problem."""


def _spec(variant, solver, run):
    """The RunSpec of ``variant`` by ``solver`` at ``run``: its resolution field's value of
    ``run`` (if it has one), and ``run``'s integrator where it runs it, else its own default."""
    case = arms_.with_arm(variant.get("definition", variant["case"]), variant.get("arm"), ramp=variant.get("ramp"),
                          start=variant["start"])
    record = solvers.get(solver)
    resolution = {} if record.resolution is None else {record.resolution.name: run.get(record.resolution.name)}
    integrator = run.get("integrator", "newmark")
    return RunSpec(case, solver, dt=run.get("dt", 1e-3), formulation=variant["formulation"],
                   integrator=integrator if integrator in record.integrators else record.integrators[0],
                   moving=variant["moving"], **resolution)


def pairs(names):
    """Every pair of the solvers ``names`` (a, b), a before b in their order: a's run is measured
    against b's."""
    return list(itertools.combinations(names, 2))


def agreement(variants_=None, run=None, limits=None, solvers_=PAIR, limit=None, **sweep_options):
    """Modal vs FEM (or every pair of ``solvers_``) for every variant (default: every variant of
    every registered case).

    Parameters
    ----------
    variants_ : list of dict, optional
        Keys :data:`KEYS`, as :func:`variants` gives them.
    run : dict, optional
        ``n_modes``, ``n_elements``, ``dt``, ``integrator`` (default: the thresholds file's); each
        solver runs at its resolution field's value and at the integrator if it runs it (else
        at its own default).
    limits : list of dict, optional
        Threshold entries (:func:`thresholds`); each row of :data:`PAIR` that has one gets its
        ``limit`` and ``ok``.
    solvers_ : sequence of str
        The solvers compared (registered names, at least two, distinct): every pair of them
        (:func:`pairs`). Other than :data:`PAIR`, the table gets a row per variant and pair, with
        ``pair``, ``first``, ``second`` and ``failed``, and a run that fails is named there (and in
        ``attrs['failed']``) while the others' rows are kept (the sweep's ``keep_going``).
    limit : float, optional
        The limit of the pairs without a threshold (a fraction of the peak, 0.01 = 1 %); None:
        they have none (``limit`` NaN, ``ok`` None).

    A variant with an arm of your own (``arm``) that one of ``solvers_`` does not model is left
    out, and named in ``attrs['left_out']`` (one line each).

    Returns
    -------
    pandas.DataFrame
        Per variant (and pair): the error measures of the first run against the second
        (``tip``, the primary one, and the others of :func:`~flexarm.compare.measures.errors`,
        ``free`` over the free vibration), every solver's peaks (``modal_peak_v``, ``fem_peak_v``,
        ...), and ``limit``, ``measured`` and ``ok`` where a threshold applies.
    """
    default_run, default_limits = thresholds()
    run = default_run if run is None else run
    variants_ = variants() if variants_ is None else variants_
    limits = default_limits if limits is None else limits
    names = tuple(solvers_)
    many = names != PAIR
    if len(names) < 2 or len(set(names)) < len(names):
        raise ParameterError("solvers", ",".join(names), "two or more distinct solvers")
    for name in names:
        solvers.get(name)
    if limit is not None:
        _number("limit", limit, lambda v: 0 < v < 1, "a fraction of the peak, 0 < limit < 1 (0.01 = 1 %)")
    why = [_unmodelled(v, names) for v in variants_]
    variants_, left_out = [v for v, w in zip(variants_, why) if not w], [w for w in why if w]
    specs = [[_spec(v, name, run) for name in names] for v in variants_]
    done = iter(sweep([s for row in specs for s in row], **dict(sweep_options, keep_going=many)))
    table = {_key(e): e for e in limits}
    rows, failed = [], []
    for v, row_specs in zip(variants_, specs):
        runs = dict(zip(names, (next(done) for _ in row_specs)))
        peaks = {}
        for label, r in runs.items():
            if isinstance(r, Failed):
                failed.append(str(r))
                peaks.update({f"{label}_{k}": math.nan for k in ("peak_v", "peak_w", "peak_tip")})
            else:
                peaks.update({f"{label}_{k}": x for k, x in measures.peaks(r).items()})
        for first, second in pairs(names):
            a, b = runs[first], runs[second]
            broken = [str(r) for r in (a, b) if isinstance(r, Failed)]
            measured = {} if broken else dict(measures.errors(a, b), free=measures.errors(a, b, "free")["tip"])
            row = dict({k: v[k] for k in KEYS if k in v}, ramp=v.get("ramp"), arm=v.get("arm"), **measured)
            if many:
                row.update(pair=f"{first} vs {second}", first=first, second=second,
                           failed="; ".join(broken) or None)
            row.update(peaks)
            # a threshold is of the pair it was measured for, on a registered case
            entry = None if "definition" in v or (first, second) != PAIR else table.get(_key(v))
            if entry:
                row["measured"], row["limit"] = entry["measured"], entry["limit"]
            else:
                row["measured"], row["limit"] = math.nan, math.nan if limit is None else float(limit)
            tip = row.get("tip", math.nan)
            row["ok"] = None if row["limit"] != row["limit"] or tip != tip else bool(tip <= row["limit"])
            rows.append(row)
    df = pd.DataFrame(rows)
    df.attrs.update(run=dict(run), solvers=names, failed=list(dict.fromkeys(failed)),
                    left_out=list(dict.fromkeys(left_out)))
    return df


def _unmodelled(variant, names):
    """'case5+stretch: ivp does not model extensible' where a solver of ``names`` does not model
    the variant's arm, else ''."""
    arm = variant.get("arm")
    missing = [f"{n} does not model {', '.join(arms_.unmodelled(arm, n))}" for n in names
               if arm is not None and not arms_.modelled(arm, n)]
    return f"{variant['case']}+{arm}: " + "; ".join(missing) if missing else ""


def _key(v):
    ramp, arm = v.get("ramp"), v.get("arm")
    return (v["case"], None if ramp is None or ramp != ramp else float(ramp), str(v["formulation"]), v["moving"],
            v["start"], None if arm is None or arm != arm else arm)


def row_name(r):
    """A row's case as the one-line messages name it: 'case5', 'case5+hub', 'case1 ramp 0.5 s'."""
    arm = getattr(r, "arm", None)
    return (f"{r.case}{'' if arm is None or arm != arm else f'+{arm}'}"
            f"{'' if r.ramp is None or r.ramp != r.ramp else f' ramp {r.ramp:g} s'}")


def check(df):
    """The rows of an :func:`agreement` table past their threshold, as one line each."""
    bad = df[df["ok"] == False]                                    # noqa: E712 (None: no threshold)
    return [f"{row_name(r)} {r.formulation} "
            f"{r.moving} {r.start}: {getattr(r, 'pair', ' vs '.join(PAIR))} {r.tip:.3g} > limit {r.limit:.3g}"
            for r in bad.itertuples()]


def entries_from(df, margin=1.5):
    """Threshold entries from a measured :func:`agreement` table: ``limit = margin x measured``
    rounded up to two digits (for ``flexarm compare --write-thresholds``)."""
    def up(x):                                  # x rounded up to two significant digits
        unit = 10.0 ** (math.floor(math.log10(x)) - 1) if x > 0 else 1.0
        return float(f"{math.ceil(x / unit - 1e-9) * unit:.2g}")

    out = []
    for r in df.itertuples():
        measured = float(f"{r.tip:.4g}")
        limit = up(margin * measured)
        entry = {k: getattr(r, k) for k in KEYS}
        for key in OPTIONAL_KEYS:
            if entry[key] is None or entry[key] != entry[key]:
                entry.pop(key)
        out.append(dict(entry, measured=measured, limit=limit))
    return out


def write_thresholds(entries, run, path, note=""):
    """Write a thresholds file (the format :func:`thresholds` reads), ``note`` in its header."""
    from ..arm.files import atomic_path
    lines = ["# Modal vs FEM agreement: the primary measure (tip deflection vector) of the modal run",
             "# against the FEM run, both at [run]. measured: when the limit was set; limit <= 2 x measured."]
    lines += [f"# {line}" for line in note.splitlines()] + ["", "[run]"] + [f"{k} = {v!r}".replace("'", '"') for k, v in run.items()]
    for e in entries:
        lines += ["", "[[agreement]]"] + [f"{k} = {v!r}".replace("'", '"') for k, v in e.items()]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return path

