"""The run specification: everything that determines a run's numbers, built and checked before
the run, recorded with its Response, and enough to recompute it."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

from ..timestep.schemes import generalized_alpha, get as get_scheme
from . import cases, solvers
from .cases import Case, CaseLike
from .errors import ParameterError, checked, one_of
from .formulation import Formulation
from .properties import EXTENSIONS
from .solvers import MAX_CABLES, MAX_ELEMENTS, MAX_MODES
from .system import MOVING
from .terms import check_order, default_fixed_point

__all__ = ["RunSpec", "DEFAULT_DT", "MAX_MODES", "MAX_ELEMENTS", "MAX_CABLES", "resolution", "option"]

if TYPE_CHECKING:
    from ..timestep.schemes import Scheme

#: The default largest time step (s) and modal resolution. Measured on every registered case
#: (consistent formulation, Newmark, against a Richardson extrapolation of 20 modes at dt =
#: 2.5e-4 and 1.25e-4): 8 modes at this dt are within 0.48 % of the converged tip deflection
#: (case 3; the others 0.0025-0.32 %), 32 elements within 0.41 %. The former defaults, 5 modes
#: and dt = 1e-3 s, were 1.5-6.2 % off: each rate step's impulse and the straight start's
#: weight release excite every mode, and Newmark's phase error of the second mode (about
#: 160 rad/s) accumulates over the 10-12 s of a run.
DEFAULT_DT = 1.25e-4
#: flexarm's own solvers' resolutions as (name, default, high, why), read from their records
#: (:mod:`flexarm.arm.solvers`, which has every solver's whole record).
SOLVERS = {s.name: (s.resolution.name, s.resolution.default, s.resolution.high, s.resolution.why)
           for s in solvers.BUILTIN if s.resolution is not None}


def resolution(solver: str, value: object) -> int:
    """``value`` checked as the solver's resolution (n_modes or n_elements): the int, or ParameterError."""
    return solvers.get(solver).resolution.check(value)


def option(solver: str, name: str, value: object) -> float:
    """``value`` checked as the solver's option ``name`` (its record's options): the float, or
    ParameterError."""
    return next(p for p in solvers.get(solver).options if p.name == name).check(value)


