"""The solvers: one frozen record each, what it takes and what it supports, and its functions by name.

The shape is scipy's ``OdeSolver`` and ``METHODS``: one contract, a table of implementations.
:class:`Solver` is the contract's record; :func:`get` and :func:`records` are the table.
RunSpec's checks, :func:`flexarm.run`, the command line, the run cache and the studies of
:mod:`flexarm.compare` read these records, so a solver's rules are written here once.
Importing this module imports no solver: a record names its functions as ``"module:attribute"``
and :meth:`Solver.load` imports them on first use.

A package outside flexarm adds a solver by an entry point in the group :data:`GROUP` that
loads to a :class:`Solver`; those are loaded once, the first time a name that is not
registered yet is asked for (:func:`get`) or the whole table is (:func:`records`). In a
session, :func:`register` adds one directly (docs/solvers.md).

    >>> from flexarm.arm import solvers
    >>> modal = solvers.get("modal")
    >>> modal.resolution.name, modal.resolution.default, modal.integrators[0]
    ('n_modes', 8, 'newmark')
    >>> solvers.get("exudyn").orders, solvers.get("exudyn").extra
    ((), 'exudyn')
"""

import hashlib
import importlib
import importlib.util
import inspect
import math
import threading
from dataclasses import dataclass, fields, replace
from importlib import metadata
from typing import Callable

import numpy as np

from ..timestep.schemes import INTEGRATORS
from .errors import NonFiniteError, ParameterError, checked, integer_in
from .formulation import Formulation
from .properties import EXTENSIONS
from .system import MOVING, ORDERS

#: The entry-point group of solvers from other packages.
GROUP = "flexarm.solvers"
#: The RunSpec fields a solver's resolution and options may be (RunSpec has these fields).
FIELDS = ("n_modes", "n_elements", "grading", "tolerance")
#: The RunSpec fields of the order in the deflections, beyond ``order`` itself.
ORDER_OPTIONS = ("axial_inertia", "fixed_point")
#: Mode shapes and their integrals are verified to round-off up to this many modes.
MAX_MODES = 40
#: The Hermite mesh's limit: skfem's Hermite basis is built from global monomials, whose
#: round-off grows with the element count. Yau-Fung, dt = 0.01, tip deflection against 128
#: elements: 4e-6 at 256 (the discretization error), 6e-6 at 512, 1.5e-4 at 1024, 1.3e-3 at 1536.
MAX_ELEMENTS = 512
#: The geometrically exact model's limit: its cost grows with the elements (about 0.2 ms a step
#: at 16 in Exudyn), and 32 already converge the tip deflection to 1e-5 of its peak on case 5.
MAX_CABLES = 128


class SolverError(RuntimeError):
    """A solver broke its contract: its run raised an error that is not flexarm's, or returned
    something other than a Response of the run (the message names the solver and its origin)."""


class PluginError(ImportError):
    """A solver from another package cannot be used: its entry point fails to load, loads
    something other than a :class:`Solver`, or names a solver that is already registered (the
    message names the entry point)."""


@dataclass(frozen=True)
class Parameter:
    """A solver's own number: its RunSpec field, default and range.

    Parameters
    ----------
    name : str
        The RunSpec field (one of :data:`FIELDS`).
    default : int or float
    low, high : int or float
        The valid range, inclusive.
    why : str
        The reason for the range, said when a value is refused.
    what : str
        What it is in words, for help texts ("modes per direction").
    unit : str
        The resolution's unit in prose ("modes", "elements"); "" for an option.
    integer : bool
        An integer (a resolution), else a float.
    """

    name: str
    default: int | float
    low: int | float
    high: int | float
    why: str
    what: str = ""
    unit: str = ""
    integer: bool = False

    def check(self, value):
        """``value`` checked: the int or float, or a ParameterError naming the field and the range."""
        if self.integer:
            return integer_in(self.name, value, self.low, self.high, self.why)
        return checked(self.name, value, lambda v: self.low <= v <= self.high,
                       f"a number from {self.low:g} to {self.high:g} ({self.why})")

    def describe(self, solver):
        """The parameter for a help text: "modes per direction, 1 to 40 (modal, default 8)"."""
        return f"{self.what or self.name}, {self.low:g} to {self.high:g} ({solver}, default {self.default:g})"


