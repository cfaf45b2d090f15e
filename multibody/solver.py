"""multibody.run and multibody.solve: a case run in the geometrically exact model (Exudyn)."""

from __future__ import annotations

import contextlib
import signal
import threading
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np
from ..arm.progress import tqdm

from ..arm.errors import NonFiniteError, ParameterError, integer_in
from ..arm.response import Response
from ..arm.run import check_cost, check_model
from ..arm.solvers import EXUDYN
from ..arm.spec import DEFAULT_DT, RunSpec
from ..arm.system import RAMP_STEPS
from ..timestep.driver import grid
from .model import axes, build, exudyn

if TYPE_CHECKING:
    from ..arm.cases import CaseLike

#: A step time is recognised as a grid time within this fraction of the step.
ON_GRID = 1e-6


class Grid:
    """One segment of the run's grid: its times, the mass's positions and the root slope's
    offsets e_x(t) - (1, 0, 0) there, and the index of a time Exudyn hands over. With
    ``turning``, also the frame's angular velocity there (``omega``, rad/s, global components,
    (k, 3)) and the arm's axis (``e_x``, (k, 3))."""

    def __init__(self, motion, t, turning=False):
        kin = motion.evaluate(t)
        self.t, self.h, self.s = t, t[1] - t[0], kin.s
        frame = axes(kin.alpha, kin.theta)
        self.offset = frame[0] - [1.0, 0.0, 0.0]
        if turning:                    # docs/theory.md 1: omega = (-alpha' S, -theta', -alpha' Cs) in xyz
            self.e_x = frame[0]
            self.omega = (-kin.dalpha * np.sin(kin.theta))[:, None] * frame[0] - kin.dtheta[:, None] * frame[1] \
                - (kin.dalpha * np.cos(kin.theta))[:, None] * frame[2]

    def step(self, t):
        """The index of time t (s) in the segment, or None off it."""
        k = int(round((t - self.t[0]) / self.h))
        return k if 0 <= k < len(self.t) and abs(t - self.t[k]) <= ON_GRID * self.h else None


def settings(exu, rho_inf, tolerance):
    """Exudyn's simulation settings: sparse solver, no files, fixed steps, Newton's convergence
    judged on the increment (its residual stalls at the round-off of the axial stiffness, EA
    about 1e8 N), index-3 generalized-alpha."""
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    for solver in (ss.staticSolver, ss.timeIntegration):
        solver.verboseMode = 0
        solver.adaptiveStep = False
        solver.newton.residualMode = 1
        solver.newton.relativeTolerance = solver.newton.absoluteTolerance = tolerance
    ga = ss.timeIntegration.generalizedAlpha
    ga.spectralRadius, ga.useIndex2Constraints, ga.computeInitialAccelerations = rho_inf, False, True
    return ss


@contextlib.contextmanager
def _quiet(exu):
    """Exudyn's console output off (its failures are raised as flexarm errors instead)."""
    before, exu.config.printToConsole = exu.config.printToConsole, False
    try:
        yield
    finally:
        exu.config.printToConsole = before


