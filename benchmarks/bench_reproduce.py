"""Wall time of ``flexarm reproduce``: cold (an empty run cache), then warm (the median of repeats
served from that cache), and the time of each stage, on all local cores.

    python benchmarks/bench_reproduce.py [--quick] [--repeat 3]
"""

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from flexarm.compare import report
from flexarm.compare.cache import Cache


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the reduced report")
    p.add_argument("--repeat", type=int, default=3, help="warm runs (default 3)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as root:
        runs = []
        for i in range(1 + args.repeat):
            start = time.perf_counter()
            done = report.reproduce(Path(root) / "out", quick=args.quick, cache=Cache(Path(root) / "cache"),
                                    progress=False)
            runs.append((time.perf_counter() - start, done))
    (cold, first), warm = runs[0], [t for t, _ in runs[1:]]
    print(f"{os.cpu_count()} cores; the {first['plan'].name} report")
    print(f"cold: {cold:7.1f} s  ({first['computed']} runs computed)")
    print("      " + ", ".join(f"{k} {v:.1f} s" for k, v in first["stages"].items()) + ", writing "
          f"{cold - sum(first['stages'].values()):.1f} s")
    if warm:
        print(f"warm: {statistics.median(warm):7.2f} s median of {len(warm)} ({runs[-1][1]['computed']} runs computed; "
              f"{cold / statistics.median(warm):.0f}x faster than cold)")


if __name__ == "__main__":
    main()
