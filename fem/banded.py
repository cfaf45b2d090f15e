"""Banded coefficients for the integrators: the ops interface of :mod:`arm.linalg` on band storage.

The FEM unknowns are ordered node by node, (v, w) interleaved, so every matrix of the
coupled system is banded (half-bandwidth u). A band is stored column by column:
``B[j, k] = A[j + k - u, j]``, shape (n, 2u + 1), so that ``B.T`` is LAPACK's band storage
``ab[k, j]`` in Fortran order, handed to BLAS and LAPACK without a copy. A batch of nt times
is a stack (nt, n, 2u + 1). Each step costs one banded LU factorization and solve.
"""

import numpy as np
from scipy.linalg.blas import dgbmv
from scipy.linalg.lapack import dgbtrf, dgbtrs

from arm.linalg import DenseOps


def band_from_coo(rows, cols, vals, n, u):
    """The band (n, 2u + 1) of a sparse n x n matrix given by COO triplets (summed)."""
    B = np.zeros((n, 2 * u + 1))
    np.add.at(B, (cols, u + rows - cols), vals)
    return B


def dense_from_band(B, u):
    """The dense matrices (nt, n, n) of band stacks (nt, n, 2u + 1)."""
    nt, n, _ = B.shape
    out = np.zeros((nt, n, n))
    j = np.arange(n)
    for k in range(2 * u + 1):
        i = j + k - u
        ok = (i >= 0) & (i < n)
        out[:, i[ok], j[ok]] = B[:, j[ok], k]
    return out


class BandedOps:
    """M, C, K as band stacks (nt, n, 2u + 1) and F (nt, n): the methods of arm.linalg.DenseOps.

    One time at a time (the direct kernel) goes through :meth:`band` and :meth:`factors`.
    """

    paired = False

    def __init__(self, M, C, K, F, u, _root=None, _offset=0):
        self.M, self.C, self.K, self.F, self.u = M, C, K, F, u
        self._parent, self._offset, self._combined, self._pivots = _root, _offset, {}, {}

    @property
    def _root(self):
        """The batch this is a slice of (no self-reference: a cycle would keep every batch alive
        until the garbage collector runs)."""
        return self._parent if self._parent is not None else self

    def __len__(self):
        return self.F.shape[0]

    def step(self, i):
        """Time i of the batch as a lean :class:`BandedStep` (the direct kernel's unit of work)."""
        return BandedStep(self._root, self._offset + i)

    def __getitem__(self, i):
        """A slice of times, sharing the batch's combined matrices; a slice of one time is a
        :class:`BandedStep`."""
        times = range(len(self))[i]
        if len(times) == 1:
            return BandedStep(self._root, self._offset + times[0])
        return BandedOps(self.M[i], self.C[i], self.K[i], self.F[i], self.u, self._root,
                         self._offset + (times[0] if len(times) else 0))

    @property
    def n(self):
        return self.F.shape[1]

    def band(self, op, t):
        """The band (n, 2u + 1) of op ('M', 'C' or 'K') at time t of the batch."""
        return getattr(self, op)[t]

    def lu_band(self, key, t):
        """a_m M + a_c C + a_k K, key = (a_m, a_c, a_k), at time t laid out for dgbtrf:
        (n, 3u + 1), LAPACK's u rows of fill-in first. Formed once for the batch, since a
        scheme uses the same combination at every step; :meth:`factors` overwrites it."""
        if key not in self._combined:
            u, (a_m, a_c, a_k) = self.u, key
            S = np.zeros(self.M.shape[:2] + (3 * u + 1,))
            S[:, :, u:] = a_m * self.M + a_c * self.C + a_k * self.K
            self._combined[key] = S
        return self._combined[key][t]

    def factors(self, a_m, a_c, a_k, t):
        """The banded LU factors (LAPACK dgbtrf, in place) of a_m M + a_c C + a_k K at time t of
        the batch, in Fortran band storage, and the pivots; computed once, when first asked for
        (just before its solve, while the matrix is in cache)."""
        root, key, u = self._root, (a_m, a_c, a_k), self.u
        S = root.lu_band(key, t)
        pivots = root._pivots.setdefault(key, {})
        if t not in pivots:
            _, pivots[t], info = dgbtrf(S.T, u, u, overwrite_ab=1)      # S.T: Fortran order, in place
            if info != 0:
                raise np.linalg.LinAlgError(f"singular banded matrix (dgbtrf info = {info})")
        return S.T, pivots[t]

    def dense(self):
        return tuple(dense_from_band(A, self.u) for A in (self.M, self.C, self.K))

    def mv(self, which, x):
        """``which`` ('M', 'C' or 'K') times x of shape (nt or 1, n, k): BLAS dgbmv."""
        A, u, n = getattr(self, which), self.u, self.n
        if n < 2 * u + 1:                                  # dgbmv wants n >= 2u + 1
            return dense_from_band(A, u) @ x
        out = np.empty((max(len(A), x.shape[0]), n, x.shape[-1]))
        for t in range(out.shape[0]):
            At, xt = A[t if len(A) > 1 else 0], x[t if x.shape[0] > 1 else 0]
            for c in range(x.shape[-1]):
                out[t, :, c] = dgbmv(n, n, u, u, 1.0, At.T, xt[:, c])
        return out

    def force(self, w):
        return self.F[..., None] * w

    residual = DenseOps.residual

    def solver(self, a_m, a_c, a_k, schur=False):
        """A function rhs -> (a_m M + a_c C + a_k K)^-1 rhs: one banded LU per time."""
        steps = [self.step(t).solver(a_m, a_c, a_k) for t in range(len(self))]

        def solve(rhs):
            return np.concatenate([s(rhs[t if rhs.shape[0] > 1 else 0][None]) for t, s in enumerate(steps)])

        return solve


