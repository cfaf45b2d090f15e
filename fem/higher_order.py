"""The terms beyond first order in the deflections (docs/theory.md 8.2-8.4) on the Hermite mesh.

Every term is a weak-form integral along the arm plus rows at the mass, evaluated in O(N)
(docs/theory.md 8.3, "FEM"): the fields v, w, their slopes and rates at the Gauss points of
each element, the foreshortening u and its rates as running integrals from the root, the axial
forces N1, N2 as running integrals from the tip, then

    int (N1 + N2 + 1/2 N0 a) (v' dv' + w' dw') + int rho A (a_y2 dv + a_z2 dw) + C1's bending

and, for the mass, its share of the axial force on [0, s] and its rows at s. Each element
carries :data:`GAUSS` Gauss points, and a running integral inside an element is the exact
integral of the polynomial through its values there (:func:`quadrature`): exact for the cubic
Hermite fields, whose integrands are of degree <= 10 and whose running integrands of degree <= 5.

The generalized force Q (n_dof,) is on the side of F: ``M a + C v + K x + F + Q = 0``.
"""

from functools import cached_property, lru_cache
from typing import NamedTuple

import numpy as np

from ..arm.errors import ParameterError
from ..arm.system import TERMS
from . import points
from .layout import CLAMPED

#: Gauss points per element: exact to degree 11; the integrands are of degree <= 10 (C2's
#: N0 a v' dv', C3's N2 v' dv'), the running integrands of degree <= 5 (C3's u_tt - Wa^2 u).
GAUSS = 6
PARTS = ("beam", "mass")


class Quadrature(NamedTuple):
    """The Gauss rule on every element, and the basis there.

    x, dx : (n_elements, GAUSS)
        The points (m) and the weights times the element length (m).
    N, N1, N2 : (n_elements, GAUSS, 4)
        The element's Hermite functions, their slopes and curvatures at the points.
    h : (n_elements,)
        The element lengths (m).
    rule : (GAUSS,)
        The points on [0, 1].
    weights : (GAUSS,)
        The weights on [0, 1].
    to_point : (GAUSS, GAUSS)
        ``int_0^{rule_q} l_k`` for the Lagrange polynomials l_k through the points: the running
        integral from the element's left node, exact for an integrand of degree < GAUSS.
    """

    x: np.ndarray
    dx: np.ndarray
    N: np.ndarray
    N1: np.ndarray
    N2: np.ndarray
    h: np.ndarray
    rule: np.ndarray
    weights: np.ndarray
    to_point: np.ndarray


@lru_cache(maxsize=8)
def quadrature(mesh):
    """The :class:`Quadrature` of a :class:`~flexarm.fem.mesh.Mesh`."""
    L = np.polynomial.legendre
    t, w = L.leggauss(GAUSS)
    rule, weights = (t + 1) / 2, w / 2
    # l_k in the Legendre basis of 2 xi - 1, integrated from xi = 0: int_0^xi P_j(2 eta - 1) = int_-1^(2 xi - 1) P_j / 2
    coef = np.linalg.inv(L.legvander(t, GAUSS - 1))                  # column k: l_k's Legendre coefficients
    to_point = np.stack([L.legval(t, L.legint(coef[:, k], lbnd=-1)) / 2 for k in range(GAUSS)], 1)
    h = np.diff(mesh.nodes)
    x = mesh.nodes[:-1, None] + h[:, None] * rule
    cells = np.repeat(np.arange(mesh.n_elements), GAUSS)
    N, N1, N2 = (f.reshape(mesh.n_elements, GAUSS, 4) for f in points.shape(mesh, x.ravel(), cells))
    return Quadrature(x, h[:, None] * weights, N, N1, N2, h, rule, weights, to_point)


