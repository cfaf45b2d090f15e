"""Coefficients of ``M x'' + C x' + K x + F = 0`` at a batch of times, and solves with them.

An *operators* object is what a scheme sees of a discretization: matrix-vector products,
the forcing, and solves with ``a_m M + a_c C + a_k K``. Vectors have shape (nt, n, k): a
batch of k columns at each of nt times (k = 1 for a run; the transition kernel passes unit
states to build a step's matrix, and a shared vector has nt = 1). :class:`Operators` is the
contract; :class:`DenseOps` holds dense stacks, :class:`PairedOps` the paper's block form of
two coupled directions, and :mod:`flexarm.timestep.banded` band storage.
"""

from typing import NamedTuple

import numpy as np

from .layout import band_from_dense


def stack_mv(A, x):
    """A @ x for a stack A (nt, m, n) and x (nt or 1, n, k). A shared x (the unit states of
    the transition kernel) is one matrix product (nt m, n) @ (n, k), not nt small ones."""
    if x.shape[0] == 1 and A.shape[0] > 1:
        nt, m, n = A.shape
        return (A.reshape(nt * m, n) @ x[0]).reshape(nt, m, x.shape[-1])
    return A @ x


class Operators:
    """The coefficients M, C, K (n x n) and F (n,) at nt times.

    A subclass stores ``F`` (nt, n) and implements :meth:`__len__`, :meth:`__getitem__`,
    :attr:`n`, :meth:`mv`, :meth:`dense` and :meth:`factorize`; :meth:`force`,
    :meth:`residual`, :meth:`at` and :meth:`release` are shared.

    Attributes
    ----------
    paired : bool
        True when the unknowns are ``x = [p; q]`` in the paper's block form (Eqs. 23-24), so
        that :meth:`eliminate` can solve as the paper does. False here.
    block : int or None
        How many times :meth:`terms` gives at once (the compiled kernel's unit of work);
        None: the whole batch.
    """

    __slots__ = ()              # so that a subclass's __slots__ (BandedStep, made every step) take effect
    paired = False
    block: int | None = None

    def __len__(self):
        """The number of times nt."""
        raise NotImplementedError

    def __getitem__(self, i):
        """The operators at a slice ``i`` of the times."""
        raise NotImplementedError

    @property
    def n(self):
        """The number of unknowns."""
        raise NotImplementedError

    def mv(self, which, x):
        """``which`` ('M', 'C' or 'K') times x.

        Parameters
        ----------
        which : {'M', 'C', 'K'}
        x : ndarray, shape (nt or 1, n, k)

        Returns
        -------
        ndarray, shape (nt, n, k)
        """
        raise NotImplementedError

    def dense(self):
        """M, C, K as dense stacks, each of shape (nt, n, n)."""
        raise NotImplementedError

    def pencil(self, t):
        """The symmetric parts of K and M at time t of the batch, (K_s, M_s), each (n, n):
        dense arrays here, sparse matrices where the operators are sparse."""
        M, _, K = self[t:t + 1].dense()
        return 0.5 * (K[0] + K[0].T), 0.5 * (M[0] + M[0].T)

    def factorize(self, a_m, a_c, a_k):
        """Factorize ``S = a_m M + a_c C + a_k K`` once for all nt times.

        Returns
        -------
        solve : callable
            ``solve(rhs) -> S^-1 rhs`` for rhs of shape (nt or 1, n, k).
        """
        raise NotImplementedError

    def eliminate(self, a_m, a_c):
        """Like :meth:`factorize` with a_k = 0, by the paper's elimination of p (Eqs. 29-32).

        Only operators with ``paired = True`` have it.
        """
        raise NotImplementedError("the paper's elimination needs the paired block form")

    def force(self, w):
        """F scaled by the homogeneous weight w (a number, or shape (1, 1, k)): (nt, n, k)."""
        return self.F[..., None] * w

    def residual(self, x=None, v=None, a=None, w=1.0):
        """``M a + C v + K x + F w``: the left side of the equations of motion, (nt, n, k).

        A term left out (None) is zero.
        """
        out = self.force(w)
        for which, y in (("M", a), ("C", v), ("K", x)):
            if y is not None:
                out = out + self.mv(which, y)
        return out

    def at(self, i):
        """Time i of the batch as operators of one time (the direct kernel's unit of work)."""
        return self[i:i + 1]

    def terms(self, a, b):
        """M, C, K and F at times a:b (at most :attr:`block` of them) as the compiled kernels
        (:mod:`flexarm.timestep.kernels`) read them: :class:`Terms`, here the dense matrices as
        band stacks of u = n - 1."""
        return Terms.of_bands(np.stack([band_from_dense(A) for A in self[a:b].dense()], axis=1), self.F[a:b])

    def release(self):
        """Hand back memory held for the batch; called by the driver once the batch is done."""


