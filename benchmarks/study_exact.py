"""The geometrically exact model's convergence in elements, time step and Newton tolerance on a
case (default case 5, the arm's weight, static start): the table of docs/multibody.md.

    python benchmarks/study_exact.py [--case case5] [--no-beam-weight] [--workers 2]

Every run is against 32 elements at dt = 6.25e-5 s (primary measure, the tip deflection vector);
the runs go through flexarm.compare.sweep (parallel, cached). About 3 minutes on 2 cores.
"""

import argparse

from flexarm.arm import RunSpec, cases
from flexarm.compare import measures, sweep

SETTINGS = [(8, 2.5e-4, 1e-10), (16, 2.5e-4, 1e-10), (32, 2.5e-4, 1e-10), (16, 1.25e-4, 1e-10),
            (16, 6.25e-5, 1e-10), (16, 2.5e-4, 1e-8), (16, 2.5e-4, 1e-12)]
REFERENCE = (32, 6.25e-5, 1e-10)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="case5")
    p.add_argument("--ramp", type=float, help="for cases 1-4: ramps of this many seconds (default none)")
    p.add_argument("--no-beam-weight", action="store_true")
    p.add_argument("--workers", type=int)
    args = p.parse_args()
    case = cases.get(args.case, ramp=args.ramp, start="static", beam_weight=not args.no_beam_weight)
    specs = [RunSpec(case, "exudyn", n_elements=n, dt=dt, tolerance=tol) for n, dt, tol in SETTINGS + [REFERENCE]]
    *runs, reference = sweep(specs, workers=args.workers)
    print(f"{case.name}, beam weight {case.beam_weight}, static start; against {REFERENCE[0]} elements at "
          f"dt = {REFERENCE[1]:g} s")
    print(f"{'elements':>8s} {'dt':>9s} {'tolerance':>9s} {'error':>9s} {'v_rel':>9s} {'w_rel':>9s} {'s/run':>7s}")
    for spec, r in zip(specs, runs):
        e = measures.errors(r, reference)
        print(f"{spec.n_elements:8d} {spec.dt:9.3g} {spec.tolerance:9.0e} {e['tip']:9.2g} {e['v_rel']:9.2g} "
              f"{e['w_rel']:9.2g} {r.wall_time or float('nan'):7.1f}")


if __name__ == "__main__":
    main()