class Pieces(NamedTuple):
    """What the terms need of the kinematics at nt times, each array's first axis the time.

    w, dw : (nt, 3)
        The frame's angular velocity omega and its rate omega' (docs/theory.md 8, notation).
    Wa2, S, ds, dds : (nt,)
        omega_y^2 + omega_z^2 (1/s^2), sin(theta), s' (m/s), s'' (m/s^2).
    N0 : (nt, n_elements, GAUSS)
        The beam's share of N0 = Fx - chi_A [x < s] m s'' at the Gauss points (N, tension positive).
    N0_mass : (nt,)
        Its mass's share on [0, s] (N): m (Wa^2 s - chi_A s'') - m g S, the inertia dropped for a load.
    cells : (nt,)
        The element holding the mass (:func:`flexarm.fem.points.at_mass`).
    f, f1, f2 : (nt, 4)
        Its Hermite functions, slopes and curvatures at s.
    left : (nt, n_elements)
        1.0 for the elements left of the mass's, 0.0 else.
    dy, P1 : (nt, GAUSS), (nt, GAUSS, 4)
        The Gauss rule on the part [x_c, s] of the mass's element: weights (m) and slopes there.
    """

    w: np.ndarray
    dw: np.ndarray
    Wa2: np.ndarray
    S: np.ndarray
    ds: np.ndarray
    dds: np.ndarray
    N0: np.ndarray
    N0_mass: np.ndarray
    cells: np.ndarray
    f: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    left: np.ndarray
    dy: np.ndarray
    P1: np.ndarray

    def at(self, i):
        """The pieces of time i alone (first axis of length 1)."""
        return Pieces(*(a[i:i + 1] for a in self))


def pieces(system, kin):
    """The :class:`Pieces` of a :class:`~flexarm.fem.system.FemSystem` at kinematics ``kin``."""
    arm, mesh, quad = system.case.arm, system.mesh, quadrature(system.mesh)
    S, Cs = np.sin(kin.theta), np.cos(kin.theta)
    w = np.stack([-kin.dalpha * S, -kin.dtheta, -kin.dalpha * Cs], 1)                         # docs/theory.md 8
    dw = np.stack([-kin.ddalpha * S - kin.dalpha * kin.dtheta * Cs, -kin.ddtheta,
                   -kin.ddalpha * Cs + kin.dalpha * kin.dtheta * S], 1)
    Wa2 = w[:, 1]**2 + w[:, 2]**2
    m_i = arm.m if system.moving == "mass" else 0.0          # the mass's inertia; its weight stays
    chi_A = 1.0 if system.axial_inertia else 0.0
    g_b = arm.g if system.case.beam_weight else 0.0
    col = lambda a: a[:, None, None]
    x = quad.x[None]
    N0 = arm.rho_A * (col(Wa2) * (arm.L**2 - x**2) / 2 - col(g_b * S) * (arm.L - x))       # 3.1 Fx, beam
    N0_mass = m_i * (Wa2 * kin.s - chi_A * kin.dds) - arm.m * arm.g * S                  # 8.4 C2, [x < s]
    cells, f, f1, f2 = points.at_mass(mesh, kin.s)
    left = (np.arange(mesh.n_elements)[None, :] < cells[:, None]).astype(float)
    start = mesh.nodes[cells]
    y = start[:, None] + (kin.s - start)[:, None] * quad.rule
    P1 = points.shape(mesh, y.ravel(), np.repeat(cells, GAUSS))[1].reshape(len(cells), GAUSS, 4)
    dy = (kin.s - start)[:, None] * quad.weights
    return Pieces(w, dw, Wa2, S, kin.ds, kin.dds, N0, N0_mass, cells, f, f1, f2, left, dy, P1)


@lru_cache(maxsize=8)
def _element_index(n_elements):
    """The coupled index (root included) of element e's DOF k in direction d: (n_elements, 4, 2)."""
    e, k, d = np.meshgrid(np.arange(n_elements), np.arange(4), np.arange(2), indexing="ij")
    return 4 * e + 2 * k + d


