"""The numbers of a set of runs that spans every solver, integrator, formulation, order and
option, saved from one checkout and compared in another: a refactoring or a speed-up must leave
them equal to round-off.

    python benchmarks/check_numbers.py --save before.npz          # at the commit to compare against
    python benchmarks/check_numbers.py --against before.npz       # at the new one: the largest differences

Each run is compared in the project's measure: max over time of |d - d_ref| / max |d_ref|, d the
tip deflection vector (v, w), and the same for the deflection under the mass; the frozen-time
frequencies relative to themselves. ``--tolerance`` (default 1e-8) sets the exit code: 1 if any
run differs by more, or is missing.
"""

import argparse
import sys
import warnings

import numpy as np

import flexarm
from flexarm import fem, modal
from flexarm.arm import RunSpec, cases, solvers

DT = 1e-3
#: Central difference within its stability limit: the paper's dt on 4 modes, 2 elements at half of it.
CD = {"modal": dict(n_modes=4, dt=DT), "fem": dict(n_elements=2, dt=DT / 2)}


def specs():
    """The runs: (label, RunSpec)."""
    out = []
    add = lambda label, *args, **kw: out.append((label, RunSpec(*args, **kw)))
    for solver, res in (("modal", dict(n_modes=4)), ("fem", dict(n_elements=8))):
        for case in ("case1", "case3", "case5"):
            for formulation in ("paper", "consistent", "paper+E1+E4", "consistent-E5"):
                add(f"{solver} {case} {formulation}", case, solver, dt=DT, formulation=formulation, **res)
            add(f"{solver} {case} cd paper", case, solver, formulation="paper", integrator="central-difference",
                **CD[solver])
            add(f"{solver} {case} ga", case, solver, dt=DT, integrator="generalized-alpha", rho_inf=0.5, **res)
        add(f"{solver} case5 load", "case5", solver, dt=DT, moving="load", **res)
        add(f"{solver} case5 static", cases.get("case5", start="static"), solver, dt=DT, **res)
        add(f"{solver} case3 ramped", cases.get("case3", ramp=0.5), solver, dt=DT, **res)
        add(f"{solver} case3 ramped cd", cases.get("case3", ramp=0.5), solver, integrator="central-difference",
            **CD[solver])
        add(f"{solver} case5 weightless", cases.get("case5", beam_weight=False), solver, dt=DT, **res)
        add(f"{solver} yau-fung", "yau-fung", solver, dt=0.01, **res)
        for order in (2, 3):
            for axial in (True, False):
                for fixed in (False, True):
                    add(f"{solver} case5 order {order} axial {axial} fixed {fixed}", "case5", solver, dt=DT,
                        order=order, axial_inertia=axial, fixed_point=fixed, **res)
            add(f"{solver} case3 ramped order {order} ga", cases.get("case3", ramp=0.5), solver, dt=DT,
                order=order, integrator="generalized-alpha", **res)
            add(f"{solver} case5 order {order} load", "case5", solver, dt=DT, order=order, moving="load", **res)
    add("modal case5 8 modes", "case5", "modal", n_modes=8, dt=DT)
    add("fem case5 graded", "case5", "fem", n_elements=8, grading=2.0, dt=DT)
    add("fem case5 32 elements", "case5", "fem", n_elements=32, dt=DT)
    if solvers.get("exudyn").available():
        add("exudyn case5", cases.get("case5", beam_weight=False), "exudyn", n_elements=4, dt=0.01)
    return out


def frequencies():
    """Frozen-time frequencies (rad/s): (label, array)."""
    return [("modal frequencies case3 t=2", modal.frequencies("case3", 2.0, n_modes=6)),
            ("fem frequencies case3 t=2", fem.frequencies("case3", 2.0, n_elements=8)),
            ("modal frequencies case5 t=6 paper", modal.frequencies("case5", 6.0, n_modes=6, formulation="paper"))]


def measure():
    data = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for label, spec in specs():
            r = flexarm.run(spec)
            data[label] = np.stack([r.t, r.tip_v, r.tip_w, r.mass_v, r.mass_w])
        for label, f in frequencies():
            data[label] = np.asarray(f)
    return data


def difference(new, old):
    if new.shape != old.shape:
        return np.inf
    if new.ndim == 1:
        return float(np.max(np.abs(new - old) / np.maximum(np.abs(old), 1e-300)))
    worst = float(np.max(np.abs(new[0] - old[0])))
    for rows in ((1, 2), (3, 4)):
        ref = np.hypot(old[rows[0]], old[rows[1]])
        err = np.hypot(new[rows[0]] - old[rows[0]], new[rows[1]] - old[rows[1]])
        worst = max(worst, float(np.max(err) / max(np.max(ref), 1e-300)))
    return worst


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", metavar="FILE")
    g.add_argument("--against", metavar="FILE")
    p.add_argument("--tolerance", type=float, default=1e-8)
    args = p.parse_args()
    data = measure()
    if args.save:
        np.savez_compressed(args.save, **data)
        print(f"wrote {args.save} ({len(data)} runs)")
        return 0
    old = dict(np.load(args.against))
    rows = [(label, difference(data[label], old[label]) if label in data else np.inf) for label in old]
    rows += [(label, np.inf) for label in data if label not in old]
    for label, d in sorted(rows, key=lambda r: -r[1]):
        print(f"{d:10.3g}  {label}")
    worst = max(d for _, d in rows)
    print(f"{len(rows)} runs; largest difference {worst:.3g} (tolerance {args.tolerance:g})")
    return 0 if worst <= args.tolerance else 1


if __name__ == "__main__":
    sys.exit(main())
