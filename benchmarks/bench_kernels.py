"""Median wall time of a run's time stepping with today's numpy kernel and with the compiled one,
measured in the same run, per solver, integrator and size (case 3).

    python benchmarks/bench_kernels.py [--repeat 3] [--steps 10000] [--solver modal fem]
        [--integrator ...] [--sizes ...]

modal at 5, 10, 40 modes (today's kernel: transition), fem at 8, 32, 128, 512 elements (today's:
direct). The implicit integrators step at dt = 1e-3 s; central difference at 0.8 of its
stability limit. A run takes ``--steps`` steps (a fifth of them at 40 modes and 512 elements,
whose old runs take minutes). The two kernels run in turn; the ratio is the median of the pairs'.

"today", "compiled" and "ratio" time the stepping (:func:`flexarm.timestep.driver.integrate`,
coefficients and observations included). Today's modal run evaluates its coefficients in numpy
(:func:`flexarm.modal.matrices.blocks`), the compiled one compiled (:mod:`flexarm.modal.compiled`);
"loops" is the ratio with the compiled coefficients in both, the time loops' share alone.
"fixed" is what a whole run (:func:`flexarm.arm.run.run`) adds to it, once per run whatever its
length: central difference's stability check, 36 eigenproblems, is 0.04 s at 32 elements and
0.4 s at 128, where a 10 000-step window takes 0.2 s and 0.8 s but a whole case 1e7 steps or
more. "run" is the ratio of whole runs of this window. "coeffs" is the compiled run's time to
evaluate the coefficients over the same grid, chunk by chunk as the driver does (the FEM's in
numpy), and "loop" its time in the compiled loop itself.
"""

import argparse
import statistics
import time
import warnings
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
from threadpoolctl import threadpool_info

from flexarm.arm import RunSpec, cases
from flexarm.arm.errors import ModelWarning
from flexarm.arm.run import run
from flexarm.fem.solver import system as fem_system
from flexarm.modal.solver import system as modal_system
from flexarm.timestep import driver, frozen, kernels, schemes

SIZES = {"modal": (5, 10, 40), "fem": (8, 32, 128, 512)}
OLD = {"modal": "transition", "fem": "direct"}
LARGE = {"modal": 40, "fem": 512}


def timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def median_time(fn, repeat):
    return statistics.median(timed(fn) for _ in range(repeat))


def paired_medians(a, b, repeat):
    """Medians of a's and b's times and of their ratios, run in turn (a busy machine slows both alike)."""
    pairs = [(timed(a), timed(b)) for _ in range(repeat)]
    return (statistics.median(p[0] for p in pairs), statistics.median(p[1] for p in pairs),
            statistics.median(p[0] / p[1] for p in pairs))


def spec_of(solver, size, integrator, steps):
    """The RunSpec of case 3 with ``steps`` steps of this integrator (and its system)."""
    case = cases.get("case3")
    resolution = {"n_modes": size} if solver == "modal" else {"n_elements": size}
    spec = RunSpec(case, solver, dt=1e-3, integrator=integrator, **resolution)
    system = (modal_system if solver == "modal" else fem_system)(spec)
    dt = 1e-3
    if integrator == "central-difference":
        dt = 0.8 * frozen.STABILITY_MARGIN * 2.0 / system.highest_frequency(1e-3)
    case = replace(case, t_end=steps * dt)
    spec = replace(spec, case=case, dt=dt)
    return spec, (modal_system if solver == "modal" else fem_system)(spec)


@contextmanager
def numpy_coefficients(system):
    """The modal system's coefficients evaluated in numpy, as before they were compiled."""
    if not hasattr(system, "_compiled"):
        yield
        return
    system._compiled = lambda: None
    try:
        yield
    finally:
        del system._compiled


