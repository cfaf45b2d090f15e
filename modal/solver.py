"""modal.solve, modal.frequencies and modal.modes: the assumed-mode method run on a case."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..arm.errors import ParameterError
from ..arm.run import run as run_system
from ..arm.solvers import MODAL
from ..arm.spec import DEFAULT_DT, RunSpec
from ..timestep.frozen import Modes
from .system import ModalSystem

if TYPE_CHECKING:
    from ..arm.cases import CaseLike
    from ..arm.formulation import Formulation
    from ..arm.response import Response


def system(spec: RunSpec) -> ModalSystem:
    """The :class:`ModalSystem` of a modal RunSpec."""
    return ModalSystem(spec.case, spec.n_modes, spec.formulation, spec.moving, order=spec.order,
                       axial_inertia=spec.axial_inertia, fixed_point=spec.fixed_point)


def run(spec: RunSpec, kernel: str = "auto", progress: bool = False, every: int = 1) -> Response:
    """Run a modal :class:`~flexarm.arm.RunSpec`; returns its Response (``progress``: a progress
    bar on stderr for a run that takes more than 2 s)."""
    if spec.n_modes is None or spec.order is None:          # a spec of another solver's fields
        raise ParameterError("spec.solver", spec.solver, f"{MODAL.name} (run it with flexarm.run)")
    return run_system(spec, system(spec), kernel=kernel, progress=progress, every=every)


# the records' resolutions are Parameter | None to mypy; these solvers' have one, an int
def solve(case: CaseLike, n_modes: int = MODAL.resolution.default,  # type: ignore[union-attr, assignment]
          dt: float = DEFAULT_DT, formulation: str | Formulation = "consistent", integrator: str = "newmark",
          moving: str = "mass", rho_inf: float | None = None, kernel: str = "auto", progress: bool = False,
          every: int = 1, order: int = 1, axial_inertia: bool | None = None, fixed_point: bool | None = None) -> Response:
    """Run the assumed-mode method (paper Eqs. 23-24) on a case.

    Parameters
    ----------
    case : str, path or Case
        A registered case, a TOML case file or a Case (:func:`flexarm.arm.cases.get`).
    n_modes : int
        Cantilever modes per direction, 1 to 40.
    dt : float
        The largest time step (s); steps end exactly at the motion's breaks.
    formulation : str or Formulation
        ``paper``, ``consistent`` or a mix (:meth:`flexarm.arm.Formulation.parse`).
    integrator : {'newmark', 'generalized-alpha', 'central-difference'}
        Central difference is the paper's scheme; it is refused past its stability limit.
    moving : {'mass', 'load'}
    rho_inf : float, optional
        Generalized-alpha's rho_inf in [0, 1] (default 0.9); only with that integrator.
    kernel : {'auto', 'compiled', 'transition', 'direct'}
        How the driver steps (:func:`flexarm.timestep.integrate`; the numbers agree to round-off).
    progress : bool
        Show a progress bar (stderr) once the run has taken 2 s.
    every : int
        Keep every ``every``-th step in the Response (memory shrinks by that factor).
    order : {1, 2, 3}
        The order in the deflections kept in the equations (docs/theory.md section 8): 1, the
        linear equations of section 3; 2 adds the axial force of the first-order accelerations
        (P) and the rotating frame's effects of the foreshortening (Y); 3 also the stiffening of
        the sagged arm (C1-C3) and starts from the static sag of those equations. Orders 2 and
        3 need the consistent formulation and newmark or generalized-alpha (the new terms are
        evaluated each step at the predictor, :mod:`flexarm.modal.higher_order`, so the run
        takes the direct kernel); 3 needs I_y = I_z.
    axial_inertia : bool, optional
        Term A: the moving mass's axial inertia m s'' compresses [0, s]. Default: on at
        order >= 2, off at 1.
    fixed_point : bool
        At order >= 2, iterate each step on the new terms to convergence instead of evaluating
        them once at the predictor (about twice the cost; the lag's error is far below the
        model's, docs/theory.md 8.5). Default False, but True at order 2 with structural damping,
        where False is refused (:func:`flexarm.arm.terms.default_fixed_point`).

    Returns
    -------
    Response
        Tip and under-the-mass deflections (m) against t (s); ``params`` is the RunSpec.

    Examples
    --------
    >>> from flexarm import modal
    >>> r = modal.solve("case5", n_modes=3, dt=1e-2)
    >>> r.t.shape, r.params.solver, r.params.n_modes
    ((1201,), 'modal', 3)
    >>> bool(abs(r.tip_w).max() < 0.1)          # metres, on a 2 m arm
    True
    >>> r2 = modal.solve("case5", n_modes=3, dt=1e-2, order=2)
    >>> r2.params.order, r2.params.axial_inertia
    (2, True)
    """
    spec = RunSpec(case, MODAL.name, n_modes=n_modes, dt=dt, formulation=formulation, integrator=integrator,
                   rho_inf=rho_inf, moving=moving, order=order, axial_inertia=axial_inertia,
                   fixed_point=fixed_point)
    return run(spec, kernel, progress, every)


def frequencies(case: CaseLike, t: float, n_modes: int = MODAL.resolution.default,  # type: ignore[union-attr, assignment]
                formulation: str | Formulation = "consistent", moving: str = "mass") -> NDArray[np.float64]:
    """Frozen-time frequencies of the assumed-mode system: the damped frequencies ``|Im l|``.

    The coefficients are frozen at t (the limit from after t at a break) and the quadratic
    eigenproblem ``(M l^2 + C l + K) x = 0`` is solved, gyroscopic terms included. Undamped and
    with the mass at rest on the arm (s' = 0) they are the natural frequencies ``|l|``; with the
    mass moving its frozen C is not skew and they differ a little (docs/theory.md 9.6); with
    damping they are ``omega sqrt(1 - zeta^2)``. :func:`modes` gives the natural frequencies and
    damping ratios.

    Parameters
    ----------
    case : str, path or Case
    t : float
        The time (s), 0 <= t <= t_end.
    n_modes : int
        Modes per direction, 1 to 40.
    formulation, moving
        As :func:`solve`.

    Returns
    -------
    ndarray, shape (2 n_modes,), or (3 n_modes,) for an extensible arm (its axial modes too)
        One damped frequency (rad/s) per mode of the coupled v-w system, ascending; 0 marks a
        non-oscillating mode.
    """
    return frequencies_of(RunSpec(case, MODAL.name, n_modes=n_modes, formulation=formulation, moving=moving), t)


def frequencies_of(spec, t):
    """The frozen-time damped frequencies of a modal RunSpec's system at t (s), as
    :func:`frequencies`: ndarray (2 n_modes,; 3 n_modes extensible), rad/s, ascending (the
    record's ``frequencies``)."""
    return system(spec).frequencies(t)


def modes(case: CaseLike, t: float, n_modes: int = MODAL.resolution.default,  # type: ignore[union-attr, assignment]
          formulation: str | Formulation = "consistent", moving: str = "mass") -> Modes:
    """Frozen-time modes of the assumed-mode system: natural frequencies, damping ratios and
    damped frequencies (docs/theory.md 9.6, :func:`flexarm.timestep.frozen.modes`).

    Parameters
    ----------
    case : str, path or Case
    t : float
        The time (s), 0 <= t <= t_end (the limit from after t at a break).
    n_modes : int
        Modes per direction, 1 to 40.
    formulation, moving
        As :func:`solve`.

    Returns
    -------
    Modes
        ``omega`` (rad/s, ``|l|``), ``zeta`` (``-Re(l) / |l|``) and ``omega_d`` (rad/s,
        ``|Im l|``, 0 for an overdamped mode), each of shape (2 n_modes,) (3 n_modes for an
        extensible arm), ascending in ``omega``.
        An arm's own damping ratios are read with the mass at rest on it (s' = 0): its drive
        makes the frozen ``zeta`` of a moving mass's case slightly negative or positive.

    Examples
    --------
    >>> from flexarm import modal
    >>> m = modal.modes("case5", 0.0, n_modes=3)
    >>> m.omega.shape, bool(abs(m.zeta).max() < 1e-6)
    ((6,), True)
    """
    return modes_of(RunSpec(case, MODAL.name, n_modes=n_modes, formulation=formulation, moving=moving), t)


def modes_of(spec: RunSpec, t: float) -> Modes:
    """The frozen-time modes of a modal RunSpec's system at t (s), as :func:`modes`."""
    return system(spec).modes(t)
