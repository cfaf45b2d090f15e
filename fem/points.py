"""The Hermite basis at points of the arm: the element holding a point, the shape functions
and their derivatives there, and the partial integrals of the slopes up to the moving mass."""

from functools import lru_cache

import numpy as np


def elements_at(mesh, x, side="right"):
    """The element holding each point x (n,): at a node, the one to its right (its left
    with side="left"); the tip belongs to the last element. (A search of the sorted nodes,
    like skfem's element_finder, but with the convention at nodes fixed.)"""
    x = np.asarray(x, float)
    c = np.searchsorted(mesh.nodes, x, side="right" if side == "right" else "left") - 1
    return np.clip(c, 0, mesh.n_elements - 1)


def shape(mesh, x, cells):
    """Hermite shape functions of each point's element: (value, slope, curvature), each (n, 4),
    slope in 1/m of the value's unit and curvature in 1/m^2.

    The cubics of skfem's ElementLineHermite (local DOFs: value and slope at the left node,
    then at the right) in closed form in the element's coordinate xi = (x - x_c) / h. skfem's
    own ``gbasis`` finds them through a power basis in the global x, which loses up to 3e-11
    of their size on 32 uniform elements and 3e-8 on 512 graded ones; this is exact to
    round-off, and faster (tests/test_fem.py checks the two against each other).
    """
    x = np.asarray(x, float)
    a = mesh.nodes[cells]
    h = mesh.nodes[cells + 1] - a
    xi = (x - a) / h
    xi2, r = xi * xi, 1.0 - xi
    value = np.stack([1.0 - xi2 * (3.0 - 2.0 * xi), h * xi * r * r, xi2 * (3.0 - 2.0 * xi), -h * xi2 * r], -1)
    slope = np.stack([-6.0 * xi * r / h, r * (1.0 - 3.0 * xi), 6.0 * xi * r / h, xi * (3.0 * xi - 2.0)], -1)
    curvature = np.stack([(12.0 * xi - 6.0) / h**2, (6.0 * xi - 4.0) / h, (6.0 - 12.0 * xi) / h**2,
                          (6.0 * xi - 2.0) / h], -1)
    return value, slope, curvature


def at_mass(mesh, s):
    """The basis at the mass: cells (nt,) and N, N', N'' (nt, 4) each.

    N and N' are continuous across nodes; N'' is not, and at a node the element to the
    right is used (the tip belongs to the last element).
    """
    c = elements_at(mesh, s)
    return (c,) + shape(mesh, s, c)


@lru_cache(maxsize=8)
def _slopes(mesh):
    """N' of each element's four shape functions at its left node, middle and right node:
    (n_elements, 3, 4). N' is quadratic on an element, so these three values fix it."""
    e = np.repeat(np.arange(mesh.n_elements), 3)
    x = mesh.nodes[e] + np.tile([0.0, 0.5, 1.0], mesh.n_elements) * np.diff(mesh.nodes)[e]
    return shape(mesh, x, e)[1].reshape(mesh.n_elements, 3, 4)


def slope_to(mesh, s, cells):
    """int from the element's left node to s of N_a' N_b' dx: (nt, 4, 4), exact.

    With N' = sum_k N'(xi_k) l_k(xi) (l_k the quadratic Lagrange polynomials at xi = 0, 1/2,
    1), the integral is h T^T P(xi_s) T, T the three values and P_kl(xi) = int_0^xi l_k l_l.
    """
    s = np.asarray(s, float)
    h = np.diff(mesh.nodes)[cells]
    xi = (s - mesh.nodes[cells]) / h
    P = (xi[:, None] ** np.arange(6)) @ _LAGRANGE_PRODUCTS.reshape(9, 6).T
    T = _slopes(mesh)[cells]
    return h[:, None, None] * np.matmul(T.transpose(0, 2, 1), np.matmul(P.reshape(-1, 3, 3), T))


def slope_left_of(mesh, cells):
    """int_0^{x_c} u' v' dx, c = cells: the band of int_0^L u' v' dx kept in its first 4c
    columns (the unknowns up to and including node c; the first 4c rows of band storage),
    and a correction in element c, (nt, 4, 4) per direction (with the identity pattern).

    The whole-arm matrix's columns of nodes < c hold only elements < c. Node c's columns
    also hold element c, whose share there (its left node's columns) the correction removes.
    """
    correction = -mesh.slope_elements[cells]
    correction[:, :, 2:] = 0.0
    return 4 * cells, correction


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
