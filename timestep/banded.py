"""Operators on band storage: :class:`BandedOps` for banded M, C, K.

The matrices are band stacks in the layout of :mod:`flexarm.timestep.layout` (nt, n, 2u + 1), whose
transpose is LAPACK's band storage in Fortran order, handed to BLAS and LAPACK without a copy.
Each step costs one banded LU factorization and solve.
"""

import numpy as np
from scipy import sparse
from scipy.linalg.blas import dgbmv
from scipy.linalg.lapack import dgbtrf, dgbtrs

from .layout import dense_from_band
from .operators import Operators, Terms


def _dense(ops):
    """M, C, K of banded operators as dense stacks (nt, n, n)."""
    return tuple(dense_from_band(A, ops.u) for A in (ops.M, ops.C, ops.K))


def _sparse_symmetric(B, u):
    """The symmetric part of the matrix of band B (n, 2u + 1), as CSR (n, n)."""
    n = B.shape[0]
    j = np.repeat(np.arange(n), 2 * u + 1)
    i = j + np.tile(np.arange(2 * u + 1) - u, n)
    ok = (i >= 0) & (i < n)
    A = sparse.csr_matrix((B.ravel()[ok], (i[ok], j[ok])), shape=(n, n))
    return 0.5 * (A + A.T)


class BandedOps(Operators):
    """M, C, K as band stacks (nt, n, 2u + 1) and F (nt, n).

    One time at a time (the direct kernel) goes through :meth:`at`, whose
    :class:`BandedStep` reads :meth:`band` and :meth:`factors`. A subclass may form the
    matrices on demand by overriding :meth:`matrix` (and :meth:`band`, :meth:`lu_band`).
    """

    def __init__(self, M, C, K, F, u):
        self._bands = {"M": M, "C": C, "K": K}
        self.F, self.u = F, u
        self._combined, self._pivots = {}, {}

    def __len__(self):
        return self.F.shape[0]

    def __getitem__(self, i):
        """The operators at a slice of times (their matrices formed)."""
        return BandedOps(self.M[i], self.C[i], self.K[i], self.F[i], self.u)

    def at(self, i):
        """Time i of the batch as a lean :class:`BandedStep`."""
        return BandedStep(self, i)

    @property
    def n(self):
        return self.F.shape[1]

    def matrix(self, op):
        """The band stack (nt, n, 2u + 1) of op ('M', 'C' or 'K')."""
        return self._bands[op]

    M = property(lambda self: self.matrix("M"))
    C = property(lambda self: self.matrix("C"))
    K = property(lambda self: self.matrix("K"))

    def band(self, op, t):
        """The band (n, 2u + 1) of op ('M', 'C' or 'K') at time t of the batch."""
        return self.matrix(op)[t]

    def lu_band(self, key, t):
        """a_m M + a_c C + a_k K, key = (a_m, a_c, a_k), at time t laid out for dgbtrf:
        (n, 3u + 1), LAPACK's u rows of fill-in first. Formed once for the batch, since a
        scheme uses the same combination at every step; :meth:`factors` overwrites it."""
        if key not in self._combined:
            u, (a_m, a_c, a_k) = self.u, key
            S = np.zeros((len(self), self.n, 3 * u + 1))
            S[:, :, u:] = a_m * self.M + a_c * self.C + a_k * self.K
            self._combined[key] = S
        return self._combined[key][t]

    def factors(self, key, t):
        """The banded LU factors (LAPACK dgbtrf, in place) of the combination key = (a_m, a_c,
        a_k) at time t of the batch, in Fortran band storage, and the pivots; computed once, when
        first asked for (just before its solve, while the matrix is in cache)."""
        S = self.lu_band(key, t)
        pivots = self._pivots.setdefault(key, {})
        if t not in pivots:
            _, pivots[t], info = dgbtrf(S.T, self.u, self.u, overwrite_ab=1)    # S.T: Fortran order, in place
            if info != 0:
                raise np.linalg.LinAlgError(f"singular banded matrix (dgbtrf info = {info})")
        return S.T, pivots[t]

    def dense(self):
        return _dense(self)

    def terms(self, a, b):
        """M, C, K at times a:b as band stacks, :class:`~flexarm.timestep.operators.Terms`."""
        return Terms.of_bands(np.stack([self.M[a:b], self.C[a:b], self.K[a:b]], axis=1), self.F[a:b])

    def pencil(self, t):
        """(K_s, M_s) at time t as sparse CSR matrices (n, n)."""
        return tuple(_sparse_symmetric(self.band(op, t), self.u) for op in "KM")

    def mv(self, which, x):
        """``which`` ('M', 'C' or 'K') times x of shape (nt or 1, n, k): BLAS dgbmv."""
        A, u, n = self.matrix(which), self.u, self.n
        if n < 2 * u + 1:                                  # dgbmv wants n >= 2u + 1
            return dense_from_band(A, u) @ x
        out = np.empty((max(len(A), x.shape[0]), n, x.shape[-1]))
        for t in range(out.shape[0]):
            At, xt = A[t if len(A) > 1 else 0], x[t if x.shape[0] > 1 else 0]
            for c in range(x.shape[-1]):
                out[t, :, c] = dgbmv(n, n, u, u, 1.0, At.T, xt[:, c])
        return out

    def factorize(self, a_m, a_c, a_k):
        """One banded LU per time; ``solve(rhs)`` for rhs (nt or 1, n, k)."""
        steps = [self.at(t).factorize(a_m, a_c, a_k) for t in range(len(self))]

        def solve(rhs):
            return np.concatenate([s(rhs[t if rhs.shape[0] > 1 else 0][None]) for t, s in enumerate(steps)])

        return solve