class State:
    """The deflection at nt times and what the terms take of it, each computed once, when used.

    Gauss-point fields are (nt, n_elements, GAUSS, 2) with the direction (v, w) last, or
    (nt, n_elements, GAUSS) for scalars; fields at the mass (nt, 2) or (nt,); fields on the
    part [x_c, s] of the mass's element (nt, GAUSS, 2).
    """

    def __init__(self, quad, pc, X, V, A):
        self.quad, self.pc = quad, pc
        self._X, self._V, self._A = X, V, A

    def _elements(self, X):
        """The element DOFs (nt, n_elements, 4, 2) of unknowns X (nt, n_dof)."""
        full = np.concatenate([np.zeros((X.shape[0], CLAMPED)), X], 1)
        return full[:, _element_index(self.quad.h.size)]

    def _at_mass(self, Z):
        """The mass's element's DOFs (nt, 4, 2) of element DOFs Z."""
        return Z[np.arange(Z.shape[0]), self.pc.cells]

    @cached_property
    def Z(self):
        return self._elements(self._X)

    @cached_property
    def Zt(self):
        return self._elements(self._V)

    @cached_property
    def Ztt(self):
        return self._elements(self._A)

    # the fields at the Gauss points: (nt, n_elements, GAUSS, 2)
    value = cached_property(lambda self: self.quad.N @ self.Z)
    slope = cached_property(lambda self: self.quad.N1 @ self.Z)
    curvature = cached_property(lambda self: self.quad.N2 @ self.Z)
    value_t = cached_property(lambda self: self.quad.N @ self.Zt)
    slope_t = cached_property(lambda self: self.quad.N1 @ self.Zt)
    slope_tt = cached_property(lambda self: self.quad.N1 @ self.Ztt)

    # at s: (nt, 2)
    def _point(self, shapes, Z):
        return np.einsum("tk,tkd->td", shapes, self._at_mass(Z))

    value_s = cached_property(lambda self: self._point(self.pc.f, self.Z))
    slope_s = cached_property(lambda self: self._point(self.pc.f1, self.Z))
    curvature_s = cached_property(lambda self: self._point(self.pc.f2, self.Z))
    value_t_s = cached_property(lambda self: self._point(self.pc.f, self.Zt))
    slope_t_s = cached_property(lambda self: self._point(self.pc.f1, self.Zt))

    # on [x_c, s]: (nt, GAUSS, 2)
    slope_p = cached_property(lambda self: self.pc.P1 @ self._at_mass(self.Z))
    slope_t_p = cached_property(lambda self: self.pc.P1 @ self._at_mass(self.Zt))
    slope_tt_p = cached_property(lambda self: self.pc.P1 @ self._at_mass(self.Ztt))

    def to_s(self, gauss, part):
        """int_0^s of a scalar given at the Gauss points (nt, n_elements, GAUSS) and on [x_c, s]
        (nt, GAUSS): (nt,)."""
        whole = np.sum(gauss * self.quad.dx, -1)
        return np.sum(whole * self.pc.left, -1) + np.sum(part * self.pc.dy, -1)

    def from_root(self, f):
        """int_0^x f dx at the Gauss points of f given there (nt, n_elements, GAUSS)."""
        whole = np.sum(f * self.quad.dx, -1)
        before = np.cumsum(whole, -1) - whole
        return before[..., None] + self.quad.h[:, None] * (f @ self.quad.to_point.T)

    def from_tip(self, f):
        """int_x^L f dx at the Gauss points of f given there (nt, n_elements, GAUSS)."""
        whole = np.sum(f * self.quad.dx, -1)
        after = np.sum(whole, -1, keepdims=True) - np.cumsum(whole, -1)
        return after[..., None] + self.quad.h[:, None] * (f @ (self.quad.weights[None, :] - self.quad.to_point).T)

    # the foreshortening and its rates (docs/theory.md 8.1, 8.4)
    a = cached_property(lambda self: np.sum(self.slope**2, -1))                          # v'^2 + w'^2
    a_p = cached_property(lambda self: np.sum(self.slope_p**2, -1))
    a_s = cached_property(lambda self: np.sum(self.slope_s**2, -1))
    u = cached_property(lambda self: -0.5 * self.from_root(self.a))
    u_t = cached_property(lambda self: -self.from_root(np.sum(self.slope * self.slope_t, -1)))
    u_s = cached_property(lambda self: -0.5 * self.to_s(self.a, self.a_p))

    @cached_property
    def Du(self):
        """D u_s = u_t(s) - s'/2 a(s) (docs/theory.md 8.1): (nt,)."""
        u_t = -self.to_s(np.sum(self.slope * self.slope_t, -1), np.sum(self.slope_p * self.slope_t_p, -1))
        return u_t - 0.5 * self.pc.ds * self.a_s

    def _tt(self, slope, slope_t, slope_tt):
        return np.sum(slope * slope_tt + slope_t**2, -1)

    @cached_property
    def u_tt(self):
        """u_tt = -int_0^x (v' v_tt' + w' w_tt' + v_t'^2 + w_t'^2) (docs/theory.md 8.4)."""
        return -self.from_root(self._tt(self.slope, self.slope_t, self.slope_tt))

    @cached_property
    def D2u(self):
        """D^2 u_s = u_tt(s) + 2 s' u_xt + s'' u_x + s'^2 u_xx at s (docs/theory.md 8.4): (nt,)."""
        pc = self.pc
        u_tt = -self.to_s(self._tt(self.slope, self.slope_t, self.slope_tt),
                          self._tt(self.slope_p, self.slope_t_p, self.slope_tt_p))
        u_xt = -np.sum(self.slope_s * self.slope_t_s, -1)
        u_xx = -np.sum(self.slope_s * self.curvature_s, -1)
        return u_tt + 2 * pc.ds * u_xt - 0.5 * pc.dds * self.a_s + pc.ds**2 * u_xx

    def a_x1(self, value, value_t):
        """a_x1 = 2 (wy w_t - wz v_t) + (wy' w - wz' v) + wx (wy v + wz w) (docs/theory.md 8.2) of
        (v, w) and their rates (..., 2), the coefficients broadcast on the time axis."""
        shape = (-1,) + (1,) * (value.ndim - 2)
        (wx, wy, wz), (_, dwy, dwz) = (self.pc.w.T.reshape((3,) + shape), self.pc.dw.T.reshape((3,) + shape))
        v, w, v_t, w_t = value[..., 0], value[..., 1], value_t[..., 0], value_t[..., 1]
        return 2 * (wy * w_t - wz * v_t) + (dwy * w - dwz * v) + wx * (wy * v + wz * w)

    def transverse(self, u, u_t):
        """(a_y2, a_z2) = (2 wz u_t + (wz' + wx wy) u, -2 wy u_t + (wx wz - wy') u) (docs/theory.md
        8.2), stacked on a last axis."""
        shape = (-1,) + (1,) * (u.ndim - 1)
        (wx, wy, wz), (_, dwy, dwz) = (self.pc.w.T.reshape((3,) + shape), self.pc.dw.T.reshape((3,) + shape))
        return np.stack([2 * wz * u_t + (dwz + wx * wy) * u, -2 * wy * u_t + (wx * wz - dwy) * u], -1)