class DenseOps(Operators):
    """Dense stacks M, C, K of shape (nt, n, n) and F of shape (nt, n)."""

    def __init__(self, M, C, K, F):
        self.M, self.C, self.K, self.F = M, C, K, F

    def __len__(self):
        return self.M.shape[0]

    def __getitem__(self, i):
        return DenseOps(self.M[i], self.C[i], self.K[i], self.F[i])

    @property
    def n(self):
        return self.M.shape[-1]

    def dense(self):
        return self.M, self.C, self.K

    def mv(self, which, x):
        return stack_mv(getattr(self, which), x)

    def factorize(self, a_m, a_c, a_k):
        S = a_m * self.M + a_c * self.C
        if a_k:
            S = S + a_k * self.K
        return _inverse(S)


class PairedOps(Operators):
    """The paper's block form (Eqs. 23-24) for x = [p; q], each block of shape (nt, n, n):

        M p'' + Cv p' + Kp p + C1 q' + K1 q + Fp = 0
        M q'' + Cw q' + Kq q - C1 p' + K2 p + Fq = 0

    The coupled 2n x 2n matrices are never formed except to solve with a K term (the
    implicit schemes) or when :meth:`dense` is asked for. ``pool``: a
    :class:`~flexarm.timestep.pool.Pool` the blocks came from, to which :meth:`release` hands
    them back. ``Cw``: the q-rows' rate block where it differs from Cv (a damping that differs
    between the planes, docs/theory.md 9.4); None is Cv itself.
    """

    paired = True
    block = 128             # times of band stacks formed at once for the compiled kernels: in cache
    _bands = None

    def __init__(self, M, Cv, C1, Kp, K1, K2, Kq, Fp, Fq, pool=None, Cw=None):
        self.M, self.Cv, self.C1, self.Kp, self.K1, self.K2, self.Kq = M, Cv, C1, Kp, K1, K2, Kq
        self.Cw = Cv if Cw is None else Cw
        self.F = np.concatenate([Fp, Fq], axis=-1)
        self._pool = pool

    def __len__(self):
        return self.M.shape[0]

    def __getitem__(self, i):
        n = self.M.shape[-1]
        return PairedOps(self.M[i], self.Cv[i], self.C1[i], self.Kp[i], self.K1[i], self.K2[i],
                         self.Kq[i], self.F[i, ..., :n], self.F[i, ..., n:],
                         Cw=None if self.Cw is self.Cv else self.Cw[i])

    @property
    def n(self):
        return 2 * self.M.shape[-1]

    def mv(self, which, x):
        n = self.M.shape[-1]
        p, q = x[:, :n], x[:, n:]
        mv = stack_mv
        if which == "M":
            top, bottom = mv(self.M, p), mv(self.M, q)
        elif which == "C":
            top, bottom = mv(self.Cv, p) + mv(self.C1, q), mv(self.Cw, q) - mv(self.C1, p)
        else:
            top, bottom = mv(self.Kp, p) + mv(self.K1, q), mv(self.K2, p) + mv(self.Kq, q)
        return np.concatenate([top, bottom], axis=1)

    def terms(self, a, b):
        """The coupled M, C, K as :class:`Terms` of band stacks (b - a, 2n, 4n - 1), formed from
        the blocks by :func:`~flexarm.timestep.kernels.paired_bands`: in one buffer, valid until
        the next call (zeroed once; paired_bands writes the same entries at every call)."""
        from .kernels import paired_bands
        n = self.M.shape[-1]
        if self._bands is None or len(self._bands) < b - a:
            self._bands = np.zeros((max(b - a, self.block), 3, 2 * n, 4 * n - 1))
        bands = self._bands[:b - a]
        blocks = (self.M, self.Cv, self.Cw, self.C1, self.Kp, self.K1, self.K2, self.Kq)
        paired_bands(*(np.ascontiguousarray(A[a:b], float) for A in blocks), bands)
        return Terms.of_bands(bands, self.F[a:b])

    def release(self):
        """Hand the blocks back to their pool, if they came from one (the ops is unusable after)."""
        if self._pool is not None:
            self._pool.give([self.M, self.Cv, self.C1, self.Kp, self.K1, self.K2, self.Kq]
                            + ([] if self.Cw is self.Cv else [self.Cw]))

    def dense(self):
        """The coupled M, C, K of shape (nt, 2n, 2n)."""
        zero = np.zeros_like(self.M)
        return (_blocks(self.M, zero, zero, self.M), _blocks(self.Cv, self.C1, -self.C1, self.Cw),
                _blocks(self.Kp, self.K1, self.K2, self.Kq))

    def factorize(self, a_m, a_c, a_k):
        if a_k:
            M, C, K = self.dense()
            return _inverse(a_m * M + a_c * C + a_k * K)
        A_v, A_w, B = self._rate_blocks(a_m, a_c)
        return _inverse(_blocks(A_v, B, -B, A_w))

    def _rate_blocks(self, a_m, a_c):
        """A_v = a_m M + a_c Cv, A_w = a_m M + a_c Cw (A_v itself where Cw is Cv), B = a_c C1."""
        A_v = a_m * self.M + a_c * self.Cv
        A_w = A_v if self.Cw is self.Cv else a_m * self.M + a_c * self.Cw
        return A_v, A_w, a_c * self.C1

    def eliminate(self, a_m, a_c):
        """Solve [[A_v, B], [-B, A_w]] [p; q] = [F1; F2], A_v = a_m M + a_c Cv, A_w = a_m M + a_c Cw,
        B = a_c C1, as the paper does (Eqs. 29-32, where A_w = A_v)."""
        A, A_w, B = self._rate_blocks(a_m, a_c)
        n = A.shape[-1]
        A_inv = np.linalg.inv(A)
        K_star_inv = np.linalg.inv(A_w + B @ A_inv @ B)        # K* = A_w + B A_v^-1 B (Eq. 32)

        def solve(rhs):
            F1, F2 = rhs[:, :n], rhs[:, n:]
            A_inv_F1 = A_inv @ F1
            q = K_star_inv @ (F2 + B @ A_inv_F1)                # K* q+ = F2 + B A_v^-1 F1 (Eq. 32)
            p = A_inv_F1 - A_inv @ (B @ q)                      # p+ = A_v^-1 (F1 - B q+) (Eq. 31)
            return np.concatenate([p, q], axis=1)

        return solve


