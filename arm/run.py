"""Run a discretized case into a Response: what every solver's ``solve`` shares."""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from .progress import tqdm

from ..timestep.driver import KERNELS, count_steps, integrate
from ..timestep.frozen import check_central_difference
from . import solvers
from .errors import ModelWarning, ParameterError, integer_in
from .response import Response

if TYPE_CHECKING:
    from ..timestep.schemes import Scheme
    from .properties import Arm
    from .spec import RunSpec
    from .system import ArmSystem

#: Bytes of memory per kept step of a run: the time and four observations, three copies of each
#: while the chunks are joined; and per step of the grid, its time and flag (built up front). A
#: run is refused if it needs more than half the machine's memory.
BYTES_PER_STEP, BYTES_PER_GRID_STEP = 3 * 8 * 5, 16
#: The model is small-deflection: a tip deflection past this fraction of L is warned about. The
#: paper's own cases reach 7-12 % of L with it and its validation case (Yau-Fung) 18 %, so the
#: line sits just above what the paper itself computes with this model.
SMALL_DEFLECTION = 0.2
#: Fewer steps than this per period of the arm's lowest mode are warned about.
STEPS_PER_PERIOD = 10
#: The stretch is linear elasticity at small strain (docs/theory.md 9.7): an extensible arm whose
#: root strain Fx(0)/EA passes this is warned about. The paper's arm at alpha' = 0.4 pi has 1.2e-7;
#: the published spinning-beam benchmarks (slenderness 70, mu = 50) reach 0.26, a test of the
#: equations rather than an arm.
SMALL_STRETCH = 1e-2


def _memory() -> int:
    """The machine's physical memory (bytes)."""
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def check_cost(spec: RunSpec, system: Any, every: int = 1) -> int:
    """Refuse, before any work, a run whose output (every ``every``-th step) cannot fit in memory;
    return its step count. ``system``: anything with the grid's ``breaks`` and ``min_steps``
    (an ArmSystem, say)."""
    steps = count_steps(spec.case.t_end, spec.dt, system.breaks, system.min_steps)
    need, have = steps / every * BYTES_PER_STEP + steps * BYTES_PER_GRID_STEP, _memory()
    if need > 0.5 * have:
        raise ParameterError("dt", spec.dt, f"a step that gives a run that fits in memory: t_end = "
                             f"{spec.case.t_end:g} s takes {steps:.3g} steps, which with their output need "
                             f"{need / 2**30:.3g} GiB, more than half of this machine's {have / 2**30:.3g} GiB "
                             "(a larger dt, a shorter run, or keeping every k-th step, every=k or --out-every k)")
    return int(steps)


def lowest_period(arm: Arm) -> float:
    """An estimate of the period (s) of the arm's lowest bending mode, not rotating: Rayleigh's
    quotient of a cantilever with the mass at the tip (the lowest place for it), the softer
    plane, ``omega^2 = 3 EI / (L^3 (m + 0.236 rho A L))``."""
    EI = min(arm.EI_y, arm.EI_z)
    return 2 * math.pi / math.sqrt(3 * EI / (arm.L**3 * (arm.m + 0.236 * arm.rho_A * arm.L)))


def root_strain(spec: RunSpec, t: np.ndarray) -> np.ndarray:
    """The axial strain at the root, Fx(0)/EA, at times t (nt,) from both sides: (2, nt).

    Fx(0) is the rigid-arm tension of docs/theory.md 9.2 at x = 0 (tension positive): the beam's,
    the moving mass's (its weight alone for a moving load) and the tip body's centripetal pull less
    their weight along the arm, with the kinematics' centripetal factor."""
    arm, case = spec.case.arm, spec.case
    m_i = arm.m if spec.moving == "mass" else 0.0
    g_b = arm.g if case.beam_weight else 0.0
    out = []
    for left in (False, True):
        kin = case.motion.evaluate(t, np.full(t.shape, left))
        S = np.sin(kin.theta)
        Wa2 = kin.dtheta**2 + kin.dalpha**2 * np.cos(kin.theta) ** 2
        r, L = arm.hub_radius, arm.L
        Fx0 = (arm.rho_A * (Wa2 * (r * L + L * L / 2) - g_b * S * L) + m_i * Wa2 * (r + kin.s) - arm.m * arm.g * S
               + arm.tip_mass * (Wa2 * (r + L) - arm.g * S))
        out.append(Fx0 / arm.EA)
    return np.array(out)


