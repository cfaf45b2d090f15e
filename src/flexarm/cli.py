"""The ``flexarm`` command: one verb per job, ``--help`` on each."""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from . import __version__
from .arm import NonFiniteError, ParameterError, cases
from .arm.errors import positive
from .timestep.schemes import INTEGRATORS

PROG = "flexarm"
PLOT_FORMATS = ("png", "pdf", "svg", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _output(flag, path, formats=None):
    """Refuse, before any work, an output path that cannot be written (or of an unknown format)."""
    if path is None:
        return None
    p = Path(path)
    if formats is not None and p.suffix.lower().lstrip(".") not in formats:
        raise ParameterError(flag, path, "a file name ending in ." + ", .".join(formats))
    if p.is_dir():
        raise ParameterError(flag, path, "a file name, not a directory")
    parent = p.parent if str(p.parent) else Path(".")
    try:                                     # the write at the end is to a file beside the target
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError:
        raise ParameterError(flag, path, f"a file in an existing, writable directory ({parent} is not)") from None
    return path


def cmd_cases(args):
    for name in cases.names():
        c = cases.get(name)
        print(f"{name:9s} t_end = {c.t_end:6.3f} s  {c.description}")


def cmd_run(args):
    out = _output("--out", args.out, ("csv",))
    plot = _output("--plot", args.plot, PLOT_FORMATS)
    xdmf = _output("--xdmf", args.xdmf, ("xdmf",))
    case = cases.get(args.case, args.ramp, args.start, args.beam_weight)
    if args.rho_inf is not None and args.integrator != "generalized-alpha":
        raise ParameterError("--rho-inf", args.rho_inf, "unset unless --integrator generalized-alpha")
    common = dict(dt=args.dt, formulation=args.formulation, integrator=args.integrator, moving=args.moving,
                  rho_inf=args.rho_inf)
    if args.solver == "modal":
        for flag, value in (("--elements", args.elements), ("--xdmf", args.xdmf), ("--snapshots", args.snapshots)):
            if value is not None:
                raise ParameterError(flag, value, "unset with --solver modal (a fem option)")
        from . import modal
        response = modal.solve(case, n_modes=5 if args.modes is None else args.modes, **common)
    else:
        if args.modes is not None:
            raise ParameterError("--modes", args.modes, "unset with --solver fem (use --elements)")
        from . import fem
        snapshots = args.snapshots if args.snapshots is not None else (0.05 if xdmf else None)
        response = fem.solve(case, n_elements=32 if args.elements is None else args.elements,
                             snapshots=snapshots, **common)
    from .compare import plots
    print(f"{case.name}: {len(response.t)} steps to t = {response.t[-1]:g} s; "
          f"max |tip v| = {np.max(np.abs(response.tip_v)):.6g} m, max |tip w| = {np.max(np.abs(response.tip_w)):.6g} m")
    if case.name == "yau-fung":
        L = case.arm.L
        print(f"non-dimensional u = v/L: tip {response.tip_v[-1] / L:+.5f} at T = 25, "
              f"max |u| at the tip {np.max(np.abs(response.tip_v)) / L:.5f}, under the mass "
              f"{np.max(np.abs(response.mass_v)) / L:.5f}")
    if out:
        response.to_csv(out)
        print(f"wrote {out}")
    if plot:
        p = response.params
        plots.save(plots.response(response, f"{case.name}: {p.solver}, {p.formulation}, "
                                            f"{p.integrator}, dt = {p.dt:g} s"), plot)
        print(f"wrote {plot}")
    if xdmf:
        from .fem import write_xdmf
        write_xdmf(response.snapshots, xdmf)
        print(f"wrote {xdmf} ({len(response.snapshots.t)} snapshots)")


def cmd_stability(args):
    plot = _output("--plot", args.plot, PLOT_FORMATS)
    dt_max = positive("--dt-max", args.dt_max, " s")
    from .compare import plots
    from .modal import stability
    critical = stability.critical_dt()
    print(f"critical dt of the paper's central difference, single-DOF example "
          f"(m = c = c1 = 1, kp = kq = 5000, k1 = k2 = 1): {critical:.5f} s")
    if plot:
        dt = np.linspace(dt_max / 400, dt_max, 400)
        plots.save(plots.spectral_radius(dt, stability.spectral_radius(dt), critical), plot)
        print(f"wrote {plot}")


def parser():
    p = _Parser(prog=PROG, description="Dynamics of a space flexible arm with a moving mass "
                "(Zhao 2023): the paper's assumed-mode method and an independent FEM check.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("cases", help="list the registered cases")
    s.set_defaults(func=cmd_cases)

    s = sub.add_parser("run", help="run one case and write its response")
    s.add_argument("case", help="a registered case (flexarm cases) or a .toml case file")
    s.add_argument("--solver", choices=("modal", "fem"), default="modal")
    s.add_argument("--modes", type=int, help="modes per direction (modal, default 5)")
    s.add_argument("--elements", type=int, help="Hermite elements (fem, default 32)")
    s.add_argument("--dt", type=float, default=1e-3, help="largest time step (s), default 0.001")
    s.add_argument("--formulation", default="consistent",
                   help="paper, consistent, or a preset with switches: paper+E1+E4, consistent-E5")
    s.add_argument("--integrator", choices=INTEGRATORS, default="newmark")
    s.add_argument("--rho-inf", type=float, help="generalized-alpha's rho_inf in [0, 1] (default 0.9)")
    s.add_argument("--moving", choices=("mass", "load"), default="mass")
    s.add_argument("--ramp", type=float, nargs="?", const=0.5, metavar="TAU",
                   help="replace rate steps by cosine ramps of TAU s (0.5 if no value)")
    s.add_argument("--start", choices=cases.STARTS,
                   help="straight (the paper's) or static (the sag under gravity); default: the case's")
    s.add_argument("--beam-weight", action=argparse.BooleanOptionalAction, default=None,
                   help="the arm's own weight (--no-beam-weight: a weightless arm, the mass keeps its weight)")
    s.add_argument("--out", help="write the response as CSV")
    s.add_argument("--plot", help="draw tip v and w against t (" + ", ".join(PLOT_FORMATS[:3]) + ", ...)")
    s.add_argument("--xdmf", help="write the deflected arm as an XDMF time series for ParaView (fem)")
    s.add_argument("--snapshots", type=float, metavar="DT",
                   help="keep the deflected arm every DT s (fem; default 0.05 with --xdmf)")
    s.set_defaults(func=cmd_run)

    s = sub.add_parser("stability", help="critical dt of the paper's scheme and its spectral radius (Fig. 2)")
    s.add_argument("--plot", default="stability.png", help="where to draw rho against dt (default stability.png)")
    s.add_argument("--dt-max", type=float, default=0.04, help="largest dt of the plot (s)")
    s.set_defaults(func=cmd_stability)
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        args.func(args)
    except (ParameterError, ImportError, NotImplementedError) as e:
        sys.stderr.write(f"{PROG}: error: {e}\n")
        return 2
    except NonFiniteError as e:
        sys.stderr.write(f"{PROG}: {e}\n")
        return 1
    except OSError as e:
        sys.stderr.write(f"{PROG}: error: could not write {e.filename or ''}: {e.strerror or e}\n")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
