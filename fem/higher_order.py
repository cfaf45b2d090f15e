"""The terms beyond first order in the deflections (docs/theory.md 8.2-8.4) on the Hermite mesh.

Every term is a weak-form integral along the arm plus rows at the mass, evaluated in O(N)
(docs/theory.md 8.3, "FEM"): v, w, their slopes and rates at the Gauss points of each
element; the foreshortening u and its rates as running integrals from the root; the axial
forces N1 (P) and N2 (C3) as running integrals from the tip; then

    int (N1 + N2 + N0 a/2) (v' dv' + w' dw') + int rho A (a_y2 dv + a_z2 dw) + C1's bending

with the mass's share of N1, N2, N0 on [0, s] and its rows at s. Each element carries
:data:`GAUSS` points, and a running integral inside an element is the exact integral of the
polynomial through its values there (:attr:`Quadrature.to_point`): for the cubic Hermite fields
the integrands are of degree <= 10 and the running integrands of degree <= 5, all exact.

The generalized force Q (n_dof,) is on the side of F: ``M a + C v + K x + F + Q = 0``.
"""

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ..arm.errors import ParameterError
from ..arm.system import TERMS
from . import points
from .layout import CLAMPED

#: Gauss points per element: exact to degree 11. The integrands are of degree <= 10 (C2's
#: N0 a v' dv', C3's N2 v' dv'), the running integrands of degree <= 5 (C3's u_tt - Wa^2 u).
GAUSS = 6
#: The parts of a term: the beam's integrals (rho A, and C1's EI) and the mass's terms.
PARTS = ("beam", "mass")
VALUE, SLOPE, CURVATURE = 0, 1, 2
X, V, A = 0, 1, 2            # the state's displacement, rate and acceleration, on a last axis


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
        The beam's share of N0 = Fx - chi_A [x < s] m s'' (8.4): rho A Wa^2 and rho A g sin(theta)
        (N/m^2, N/m), the factors of :attr:`Quadrature.axial`.
    N0_mass : (nt,)
        The mass's share on [0, s] (N): m (Wa^2 s - chi_A s'') - m g sin(theta), its inertia
        dropped for a moving load.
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
    cells: np.ndarray
    at: np.ndarray
    dy: np.ndarray

    def at_time(self, i):
        """The pieces of time i alone (first axes of length 1)."""
        return Pieces(*(a[i:i + 1] for a in self))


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
    N0 = arm.rho_A * np.stack([Wa2, g_b * S], 1)                                          # 3.1 Fx, beam
    N0_mass = m_i * (Wa2 * kin.s - chi_A * kin.dds) - arm.m * arm.g * S                                 # 8.4 C2
    cells, f, f1, f2 = points.at_mass(mesh, kin.s)
    start = mesh.nodes[cells]
    y = start[:, None] + (kin.s - start)[:, None] * quad.rule
    part = points.shape(mesh, y.ravel(), np.repeat(cells, GAUSS))[1].reshape(len(cells), GAUSS, 4)
    at = np.concatenate([f[:, None], f1[:, None], f2[:, None], part], 1)
    dy = (kin.s - start)[:, None] * quad.weights
    return Pieces(axial, transverse, Wa2, kin.ds, kin.dds, N0, N0_mass, cells, at, dy)


@lru_cache(maxsize=8)
def _element_index(n_elements):
    """The coupled index (root included) of element e's DOF k in direction d: (n_elements, 4, 2)."""
    e, k, d = np.meshgrid(np.arange(n_elements), np.arange(4), np.arange(2), indexing="ij")
    return 4 * e + 2 * k + d


def _from_root(quad, f):
    """int_0^x f at the Gauss points, f given there (nt, n_e, GAUSS, k), and the whole elements'
    integrals before each element (nt, n_e, 1, k)."""
    inside = quad.to_point @ f
    whole = inside[:, :, -1:]
    before = np.cumsum(whole, 1) - whole
    return inside[:, :, :-1] + before, before


def _from_tip(quad, f):
    """int_x^L f at the Gauss points, f given there (nt, n_e, GAUSS, k)."""
    inside = quad.from_point @ f
    whole = inside[:, :, -1:]
    return inside[:, :, :-1] + (np.sum(whole, 1, keepdims=True) - np.cumsum(whole, 1))


