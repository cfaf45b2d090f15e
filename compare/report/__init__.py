"""``flexarm reproduce``: the paper's runs redone and cross-checked, as one report folder.

The report is a :class:`~.plan.Plan` (:data:`PLANS`: the full report and the quick one), the
stages that run its studies (:mod:`.stages`: each stage sweeps the runs of all its studies at
once, longest first, with one progress bar; an interrupted report, rerun, resumes from the runs
already cached, and a second run is served from the cache whole), and one module per section,
each writing its part of the document from the :class:`~.stages.Results` it reads by name:
:mod:`.header`, :mod:`.figures` (1), :mod:`.agreement` (2), :mod:`.convergence` (3),
:mod:`.errata` (4), :mod:`.findings` (5), :mod:`.exact` (6), :mod:`.limits` (7), :mod:`.residual` (8), with
solvers named (``flexarm reproduce --solvers``) :mod:`.outside` (9), and :mod:`.own_arm`, the arm of your own
(9, or 10 after :mod:`.outside`).

    >>> from flexarm.compare import report
    >>> sorted(report.PLANS)
    ['full', 'quick']
"""

import os
import shutil
import tempfile
import time
import warnings
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

from ...arm.errors import ModelWarning, ParameterError
from ..cache import Cache, opened, remembering
from ..document import Document
from . import agreement, convergence, errata, exact, figures, findings, header, limits, outside, own_arm, residual
from .drafts import Drafts
from .header import LIBRARIES
from .plan import CONVERGENCE, FIGURES, PLANS, PRINTED, Plan
from .stages import Results, Stages, Timing, compute, convergence_studies, defaults_and_settings, figure_runs, references
from .words import studied

__all__ = ["reproduce", "write", "PLANS", "Plan", "Results", "CONVERGENCE", "FIGURES", "PRINTED", "LIBRARIES"]

#: The sections in reading order, each ``write(doc, plan, results)``.
SECTIONS = (header, figures, agreement, convergence, errata, findings, exact, limits, residual, outside, own_arm)

# the names the benchmarks and tests use
_Stages, _convergence_studies, _defaults_and_settings = Stages, convergence_studies, defaults_and_settings
_references, _figure_runs, _studied = references, figure_runs, studied


TITLE = "flexarm: the paper reproduced and cross-checked"


def write(plan, results, out, drafts=None):
    """Write the report of ``plan`` from its ``results`` (:class:`~.stages.Results`) to the folder
    ``out``, whole: into a new folder beside it, then moved into its place (a previous report
    there is replaced with all its files, and is kept if the writing fails). ``drafts``: a
    :class:`~.drafts.Drafts` whose figures are taken as they were drawn. Returns the folder."""
    out = target(out)
    doc = Document(TITLE)
    for section in SECTIONS:
        section.write(doc, plan, results)
    new = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}-new-"))
    try:
        if drafts is None:
            doc.write(new)
        else:
            doc.write(new, drafts.files())
        umask = os.umask(0)
        os.umask(umask)
        new.chmod(0o777 & ~umask)                    # mkdtemp's 0700 is not what a user expects
        if out.exists():
            old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}-old-"))
            os.replace(out, old / out.name)
            try:
                os.replace(new, out)
            except OSError:
                os.replace(old / out.name, out)      # the previous report back in its place
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(new, out)
    finally:
        shutil.rmtree(new, ignore_errors=True)
    return out


def target(out):
    """The report folder ``out`` checked before any work: a new folder, an empty one or a previous
    report's (which is replaced whole); its parent must be writable. Returns it as a Path."""
    out = Path(os.path.abspath(out))
    if out.exists() and not out.is_dir():
        raise ParameterError("out", str(out), "a folder (this is a file)")
    if out.is_dir():
        entries = sorted(p.name for p in out.iterdir())
        if entries and not _is_report(out):
            raise ParameterError("out", str(out), f"a new or empty folder, or a previous report's: this one holds "
                                 f"other files ({', '.join(entries[:3])}{', ...' if len(entries) > 3 else ''}), "
                                 "and the report replaces its folder whole")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryDirectory(dir=out.parent).cleanup()
    except OSError as e:
        raise ParameterError("out", str(out), f"a folder in a writable place ({out.parent}: {e.strerror or e})") from None
    return out


def _is_report(folder):
    """Whether ``folder`` holds a report that this function writes (its index.md's title)."""
    try:
        with open(folder / "index.md", encoding="utf-8") as f:
            return f.readline().rstrip("\n") == f"# {TITLE}"
    except (OSError, UnicodeDecodeError):
        return False


def reproduce(out="flexarm-report", quick=False, cache=True, executor=None, workers=None, progress=True, solvers=(),
              timeout=None):
    """Run the report's studies and write the report folder.

    Parameters
    ----------
    out : path
        The folder: a new one, an empty one or a previous report's, replaced whole (:func:`write`);
        refused before any work if it holds other files.
    quick : bool
        The reduced plan (:data:`PLANS` ``quick``: coarse settings, case 5 in every section but
        the paper's findings).
    cache : bool, path or Cache
        As :func:`~flexarm.compare.sweep.sweep`'s; False computes every run into a temporary cache
        (the studies read their runs back from it) and keeps none.
    executor, workers, progress
        As :func:`~flexarm.compare.sweep.sweep`'s.
    solvers : sequence of str
        Section 9's solvers (:mod:`.outside`): the agreement of every pair and the convergence
        of each that is not flexarm's own; empty (default): the report without it.
    timeout : float, optional
        Section 9's time limit (s) of a run of a solver that is not flexarm's own (the sweep's).

    Returns
    -------
    dict
        ``folder``, ``plan`` (the Plan), ``computed`` (runs computed, not read from the cache),
        ``seconds`` (wall time) and ``stages`` (seconds per stage).
    """
    start = time.perf_counter()
    plan = PLANS["quick" if quick else "full"]
    plan = replace(plan, solvers=outside.check(solvers)) if solvers else plan
    target(out)                                     # before any work
    kept = opened(cache)
    # what the measures derive from the cached runs is kept beside them and read back by the next
    # report (:func:`~flexarm.compare.cache.remembered`); nothing kept of a temporary cache
    with tempfile.TemporaryDirectory() as scratch, remembering() if kept is not None else nullcontext():
        store = kept or Cache(scratch)
        stores = store.stores
        stage = Stages(store, executor, workers, progress)
        drafts = Drafts(plan, SECTIONS, Path(scratch) / "figures", executor)
        try:
            with warnings.catch_warnings(record=True) as caught:
                # the model's warnings go into section 7 from every run's own check (results.warned),
                # cached or computed; shown here, they would repeat it
                warnings.simplefilter("always", ModelWarning)
                results = compute(plan, stage, ready=drafts.offer)
                results = outside.attach(results, outside.compute(plan, store, executor, workers, progress, timeout))
            for w in caught:
                if not issubclass(w.category, ModelWarning):
                    warnings.warn(w.message, w.category)
            computed = store.stores - stores
            timing = Timing(computed=computed, seconds=time.perf_counter() - start, stages=stage.times,
                            cache=None if kept is None else str(store.root))
            folder = write(plan, replace(results, timing=timing), out, drafts)
        finally:
            drafts.close()
    return dict(folder=folder, plan=plan, computed=computed, seconds=time.perf_counter() - start, stages=stage.times)
