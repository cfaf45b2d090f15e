"""The axial stretch u (docs/theory.md 9.1, 9.3, 9.4) on the arm's mesh: Lagrange elements for u
beside the Hermite elements of v and w, the forms that couple them, and the operators of the
combined unknowns.

In the turning frame (omega = (wx, wy, wz) of section 1, Wa^2 = wy^2 + wz^2 whatever E4 says), a
point of the arm at r_h + x + u along x accelerates, per unit mass, by

    a_x = u_tt - Wa^2 (r_h + x + u) + 2 (wy w_t - wz v_t) + (wy' + wx wz) w + (wx wy - wz') v

and its a_y, a_z of :mod:`flexarm.fem.terms` gain ``2 wz u_t + (wz' + wx wy) u`` and
``-2 wy u_t + (wx wz - wy') u``. The weak form of the stretch tests ``rho A (a_x + g S)`` with chi
and ``EA (u' + tau u_t')`` with chi'; the moving mass adds ``m (a_x + g S)`` at x = s, taken with
the total derivatives ``D u = u_t + s' u_x``, ``D^2 u = u_tt + 2 s' u_xt + s'' u_x + s'^2 u_xx``
(its own ``s''`` is the drive's, which reacts at the root); the tip body ``M_t (a_x + g S)`` at L.
The tilt of a stretched tip is ``v' (1 - u')``: the tip body's rotary inertia J_t, whose moment is
``J_t (wz' + wx wy)`` at zeroth order, works on ``-u' delta v'`` and ``-v' delta u'`` (and the
same in the w plane with ``wx wz - wy'``). The bending rows' own terms stay those of
:mod:`flexarm.fem.terms`; in particular the axial force Fx is the rigid arm's (9.2).

u has quadratic Lagrange elements (:data:`ELEMENT`) on the bending mesh, u(0) = 0 at the clamp.
The combined unknowns are ordered by their place along the arm, a node's (v, w, v', w') before its
u and an element's middle u between its nodes, so that every matrix is banded
(:attr:`Stretch.half_band`, 10 with quadratic elements).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import sparse
from skfem import Basis, BilinearForm, ElementLineP1, ElementLineP2, LinearForm
from skfem.helpers import grad

from ..arm.errors import ParameterError
from ..timestep.banded import BandedOps
from ..timestep.layout import band_from_coo
from ..timestep.operators import Terms
from . import points
from .layout import CLAMPED, HALF_BAND

#: The elements u can have, by name. Quadratic is the default (:data:`ELEMENT`): on Hamza-Cherif
#: and Houmat's spinning cantilever at mu = 50 (tests/test_arm_stretch_fem.py) the chordwise
#: frequency's error with quadratic u falls like h^4 with the Hermite bending (by 15 and 18 per
#: halving from 32 to 128 elements), with linear u it falls towards h^2 (by 11, then 8), 2.6 times
#: the quadratic's at 128 elements. The quadratic element costs one unknown more per element.
ELEMENTS = {"P1": ElementLineP1, "P2": ElementLineP2}
ELEMENT = "P2"


@BilinearForm
def _product(u, v, w):
    """int u v dx: the inertia of the stretch, and (u on the Lagrange basis, v on the Hermite one)
    the Coriolis and Euler coupling of the stretch and the deflections."""
    return u * v


@BilinearForm
def _slopes(u, v, w):
    """int u' v' dx (times EA: the axial stiffness, times tau EA its Kelvin-Voigt damping)."""
    return grad(u)[0] * grad(v)[0]


@LinearForm
def _weight(v, w):
    """int v dx: the axial loads of gravity and of the hub radius's centrifugal pull, per unit rho A."""
    return v


@LinearForm
def _moment_arm(v, w):
    """int x v dx: the centrifugal pull along the arm per unit rho A Wa^2."""
    return w.x[0] * v


def shape(element, mesh, x, cells):
    """The Lagrange shape functions of u at points x (n,) of elements cells (n,): (value, slope,
    curvature), each (n, 2) for P1 or (n, 3) for P2 (skfem's local order: the left node, the right
    node, the middle), slope in 1/m and curvature in 1/m^2."""
    x = np.asarray(x, float)
    a = mesh.nodes[cells]
    h = mesh.nodes[cells + 1] - a
    xi = (x - a) / h
    one = np.ones_like(xi)
    if element == "P1":
        return (np.stack([1.0 - xi, xi], -1), np.stack([-one / h, one / h], -1), np.zeros(xi.shape + (2,)))
    value = np.stack([(1.0 - xi) * (1.0 - 2.0 * xi), xi * (2.0 * xi - 1.0), 4.0 * xi * (1.0 - xi)], -1)
    slope = np.stack([4.0 * xi - 3.0, 4.0 * xi - 1.0, 4.0 - 8.0 * xi], -1) / h[:, None]
    curvature = np.stack([4.0 * one, 4.0 * one, -8.0 * one], -1) / (h**2)[:, None]
    return value, slope, curvature


