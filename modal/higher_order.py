"""The terms beyond first order in the deflections, Galerkin form (docs/theory.md 8.3-8.4).

With v = phi p, w = phi q and z = [p; q], the equations of 3.1 gain a generalized force
Q(z, z', z'', t) (n_dof,) on the side of F, ``M z'' + C z' + K z + F + Q = 0``, the sum of
the terms of :data:`~flexarm.arm.terms.TERMS`:

* P: the axial force N1 of the first-order Coriolis, Euler and centrifugal accelerations
  acting on the slopes (8.3, ``-rho A H[b] z - m a_m1 Gs z``);
* Y: the rotating frame's Coriolis, Euler and centripetal effects of the foreshortening u
  (8.3, the U, Ut and u_s, Du rows);
* C1: the u''^2 part of the curvature; C2: the 1/sqrt(1 - a) of du under the axial force
  N0; C3: the axial force N2 of the foreshortening's own accelerations (8.4).

An arm of your own (docs/theory.md 9.5) enters through the hub radius in C2's N0 (the
zeroth-order tension of 9.2) and the tip mass, whose terms are the moving mass's at s = L,
s' = s'' = 0 (with the mass's part); its damping needs nothing here.

Each term is written once, for one time, in :func:`flexarm.modal.kernels.step_force`; this
module gives it what it reads: the basis's integrals (:func:`tables`), the kinematics-only
pieces of each time (:func:`kinematics`, :func:`layout`), the constants and switches
(:func:`switches`), and calls it through the protocol of :mod:`flexarm.arm.terms`: step by step
in the time loop (:func:`stepper`), at every time of a batch for the reference :func:`forces`.

Term A (first order, linear) is in :func:`~flexarm.modal.matrices.blocks`, not here. Every
function works for any basis of :mod:`flexarm.modal.basis`: the integrals are Gauss rules
exact to round-off, with the nested integrals of 8.3 reduced to single ones through the
partial Gram matrix G(x) = int_0^x phi'^T phi' (``int_0^L Psi_j F dx = int_0^L phi_j(x)
int_0^x F dxi dx`` for any F). Arrays carry a leading time axis of length nt.
"""

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..arm import terms as protocol
from ..arm.terms import PARTS, TERMS
from .basis import _order, _pieces, gauss, partial_gram


@dataclass(frozen=True)
class Tables:
    """The basis integrals of the terms beyond first order, computed once per basis, SI units.

    x, w: a Gauss rule on [0, L] (nq,) exact for products of four basis functions (or their
    derivatives) and their partial integrals; phi, d1, d2: the basis and its first two
    derivatives at x (nq, n; 1, 1/m, 1/m^2); G: ``int_0^x phi'^T phi'`` at x (nq, n, n; 1/m); H: the
    tensor ``H_j = int_0^L Psi_j phi'^T phi' dx``, ``Psi_j(x) = int_x^L phi_j`` (n, n, n; dimensionless);
    FL: phi, phi', phi'' at the tip (3, n; 1, 1/m, 1/m^2) and GL: ``int_0^L phi'^T phi'`` (n, n;
    1/m), the tip body's point values (docs/theory.md 9.5).

    The rule on [0, s] of C2's mass part: [0, L] cut into pieces (``cuts`` (K + 1,), m; the
    basis's breakpoints among them, none longer than L / :data:`MASS_PIECES`), each with the
    Gauss rule of ``order`` (exact to round-off, as the rule on [0, L], for the products of four
    functions on the longest piece); ``wm`` (K order,) their weights and ``dm`` (n, K order;
    1/m) the basis's slopes at their points, a row per function. The pieces below s are read
    from these; only the piece up to s takes the basis at points of its own (:func:`mass_rule`).
    """

    x: np.ndarray
    w: np.ndarray
    phi: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    G: np.ndarray
    H: np.ndarray
    FL: np.ndarray
    GL: np.ndarray
    cuts: np.ndarray
    order: int
    wm: np.ndarray
    dm: np.ndarray


