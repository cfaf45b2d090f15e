"""``flexarm reproduce``: the paper's runs redone and cross-checked, as one report folder.

The report is a :class:`~.plan.Plan` (:data:`PLANS`: the full report and the quick one), the
stages that run its studies (:mod:`.stages`: each stage sweeps the runs of all its studies at
once, longest first, with one progress bar; an interrupted report, rerun, resumes from the runs
already cached, and a second run is served from the cache whole), and one module per section,
each writing its part of the document from the :class:`~.stages.Results` it reads by name:
:mod:`.header`, :mod:`.figures` (1), :mod:`.agreement` (2), :mod:`.convergence` (3),
:mod:`.errata` (4), :mod:`.findings` (5), :mod:`.exact` (6), :mod:`.limits` (7).

    >>> from flexarm.compare import report
    >>> sorted(report.PLANS)
    ['full', 'quick']
"""

import tempfile
import time
import warnings
from dataclasses import replace

from ...arm.errors import ModelWarning
from ..cache import Cache
from ..document import Document
from ..sweep import _cache
from . import agreement, convergence, errata, exact, figures, findings, header, limits
from .header import LIBRARIES
from .plan import CONVERGENCE, FIGURES, PLANS, PRINTED, Plan
from .stages import Results, Stages, Timing, compute, convergence_studies, defaults_and_settings, figure_runs, references
from .words import studied

__all__ = ["reproduce", "write", "PLANS", "Plan", "Results", "CONVERGENCE", "FIGURES", "PRINTED", "LIBRARIES"]

#: The sections in reading order, each ``write(doc, plan, results)``.
SECTIONS = (header, figures, agreement, convergence, errata, findings, exact, limits)

# the names the benchmarks and tests use
_Stages, _convergence_studies, _defaults_and_settings = Stages, convergence_studies, defaults_and_settings
_references, _figure_runs, _studied = references, figure_runs, studied


def write(plan, results, out):
    """Write the report of ``plan`` from its ``results`` (:class:`~.stages.Results`) to the folder
    ``out``; returns the folder."""
    doc = Document("flexarm: the paper reproduced and cross-checked")
    for section in SECTIONS:
        section.write(doc, plan, results)
    return doc.write(out)


def reproduce(out="flexarm-report", quick=False, cache=True, executor=None, workers=None, progress=True):
    """Run the report's studies and write the report folder.

    Parameters
    ----------
    out : path
        The folder (made if needed); existing files of the report's names are replaced whole.
    quick : bool
        The reduced plan (:data:`PLANS` ``quick``: coarse settings, case 5 in every section but
        the paper's findings).
    cache : bool, path or Cache
        As :func:`~flexarm.compare.sweep.sweep`'s; False computes every run into a temporary cache
        (the studies read their runs back from it) and keeps none.
    executor, workers, progress
        As :func:`~flexarm.compare.sweep.sweep`'s.

    Returns
    -------
    dict
        ``folder``, ``plan`` (the Plan), ``computed`` (runs computed, not read from the cache),
        ``seconds`` (wall time) and ``stages`` (seconds per stage).
    """
    start = time.perf_counter()
    plan = PLANS["quick" if quick else "full"]
    with tempfile.TemporaryDirectory() as scratch:
        kept = _cache(cache)
        store = kept or Cache(scratch)
        stores = store.stores
        stage = Stages(store, executor, workers, progress)
        with warnings.catch_warnings(record=True) as caught:
            # the model's warnings go into section 7 from every run's own check (results.warned),
            # cached or computed; shown here, they would repeat it
            warnings.simplefilter("always", ModelWarning)
            results = compute(plan, stage)
        for w in caught:
            if not issubclass(w.category, ModelWarning):
                warnings.warn(w.message, w.category)
        computed = store.stores - stores
        timing = Timing(computed=computed, seconds=time.perf_counter() - start, stages=stage.times,
                        cache=None if kept is None else str(store.root))
        folder = write(plan, replace(results, timing=timing), out)
    return dict(folder=folder, plan=plan, computed=computed, seconds=time.perf_counter() - start, stages=stage.times)