def _dot(f, i, j):
    """v_i v_j + w_i w_j of fields f (x/v/a, direction, ...)."""
    return f[i, 0] * f[j, 0] + f[i, 1] * f[j, 1]


def _fields(quad, pc, X_, V_, A_):
    """The fields of the states X_, V_, A_ (nt, n_dof), contiguous with the time and space axes
    last: at the Gauss points (3, 3, 2, nt, n_e, GAUSS), [derivative, x/v/a, direction (v, w)];
    at s (3, 3, 2, nt), [value/slope/curvature, x/v/a, direction]; the slopes on [x_c, s]
    (3, 2, nt, GAUSS)."""
    nt, n_e = X_.shape[0], len(quad.x)
    full = np.zeros((nt, X_.shape[1] + CLAMPED, 3))
    full[:, CLAMPED:] = np.stack([X_, V_, A_], -1)
    Z = full[:, _element_index(n_e)].reshape(nt, n_e, 4, 6)                       # (direction, x/v/a) last
    field = (quad.B @ Z).reshape(nt, n_e, 3, GAUSS, 2, 3).transpose(2, 5, 4, 0, 1, 3)
    at = (pc.at @ Z[np.arange(nt), pc.cells]).reshape(nt, 3 + GAUSS, 2, 3)
    return (np.ascontiguousarray(field), np.ascontiguousarray(at[:, :3].transpose(1, 3, 2, 0)),
            np.ascontiguousarray(at[:, 3:].transpose(3, 2, 0, 1)))


def _assemble(quad, pc, dens, rows, part):
    """The force (nt, n_dof) of densities on (dv, dw), their slopes and curvatures at the Gauss
    points (3, 2, nt, n_e, GAUSS), rows at s (2, nt) and slope densities times the weights on
    [x_c, s] (2, nt, GAUSS)."""
    nt, n_e = dens.shape[2:4]
    E = quad.BT @ dens.transpose(2, 3, 0, 4, 1).reshape(nt, n_e, 3 * GAUSS, 2)              # (nt, n_e, 4, 2)
    if rows is not None:
        local = np.concatenate([rows.T[:, None], np.zeros((nt, 2, 2)), part.transpose(1, 2, 0)], 1)
        E[np.arange(nt), pc.cells] += np.swapaxes(pc.at, 1, 2) @ local
    out = np.zeros((nt, 4 * (n_e + 1)))
    out[:, :-4] += E[:, :, :2].reshape(nt, -1)              # the elements' left nodes ...
    out[:, 4:] += E[:, :, 2:].reshape(nt, -1)               # ... and right nodes
    return out[:, CLAMPED:]