def coefficient_time(system, spec, repeat):
    """Evaluating the coefficients over the run's grid in the driver's chunks (numpy)."""
    def evaluate():
        for h, t in driver.grid(spec.case.t_end, spec.dt, system.breaks, system.min_steps):
            left = np.zeros(len(t), bool)
            for i0 in range(0, len(t) - 1, 4096):
                k = np.arange(i0, min(i0 + 4096, len(t) - 1)) + 1
                system.operators(t[k], left[k]).release()
    return median_time(evaluate, repeat)


class LoopTimer:
    """Wraps the compiled kernels to add up the time spent inside them."""

    def __init__(self):
        self.total = 0.0
        self.real = {table: dict(getattr(kernels, table)) for table in ("BY_FAMILY", "FIXED_BY_FAMILY")}

    def __enter__(self):
        for table, real in self.real.items():
            for name, fn in real.items():
                getattr(kernels, table)[name] = self._timed(fn)
        return self

    def _timed(self, fn):
        def timed(*args):
            start = time.perf_counter()
            out = fn(*args)
            self.total += time.perf_counter() - start
            return out
        return timed

    def __exit__(self, *exc):
        for table, real in self.real.items():
            getattr(kernels, table).update(real)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--steps", type=int, default=10000)
    p.add_argument("--solver", nargs="+", default=["modal", "fem"], choices=["modal", "fem"])
    p.add_argument("--integrator", nargs="+", default=list(schemes.INTEGRATORS), choices=schemes.INTEGRATORS)
    p.add_argument("--sizes", nargs="+", type=int, help="modes or elements (default: 5 10 40 and 8 32 128 512)")
    args = p.parse_args()
    warnings.simplefilter("ignore", ModelWarning)
    blas = max((lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"), default=None)
    print(f"case3; {args.steps} steps ({args.steps // 5} at 40 modes and 512 elements); medians of {args.repeat}; "
          f"BLAS threads {blas} (the compiled kernel's run uses 1; OPENBLAS_NUM_THREADS=1 gives both 1)")
    print(f"{'solver':6s} {'integrator':19s} {'size':>5s} {'steps':>6s} {'today':>9s} {'compiled':>9s} {'ratio':>7s}"
          f" {'loops':>7s} {'run':>7s} {'fixed':>8s} {'coeffs':>8s} {'loop':>8s} {'today/step':>11s} {'compiled/step':>14s}")
    for solver in args.solver:
        for integrator in args.integrator:
            for size in args.sizes or SIZES[solver]:
                steps = args.steps // 5 if size == LARGE[solver] else args.steps
                spec, system = spec_of(solver, size, integrator, steps)
                scheme, (x0, v0) = spec.scheme(), system.initial_state()
                go = lambda kernel: driver.integrate(system, spec.case.t_end, spec.dt, x0, v0, scheme, system.observe,
                                                     kernel)
                go("compiled")                                      # warm up (and compile)
                def today():
                    with numpy_coefficients(system):
                        go(OLD[solver])
                old, new, ratio = paired_medians(today, lambda: go("compiled"), args.repeat)
                loops = paired_medians(lambda: go(OLD[solver]), lambda: go("compiled"), args.repeat)[2] \
                    if solver == "modal" else ratio
                fixed = median_time(lambda: run(spec, system), args.repeat) - new
                with LoopTimer() as loop:
                    go("compiled")
                coeffs = coefficient_time(system, spec, args.repeat)
                n = driver.count_steps(spec.case.t_end, spec.dt, system.breaks, system.min_steps)
                print(f"{solver:6s} {integrator:19s} {size:5d} {n:6.0f} {old:8.3f}s {new:8.3f}s {ratio:6.1f}x {loops:6.1f}x"
                      f" {(old + fixed) / (new + fixed):6.1f}x {fixed:7.3f}s {coeffs:7.3f}s {loop.total:7.3f}s"
                      f" {1e6 * old / n:9.1f}us {1e6 * new / n:12.1f}us", flush=True)


if __name__ == "__main__":
    main()
