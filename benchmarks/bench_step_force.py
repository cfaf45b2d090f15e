"""The per-step force of the modal terms beyond first order (docs/theory.md 8.3-8.4): the
compiled step (:func:`flexarm.modal.higher_order.stepper`, numba) against the numpy per-step
force it replaced (the vectorized ``_forces`` at one time, rebuilt here), interleaved.

    python benchmarks/bench_step_force.py [--repeat 7] [--runs]

Prints the median time per call (case5's kinematics, random states; the kinematics-only pieces
computed before, in one block) at orders 2 and 3 for a few mode counts, and what those pieces
cost per time (:func:`~flexarm.modal.higher_order.kinematics`, while the mass moves: each step
pays it once, whichever force); with ``--runs``, also the median time per step of a modal run
(case5 cut to 1 s, static start, 10 modes, dt = 1.25e-4 s) at orders 1, 2, 3 with either force.
"""

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

import flexarm
from flexarm.arm import RunSpec, cases
from flexarm.modal import higher_order
from flexarm.modal.system import ModalSystem


def numpy_stepper(system, kin, terms=None, parts=higher_order.PARTS):
    """The per-step force before the compiled one: ``_forces`` with nt = 1 on the block's pieces."""
    terms, parts = higher_order._terms(system, terms, parts)
    one = higher_order.kinematics(system, higher_order._rows(kin, 0, 1), terms, parts)
    size = max(1, int(higher_order.BLOCK_BYTES // max(1, sum(v.nbytes for v in one.values()))))
    block = {"start": None}

    def force(i, x, v, a):
        start = i - i % size
        if block["start"] != start:
            block["start"] = start
            block["k"] = higher_order.kinematics(system, higher_order._rows(kin, start, start + size), terms, parts)
        j = i - start
        k = {name: value[j:j + 1] for name, value in block["k"].items()}
        return higher_order._forces(system, k, x[None], v[None], a[None], terms, parts)[0]

    return force


STEPPERS = {"numpy": numpy_stepper, "compiled": higher_order.stepper}


def per_call(repeat, calls=2000):
    case = cases.get("case5")
    kin = case.motion.evaluate(1.0 + 1.25e-4 * np.arange(calls))      # the mass moving
    rng = np.random.default_rng(1)
    higher_order.BLOCK_BYTES, block_bytes = 1e15, higher_order.BLOCK_BYTES           # one block
    print(f"per call, median of {repeat} interleaved rounds of {calls} calls")
    print(f"{'modes':>5s} {'order':>5s} {'numpy':>10s} {'compiled':>10s} {'ratio':>7s} {'kinematics':>11s}")
    for n in (5, 10, 20, 40):
        for order in (2, 3):
            system = ModalSystem(case, n, order=order)
            x, v, a = (rng.uniform(-0.02, 0.02, 2 * n) for _ in range(3))
            forces = {name: make(system, kin) for name, make in STEPPERS.items()}
            for f in forces.values():
                f(0, x, v, a)                           # compile or load, the first block
            times = {name: [] for name in forces}
            for _ in range(repeat):
                for name, f in forces.items():
                    start = time.perf_counter()
                    for i in range(calls):
                        f(i, x, v, a)
                    times[name].append((time.perf_counter() - start) / calls)
            med = {name: 1e6 * statistics.median(t) for name, t in times.items()}
            pieces = []
            for _ in range(repeat):
                start = time.perf_counter()
                higher_order.kinematics(system, kin)
                pieces.append((time.perf_counter() - start) / calls)
            print(f"{n:5d} {order:5d} {med['numpy']:8.1f}us {med['compiled']:8.1f}us {med['numpy'] / med['compiled']:6.1f}x "
                  f"{1e6 * statistics.median(pieces):9.1f}us")
    higher_order.BLOCK_BYTES = block_bytes


def per_step(repeat):
    case = replace(cases.get("case5", start="static"), t_end=1.0)
    dt = 1.25e-4
    steps = round(case.t_end / dt)
    print(f"\nmodal run per step: case5 cut to {case.t_end:g} s, static start, 10 modes, dt = {dt:g} s "
          f"({steps} steps), median of {repeat} interleaved rounds")
    compiled = higher_order.stepper
    times = {}
    for _ in range(repeat):
        for order in (1, 2, 3):
            for name, make in STEPPERS.items():
                if order == 1 and name == "numpy":
                    continue
                higher_order.stepper = make             # ModalSystem.nonlinear looks it up at each call
                try:
                    spec = RunSpec(case, "modal", n_modes=10, dt=dt, order=order)
                    flexarm.run(replace(spec, case=replace(case, t_end=0.01)))     # warm up
                    start = time.perf_counter()
                    flexarm.run(spec)
                    times.setdefault((order, name), []).append(time.perf_counter() - start)
                finally:
                    higher_order.stepper = compiled
    print(f"{'order':>5s} {'force':>9s} {'median':>9s} {'per step':>10s}")
    for (order, name), t in sorted(times.items()):
        med = statistics.median(t)
        print(f"{order:5d} {name if order > 1 else '-':>9s} {med:8.3f}s {1e6 * med / steps:8.1f}us")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--runs", action="store_true", help="also time whole runs at orders 1, 2, 3")
    args = p.parse_args()
    per_call(args.repeat)
    if args.runs:
        per_step(max(1, args.repeat // 2))


if __name__ == "__main__":
    main()