def evaluate(system, pc, X_, V_, A_, terms, parts=PARTS):
    """The force of ``terms`` (their ``parts``) for the :class:`Pieces` ``pc`` of nt times and
    the states X_, V_, A_ (nt, n_dof): (nt, n_dof). Unchecked: see :func:`forces`."""
    quad, arm = quadrature(system.mesh), system.case.arm
    nt, n_e = X_.shape[0], len(quad.x)
    rA, EI = arm.rho_A, arm.EI_z                              # C1: EI_y = EI_z (check)
    m_i = arm.m if system.moving == "mass" else 0.0
    beam, mass = "beam" in parts, "mass" in parts
    col = lambda c: c[:, None, None]                          # (nt,) on (nt, n_e, GAUSS)
    field, point, part = _fields(quad, pc, X_, V_, A_)
    slope, sl, sl_p, sl_s = field[SLOPE], field[SLOPE, X], part[X], point[SLOPE, X]
    a, a_p, a_s = _dot(slope, X, X), _dot(part, X, X), _dot(point[SLOPE], X, X)         # 8.1: a = v'^2 + w'^2

    # u, u_t (and u_tt) from the root (docs/theory.md 8.1, 8.4), at the Gauss points and at s
    k = 3 if "C3" in terms else 2
    if {"Y", "C3"} & set(terms):
        rates = lambda f, a: np.stack([a, _dot(f, X, V), _dot(f, X, A) + _dot(f, V, V)][:k], -1)
        run, before = _from_root(quad, rates(slope, a))
        to_s = before[np.arange(nt), pc.cells, 0] + (pc.dy[:, None] @ rates(part, a_p))[:, 0]
        u, u_t = -0.5 * run[..., 0], -run[..., 1]
        u_s, Du = -0.5 * to_s[:, 0], -to_s[:, 1] - 0.5 * pc.ds * a_s                        # 8.1: D u
    # the axial forces from the tip: N1 (P) and N2 (C3), beam shares (8.2, 8.4)
    tips = []
    if "P" in terms:
        tips.append(np.einsum("tkd,kdteq->teq", pc.axial, field[VALUE, :2]))                   # a_x1
    if "C3" in terms:
        tips.append(-run[..., 2] - col(pc.Wa2) * u)                                           # u_tt - Wa^2 u
    N = -rA * _from_tip(quad, np.stack(tips, -1)) if tips and beam else None

    g = np.zeros((nt, n_e, GAUSS))           # the beam's axial force on v' dv' + w' dw'
    c, ca = np.zeros(nt), np.zeros(nt)       # the mass's on [0, s]: (c + ca a) (v' dv' + w' dw')
    dens = np.zeros((3, 2, nt, n_e, GAUSS))  # on dv, dv', dv'' at the Gauss points
    rows = np.zeros((2, nt))                 # on dv, dw at s
    if "P" in terms:                         # 8.2: N1 (v' dv' + w' dw')
        if beam:
            g += N[..., 0]
        if mass and m_i:                     # a_m1: a_x1 at s with v_t -> D v = v_t + s' v' (8.1)
            moving = np.stack([point[VALUE, X], point[VALUE, V] + pc.ds * sl_s])
            c -= m_i * np.einsum("tkd,kdt->t", pc.axial, moving)
    if "Y" in terms:                         # 8.2: rho A (a_y2 dv + a_z2 dw) + m (a_my2 dv_s + a_mz2 dw_s)
        if beam:
            dens[VALUE] += rA * np.einsum("tkd,kteq->dteq", pc.transverse, np.stack([u, u_t]))
        if mass and m_i:
            rows += m_i * np.einsum("tkd,kt->dt", pc.transverse, np.stack([u_s, Du]))
    if "C1" in terms and beam:               # 8.4: EI (v'v'' + w'w'') (v'' dv' + v' dv'' + w'' dw' + w' dw'')
        cu = field[CURVATURE, X]
        kappa = EI * (sl[0] * cu[0] + sl[1] * cu[1])
        dens[SLOPE] += kappa * cu
        dens[CURVATURE] += kappa * sl
    if "C2" in terms:                        # 8.4: N0 a/2 (v' dv' + w' dw')
        if beam:
            g += 0.5 * (pc.N0 @ quad.axial.reshape(2, -1)).reshape(nt, n_e, GAUSS) * a
        if mass:
            ca += 0.5 * pc.N0_mass
    if "C3" in terms:                        # 8.4: N2 (v' dv' + w' dw')
        if beam:
            g += N[..., -1]
        if mass and m_i:                     # D^2 u_s = u_tt(s) + 2 s' u_xt + s'' u_x + s'^2 u_xx
            u_xt = -_dot(point[SLOPE], X, V)
            u_xx = -(sl_s[0] * point[CURVATURE, X, 0] + sl_s[1] * point[CURVATURE, X, 1])
            D2u = -to_s[:, 2] + 2 * pc.ds * u_xt - 0.5 * pc.dds * a_s + pc.ds**2 * u_xx
            c -= m_i * (D2u - pc.Wa2 * u_s)

    if mass:
        left = np.arange(n_e) < pc.cells[:, None]                                           # [x < s], whole elements
        g = g + left[..., None] * (col(c) + col(ca) * a)
    dens[SLOPE] += g * sl
    part = ((c[:, None] + ca[:, None] * a_p) * pc.dy) * sl_p if mass else None
    return _assemble(quad, pc, dens, rows if mass else None, part)


def check(system, terms, parts):
    """``terms`` and ``parts`` checked: two tuples, or ParameterError."""
    terms, parts = tuple(terms), tuple(parts)
    for name, given, allowed in (("terms", terms, TERMS), ("parts", parts, PARTS)):
        for item in given:
            if item not in allowed:
                raise ParameterError(name, item, "one of " + ", ".join(allowed))
    arm = system.case.arm
    if "C1" in terms and arm.EI_y != arm.EI_z:
        raise ParameterError("terms", "C1", f"without C1 when EI_y = {arm.EI_y:g} != EI_z = {arm.EI_z:g} "
                             "(its curvature term assumes one bending stiffness; otherwise torsion enters)")
    return terms, parts