def _blocks(a, b, c, d):
    """[[a, b], [c, d]] of stacks (nt, n, n): (nt, 2n, 2n)."""
    return np.concatenate([np.concatenate([a, b], -1), np.concatenate([c, d], -1)], -2)


def _inverse(S):
    S_inv = np.linalg.inv(S)
    return lambda rhs: S_inv @ rhs


class Terms(NamedTuple):
    """M, C, K and F at a block of nb times as the compiled kernels form them, a time at a time:

        op(t) = bands[t, op] + sum_f sum_(d, e) coef[t, op, f, d, e] A_f (x) E_de + local[t, op]

    op 0, 1, 2 for M, C, K. ``bands`` are band stacks in the layout of
    :mod:`flexarm.timestep.layout`: M, C and K, or (a second axis of 1) K's alone, M's and C's
    zero (the compiled lagged step's tangent on the FEM's forms). The forms carry two
    interleaved directions (the FEM's v, w) that share their matrices: unknown i is entry
    J = (i + skip) // 2 of direction d = (i + skip) % 2 (``skip`` leading entries removed, the
    clamped root's), A_f is form f's matrix in one direction, used on its first
    ``limit[t, f]`` columns (the others zero), stored by diagonals,
    ``forms[f, k, J] = A_f[J + k - p, J]`` (nf, 2p + 1, n_dir), and E_de couples direction e's
    unknowns into direction d's equations. ``local[t, op]`` (m, m) is added at rows and columns
    ``offset[t] + (0..m-1)`` (those outside the matrix dropped). A part that is absent has a
    zero-length axis (``bands`` no times, ``forms`` none, ``local`` m = 0).

    bands (nb or 0, 3 or 1, n, 2u + 1); forms (nf, 2p + 1, n_dir); coef (nb, 3, nf, 2, 2);
    limit (nb, nf) int64; local (nb, 3, m, m); offset (nb,) int64; skip int; F (nb, n):
    C-ordered.
    """

    bands: np.ndarray
    forms: np.ndarray
    coef: np.ndarray
    limit: np.ndarray
    local: np.ndarray
    offset: np.ndarray
    skip: int
    F: np.ndarray

    @classmethod
    def of_bands(cls, bands, F):
        """Terms of band stacks alone: M, C, K stacked as ``bands`` (nb, 3, n, 2u + 1)."""
        nb = bands.shape[0]
        bands = np.ascontiguousarray(bands, float)
        return cls(bands, np.zeros((0, 1, 0)), np.zeros((nb, 3, 0, 2, 2)), np.zeros((nb, 0), np.int64),
                   np.zeros((nb, 3, 0, 0)), np.zeros(nb, np.int64), 0, np.ascontiguousarray(F, float))

    def at(self, j, K=None, F=None):
        """Time j alone, as Terms of one time; ``K`` (n, 2u + 1) added to K's bands and ``F``
        (n,) in place of F, if given."""
        one = slice(j, j + 1)
        bands = self.bands[one] if len(self.bands) else self.bands
        if K is not None:
            bands = bands.copy() if len(bands) else np.zeros((1, 3) + K.shape)
            bands[0, 2] += K
        return Terms(bands, self.forms, self.coef[one], self.limit[one], self.local[one], self.offset[one],
                     self.skip, self.F[one] if F is None else F[None])
