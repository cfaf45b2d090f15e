"""The run specification: everything that determines a run's numbers, built and checked before
the run, recorded with its Response, and enough to recompute it."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

from ..timestep.schemes import INTEGRATORS, generalized_alpha, get as get_scheme
from . import cases
from .cases import Case, CaseLike
from .errors import ParameterError, checked, integer_in, one_of
from .formulation import Formulation
from .system import MOVING, check_order

if TYPE_CHECKING:
    from ..timestep.schemes import Scheme

#: Mode shapes and their integrals are verified to round-off up to this many modes.
MAX_MODES = 40
#: The Hermite mesh's limit: skfem's Hermite basis is built from global monomials, whose
#: round-off grows with the element count. Yau-Fung, dt = 0.01, tip deflection against 128
#: elements: 4e-6 at 256 (the discretization error), 6e-6 at 512, 1.5e-4 at 1024, 1.3e-3 at 1536.
MAX_ELEMENTS = 512
#: The default largest time step (s) and modal resolution. Measured on every registered case
#: (consistent formulation, Newmark, against a Richardson extrapolation of 20 modes at dt =
#: 2.5e-4 and 1.25e-4): 8 modes at this dt are within 0.48 % of the converged tip deflection
#: (case 3; the others 0.0025-0.32 %), 32 elements within 0.41 %. The former defaults, 5 modes
#: and dt = 1e-3 s, were 1.5-6.2 % off: each rate step's impulse and the straight start's
#: weight release excite every mode, and Newmark's phase error of the second mode (about
#: 160 rad/s) accumulates over the 10-12 s of a run.
DEFAULT_DT = 1.25e-4
#: The geometrically exact model's limit: its cost grows with the elements (about 0.2 ms a step
#: at 16 in Exudyn), and 32 already converge the tip deflection to 1e-5 of its peak on case 5.
MAX_CABLES = 128
#: Per solver: its resolution parameter, default, range and the reason for the range.
SOLVERS = {"modal": ("n_modes", 8, MAX_MODES, "the modes are verified to round-off up to 40"),
           "fem": ("n_elements", 32, MAX_ELEMENTS, "past 512 elements the round-off of skfem's global-monomial "
                   "Hermite basis exceeds 1e-5 of the tip deflection"),
           "exudyn": ("n_elements", 16, MAX_CABLES, "ANCF cable elements; past 128 a run costs minutes for "
                      "nothing measurable")}
#: Per solver: its own options, their defaults and ranges.
SOLVER_OPTIONS = {"modal": {}, "fem": {"grading": (1.0, 1e-3, 1e3, "the last/first element length; 1 is uniform")},
                  "exudyn": {"tolerance": (1e-10, 1e-14, 1e-8, "Newton's tolerance on the increment, relative; "
                                           "a looser one moves case 5's tip by more than 1e-5 of its peak")}}
#: Per solver: its default integrator and the others it runs. Exudyn's is its own
#: generalized-alpha (index-3 constraints); it models the consistent physics only.
SOLVER_INTEGRATORS = {"modal": ("newmark",) + INTEGRATORS, "fem": ("newmark",) + INTEGRATORS,
                      "exudyn": ("generalized-alpha", "generalized-alpha")}


def resolution(solver: str, value: object) -> int:
    """``value`` checked as the solver's resolution (n_modes or n_elements): the int, or ParameterError."""
    name, _, high, why = SOLVERS[solver]
    return integer_in(name, value, 1, high, why)


def option(solver: str, name: str, value: object) -> float:
    """``value`` checked as the solver's option ``name`` (:data:`SOLVER_OPTIONS`): the float, or
    ParameterError."""
    _, low, high, why = SOLVER_OPTIONS[solver][name]
    return checked(name, value, lambda v: low <= v <= high, f"a number from {low:g} to {high:g} ({why})")