class BandedStep(Operators):
    """Time t of a :class:`BandedOps` batch: operators of one time, on vectors (1, n, k).

    What it hands out (bands, factors) are views of the batch's arrays: valid while the batch
    keeps them (a batch that forms its matrices block by block may reuse them).
    """

    __slots__ = ("ops", "t", "u", "n")

    def __init__(self, ops, t):
        self.ops, self.t, self.u, self.n = ops, t, ops.u, ops.F.shape[1]

    def __len__(self):
        return 1

    def __getitem__(self, i):
        if len(range(1)[i]) != 1:
            raise IndexError("a BandedStep holds one time")
        return self

    M = property(lambda self: self.ops.band("M", self.t)[None])
    C = property(lambda self: self.ops.band("C", self.t)[None])
    K = property(lambda self: self.ops.band("K", self.t)[None])
    F = property(lambda self: self.ops.F[self.t:self.t + 1])

    def dense(self):
        return _dense(self)

    def residual(self, x=None, v=None, a=None, w=1.0):
        """M a + C v + K x + F w, accumulated by dgbmv in one vector when it can (one state, w a number)."""
        u, n, ops, t = self.u, self.n, self.ops, self.t
        terms = [(op, y) for op, y in (("M", a), ("C", v), ("K", x)) if y is not None]
        if n < 2 * u + 1 or type(w) is not float or any(y.shape != (1, n, 1) for _, y in terms):
            return super().residual(x, v, a, w)
        out = ops.F[t] * w
        for op, y in terms:
            out = dgbmv(n, n, u, u, 1.0, ops.band(op, t).T, y.reshape(n), beta=1.0, y=out, overwrite_y=1)
        return out.reshape(1, n, 1)

    def mv(self, which, x):
        A, u = self.ops.band(which, self.t), self.u
        n = A.shape[0]
        if n < 2 * u + 1:
            return dense_from_band(A[None], u) @ x
        if x.shape[-1] == 1:
            return dgbmv(n, n, u, u, 1.0, A.T, x[0, :, 0])[None, :, None]
        return np.stack([dgbmv(n, n, u, u, 1.0, A.T, x[0, :, c]) for c in range(x.shape[-1])], -1)[None]

    def factorize(self, a_m, a_c, a_k):
        u = self.u
        lu, piv = self.ops.factors((a_m, a_c, a_k), self.t)
        return lambda rhs: dgbtrs(lu, u, u, rhs[0], piv)[0].reshape(rhs.shape)