@dataclass(frozen=True)
class AxialTerms:
    """The stretch's terms at nt times: ``distributed`` ((op, piece, coef), ...) with op 'M', 'C' or
    'K', piece a name of :meth:`Stretch.pieces` and coef (nt,); ``mass`` {(op, row, col, test,
    trial): coef (nt,)} at the moving mass, row and col 'v', 'w' or 'u', test and trial the
    derivative (0, 1, 2) of the row's and the column's shape functions there; ``loads``
    ((vector, coef), ...) on the u equations, vector a name of :meth:`Stretch.vectors`, and
    ``mass_load`` (nt,), the coefficient of chi(s)."""

    distributed: tuple
    mass: dict
    loads: tuple
    mass_load: np.ndarray


def axial_terms(kin, arm, moving="mass", beam_weight=True, axial_inertia=False):
    """The stretch's terms (:class:`AxialTerms`) at the kinematics ``kin`` of nt times.

    Parameters
    ----------
    kin : Kinematics
        The motion at nt times (arrays (nt,), SI units).
    arm : Arm
    moving : {'mass', 'load'}
        The moving mass, or its weight without its inertia.
    beam_weight : bool
        False drops the beam's own weight along the arm (the tip body and the mass keep theirs).
    axial_inertia : bool
        Term A (docs/theory.md 8.2): the mass tied to the arm's material, its m s'' on the arm.
    """
    S, C = np.sin(kin.theta), np.cos(kin.theta)
    s, ds, dds = kin.s, kin.ds, kin.dds
    dalpha, ddalpha, dtheta, ddtheta = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta
    wx, wy, wz = -dalpha * S, -dtheta, -dalpha * C                   # the frame's angular velocity
    dwx, dwy, dwz = -(ddalpha * S + dalpha * dtheta * C), -ddtheta, -(ddalpha * C - dalpha * dtheta * S)
    Wa2 = wy**2 + wz**2                                              # the centripetal factor along x
    rA, EA, r_h, Mt, Jt = arm.rho_A, arm.EA, arm.hub_radius, arm.tip_mass, arm.tip_inertia
    m_i = arm.m if moving == "mass" else 0.0                         # the mass's inertia
    g_b = arm.g if beam_weight else 0.0
    on_v, on_w = dwz + wx * wy, wx * wz - dwy                        # a_y's and a_z's factor of u
    of_v, of_w = wx * wy - dwz, dwy + wx * wz                        # a_x's factors of v and w
    cor_v, cor_w = 2 * wz, -2 * wy                                   # a_y's, a_z's rate of u (Coriolis)
    one = np.ones_like(s)
    distributed = (
        ("M", "stretch_inertia", rA * one), ("K", "stretch_inertia", -Wa2 * rA),
        ("K", "stretch_stiffness", EA * one), ("C", "stretch_stiffness", arm.structural_damping * EA * one),
        ("C", "v_on_u", cor_v * rA), ("C", "w_on_u", cor_w * rA),             # in a_y, a_z: the stretch
        ("K", "v_on_u", on_v * rA), ("K", "w_on_u", on_w * rA),
        ("C", "u_on_v", -cor_v * rA), ("C", "u_on_w", -cor_w * rA),           # in a_x: the deflections
        ("K", "u_on_v", of_v * rA), ("K", "u_on_w", of_w * rA),
        ("M", "tip_u", Mt * one), ("K", "tip_u", -Wa2 * Mt),                  # the tip body at L
        ("C", "tip_v_on_u", cor_v * Mt), ("C", "tip_w_on_u", cor_w * Mt),
        ("K", "tip_v_on_u", on_v * Mt), ("K", "tip_w_on_u", on_w * Mt),
        ("C", "tip_u_on_v", -cor_v * Mt), ("C", "tip_u_on_w", -cor_w * Mt),
        ("K", "tip_u_on_v", of_v * Mt), ("K", "tip_u_on_w", of_w * Mt),
        ("K", "tilt_v_on_u", -Jt * on_v), ("K", "tilt_w_on_u", -Jt * on_w),   # its tilt v' (1 - u')
        ("K", "tilt_u_on_v", -Jt * on_v), ("K", "tilt_u_on_w", -Jt * on_w),
    )
    mass = {                    # the moving mass's a_x, and the stretch's share of its a_y, a_z
        ("M", "u", "u", 0, 0): m_i * one, ("C", "u", "u", 0, 1): 2 * m_i * ds,
        ("K", "u", "u", 0, 1): m_i * dds, ("K", "u", "u", 0, 2): m_i * ds**2, ("K", "u", "u", 0, 0): -Wa2 * m_i,
        ("C", "u", "v", 0, 0): -cor_v * m_i, ("C", "u", "w", 0, 0): -cor_w * m_i,
        ("K", "u", "v", 0, 1): -cor_v * ds * m_i, ("K", "u", "w", 0, 1): -cor_w * ds * m_i,
        ("K", "u", "v", 0, 0): of_v * m_i, ("K", "u", "w", 0, 0): of_w * m_i,
        ("C", "v", "u", 0, 0): cor_v * m_i, ("C", "w", "u", 0, 0): cor_w * m_i,
        ("K", "v", "u", 0, 1): cor_v * ds * m_i, ("K", "w", "u", 0, 1): cor_w * ds * m_i,
        ("K", "v", "u", 0, 0): on_v * m_i, ("K", "w", "u", 0, 0): on_w * m_i,
    }
    loads = (("weight", rA * (g_b * S - Wa2 * r_h)), ("moment_arm", -Wa2 * rA),
             ("tip", Mt * (arm.g * S - Wa2 * (r_h + arm.L))))
    mass_load = arm.m * arm.g * S - m_i * Wa2 * (r_h + s) + (m_i * dds if axial_inertia else 0.0)
    return AxialTerms(distributed, mass, loads, mass_load)