@dataclass(frozen=True)
class Solver:
    """One solver: its name, what a RunSpec of it may hold, and its functions.

    Parameters
    ----------
    name : str
        The RunSpec's ``solver`` (lower case, digits, ``-`` and ``_``).
    summary : str
        One line for help texts.
    run : str or callable
        ``run(spec, **options) -> Response`` (``"module:attribute"``, imported on first use):
        the run of a RunSpec, whose Response has ``params == spec``, times from 0 to the
        case's ``t_end`` and finite deflections (:func:`check_response`). Its keyword options
        (``progress``, ``every``, ``kernel``, ...) are what :func:`flexarm.run` accepts.
    resolution : Parameter or None
        Its resolution (``n_modes`` or ``n_elements``); None: it has none.
    options : tuple of Parameter
        Its other own RunSpec fields (``grading``, ``tolerance``).
    integrators : tuple of str
        The integrators it runs, its default first.
    formulations : tuple of str or None
        The formulations it models (:meth:`Formulation.parse` names); None: every one.
    formulations_why : str
        Why the others are not, said when one is refused.
    orders : tuple of int
        The orders in the deflections it runs (:data:`~flexarm.arm.system.ORDERS`); empty:
        the RunSpec's order fields stay unset, for ``orders_why``.
    order_options : tuple of str
        The order fields it takes beyond ``order`` (:data:`ORDER_OPTIONS`).
    orders_why : str
        Why ``order`` (or an order option) is refused, when it is.
    movings : tuple of str
        The moving mass (``mass``) and its weight alone (``load``), or one of them.
    one_stiffness : str
        Non-empty: it needs I_y = I_z, for this reason.
    arm_properties : tuple of str
        The properties of an arm of your own (:data:`~flexarm.arm.properties.EXTENSIONS`) it
        models; a case whose arm has another away from its default is refused.
    small_deflection : bool
        Its model is small-deflection: a run past 20 % of L is warned about.
    snapshots : bool
        Its run takes ``snapshots=`` (s) and keeps the deflected arm (``Response.snapshots``,
        the command line's ``--snapshots`` and ``--xdmf``).
    frequencies : str, callable or None
        ``frequencies(spec, t) -> ndarray (k,)``, the frozen-time natural frequencies (rad/s,
        ascending); None: it has none.
    system : str, callable or None
        ``system(spec) -> ArmSystem``, its discretization (central difference's stability
        limit, ``flexarm stability CASE``); None: it has none.
    extra : str
        The flexarm extra that installs what it needs (``pip install "flexarm[extra]"``).
    requires : tuple of str
        The modules it imports that the extra installs (:meth:`available`).
    step_cost : callable or None
        ``step_cost(spec) -> float``: a rough cost of one step of a run relative to a compiled
        linear modal step of 8 modes, so that sweeps start the longest runs first; None: 1.
    origin : str
        Where the record comes from ("flexarm", an entry point, or :func:`register`); set by
        the registry.
    """

    name: str
    summary: str
    run: str | Callable
    resolution: Parameter | None = None
    options: tuple[Parameter, ...] = ()
    integrators: tuple[str, ...] = ("newmark", "central-difference", "generalized-alpha")
    formulations: tuple[str, ...] | None = None
    formulations_why: str = ""
    orders: tuple[int, ...] = (1,)
    order_options: tuple[str, ...] = ()
    orders_why: str = ""
    movings: tuple[str, ...] = MOVING
    one_stiffness: str = ""
    arm_properties: tuple[str, ...] = ()
    small_deflection: bool = True
    snapshots: bool = False
    frequencies: str | Callable | None = None
    system: str | Callable | None = None
    extra: str = ""
    requires: tuple[str, ...] = ()
    step_cost: Callable | None = None
    origin: str = ""

    def __post_init__(self):
        bad = lambda what, value, valid: ParameterError(f"Solver({self.name!r}).{what}", value, valid)
        if not isinstance(self.name, str) or not self.name or not all(c.isalnum() and c == c.lower() or c in "-_"
                                                                      for c in self.name):
            raise ParameterError("Solver.name", self.name, "a non-empty name of lower-case letters, digits, - and _")
        params = self.parameters
        if not all(isinstance(p, Parameter) for p in params):
            raise bad("options", self.options, "a tuple of Parameter")
        names = [p.name for p in params]
        for n in names:
            if n not in FIELDS or names.count(n) > 1:
                raise bad("parameters", names, "distinct RunSpec fields among " + ", ".join(FIELDS))
        if not self.integrators or not set(self.integrators) <= set(INTEGRATORS):
            raise bad("integrators", self.integrators, "some of " + ", ".join(INTEGRATORS) + ", the default first")
        if not set(self.orders) <= set(ORDERS) or not set(self.order_options) <= set(ORDER_OPTIONS):
            raise bad("orders", (self.orders, self.order_options), f"orders among {ORDERS} and options among "
                      + ", ".join(ORDER_OPTIONS))
        if not set(self.arm_properties) <= set(EXTENSIONS):
            raise bad("arm_properties", self.arm_properties, "some of " + ", ".join(EXTENSIONS))
        if not self.movings or not set(self.movings) <= set(MOVING):
            raise bad("movings", self.movings, "some of " + ", ".join(MOVING))
        for f in self.formulations or ():
            Formulation.parse(f)
        for what in ("run", "frequencies", "system"):
            ref = getattr(self, what)
            if not (callable(ref) or isinstance(ref, str) and ":" in ref or ref is None and what != "run"):
                raise bad(what, ref, "a function or its 'module:attribute'" + ("" if what == "run" else ", or None"))

    @property
    def parameters(self):
        """Its own RunSpec fields: the resolution (if any), then the options."""
        return ((self.resolution,) if self.resolution is not None else ()) + tuple(self.options)

    @property
    def builtin(self):
        """One of flexarm's own solvers (:data:`BUILTIN`)."""
        return self.origin == "flexarm"

    def load(self, what="run"):
        """Its function ``what`` (``run``, ``frequencies`` or ``system``), imported if named.

        Raises ParameterError if it has none, or, for a solver of an extra, if the extra is not
        installed; :class:`PluginError` if another package's function cannot be imported.
        """
        ref = getattr(self, what)
        if ref is None:
            having = [s.name for s in records() if getattr(s, what) is not None]
            raise ParameterError("solver", self.name, f"a solver with a {what} function: " + ", ".join(having))
        if callable(ref):
            return ref
        module, _, attribute = ref.partition(":")
        try:
            return getattr(importlib.import_module(module), attribute)
        except (ImportError, AttributeError) as e:
            if self.extra and isinstance(e, ImportError):
                raise ParameterError("solver", self.name, f'a solver whose package is installed: pip install '
                                     f'"flexarm[{self.extra}]"') from None
            raise PluginError(f"solver {self.name} ({self.origin}): its {what} {ref} cannot be imported: "
                              f"{type(e).__name__}: {e}") from e

    def available(self):
        """Whether the modules it needs (:attr:`requires`) are installed."""
        return all(importlib.util.find_spec(m) is not None for m in self.requires)

    @property
    def package(self):
        """The name of the package whose code computes its runs: its run function's module if
        that is a package, else the package holding that module (imported)."""
        name = self.run.partition(":")[0] if isinstance(self.run, str) else self.run.__module__
        module = importlib.import_module(name)
        return name if hasattr(module, "__path__") else name.rpartition(".")[0] or name