class Accumulator:
    """A generalized force built from weak-form densities, then assembled (:meth:`vector`).

    Beam densities at the Gauss points (nt, n_elements, GAUSS, 2) on the test functions'
    values, slopes and curvatures; the mass's, the slope density of its share on [0, s]
    (given at the Gauss points and on [x_c, s]) and its rows at s on the values (nt, 2).
    """

    def __init__(self, quad, pc):
        self.quad, self.pc = quad, pc
        self.beam = [0.0, 0.0, 0.0]                 # on dv, dv', dv''
        self.part, self.point = 0.0, 0.0

    def add(self, order, density):
        """int density (d^order/dx^order) (dv, dw) dx over the arm."""
        self.beam[order] = self.beam[order] + density * self.quad.dx[..., None]

    def add_to_s(self, gauss, part):
        """int_0^s density (dv', dw') dx, the density at the Gauss points and on [x_c, s]."""
        self.beam[1] = self.beam[1] + gauss * (self.quad.dx[None] * self.pc.left[..., None])[..., None]
        self.part = self.part + part * self.pc.dy[..., None]

    def add_at_s(self, rows):
        """rows (nt, 2) times (dv, dw) at s."""
        self.point = self.point + rows

    def vector(self, nt):
        """The assembled force (nt, n_dof)."""
        quad, pc = self.quad, self.pc
        E = np.zeros((nt,) + quad.N.shape[:1] + (4, 2))
        for shapes, density in zip((quad.N, quad.N1, quad.N2), self.beam):
            if not np.isscalar(density):
                E += np.swapaxes(shapes, -1, -2) @ density
        local = np.swapaxes(pc.P1, -1, -2) @ self.part if not np.isscalar(self.part) else 0.0
        if not np.isscalar(self.point):
            local = local + pc.f[:, :, None] * self.point[:, None, :]
        E[np.arange(nt), pc.cells] += local
        out = np.zeros((nt, 4 * (E.shape[1] + 1)))
        out[:, :-4] += E[:, :, :2].reshape(nt, -1)          # the element's left node ...
        out[:, 4:] += E[:, :, 2:].reshape(nt, -1)           # ... and its right node
        return out[:, CLAMPED:]


def _P(st, acc, arm, m_i, parts):
    """P: int N1 (v' dv' + w' dw'), N1 = -rho A int_x^L a_x1 - [x < s] m a_m1 (docs/theory.md 8.2)."""
    if "beam" in parts:
        N1 = -arm.rho_A * st.from_tip(st.a_x1(st.value, st.value_t))
        acc.add(1, N1[..., None] * st.slope)
    if "mass" in parts:
        Dv = st.value_t_s + st.pc.ds[:, None] * st.slope_s                              # 8.1: D v, D w
        c = (-m_i * st.a_x1(st.value_s, Dv))
        acc.add_to_s(c[:, None, None, None] * st.slope, c[:, None, None] * st.slope_p)


