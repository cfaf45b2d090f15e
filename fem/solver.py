"""fem.solve, fem.frequencies and fem.modes: the Hermite-beam discretization run on a case."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..arm.errors import ParameterError, checked
from ..arm.response import Snapshots
from ..arm.run import run as run_system
from ..arm.solvers import FEM
from ..arm.spec import DEFAULT_DT, RunSpec
from ..timestep.driver import times
from ..timestep.frozen import Modes
from .system import FemSystem

if TYPE_CHECKING:
    from ..arm.cases import CaseLike
    from ..arm.formulation import Formulation
    from ..arm.response import Response


def system(spec: RunSpec) -> FemSystem:
    """The :class:`FemSystem` of a fem RunSpec."""
    return FemSystem(spec.case, spec.n_elements, spec.formulation, spec.moving, spec.grading, order=spec.order,
                     axial_inertia=spec.axial_inertia, fixed_point=spec.fixed_point)


class FieldRecorder:
    """An observer that also keeps the displacements at given times of the run's grid.

    ``recorder(t, left, X)`` is the system's own observation; the displacements X at the
    times in ``wanted`` (exact grid times, :func:`flexarm.timestep.driver.times`) are kept
    in ``t`` and ``X`` (lists of arrays).
    """

    def __init__(self, system, wanted):
        self.system, self.wanted, self.t, self.X = system, wanted, [], []

    def __call__(self, t, left, X):
        keep = np.isin(t, self.wanted)
        self.t.append(t[keep])
        self.X.append(X[keep])
        return self.system.observe(t, left, X)

    def snapshots(self):
        """The kept states as :class:`~flexarm.arm.Snapshots` of the deflected arm at the nodes (its
        stretch too, for an extensible arm)."""
        t, X = np.concatenate(self.t), np.concatenate(self.X)
        v, w = self.system.field(X)
        kin = self.system.case.motion.evaluate(t)
        stretch = self.system.stretch
        return Snapshots(t, self.system.mesh.nodes.copy(), v, w, kin.alpha, kin.theta,
                         None if stretch is None else stretch.field(X), self.system.case.arm.hub_radius)


def snapshot_times(system, dt, interval):
    """The first time of the run's grid at or after each multiple of ``interval`` (s): (k,)."""
    t = times(system.case.t_end, dt, system.breaks, system.min_steps)
    k = np.floor(t / interval + 1e-9).astype(int)
    return t[k > np.concatenate([[-1], k[:-1]])]


def run(spec: RunSpec, snapshots: float | None = None, kernel: str = "auto", progress: bool = False,
        every: int = 1) -> Response:
    """Run a fem :class:`~flexarm.arm.RunSpec`; with ``snapshots`` (s), keep the deflected arm
    every this many seconds (``Response.snapshots``)."""
    if spec.n_elements is None or spec.grading is None or spec.order is None:   # another solver's fields
        raise ParameterError("spec.solver", spec.solver, f"{FEM.name} (run it with flexarm.run)")
    if snapshots is not None:
        if every != 1:
            raise ParameterError("every", every, "1 with snapshots (they are picked from every step)")
        snapshots = checked("snapshots", snapshots, lambda v: spec.dt <= v <= spec.case.t_end,
                            f"an output interval from dt = {spec.dt:g} s to t_end = {spec.case.t_end:g} s")
    fem_system = system(spec)
    if snapshots is None:
        return run_system(spec, fem_system, kernel=kernel, progress=progress, every=every)
    recorder = FieldRecorder(fem_system, snapshot_times(fem_system, spec.dt, snapshots))
    response = run_system(spec, fem_system, observe=recorder, kernel=kernel, progress=progress)
    return replace(response, snapshots=recorder.snapshots())


