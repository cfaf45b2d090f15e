"""The cost of the terms beyond first order (docs/theory.md section 8), measured in the same run:
per solver and size, orders 2 and 3 (lagged, and with the fixed point) against order 1 in the
default compiled kernel and in the direct kernel that orders 2 and 3 run in.

    python benchmarks/bench_orders.py [--repeat 3]

Prints medians (wall time), the time per step and the ratios to order 1.
"""

import argparse
import statistics
import time
from dataclasses import replace

import flexarm
from flexarm.arm import RunSpec, cases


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
    case = replace(cases.get("case5", start="static"), t_end=1.0)
    dt = 1.25e-4
    steps = round(case.t_end / dt)
    print(f"case5 cut to {case.t_end:g} s, static start, Newmark, dt = {dt:g} s ({steps} steps), median of "
          f"{args.repeat}")
    print(f"{'solver':18s} {'run':30s} {'median':>9s} {'per step':>10s} {'vs order 1':>11s} {'vs direct':>10s}")
    for solver, res in (("modal", dict(n_modes=10)), ("fem", dict(n_elements=32)), ("fem", dict(n_elements=128))):
        label = f"{solver} {list(res.values())[0]}"
        spec = lambda **f: RunSpec(case, solver, dt=dt, **res, **f)
        runs = [("order 1 (compiled kernel)", spec(), "auto"), ("order 1 (direct kernel)", spec(), "direct"),
                ("order 2", spec(order=2), "auto"), ("order 3", spec(order=3), "auto"),
                ("order 2, fixed point", spec(order=2, fixed_point=True), "auto"),
                ("order 3, fixed point", spec(order=3, fixed_point=True), "auto")]
        for _, s, kernel in runs:                       # compile, warm up
            flexarm.run(replace(s, case=replace(case, t_end=0.01)), kernel=kernel)
        times = [(name, median_time(lambda s=s, k=kernel: flexarm.run(s, kernel=k), args.repeat)) for name, s, kernel in runs]
        base, direct = times[0][1], times[1][1]
        for name, t in times:
            print(f"{label:18s} {name:30s} {t:8.3f}s {1e6 * t / steps:8.1f}us {t / base:10.1f}x {t / direct:9.1f}x")


if __name__ == "__main__":
    main()
