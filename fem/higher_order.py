"""The terms beyond first order in the deflections (docs/theory.md 8.2-8.4) on the Hermite mesh.

Every term is a weak-form integral along the arm plus rows at the mass, evaluated in O(N)
(docs/theory.md 8.3, "FEM"): v, w, their slopes and rates at the Gauss points of each
element; the foreshortening u and its rates as running integrals from the root; the axial
forces N1 (P) and N2 (C3) as running integrals from the tip; then

    int (N1 + N2 + N0 a/2) (v' dv' + w' dw') + int rho A (a_y2 dv + a_z2 dw) + C1's bending

with the mass's share of N1, N2, N0 on [0, s] and its rows at s, and a tip mass's the same at
s = L (docs/theory.md 9.5; the hub radius enters through N0 alone). Each element carries
:data:`GAUSS` points, and a running integral inside an element is the exact integral of the
polynomial through its values there (:attr:`Quadrature.to_point`): for the cubic Hermite fields
the integrands are of degree <= 10 and the running integrands of degree <= 5, all exact.

Each term is written once, for one time, in :func:`flexarm.fem.kernels.step_force`; this module
gives it what it reads: the mesh's rule and Hermite functions (:func:`quadrature`), the
kinematics-only :class:`Pieces` of each time (:func:`pieces`, :func:`layout`), the constants and
switches (:func:`switches`), and calls it through the protocol of :mod:`flexarm.arm.terms`: step
by step in the time loop (:func:`stepper`), at every time of a batch for the reference
:func:`forces`.

The generalized force Q (n_dof,) is on the side of F: ``M a + C v + K x + F + Q = 0``.
"""

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ..arm import terms as protocol
from ..arm.terms import PARTS, TERMS
from . import points

#: Gauss points per element: exact to degree 11. The integrands are of degree <= 10 (C2's
#: N0 a v' dv', C3's N2 v' dv'), the running integrands of degree <= 5 (C3's u_tt - Wa^2 u).
GAUSS = 6
#: Gauss points per element of C1's tangent: exact to degree 7, its integrand's degree 6 (EI
#: (g g^T + kappa (N' N''^T + N'' N'^T)), g and kappa cubic).
TANGENT_GAUSS = 4


class Quadrature(NamedTuple):
    """The Gauss rule on every element and the Hermite basis there (n_e elements, q = GAUSS).

    x : (n_e, q)
        The points (m).
    B : (n_e, 3 q, 4)
        The element's four Hermite functions at the points: values, slopes, curvatures stacked.
    BT : (n_e, 4, 3 q)
        B transposed and times the weights (m): int (.) N_k dx, int (.) N_k' dx, int (.) N_k'' dx.
    axial : (2, n_e, q)
        (L^2 - x^2)/2 and -(L - x) at the points (m^2, m): the beam's axial force per unit
        rho A Wa^2 and rho A g sin(theta) (docs/theory.md 3.1, Fx).
    to_point, from_point : (n_e, q + 1, q)
        ``int_{x_e}^{x_i} l_k dx`` and ``int_{x_i}^{x_e+1} l_k dx`` at the points x_i for the
        Lagrange polynomials l_k through them, exact to degree q - 1, then the weights
        (``int_e l_k dx``): one product gives the running integral inside each element and
        the element's whole integral.
    rule, weights : (q,)
        The rule on [0, 1].
    """

    x: np.ndarray
    B: np.ndarray
    BT: np.ndarray
    axial: np.ndarray
    to_point: np.ndarray
    from_point: np.ndarray
    rule: np.ndarray
    weights: np.ndarray


@lru_cache(maxsize=8)
def quadrature(mesh):
    """The :class:`Quadrature` of a :class:`~flexarm.fem.mesh.Mesh`."""
    leg = np.polynomial.legendre
    t, w = leg.leggauss(GAUSS)
    rule, weights = (t + 1) / 2, w / 2
    # l_k's Legendre coefficients in 2 xi - 1 (column k); int_0^xi l_k = 1/2 int_-1^(2 xi - 1) l_k
    coef = np.linalg.inv(leg.legvander(t, GAUSS - 1))
    to_point = np.stack([leg.legval(t, leg.legint(coef[:, k], lbnd=-1)) / 2 for k in range(GAUSS)], 1)
    h = np.diff(mesh.nodes)[:, None, None]
    x = mesh.nodes[:-1, None] + h[:, :, 0] * rule
    shapes = points.shape(mesh, x.ravel(), np.repeat(np.arange(mesh.n_elements), GAUSS))
    B = np.concatenate([f.reshape(mesh.n_elements, GAUSS, 4) for f in shapes], 1)
    BT = np.swapaxes(B, 1, 2) * np.tile(h[:, :, 0] * weights, 3)[:, None, :]
    whole = np.broadcast_to(weights, (1, GAUSS))
    axial = np.stack([(mesh.L**2 - x**2) / 2, -(mesh.L - x)])
    return Quadrature(x, B, BT, axial, h * np.concatenate([to_point, whole]), h * np.concatenate([whole - to_point, whole]),
                      rule, weights)


