"""Median wall time of fem.solve on case 3 (Newmark, dt = 1e-3: 10 000 steps) for 8, 32 and
128 elements, against modal.solve (5 modes, the same integrator) measured in the same run.

    python benchmarks/bench_fem.py [--repeat 5]

Prints the medians, the ratio to the modal baseline, the time per step, and the growth of
the cost with the number of elements.
"""

import argparse
import statistics
import time

from flexarm import fem, modal
from flexarm.arm import cases


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--formulation", default="consistent")
    args = p.parse_args()
    case = cases.get("case3")
    run = dict(dt=1e-3, formulation=args.formulation, integrator="newmark")
    modal.solve(case, n_modes=5, **run)
    fem.solve(case, n_elements=8, **run)                      # warm up
    base = median_time(lambda: modal.solve(case, n_modes=5, **run), args.repeat)
    print(f"case3, Newmark, dt = 1e-3 s (10 000 steps), formulation {args.formulation}")
    print(f"{'run':24s} {'unknowns':>8s} {'median':>9s} {'per step':>9s} {'vs modal':>9s} {'vs previous':>12s}")
    print(f"{'modal, 5 modes':24s} {10:8d} {base:8.3f}s {base * 1e2:7.1f}us {1.0:8.1f}x")
    previous = None
    for n in (8, 32, 128):
        t = median_time(lambda: fem.solve(case, n_elements=n, **run), args.repeat)
        growth = f"{t / previous[1]:6.2f}x for {n // previous[0]}x N" if previous else ""
        print(f"{'fem, ' + str(n) + ' elements':24s} {4 * n:8d} {t:8.3f}s {t * 1e2:7.1f}us {t / base:8.1f}x {growth:>12s}")
        previous = (n, t)


if __name__ == "__main__":
    main()
