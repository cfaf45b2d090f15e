"""The ``flexarm`` command: one verb per job, ``--help`` on each."""

import argparse
import os
import sys
import warnings
import tempfile
from pathlib import Path

import numpy as np

from . import __version__
from .arm import NonFiniteError, ParameterError, cases
from .arm.errors import checked
from .timestep.frozen import STABILITY_MARGIN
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
    if formats is not None and Path(path).suffix.lower().lstrip(".") not in formats:
        raise ParameterError(flag, path, "a file name ending in ." + ", .".join(formats))
    p = Path(os.path.realpath(path))         # a link is written through, to its target
    if p.is_dir():
        raise ParameterError(flag, path, "a file name, not a directory")
    if p.exists() and not p.is_file():
        raise ParameterError(flag, path, "a regular file (this is a device or another special file)")
    if p.exists() and not p.stat().st_mode & 0o222:
        raise ParameterError(flag, path, "a file that may be replaced (this one is read-only)")
    parent = p.parent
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
        response = modal.solve(case, n_modes=5 if args.modes is None else args.modes, progress=True,
                               every=args.out_every, **common)
    else:
        if args.modes is not None:
            raise ParameterError("--modes", args.modes, "unset with --solver fem (use --elements)")
        from . import fem
        snapshots = args.snapshots if args.snapshots is not None else (0.05 if xdmf else None)
        response = fem.solve(case, n_elements=32 if args.elements is None else args.elements,
                             snapshots=snapshots, progress=True, every=args.out_every, **common)
    from .compare import plots
    count = (f"{len(response.t) - 1} steps" if args.out_every == 1
             else f"{len(response.t)} samples (every {args.out_every}th step)")
    print(f"{case.name}: {count} to t = {response.t[-1]:g} s; "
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
        plots.save(plots.response(response), plot)
        print(f"wrote {plot}")
    if xdmf:
        from .fem import write_xdmf
        write_xdmf(response.snapshots, xdmf)
        print(f"wrote {xdmf} ({len(response.snapshots.t)} snapshots)")


def cmd_stability(args):
    plot = _output("--plot", args.plot, PLOT_FORMATS)
    dt_max = None if args.dt_max is None else checked("--dt-max", args.dt_max, lambda v: 0.0 < v <= 1.0, "0 < dt <= 1 s")
    case_only = (("--modes", args.modes), ("--elements", args.elements), ("--solver", args.solver),
                 ("--formulation", args.formulation), ("--moving", args.moving))
    if args.case is None:
        for flag, value in case_only:
            if value is not None:
                raise ParameterError(flag, value, "unset without a case (flexarm stability CASE ...)")
    else:
        for flag, value in (("--plot", args.plot), ("--dt-max", args.dt_max)):
            if value is not None:
                raise ParameterError(flag, value, "unset with a case (the plot is of the paper's example)")
        return _case_stability(args)
    from .compare import plots
    from .modal import stability
    critical = stability.critical_dt()
    print(f"critical dt of the paper's central difference, single-DOF example "
          f"(m = c = c1 = 1, kp = kq = 5000, k1 = k2 = 1): {critical:.5f} s")
    if plot:
        dt_max = 0.04 if dt_max is None else dt_max
        dt = np.linspace(dt_max / 400, dt_max, 400)
        plots.save(plots.spectral_radius(dt, stability.spectral_radius(dt), critical), plot)
        print(f"wrote {plot}")


def _case_stability(args):
    """The central-difference limit of a case's discretization over its run."""
    from . import fem, modal
    from .arm import RunSpec
    for flag, value, other in (("--modes", args.modes, "fem"), ("--elements", args.elements, "modal")):
        if value is not None and (args.solver or "modal") == other:
            raise ParameterError(flag, value, f"unset with --solver {other}")
    solver = args.solver or "modal"
    resolution = dict(n_modes=args.modes) if solver == "modal" else dict(n_elements=args.elements)
    spec = RunSpec(cases.get(args.case), solver, formulation=args.formulation or "consistent",
                   moving=args.moving or "mass", integrator="central-difference", **resolution)
    system = (modal if solver == "modal" else fem).solver.system(spec)
    omega = system.highest_frequency(spec.dt)
    print(f"{spec.case.name}, {system.resolution}, {spec.formulation}: omega_max = {omega:.6g} rad/s over the run, "
          f"critical dt of central difference 2/omega_max = {2 / omega:.5g} s; flexarm run accepts "
          f"dt <= {STABILITY_MARGIN * 2 / omega:.5g} s with it")


def parser():
    p = _Parser(prog=PROG, description="Dynamics of a space flexible arm with a moving mass "
                "(Zhao 2023): the paper's assumed-mode method and an independent FEM check.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("cases", help="list the registered cases")
    s.set_defaults(func=cmd_cases)

    s = sub.add_parser("run", help="run one case and write its response")
    s.add_argument("case", help="a registered case (flexarm cases) or a .toml case file")
    s.add_argument("--solver", choices=("modal", "fem"), default="modal",
                   help="modal: the paper's assumed modes (default); fem: the independent Hermite-beam FEM")
    s.add_argument("--modes", type=int, help="modes per direction, 1 to 40 (modal, default 5)")
    s.add_argument("--elements", type=int, help="Hermite elements, 1 to 512 (fem, default 32)")
    s.add_argument("--dt", type=float, default=1e-3,
                   help="largest time step (s), 0 < dt <= the case's end time; default 0.001")
    s.add_argument("--formulation", default="consistent",
                   help="paper, consistent, or a preset with switches: paper+E1+E4, consistent-E5")
    s.add_argument("--integrator", choices=INTEGRATORS, default="newmark",
                   help="newmark (default, unconditionally stable), generalized-alpha (damps the highest "
                   "frequencies) or central-difference (the paper's; refused past its stability limit)")
    s.add_argument("--rho-inf", type=float, help="generalized-alpha's rho_inf in [0, 1] (default 0.9)")
    s.add_argument("--moving", choices=("mass", "load"), default="mass",
                   help="the moving mass (default), or its weight alone: a moving load")
    s.add_argument("--ramp", type=float, metavar="TAU",
                   help="replace the case's rate steps by cosine ramps of TAU s (at least 1e-6; 0.5 is usual)")
    s.add_argument("--start", choices=cases.STARTS,
                   help="straight (the paper's) or static (the sag under gravity); default: the case's")
    s.add_argument("--beam-weight", action=argparse.BooleanOptionalAction, default=None,
                   help="the arm's own weight (--no-beam-weight: a weightless arm, the mass keeps its weight)")
    s.add_argument("--out", help="write the response as CSV")
    s.add_argument("--out-every", type=int, default=1, metavar="K",
                   help="keep every K-th step in the response (CSV, plot, maxima): its memory shrinks K-fold")
    s.add_argument("--plot", help="draw tip v and w against t (" + ", ".join(PLOT_FORMATS[:3]) + ", ...)")
    s.add_argument("--xdmf", help="write the deflected arm as an XDMF time series for ParaView (fem)")
    s.add_argument("--snapshots", type=float, metavar="DT",
                   help="keep the deflected arm every DT s (fem; default 0.05 with --xdmf)")
    s.set_defaults(func=cmd_run)

    s = sub.add_parser("stability", help="critical dt of the paper's scheme (Fig. 2), or of a case's discretization",
                       description="Without a case: the critical dt of the paper's single-DOF example and, with "
                       "--plot, its spectral radius against dt (paper Fig. 2). With a case: the critical dt of "
                       "central difference on that case's discretization over its run.")
    s.add_argument("case", nargs="?", help="a registered case or a .toml case file (optional)")
    s.add_argument("--solver", choices=("modal", "fem"), help="with a case (default modal)")
    s.add_argument("--modes", type=int, help="with a case: modes per direction, 1 to 40 (default 5)")
    s.add_argument("--elements", type=int, help="with a case and --solver fem: elements, 1 to 512 (default 32)")
    s.add_argument("--formulation", help="with a case (default consistent)")
    s.add_argument("--moving", choices=("mass", "load"), help="with a case (default mass)")
    s.add_argument("--plot", help="draw the example's spectral radius against dt (paper Fig. 2) to this file")
    s.add_argument("--dt-max", type=float, help="largest dt of the plot, 0 < dt <= 1 s (default 0.04)")
    s.set_defaults(func=cmd_stability)
    return p


#: The API's parameter names as the command line spells them, for error messages.
FLAGS = {"n_modes": "--modes", "n_elements": "--elements", "dt": "--dt", "rho_inf": "--rho-inf",
         "formulation": "--formulation", "integrator": "--integrator", "moving": "--moving", "ramp": "--ramp",
         "start": "--start", "snapshots": "--snapshots", "every": "--out-every"}


def main(argv=None):
    """The command line; returns the exit code (0 done, 1 failed, 2 refused, 130 interrupted)."""
    args = parser().parse_args(argv)
    formatwarning = warnings.formatwarning
    warnings.formatwarning = lambda message, category, *rest: f"{PROG}: warning: {message}\n"
    try:
        args.func(args)
    except ParameterError as e:
        flag = FLAGS.get(e.name)
        sys.stderr.write(f"{PROG}: error: {ParameterError(flag, e.value, e.valid) if flag else e}\n")
        return 2
    except (ImportError, NotImplementedError) as e:
        sys.stderr.write(f"{PROG}: error: {e}\n")
        return 2
    except NonFiniteError as e:
        sys.stderr.write(f"{PROG}: {e}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted; files already written are complete, none is half-written\n")
        return 130
    except BrokenPipeError:                 # the reader went away (| head): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as e:
        sys.stderr.write(f"{PROG}: error: could not write {e.filename or ''}: {e.strerror or e}\n")
        return 1
    finally:
        warnings.formatwarning = formatwarning
    return 0


if __name__ == "__main__":
    sys.exit(main())
