"""Section 9, the solvers named by ``flexarm reproduce --solvers``: the agreement of every pair of
them on the plan's agreement variants, and each one's own convergence in its resolution (its
record's) with the observed orders. Absent from the default report (the plan's ``solvers`` empty).

A solver's run that fails (raises, breaks the run contract, goes non-finite, or takes longer than
the report's ``timeout``) is named in the section, and the other solvers' results are kept.
"""

from dataclasses import dataclass, field, fields

import pandas as pd

from ...arm import NonFiniteError, ParameterError, cases, solvers
from ...arm.spec import RunSpec
from .. import agreement, studies
from .stages import Results
from .words import variants


@dataclass(frozen=True)
class Outside:
    """The section's tables: ``agreement`` (:func:`~flexarm.compare.agreement.agreement` over the
    pairs of ``names``), and per solver not flexarm's own its convergence study's table, or the
    one line of its failure (``convergence``: name -> DataFrame or str)."""

    names: tuple
    agreement: pd.DataFrame
    convergence: dict = field(default_factory=dict)


def check(names):
    """The solvers ``names`` as a tuple, refused before any work (ParameterError naming
    ``solvers``) unless two or more distinct registered ones."""
    names = tuple(names)
    if len(names) < 2 or len(set(names)) < len(names):
        raise ParameterError("solvers", ",".join(map(str, names)), "two or more distinct solvers")
    for name in names:
        solvers.get(name)
    return names


def own_study(plan, name):
    """(study, base RunSpec, values, reference) of solver ``name``'s convergence on the plan's
    first convergence case: its resolution's study (modes for n_modes, mesh for n_elements, dt
    without one) at the plan's values and reference, within the record's range."""
    record = solvers.get(name)
    case = cases.get(plan.convergence[0][0], ramp=plan.convergence[0][1])
    field_name = None if record.resolution is None else record.resolution.name
    if field_name == "n_modes":
        study, values, reference = "modes", plan.modes, plan.mode_reference
    elif field_name == "n_elements":
        study, values, reference = "mesh", plan.mesh, plan.mesh_reference
    else:
        return "dt", RunSpec(case, name), plan.dts[:-1], plan.dts[-1]
    high = record.resolution.high
    reference = min(reference, high)
    return study, RunSpec(case, name, dt=plan.study_dt), tuple(v for v in values if v < reference), reference


def compute(plan, cache, executor=None, workers=None, progress=True, timeout=None):
    """The section's :class:`Outside` for ``plan.solvers`` (None if it names none)."""
    names = tuple(plan.solvers)
    if not names:
        return None
    options = dict(cache=cache, executor=executor, workers=workers, progress=progress, timeout=timeout)
    agree = agreement.agreement(agreement.variants(**plan.agreement), solvers_=names, **options)
    convergence = {}
    for name in names:
        if solvers.get(name).builtin:
            continue
        study, base, values, reference = own_study(plan, name)
        try:
            convergence[name] = studies.convergence(base, study, values, reference, **options)
        except (solvers.SolverError, NonFiniteError) as e:
            convergence[name] = str(e).splitlines()[0]
    return Outside(names, agree, convergence)


@dataclass(frozen=True)
class WithOutside(Results):
    """The report's :class:`~.stages.Results` and section 9's :class:`Outside`."""

    outside: Outside | None = None


def attach(results, outside):
    """``results`` with section 9's tables (``outside``; None: the results as they are)."""
    if outside is None:
        return results
    return WithOutside(**{f.name: getattr(results, f.name) for f in fields(results)}, outside=outside)


def write(doc, plan, results):
    """Section 9 from ``results.outside`` (nothing if the report names no solvers)."""
    outside = getattr(results, "outside", None)
    if outside is None:
        return
    df, names = outside.agreement, outside.names
    doc.heading("9. The solvers " + ", ".join(names))
    run = df.attrs["run"]
    doc.text(f"Every pair a vs b of {', '.join(names)} on the variants ({variants(df)}), at the agreement "
             f"thresholds' settings (`thresholds.toml`: {run['n_modes']} modes, {run['n_elements']} elements, "
             f"dt = {run['dt']:g} s, {run['integrator']} where a solver runs it, else its own). `tip` is max |d_a - "
             "d_b| / max |d_b|, d = (tip v, tip w). Only " + " vs ".join(agreement.PAIR) + " has thresholds; the "
             "other pairs are measured, not checked (no threshold).")
    for line in df.attrs.get("failed", []):
        doc.text(f"**Failed:** {line}. Its pairs have no numbers; the others are kept.")
    if df.attrs.get("left_out"):
        doc.text("**Left out** (an arm of your own that a solver does not model): "
                 + "; ".join(df.attrs["left_out"]) + ".")
    doc.table("outside_agreement", df, ["case", "ramp", "formulation", "moving", "start", "pair", "tip", "free",
                                        "v_rel", "w_rel", "limit", "ok"])
    for name, table in outside.convergence.items():
        doc.heading(f"The convergence of {name}", 3)
        if isinstance(table, str):
            doc.text(f"**Failed:** {table}.")
            continue
        study = table.attrs["study"]
        column = studies.STUDIES[study][0]
        doc.text(f"The {study} study of {table.attrs['base']}, against {table.attrs['reference']} (its own error "
                 f"about {table.attrs['reference_error']:.2g}): the error of each row against the reference and the "
                 "order observed from successive differences.")
        doc.table(f"outside_convergence_{name}", table, [column, "tip", "free", "v_rel", "w_rel", "difference",
                                                         "order", "seconds"])
