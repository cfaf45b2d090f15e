"""The arm's mesh and Hermite basis, the weak forms of the distributed terms, and the
Hermite basis at the moving mass.

Per direction (v or w) the unknowns are skfem's Hermite DOFs: value and slope at each node,
DOF 2i and 2i + 1 at node i. The coupled system interleaves the directions, combined index
2 * dof + d (d = 0 for v, 1 for w), so an element's eight unknowns are contiguous and every
matrix is banded with half-bandwidth 7; the clamped root's four unknowns are removed.
"""

from functools import cached_property

import numpy as np
from scipy import sparse
from skfem import Basis, BilinearForm, ElementLineHermite, LinearForm, MeshLine
from skfem.helpers import dd, grad

from arm.errors import ParameterError

from .banded import band_from_coo

HALF_BAND = 7          # coupled system: an element spans 8 consecutive unknowns
CLAMPED = 4            # v, w, v', w' at the root
MAX_ELEMENTS = 4096


# -- the distributed terms as weak forms (u: trial, v: test), per unit coefficient ----------

@BilinearForm
def inertia(u, v, w):
    """int u v dx (times rho A: the beam's inertia, its centrifugal softening, its gyroscopic terms)."""
    return u * v


@BilinearForm
def bending(u, v, w):
    """int u'' v'' dx (times EI)."""
    return dd(u)[0, 0] * dd(v)[0, 0]


@BilinearForm
def axial_rotation(u, v, w):
    """int (L^2 - x^2)/2 u' v' dx: the beam's centripetal axial force per unit rho A Wa^2."""
    x = w.x[0]
    return 0.5 * (w.L**2 - x**2) * grad(u)[0] * grad(v)[0]


@BilinearForm
def axial_weight(u, v, w):
    """int (L - x) u' v' dx: the beam's axial weight per unit rho A g sin(theta) (compressive)."""
    return (w.L - w.x[0]) * grad(u)[0] * grad(v)[0]


@BilinearForm
def slope_product(u, v, w):
    """int u' v' dx, element by element: the mass's share of the axial force acts on [0, s]."""
    return grad(u)[0] * grad(v)[0]


@LinearForm
def moment_arm(v, w):
    """int x v dx: the rigid-body (Euler and centripetal) loads on the beam per unit rho A."""
    return w.x[0] * v


@LinearForm
def weight(v, w):
    """int v dx: the beam's weight across the arm per unit rho A g cos(theta)."""
    return v


