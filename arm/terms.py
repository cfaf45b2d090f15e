"""The protocol of the terms beyond first order (docs/theory.md section 8), which each
discretization implements in its own words (:mod:`flexarm.modal.higher_order`,
:mod:`flexarm.fem.higher_order`; docs/terms.md: adding a term).

* The names: :data:`ORDERS`, :data:`TERMS` and the terms an order keeps (:func:`terms_of`), the
  :data:`PARTS` of a term.
* The rules on what combines: :func:`check_order` (an order with the formulation, the arm, the
  integrator and the fixed point) and :func:`check_terms` (a choice of terms and parts on an arm).
* The per-step force: a solver writes each term once, in a compiled ``step`` that computes Q at
  one time; :func:`stepper` calls it step by step on the solver's kinematics-only ``pieces``,
  computed a block of times at a time, and :func:`evaluate` at every time of a batch (the
  reference the tests check against the continuum).

A solver's ``pieces(kin)`` gives, for a :class:`~flexarm.arm.motion.Kinematics` of nt times, a
tuple of contiguous arrays whose first axis is the time; its ``step(j, *pieces, *fixed, x, v, a)``
returns Q (n_dof,) at time j of them for the state x, v, a (n_dof,) each, on the side of F
(``M z'' + C z' + K z + F + Q = 0``); ``fixed`` are its arrays of no time (tables, constants,
switches).
"""

from typing import NamedTuple

import numpy as np

from ..timestep.budget import BLOCK_BYTES          # the kinematics' share a stepper keeps at a time
from .errors import ParameterError, integer_in
from .formulation import Formulation

#: The order in the deflections kept in the equations (docs/theory.md section 8): 1, the
#: linear equations of section 3; 2, plus the axial force of the first-order accelerations
#: (P) and the rotating frame's effects of the foreshortening (Y); 3, plus the stiffening of
#: the sagged arm (C1 curvature, C2 the axial force on the foreshortening, C3 the axial force
#: of the foreshortening's own accelerations).
ORDERS = (1, 2, 3)
#: The terms beyond first order, by name; an order keeps those of :func:`terms_of`.
TERMS = ("P", "Y", "C1", "C2", "C3")
#: The order that brings each term in.
TERM_ORDER = {"P": 2, "Y": 2, "C1": 3, "C2": 3, "C3": 3}
#: The terms that assume one bending stiffness, EI_y = EI_z (otherwise torsion enters).
ONE_STIFFNESS = ("C1",)
#: The parts of a term: the beam's integrals (rho A, and C1's EI) and the mass's terms.
PARTS = ("beam", "mass")
#: The integrators that run the terms: lagged on an implicit step's predictor (docs/theory.md 8.5).
INTEGRATORS = ("newmark", "generalized-alpha")


#: The arm's properties (docs/theory.md 9.5) whose terms beyond first order are not derived: (name,
#: the highest order that carries them, why).
_BEYOND_FIRST = (
    ("extensible", 1, "the stretch's own terms beyond first order, its product with the slopes, are not "
                            "derived; order 2 and 3 foreshorten an inextensible arm"),
    ("tip_inertia", 1, "the tip body's rotary energy has third-order terms in its tilt that the terms beyond "
                            "first order do not contain"),
    ("structural_damping", 2, "the Kelvin-Voigt rate of the third order's curvature term is not derived"),
)


def default_fixed_point(order, arm):
    """Whether the terms beyond first order are iterated by default: at order 2 with Kelvin-Voigt
    damping (docs/theory.md 9.5). Newmark's step leaves the overdamped high modes ringing (its
    amplification tends to -1 on a stiff decay), and the terms lagged at the predictor feed on that
    ringing: case 1 (a rate step) on the FEM, tau = 1 ms, 32 elements, reached a tip v of 0.22 m
    lagged against 0.136 m iterated and at order 1 (2.35 m at dt = 2.5e-4 s)."""
    return order == 2 and arm.structural_damping > 0


