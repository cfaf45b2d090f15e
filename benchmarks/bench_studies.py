"""Wall time of the comparison studies on cases 1-5: cold (empty cache) and warm, and the
speedup from 1 to 2 local workers.

    python benchmarks/bench_studies.py [--set full|quick] [--repeat 3]

The set is what ``flexarm compare``, ``converge`` and ``errata`` run by default on cases 1-5
(``full``), or a reduced one (``quick``: case 5 only). Cold runs use a fresh cache folder each
time; warm runs read that folder back. The worker speedup is measured on the quick set, cold,
so that both timings run the same computations.
"""

import argparse
import os
import statistics
import tempfile
import time

from flexarm.arm import RunSpec
from flexarm.compare import agreement, errata, studies
from flexarm.compare.cache import Cache

CASES = ("case1", "case2", "case3", "case4a", "case4b", "case4c", "case5")


def study_set(names, **sweep):
    """Every default study on ``names``: agreement, the three convergence studies of each
    case, the errata impact and the findings (the findings only with every case)."""
    agreement.agreement(agreement.variants(names), **sweep)
    for name in names:
        studies.convergence(RunSpec(name, "modal"), "modes", **sweep)
        studies.convergence(RunSpec(name, "fem"), "mesh", **sweep)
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
    args = p.parse_args()
    names = CASES if args.set == "full" else ("case5",)
    print(f"{os.cpu_count()} cores; the {args.set} set: {', '.join(names)}")
    with tempfile.TemporaryDirectory() as root:
        cold, warm = [], []
        for k in range(args.repeat if args.set == "quick" else 1):
            store = os.path.join(root, f"cold{k}")
            cold.append(timed(lambda: study_set(names, cache=Cache(store), progress=False)))
            warm.append(timed(lambda: study_set(names, cache=Cache(store), progress=False)))
        print(f"cold, all cores : median {statistics.median(cold):8.1f} s")
        print(f"warm            : median {statistics.median(warm):8.2f} s  ({statistics.median(cold) / statistics.median(warm):.0f}x faster)")
        one = [timed(lambda: study_set(("case5",), cache=False, workers=1, progress=False)) for _ in range(args.repeat)]
        two = [timed(lambda: study_set(("case5",), cache=False, workers=2, progress=False)) for _ in range(args.repeat)]
        print(f"quick set, 1 worker : median {statistics.median(one):7.1f} s")
        print(f"quick set, 2 workers: median {statistics.median(two):7.1f} s  (speedup {statistics.median(one) / statistics.median(two):.2f}x)")


if __name__ == "__main__":
    main()