# Per step, relative to the compiled linear modal step: the exact model's 6-10 times the modal
# one's, and at orders 2 and 3 3-10 times (modal) and 13-24 times (FEM) their linear one's
# (benchmarks/bench_orders.py).
def _modal_cost(spec):
    return (1.0 + (spec.n_modes / 8) ** 2) * (1.0 + 4.0 * (spec.order - 1))


def _fem_cost(spec):
    return (1.0 + spec.n_elements / 16) * (1.0 + 11.0 * (spec.order - 1))


def _exudyn_cost(spec):
    return 10.0 * spec.n_elements / 16


MODAL = Solver(
    "modal", "the paper's assumed modes (default)", "flexarm.modal:run",
    resolution=Parameter("n_modes", 8, 1, MAX_MODES, "the modes are verified to round-off up to 40",
                         what="modes per direction", unit="modes", integer=True),
    integrators=("newmark", "central-difference", "generalized-alpha"), orders=ORDERS, order_options=ORDER_OPTIONS,
    arm_properties=("hub_radius", "tip_mass", "tip_inertia", "structural_damping", "viscous_damping", "extensible"),
    frequencies="flexarm.modal.solver:frequencies_of", system="flexarm.modal.solver:system", step_cost=_modal_cost,
    origin="flexarm")
