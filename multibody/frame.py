"""The arm's dissipation relative to the frame turning with its root (docs/theory.md 9.2), as one
Exudyn ``ObjectGenericODE2`` on all the cable's nodes whose matrices are set before each step.

* **Viscous damping** ``c``: a force ``-c P (dr/dt - omega x r)`` per unit length, ``P = I - e_x
  e_x^T`` (across the arm only), ``dr/dt - omega x r`` the rate relative to the turning frame.
* **Kelvin-Voigt bending damping, the frame's share.** The cable damps the rate of its curvature
  vector ``kappa = r' x r'' / |r'|^2`` in global components (:func:`cable_damping`); the material's
  rate is the one relative to the turning frame, ``kappa_t - omega x kappa``. To first order in
  the deflection their difference is the spin about the arm's own axis, ``omega_x = omega . e_x``
  (``-alpha' sin(theta)``): a moment ``tau EI omega_x e_x x kappa`` that this object takes back.
  (The rest of ``omega x kappa`` lies along the arm, where the cable's variation of ``kappa`` is of
  first order: a force of second order.)

On the cable's cubic Hermite interpolation ``r(x) = sum_j S_j(x) q_j`` (``q_j`` a node's position
or slope, 3 components) both are linear in the coordinates: with the scalar integrals ``M0 = int
S S^T dx`` and ``K2 = int S'' S''^T dx`` and the total coordinates ``q`` (reference + displacement),
the generalized forces on the left-hand side are

    c (M0 x P) q_t - c (M0 x P W) q - tau EI omega_x (K2 x E) q

(``x`` the Kronecker product, ``W`` and ``E`` the cross-product matrices of ``omega`` and ``e_x``):
Exudyn's ``D q_t + K q = f`` on the displacement coordinates with ``f = -K q_ref``.
"""

import numpy as np


