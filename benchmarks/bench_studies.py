"""Wall time of the report's studies on cases 1-5: cold (empty cache) and warm, and the speedup
from 1 to 2 local workers.

    python benchmarks/bench_studies.py [--set full|quick] [--repeat 3] [--kernels compiled|numpy] [--no-speedup]

The set is what ``flexarm reproduce`` studies (its plan, :data:`flexarm.compare.report.PLANS`):
modal vs FEM agreement on every variant, the mode, mesh and time-step convergence of every case
with the cheapest settings and the defaults check, the errata's impact and the paper's findings,
run in the report's stages (one sweep each, longest first) but without its figures of the paper
and without writing the report. ``full`` is the full report's plan (cases 1-5), ``quick`` the
reduced one (case 5). The cold run uses a fresh cache folder; warm runs read it back (median).
The worker speedup is the whole set cold with 1 worker against 2 (each from an empty cache;
``--no-speedup`` skips it), and the median over repeats of modal vs FEM agreement on case 5
(16 short runs, uncached). ``--kernels numpy`` runs everything with today's numpy kernels (the
environment variable of :data:`flexarm.timestep.driver.KERNEL_VARIABLE`, which the workers
inherit), for the time before the compiled kernels.
"""

import argparse
import os
import statistics
import tempfile
import time
import warnings
from functools import partial

from flexarm.arm.errors import ModelWarning
from flexarm.compare import agreement, errata, report
from flexarm.compare.cache import Cache
from flexarm.timestep.driver import KERNEL_VARIABLE


def study_set(plan, cache, workers=None):
    """Every study of the report's ``plan``, in its stages; returns (seconds per stage, runs computed)."""
    stores = cache.stores
    stage = report._Stages(cache, workers=workers, progress=False)
    stage("agreement", partial(agreement.agreement, agreement.variants(**plan.agreement)))
    stage("convergence", *[study for *_, study in report._convergence_studies(plan)],
          partial(report._defaults_and_settings, plan, report._references(plan)))
    stage("errata", partial(errata.impact, **plan.errata), partial(errata.findings, run=plan.findings))
    return stage.times, cache.stores - stores


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def cold(plan, workers=None):
    with tempfile.TemporaryDirectory() as root:
        return timed(lambda: study_set(plan, Cache(root), workers))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", choices=("full", "quick"), default="quick")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--kernels", choices=("compiled", "numpy"), default="compiled")
    p.add_argument("--no-speedup", action="store_true", help="skip the whole set's cold runs on 1 and 2 workers")
    args = p.parse_args()
    os.environ[KERNEL_VARIABLE] = args.kernels
    warnings.simplefilter("ignore", ModelWarning)        # the report's section 6 reports them; not timed here
    plan = report.PLANS[args.set]
    names = ", ".join(dict.fromkeys(n for n, _ in plan.convergence))
    print(f"{os.cpu_count()} cores; the {args.set} set (convergence on {names}); {args.kernels} kernels")
    with tempfile.TemporaryDirectory() as root:
        seconds, (stages, computed) = timed(lambda: study_set(plan, Cache(root)))
        warm = [timed(lambda: study_set(plan, Cache(root)))[0] for _ in range(args.repeat)]
    print(f"cold, all cores : {seconds:8.1f} s  ({computed} runs; "
          + ", ".join(f"{k} {v:.1f} s" for k, v in stages.items()) + ")")
    print(f"warm            : {statistics.median(warm):8.2f} s median ({seconds / statistics.median(warm):.0f}x faster)")
    if not args.no_speedup:
        (one, _), (two, _) = cold(plan, workers=1), cold(plan, workers=2)
        print(f"the set cold, 1 worker : {one:8.1f} s")
        print(f"the set cold, 2 workers: {two:8.1f} s (speedup {one / two:.2f}x)")
    pairs = agreement.variants(["case5"], ramps=(None,))
    one = [timed(lambda: agreement.agreement(pairs, cache=False, workers=1, progress=False))[0] for _ in range(args.repeat)]
    two = [timed(lambda: agreement.agreement(pairs, cache=False, workers=2, progress=False))[0] for _ in range(args.repeat)]
    print(f"agreement on case 5 (16 runs), 1 worker : {statistics.median(one):6.1f} s median")
    print(f"agreement on case 5 (16 runs), 2 workers: {statistics.median(two):6.1f} s median "
          f"(speedup {statistics.median(one) / statistics.median(two):.2f}x)")


if __name__ == "__main__":
    main()