def forces(system, kin, X, V, A, terms=None, parts=PARTS):
    """The generalized force of the terms beyond first order (docs/theory.md 8.3-8.4).

    Parameters
    ----------
    system : FemSystem
    kin : Kinematics
        The motion at nt times.
    X, V, A : ndarray, shape (nt, n_dof)
        The unknowns (m, rad; :mod:`flexarm.fem.layout`), their rates and accelerations (A
        enters only through C3).
    terms : sequence of str, optional
        Any of :data:`flexarm.arm.system.TERMS`; default ``system.terms``.
    parts : sequence of {'beam', 'mass'}
        The beam's integrals (rho A, and C1's EI; C2 with N0's beam share), and the mass's
        rows at s and share on [0, s] (C2 with N0's [x < s] share).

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


@lru_cache(maxsize=8)
def _band_index(n_elements, u):
    """Where each element's 8 x 8 coupled matrix (local DOF 2k + d, as :func:`_element_index`)
    lands in the band (n_dof, 2u + 1) of the reduced unknowns, flattened, and which entries are
    kept (the clamped root's are not): (flat index, keep), each (n_elements, 8, 8)."""
    full = _element_index(n_elements).reshape(n_elements, 8) - CLAMPED          # reduced index, -4..-1 clamped
    r, c = full[:, :, None], full[:, None, :]
    keep = (r >= 0) & (c >= 0)
    return np.where(keep, c * (2 * u + 1) + r - c + u, 0), keep


def curvature_stiffness(system, x, u):
    """The tangent dC1/dx of the curvature term C1 (docs/theory.md 8.4) at x (n_dof,), as a band
    (n_dof, 2u + 1) of the operators' stacks (entry [j, k] is row j + k - u of column j), and its
    product with x.

    C1 = dE/dx with E = EI/2 int (v'v'' + w'w'')^2: per element, EI int (g g^T + kappa (N' N''^T +
    N'' N'^T) per direction), kappa = v'v'' + w'w'', g = d kappa / dx = N'' v' + N' v'' (and w);
    C1 is cubic in x, so the tangent times x is 3 C1(x).
    """
    mesh, quad, EI = system.mesh, quadrature(system.mesh), system.case.arm.EI_z
    n_e, q = quad.x.shape
    full = np.zeros(x.shape[0] + CLAMPED)
    full[CLAMPED:] = x
    z = full[_element_index(n_e)]                                            # (n_e, 4, 2): shape k, direction d
    N1, N2 = quad.B[:, q:2 * q], quad.B[:, 2 * q:]                           # slopes, curvatures (n_e, q, 4)
    S1, S2 = N1 @ z, N2 @ z                                                  # v', w' and v'', w'' (n_e, q, 2)
    kappa = np.sum(S1 * S2, axis=2)
    g = N2[..., None] * S1[:, :, None, :] + N1[..., None] * S2[:, :, None, :]   # (n_e, q, 4, 2): d kappa / dz_kd
    W = EI * np.diff(mesh.nodes)[:, None] * quad.weights                    # the points' weights (m) times EI
    g = g.reshape(n_e, q, 8)
    T = np.einsum("eq,eqa,eqb->eab", W, g, g)
    mixed = np.einsum("eq,eqk,eql->ekl", W * kappa, N1, N2)
    mixed = mixed + np.swapaxes(mixed, 1, 2)
    T = T.reshape(n_e, 4, 2, 4, 2)
    for d in range(2):
        T[:, :, d, :, d] += mixed
    T = T.reshape(n_e, 8, 8)
    index, keep = _band_index(n_e, u)
    n = x.shape[0]
    band = np.bincount(index[keep], T[keep], minlength=n * (2 * u + 1)).reshape(n, 2 * u + 1)
    Tz = np.einsum("eab,eb->ea", T, z.reshape(n_e, 8)).ravel()
    out = np.bincount(_element_index(n_e).ravel(), Tz, minlength=n + CLAMPED)[CLAMPED:]
    return band, out


#: Bytes of per-time pieces (:func:`pieces`) that :func:`stepper` keeps at a time.
BLOCK_BYTES = 8e6


def _rows(kin, a, b):
    """Times a:b of a Kinematics."""
    return kin.replace(**{name: getattr(kin, name)[a:b] for name in kin.__dataclass_fields__})


def layout(pc):
    """The :class:`Pieces` ``pc`` (nt times) as the contiguous arrays that
    :func:`~flexarm.fem.kernels.step_force` takes: the rates (nt, 14) in the order of
    :data:`~flexarm.fem.kernels.RATES`, the cells (nt,, int64), ``at`` (nt, 3 + GAUSS, 4) and
    ``dy`` (nt, GAUSS)."""
    nt = len(pc.cells)
    rates = np.column_stack([pc.axial.reshape(nt, 4), pc.transverse.reshape(nt, 4), pc.Wa2, pc.ds, pc.dds,
                             pc.N0, pc.N0_mass])
    flat = lambda y: np.ascontiguousarray(y, dtype=float)
    return flat(rates), np.ascontiguousarray(pc.cells, dtype=np.int64), flat(pc.at), flat(pc.dy)


def switches(system, terms, parts):
    """The constants (float64) and switches (int64) of :func:`~flexarm.fem.kernels.step_force`,
    in the order of its :data:`~flexarm.fem.kernels.CONSTANTS` and
    :data:`~flexarm.fem.kernels.SWITCHES`."""
    from .kernels import CONSTANTS, SWITCHES

    arm = system.case.arm
    c = dict(rA=arm.rho_A, EI=arm.EI_z, m_i=arm.m if system.moving == "mass" else 0.0)
    on = {name: name in terms for name in TERMS}
    on.update(beam="beam" in parts, mass="mass" in parts)
    return np.array([c[name] for name in CONSTANTS], float), np.array([on[name] for name in SWITCHES], np.int64)


def stepper(system, kin, terms=None, parts=PARTS):
    """The per-step force of :func:`forces` over the nt times of ``kin``: ``force(i, x, v, a)
    -> Q (n_dof,)`` at time i for the state x, v, a (n_dof,) each.

    The kinematics-only :func:`pieces` are computed a block of times at a time (at most
    :data:`BLOCK_BYTES` of them) and laid out by :func:`layout`; each call is one call of the
    compiled :func:`~flexarm.fem.kernels.step_force` (numba: imported, and compiled or loaded
    from its cache, on first use), which does only the state's products.
    """
    terms, parts = check(system, system.terms if terms is None else terms, parts)
    n_dof = system.n_dof
    if not terms or not parts:
        return lambda i, x, v, a: np.zeros(n_dof)
    from .kernels import step_force

    quad = quadrature(system.mesh)
    flat = lambda y: np.ascontiguousarray(y, dtype=float)
    fixed = tuple(flat(t) for t in (quad.B, quad.BT, quad.axial, quad.to_point, quad.from_point))
    fixed = fixed + switches(system, terms, parts)
    one = layout(pieces(system, _rows(kin, 0, 1)))
    size = max(1, int(BLOCK_BYTES // max(1, sum(y.nbytes for y in one))))
    block = {"start": None}

    def force(i, x, v, a):
        start = i - i % size
        if block["start"] != start:
            block["start"] = start
            block["k"] = layout(pieces(system, _rows(kin, start, start + size)))
        return step_force(i - start, *block["k"], *fixed, flat(x), flat(v), flat(a))

    return force


def numpy_stepper(system, kin, terms=None, parts=PARTS):
    """:func:`stepper` through the vectorized numpy :func:`evaluate` (the reference), its
    :func:`pieces` computed once for the nt times."""
    terms, parts = check(system, system.terms if terms is None else terms, parts)
    if not terms or not parts:
        return lambda i, x, v, a: np.zeros(system.n_dof)
    pc = pieces(system, kin)
    return lambda i, x, v, a: evaluate(system, pc.at_time(i), x[None], v[None], a[None], terms, parts)[0]


def compiled_stiffness(system, u):
    """:func:`curvature_stiffness` per step, compiled: ``stiffness(i, x) -> (band, band x)`` (the
    band (n_dof, 2u + 1)), one call of :func:`~flexarm.fem.kernels.curvature_band` a step."""
    from .kernels import curvature_band

    quad = quadrature(system.mesh)
    B = np.ascontiguousarray(quad.B, dtype=float)
    hw = np.ascontiguousarray(np.diff(system.mesh.nodes)[:, None] * quad.weights, dtype=float)
    EI = float(system.case.arm.EI_z)
    return lambda i, x: curvature_band(B, hw, EI, u, np.ascontiguousarray(x, dtype=float))