#: The fewest pieces the rule on [0, s] of C2's mass part cuts [0, L] into (:class:`Tables`): the
#: shorter the pieces, the fewer points of the basis the piece up to s takes each time the mass
#: has moved (13 for 8 cantilever modes against the 55 of one rule on [0, s]), and the more
#: tabulated points a step sums over (at most 208).
MASS_PIECES = 16
#: The Gauss order of those pieces above the least that integrates the products of four functions
#: on them to round-off (:func:`~flexarm.modal.basis._order`): on pieces this short its estimate is
#: already a bound (the margin of the rule on [0, L] is 8).
MASS_MARGIN = 2


def by_function(a):
    """A table of the basis at a rule's points (nq, n) as the compiled terms read it: a row per
    function (n, nq), contiguous (their innermost loops run along the points)."""
    return np.ascontiguousarray(np.asarray(a, float).T)


def tables(basis):
    """The :class:`Tables` of a basis."""
    ends = _pieces(basis, 0.0, basis.L)
    # products of four functions vary like exp(4 k x): the rule of a basis of twice the wavenumber
    rule = lambda length: _order(SimpleNamespace(wavenumber=2.0 * basis.wavenumber), length)
    x, w = gauss(ends[:-1], ends[1:], rule(float(np.max(np.diff(ends)))) + 8)
    x, w = x.ravel(), w.ravel()
    phi, d1, d2 = basis.evaluate(x)
    G = partial_gram(basis, x)
    H = np.einsum("q,qj,qkl->jkl", w, phi, G)        # docs/theory.md 8.3: H_j = int Psi_j phi'^T phi'
    FL = np.stack([a[0] for a in basis.evaluate([basis.L])])
    # C2's mass rule: each piece between breakpoints cut in equal parts of at most L / MASS_PIECES
    parts = np.maximum(1, np.ceil(np.diff(ends) * MASS_PIECES / basis.L - 1e-9).astype(int))
    cuts = np.concatenate([np.linspace(a, b, k + 1)[:-1] for a, b, k in zip(ends[:-1], ends[1:], parts)]
                          + [ends[-1:]])
    order = rule(float(np.max(np.diff(cuts)))) + MASS_MARGIN
    xm, wm = gauss(cuts[:-1], cuts[1:], order)
    dm = by_function(basis.evaluate(xm.ravel())[1])
    return Tables(x, w, phi, d1, d2, G, H, FL, partial_gram(basis, [basis.L])[0], cuts, order, wm.ravel(), dm)


def mass_rule(tab, s):
    """The rule on [0, s] of C2's mass part for each s (nt,) (:class:`Tables`): the number of the
    tabulated points below s (nt,; int, those of the pieces that end at or below s), and the
    points and weights of the piece from the last cut up to s (nt, order; m)."""
    s = np.clip(np.asarray(s, float), 0.0, tab.cuts[-1])
    below = np.searchsorted(tab.cuts[1:], s, side="right")                    # pieces wholly in [0, s]
    x, w = gauss(tab.cuts[below], s, tab.order)
    return below * tab.order, x, w


def _terms(system, terms, parts):
    """``terms`` (default ``system.terms``) and ``parts`` checked (:func:`flexarm.arm.terms.check_terms`)."""
    return protocol.check_terms(system.case.arm, system.terms if terms is None else terms, parts)


def kinematics(system, kin, terms=None, parts=PARTS):
    """The kinematics-only pieces of :func:`forces` at the nt times of ``kin``: a dict of arrays
    with a leading axis nt (rates 1/s, 1/s^2; point rows of the basis at s; Gs (nt, n, n); for
    C2's mass part, :func:`mass_rule`: the tabulated points below s, and the piece up to s's
    weights and the basis's slopes at its points)."""
    terms, parts = _terms(system, terms, parts)
    basis = system.basis
    S, Cs = np.sin(kin.theta), np.cos(kin.theta)
    da, dda, dth, ddth = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta
    # docs/theory.md 8: omega and omega' (wx' enters no term)
    k = dict(wx=-da * S, wy=-dth, wz=-da * Cs,
             dwy=-ddth, dwz=-dda * Cs + da * dth * S, Wa2=dth**2 + da**2 * Cs**2, S=S, s=kin.s, ds=kin.ds, dds=kin.dds)
    k = {name: np.asarray(value, float)[:, None] for name, value in k.items()}     # (nt, 1): broadcast on n
    inertia = "mass" in parts and system.moving == "mass"
    # the basis at points and Gs: compiled for cantilever modes (the same closed form and cumulative rule, a
    # point at a time, without numpy's temporaries: a few times faster), else the basis's own
    fast = system._compiled()
    evaluate = (lambda x: fast.rows(basis, x)) if fast else basis.evaluate
    if inertia and set(terms) & {"P", "Y", "C3"}:
        k["F"] = np.stack(evaluate(kin.s), axis=1)                           # (nt, 3, n): f, f1, f2
        k["Gs"] = fast.partial_gram(basis, kin.s) if fast else partial_gram(basis, kin.s)
    if "C2" in terms and "mass" in parts:   # once per distinct s: the basis there costs (the mass is often parked)
        s, where = np.unique(kin.s, return_inverse=True)
        below, xs, ws = mass_rule(system.tables, s)
        d1s = np.swapaxes(evaluate(xs.ravel())[1].reshape(*xs.shape, -1), 1, 2)          # a row per function
        k["below"], k["xs"], k["ws"], k["d1s"] = below[where], xs[where], ws[where], d1s[where]
    return k