@dataclass(frozen=True)
class RunSpec:
    """One run, fully specified; checked when built (a :class:`ParameterError` names what is wrong).

    Parameters
    ----------
    case : str, path or Case
        A registered case, a TOML case file or a Case (:func:`flexarm.arm.cases.get`); its
        options (ramp, start, beam_weight) are the case's.
    solver : {'modal', 'fem', 'exudyn'} or another registered solver's name
        Its record (:func:`flexarm.arm.solvers.get`) says which of the fields below it takes
        and which values: 'exudyn' is the geometrically exact multibody model
        (:mod:`flexarm.multibody`, the ``flexarm[exudyn]`` extra): consistent formulation and
        generalized-alpha only.
    n_modes : int, optional
        Modes per direction, 1 to :data:`MAX_MODES` (modal only; default 8).
    n_elements : int, optional
        Elements: Hermite, 1 to :data:`MAX_ELEMENTS` (fem; default 32), or ANCF cables, 1 to
        :data:`MAX_CABLES` (exudyn; default 16).
    grading : float, optional
        Last/first element length (fem only; default 1, uniform).
    tolerance : float, optional
        Newton's relative tolerance (exudyn only; default 1e-10).
    dt : float
        The largest time step (s), 0 < dt <= t_end; steps end exactly at the motion's breaks.
    formulation : str or Formulation
        See :meth:`Formulation.parse`.
    integrator : {'central-difference', 'newmark', 'generalized-alpha'}, optional
        Default newmark (exudyn: generalized-alpha).
    rho_inf : float, optional
        Generalized-alpha's spectral radius at infinite frequency, in [0, 1] (default 0.9);
        only with that integrator.
    moving : {'mass', 'load'}
    order : {1, 2, 3}, optional
        The order in the deflections (modal and fem; default 1, the linear equations): 2 adds the
        axial force of the first-order accelerations and the rotating frame's effects of the
        foreshortening, 3 the stiffening of the sagged arm (docs/theory.md section 8). Orders 2
        and 3 need the consistent formulation and newmark or generalized-alpha; 3 also I_y = I_z.
    axial_inertia : bool, optional
        The moving mass's axial inertia compresses [0, s] (term A; modal and fem). Default: on
        at order >= 2, off at 1.
    fixed_point : bool, optional
        At order >= 2, iterate each step on the terms beyond first order instead of evaluating
        them once at the predictor (modal and fem; default False, but True at order 2 with
        structural damping, where False is refused: :func:`~flexarm.arm.terms.default_fixed_point`).

    Examples
    --------
    >>> spec = RunSpec("case3", "fem", dt=1e-4)
    >>> spec.n_elements, spec.resolution, str(spec.formulation)
    (32, 32, 'consistent')
    >>> RunSpec.from_dict(spec.to_dict()) == spec
    True
    """

    # The fields hold the checked values (a Case, a Formulation); the constructor takes what
    # __post_init__ resolves, which the __init__ below declares to type checkers. Its parameters
    # are the fields, in order, with their defaults (tests/test_typing.py holds them to that).
    case: Case
    solver: str = solvers.DEFAULT
    n_modes: int | None = None
    n_elements: int | None = None
    grading: float | None = None
    tolerance: float | None = None
    dt: float = DEFAULT_DT
    formulation: Formulation = Formulation()
    integrator: str | None = None
    rho_inf: float | None = None
    moving: str = "mass"
    order: int | None = None
    axial_inertia: bool | None = None
    fixed_point: bool | None = None

    if TYPE_CHECKING:
        def __init__(self, case: CaseLike, solver: str = solvers.DEFAULT, n_modes: int | None = None,
                     n_elements: int | None = None, grading: float | None = None, tolerance: float | None = None,
                     dt: float = DEFAULT_DT, formulation: str | Formulation = Formulation(),
                     integrator: str | None = None, rho_inf: float | None = None, moving: str = "mass",
                     order: int | None = None, axial_inertia: bool | None = None,
                     fixed_point: bool | None = None) -> None: ...

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)
        set_("case", cases.get(self.case))
        solver = solvers.get(self.solver)
        for p in solver.parameters:
            self._own(p.name, p.default, p.check)
        own = {p.name for p in solver.parameters}
        for name in solvers.FIELDS:                         # the other solvers' own fields stay unset
            if name not in own and getattr(self, name) is not None:
                other = solvers.owner(name)
                raise ParameterError(name, getattr(self, name), f"unset with solver {self.solver}"
                                     + (f" (a {other.name} option)" if other is not None else ""))
        t_end = self.case.t_end
        set_("dt", checked("dt", self.dt, lambda v: 0.0 < v <= t_end, f"0 < dt <= t_end = {t_end:g} s"))
        set_("formulation", Formulation.parse(self.formulation))
        set_("integrator", solver.integrators[0] if self.integrator is None else self.integrator)
        one_of("integrator", self.integrator, solver.integrators)
        if solver.formulations is not None and self.formulation not in map(Formulation.parse, solver.formulations):
            raise ParameterError("formulation", str(self.formulation), f"{' or '.join(solver.formulations)} with "
                                 f"solver {self.solver} ({solver.formulations_why})")
        arm = self.case.arm
        if solver.one_stiffness and arm.EI_y != arm.EI_z:
            raise ParameterError("case.arm", f"I_y = {arm.I_y:g}, I_z = {arm.I_z:g}", f"I_y = I_z with solver "
                                 f"{self.solver} ({solver.one_stiffness})")
        missing = [k for k in arm.extensions if k not in solver.arm_properties]
        if missing:
            k = missing[0]
            raise ParameterError(f"case.arm.{k}", getattr(arm, k), f"{EXTENSIONS[k]} with solver {self.solver} (it "
                                 "models " + (", ".join(solver.arm_properties) or "none of the arm's own properties")
                                 + ")")
        if self.integrator == "generalized-alpha":        # checked by the scheme itself
            set_("rho_inf", generalized_alpha(0.9 if self.rho_inf is None else self.rho_inf).rho_inf)
        elif self.rho_inf is not None:
            raise ParameterError("rho_inf", self.rho_inf, "unset unless integrator is generalized-alpha")
        one_of("moving", self.moving, MOVING)
        if self.moving not in solver.movings:
            raise ParameterError("moving", self.moving, f"{' or '.join(solver.movings)} with solver {self.solver}")
        self._order(solver)

    def _order(self, solver):
        """The order and its options: checked and resolved, or unset (a solver without orders:
        the exact model has every order in it)."""
        set_ = lambda name, value: object.__setattr__(self, name, value)
        unsupported = ("order",) + solvers.ORDER_OPTIONS if not solver.orders else \
            tuple(n for n in solvers.ORDER_OPTIONS if n not in solver.order_options)
        for name in unsupported:
            if getattr(self, name) is not None:
                raise ParameterError(name, getattr(self, name), f"unset with solver {self.solver}"
                                     + (f" ({solver.orders_why})" if solver.orders_why else ""))
        if not solver.orders:
            return
        set_("order", check_order(solver.orders[0] if self.order is None else self.order, self.formulation,
                                  self.case.arm))
        if self.order not in solver.orders:
            raise ParameterError("order", self.order, f"one of {', '.join(map(str, solver.orders))} with solver "
                                 f"{self.solver}" + (f" ({solver.orders_why})" if solver.orders_why else ""))
        for name, default in (("axial_inertia", self.order >= 2),
                              ("fixed_point", default_fixed_point(self.order, self.case.arm))):
            if name not in solver.order_options:
                continue
            value = default if getattr(self, name) is None else getattr(self, name)
            if not isinstance(value, bool):
                raise ParameterError(name, value, "True or False")
            set_(name, value)
        check_order(self.order, self.formulation, self.case.arm, self.integrator, self.fixed_point)

    def _own(self, name, default, check):
        """Field ``name``, an option of this solver: checked, or its default."""
        value = getattr(self, name)
        object.__setattr__(self, name, check(default if value is None else value))

    def __repr__(self) -> str:
        data = self.to_dict()
        if isinstance(data["case"], dict):          # defined in full: show its name only
            data["case"] = f"<{self.case.name}>"
        return f"RunSpec({', '.join(f'{k}={v!r}' for k, v in data.items())})"

    @property
    def resolution(self) -> int | None:
        """The solver's resolution (its record's: n_modes for modal, n_elements for fem and
        exudyn), or None for a solver without one."""
        resolution = solvers.get(self.solver).resolution
        return None if resolution is None else getattr(self, resolution.name)

    def scheme(self) -> Scheme:
        """The integrator as a :class:`~flexarm.timestep.schemes.Scheme`."""
        return get_scheme(self.integrator, self.rho_inf)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready data, the case's included (:func:`flexarm.arm.cases.to_dict`); only the
        solver's own options appear."""
        out = cases.to_dict(self.case)
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name != "case" and value is not None:
                out[f.name] = str(value) if f.name == "formulation" else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The RunSpec of :meth:`to_dict`'s data."""
        data = dict(data)
        if "case" not in data:
            raise ParameterError("run specification", sorted(data), "a mapping with a 'case' key")
        known = {f.name for f in fields(cls)} | {"ramp", "start", "beam_weight"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError("run specification key", unknown[0], "one of " + ", ".join(sorted(known)))
        case = cases.from_dict(data)
        for key in ("ramp", "start", "beam_weight"):
            data.pop(key, None)
        data["case"] = case
        return cls(**data)