def terms_of(order):
    """The names of :data:`TERMS` that ``order`` keeps: () for 1, (P, Y) for 2, all for 3."""
    return tuple(name for name in TERMS if TERM_ORDER[name] <= order)


def _needs_one_stiffness(arm, terms):
    """The names of ``terms`` that assume EI_y = EI_z (:data:`ONE_STIFFNESS`) where ``arm`` has
    two bending stiffnesses: a list, empty where every term applies."""
    return [name for name in terms if name in ONE_STIFFNESS] if arm.EI_y != arm.EI_z else []


def check_order(order, formulation, arm, integrator=None, fixed_point=None):
    """``order`` checked against :data:`ORDERS`, the formulation, the arm and, where given, the
    integrator and the fixed point: the int, or ParameterError.

    Parameters
    ----------
    order : int
    formulation : Formulation
        Beyond first order, the consistent one (the terms extend its physics).
    arm : Arm
        EI_y = EI_z for an order with a term of :data:`ONE_STIFFNESS`.
    integrator : str, optional
        Beyond first order, one of :data:`INTEGRATORS`.
    fixed_point : bool, optional
        True only beyond first order (it iterates the terms); not False where
        :func:`default_fixed_point` holds.
    """
    order = integer_in("order", order, ORDERS[0], ORDERS[-1], "the order in the deflections kept in the equations")
    if order >= 2 and formulation != Formulation():
        raise ParameterError("order", order, f"1 with formulation {formulation} (the terms beyond first order "
                             "extend the consistent physics; the paper's model is first order)")
    if _needs_one_stiffness(arm, terms_of(order)):
        most = max(o for o in ORDERS if not _needs_one_stiffness(arm, terms_of(o)))
        raise ParameterError("order", order, f"at most {most} with I_y = {arm.I_y:g} != I_z = {arm.I_z:g} (the "
                             "third order's curvature term assumes one bending stiffness; otherwise torsion enters)")
    for name, most, why in _BEYOND_FIRST:
        if order > most and getattr(arm, name):
            raise ParameterError("order", order, f"at most {most} with {name} = {getattr(arm, name)} ({why})")
    if order >= 2 and integrator is not None and integrator not in INTEGRATORS:
        raise ParameterError("integrator", integrator, f"{' or '.join(INTEGRATORS)} at order {order} "
                             "(the terms beyond first order are lagged on an implicit step's predictor)")
    if fixed_point and order == 1:
        raise ParameterError("fixed_point", True, "False at order 1 (it iterates the terms beyond first order)")
    if fixed_point is False and default_fixed_point(order, arm):
        raise ParameterError("fixed_point", False, f"True at order {order} with structural_damping = "
                             f"{arm.structural_damping:g} s (lagged, the terms beyond first order feed on the time "
                             "step's ringing of the overdamped high modes; iterated they do not)")
    return order


def check_terms(arm, terms, parts):
    """``terms`` (of :data:`TERMS`) and ``parts`` (of :data:`PARTS`) checked for ``arm``: two
    tuples, or ParameterError."""
    terms, parts = tuple(terms), tuple(parts)
    for name, given, allowed in (("terms", terms, TERMS), ("parts", parts, PARTS)):
        if not set(given) <= set(allowed):
            raise ParameterError(name, given, "a subset of " + ", ".join(allowed))
    stiff = _needs_one_stiffness(arm, terms)
    if stiff:
        raise ParameterError("terms", terms, f"without {', '.join(stiff)} when EI_y != EI_z (here {arm.EI_y:g} "
                             f"and {arm.EI_z:g}: the curvature term assumes one bending stiffness; otherwise "
                             "torsion enters)")
    return terms, parts


def rows(kin, a, b):
    """Times a:b of a :class:`~flexarm.arm.motion.Kinematics`."""
    return kin.replace(**{name: getattr(kin, name)[a:b] for name in kin.__dataclass_fields__})