class Pool:
    """Arrays handed back by finished blocks and batches, reused by the next ones (a reused
    array is still in cache; freeing and reallocating large ones costs page faults). It keeps
    the ``keep`` most recently returned."""

    def __init__(self, keep=8):
        self.free, self.keep = [], keep

    def take(self, shape):
        for i in range(len(self.free) - 1, -1, -1):
            if self.free[i].shape == shape:
                return self.free.pop(i)
        return np.empty(shape)

    def give(self, arrays):
        self.free.extend(a if a.base is None else a.base for a in arrays)
        del self.free[:-self.keep]


BLOCK_BYTES = 8e6       # the direct kernel's matrices are formed about this much at a time


class LazyBandedOps(BandedOps):
    """BandedOps whose M, C, K and their combinations are formed on demand from parts.

    parts: ``{op: (coefs (nt, P), pieces (P, n, 2u + 1))}`` for op in "MCK", the distributed
    terms as coefficients times constant bands; prefix: (columns (nt,), coefficient (nt,), band
    (n, 2u + 1)), K's term coefficient times the band's first columns[t] matrix columns (rows
    of the band storage), the others zero; local: ``{op: (nt, 16, 4)}``, the matrices of elements ``cells`` (nt,),
    entries [t, (a, b), (d, e)] placed by ``index(width) -> (n_cells, 64)``
    (:meth:`fem.mesh.Mesh.local_index`).

    A time's matrices are formed with those of its block of times, one matrix product per
    run of times in one element and one scatter, sized to stay in cache until the steps use
    them (:data:`BLOCK_BYTES`). What a time's :class:`BandedStep` hands out (its bands, its
    solver's factors) is a view of the block: valid until a time of another block of the same
    matrix is used, or :meth:`release`; the schemes use each at once.
    """

    def __init__(self, parts, prefix, local, cells, index, F, u, pool=None):
        self._parts, self._prefix, self._local, self._cells, self._index = parts, prefix, local, cells, index
        self.F, self.u = F, u
        self._parent, self._offset, self._combined, self._pivots = None, 0, {}, {}
        self._blocks, self._cache = {}, {}
        self._pool = pool if pool is not None else Pool()
        n = F.shape[1]
        self.block = int(np.clip(BLOCK_BYTES // (8 * n * (3 * (2 * u + 1) + 3 * u + 1)), 1, 128))

    def release(self):
        """Hand this batch's matrices back to the pool for the next batch; the ops is unusable after."""
        self._pool.give(list(self._combined.values()) + [a for _, a in self._blocks.values()])
        self._combined, self._blocks, self._pivots = {}, {}, {}

    def _pieces(self, used, width):
        """The pieces of ops ``used``, padded to the width: (P, n * width), with one more row
        for K's prefix term, which :meth:`_form` rewrites for each run of times."""
        key = (used, width)
        if key not in self._cache:
            pieces = np.concatenate([self._parts[op][1] for op in used])
            rows = max(2, len(pieces) + ("K" in used))     # matmul over an inner dimension of 1 is slow
            padded = np.zeros((rows, self.n, width))
            padded[:len(pieces), :, width - (2 * self.u + 1):] = pieces
            self._cache[key] = padded.reshape(rows, -1)
            band = np.zeros((self.n, width))
            band[:, width - (2 * self.u + 1):] = self._prefix[2]
            self._cache["prefix", width] = band.reshape(-1)
        return self._cache[key]

    def _form(self, weights, width, a, b):
        """sum_op weights[op] op at times a:b, as bands (b - a, n, width) with the band in the
        last 2u + 1 columns."""
        used = tuple(op for op in "MCK" if weights.get(op))
        pieces, nb, n = self._pieces(used, width), b - a, self.n
        coefs = [weights[op] * self._parts[op][0][a:b] for op in used]
        out = self._pool.take((self.block if nb <= self.block else nb, n, width))[:nb]   # one shape per width
        flat = out.reshape(nb, n * width)
        if "K" in used:                 # the prefix band's first columns, run by run of one element
            columns, coef, _ = self._prefix
            coefs = np.concatenate(coefs + [weights["K"] * coef[a:b, None]], axis=1)
            prefix, columns = self._cache["prefix", width], columns[a:b] * width
            starts = [0] + list(np.flatnonzero(columns[1:] != columns[:-1]) + 1)
            for r0, r1 in zip(starts, starts[1:] + [nb]):
                c = columns[r0]
                pieces[-1, :c] = prefix[:c]
                pieces[-1, c:] = 0.0
                np.matmul(coefs[r0:r1], pieces, out=flat[r0:r1])
        else:
            coefs = np.concatenate(coefs + [np.zeros((nb, len(pieces) - sum(c.shape[1] for c in coefs)))], axis=1)
            np.matmul(coefs, pieces, out=flat)
        local = sum(weights[op] * self._local[op][a:b] for op in used)
        index = self._index(width)[self._cells[a:b]] + (n * width) * np.arange(nb)[:, None]
        out.reshape(-1)[index] += local.reshape(nb, 64)      # repeated only at the unread [0, 0]
        return out

    def _matrix(self, op):
        """M, C or K of the whole batch (nt, n, 2u + 1), formed on first use."""
        if op not in self._combined:
            self._combined[op] = self._form({op: 1.0}, 2 * self.u + 1, 0, len(self))
        return self._combined[op]

    M = property(lambda self: self._matrix("M"))
    C = property(lambda self: self._matrix("C"))
    K = property(lambda self: self._matrix("K"))

    def __getitem__(self, i):
        times = range(len(self))[i]
        if len(times) == 1:
            return BandedStep(self, times[0])
        return BandedOps(self.M[i], self.C[i], self.K[i], self.F[i], self.u)

    def solver(self, a_m, a_c, a_k, schur=False):
        return self[:].solver(a_m, a_c, a_k)     # on whole-batch matrices: a block serves one time at a time

    def _at(self, key, t):
        """Time t of matrix key: an op ('M', 'C' or 'K', band (n, 2u + 1)) or a combination
        (a_m, a_c, a_k) laid out for dgbtrf (n, 3u + 1); its block is formed when first needed."""
        first, array = self._blocks.get(key, _NO_BLOCK)
        if not first <= t < first + len(array):
            first, array = self._block(key, t)
        return array[t - first]

    band = lu_band = _at

    def _block(self, key, t):
        """Form the block of times holding t of matrix key (the previous block of the same
        matrix goes back to the pool): (first time, array)."""
        _, array = self._blocks.pop(key, (0, None))
        if array is not None:
            self._pool.give([array])
        if isinstance(key, str):
            weights, width = {key: 1.0}, 2 * self.u + 1
        else:
            weights, width = dict(zip("MCK", key)), 3 * self.u + 1
        first = t - t % self.block
        block = self._blocks[key] = (first, self._form(weights, width, first, min(first + self.block, len(self))))
        self._pivots.pop(key, None)
        return block


_NO_BLOCK = (0, ())


class BandedStep:
    """One time of a :class:`BandedOps` batch, with the same methods on vectors (1, n, k)."""

    __slots__ = ("ops", "t", "u", "n")
    paired = False

    def __init__(self, ops, t):
        self.ops, self.t, self.u, self.n = ops, t, ops.u, ops.F.shape[1]

    def __len__(self):
        return 1

    M = property(lambda self: self.ops.band("M", self.t)[None])
    C = property(lambda self: self.ops.band("C", self.t)[None])
    K = property(lambda self: self.ops.band("K", self.t)[None])
    F = property(lambda self: self.ops.F[self.t:self.t + 1])
    dense = BandedOps.dense
    force = BandedOps.force

    def residual(self, x=None, v=None, a=None, w=1.0):
        """M a + C v + K x + F w, accumulated by dgbmv in one vector when it can (one state, w a number)."""
        u, n, ops, t = self.u, self.n, self.ops, self.t
        terms = [(op, y) for op, y in (("M", a), ("C", v), ("K", x)) if y is not None]
        if n < 2 * u + 1 or type(w) is not float or any(y.shape != (1, n, 1) for _, y in terms):
            return BandedOps.residual(self, x, v, a, w)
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

    def solver(self, a_m, a_c, a_k, schur=False):
        u = self.u
        lu, piv = self.ops.factors(a_m, a_c, a_k, self.t)
        return lambda rhs: dgbtrs(lu, u, u, rhs[0], piv)[0].reshape(rhs.shape)