def layout(k):
    """The pieces k of :func:`kinematics` (nt times) as the contiguous float arrays that
    :func:`~flexarm.modal.kernels.step_force` takes: the rates (nt, 10) in the order of
    :data:`~flexarm.modal.kernels.RATES`, F (nt, 3, n), Gs (nt, n, n), and of C2's mass rule
    (:func:`mass_rule`) the piece up to s's weights (nt, order) and the basis's slopes there
    (nt, n, order; a row per function) and the number of tabulated points below s (nt,; int64); those of no term
    empty (zeros for the number)."""
    from .kernels import RATES

    nt = len(k["s"])
    rates = np.ascontiguousarray(np.concatenate([k[name] for name in RATES], axis=1))
    empty = lambda name, ndim: (np.ascontiguousarray(k[name], dtype=float) if name in k
                                else np.zeros((nt,) + (0,) * (ndim - 1)))
    below = np.ascontiguousarray(k["below"], np.int64) if "below" in k else np.zeros(nt, np.int64)
    return rates, empty("F", 3), empty("Gs", 3), empty("ws", 2), empty("d1s", 3), below


def switches(system, terms, parts, inertia):
    """The constants (float64) and switches (int64) of :func:`~flexarm.modal.kernels.step_force`,
    in the order of its :data:`~flexarm.modal.kernels.CONSTANTS` and
    :data:`~flexarm.modal.kernels.SWITCHES`; ``inertia``: whether :func:`kinematics` gives the
    mass's point rows (F, Gs)."""
    from .kernels import CONSTANTS, SWITCHES

    arm = system.case.arm
    c = dict(rA=arm.rho_A, m_i=arm.m if system.moving == "mass" else 0.0, m=arm.m, g=arm.g,
             g_b=arm.g if system.case.beam_weight else 0.0, L=arm.L, EI=arm.EI_z,
             chi=1.0 if system.axial_inertia else 0.0, rh=arm.hub_radius, Mt=arm.tip_mass)
    on = {name: name in terms for name in TERMS}
    on.update(beam="beam" in parts, mass="mass" in parts, inertia=inertia)
    return np.array([c[name] for name in CONSTANTS], float), np.array([on[name] for name in SWITCHES], np.int64)


def _protocol(system, kin, terms, parts, compiled=True):
    """The pieces, the step and its fixed arguments of :mod:`flexarm.arm.terms` for ``terms``
    and ``parts`` (checked) over the times of ``kin``: :func:`layout` of :func:`kinematics`,
    :func:`~flexarm.modal.kernels.step_force` (``.py_func`` unless ``compiled``), the tables
    and :func:`switches`."""
    from .kernels import step_force                 # numba: imported, and compiled or loaded, on first use

    terms, parts = _terms(system, terms, parts)
    tab, upper = system.tables, np.triu_indices(system.basis.n)
    Gu = tab.G[:, upper[0], upper[1]]                                    # G's upper triangles (nq, nu)
    GG = np.einsum("q,qa,qb->ab", tab.w, Gu, Gu)                        # C3's int_0^L G_a G_b
    fixed = tuple(np.ascontiguousarray(t, dtype=float) for t in (tab.H, GG, by_function(tab.d1),
                                                                 by_function(tab.d2), tab.w, tab.x, tab.FL, tab.GL,
                                                                 tab.wm, tab.dm))
    inertia = "Gs" in kinematics(system, protocol.rows(kin, 0, 1), terms, parts)
    fixed = fixed + switches(system, terms, parts, inertia)
    pieces = lambda k: layout(kinematics(system, k, terms, parts))
    return pieces, step_force if compiled else step_force.py_func, fixed