def _flat(y):
    """y as a contiguous float array (what the compiled steps take)."""
    return np.ascontiguousarray(y, dtype=float)


class Loop(NamedTuple):
    """A solver's compiled lagged step (:func:`flexarm.timestep.kernels.lagged` with its ``step``
    and C1's tangent), which the driver runs a block of steps a call in place of calling the
    stepper a step at a time.

    kernels : (callable, callable)
        For a step's matrix of any half-bandwidth u, and of :data:`~flexarm.timestep.layout.FIXED_BAND`
        (a constant in its loops): ``kernel(*terms, t0, t1, p0, k, x, v, a, A, X, stiff,
        fixed_point, tol, passes, info, change, *pieces, *fixed, *stiffness)``.
    stiffness : tuple
        The tangent's arrays and constants after the step's (the same tangent as the system's
        :meth:`~flexarm.arm.system.ArmSystem.stiffness`).
    band : int
        The tangent's half-bandwidth.
    """

    kernels: tuple
    stiffness: tuple
    band: int


class Stepper:
    """The per-step force over the nt times of ``kin``: ``force(i, x, v, a) -> Q (n_dof,)`` at
    time i for the state x, v, a (n_dof,) each.

    ``pieces`` (see the module) is computed a block of times at a time, at most
    :data:`BLOCK_BYTES` of them (read at construction), the block holding time i when a call
    leaves the last one (:meth:`block`); each call is one call of ``step``, which does only the
    state's products. ``loop``: the solver's compiled lagged step (:class:`Loop`), or None.
    """

    def __init__(self, kin, pieces, step, fixed=(), loop=None):
        self.kin, self.pieces, self.step, self.fixed, self.loop = kin, pieces, step, tuple(fixed), loop
        one = pieces(rows(kin, 0, 1))
        self.size = max(1, int(BLOCK_BYTES // max(1, sum(y.nbytes for y in one))))
        self._start, self._pieces = None, ()

    def block(self, i):
        """The block of pieces holding time i: (start, stop, pieces), pieces of times start:stop
        (stop may pass the last time)."""
        start = i - i % self.size
        if self._start != start:
            self._start = start
            self._pieces = self.pieces(rows(self.kin, start, start + self.size))
        return start, start + self.size, self._pieces

    def __call__(self, i, x, v, a):
        start, _, pieces = self.block(i)
        return self.step(i - start, *pieces, *self.fixed, _flat(x), _flat(v), _flat(a))


def stepper(kin, pieces, step, fixed=(), loop=None):
    """The per-step force over the nt times of ``kin``: a :class:`Stepper`, ``force(i, x, v, a)
    -> Q (n_dof,)`` at time i for the state x, v, a (n_dof,) each, and with ``loop``
    (:class:`Loop`) the solver's compiled lagged step for the driver."""
    return Stepper(kin, pieces, step, fixed, loop)


def evaluate(kin, X, V, A, pieces, step, fixed=()):
    """Q at every time: ``step`` (see the module) on the ``pieces`` of all nt times of ``kin``.

    X, V, A (nt, n_dof) or (n_dof,) broadcast against the times as numpy does (a length of 1
    or nt). Returns Q, shape (nt, n_dof).
    """
    X, V, A = (np.atleast_2d(_flat(Y)) for Y in (X, V, A))
    n_kin = len(kin.s)
    nt = max(n_kin, len(X), len(V), len(A))
    for name, n in (("kin", n_kin), ("X", len(X)), ("V", len(V)), ("A", len(A))):
        if n not in (1, nt):
            raise ParameterError(name, f"{n} times", f"1 or {nt} times (the batch's)")
    at = lambda n, i: i if n > 1 else 0
    k = pieces(kin)
    Q = np.empty((nt, X.shape[1]))
    for i in range(nt):
        Q[i] = step(at(n_kin, i), *k, *fixed, X[at(len(X), i)], V[at(len(V), i)], A[at(len(A), i)])
    return Q
