"""The ``flexarm`` command: one verb per job, ``--help`` on each."""

import argparse
from dataclasses import replace
import os
import sys
import warnings
import tempfile
from pathlib import Path

import numpy as np

from . import __version__
from .arm import NonFiniteError, ParameterError, cases, solvers
from .arm.errors import checked
from .arm.spec import DEFAULT_DT
from .compare.sweep import WorkerDied
from .timestep.frozen import STABILITY_MARGIN
from .timestep.schemes import INTEGRATORS

PROG = "flexarm"
#: Seconds to wait for a Dask scheduler to answer, and for its first worker to join.
SCHEDULER_WAIT = 10.0
PLOT_FORMATS = ("png", "pdf", "svg", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr and exit code 2 (also for the scripts/)."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def output(flag, path, formats=None):
    """Refuse, before any work, an output path that cannot be written (or of an unknown format);
    returns the path. For the scripts/ as well."""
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


def _with_arm(case, given):
    """``case`` with the --arm KEY=VALUE properties of ``given`` (a list of strings, or None)."""
    from .arm.properties import EXTENSIONS
    changes = {}
    for text in given or ():
        key, eq, value = text.partition("=")
        key = key.strip()
        if not eq or key not in case.arm.__dataclass_fields__:
            raise ParameterError("--arm", text, "KEY=VALUE with KEY a property of the arm: "
                                 + ", ".join(case.arm.__dataclass_fields__))
        if key in changes:
            raise ParameterError(f"--arm {key}", value, f"given once (it is given twice: {key} = {changes[key]} "
                                 "before)")
        if isinstance(EXTENSIONS.get(key), bool):
            if value.strip().lower() not in ("true", "false"):
                raise ParameterError(f"--arm {key}", value, "true or false")
            changes[key] = value.strip().lower() == "true"
            continue
        try:
            changes[key] = float(value)
        except ValueError:
            raise ParameterError(f"--arm {key}", value, "a number") from None
    try:
        return case.with_arm(**changes) if changes else case
    except ParameterError as e:
        raise ParameterError(f"--arm {e.name}", e.value, e.valid) from None


def _arm_flag(s):
    s.add_argument("--arm", action="append", metavar="KEY=VALUE",
                   help="a property of the case's arm changed, repeatable: hub_radius=0.5 (m), tip_mass=0.5 (kg), "
                   "tip_inertia (kg m^2), structural_damping (s), viscous_damping (N s/m^2), extensible=true, or "
                   "E, rho, A, I_y, I_z, L, m, g (docs/cases.md)")


def cmd_cases(args):
    for name in cases.names():
        c = cases.get(name)
        print(f"{name:9s} t_end = {c.t_end:6.3f} s  {c.description}")


def cmd_run(args):
    out = output("--out", args.out, ("csv",))
    plot = output("--plot", args.plot, PLOT_FORMATS)
    xdmf = output("--xdmf", args.xdmf, ("xdmf",))
    case = _with_arm(cases.get(args.case, args.ramp, args.start, args.beam_weight), args.arm)
    solver = solvers.get(args.solver)
    if not solver.snapshots:                        # the run's options; RunSpec checks the spec's fields
        for flag in ("--xdmf", "--xdmf-format", "--snapshots"):
            value = getattr(args, flag[2:].replace("-", "_"))
            if value is not None:
                having = " or ".join(s.name for s in solvers.records() if s.snapshots)
                raise ParameterError(flag, value, f"unset with --solver {args.solver} (a {having} option)")
    if args.xdmf_format is not None and not xdmf:
        raise ParameterError("--xdmf-format", args.xdmf_format, "unset without --xdmf")
    if xdmf and args.xdmf_format != "xml":          # its .h5 checked too, whether or not auto picks HDF
        from .fem.xdmf import h5_path
        try:
            output("--xdmf", str(h5_path(xdmf)))
        except ParameterError as e:
            raise ParameterError("--xdmf", e.value, f"{e.valid}, or --xdmf-format xml") from None
    from .arm import RunSpec
    spec = RunSpec(case, args.solver, dt=args.dt, formulation=args.formulation, integrator=args.integrator,
                   moving=args.moving, rho_inf=args.rho_inf, **_resolution(args), **_order(args))
    options = dict(progress=True, every=args.out_every)
    if solver.snapshots and (args.snapshots is not None or xdmf):
        options["snapshots"] = args.snapshots if args.snapshots is not None else 0.05
    from . import run
    response = run(spec, **options)
    from .compare import plots
    count = (f"{len(response.t) - 1} steps" if args.out_every == 1
             else f"{len(response.t)} samples (every {args.out_every}th step)")
    own = ", ".join(f"{k} = {v:g}" if not isinstance(v, bool) else f"{k} = {str(v).lower()}"
                    for k, v in case.arm.extensions.items())
    print(f"{case.name}{f' (arm: {own})' if own else ''}: {count} to t = {response.t[-1]:g} s; "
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
        from .fem import xdmf as xdmf_file
        fmt = xdmf_file.chosen_format(response.snapshots, args.xdmf_format or "auto")
        xdmf_file.write_xdmf(response.snapshots, xdmf, fmt)
        print(f"wrote {xdmf} ({len(response.snapshots.t)} snapshots; "
              + ("data inline, XML)" if fmt == "XML" else f"data in HDF5, {xdmf_file.h5_path(xdmf).name} beside it)"))


def cmd_stability(args):
    plot = output("--plot", args.plot, PLOT_FORMATS)
    dt_max = None if args.dt_max is None else checked("--dt-max", args.dt_max, lambda v: 0.0 < v <= 1.0, "0 < dt <= 1 s")
    case_only = (("--modes", args.modes), ("--elements", args.elements), ("--solver", args.solver),
                 ("--formulation", args.formulation), ("--moving", args.moving), ("--arm", args.arm))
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
    from .arm import RunSpec
    solver = solvers.get(args.solver or solvers.DEFAULT)
    spec = RunSpec(_with_arm(cases.get(args.case), args.arm), solver.name, formulation=args.formulation or "consistent",
                   moving=args.moving or "mass", integrator="central-difference", **_resolution(args))
    system = solver.load("system")(spec)
    omega = system.highest_frequency(spec.dt)
    print(f"{spec.case.name}, {system.resolution}, {spec.formulation}: omega_max = {omega:.6g} rad/s over the run, "
          f"critical dt of central difference 2/omega_max = {2 / omega:.5g} s; flexarm run accepts "
          f"dt <= {STABILITY_MARGIN * 2 / omega:.5g} s with it")
    arm = spec.case.arm
    if arm.structural_damping > 0 or arm.viscous_damping > 0:    # the limit is the undamped one: say why
        zeta = system.modes(0.0).zeta[-1] + 0.0                  # + 0.0: no "-0"
        print(f"damping: the highest mode's damping ratio at t = 0 is zeta = {zeta:.4g}; it does not shrink the "
              "limit, as central difference takes C x' centred, (x_n+1 - x_n-1)/(2 dt) (docs/theory.md 9.6)")


def _sweep_options(args):
    """The sweep's executor, cache and workers from --scheduler, --workers, --cache, --no-cache."""
    from .compare.cache import Cache
    if args.workers is not None:
        checked("--workers", args.workers, lambda v: 1 <= v <= 4096, "an integer from 1 to 4096")
    if args.scheduler is not None and args.workers is not None:
        raise ParameterError("--workers", args.workers, "unset with --scheduler (the cluster has its workers)")
    if args.cache is not None and args.no_cache:
        raise ParameterError("--cache", args.cache, "unset with --no-cache")
    executor = None
    if args.scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ImportError("--scheduler needs Dask: pip install 'flexarm[dask]'") from None
        try:
            client = Client(args.scheduler, timeout=SCHEDULER_WAIT)
        except (OSError, TimeoutError, ValueError) as e:
            raise ParameterError("--scheduler", args.scheduler, f"the address of a running Dask scheduler ({e})")
        try:                                    # a cluster without workers would wait forever, in silence
            client.wait_for_workers(1, timeout=SCHEDULER_WAIT)
        except (OSError, TimeoutError):
            client.close()
            raise ParameterError("--scheduler", args.scheduler, f"a Dask scheduler with workers (none joined in "
                                 f"{SCHEDULER_WAIT:g} s: start some with dask worker {args.scheduler})") from None
        executor = client.get_executor()
    if args.cache is not None and not Path(args.cache).is_dir():
        try:
            Path(args.cache).mkdir(parents=True, exist_ok=True)
        except OSError:
            raise ParameterError("--cache", args.cache, "a directory that exists or can be made, or --no-cache") from None
    cache = False if args.no_cache else Cache(args.cache)
    options = dict(executor=executor, cache=cache, workers=args.workers, progress=True)
    if getattr(args, "timeout", None) is not None:
        options["timeout"] = checked("--timeout", args.timeout, lambda v: 0 < v <= 1e7, "seconds > 0")
    return options


def _table(df, columns, out):
    """Print the table's columns (numbers to 4 digits, '-' where there is none); write the whole
    table as CSV to ``out``."""
    def cell(x):
        if x is None or isinstance(x, float) and x != x:
            return "-"
        return f"{x:.4g}" if isinstance(x, float) else x
    view = df[[c for c in columns if c in df]]
    print(view.map(cell).to_string(index=False))
    if out:
        from .arm.files import atomic_path
        with atomic_path(out) as tmp:
            df.to_csv(tmp, index=False)
        print(f"wrote {out}")


def cmd_compare(args):
    from .compare import agreement
    out = output("--out", args.out, ("csv",))
    write = output("--write-thresholds", args.write_thresholds, ("toml",))
    if write and args.check:
        raise ParameterError("--write-thresholds", write, "unset with --check (a new file is measured, not checked)")
    names = [cases.get(c) for c in args.case] if args.case else None     # each as defined, never by its name alone
    file_run, limits = agreement.thresholds(args.thresholds)
    given = {k: v for k, v in (("n_modes", args.modes), ("n_elements", args.elements), ("dt", args.dt)) if v is not None}
    if args.check and any(given[k] != file_run.get(k) for k in given):
        key = next(k for k in given if given[k] != file_run.get(k))
        raise ParameterError(FLAGS[key], given[key], f"unset with --check (the thresholds are for {key} = "
                             f"{file_run.get(key)})")
    run = dict(file_run, **given)
    variants = agreement.variants(names, formulations=[args.formulation] if args.formulation else ("paper", "consistent"),
                                  movings=[args.moving] if args.moving else ("mass", "load"),
                                  starts=[args.start] if args.start else ("straight", "static"),
                                  ramps=[None] if args.no_ramped else (None, 0.5))
    if args.limit is not None:
        checked("--limit", args.limit, lambda v: 0 < v < 1, "a fraction of the peak, 0 < limit < 1 (0.01 = 1 %)")
    names = _solver_list(args.solvers)
    many = names != agreement.PAIR
    if write and many:
        raise ParameterError("--write-thresholds", write,
                             f"unset with --solvers (thresholds are of {' vs '.join(agreement.PAIR)})")
    df = agreement.agreement(variants, run=run, limits=limits if run == file_run else [], solvers_=names,
                             limit=args.limit, **_sweep_options(args))
    label = lambda s: s.name + ("" if s.resolution is None else f" ({run[s.resolution.name]} {s.resolution.unit})")
    records = [solvers.get(name) for name in names]
    integrators = {s.name: run["integrator"] if run["integrator"] in s.integrators else s.integrators[0]
                   for s in records}
    ran = ", ".join(sorted(set(integrators.values())))
    if not many:
        first, second = records
        print(f"{label(first)} vs {label(second)}, {ran}, dt = {run['dt']:g} s: tip = max |d_{first.name} - "
              f"d_{second.name}| / max |d_{second.name}|, d = (tip v, tip w)")
    else:
        print(", ".join(label(s) + ("" if integrators[s.name] == run["integrator"] else f" ({integrators[s.name]})")
                        for s in records) + f", {run['integrator']}, dt = {run['dt']:g} s; every pair a vs b: tip = "
              "max |d_a - d_b| / max |d_b|, d = (tip v, tip w); limit: thresholds.toml's for "
              + " vs ".join(agreement.PAIR) + (f", --limit {args.limit:g} for the others" if args.limit is not None
                                               else ", no threshold for the others (--limit sets one)"))
    columns = ["case", "ramp", "formulation", "moving", "start", "tip", "free", "v_rel", "w_rel", "limit", "ok"]
    if "arm" in df and df["arm"].notna().any():         # the arm variants of case 5 (compare.arms)
        columns.insert(2, "arm")
    if many:
        columns.insert(columns.index("start") + 1, "pair")
    _table(df, columns, out)
    for line in df.attrs.get("failed", []):
        sys.stderr.write(f"{PROG}: error: {line}\n")
    for line in df.attrs.get("left_out", []):
        sys.stderr.write(f"{PROG}: {line}\n")
    if write:
        agreement.write_thresholds(agreement.entries_from(df), run, write, note=f"Measured with flexarm {__version__}; "
                                   "limit = 1.5 x measured, rounded up to two digits.")
        print(f"wrote {write} ({len(df)} thresholds)")
    if args.check:
        failed = agreement.check(df)
        missing = int(df["ok"].isna().sum())
        if missing == len(df):
            sys.stderr.write(f"{PROG}: nothing was checked: no threshold of {args.thresholds or 'thresholds.toml'} "
                             "applies to these variants\n")
            return 1
        for line in failed:
            sys.stderr.write(f"{PROG}: threshold exceeded: {line}\n")
        print(f"{len(df) - len(failed) - missing} within their thresholds, {len(failed)} past them"
              + (f", {missing} without one" if missing else ""))
        return 1 if failed or df.attrs.get("failed") else 0
    return 1 if df.attrs.get("failed") else 0


def _solver_list(text):
    """The solvers of --solvers ("modal,fem,ivp"): registered names, two or more, distinct;
    None gives the compared pair (:data:`~flexarm.compare.agreement.PAIR`)."""
    from .compare import agreement
    if text is None:
        return agreement.PAIR
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if len(names) < 2 or len(set(names)) < len(names) or not set(names) <= set(solvers.names()):
        raise ParameterError("--solvers", text, "two or more distinct solvers, comma-separated, of "
                             + ", ".join(solvers.names()))
    return names


def cmd_converge(args):
    from .arm import RunSpec
    from .compare import plots, studies
    out, plot = output("--out", args.out, ("csv",)), output("--plot", args.plot, PLOT_FORMATS)
    if args.study is None:                  # the study of the solver's own resolution
        record = solvers.get(args.solver or solvers.DEFAULT)
        field = None if record.resolution is None else record.resolution.name
        args.study = next((k for k, v in studies.STUDIES.items() if v[0] == field), "dt")
    name, suited = studies.STUDIES[args.study][0], studies.solvers(args.study)
    solver = args.solver or (suited or (solvers.DEFAULT,))[0]
    if suited is not None and solver not in suited:
        raise ParameterError("--solver", args.solver, f"{' or '.join(suited)} for --study {args.study}")
    kind = int if args.study != "dt" else float
    try:
        values = None if args.values is None else [kind(v) for v in args.values.split(",")]
        reference = None if args.reference is None else kind(args.reference)
    except ValueError:
        raise ParameterError("--values" if args.reference is None else "--reference", args.values,
                             f"comma-separated {'integers' if kind is int else 'numbers'}") from None
    base = RunSpec(cases.get(args.case, args.ramp, args.start), solver, dt=args.dt, formulation=args.formulation,
                   integrator=args.integrator, moving=args.moving, **_resolution(args), **_order(args))
    for value in (values or []) + ([] if reference is None else [reference]):   # checked before any run
        try:
            replace(base, **{name: value})
        except ParameterError as e:
            raise ParameterError("--values" if value in (values or []) else "--reference", value, e.valid) from None
    df = studies.convergence(base, args.study, values, reference, **_sweep_options(args))
    print(f"{args.study} study of {base!r}\nreference {df.attrs['reference']} (its own error about "
          f"{df.attrs['reference_error']:.2g})")
    if args.study != "dt":
        print(f"errors at matched dt = {base.dt:g} s; halving dt changes the finest one by "
              f"{100 * df.attrs['dt_sensitivity']:.2g} % (the reference's time error: {df.attrs['time_error']:.2g})")
    _table(df, [name, "tip", "free", "v_rel", "w_rel", "difference", "order", "seconds"], out)
    if plot:
        plots.save(plots.convergence(df), plot)
        print(f"wrote {plot}")


#: A --durations range form start:stop:step gives at most this many durations (each is a run per
#: profile and solver).
MAX_DURATIONS = 1000
#: The residual study's parameter names as its command's flags.
RESIDUAL_FLAGS = {"profiles": "--profiles", "durations": "--durations", "move": "--move", "solvers": "--solvers",
                  "hold_periods": "--hold", "accel_time": "--accel-time"}


def durations(text):
    """The durations of ``--durations``: comma-separated numbers and ranges ``start:stop:step``
    (s; the stop included when the steps reach it), in order. ParameterError names the flag."""
    out = []
    for item in text.split(","):
        parts = item.strip().split(":")
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            raise ParameterError("--durations", text, "numbers (s) and ranges start:stop:step, comma-separated, "
                                 "e.g. 0.5,1,2 or 0.5:4:0.25") from None
        if len(numbers) == 1:
            out.append(numbers[0])
            continue
        if len(numbers) != 3:
            raise ParameterError("--durations", item, "a range start:stop:step (three numbers)")
        start, stop, step = numbers
        if not all(np.isfinite(numbers)) or not 0.0 < start <= stop or step <= 0.0:
            raise ParameterError("--durations", item, "a range start:stop:step with 0 < start <= stop and step > 0")
        count = int(np.floor((stop - start) / step * (1 + 1e-9) + 1e-9)) + 1
        if len(out) + count > MAX_DURATIONS:
            raise ParameterError("--durations", text, f"at most {MAX_DURATIONS} durations (each is a run per "
                                 "profile and solver)")
        out += [float(x) for x in np.round(start + step * np.arange(count), 12)]
    return out


def _move(text):
    """``--move alpha=1.0,theta=0.2`` as a mapping (None: the case's own)."""
    if text is None:
        return None
    move = {}
    for item in text.split(","):
        name, _, value = item.partition("=")
        try:
            move[name.strip()] = float(value)
        except ValueError:
            raise ParameterError("--move", text, "coordinate=amount pairs, comma-separated (s in m, alpha and "
                                 "theta in rad), e.g. alpha=1.0,theta=0.2") from None
    return move


def cmd_residual(args):
    from .compare import plots, residual as study
    out, plot = output("--out", args.out, ("csv",)), output("--plot", args.plot, PLOT_FORMATS)
    names = [n.strip() for n in args.solvers.split(",")]
    resolution = {}
    for flag, field, value in (("--modes", "n_modes", args.modes), ("--elements", "n_elements", args.elements)):
        if value is None:
            continue
        having = [n for n in names if n in solvers.names() and getattr(solvers.get(n).resolution, "name", None) == field]
        if not having:
            raise ParameterError(flag, value, f"unset unless --solvers has a solver with {field}")
        resolution.update({n: value for n in having})
    hold = study.HOLD_PERIODS if args.hold is None else args.hold
    try:
        df = study.residual(cases.get(args.case), [p.strip() for p in args.profiles.split(",")],
                            durations(args.durations), move=_move(args.move), solvers=names,
                            accel_time=args.accel_time, hold_periods=hold, dt=args.dt, resolution=resolution,
                            **_sweep_options(args))
    except ParameterError as e:                 # the study's own names as this command's flags
        flag = RESIDUAL_FLAGS.get(e.name.split(".")[0])
        raise (ParameterError(flag, e.value, e.valid) if flag else e) from None
    move = ", ".join(f"{c} by {v:+.4g}" for c, v in df.attrs["move"].items())
    print(f"residual vibration of {df.attrs['case']}'s arm after rest-to-rest moves ({move}), measured over a hold "
          f"of {hold:g} lowest periods about the final static equilibrium; dt = {args.dt:g} s; v, w, tip in m")
    _table(df, list(study.COLUMNS), out)
    print(study.verdict(df))
    if plot:
        plots.save(plots.residual(df), plot)
        print(f"wrote {plot}")


def _add_residual(sub):
    s = sub.add_parser("residual", help="which profile and duration of a rest-to-rest move leave the least vibration",
                       description="For each profile and duration T of a rest-to-rest move of the case's arm "
                       "(from rest in its static equilibrium), the tip's residual vibration after the move: the "
                       "largest distance from the final static equilibrium over a hold of a few lowest periods, "
                       "in v, w and as the tip vector, against T f1 (f1: the lowest frequency at the final pose).")
    s.add_argument("case", help="a registered case or a .toml case file: its arm and its poses")
    s.add_argument("--profiles", default="cycloidal,quintic,harmonic,trapezoid",
                   help="comma-separated (default: cycloidal,quintic,harmonic,trapezoid)")
    s.add_argument("--durations", required=True,
                   help="the move's durations T (s): numbers and ranges start:stop:step, comma-separated "
                   "(e.g. 0.5:4:0.25 or 0.5,1,2)")
    s.add_argument("--move", help="coordinate=amount pairs (s in m, alpha and theta in rad), e.g. alpha=1.0; "
                   "default: the case's own net change of alpha and theta, the mass where the case leaves it")
    s.add_argument("--solvers", default="modal,fem", help="comma-separated (default modal,fem)")
    s.add_argument("--accel-time", type=float, default=0.25,
                   help="the trapezoid's acceleration time, a fraction of T in (0, 0.5] (default 0.25)")
    s.add_argument("--hold", type=float, help="the hold after the move, in lowest periods, >= 1 (default 3)")
    s.add_argument("--modes", type=int, help=_resolution_help("n_modes"))
    s.add_argument("--elements", type=int, help=_resolution_help("n_elements"))
    s.add_argument("--dt", type=float, default=1e-3, help="time step (s) of every run (default 0.001)")
    s.add_argument("--plot", help="draw the residual amplitude against T f1, log y, per profile and solver")
    _add_sweep_flags(s)
    s.set_defaults(func=cmd_residual)


def cmd_errata(args):
    from .compare import errata, plots
    out, plot = output("--out", args.out, ("csv",)), output("--plot", args.plot, PLOT_FORMATS)
    names = [cases.get(c) for c in args.case] if args.case else None     # each as defined, never by its name alone
    given = {k: v for k, v in (("n_modes", args.modes), ("dt", args.dt)) if v is not None}
    run = dict(errata.RUN, **given)
    from .arm import RunSpec
    for name in names or cases.names():              # the discretization checked before any run
        RunSpec(name, **run)
    df = errata.impact(names, starts=[args.start] if args.start else ("straight", "static"),
                       ramps=[None] if args.no_ramped else (None, 0.5), moving=args.moving, run=run,
                       **_sweep_options(args))
    resolution = solvers.get(run["solver"]).resolution
    print(f"change of the peak tip deflection |(v, w)| and of each component by each erratum switch "
          f"({run['solver']}, {run[resolution.name]} {resolution.unit}, dt = {run['dt']:g} s, {run['integrator']}); "
          "+0.1 = 10 % larger")
    _table(df, ["case", "ramp", "start", "base", "switch", "d_peak_tip", "d_peak_v", "d_peak_w", "d_free_v",
                "d_free_w", "tip"], out)
    if plot:
        plots.save(plots.errata(df), plot)
        print(f"wrote {plot}")


def cmd_reproduce(args):
    from .compare import report
    out = report.target(args.out)               # a new, empty or previous report's folder, before any work
    names = () if args.solvers is None else _solver_list(args.solvers)
    if args.timeout is not None and not names:
        raise ParameterError("--timeout", args.timeout, "unset without --solvers (it limits section 9's runs)")
    options = _sweep_options(args)
    done = report.reproduce(out, quick=args.quick, solvers=names, **options)
    stages = ", ".join(f"{k} {v:.0f} s" for k, v in done["stages"].items())
    print(f"wrote {out / 'index.md'} and {out / 'index.html'} ({done['plan'].name} report; {done['computed']} runs "
          f"computed; {done['seconds']:.0f} s: {stages})")


def cmd_export(args):
    from .compare.case_export import EXPORT_DT, FORMATS, export
    out = output("--out", args.out, FORMATS)
    case = _with_arm(cases.get(args.case, args.ramp, args.start, args.beam_weight), args.arm)
    dt = EXPORT_DT if args.dt is None else args.dt
    try:
        data = export(case, out, dt=dt, moving=args.moving)
    except ParameterError as e:                 # the API's names as the command's flags
        raise ParameterError({"dt": "--dt", "path suffix": "--out"}.get(e.name, e.name), e.value, e.valid) from None
    if out is None:
        import json
        print(json.dumps(data, indent=1))
        return
    if Path(out).suffix.lower() == ".toml":
        print(f"wrote {out} (a case file of {case.name}: flexarm run {out}; the output convention in its comments)")
        return
    sampled = data["motion"]["sampled"]
    formulas = "as formulas and " if data["motion"]["formulas"] is not None else ""
    print(f"wrote {out} ({case.name}: the arm, gravity, {case.start} start, moving {args.moving}, the motion "
          f"{formulas}sampled every {sampled['dt']:g} s ({len(sampled['t'])} samples), the output convention)")


def cmd_validate(args):
    from .compare.results import read
    from .compare.validation import reference_specs, target, validate
    tolerance = checked("--tolerance", args.tolerance, lambda v: 0.0 < v < 1.0,
                        "a fraction of the peak, 0 < tolerance < 1 (0.01 = 1 %)")
    case = cases.get(args.case, args.ramp, args.start, args.beam_weight)
    results = read(args.results, case)                # bad results: one line, before any work
    try:
        folder = target(args.out)
    except ParameterError as e:
        raise ParameterError("--out", e.value, e.valid) from None
    own = solvers.get(args.solver).resolution.name
    for name, value in _resolution(args).items():
        if name != own:
            raise ParameterError(FLAGS[name], value, f"unset with --solver {args.solver} (its resolution is {FLAGS[own]})")
    specs = reference_specs(case, args.solver, _resolution(args).get(own), args.dt, args.moving)   # checked before any run
    v = validate(results, case, tolerance, folder, args.solver, specs[0].resolution, specs[0].dt, args.moving,
                 **_sweep_options(args))
    ref = v.reference
    print(f"{case.name}: {args.results} against {ref.solver} (resolution {ref.resolution}, dt = {ref.dt:g} s; its own "
          f"error about {100 * v.reference_error:.2g} %)")
    print(f"tip error {100 * v.errors['tip']:.3g} % of the peak (v {100 * v.errors['v_rel']:.3g} %, w "
          f"{100 * v.errors['w_rel']:.3g} %), largest at t = {v.worst_time:.6g} s: "
          + (f"over t = {v.span[0]:.6g} to {v.span[1]:.6g} s only, not the whole case: not a check of the run"
             if not v.complete else ("within" if v.ok else "past") + f" the tolerance {100 * tolerance:g} %"))
    for slip in v.slips:
        print(f"suspected: {slip.message}")
    if v.reference_error > 0.5 * tolerance:
        print(f"note: the reference's own error is more than half the tolerance: refine it ({FLAGS[own]}, --dt)")
    print(f"wrote {folder / 'index.md'} and {folder / 'index.html'}")
    return 0 if v.ok else 1


def _resolution(args):
    """The RunSpec's resolution fields from --modes and --elements, as given: RunSpec refuses the
    one its solver does not take (the error names the flag, :data:`FLAGS`)."""
    return {name: value for name, value in (("n_modes", args.modes), ("n_elements", args.elements))
            if value is not None}


def _resolution_help(field, prefix=""):
    """The help of the flag of resolution ``field``: each solver's, from its record."""
    return prefix + ", or ".join(s.resolution.describe(s.name) for s in solvers.records()
                                 if s.resolution is not None and s.resolution.name == field)


def _integrator_help():
    """Each solver's default integrator (the first of its record's), for --integrator's help."""
    return ", ".join(f"{s.name} {s.integrators[0]}" + (" only" if len(s.integrators) == 1 else "")
                     for s in solvers.records())


def _order(args):
    """The RunSpec's order fields from --order, --axial-inertia and --fixed-point (unset: the
    spec's defaults, and none at all for the exact model)."""
    return {name: value for name, value in (("order", args.order), ("axial_inertia", args.axial_inertia),
                                            ("fixed_point", args.fixed_point or None)) if value is not None}


def _add_order_flags(s):
    s.add_argument("--order", type=int, help="the order in the deflections: 1 (the linear equations, default), "
                   "2 (the axial force of the accelerations and the foreshortening's inertia) or 3 (and the "
                   "sagged arm's stiffening); 2 and 3 need the consistent formulation (modal, fem)")
    s.add_argument("--axial-inertia", action=argparse.BooleanOptionalAction, default=None,
                   help="the moving mass's axial inertia compresses the arm up to it (default: on at order >= 2)")
    s.add_argument("--fixed-point", action="store_true",
                   help="at order >= 2, iterate each step on the terms beyond first order instead of lagging them")


def _add_timeout_flag(s):
    s.add_argument("--timeout", type=float, metavar="SECONDS", help="the time a run of a solver that is not "
                   "flexarm's own may take: each such run in a process of its own, stopped past it (default: no "
                   "limit)")


def _add_sweep_flags(s, out="write the whole table as CSV"):
    s.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    s.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster (e.g. tcp://host:8786; flexarm[dask])")
    s.add_argument("--cache", metavar="DIR", help="the run cache (default: $XDG_CACHE_HOME/flexarm)")
    s.add_argument("--no-cache", action="store_true", help="compute every run, store none")
    s.add_argument("--out", help=out)


def parser():
    p = Parser(prog=PROG, description="Dynamics of a space flexible arm with a moving mass "
                "(Zhao 2023): the paper's assumed-mode method and an independent FEM check.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    s = sub.add_parser("cases", help="list the registered cases")
    s.set_defaults(func=cmd_cases)

    s = sub.add_parser("run", help="run one case and write its response")
    s.add_argument("case", help="a registered case (flexarm cases) or a .toml case file")
    every = solvers.records()
    snapshots = " or ".join(x.name for x in every if x.snapshots)
    s.add_argument("--solver", choices=[x.name for x in every], default=solvers.DEFAULT,
                   help="; ".join(f"{x.name}: {x.summary}" for x in every))
    s.add_argument("--modes", type=int, help=_resolution_help("n_modes"))
    s.add_argument("--elements", type=int, help=_resolution_help("n_elements"))
    s.add_argument("--dt", type=float, default=DEFAULT_DT,
                   help="largest time step (s), 0 < dt <= the case's end time; default 1.25e-4 (within 1 %% of the "
                   "converged tip deflection on every registered case; 1e-3 is 8x cheaper and 1.5-6 %% off)")
    s.add_argument("--formulation", default="consistent",
                   help="paper, consistent, or a preset with switches: paper+E1+E4, consistent-E5")
    s.add_argument("--integrator", choices=INTEGRATORS,
                   help="newmark (unconditionally stable), generalized-alpha (damps the highest frequencies) or "
                   "central-difference (the paper's; refused past its stability limit); default the solver's: "
                   + _integrator_help())
    s.add_argument("--rho-inf", type=float, help="generalized-alpha's rho_inf in [0, 1] (default 0.9)")
    s.add_argument("--moving", choices=("mass", "load"), default="mass",
                   help="the moving mass (default), or its weight alone: a moving load")
    s.add_argument("--ramp", type=float, metavar="TAU",
                   help="replace the case's rate steps by cosine ramps of TAU s (at least 1e-6; 0.5 is usual)")
    s.add_argument("--start", choices=cases.STARTS,
                   help="straight (the paper's) or static (the sag under gravity); default: the case's")
    s.add_argument("--beam-weight", action=argparse.BooleanOptionalAction, default=None,
                   help="the arm's own weight (--no-beam-weight: a weightless arm, the mass keeps its weight)")
    _add_order_flags(s)
    _arm_flag(s)
    s.add_argument("--out", help="write the response as CSV")
    s.add_argument("--out-every", type=int, default=1, metavar="K",
                   help="keep every K-th step in the response (CSV, plot, maxima): its memory shrinks K-fold")
    s.add_argument("--plot", help="draw tip v and w against t (" + ", ".join(PLOT_FORMATS[:3]) + ", ...)")
    s.add_argument("--xdmf", help=f"write the deflected arm as an XDMF time series for ParaView ({snapshots})")
    s.add_argument("--xdmf-format", choices=("auto", "xml", "hdf"),
                   help="its data inline (xml), or in an .h5 file of the same name beside it (hdf); "
                   "default auto: hdf past 1e5 snapshots x points")
    s.add_argument("--snapshots", type=float, metavar="DT",
                   help=f"keep the deflected arm every DT s ({snapshots}; default 0.05 with --xdmf)")
    s.set_defaults(func=cmd_run)

    s = sub.add_parser("stability", help="critical dt of the paper's scheme (Fig. 2), or of a case's discretization",
                       description="Without a case: the critical dt of the paper's single-DOF example and, with "
                       "--plot, its spectral radius against dt (paper Fig. 2). With a case: the critical dt of "
                       "central difference on that case's discretization over its run.")
    s.add_argument("case", nargs="?", help="a registered case or a .toml case file (optional)")
    s.add_argument("--solver", choices=[x.name for x in solvers.records()
                                        if x.system is not None and "central-difference" in x.integrators],
                   help=f"with a case (default {solvers.DEFAULT})")
    s.add_argument("--modes", type=int, help=_resolution_help("n_modes", "with a case: "))
    s.add_argument("--elements", type=int, help=_resolution_help("n_elements", "with a case: "))
    s.add_argument("--formulation", help="with a case (default consistent)")
    s.add_argument("--moving", choices=("mass", "load"), help="with a case (default mass)")
    s.add_argument("--plot", help="draw the example's spectral radius against dt (paper Fig. 2) to this file")
    s.add_argument("--dt-max", type=float, help="largest dt of the plot, 0 < dt <= 1 s (default 0.04)")
    _arm_flag(s)
    s.set_defaults(func=cmd_stability)

    s = sub.add_parser("compare", help="modal vs FEM agreement on registered cases, with the thresholds",
                       description="Modal vs FEM (or every pair of --solvers) on every variant of the cases "
                       "(formulation, moving mass or load, start, unramped and ramped 0.5 s), at the thresholds' "
                       "discretization unless given.")
    s.add_argument("case", nargs="*", help="registered cases or .toml files (default: every registered case)")
    s.add_argument("--modes", type=int, help="modal modes per direction (default: the thresholds', 10)")
    s.add_argument("--elements", type=int, help="fem elements (default: the thresholds', 32)")
    s.add_argument("--dt", type=float, help="time step (s) of both (default: the thresholds', 0.002)")
    s.add_argument("--formulation", help="one formulation (default: paper and consistent)")
    s.add_argument("--moving", choices=("mass", "load"), help="one (default: both)")
    s.add_argument("--start", choices=cases.STARTS, help="one (default: both)")
    s.add_argument("--no-ramped", action="store_true", help="leave out the ramped variants")
    s.add_argument("--check", action="store_true", help="exit 1 if a threshold is exceeded, naming it")
    s.add_argument("--thresholds", metavar="TOML", help="another thresholds file (default: flexarm's own)")
    s.add_argument("--write-thresholds", metavar="TOML", help="write the measured agreement as a thresholds file "
                   "(limit = 1.5 x measured): after a deliberate change of a solver")
    s.add_argument("--solvers", metavar="A,B,...", help="the solvers compared, every pair of them (default "
                   + ",".join(("modal", "fem")) + "; of " + ", ".join(solvers.names()) + "); a run that fails is "
                   "named and the other pairs are kept")
    s.add_argument("--limit", type=float, metavar="FRACTION", help="the limit of the pairs that have no threshold, "
                   "a fraction of the peak (0.01 = 1 %%; default: none, they are measured, not checked)")
    _add_timeout_flag(s)
    _add_sweep_flags(s)
    s.set_defaults(func=cmd_compare)

    s = sub.add_parser("converge", help="mode-count, mesh or time-step convergence of a case's tip deflection")
    s.add_argument("case", help="a registered case or a .toml case file")
    s.add_argument("--study", choices=("modes", "mesh", "dt"),
                   help="the parameter refined (default: the --solver's resolution, modes for "
                   + " and ".join(solvers.with_resolution("n_modes")) + ", mesh for "
                   + " and ".join(solvers.with_resolution("n_elements")) + ", dt for a solver without one)")
    s.add_argument("--values", help="comma-separated, coarse to fine (default: modes 1..16, mesh 2..256 "
                   "(exudyn 2..64), dt 4e-3..1.25e-4)")
    s.add_argument("--reference", help="the reference's value (default: twice the finest count, or half the finest dt)")
    s.add_argument("--solver", choices=solvers.names(),
                   help=f"for --study dt (default {solvers.DEFAULT}), modes ("
                   + " or ".join(solvers.with_resolution("n_modes")) + ") and mesh ("
                   + " or ".join(solvers.with_resolution("n_elements")) + "); the first is the default")
    s.add_argument("--modes", type=int, help=_resolution_help("n_modes", "of a dt study: "))
    s.add_argument("--elements", type=int, help=_resolution_help("n_elements", "of a dt study: "))
    s.add_argument("--dt", type=float, default=1e-3, help="time step of a modes or mesh study (default 0.001)")
    s.add_argument("--formulation", default="consistent", help="default consistent")
    s.add_argument("--integrator", choices=INTEGRATORS, help="default the solver's: " + _integrator_help())
    s.add_argument("--moving", choices=("mass", "load"), default="mass")
    s.add_argument("--ramp", type=float, metavar="TAU", help="the case's rate steps as cosine ramps of TAU s")
    s.add_argument("--start", choices=cases.STARTS, help="default: the case's")
    _add_order_flags(s)
    s.add_argument("--plot", help="draw the errors against the parameter, log-log")
    _add_timeout_flag(s)
    _add_sweep_flags(s)
    s.set_defaults(func=cmd_converge)

    _add_residual(sub)

    s = sub.add_parser("errata", help="what each erratum switch E1-E6 changes in the tip deflections")
    s.add_argument("case", nargs="*", help="registered cases (default: all)")
    s.add_argument("--modes", type=int, help="modal modes per direction (default 8)")
    s.add_argument("--dt", type=float, help="time step (s) (default 0.001)")
    s.add_argument("--moving", choices=("mass", "load"), default="mass")
    s.add_argument("--start", choices=cases.STARTS, help="one (default: both)")
    s.add_argument("--no-ramped", action="store_true", help="leave out the ramped variants")
    s.add_argument("--plot", help="draw the changes as bars")
    _add_sweep_flags(s)
    s.set_defaults(func=cmd_errata)

    s = sub.add_parser("reproduce", help="the main job: the paper reproduced and cross-checked, as one report",
                       description="Redo the paper's figures (as printed and consistent, modal and FEM), modal vs "
                       "FEM agreement, convergence, the errata's impact, the paper's findings and the model's "
                       "limits; write index.md, index.html, the figures and every table as CSV to --out. "
                       "Interrupted and rerun, it resumes from the cached runs.")
    s.add_argument("--quick", action="store_true", help="a reduced report (case 5 in every section but the paper's "
                   "findings, coarse settings; about a minute once the time loops are compiled)")
    s.add_argument("--solvers", metavar="A,B,...", help="the solvers of the agreement and convergence of a "
                   "section of their own (with modal and fem: every pair of them, and each other solver's own "
                   "convergence); default: none, the report as it is")
    _add_timeout_flag(s)
    _add_sweep_flags(s, out="the report folder (default flexarm-report)")
    s.set_defaults(func=cmd_reproduce, out="flexarm-report")

    s = sub.add_parser("export", help="a case written down for another code: JSON, or TOML (a case file)",
                       description="Everything another code needs to run the case, in SI units: the arm, "
                       "gravity, the start, the moving mass or load, the motion as formulas and sampled, and "
                       "the output convention (frame, signs, points, units). The format is --out's suffix: "
                       ".json (a schema_version field), or .toml, a case file that flexarm run takes, the rest "
                       "in its comments. Without --out, the JSON on stdout.")
    s.add_argument("case", help="a registered case (flexarm cases) or a .toml case file")
    s.add_argument("--out", help="the file: case.json or case.toml")
    s.add_argument("--dt", type=float, help="the step (s) of the sampled motion (default 0.001, the paper's step)")
    s.add_argument("--moving", choices=("mass", "load"), default="mass", help="the moving mass (default), or its weight alone")
    s.add_argument("--ramp", type=float, metavar="TAU", help="the case's rate steps as cosine ramps of TAU s")
    s.add_argument("--start", choices=cases.STARTS, help="default: the case's")
    s.add_argument("--beam-weight", action=argparse.BooleanOptionalAction, default=None,
                   help="the arm's own weight (--no-beam-weight: a weightless arm)")
    _arm_flag(s)
    s.set_defaults(func=cmd_export)

    s = sub.add_parser("validate", help="another code's results checked against flexarm's converged answer",
                       description="Read a results CSV (header t,v_tip,w_tip and optionally v_mass,w_mass; SI units "
                       "unless a column says otherwise, e.g. 'v_tip [mm]'), run (or read from the cache) flexarm's "
                       "reference for the case with its own error bar, and report the error in the measures of "
                       "flexarm compare, when the worst difference happens, the slips suspected, and the verdict "
                       "(exit 1 past --tolerance) as index.md and index.html in --out.")
    s.add_argument("results", help="the results file (CSV)")
    s.add_argument("--case", required=True, help="the case the results are of: a registered case or a .toml case file")
    s.add_argument("--tolerance", type=float, default=0.01, help="a fraction of the peak (default 0.01 = 1 %%)")
    s.add_argument("--solver", choices=[x.name for x in solvers.records() if x.resolution is not None],
                   default=solvers.DEFAULT, help=f"the reference's solver (default {solvers.DEFAULT})")
    s.add_argument("--modes", type=int, help="the reference's modes (modal; default twice the solver's default)")
    s.add_argument("--elements", type=int, help="the reference's elements (fem, exudyn; default twice the default)")
    s.add_argument("--dt", type=float, help="the reference's time step (s; default 6.25e-5, a time error of "
                   "about 0.1 %% on the registered cases)")
    s.add_argument("--moving", choices=("mass", "load"), default="mass")
    s.add_argument("--ramp", type=float, metavar="TAU", help="the case's rate steps as cosine ramps of TAU s")
    s.add_argument("--start", choices=cases.STARTS, help="default: the case's")
    s.add_argument("--beam-weight", action=argparse.BooleanOptionalAction, default=None,
                   help="the arm's own weight (--no-beam-weight: a weightless arm)")
    _add_sweep_flags(s, out="the report folder (default flexarm-validation)")
    s.set_defaults(func=cmd_validate, out="flexarm-validation")
    return p


#: The API's parameter names as the command line spells them, for error messages.
FLAGS = {"n_modes": "--modes", "n_elements": "--elements", "dt": "--dt", "rho_inf": "--rho-inf",
         "formulation": "--formulation", "integrator": "--integrator", "moving": "--moving", "ramp": "--ramp",
         "start": "--start", "snapshots": "--snapshots", "every": "--out-every", "workers": "--workers",
         "cache": "--cache", "values": "--values", "reference": "--reference", "order": "--order",
         "axial_inertia": "--axial-inertia", "fixed_point": "--fixed-point", "solver": "--solver",
         "beam_weight": "--beam-weight", "study": "--study", "scheduler": "--scheduler", "out": "--out",
         "tolerance": "--tolerance", "case": "--case",
         "timeout": "--timeout", "solvers": "--solvers"}


def main(argv=None):
    """The command line; returns the exit code (0 done, 1 failed, 2 refused, 130 interrupted).
    The parser is built in :func:`guarded`: it lists the registered solvers, and a broken solver
    plugin is one line too."""
    options: set = set()

    def command():
        p = parser()
        args = p.parse_args(argv)
        sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
        options.update(o for a in sub.choices[args.command]._actions for o in a.option_strings)
        return args.func(args)
    return guarded(PROG, command, options=options)


def guarded(prog, command, failed=1, options=None):
    """Run ``command()`` as a command line does; returns its exit code (``command``'s own, or 0).

    Every error is one line on stderr, never a traceback: a ParameterError (exit 2, its parameter
    named as the command line spells it, :data:`FLAGS`), a solver plugin that cannot be loaded (an
    ImportError, exit 2), a run gone non-finite or a solver that broke its contract (``failed``), Ctrl-C
    (130), an unwritable file (1); a warning is one line too. For the ``scripts/`` as well.
    ``options``: the running command's option strings, once parsed; a parameter is named by its
    flag only where that command has the flag (``flexarm run case9`` names ``case``, not ``--case``).
    """
    formatwarning = warnings.formatwarning
    warnings.formatwarning = lambda message, category, *rest: f"{prog}: warning: {message}\n"
    try:
        code = command()
    except ParameterError as e:
        flag = FLAGS.get(e.name)
        if flag and options and flag not in options:
            flag = None
        sys.stderr.write(f"{prog}: error: {ParameterError(flag, e.value, e.valid) if flag else e}\n")
        return 2
    except (ImportError, NotImplementedError) as e:
        sys.stderr.write(f"{prog}: error: {e}\n")
        return 2
    except NonFiniteError as e:
        sys.stderr.write(f"{prog}: {e}\n")
        return failed
    except (WorkerDied, solvers.SolverError) as e:
        sys.stderr.write(f"{prog}: error: {e}\n")
        return failed
    except KeyboardInterrupt:
        sys.stderr.write(f"{prog}: interrupted; files already written are complete, none is half-written\n")
        return 130
    except BrokenPipeError:                 # the reader went away (| head): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as e:
        sys.stderr.write(f"{prog}: error: could not write {e.filename or ''}: {e.strerror or e}\n")
        return 1
    finally:
        warnings.formatwarning = formatwarning
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