@contextlib.contextmanager
def _interruptible(state):
    """Ctrl-C during the run only noted (``state['interrupted']``), for the pre-step function to
    stop Exudyn's loop and :func:`_solve` to raise the KeyboardInterrupt: raised inside the
    pre-step function, Exudyn would turn it into its own ModelError. Python's default handler only,
    in the main thread (elsewhere no signal arrives)."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    previous = signal.signal(signal.SIGINT, lambda *_: state.__setitem__("interrupted", True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if state.get("interrupted"):
        raise KeyboardInterrupt


def run(spec: RunSpec, progress: bool = False, every: int = 1) -> Response:
    """Run an exudyn :class:`~flexarm.arm.RunSpec` (see :func:`solve`)."""
    if spec.n_elements is None or spec.tolerance is None:   # a spec of another solver's fields
        raise ParameterError("spec.solver", spec.solver, f"{EXUDYN.name} (run it with flexarm.run)")
    every = integer_in("every", every, 1, 10**12)
    exu, case = exudyn(), spec.case
    motion = case.motion
    min_steps = [(a, b, RAMP_STEPS) for a, b in motion.ramp_intervals] + list(motion.min_steps)   # the linear solvers' grid
    steps = check_cost(spec, SimpleNamespace(breaks=motion.breaks, min_steps=min_steps), every)   # before the grid
    segments = grid(case.t_end, spec.dt, motion.breaks, min_steps)
    model = build(case, spec.n_elements, spec.moving)
    ss = settings(exu, spec.rho_inf, spec.tolerance)
    weight = case.arm.m * case.arm.g
    times, tips, masses = [], [], []
    turning = model.frame is not None
    state: dict[str, Any] = dict(grid=Grid(motion, segments[0][1], turning), count=0, static=False,
                                 t=0.0)   # t: the last step's end
    state["element"] = model.element(float(state["grid"].s[0]))[0]

    def record(t, s):
        if state["count"] % every == 0 or t == case.t_end:
            times.append(t)
            tips.append(model.position(case.arm.L))
            masses.append(model.position(s))
        state["count"] += 1

    def prestep(mbs, t):                        # t: the coming step's end; the state: the last one's
        if state.get("interrupted"):            # Ctrl-C: stop Exudyn's loop
            return False
        grid = state["grid"]
        k = None if state["static"] else grid.step(t)
        if not k:
            return True
        state["t"] = float(grid.t[k - 1])
        record(state["t"], float(grid.s[k - 1]))
        model.clamp(grid.offset[k])
        if turning:
            model.turn(grid.e_x[k], grid.omega[k])
        state["element"] = model.place(state["element"], float(grid.s[k]), weight)
        bar.update()
        return True

    model.mbs.SetPreStepUserFunction(prestep)
    bar = tqdm(total=steps, unit="step", delay=2.0, disable=not progress or None, leave=False)
    with _interruptible(state), _quiet(exu), bar:
        model.clamp(state["grid"].offset[0])      # the t = 0 pose
        if case.start == "static":               # equilibrium there, at rest
            state["static"] = True                 # (its load steps are not the run's steps)
            _solve(exu.SolveStatic, model.mbs, ss, state)
            state["static"] = False
        if turning:                               # the frame's damping at t = 0 (none in the static solve)
            model.turn(state["grid"].e_x[0], state["grid"].omega[0])
        for h, t in segments:
            state["grid"], state["t"] = Grid(motion, t, turning), float(t[0])
            ti = ss.timeIntegration
            ti.startTime, ti.endTime, ti.numberOfSteps = float(t[0]), float(t[-1]), len(t) - 1
            _solve(lambda *a, **k: exu.SolveDynamic(*a, solverType=exu.DynamicSolverType.GeneralizedAlpha, **k),
                   model.mbs, ss, state)
        state["count"] = 0                      # the end is always kept
        record(float(case.t_end), float(state["grid"].s[-1]))
    t = np.array(times)
    kin = motion.evaluate(t)
    _, e_y, e_z = axes(kin.alpha, kin.theta)
    tip, mass = np.array(tips), np.array(masses)
    response = Response(t, np.sum(tip * e_y, 1), np.sum(tip * e_z, 1), np.sum(mass * e_y, 1),
                        np.sum(mass * e_z, 1), params=spec)
    check_model(spec, response)
    return response


def _solve(solver, mbs, ss, state):
    """Run an Exudyn solver; its failure raised as a NonFiniteError after the last step that
    ended, at ``state['t']`` (s)."""
    exu = exudyn()
    try:
        ok = solver(mbs, ss, updateInitialValues=True)
    except exu.SolverError as error:
        ok, why = False, str(error)
    else:
        why = "its Newton iteration did not converge"
    if state.get("interrupted"):               # Ctrl-C (:func:`_interruptible`)
        raise KeyboardInterrupt
    if not ok:
        t = state["t"]
        raise NonFiniteError(t, f"Exudyn's solver failed after t = {t:.6g} s ({why}): a smaller dt, or a motion "
                                "within the model's range")


# the record's resolution is Parameter | None to mypy; this solver's has one, an int
def solve(case: CaseLike, n_elements: int = EXUDYN.resolution.default,  # type: ignore[union-attr, assignment]
          dt: float = DEFAULT_DT, moving: str = "mass", rho_inf: float = 0.9,
          tolerance: float = EXUDYN.options[0].default, progress: bool = False, every: int = 1) -> Response:
    """Run a case in the geometrically exact multibody model (Exudyn, ``flexarm[exudyn]``).

    The arm is a chain of extensible ANCF cable elements (Euler-Bernoulli bending in both
    planes, exact kinematics, consistent mass) whose root node is held at the origin and whose
    root slope is prescribed as the arm's direction e_x(alpha(t), theta(t)). The moving mass is a
    point mass tied by a spherical joint to the material point at s(t) (the joint of the element
    holding s is active; the point moves along it step by step); a moving load is its weight
    applied there. Time stepping is Exudyn's generalized-alpha with index-3 constraints, fixed
    steps ending exactly at the motion's breaks; a rate step (cases 1-4 unramped) is a kink of
    the prescribed root slope, which the implicit steps take as it comes. The start ``static``
    solves the equilibrium at the t = 0 pose first (Exudyn's static solver). The arm's own
    properties (docs/theory.md section 9) are all modelled: the root at the hub radius, a tip
    body on the tip node, the cable's Kelvin-Voigt damping and the viscous drag relative to the
    turning frame (:func:`flexarm.multibody.model.build`); the cable always stretches.

    Parameters
    ----------
    case : str, path or Case
        The arm must have I_y = I_z (the cable has one bending stiffness).
    n_elements : int
        ANCF cable elements, 1 to 128 (:data:`flexarm.arm.spec.MAX_CABLES`).
    dt : float
        The largest time step (s).
    moving : {'mass', 'load'}
    rho_inf : float
        Generalized-alpha's spectral radius at infinite frequency, 0 to 1.
    tolerance : float
        Newton's relative tolerance on the increment.
    progress, every
        As :func:`flexarm.fem.solve`.

    Returns
    -------
    Response
        Tip and under-the-mass deflections (m) in the frame turning with the root (the global
        positions projected on e_y(t) and e_z(t)) against t (s); ``params`` is the RunSpec.
    """
    spec = RunSpec(case, EXUDYN.name, n_elements=n_elements, dt=dt, integrator="generalized-alpha", rho_inf=rho_inf,
                   moving=moving, tolerance=tolerance)
    return run(spec, progress, every)