class Pieces(NamedTuple):
    """What the terms take of the kinematics at nt times, each array's first axis the time.

    axial : (nt, 2, 2)
        a_x1 = sum of axial[:, k, d] times (v, w)[d] (k = 0) or their rates (k = 1) (docs/theory.md
        8.2): rows (wx wy - wz', wx wz + wy') and (-2 wz, 2 wy).
    transverse : (nt, 2, 2)
        (a_y2, a_z2) = (u, u_t) @ transverse (8.2): rows (wz' + wx wy, wx wz - wy') and (2 wz, -2 wy).
    Wa2, ds, dds : (nt,)
        omega_y^2 + omega_z^2 (1/s^2), s' (m/s), s'' (m/s^2).
    N0 : (nt, 2)
        The beam's share of N0 = Fx - chi_A [x < s] m s'' (8.4, 9.2): rho A Wa^2 and rho A (g
        sin(theta) - Wa^2 r_h) (N/m^2, N/m), the factors of :attr:`Quadrature.axial` ((L^2 - x^2)/2
        and -(L - x): the hub radius's share rho A Wa^2 r_h (L - x) is of the weight's shape).
    N0_mass : (nt,)
        The mass's share on [0, s] (N): m (Wa^2 (r_h + s) - chi_A s'') - m g sin(theta), its inertia
        dropped for a moving load.
    N0_tip : (nt,)
        The tip mass's share on the whole arm (N): M_t (Wa^2 (r_h + L) - g sin(theta)).
    cells : (nt,)
        The element holding the mass (:func:`flexarm.fem.points.at_mass`).
    at : (nt, 3 + GAUSS, 4)
        Its Hermite functions at s (values, slopes, curvatures), then their slopes at the
        Gauss points of its part [x_c, s].
    dy : (nt, GAUSS)
        Those points' weights (m).
    """

    axial: np.ndarray
    transverse: np.ndarray
    Wa2: np.ndarray
    ds: np.ndarray
    dds: np.ndarray
    N0: np.ndarray
    N0_mass: np.ndarray
    N0_tip: np.ndarray
    cells: np.ndarray
    at: np.ndarray
    dy: np.ndarray


def pieces(system, kin):
    """The :class:`Pieces` of a :class:`~flexarm.fem.system.FemSystem` at kinematics ``kin``."""
    arm, mesh, quad = system.case.arm, system.mesh, quadrature(system.mesh)
    S, Cs = np.sin(kin.theta), np.cos(kin.theta)
    wx, wy, wz = -kin.dalpha * S, -kin.dtheta, -kin.dalpha * Cs                       # docs/theory.md 8
    dwy, dwz = -kin.ddtheta, -kin.ddalpha * Cs + kin.dalpha * kin.dtheta * S
    axial = np.stack([np.stack([wx * wy - dwz, wx * wz + dwy], 1), np.stack([-2 * wz, 2 * wy], 1)], 1)   # 8.2 a_x1
    transverse = np.stack([np.stack([dwz + wx * wy, wx * wz - dwy], 1), np.stack([2 * wz, -2 * wy], 1)], 1)
    Wa2 = wy**2 + wz**2
    m_i = arm.m if system.moving == "mass" else 0.0          # the mass's inertia; its weight stays
    chi_A = 1.0 if system.axial_inertia else 0.0
    g_b = arm.g if system.case.beam_weight else 0.0
    r_h = arm.hub_radius
    N0 = arm.rho_A * np.stack([Wa2, g_b * S - Wa2 * r_h], 1)                              # 9.2 Fx, beam
    N0_mass = m_i * (Wa2 * (kin.s + r_h) - chi_A * kin.dds) - arm.m * arm.g * S                         # 8.4 C2
    N0_tip = arm.tip_mass * (Wa2 * (r_h + arm.L) - arm.g * S)
    cells, f, f1, f2 = points.at_mass(mesh, kin.s)
    start = mesh.nodes[cells]
    y = start[:, None] + (kin.s - start)[:, None] * quad.rule
    part = points.shape(mesh, y.ravel(), np.repeat(cells, GAUSS))[1].reshape(len(cells), GAUSS, 4)
    at = np.concatenate([f[:, None], f1[:, None], f2[:, None], part], 1)
    dy = (kin.s - start)[:, None] * quad.weights
    return Pieces(axial, transverse, Wa2, kin.ds, kin.dds, N0, N0_mass, N0_tip, cells, at, dy)