class Mesh:
    """A MeshLine on [0, L] with n_elements Hermite elements, uniform or graded.

    grading: the ratio of the last element's length to the first's (1: uniform; > 1
    refines towards the root, < 1 towards the tip), a geometric progression.
    """

    def __init__(self, L, n_elements=32, grading=1.0):
        if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)) \
                or not 1 <= n_elements <= MAX_ELEMENTS:
            raise ParameterError("n_elements", n_elements, f"an integer from 1 to {MAX_ELEMENTS}")
        if not (isinstance(grading, (int, float)) and 0 < grading < np.inf):
            raise ParameterError("grading", grading, "a number > 0 (1 is uniform)")
        self.L, self.n_elements = float(L), int(n_elements)
        if grading == 1.0 or n_elements == 1:
            nodes = np.linspace(0.0, L, n_elements + 1)
        else:
            r = grading ** (1.0 / (n_elements - 1))
            sizes = r ** np.arange(n_elements)
            nodes = np.concatenate([[0.0], np.cumsum(sizes) / np.sum(sizes) * L])
            nodes[-1] = L
        self.nodes = nodes
        self.mesh = MeshLine(nodes)
        self.element = ElementLineHermite()
        self.basis = Basis(self.mesh, self.element, intorder=8)
        self.n_dir = self.basis.N                        # DOFs per direction, root included
        self.n = 2 * self.n_dir - CLAMPED                # unknowns of the coupled system
        self._local_index = {}

    # -- assembled pieces ----------------------------------------------------------------

    @cached_property
    def matrices(self):
        """The per-direction matrices {name: CSR (n_dir, n_dir)} of the bilinear forms above."""
        forms = {"inertia": inertia, "bending": bending, "axial_rotation": axial_rotation,
                 "axial_weight": axial_weight, "slope_product": slope_product}
        return {k: f.assemble(self.basis, L=self.L) for k, f in forms.items()}

    @cached_property
    def vectors(self):
        """The per-direction load vectors {name: (n_dir,)}."""
        return {"moment_arm": moment_arm.assemble(self.basis), "weight": weight.assemble(self.basis)}

    @cached_property
    def slope_elements(self):
        """int u' v' over each element: (n_elements, 4, 4) local matrices."""
        return slope_product.elemental(self.basis).tolocal()

    def coupled(self, A, pattern):
        """The coupled-system band (n, 2 HALF_BAND + 1) of a per-direction matrix A and a 2 x 2
        pattern: entry (2i + d, 2j + e) = A[i, j] pattern[d, e]; root unknowns removed."""
        K = sparse.kron(sparse.csr_matrix(A), sparse.csr_matrix(np.asarray(pattern, float))).tocoo()
        keep = (K.row >= CLAMPED) & (K.col >= CLAMPED)
        return band_from_coo(K.row[keep] - CLAMPED, K.col[keep] - CLAMPED, K.data[keep], self.n, HALF_BAND)

    def coupled_vector(self, b, direction):
        """A per-direction load vector on direction 0 (v) or 1 (w) of the coupled system: (n,)."""
        out = np.zeros(2 * self.n_dir)
        out[direction::2] = b
        return out[CLAMPED:]

    def slope_left_of(self, cells):
        """int_0^{x_c} u' v' dx, c = cells: the band of int_0^L u' v' dx kept in its first 4c
        columns (the unknowns up to and including node c; the first 4c rows of band storage),
        and a correction in element c, (nt, 4, 4) per direction (with the identity pattern).

        The whole-arm matrix's columns of nodes < c hold only elements < c. Node c's columns
        also hold element c, whose share there (its left node's columns) the correction removes.
        """
        correction = -self.slope_elements[cells]
        correction[:, :, 2:] = 0.0
        return 4 * cells, correction

    def local_index(self, width):
        """Where element e's coupled matrix goes in a band (n, width) holding the band in its
        last 2 HALF_BAND + 1 columns: flat indices (n_elements, 64) of the entries (a, b, d, e),
        a, b the element's DOFs per direction and d, e the directions, in that order: entry
        (2a + d, 2b + e) of the 8 x 8 matrix. The clamped root's entries all go to position
        [0, 0], which no band operation reads."""
        if width not in self._local_index:
            self._local_index[width] = self._positions(width)
        return self._local_index[width]

    def _positions(self, width):
        a, b, d, e = np.meshgrid(*[np.arange(k) for k in (4, 4, 2, 2)], indexing="ij")
        rows = 4 * np.arange(self.n_elements)[:, None, None, None, None] - CLAMPED + 2 * a + d
        cols = 4 * np.arange(self.n_elements)[:, None, None, None, None] - CLAMPED + 2 * b + e
        flat = cols * width + (width - 1 - HALF_BAND) + rows - cols
        return np.where((rows >= 0) & (cols >= 0), flat, 0).reshape(self.n_elements, 64)

    # -- the Hermite basis at points ------------------------------------------------------

    def cells(self, x, side="right"):
        """The element holding each point x (n,): at a node, the one to its right (its left
        with side="left"); the tip belongs to the last element. (A search of the sorted nodes,
        like skfem's element_finder, but with the convention at nodes fixed.)"""
        x = np.asarray(x, float)
        c = np.searchsorted(self.nodes, x, side="right" if side == "right" else "left") - 1
        return np.clip(c, 0, self.n_elements - 1)

    def shape(self, x, cells):
        """Hermite shape functions of each point's element: (value, slope, curvature), each (n, 4)."""
        x = np.asarray(x, float)
        X = self.basis.mapping.invF(x[None, :, None], tind=cells)
        out = [self.element.gbasis(self.basis.mapping, X, i, tind=cells)[0] for i in range(4)]
        return (np.stack([np.asarray(f)[:, 0] for f in out], -1), np.stack([f.grad[0, :, 0] for f in out], -1),
                np.stack([f.hess[0, 0, :, 0] for f in out], -1))

    def at_mass(self, s):
        """The basis at the mass: cells (nt,) and N, N', N'' (nt, 4) each.

        N and N' are continuous across nodes; N'' is not, and at a node the element to the
        right is used (the tip belongs to the last element).
        """
        cells = self.cells(s)
        return (cells,) + self.shape(s, cells)

    @cached_property
    def _slopes(self):
        """N' of each element's four shape functions at its left node, middle and right node:
        (n_elements, 3, 4). N' is quadratic on an element, so these three values fix it."""
        e = np.repeat(np.arange(self.n_elements), 3)
        x = self.nodes[e] + np.tile([0.0, 0.5, 1.0], self.n_elements) * np.diff(self.nodes)[e]
        return self.shape(x, e)[1].reshape(self.n_elements, 3, 4)

    def slope_to(self, s, cells):
        """int from the element's left node to s of N_a' N_b' dx: (nt, 4, 4), exact.

        With N' = sum_k N'(xi_k) l_k(xi) (l_k the quadratic Lagrange polynomials at xi = 0, 1/2,
        1), the integral is h T^T P(xi_s) T, T the three values and P_kl(xi) = int_0^xi l_k l_l.
        """
        s = np.asarray(s, float)
        h = np.diff(self.nodes)[cells]
        xi = (s - self.nodes[cells]) / h
        P = (xi[:, None] ** np.arange(6)) @ _LAGRANGE_PRODUCTS.reshape(9, 6).T
        T = self._slopes[cells]
        return h[:, None, None] * np.matmul(T.transpose(0, 2, 1), np.matmul(P.reshape(-1, 3, 3), T))


def _lagrange_products():
    """Power-series coefficients of int_0^xi l_k l_l dxi for the quadratic Lagrange polynomials
    l_k at xi = 0, 1/2, 1: (3, 3, 6)."""
    P = np.polynomial.polynomial
    lagrange = [(1.0, -3.0, 2.0), (0.0, 4.0, -4.0), (0.0, -1.0, 2.0)]
    out = np.zeros((3, 3, 6))
    for k, a in enumerate(lagrange):
        for m, b in enumerate(lagrange):
            out[k, m] = P.polyint(P.polymul(a, b))
    return out


_LAGRANGE_PRODUCTS = _lagrange_products()
