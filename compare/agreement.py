"""Modal vs FEM on the registered cases, and the agreement thresholds of ``thresholds.toml``.

The two discretizations share the equations, not their transcription (DESIGN.md): where they
agree, neither slipped. Each threshold bounds the primary measure (the tip deflection vector,
:func:`~flexarm.compare.measures.errors`) of the modal run against the FEM run, both at the
file's ``[run]`` settings, for one case x formulation x moving x start (x ramp).
"""

import itertools
import math
from importlib import resources

import pandas as pd

from ..arm import cases
from ..arm.cases import tomllib
from ..arm.errors import ParameterError
from ..arm.spec import RunSpec
from . import measures
from .sweep import sweep

#: The variants a case is compared in, as the thresholds file names them.
KEYS = ("case", "ramp", "formulation", "moving", "start")
#: The largest margin a threshold may have over the error measured when it was set.
MAX_MARGIN = 2.0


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
    run, entries = data.get("run", {}), data.get("agreement", [])
    for i, e in enumerate(entries):
        missing = [k for k in ("case", "formulation", "moving", "start", "measured", "limit") if k not in e]
        if missing:
            raise ParameterError(f"{where}: agreement[{i}]", e, "an entry with " + ", ".join(missing))
        if not e["measured"] <= e["limit"] <= MAX_MARGIN * e["measured"]:
            raise ParameterError(f"{where}: agreement[{i}].limit", e["limit"],
                                 f"from measured = {e['measured']:g} to {MAX_MARGIN:g} x measured")
        e.setdefault("ramp", None)
    return run, entries


def variants(names=None, formulations=("paper", "consistent"), movings=("mass", "load"),
             starts=("straight", "static"), ramps=(None, 0.5)):
    """Every (case, ramp, formulation, moving, start) of the given names (default: all
    registered); a ramp applies to the cases with rate steps only."""
    out = []
    for name in cases.names() if names is None else names:
        case_ramps = [r for r in ramps if r is None or cases.get(name).motion.rate_steps]
        out += [dict(zip(KEYS, (name, *v))) for v in itertools.product(case_ramps, formulations, movings, starts)]
    return out


def _spec(variant, solver, run):
    case = cases.get(variant["case"], ramp=variant.get("ramp"), start=variant["start"])
    resolution = {"n_modes": run.get("n_modes")} if solver == "modal" else {"n_elements": run.get("n_elements")}
    return RunSpec(case, solver, dt=run.get("dt", 1e-3), formulation=variant["formulation"],
                   integrator=run.get("integrator", "newmark"), moving=variant["moving"], **resolution)


def agreement(variants_=None, run=None, limits=None, **sweep_options):
    """Modal vs FEM for every variant (default: every variant of every registered case).

    Parameters
    ----------
    variants_ : list of dict, optional
        Keys :data:`KEYS`, as :func:`variants` gives them.
    run : dict, optional
        ``n_modes``, ``n_elements``, ``dt``, ``integrator`` (default: the thresholds file's).
    limits : list of dict, optional
        Threshold entries (:func:`thresholds`); each row that has one gets its ``limit`` and
        ``ok``.

    Returns
    -------
    pandas.DataFrame
        Per variant: the error measures of the modal run against the FEM run (``tip``, the
        primary one, and the others of :func:`~flexarm.compare.measures.errors`, ``free`` over
        the free vibration), both runs' peaks (``modal_peak_v``, ``fem_peak_v``, ...), and
        ``limit``, ``measured`` and ``ok`` where a threshold applies.
    """
    default_run, default_limits = thresholds()
    run = default_run if run is None else run
    variants_ = variants() if variants_ is None else variants_
    limits = default_limits if limits is None else limits
    pairs = [(_spec(v, "modal", run), _spec(v, "fem", run)) for v in variants_]
    done = sweep([s for pair in pairs for s in pair], **sweep_options)
    table = {_key(e): e for e in limits}
    rows = []
    for v, modal, fem in zip(variants_, done[0::2], done[1::2]):
        row = dict(v, ramp=v.get("ramp"), **measures.errors(modal, fem), free=measures.errors(modal, fem, "free")["tip"])
        for label, r in (("modal", modal), ("fem", fem)):
            row.update({f"{label}_{k}": x for k, x in measures.peaks(r).items()})
        entry = table.get(_key(v))
        row["measured"], row["limit"] = (entry["measured"], entry["limit"]) if entry else (math.nan, math.nan)
        row["ok"] = bool(row["tip"] <= entry["limit"]) if entry else None
        rows.append(row)
    df = pd.DataFrame(rows)
    df.attrs.update(run=dict(run))
    return df


def _key(v):
    ramp = v.get("ramp")
    return (v["case"], None if ramp is None else float(ramp), str(v["formulation"]), v["moving"], v["start"])


def check(df):
    """The rows of an :func:`agreement` table past their threshold, as one line each."""
    bad = df[df["ok"] == False]                                    # noqa: E712 (None: no threshold)
    return [f"{r.case}{'' if r.ramp is None or r.ramp != r.ramp else f' ramp {r.ramp:g} s'} {r.formulation} "
            f"{r.moving} {r.start}: modal vs fem {r.tip:.3g} > limit {r.limit:.3g}" for r in bad.itertuples()]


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
        if entry["ramp"] is None or entry["ramp"] != entry["ramp"]:
            entry.pop("ramp")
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

