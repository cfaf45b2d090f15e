"""Write the table of the compiled kernels' specializations that an install compiles
(src/flexarm/signatures.txt, :mod:`flexarm.precompile`), from the runs of every
kind that flexarm makes: both solvers, every scheme, both formulations, orders 1-3 (lagged and
iterated), a moving load, the static start, the arm's own properties, a stretching arm and a
graded mesh, each cut to a few steps.

    python tests/kernel_signatures.py           # write the table (a few minutes)
    python tests/kernel_signatures.py --check   # exit 1, naming them, if the runs call any it lacks

The table is written from an empty compile cache (a temporary one), so that it holds every
specialization the runs compile, the kernels' callees included; the check takes the cache as it
is, where the callees of a kernel loaded from it are not compiled at all. Run it after a change of
a kernel's arguments; tests/test_precompile.py runs the check.
"""

import argparse
import os
import sys
import tempfile
from dataclasses import replace


def specs():
    """The runs (RunSpec), each a few steps long."""
    from flexarm.arm import cases
    from flexarm.arm.formulation import Formulation
    from flexarm.arm.spec import RunSpec

    case3, case5 = (replace(cases.get(name), t_end=0.01) for name in ("case3", "case5"))
    own = case5.with_arm(hub_radius=0.1, tip_mass=0.2)
    damped = own.with_arm(tip_inertia=1e-4, structural_damping=1e-4, viscous_damping=0.1)
    for solver in ("modal", "fem"):
        for formulation in ("consistent", "paper"):
            f = Formulation.parse(formulation)
            yield RunSpec(case3, formulation=f, solver=solver)
            yield RunSpec(case3, formulation=f, integrator="generalized-alpha", solver=solver)
            yield RunSpec(replace(case3, t_end=1e-4), formulation=f, integrator="central-difference",
                          dt=1e-4 if solver == "modal" else 2e-6, solver=solver)
        for order in (2, 3):
            for fixed_point in (False, True):
                yield RunSpec(case5, order=order, fixed_point=fixed_point, solver=solver)
            yield RunSpec(case5, order=order, integrator="generalized-alpha", solver=solver)
            yield RunSpec(own, order=order, solver=solver)
        yield RunSpec(case3.with_options(ramp=0.5), order=3, solver=solver)
        yield RunSpec(case5, moving="load", solver=solver)
        yield RunSpec(case5.with_options(start="static"), solver=solver)
        yield RunSpec(damped, solver=solver)
        yield RunSpec(own.with_arm(structural_damping=1e-4, viscous_damping=0.1), order=2, solver=solver)
        yield RunSpec(case5.with_arm(extensible=True), solver=solver)
    yield RunSpec(case5, solver="fem", grading=2.0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only check the table against the runs")
    args = parser.parse_args(argv)
    if not args.check:                      # before numba is imported, which reads it once
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="flexarm-signatures-")
    from flexarm import run
    from flexarm import precompile

    for spec in specs():
        run(spec)
    lines = precompile.recorded()
    if args.check:
        table = set(precompile.TABLE.read_text().splitlines())
        missing = [line for line in lines if line not in table]
        for line in missing:
            print(f"not in {precompile.TABLE.name}: {line}")
        return 1 if missing else 0
    precompile.TABLE.write_text("# written by tests/kernel_signatures.py: module:kernel (argument types)\n"
                                + "\n".join(lines) + "\n")
    print(f"{len(lines)} specializations written to {precompile.TABLE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
