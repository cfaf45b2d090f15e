"""Peak tip deflection over a grid of elevations theta and moving masses m.

The motion is the paper's case 4 (the mass rides out at s' = 0.25 m/s while the arm turns at
alpha' = pi/8 rad/s for 8 s, then rests to 12 s) with theta held at each value and the paper's arm
carrying each mass. The runs go through flexarm.compare.sweep: in parallel (--workers, or a Dask
cluster with --scheduler), cached, resumable. Writes the table (CSV) and a heat map (PNG, PDF, SVG).

    python scripts/sweep_theta_mass.py --theta 0,15,30,45 --mass 0.5,1,2 --out sweep.csv --plot sweep.png
"""

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from flexarm.arm import PAPER_ARM, ParameterError, RunSpec
from flexarm.arm.cases import Case
from flexarm.arm.motion import segments
from flexarm.cli import Parser, guarded, output
from flexarm.compare import measures, sweep

FLAGS = {"n_modes": "--modes", "n_elements": "--elements", "dt": "--dt", "formulation": "--formulation",
         "m": "--mass", "workers": "--workers"}


def numbers(flag, text):
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if not values or len(set(values)) < len(values):
        raise ParameterError(flag, text, "comma-separated numbers, each once")
    return values


def case(theta_deg, mass):
    motion = segments([(8.0, {"s": ("rate", 0.25), "alpha": ("rate", math.pi / 8)}),
                       (12.0, {"s": ("rate", 0.0), "alpha": ("rate", 0.0)})], (0.0, 0.0, math.radians(theta_deg)))
    return Case(f"theta{theta_deg:g}-m{mass:g}", replace(PAPER_ARM, m=mass), motion, 12.0)


def executor(args):
    """A Dask cluster's executor with --scheduler (pip install "flexarm[dask]"), else None: local processes."""
    if args.scheduler is None:
        return None
    from distributed import Client
    try:
        return Client(args.scheduler, timeout=10).get_executor()
    except (OSError, TimeoutError, ValueError) as e:
        raise ParameterError("--scheduler", args.scheduler, f"the address of a running Dask scheduler ({e})") from None


def main(argv=None):
    p = Parser(description=__doc__.split("\n\n")[0])
    p.add_argument("--theta", default="0,22.5,45", help="elevations (degrees), comma-separated (default 0,22.5,45)")
    p.add_argument("--mass", default="0.5,1,2", help="moving masses (kg), comma-separated (default 0.5,1,2)")
    p.add_argument("--solver", choices=("modal", "fem"), default="modal")
    p.add_argument("--modes", type=int, help="modal modes per direction (default 8)")
    p.add_argument("--elements", type=int, help="fem elements (default 32)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (s), default 1e-3")
    p.add_argument("--formulation", default="consistent", help="paper, consistent or a mix (default consistent)")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--no-cache", action="store_true", help="compute every run, store none")
    p.add_argument("--out", help="write the table here (CSV)")
    p.add_argument("--plot", help="draw the heat map here (PNG, PDF or SVG)")
    args = p.parse_args(argv)
    try:
        output("--out", args.out, ("csv",)), output("--plot", args.plot, ("png", "pdf", "svg"))
        thetas, masses = numbers("--theta", args.theta), numbers("--mass", args.mass)
        for theta in thetas:
            if not -90 <= theta <= 90:
                raise ParameterError("--theta", theta, "elevations from -90 to 90 degrees")
        resolution = dict(n_modes=args.modes, n_elements=args.elements)      # RunSpec refuses the other solver's
        grid = [(t, m) for t in thetas for m in masses]
        specs = [RunSpec(case(t, m), args.solver, dt=args.dt, formulation=args.formulation, **resolution)
                 for t, m in grid]
        if args.scheduler and args.workers:
            raise ParameterError("--workers", args.workers, "unset with --scheduler (the cluster has its workers)")
        responses = sweep(specs, executor=executor(args), workers=args.workers, cache=not args.no_cache)
    except ParameterError as e:
        sys.stderr.write(f"{p.prog}: error: {ParameterError(FLAGS.get(e.name, e.name), e.value, e.valid)}\n")
        return 2
    df = pd.DataFrame([dict(theta_deg=t, mass=m, **measures.peaks(r)) for (t, m), r in zip(grid, responses)])
    if args.out:
        df.to_csv(args.out, index=False)
    peak = df.pivot(index="mass", columns="theta_deg", values="peak_tip")
    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.subplots()
    im = ax.pcolormesh(np.arange(len(peak.columns)), np.arange(len(peak.index)), 1e3 * peak.to_numpy(), shading="nearest")
    ax.set_xticks(range(len(thetas)), [f"{t:g}" for t in peak.columns])
    ax.set_yticks(range(len(masses)), [f"{m:g}" for m in peak.index])
    for (i, j), value in np.ndenumerate(1e3 * peak.to_numpy()):
        ax.text(j, i, f"{value:.3g}", ha="center", va="center", color="w", fontsize=8)
    fig.colorbar(im, label="peak tip deflection |(v, w)| (mm)")
    ax.set(xlabel="theta (degrees)", ylabel="moving mass (kg)",
           title=f"case 4's motion: {specs[0].solver} {specs[0].resolution}, {args.formulation}, dt = {args.dt:g} s")
    if args.plot:
        fig.savefig(args.plot, dpi=120)
    print(peak.map(lambda x: f"{1e3 * x:.4g}").to_string())
    written = [f for f in (args.out, args.plot) if f]
    print("peak tip deflection (mm) above" + (f"; wrote {' and '.join(written)}" if written else ""))
    return 0


if __name__ == "__main__":
    sys.exit(guarded(Path(sys.argv[0]).name, main))