class Stretch:
    """The stretch u on a :class:`~flexarm.fem.mesh.Mesh`, and the combined unknowns.

    Parameters
    ----------
    mesh : Mesh
        The bending mesh; u has its nodes (and elements).
    element : {'P2', 'P1'}
        The Lagrange element of u (:data:`ELEMENTS`).

    Attributes
    ----------
    basis : skfem.CellBasis
        The Lagrange basis of u, root included.
    n_axial, n : int
        The unknowns of u without the root, and of the combined system (the bending's
        ``mesh.n`` plus ``n_axial``).
    bending : ndarray, shape (mesh.n,)
        The combined index of each bending unknown (in the order of :mod:`flexarm.fem.layout`).
    axial : ndarray, shape (basis.N,)
        The combined index of each DOF of u; -1 at the clamped root.
    half_band : int
        The half-bandwidth of the combined matrices.
    """

    def __init__(self, mesh, element=ELEMENT):
        if element not in ELEMENTS:
            raise ParameterError("element", element, "one of " + ", ".join(ELEMENTS) + " (the Lagrange element of u)")
        self.mesh, self.element = mesh, element
        self.basis = Basis(mesh.mesh, ELEMENTS[element](), intorder=8)
        n_b, root = mesh.n, self.basis.nodal_dofs[0, 0]        # u(0) = 0: the DOF at the root node
        free = np.flatnonzero(np.arange(self.basis.N) != root)
        self.n_axial = len(free)
        self.n = n_b + self.n_axial
        # by place along the arm; a node's bending unknowns before its u (lexsort is stable)
        place = np.concatenate([mesh.nodes[(np.arange(n_b) + CLAMPED) // 4], self.basis.doflocs[0, free]])
        rank = np.concatenate([np.zeros(n_b), np.ones(self.n_axial)])
        where = np.empty(self.n, np.int64)
        where[np.lexsort((rank, place))] = np.arange(self.n)
        self.bending = where[:n_b]
        self.axial = np.full(self.basis.N, -1, np.int64)
        self.axial[free] = where[n_b:]
        local = self.element_index(np.arange(mesh.n_elements))
        spread = [np.ptp(row[row >= 0]) for row in local]
        self.half_band = int(max(spread))
        self._placements = {}

    def element_index(self, cells):
        """The combined index of the unknowns of each element in cells (k,): (k, 8 + n_local),
        first (v, w) of the four Hermite DOFs (entry 2a + d), then u's local DOFs; -1 at the root."""
        cells = np.asarray(cells)
        rows = 4 * cells[:, None] - CLAMPED + np.arange(8)[None, :]     # layout.element_rows, both directions
        bending = np.where(rows >= 0, self.bending[np.maximum(rows, 0)], -1)
        return np.concatenate([bending, self.axial[self.basis.element_dofs[:, cells].T]], axis=1)

    def field(self, X):
        """The stretch u (m) at the nodes of combined displacements X (nt, n): (nt, n_nodes), the
        root's 0 included."""
        X = np.asarray(X, float)
        nodal = self.axial[self.basis.nodal_dofs[0]]
        return np.where(nodal >= 0, X[:, np.maximum(nodal, 0)], 0.0)

    # -- the combined index of a family's DOF: 'v', 'w' (per-direction Hermite DOF) or 'u'
    def _index(self, family, dof):
        dof = np.asarray(dof)
        if family == "u":
            return self.axial[dof]
        j = 2 * dof + "vw".index(family) - CLAMPED
        return np.where(j >= 0, self.bending[np.maximum(j, 0)], -1)

    def _band(self, A, row, col):
        """The combined band (n, 2 half_band + 1) of a matrix A (sparse or dense) from family col's DOFs
        into family row's equations."""
        A = _coo(A)
        r, c = self._index(row, A.row), self._index(col, A.col)
        keep = (r >= 0) & (c >= 0)
        return band_from_coo(r[keep], c[keep], A.data[keep], self.n, self.half_band)

    @cached_property
    def pieces(self):
        """The fixed matrices of :func:`axial_terms`' distributed terms as combined bands
        {name: (n, 2 half_band + 1)}: the stretch's inertia and stiffness, the couplings ``a_on_b`` (b's
        equations, a's unknowns) of the beam, of the tip body's translation (``tip_``) and of its
        tilt (``tilt_``)."""
        mesh, basis = self.mesh, self.basis
        mixed = _product.assemble(basis, mesh.basis)                 # (n_dir, N_u): Hermite test, u trial
        last = mesh.n_elements - 1
        hL = np.zeros(basis.N)
        hL[basis.nodal_dofs[0, -1]] = 1.0                            # chi(L)
        kL = np.zeros(basis.N)
        kL[basis.element_dofs[:, last]] = shape(self.element, mesh, [mesh.L], np.array([last]))[1][0]
        fL, gL = np.zeros(mesh.n_dir), np.zeros(mesh.n_dir)
        fL[-2], gL[-1] = 1.0, 1.0                                    # value and slope DOFs of the tip
        out = {"stretch_inertia": self._band(_product.assemble(basis), "u", "u"),
               "stretch_stiffness": self._band(_slopes.assemble(basis), "u", "u"),
               "tip_u": self._band(np.outer(hL, hL), "u", "u")}
        for d in "vw":
            for prefix, A in (("", mixed), ("tip_", np.outer(fL, hL)), ("tilt_", np.outer(gL, kL))):
                out[f"{prefix}{d}_on_u"] = self._band(A, d, "u")
                out[f"{prefix}u_on_{d}"] = self._band(A.T, "u", d)
        return out

    @cached_property
    def vectors(self):
        """The u equations' fixed loads {name: (n,)} in the combined unknowns: int chi dx
        (``weight``), int x chi dx (``moment_arm``) and chi(L) (``tip``)."""
        basis, free = self.basis, self.axial >= 0
        tip = np.zeros(basis.N)
        tip[basis.nodal_dofs[0, -1]] = 1.0
        out = {}
        for name, b in (("weight", _weight.assemble(basis)), ("moment_arm", _moment_arm.assemble(basis)),
                        ("tip", tip)):
            out[name] = np.zeros(self.n)
            out[name][self.axial[free]] = b[free]
        return out

    @cached_property
    def _bending_scatter(self):
        """Where the bending band's entries go in the combined band: (source, target) flat indices
        into (n_b (2 HALF_BAND + 1)) and (n (2 half_band + 1))."""
        n_b, width = self.mesh.n, 2 * HALF_BAND + 1
        j, k = np.meshgrid(np.arange(n_b), np.arange(width), indexing="ij")
        i = j + k - HALF_BAND
        ok = (i >= 0) & (i < n_b)
        I, J = self.bending[i[ok]], self.bending[j[ok]]
        return (j * width + k)[ok], J * (2 * self.half_band + 1) + self.half_band + I - J

    def _placed(self, names):
        """The pieces ``names`` where any of them is not zero (most of a band is): the flat band
        positions (k,) and the pieces' values there (len(names), k); a time's band there is the
        pieces' coefficients times these."""
        if names not in self._placements:
            pieces = np.stack([self.pieces[name].ravel() for name in names])
            where = np.flatnonzero(np.any(pieces != 0.0, axis=0))
            self._placements[names] = where, np.ascontiguousarray(pieces[:, where])
        return self._placements[names]

    @property
    def step_bytes(self):
        """Per time of a batch: the bending bands, the combined ones and their solver's."""
        return 8 * (self.n * (7 * (2 * self.half_band + 1) + 3 * self.half_band + 1) + 45 * self.mesh.n + 400)

    def operators(self, bending_ops, kin, arm, moving="mass", beam_weight=True, axial_inertia=False):
        """The combined operators: the bending's (``bending_ops``, the FEM's operators of (v, w, v',
        w') at the kinematics ``kin``, handed back to their pool here) and the stretch's terms
        (:func:`axial_terms`).

        Returns
        -------
        CombinedOps
            M, C, K (n x n, half-bandwidth :attr:`half_band`) and F (n,) at the nt times.
        """
        terms = axial_terms(kin, arm, moving, beam_weight, axial_inertia)
        nt, n, width = len(kin.s), self.n, 2 * self.half_band + 1
        source, target = self._bending_scatter
        names = tuple(dict.fromkeys(name for _, name, _ in terms.distributed))
        placed = self._placed(names)
        cells = points.elements_at(self.mesh, kin.s)
        index = self.element_index(cells)                            # (nt, 8 + n_local)
        local = self._at_mass(terms.mass, kin.s, cells)
        rows, cols = index[:, :, None], index[:, None, :]
        ok = (rows >= 0) & (cols >= 0)
        flat = (np.arange(nt)[:, None, None] * (3 * n * width) + cols * width + self.half_band + rows - cols)[ok]
        bands = np.zeros((nt, 3, n, width))             # M, C, K at each time, as the compiled kernels read them
        flat_bands = bands.reshape(nt, 3, n * width)
        for i, op in enumerate("MCK"):
            coef = np.zeros((nt, len(names)))
            for o, name, c in terms.distributed:
                if o == op:
                    coef[:, names.index(name)] += c
            flat_bands[:, i, placed[0]] = coef @ placed[1]
            flat_bands[:, i, target] += bending_ops.matrix(op).reshape(nt, -1)[:, source]
            np.add.at(bands.reshape(-1), flat + i * n * width, local[op][ok])
        F = np.zeros((nt, n))
        F[:, self.bending] = bending_ops.F
        for name, coef in terms.loads:
            F += coef[:, None] * self.vectors[name]
        value = shape(self.element, self.mesh, kin.s, cells)[0]
        u_index = index[:, 8:]
        keep = u_index >= 0
        np.add.at(F, (np.broadcast_to(np.arange(nt)[:, None], u_index.shape)[keep], u_index[keep]),
                  (terms.mass_load[:, None] * value)[keep])
        bending_ops.release()
        return CombinedOps(bands, F, self.half_band)

    def _at_mass(self, mass, s, cells):
        """The moving mass's element matrices {op: (nt, m, m)} in :meth:`element_index`'s order."""
        nt, n_local = len(s), self.basis.element_dofs.shape[0]
        hermite = points.shape(self.mesh, s, cells)                 # (value, slope, curvature), (nt, 4)
        lagrange = shape(self.element, self.mesh, s, cells)         # (nt, n_local)
        m = 8 + n_local
        out = {op: np.zeros((nt, m, m)) for op in "MCK"}
        place = {"v": slice(0, 8, 2), "w": slice(1, 8, 2), "u": slice(8, m)}
        for (op, row, col, test, trial), coef in mass.items():
            a = (lagrange if row == "u" else hermite)[test]
            b = (lagrange if col == "u" else hermite)[trial]
            out[op][:, place[row], place[col]] += coef[:, None, None] * a[:, :, None] * b[:, None, :]
        return out


class CombinedOps(BandedOps):
    """:class:`~flexarm.timestep.banded.BandedOps` of M, C, K held as one stack ``bands`` (nt, 3, n,
    2u + 1), so that the compiled kernels read a block of times without a copy; F (nt, n)."""

    def __init__(self, bands, F, u):
        super().__init__(bands[:, 0], bands[:, 1], bands[:, 2], F, u)
        self._stack = bands

    def terms(self, a, b):
        return Terms.of_bands(self._stack[a:b], self.F[a:b])


def _coo(A):
    return sparse.coo_matrix(A)