def forces(system, kin, X, V, A, terms=None, parts=PARTS, compiled=True):
    """The generalized force of the terms beyond first order (docs/theory.md 8.3-8.4).

    Parameters
    ----------
    system : FemSystem
    kin : Kinematics
        The motion at nt times.
    X, V, A : ndarray, shape (nt, n_dof)
        The unknowns (m, rad; :mod:`flexarm.fem.layout`), their rates and accelerations (A
        enters only through C3); or one state for every time, or one time for every state.
    terms : sequence of str, optional
        Any of :data:`flexarm.arm.terms.TERMS`; default ``system.terms``.
    parts : sequence of {'beam', 'mass'}
        The beam's integrals (rho A, and C1's EI; C2 with N0's beam share), and the point bodies':
        the mass's rows at s and share on [0, s] (C2 with N0's [x < s] share), and the tip mass's,
        the same at s = L on the whole arm (docs/theory.md 9.5).
    compiled : bool
        The compiled :func:`~flexarm.fem.kernels.step_force`, or (False) the same function
        interpreted by Python (numpy arithmetic; for debugging, and the tests' check of the
        compilation).

    Returns
    -------
    ndarray, shape (nt, n_dof)
        Q (N, N m) on the side of F: ``M a + C v + K x + F + Q = 0``.
    """
    terms, parts = _terms(system, terms, parts)
    if not terms or not parts:
        X, V, A = (np.atleast_2d(np.asarray(Y, float)) for Y in (X, V, A))
        return np.zeros((max(len(kin.s), len(X), len(V), len(A)), X.shape[1]))
    return protocol.evaluate(kin, X, V, A, *_protocol(system, terms, parts, compiled))


def curvature_stiffness(system, x, u):
    """The tangent dC1/dx of the curvature term C1 (docs/theory.md 8.4) at x (n_dof,), as a band
    (n_dof, 2u + 1) of the operators' stacks (entry [j, k] is row j + k - u of column j), and its
    product with x: :func:`~flexarm.fem.kernels.curvature_band` (:func:`compiled_stiffness` per step).

    C1 = dE/dx with E = EI/2 int (v'v'' + w'w'')^2: per element, EI int (g g^T + kappa (N' N''^T +
    N'' N'^T) per direction), kappa = v'v'' + w'w'', g = d kappa / dx = N'' v' + N' v'' (and w);
    C1 is cubic in x, so the tangent times x is 3 C1(x).
    """
    return _stiffness(system, u)(0, x)


def _terms(system, terms, parts):
    """``terms`` (default ``system.terms``) and ``parts`` checked (:func:`flexarm.arm.terms.check_terms`)."""
    return protocol.check_terms(system.case.arm, system.terms if terms is None else terms, parts)


def layout(pc):
    """The :class:`Pieces` ``pc`` (nt times) as the contiguous arrays that
    :func:`~flexarm.fem.kernels.step_force` takes: the rates (nt, 14) in the order of
    :data:`~flexarm.fem.kernels.RATES` (nt, 15), the cells (nt,, int64), ``at`` (nt, 3 + GAUSS, 4) and
    ``dy`` (nt, GAUSS)."""
    nt = len(pc.cells)
    rates = np.column_stack([pc.axial.reshape(nt, 4), pc.transverse.reshape(nt, 4), pc.Wa2, pc.ds, pc.dds,
                             pc.N0, pc.N0_mass, pc.N0_tip])
    flat = lambda y: np.ascontiguousarray(y, dtype=float)
    return flat(rates), np.ascontiguousarray(pc.cells, dtype=np.int64), flat(pc.at), flat(pc.dy)


def switches(system, terms, parts):
    """The constants (float64) and switches (int64) of :func:`~flexarm.fem.kernels.step_force`,
    in the order of its :data:`~flexarm.fem.kernels.CONSTANTS` and
    :data:`~flexarm.fem.kernels.SWITCHES`."""
    from .kernels import CONSTANTS, SWITCHES

    arm = system.case.arm
    c = dict(rA=arm.rho_A, EI=arm.EI_z, m_i=arm.m if system.moving == "mass" else 0.0, M_t=arm.tip_mass)
    on = {name: name in terms for name in TERMS}
    on.update(beam="beam" in parts, mass="mass" in parts)
    return np.array([c[name] for name in CONSTANTS], float), np.array([on[name] for name in SWITCHES], np.int64)


