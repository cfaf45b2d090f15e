"""Modal vs FEM on a case: exit status 1 if they differ by more than a tolerance (for CI).

Both solvers run the case at the given discretization (default: flexarm's agreement thresholds',
10 modes against 32 elements, Newmark, dt = 2e-3 s), for each formulation asked for. The measure
is flexarm's primary one, max |d_modal - d_fem| / max |d_fem| of the tip deflection d = (v, w).
Writes the table (CSV) and the two responses overlaid (a figure per formulation if several: the
name gets the formulation). Exit status 0 within the tolerance, 1 past it, 2 for bad input, 3 if a run failed (went non-finite).

    python scripts/agreement_check.py my_arm.toml --tolerance 0.005 && echo agreed
"""

import sys
from pathlib import Path

import pandas as pd

from flexarm.arm import ParameterError, RunSpec, cases
from flexarm.arm.errors import checked
from flexarm.cli import Parser, guarded, output
from flexarm.compare import measures, plots, sweep

FLAGS = {"n_modes": "--modes", "n_elements": "--elements", "dt": "--dt", "formulation": "--formulation",
         "moving": "--moving", "workers": "--workers"}


def main(argv=None):
    p = Parser(description=__doc__.split("\n\n")[0])
    p.add_argument("case", help="a .toml case file or a registered case (flexarm cases)")
    p.add_argument("--tolerance", type=float, default=0.01, help="largest accepted difference, relative (default 0.01)")
    p.add_argument("--modes", type=int, default=10, help="modal modes per direction (default 10)")
    p.add_argument("--elements", type=int, default=32, help="fem elements (default 32)")
    p.add_argument("--dt", type=float, default=2e-3, help="time step of both (s), default 2e-3")
    p.add_argument("--formulation", default="consistent", help="comma-separated: paper, consistent or mixes")
    p.add_argument("--moving", choices=("mass", "load"), default="mass")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--no-cache", action="store_true", help="compute every run, store none")
    p.add_argument("--out", help="write the table here (CSV)")
    p.add_argument("--plot", help="draw the overlay here (PNG, PDF or SVG; one per formulation)")
    args = p.parse_args(argv)
    try:
        tolerance = checked("--tolerance", args.tolerance, lambda v: v > 0, "a number > 0 (0.01 is 1 %)")
        output("--out", args.out, ("csv",)), output("--plot", args.plot, ("png", "pdf", "svg"))
        case = cases.get(args.case)
        common = dict(dt=args.dt, moving=args.moving)
        pairs = [(RunSpec(case, "modal", n_modes=args.modes, formulation=f, **common),
                  RunSpec(case, "fem", n_elements=args.elements, formulation=f, **common))
                 for f in args.formulation.split(",")]
        done = sweep([s for pair in pairs for s in pair], workers=args.workers, cache=not args.no_cache)
    except ParameterError as e:
        sys.stderr.write(f"{p.prog}: error: {ParameterError(FLAGS.get(e.name, e.name), e.value, e.valid)}\n")
        return 2
    rows, figures = [], []
    for (spec, _), m, f in zip(pairs, done[0::2], done[1::2]):
        e = measures.errors(m, f)
        rows.append(dict(case=case.name, formulation=str(spec.formulation), moving=args.moving, tip=e["tip"],
                         free=measures.errors(m, f, "free")["tip"], v_rel=e["v_rel"], w_rel=e["w_rel"],
                         tolerance=tolerance, ok=e["tip"] <= tolerance))
        if args.plot:
            name = Path(args.plot)
            figures.append(plots.save(plots.overlay(m, f), name if len(pairs) == 1 else
                                      name.with_stem(f"{name.stem}_{spec.formulation}")))
    table = pd.DataFrame(rows)
    if args.out:
        table.to_csv(args.out, index=False)
    for r in table.itertuples():
        print(f"{r.case} {r.formulation} {r.moving}: modal ({args.modes} modes) vs fem ({args.elements} elements), "
              f"dt = {args.dt:g} s: {r.tip:.3g} {'<=' if r.ok else '>'} tolerance {tolerance:g}")
    written = ([args.out] if args.out else []) + [str(f) for f in figures]
    if written:
        print(f"wrote {', '.join(written)}")
    return 0 if table["ok"].all() else 1


if __name__ == "__main__":
    sys.exit(guarded(Path(sys.argv[0]).name, main, failed=3))
