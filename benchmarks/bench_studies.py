"""Wall time of the comparison studies on cases 1-5: cold (empty cache) and warm, and the
speedup from 1 to 2 local workers.

    python benchmarks/bench_studies.py [--set full|quick] [--repeat 3] [--kernels compiled|numpy]

The set is what ``flexarm compare``, ``converge`` (modes and mesh at its default dt = 1e-3 s,
dt with the default 8 modes) and ``errata`` run by default on cases 1-5 (``full``), or on
case 5 alone (``quick``). The cold run uses a fresh cache folder; warm runs read it back
(median). The worker speedup is the median over repeats of modal vs FEM agreement on case 5
(16 runs), uncached, with 1 and with 2 workers. ``--kernels numpy`` runs everything with
today's numpy kernels (the environment variable of :data:`flexarm.timestep.driver.KERNEL_VARIABLE`,
which the workers inherit), for the time before the compiled kernels.
"""

import argparse
import os
import statistics
import tempfile
import time

from flexarm.arm import RunSpec
from flexarm.compare import agreement, errata, studies
from flexarm.compare.cache import Cache
from flexarm.timestep.driver import KERNEL_VARIABLE

CASES = ("case1", "case2", "case3", "case4a", "case4b", "case4c", "case5")


def study_set(names, **sweep):
    """Every default study on ``names``: agreement, the three convergence studies of each
    case, the errata impact and the findings (the findings only with every case)."""
    agreement.agreement(agreement.variants(names), **sweep)
    for name in names:
        studies.convergence(RunSpec(name, "modal", dt=1e-3), "modes", **sweep)
        studies.convergence(RunSpec(name, "fem", dt=1e-3), "mesh", **sweep)
        studies.convergence(RunSpec(name, "modal"), "dt", **sweep)
    errata.impact(names, **sweep)
    if set(CASES) <= set(names):
        errata.findings(**sweep)


def timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", choices=("full", "quick"), default="quick")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--kernels", choices=("compiled", "numpy"), default="compiled")
    args = p.parse_args()
    os.environ[KERNEL_VARIABLE] = args.kernels
    names = CASES if args.set == "full" else ("case5",)
    print(f"{os.cpu_count()} cores; the {args.set} set: {', '.join(names)}; {args.kernels} kernels")
    with tempfile.TemporaryDirectory() as root:
        cold = timed(lambda: study_set(names, cache=Cache(root), progress=False))
        warm = [timed(lambda: study_set(names, cache=Cache(root), progress=False)) for _ in range(args.repeat)]
    print(f"cold, all cores : {cold:8.1f} s")
    print(f"warm            : {statistics.median(warm):8.2f} s median ({cold / statistics.median(warm):.0f}x faster)")
    pairs = agreement.variants(["case5"], ramps=(None,))
    one = [timed(lambda: agreement.agreement(pairs, cache=False, workers=1, progress=False)) for _ in range(args.repeat)]
    two = [timed(lambda: agreement.agreement(pairs, cache=False, workers=2, progress=False)) for _ in range(args.repeat)]
    print(f"agreement on case 5 (16 runs), 1 worker : {statistics.median(one):6.1f} s median")
    print(f"agreement on case 5 (16 runs), 2 workers: {statistics.median(two):6.1f} s median "
          f"(speedup {statistics.median(one) / statistics.median(two):.2f}x)")


if __name__ == "__main__":
    main()