def _Y(st, acc, arm, m_i, parts):
    """Y: int rho A (a_y2 dv + a_z2 dw) + m (a_my2 dv_s + a_mz2 dw_s) (docs/theory.md 8.2)."""
    if "beam" in parts:
        acc.add(0, arm.rho_A * st.transverse(st.u, st.u_t))
    if "mass" in parts:
        acc.add_at_s(m_i * st.transverse(st.u_s, st.Du))


def _C1(st, acc, arm, m_i, parts):
    """C1: int EI (v'v'' + w'w'') (v'' dv' + v' dv'' + w'' dw' + w' dw'') (docs/theory.md 8.4)."""
    if "beam" in parts:
        kappa = arm.EI_z * np.sum(st.slope * st.curvature, -1)[..., None]
        acc.add(1, kappa * st.curvature)
        acc.add(2, kappa * st.slope)


def _C2(st, acc, arm, m_i, parts):
    """C2: 1/2 int N0 a (v' dv' + w' dw'), N0 = Fx - chi_A [x < s] m s'' (docs/theory.md 8.4)."""
    if "beam" in parts:
        acc.add(1, (0.5 * st.pc.N0 * st.a)[..., None] * st.slope)
    if "mass" in parts:
        c = 0.5 * st.pc.N0_mass
        acc.add_to_s((c[:, None, None] * st.a)[..., None] * st.slope, (c[:, None] * st.a_p)[..., None] * st.slope_p)


def _C3(st, acc, arm, m_i, parts):
    """C3: int N2 (v' dv' + w' dw'), N2 = -rho A int_x^L (u_tt - Wa^2 u) - [x < s] m (D^2 u_s - Wa^2 u_s)
    (docs/theory.md 8.2, 8.4)."""
    Wa2 = st.pc.Wa2
    if "beam" in parts:
        N2 = -arm.rho_A * st.from_tip(st.u_tt - Wa2[:, None, None] * st.u)
        acc.add(1, N2[..., None] * st.slope)
    if "mass" in parts:
        c = -m_i * (st.D2u - Wa2 * st.u_s)
        acc.add_to_s(c[:, None, None, None] * st.slope, c[:, None, None] * st.slope_p)


TERM_FORCES = {"P": _P, "Y": _Y, "C1": _C1, "C2": _C2, "C3": _C3}


def check(system, terms, parts):
    """``terms`` and ``parts`` checked: two tuples, or ParameterError."""
    terms, parts = tuple(terms), tuple(parts)
    for name, given, allowed in (("terms", terms, TERMS), ("parts", parts, PARTS)):
        bad = [t for t in given if t not in allowed]
        if bad:
            raise ParameterError(name, bad[0], "one of " + ", ".join(allowed))
    arm = system.case.arm
    if "C1" in terms and arm.EI_y != arm.EI_z:
        raise ParameterError("terms", "C1", f"without C1 when EI_y = {arm.EI_y:g} != EI_z = {arm.EI_z:g} "
                             "(its curvature term assumes one bending stiffness)")
    return terms, parts


def evaluate(system, pc, X, V, A, terms, parts=PARTS):
    """The force of ``terms`` for pieces ``pc`` (:func:`pieces`) and states X, V, A (nt, n_dof):
    (nt, n_dof), unchecked (see :func:`forces`)."""
    quad, arm = quadrature(system.mesh), system.case.arm
    m_i = arm.m if system.moving == "mass" else 0.0
    st, acc = State(quad, pc, X, V, A), Accumulator(quad, pc)
    for name in terms:
        TERM_FORCES[name](st, acc, arm, m_i, parts)
    return acc.vector(X.shape[0])


def forces(system, kin, X, V, A, terms=None, parts=PARTS):
    """The generalized force of the terms beyond first order (docs/theory.md 8.3-8.4).

    Parameters
    ----------
    system : FemSystem
    kin : Kinematics
        The motion at nt times.
    X, V, A : ndarray, shape (nt, n_dof)
        The unknowns (m, rad), their rates and accelerations (A enters only through C3).
    terms : sequence of str, optional
        Of :data:`flexarm.arm.system.TERMS`; default ``system.terms``.
    parts : sequence of {'beam', 'mass'}
        The rho A integrals (and C1's bending), and the mass's point and [0, s] terms.

    Returns
    -------
    ndarray, shape (nt, n_dof)
        Q (N, N m) on the side of F: ``M a + C v + K x + F + Q = 0``.
    """
    terms, parts = check(system, system.terms if terms is None else terms, parts)
    X, V, A = (np.atleast_2d(np.asarray(Y, float)) for Y in (X, V, A))
    if not terms or not parts:
        return np.zeros(X.shape)
    return evaluate(system, pieces(system, kin), X, V, A, terms, parts)