@dataclass(frozen=True)
class RunSpec:
    """One run, fully specified; checked when built (a :class:`ParameterError` names what is wrong).

    Parameters
    ----------
    case : str, path or Case
        A registered case, a TOML case file or a Case (:func:`flexarm.arm.cases.get`); its
        options (ramp, start, beam_weight) are the case's.
    solver : {'modal', 'fem', 'exudyn'}
        'exudyn' is the geometrically exact multibody model (:mod:`flexarm.multibody`, the
        ``flexarm[exudyn]`` extra): consistent formulation and generalized-alpha only.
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
        them once at the predictor (modal and fem; default False).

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
    solver: str = "modal"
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
        def __init__(self, case: CaseLike, solver: str = "modal", n_modes: int | None = None,
                     n_elements: int | None = None, grading: float | None = None, tolerance: float | None = None,
                     dt: float = DEFAULT_DT, formulation: str | Formulation = Formulation(),
                     integrator: str | None = None, rho_inf: float | None = None, moving: str = "mass",
                     order: int | None = None, axial_inertia: bool | None = None,
                     fixed_point: bool | None = None) -> None: ...

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)
        set_("case", cases.get(self.case))
        one_of("solver", self.solver, tuple(SOLVERS))
        name, default, *_ = SOLVERS[self.solver]
        self._own(name, default, lambda v: resolution(self.solver, v))
        for name, (default, *_) in SOLVER_OPTIONS[self.solver].items():
            self._own(name, default, lambda v, n=name: option(self.solver, n, v))
        for solver in SOLVERS:                              # the other solvers' own fields stay unset
            for name in {SOLVERS[solver][0], *SOLVER_OPTIONS[solver]} - {SOLVERS[self.solver][0],
                                                                         *SOLVER_OPTIONS[self.solver]}:
                if getattr(self, name) is not None:
                    raise ParameterError(name, getattr(self, name), f"unset with solver {self.solver} (a {solver} option)")
        t_end = self.case.t_end
        set_("dt", checked("dt", self.dt, lambda v: 0.0 < v <= t_end, f"0 < dt <= t_end = {t_end:g} s"))
        set_("formulation", Formulation.parse(self.formulation))
        default, *integrators = SOLVER_INTEGRATORS[self.solver]
        set_("integrator", default if self.integrator is None else self.integrator)
        one_of("integrator", self.integrator, tuple(integrators))
        if self.solver == "exudyn" and self.formulation != Formulation():
            raise ParameterError("formulation", str(self.formulation), "consistent with solver exudyn (a geometrically "
                                 "exact model of the physics; it has no paper variant)")
        arm = self.case.arm
        if self.solver == "exudyn" and arm.EI_y != arm.EI_z:
            raise ParameterError("case.arm", f"I_y = {arm.I_y:g}, I_z = {arm.I_z:g}", "I_y = I_z with solver exudyn "
                                 "(its ANCF cable has one bending stiffness)")
        if self.integrator == "generalized-alpha":        # checked by the scheme itself
            set_("rho_inf", generalized_alpha(0.9 if self.rho_inf is None else self.rho_inf).rho_inf)
        elif self.rho_inf is not None:
            raise ParameterError("rho_inf", self.rho_inf, "unset unless integrator is generalized-alpha")
        one_of("moving", self.moving, MOVING)
        self._order()

    def _order(self):
        """The order and its options: checked and resolved (linear solvers), or unset (exudyn)."""
        set_ = lambda name, value: object.__setattr__(self, name, value)
        if self.solver == "exudyn":
            for name in ("order", "axial_inertia", "fixed_point"):
                if getattr(self, name) is not None:
                    raise ParameterError(name, getattr(self, name), "unset with solver exudyn (a geometrically "
                                         "exact model: every order is in it)")
            return
        set_("order", check_order(1 if self.order is None else self.order, self.formulation, self.case.arm))
        for name, default in (("axial_inertia", self.order >= 2), ("fixed_point", False)):
            value = default if getattr(self, name) is None else getattr(self, name)
            if not isinstance(value, bool):
                raise ParameterError(name, value, "True or False")
            set_(name, value)
        if self.order >= 2 and self.integrator == "central-difference":
            raise ParameterError("integrator", self.integrator, f"newmark or generalized-alpha at order {self.order} "
                                 "(the terms beyond first order are lagged on an implicit step's predictor)")
        if self.fixed_point and self.order == 1:
            raise ParameterError("fixed_point", True, "False at order 1 (it iterates the terms beyond first order)")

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
    def resolution(self) -> int:
        """The solver's resolution: n_modes (modal) or n_elements (fem)."""
        return getattr(self, SOLVERS[self.solver][0])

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
