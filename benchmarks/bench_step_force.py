"""The per-step force of the terms beyond first order (docs/theory.md 8.3-8.4) as the time loop
calls it (:meth:`~flexarm.arm.system.ArmSystem.nonlinear`: the solver's compiled step through
:func:`flexarm.arm.terms.stepper`), both solvers.

    python benchmarks/bench_step_force.py [--repeat 7] [--runs]

Prints the median time per call (case5's kinematics, the mass moving, random states; the
kinematics-only pieces computed before, in one block) at orders 2 and 3 for a few mode and
element counts, and what those pieces cost per time (each step pays it once); with ``--runs``,
also the median time per step of a run of order 3 (case5 cut to 1 s, static start, modal 8
modes, fem 32 elements, dt = 1.25e-4 s). It reads only the systems' public API, so the same
script times another checkout of the package (run it with that checkout first on the path).
"""

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

import flexarm
from flexarm.arm import RunSpec, cases
from flexarm.fem.system import FemSystem
from flexarm.modal.system import ModalSystem

SIZES = {"modal": (5, 8, 10, 20, 40), "fem": (8, 32, 128)}
SYSTEMS = {"modal": ModalSystem, "fem": FemSystem}


def one_block():
    """Every block budget of the stepper set to hold all the times: ``restore()`` undoes it."""
    import importlib
    saved = []
    for name in ("flexarm.arm.terms", "flexarm.modal.higher_order", "flexarm.fem.higher_order"):
        try:
            module = importlib.import_module(name)
        except ImportError:                                 # another checkout's layout
            continue
        if hasattr(module, "BLOCK_BYTES"):
            saved.append((module, module.BLOCK_BYTES))
            module.BLOCK_BYTES = 1e15
    return lambda: [setattr(module, "BLOCK_BYTES", value) for module, value in saved]


def per_call(repeat, calls=2000):
    case = cases.get("case5")
    kin = case.motion.evaluate(1.0 + 1.25e-4 * np.arange(calls))      # the mass moving
    rng = np.random.default_rng(1)
    restore = one_block()
    print(f"per call, median of {repeat} rounds of {calls} calls")
    print(f"{'solver':>6s} {'size':>5s} {'order':>5s} {'step':>9s} {'pieces':>9s}")
    for solver, sizes in SIZES.items():
        for n in sizes:
            for order in (2, 3):
                system = SYSTEMS[solver](case, n, order=order)
                x, v, a = (rng.uniform(-0.02, 0.02, system.n_dof) for _ in range(3))
                force = system.nonlinear(kin)
                force(0, x, v, a)                           # compile or load, the first block
                times, pieces = [], []
                for _ in range(repeat):
                    start = time.perf_counter()
                    for i in range(calls):
                        force(i, x, v, a)
                    times.append((time.perf_counter() - start) / calls)
                    start = time.perf_counter()
                    system.nonlinear(kin)(0, x, v, a)       # the pieces of every time, and one step
                    pieces.append((time.perf_counter() - start) / calls)
                print(f"{solver:>6s} {n:5d} {order:5d} {1e6 * statistics.median(times):7.2f}us "
                      f"{1e6 * statistics.median(pieces):7.2f}us")
    restore()


def per_step(repeat):
    case = replace(cases.get("case5", start="static"), t_end=1.0)
    dt = 1.25e-4
    steps = round(case.t_end / dt)
    print(f"\nrun per step, order 3: case5 cut to {case.t_end:g} s, static start, dt = {dt:g} s ({steps} steps), "
          f"median of {repeat} rounds")
    specs = {"modal 8 modes": RunSpec(case, "modal", n_modes=8, dt=dt, order=3),
             "fem 32 elements": RunSpec(case, "fem", n_elements=32, dt=dt, order=3)}
    times = {name: [] for name in specs}
    for spec in specs.values():
        flexarm.run(replace(spec, case=replace(case, t_end=0.01)))      # warm up
    for _ in range(repeat):
        for name, spec in specs.items():
            start = time.perf_counter()
            flexarm.run(spec)
            times[name].append(time.perf_counter() - start)
    for name, t in times.items():
        med = statistics.median(t)
        print(f"{name:>16s} {med:8.3f}s {1e6 * med / steps:8.1f}us")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--runs", action="store_true", help="also time whole runs of order 3")
    args = p.parse_args()
    per_call(args.repeat)
    if args.runs:
        per_step(max(1, args.repeat // 2))


if __name__ == "__main__":
    main()
