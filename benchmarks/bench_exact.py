"""The geometrically exact model's cost (Exudyn, flexarm.multibody) against the linear solvers,
measured in the same run: per step at 8, 16 and 32 ANCF elements, and per converged run of case 5.

    python benchmarks/bench_exact.py [--repeat 3]

Prints medians (wall time), the time per step and the ratio to the modal solver's step. Needs
the extra: pip install "flexarm[exudyn]".
"""

import argparse
import statistics
import time
from dataclasses import replace

from flexarm import fem, modal, multibody
from flexarm.arm import cases
from flexarm.compare.exact import EXACT, LINEAR


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    full = cases.get("case5", start="static")
    short = replace(full, t_end=2.0)
    dt = 2.5e-4
    steps = round(short.t_end / dt)
    modal.solve(short, n_modes=10, dt=dt), fem.solve(short, n_elements=32, dt=dt)       # compile, warm up
    print(f"case5 cut to {short.t_end:g} s, static start, dt = {dt:g} s ({steps} steps), median of {args.repeat}")
    print(f"{'run':28s} {'median':>9s} {'per step':>10s} {'vs modal':>9s}")
    base = median_time(lambda: modal.solve(short, n_modes=10, dt=dt), args.repeat)
    rows = [("modal, 10 modes (Newmark)", base), ("fem, 32 elements (Newmark)",
                                                 median_time(lambda: fem.solve(short, n_elements=32, dt=dt), args.repeat))]
    rows += [(f"exudyn, {n} elements", median_time(lambda n=n: multibody.solve(short, n_elements=n, dt=dt), args.repeat))
             for n in (8, 16, 32)]
    for name, t in rows:
        print(f"{name:28s} {t:8.3f}s {1e6 * t / steps:8.1f}us {t / base:8.1f}x")
    print("\nconverged runs of case5 (static start, 12 s): the report's settings")
    runs = [(f"modal, {LINEAR['modal']}", lambda: modal.solve(full, **LINEAR["modal"])),
            (f"fem, {LINEAR['fem']}", lambda: fem.solve(full, **LINEAR["fem"])),
            (f"exudyn, {EXACT}", lambda: multibody.solve(full, **EXACT))]
    times = [(name, median_time(fn, 1)) for name, fn in runs]
    for name, t in times:
        print(f"{name:52s} {t:8.2f}s {t / times[0][1]:8.1f}x")


if __name__ == "__main__":
    main()