def _protocol(system, terms, parts, compiled=True):
    """The pieces, the step and its fixed arguments of :mod:`flexarm.arm.terms` for ``terms``
    and ``parts``: :func:`layout` of :func:`pieces`, :func:`~flexarm.fem.kernels.step_force`
    (``.py_func`` unless ``compiled``), the mesh's tables and :func:`switches`."""
    from .kernels import step_force                 # numba: imported, and compiled or loaded, on first use

    quad = quadrature(system.mesh)
    flat = lambda y: np.ascontiguousarray(y, dtype=float)
    fixed = tuple(flat(t) for t in (quad.B, quad.BT, quad.axial, quad.to_point, quad.from_point))
    fixed = fixed + switches(system, terms, parts)
    return lambda kin: layout(pieces(system, kin)), step_force if compiled else step_force.py_func, fixed


def stepper(system, kin, terms=None, parts=PARTS, compiled=True):
    """The per-step force of :func:`forces` over the nt times of ``kin``: ``force(i, x, v, a)
    -> Q (n_dof,)`` at time i for the state x, v, a (n_dof,) each.

    :func:`flexarm.arm.terms.stepper`: the kinematics-only :func:`pieces` computed a block of
    times at a time, each call one call of the compiled :func:`~flexarm.fem.kernels.step_force`,
    which does only the state's products (``compiled`` as in :func:`forces`). Compiled, it
    carries :func:`~flexarm.fem.kernels.lagged_newmark`, which the driver runs a block of steps a
    call (with C1's tangent :func:`~flexarm.fem.kernels.curvature_band` at the half-bandwidth
    :data:`~flexarm.fem.layout.HALF_BAND`, as :meth:`FemSystem.stiffness
    <flexarm.fem.system.FemSystem.stiffness>`).
    """
    terms, parts = _terms(system, terms, parts)
    if not terms or not parts:
        n_dof = system.n_dof
        return lambda i, x, v, a: np.zeros(n_dof)
    pieces, step, fixed = _protocol(system, terms, parts, compiled)
    loop = None
    if compiled:                                    # the driver's compiled lagged step, C1's tangent the system's
        from .kernels import lagged_newmark, lagged_newmark_fixed
        from .layout import HALF_BAND
        loop = protocol.Loop((lagged_newmark, lagged_newmark_fixed), tangent_tables(system) + (HALF_BAND,), HALF_BAND)
    return protocol.stepper(kin, pieces, step, fixed, loop)


def compiled_stiffness(system, u, compiled=True):
    """:func:`curvature_stiffness` per step, compiled: ``stiffness(i, x) -> (band, band x)`` (the
    band (n_dof, 2u + 1)), one call of :func:`~flexarm.fem.kernels.curvature_band` a step
    (``compiled`` as in :func:`forces`)."""
    return _stiffness(system, u, compiled)


def _stiffness(system, u, compiled=True):
    """The per-step C1 tangent of :func:`compiled_stiffness` and :func:`curvature_stiffness`."""
    from .kernels import curvature_band

    band = curvature_band if compiled else curvature_band.py_func
    S1, S2, W = tangent_tables(system)
    return lambda i, x: band(S1, S2, W, u, np.ascontiguousarray(x, dtype=float))


def tangent_tables(system):
    """What C1's tangent (:func:`~flexarm.fem.kernels.curvature_band`) integrates with, the
    elements on the last axis, at :data:`TANGENT_GAUSS` points of each element: the Hermite
    functions' slopes and curvatures there (q, 4, n_e each; 1/m, 1/m^2 per unit DOF) and EI times
    the points' weights (q, n_e), N m^3."""
    S1, S2, weights = tangent_rule(system.mesh)
    return S1, S2, float(system.case.arm.EI_z) * weights


@lru_cache(maxsize=8)
def tangent_rule(mesh):
    """:func:`tangent_tables` of a :class:`~flexarm.fem.mesh.Mesh` but the weights' EI."""
    t, w = np.polynomial.legendre.leggauss(TANGENT_GAUSS)
    h = np.diff(mesh.nodes)
    x = mesh.nodes[:-1, None] + h[:, None] * (t + 1) / 2
    _, slope, curvature = points.shape(mesh, x.ravel(), np.repeat(np.arange(mesh.n_elements), TANGENT_GAUSS))
    table = lambda f: np.ascontiguousarray(f.reshape(mesh.n_elements, TANGENT_GAUSS, 4).transpose(1, 2, 0))
    return table(slope), table(curvature), np.ascontiguousarray((h[:, None] * w / 2).T)