def stepper(system, kin, terms=None, parts=PARTS, compiled=True):
    """The per-step force of :func:`forces` over the nt times of ``kin``: ``force(i, x, v, a)
    -> Q (n_dof,)`` at time i for the state x, v, a (n_dof,) each.

    :func:`flexarm.arm.terms.stepper`: the kinematics-only pieces computed a block of times at a
    time, each call one call of the compiled :func:`~flexarm.modal.kernels.step_force`, which
    does only the state's products (``compiled`` as in :func:`forces`). Compiled, it carries
    :func:`~flexarm.modal.kernels.lagged_newmark`, which the driver runs a block of steps a call
    (with C1's tangent :func:`~flexarm.modal.kernels.curvature_band`, as :meth:`ModalSystem.stiffness
    <flexarm.modal.system.ModalSystem.stiffness>`).
    """
    pieces, step, fixed = _protocol(system, kin, terms, parts, compiled)
    loop = None
    if compiled:                                    # the driver's compiled lagged step, C1's tangent the system's
        from .kernels import lagged_newmark, lagged_newmark_fixed
        loop = protocol.Loop((lagged_newmark, lagged_newmark_fixed), (), 2 * system.basis.n - 1)
    return protocol.stepper(kin, pieces, step, fixed, loop)


def forces(system, kin, X, V, A, terms=None, parts=PARTS, compiled=True):
    """The generalized force of the terms beyond first order (docs/theory.md 8.3-8.4).

    Parameters
    ----------
    system : ModalSystem
        Its basis, case (arm, beam_weight), ``moving`` and ``axial_inertia`` (chi_A in C2's N0).
    kin : Kinematics
        The prescribed motion at nt times.
    X, V, A : ndarray, shape (nt, n_dof)
        z = [p; q] (m), z' (m/s), z'' (m/s^2) at those times (or one state for every time, or
        one time for every state); A enters only through C3.
    terms : sequence of str, optional
        Any subset of :data:`~flexarm.arm.terms.TERMS` (default ``system.terms``).
    parts : sequence of {'beam', 'mass'}
        The rho A integrals (and C1's EI), and the point terms of the mass at s; C2's beam part
        is its integral with N0's beam terms, its mass part with N0's [x < s] mass terms.
    compiled : bool
        The compiled :func:`~flexarm.modal.kernels.step_force`, or (False) the same function
        interpreted by Python (numpy arithmetic, no fastmath; for debugging, and the tests'
        check of the compilation).

    Returns
    -------
    ndarray, shape (nt, n_dof)
        Q, on the side of F (``M z'' + C z' + K z + F + Q = 0``), N.
    """
    return protocol.evaluate(kin, X, V, A, *_protocol(system, kin, terms, parts, compiled))


def curvature_stiffness(system, x):
    """The tangent dC1/dz (2n, 2n) of the curvature term C1 (docs/theory.md 8.4) at z = x (2n,):
    C1 = dE/dz with E = EI/2 int (v'v'' + w'w'')^2, so the tangent is EI int (g g^T + kappa
    (phi' phi''^T + phi'' phi'^T) per direction), kappa = v'v'' + w'w'', g_c = phi'' z_c' + phi' z_c''
    the rows of d kappa / dz; C1 is cubic, so the tangent times z is 3 C1(z). The dense form of
    the band of :func:`~flexarm.modal.kernels.curvature_band`, which the step adds."""
    from ..timestep.banded import dense_from_band
    from .kernels import curvature_band

    tab, flat = system.tables, lambda a: np.ascontiguousarray(a, dtype=float)
    band, _ = curvature_band(by_function(tab.d1), by_function(tab.d2), flat(tab.w), float(system.case.arm.EI_z),
                             flat(x))
    return dense_from_band(band[None], (band.shape[1] - 1) // 2)[0]