FEM = Solver(
    "fem", "the independent Hermite-beam FEM", "flexarm.fem:run",
    resolution=Parameter("n_elements", 32, 1, MAX_ELEMENTS, "past 512 elements the round-off of skfem's "
                         "global-monomial Hermite basis exceeds 1e-5 of the tip deflection",
                         what="Hermite elements", unit="elements", integer=True),
    options=(Parameter("grading", 1.0, 1e-3, 1e3, "the last/first element length; 1 is uniform",
                       what="last/first element length"),),
    integrators=("newmark", "central-difference", "generalized-alpha"), orders=ORDERS, order_options=ORDER_OPTIONS,
    snapshots=True, frequencies="flexarm.fem.solver:frequencies_of", system="flexarm.fem.solver:system",
    step_cost=_fem_cost, origin="flexarm",
    arm_properties=("hub_radius", "tip_mass", "tip_inertia", "structural_damping", "viscous_damping", "extensible"))
EXUDYN = Solver(
    "exudyn", "the geometrically exact multibody model (the flexarm[exudyn] extra; consistent physics only)",
    "flexarm.multibody:run",
    resolution=Parameter("n_elements", 16, 1, MAX_CABLES, "ANCF cable elements; past 128 a run costs minutes for "
                         "nothing measurable", what="ANCF cables", unit="elements", integer=True),
    options=(Parameter("tolerance", 1e-10, 1e-14, 1e-8, "Newton's tolerance on the increment, relative; a looser "
                       "one moves case 5's tip by more than 1e-5 of its peak", what="Newton's relative tolerance"),),
    integrators=("generalized-alpha",), formulations=("consistent",),
    formulations_why="a geometrically exact model of the physics; it has no paper variant",
    orders=(), orders_why="a geometrically exact model: every order is in it",
    one_stiffness="its ANCF cable has one bending stiffness", small_deflection=False, extra="exudyn",
    arm_properties=("hub_radius", "tip_mass", "tip_inertia", "structural_damping", "viscous_damping", "extensible"),
    requires=("exudyn",), step_cost=_exudyn_cost, origin="flexarm")
#: flexarm's own solvers, in the order the command line lists them.
BUILTIN = (MODAL, FEM, EXUDYN)
#: RunSpec's solver when none is named.
DEFAULT = MODAL.name

_registry = {s.name: s for s in BUILTIN}
_plugins_loaded = False
_lock = threading.RLock()


def get(name):
    """The record of solver ``name``; the entry points are loaded if it is not registered yet.

    Raises ParameterError for an unknown name (the known ones listed).
    """
    if not isinstance(name, str):
        raise ParameterError("solver", name, "one of " + ", ".join(names()))
    record = _registry.get(name)
    if record is None:
        _load_plugins()
        record = _registry.get(name)
        if record is None:
            raise ParameterError("solver", name, "one of " + ", ".join(names()))
    return record


def records():
    """Every solver's record (the built-ins first, then the registered and the entry points'): tuple."""
    _load_plugins()
    return tuple(_registry.values())


def names():
    """Every solver's name, in the order of :func:`records`."""
    return tuple(s.name for s in records())


def owner(field_name):
    """The first solver (of :func:`records`) with the RunSpec field ``field_name`` as its
    resolution or an option, or None."""
    for pool in (BUILTIN, None):
        for s in pool or records():
            if any(p.name == field_name for p in s.parameters):
                return s
    return None


def with_resolution(field_name):
    """The names of the solvers whose resolution is the RunSpec field ``field_name``, in order."""
    return tuple(s.name for s in records() if s.resolution is not None and s.resolution.name == field_name)


def register(solver):
    """Add a solver for this session (what an entry point does for an installed package).

    Parameters
    ----------
    solver : Solver
        Its name must not be registered yet; its functions may be callables of the session.

    Returns
    -------
    Solver
        The record as registered (its ``origin`` set); ``RunSpec(case, solver.name)`` takes it.

    Notes
    -----
    A sweep's local workers are forked from this process after the registration on Linux and
    know the solver; a Dask cluster's workers, or spawned ones, know only the entry points' solvers.
    """
    if not isinstance(solver, Solver):
        raise ParameterError("solver", solver, "a flexarm.arm.solvers.Solver")
    function = solver.run if isinstance(solver.run, str) else f"{solver.run.__module__}:{solver.run.__qualname__}"
    record = replace(solver, origin=f"registered in this session ({function})")
    with _lock:
        _load_plugins()
        if record.name in _registry:
            raise ParameterError("solver.name", record.name, f"a name not registered yet (solver {record.name} is "
                                 f"{_registry[record.name].origin}; unregister it first)")
        _registry[record.name] = record
    return record