def check_model(spec: RunSpec, response: Response) -> None:
    """Warn (:class:`ModelWarning`) when a run is outside the model (a small-deflection
    solver's deflection past :data:`SMALL_DEFLECTION` of L, its record's ``small_deflection``;
    such a solver's extensible arm strained past :data:`SMALL_STRETCH` at the root) or
    under-resolved in time."""
    arm, period = spec.case.arm, lowest_period(spec.case.arm)
    if spec.dt > period / STEPS_PER_PERIOD:
        warnings.warn(f"dt = {spec.dt:g} s is more than 1/{STEPS_PER_PERIOD} of the period of the arm's lowest "
                      f"mode (about {period:.3g} s): the response is not resolved in time", ModelWarning, stacklevel=3)
    tip = float(np.max(np.hypot(response.tip_v, response.tip_w)))
    if tip > SMALL_DEFLECTION * arm.L and solvers.get(spec.solver).small_deflection:
        warnings.warn(f"the tip deflects by {tip:.3g} m, {100 * tip / arm.L:.3g} % of the arm's length: past "
                      f"{100 * SMALL_DEFLECTION:g} % the small-deflection model does not describe it", ModelWarning,
                      stacklevel=3)
    if arm.extensible and solvers.get(spec.solver).small_deflection:
        strain = np.abs(root_strain(spec, np.asarray(response.t, float)))
        i = np.unravel_index(np.argmax(strain), strain.shape)
        if strain[i] > SMALL_STRETCH:
            warnings.warn(f"the root's axial strain Fx(0)/EA reaches {strain[i]:.3g} (t = {response.t[i[1]]:.4g} s): "
                          f"past {SMALL_STRETCH:g} the linear stretch does not describe it", ModelWarning, stacklevel=3)


def run(spec: RunSpec, system: ArmSystem, scheme: Scheme | None = None, observe: Callable[..., Any] | None = None,
        kernel: str = "auto", progress: bool = False, every: int = 1) -> Response:
    """Integrate a discretized case and return its Response.

    Parameters
    ----------
    spec : RunSpec
        The run; it becomes ``Response.params``.
    system : ArmSystem
        ``spec.case`` discretized as the spec says.
    scheme : Scheme, optional
        Default: ``spec.scheme()``; another (a variant of the spec's integrator) is not recorded
        in ``params``. An explicit scheme's time step is checked first against the system's
        stability limit (before any work).
    observe : callable, optional
        What to keep of each step (:func:`flexarm.timestep.driver.integrate`); default the
        system's own, the tip and under-the-mass deflections.
    kernel : {'auto', 'compiled', 'transition', 'direct'}
        As :func:`flexarm.timestep.driver.integrate`.
    progress : bool
        Show a progress bar (tqdm, on stderr) once the run has taken 2 s.
    every : int
        Keep every ``every``-th step in the Response (and t = 0 and the end): its memory shrinks
        by that factor, the steps and their numbers do not change.

    Returns
    -------
    Response
    """
    if kernel not in ("auto",) + KERNELS:
        raise ParameterError("kernel", kernel, "auto, " + ", ".join(KERNELS))
    every = integer_in("every", every, 1, 10**12)
    scheme = spec.scheme() if scheme is None else scheme
    steps = check_cost(spec, system, every)
    if scheme.explicit:
        check_central_difference(spec.dt, system.highest_frequency(spec.dt), system.resolution, system.limit_scaling)
    x0, v0 = system.initial_state()
    with tqdm(total=steps, unit="step", delay=2.0, disable=not progress or None, leave=False) as bar:
        t, Y = integrate(system, spec.case.t_end, spec.dt, x0, v0, scheme, observe or system.observe, kernel,
                         bar.update, every)
    tip_v, tip_w, mass_v, mass_w = Y.T
    response = Response(t, tip_v, tip_w, mass_v, mass_w, params=spec)
    check_model(spec, response)
    return response
