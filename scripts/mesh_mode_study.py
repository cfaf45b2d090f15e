"""The mode and mesh study of a case: how the tip deflection converges with the number of modes
(modal) and of elements (FEM), each against a finer run at the same time step.

The case is a TOML case file of your own (see examples/custom_case.toml) or a registered name.
Writes one table (CSV, a row per run, column `study`) and one figure (errors against the
resolution, log-log, with the observed orders). The runs of both studies go through one
flexarm.compare.sweep (in parallel, cached).

    python scripts/mesh_mode_study.py my_arm.toml --modes 2,4,8,16 --elements 4,8,16,32 --dt 1e-3
"""

import sys
import tempfile
from functools import partial
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from flexarm.arm import ParameterError, RunSpec, cases
from flexarm.cli import Parser, guarded, output
from flexarm.compare import planned, studies, sweep
from flexarm.compare.cache import Cache

FLAGS = {"n_modes": "--modes", "n_elements": "--elements", "dt": "--dt", "formulation": "--formulation",
         "workers": "--workers"}


def counts(flag, text):
    try:
        values = [int(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) < 2 or any(a >= b for a, b in zip(values, values[1:])):
        raise ParameterError(flag, text, "two or more comma-separated integers, coarse to fine (increasing)")
    return values


def main(argv=None):
    p = Parser(description=__doc__.split("\n\n")[0])
    p.add_argument("case", help="a .toml case file or a registered case (flexarm cases)")
    p.add_argument("--modes", default="1,2,4,8,16", help="mode counts, coarse to fine (default 1,2,4,8,16)")
    p.add_argument("--elements", default="2,4,8,16,32", help="element counts, coarse to fine (default 2,4,8,16,32)")
    p.add_argument("--dt", type=float, default=1e-3, help="the time step of every run (s), default 1e-3")
    p.add_argument("--formulation", default="consistent", help="paper, consistent or a mix (default consistent)")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--no-cache", action="store_true", help="compute every run, store none")
    p.add_argument("--out", help="write the table here (CSV)")
    p.add_argument("--plot", help="draw the figure here (PNG, PDF or SVG)")
    args = p.parse_args(argv)
    scratch = tempfile.TemporaryDirectory()                     # --no-cache: a cache for this run only
    cache, specs = Cache(scratch.name) if args.no_cache else True, []
    try:
        output("--out", args.out, ("csv",)), output("--plot", args.plot, ("png", "pdf", "svg"))
        case = cases.get(args.case)
        plan = {}
        for study, solver, flag, values in (("modes", "modal", "--modes", args.modes),
                                            ("mesh", "fem", "--elements", args.elements)):
            base = RunSpec(case, solver, dt=args.dt, formulation=args.formulation)
            plan[study] = partial(studies.convergence, base, study, counts(flag, values), cache=cache)
            try:
                specs += planned(plan[study])                   # checked, none run yet
            except ParameterError as e:
                name = flag if e.name in ("values", "reference") else e.name      # name the option
                raise ParameterError(name, e.value, e.valid) from None
        sweep(specs, workers=args.workers, cache=cache)         # both studies' runs at once
    except ParameterError as e:
        sys.stderr.write(f"{p.prog}: error: {ParameterError(FLAGS.get(e.name, e.name), e.value, e.valid)}\n")
        return 2
    tables = {study: run() for study, run in plan.items()}     # read back from the cache
    table = pd.concat([df.rename(columns={df.columns[0]: "value"}).assign(study=study)
                       for study, df in tables.items()], ignore_index=True)
    if args.out:
        table.to_csv(args.out, index=False)
    fig = Figure(figsize=(10, 4), layout="constrained")
    for ax, (study, df) in zip(fig.subplots(1, 2), tables.items()):
        x = df[df.columns[0]]
        ax.loglog(x, df["tip"], "ko-", label="tip (v, w): against the reference")
        ax.loglog(x, df["difference"], "C0.--", label="difference to the next finer")
        for xi, yi, order in zip(x, df["difference"], df["order"]):
            if order == order:
                ax.annotate(f"{order:.2g}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xticks(x, [str(v) for v in x])
        ax.set_xticks([], minor=True)
        ax.set(xlabel={"modes": "modes per direction", "mesh": "elements"}[study], ylabel="relative error",
               title=f"{case.name}, {study}: dt = {args.dt:g} s; halving dt changes the finest by "
                     f"{100 * df.attrs['dt_sensitivity']:.2g} %")
        ax.title.set_fontsize(8)
        ax.grid(which="both", color="0.9")
        ax.legend(fontsize=7)
    if args.plot:
        fig.savefig(args.plot, dpi=120)
    for study, df in tables.items():
        print(f"{study}:", ", ".join(f"{v} {e:.2g}" for v, e in zip(df[df.columns[0]], df["tip"])),
              f"(observed orders {', '.join(f'{o:.2g}' for o in df['order'].dropna())})")
    written = [f for f in (args.out, args.plot) if f]
    if written:
        print(f"wrote {' and '.join(written)}")
    return 0


if __name__ == "__main__":
    sys.exit(guarded(Path(sys.argv[0]).name, main))