def hermite(h):
    """The scalar integrals of one cable element of length ``h`` (m) over its four shape functions
    (position and slope at each end, Exudyn's order): ``int S S^T dx`` (m) and ``int S'' S''^T dx``
    (1/m^3), each (4, 4)."""
    mass = h / 420.0 * np.array([[156.0, 22 * h, 54.0, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                 [54.0, 13 * h, 156.0, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    bend = np.array([[12.0, 6 * h, -12.0, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                     [-12.0, -6 * h, 12.0, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]) / h**3
    return mass, bend


def assembled(block, n_elements):
    """The element matrix ``block`` (4, 4) summed over a chain of ``n_elements``, as triplets: rows,
    columns (int arrays) and values (float array) of an (N, N) matrix, N = 2 (n_elements + 1),
    scalar index 2 k + (0 position, 1 slope) at node k (repeated entries add up)."""
    rows, cols = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
    shift = 2 * np.arange(n_elements)[:, None]
    return ((rows.ravel() + shift).ravel(), (cols.ravel() + shift).ravel(),
            np.tile(block.ravel(), n_elements))


class Kron:
    """``A x B`` (Kronecker) of a scalar triplet matrix A (:func:`assembled`) and a 3 x 3 B, as
    triplets whose pattern is computed once: index 3 j + i for component i at scalar index j."""

    def __init__(self, triplets):
        r, c, self.values = triplets
        i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
        self.rows = (3 * r[:, None] + i.ravel()).ravel()
        self.cols = (3 * c[:, None] + j.ravel()).ravel()

    def times(self, B):
        """The values of ``A x B`` (flat, in the pattern's order)."""
        return np.multiply.outer(self.values, np.asarray(B).ravel()).ravel()


def cross(a):
    """The matrix of ``a x`` (3, 3)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class FrameForces:
    """The viscous drag and the frame's share of the Kelvin-Voigt bending damping on a chain of
    cables (the module's description), added to ``mbs`` on ``nodes`` with matrices of a frame at
    rest along X; :meth:`turn` sets them for a pose and a turning rate.

    Parameters
    ----------
    mbs : exudyn MainSystem
    nodes : list of int
        The cable's ``NodePointSlope1`` nodes, root to tip, before ``mbs.Assemble()``.
    h : float
        Element length (m).
    reference : ndarray (6 (n + 1),)
        The nodes' reference coordinates (m, and 1 for slopes), in node order.
    viscous : float
        ``c`` (N s/m^2), >= 0.
    bending : float
        ``tau EI`` (N m^2 s), >= 0: the cable's bending damping.
    """

    def __init__(self, mbs, nodes, h, reference, viscous, bending):
        from exudyn.itemInterface import ObjectGenericODE2
        mass, bend = hermite(h)
        n = len(nodes) - 1
        self.mbs, self.size = mbs, 6 * (n + 1)
        self.c, self.bending, self.reference = float(viscous), float(bending), np.asarray(reference, float)
        self.mass, self.bend = Kron(assembled(mass, n)), Kron(assembled(bend, n))
        parts = [self.mass] * bool(self.c) + [self.bend] * bool(self.bending)
        # the triplets (row, column, value) of D and K, their patterns filled once
        self.D = np.column_stack([self.mass.rows, self.mass.cols, np.zeros(len(self.mass.rows))])
        self.K = np.column_stack([np.concatenate([p.rows for p in parts]), np.concatenate([p.cols for p in parts]),
                                  np.zeros(sum(len(p.rows) for p in parts))]) if parts else np.zeros((0, 3))
        self.K_rows, self.K_cols = self.K[:, 0].astype(int), self.K[:, 1].astype(int)
        self.last = None
        f = self.matrices(np.array([1.0, 0.0, 0.0]), np.zeros(3))
        zero = self._container(np.zeros((0, 3)))
        # A Jacobian function (of no forces but D and K) makes Exudyn add D and K to the system's
        # Jacobian as they are; without one it differentiates the object numerically.
        self.item = mbs.AddObject(ObjectGenericODE2(nodeNumbers=list(nodes), massMatrix=zero,
                                                    dampingMatrix=self._container(self.D),
                                                    stiffnessMatrix=self._container(self.K), forceVector=list(f),
                                                    jacobianUserFunction=lambda *_: zero))

    def matrices(self, e_x, omega):
        """Fill the values of D and K (:attr:`D`, :attr:`K`: (row, column, value) triplets of
        (6 (n + 1), 6 (n + 1)) matrices) for the arm's axis ``e_x`` (3,) and the frame's angular
        velocity ``omega`` (3,, rad/s), both in global components; return f = -K q_ref
        (6 (n + 1),)."""
        P = np.eye(3) - np.outer(e_x, e_x)
        self.D[:, 2] = self.mass.times(self.c * P)
        values = []
        if self.c:
            values.append(self.mass.times(-self.c * P @ cross(omega)))
        if self.bending:
            values.append(self.bend.times(-self.bending * float(omega @ e_x) * cross(e_x)))
        self.K[:, 2] = np.concatenate(values) if values else 0.0
        return -np.bincount(self.K_rows, self.K[:, 2] * self.reference[self.K_cols], minlength=self.size)

    def turn(self, e_x, omega):
        """Set the forces for the arm's axis ``e_x`` (3,) turning at ``omega`` (3,, rad/s); nothing
        to do if both are those of the last call."""
        key = (*e_x, *omega)
        if key == self.last:
            return
        self.last = key
        f = self.matrices(np.asarray(e_x, float), np.asarray(omega, float))
        mbs = self.mbs
        mbs.SetObjectParameter(self.item, "dampingMatrix", self._container(self.D))
        mbs.SetObjectParameter(self.item, "stiffnessMatrix", self._container(self.K))
        mbs.SetObjectParameter(self.item, "forceVector", f)

    def _container(self, triplets):
        import exudyn
        container = exudyn.MatrixContainer()
        container.SetWithSparseMatrix(triplets, self.size, self.size)
        return container