# the records' resolutions are Parameter | None to mypy; these solvers' have one, an int
def solve(case: CaseLike, n_elements: int = FEM.resolution.default,  # type: ignore[union-attr, assignment]
          dt: float = DEFAULT_DT, formulation: str | Formulation = "consistent", integrator: str = "newmark",
          moving: str = "mass", rho_inf: float | None = None, grading: float = 1.0, snapshots: float | None = None,
          kernel: str = "auto", progress: bool = False, every: int = 1, order: int = 1,
          axial_inertia: bool | None = None, fixed_point: bool | None = None) -> Response:
    """Run the Hermite-beam FEM on a case.

    Parameters
    ----------
    case : str, path or Case
        A registered case, a TOML case file or a Case (:func:`flexarm.arm.cases.get`).
    n_elements : int
        Hermite elements on [0, L], 1 to 512 (:data:`flexarm.arm.spec.MAX_ELEMENTS`).
    grading : float
        Last/first element length, 1e-3 to 1e3 (1: uniform; > 1 refines towards the root).
    snapshots : float, optional
        Keep the deflected arm every this many seconds (``Response.snapshots``).
    dt, formulation, integrator, moving, rho_inf, kernel, progress, every
        As :func:`flexarm.modal.solve` (``every`` > 1 not with snapshots). Central difference is allowed, with a stability
        limit that shrinks like the element size squared.
    order : {1, 2, 3}
        The order in the deflections (docs/theory.md section 8): 1, the linear equations; 2 adds
        the axial force of the first-order accelerations (P) and the rotating frame's effects of
        the foreshortening (Y); 3 also the stiffening of the sagged arm (C1-C3; I_y = I_z only).
        Orders 2 and 3 need the consistent formulation and newmark or generalized-alpha, and run
        the direct kernel (their force is evaluated step by step, :mod:`flexarm.fem.higher_order`).
    axial_inertia : bool, optional
        Term A: the mass's axial inertia m s'' compresses [0, s]. Default: on at order >= 2.
    fixed_point : bool
        At order >= 2, iterate each step on the terms beyond first order instead of evaluating
        them once at the step's predictor. The lagged third order has a stability limit that
        the fixed point has not: about dt < sqrt(2/e) / omega_max, e the largest slope squared
        (docs/fem.md); e.g. dt < 2e-4 s at 32 elements and 5e-5 s at 64 on case 5. Default False,
        but True at order 2 with structural damping, where False is refused
        (:func:`flexarm.arm.terms.default_fixed_point`).

    Returns
    -------
    Response
        Tip and under-the-mass deflections (m) against t (s); ``params`` is the RunSpec.
    """
    spec = RunSpec(case, FEM.name, n_elements=n_elements, grading=grading, dt=dt, formulation=formulation,
                   integrator=integrator, rho_inf=rho_inf, moving=moving, order=order, axial_inertia=axial_inertia,
                   fixed_point=fixed_point)
    return run(spec, snapshots, kernel, progress, every)


def frequencies(case: CaseLike, t: float, n_elements: int = FEM.resolution.default,  # type: ignore[union-attr, assignment]
                formulation: str | Formulation = "consistent", moving: str = "mass") -> NDArray[np.float64]:
    """Frozen-time frequencies of the FEM system: the damped frequencies ``|Im l|``.

    The coefficients are frozen at t (the limit from after t at a break) and the quadratic
    eigenproblem ``(M l^2 + C l + K) x = 0`` is solved, gyroscopic terms included, with the case's
    arm and its own properties (docs/theory.md section 9: hub radius, tip body, the stretch and,
    in C, damping). Undamped and with the mass at rest on the arm (s' = 0) they are the natural
    frequencies ``|l|``; with the mass moving its frozen C is not skew and they differ a little
    (docs/theory.md 9.6); with damping they are ``omega sqrt(1 - zeta^2)``. :func:`modes` gives
    the natural frequencies and damping ratios.

    Parameters
    ----------
    case : str, path or Case
    t : float
        The time (s), 0 <= t <= t_end.
    n_elements : int
        Hermite elements, 1 to 512 (a dense eigenproblem of 4 n_elements unknowns).
    formulation, moving
        As :func:`flexarm.modal.solve`.

    Returns
    -------
    ndarray, shape (4 n_elements,), or (6 n_elements,) for an extensible arm (its axial modes too)
        One damped frequency (rad/s) per mode, ascending; 0 marks a non-oscillating mode.
    """
    return frequencies_of(RunSpec(case, FEM.name, n_elements=n_elements, formulation=formulation, moving=moving), t)


def frequencies_of(spec, t):
    """The frozen-time damped frequencies of a fem RunSpec's system at t (s), as
    :func:`frequencies`: ndarray (4 n_elements,; 6 n_elements extensible), rad/s, ascending (the
    record's ``frequencies``)."""
    return system(spec).frequencies(t)


def modes(case: CaseLike, t: float, n_elements: int = FEM.resolution.default,  # type: ignore[union-attr, assignment]
          formulation: str | Formulation = "consistent", moving: str = "mass") -> Modes:
    """Frozen-time modes of the FEM system: natural frequencies, damping ratios and damped
    frequencies (docs/theory.md 9.6, :func:`flexarm.timestep.frozen.modes`).

    Parameters
    ----------
    case : str, path or Case
    t : float
        The time (s), 0 <= t <= t_end (the limit from after t at a break).
    n_elements : int
        Hermite elements, 1 to 512 (a dense eigenproblem of 4 n_elements unknowns, with its
        eigenvectors).
    formulation, moving
        As :func:`flexarm.modal.solve`.

    Returns
    -------
    Modes
        ``omega`` (rad/s, ``|l|``), ``zeta`` (``-Re(l) / |l|``) and ``omega_d`` (rad/s,
        ``|Im l|``, 0 for an overdamped mode), each of shape (4 n_elements,) (6 n_elements for an
        extensible arm), ascending in ``omega``. An arm's own damping ratios are read with the mass at rest on it (s' = 0).
    """
    return modes_of(RunSpec(case, FEM.name, n_elements=n_elements, formulation=formulation, moving=moving), t)


def modes_of(spec: RunSpec, t: float) -> Modes:
    """The frozen-time modes of a fem RunSpec's system at t (s), as :func:`modes`."""
    return system(spec).modes(t)