def unregister(name):
    """Remove a solver added by :func:`register` or an entry point (flexarm's own stay)."""
    record = get(name)
    if record.builtin:
        raise ParameterError("solver", name, "a solver that is not flexarm's own (" + ", ".join(
            s.name for s in BUILTIN) + " stay)")
    with _lock:
        del _registry[name]


def _distribution(ep):
    dist = getattr(ep, "dist", None)
    return f", {dist.metadata['Name']} {dist.version}" if dist is not None else ""


def _load_plugins():
    """The entry points of :data:`GROUP`, loaded into the registry once, all or none."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    with _lock:
        if _plugins_loaded:
            return
        found = {}
        for ep in metadata.entry_points(group=GROUP):
            where = f"entry point {ep.name} = {ep.value} in group {GROUP}{_distribution(ep)}"
            try:
                record = ep.load()
            except Exception as e:
                raise PluginError(f"the solver plugin's {where} failed to load: {type(e).__name__}: {e}") from e
            if not isinstance(record, Solver):
                raise PluginError(f"the solver plugin's {where} loads a {type(record).__name__}, not a "
                                  "flexarm.arm.solvers.Solver")
            if record.name != ep.name:
                raise PluginError(f"the solver plugin's {where} loads solver {record.name!r}: the entry point's "
                                  "name must be the solver's")
            clash = _registry.get(record.name) or found.get(record.name)
            if clash is not None:
                raise PluginError(f"the solver plugin's {where} clashes with solver {record.name} ({clash.origin}): "
                                  "a solver's name is registered once")
            found[record.name] = replace(record, origin=where)
        _registry.update(found)
        _plugins_loaded = True


def identity(solver):
    """A hash (hex, 16 characters) of what identifies a solver that is not flexarm's own: its
    record (origin, version and functions' names included) and the source of its run function's
    module. Its cached runs are kept apart by it (:mod:`flexarm.compare.cache`)."""
    def stable(value):            # a function by its name: its repr holds an address, new in every process
        if callable(value):
            return f"{getattr(value, '__module__', '')}:{getattr(value, '__qualname__', type(value).__qualname__)}"
        return repr(value)
    h = hashlib.sha256("\0".join(f"{f.name}={stable(getattr(solver, f.name))}" for f in fields(solver)).encode())
    try:
        fn = solver.load("run")
        h.update(inspect.getsource(inspect.getmodule(fn) or fn).encode())
    except (OSError, TypeError):        # no source to read (a compiled or interactive function)
        pass
    return h.hexdigest()[:16]


def check_response(solver, spec, response):
    """``response`` checked against the run contract (:attr:`Solver.run`); returns it.

    Raises :class:`SolverError` naming the solver if it is not a Response of ``spec`` with
    arrays of one shape (nt,), nt >= 2, times increasing from 0 to t_end; NonFiniteError (the
    solver named) at the first time a deflection is not finite.
    """
    from .response import Response               # it imports the spec, which imports this module
    said = f"solver {solver.name} ({solver.origin})"
    if not isinstance(response, Response):
        raise SolverError(f"{said} returned a {type(response).__name__}, not a flexarm.arm.Response")
    if response.params is not spec and response.params != spec:
        raise SolverError(f"{said} returned a Response whose params are not the run's spec: Response(..., params=spec)")
    arrays = [np.asarray(getattr(response, k)) for k in ("t", "tip_v", "tip_w", "mass_v", "mass_w")]
    shapes = {a.shape for a in arrays}
    if len(shapes) != 1 or arrays[0].ndim != 1 or len(arrays[0]) < 2:
        raise SolverError(f"{said} returned arrays of shapes {[a.shape for a in arrays]} (t, tip_v, tip_w, mass_v, "
                          "mass_w): they must be of one shape (nt,), nt >= 2")
    t, t_end = arrays[0], spec.case.t_end
    if not (np.all(np.isfinite(t)) and t[0] == 0.0 and math.isclose(t[-1], t_end, rel_tol=1e-9)
            and np.all(np.diff(t) > 0)):
        raise SolverError(f"{said} returned times from {float(t[0]):.6g} to {float(t[-1]):.6g} s: they must increase from 0 to t_end "
                          f"= {t_end:g} s")
    finite = np.all([np.isfinite(a) for a in arrays[1:]], axis=0)
    if not finite.all():
        first = float(t[np.argmin(finite)])
        raise NonFiniteError(first, f"{said} returned non-finite deflections")
    return response
