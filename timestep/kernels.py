"""Compiled time loops (numba): the schemes' steps over a block of times, one call a block.

A kernel executes a scheme family's :meth:`~flexarm.timestep.schemes.Scheme.step` with the
family's ``constants`` and the same elementwise update functions as the numpy step
(:mod:`flexarm.timestep.schemes`), on the coefficients of a block of nt times as band stacks
``B[t, j, k] = A[t, j + k - u, j]`` (nt, n, 2u + 1), as in :mod:`flexarm.timestep.banded` (a
dense matrix is the band u = n - 1). Each step forms its matrix in LAPACK's band layout,
factorizes it by a banded LU with partial pivoting (LAPACK dgbtf2's algorithm: the same pivots,
fill and operations) and solves as dgbtrs. The state is updated in place.

Compiled once per machine: ``cache=True`` keeps the machine code beside this file in
``__pycache__`` (or, where that is read-only, in numba's user cache dir, ``~/.cache/numba``;
``NUMBA_CACHE_DIR`` overrides both), so a new process (a sweep's worker too) loads it instead
of compiling. The first run after an install compiles what it uses, about 10 s on a busy
2-core machine (README, Kernels); a forked sweep worker imports numba and loads the kernels in
0.5 s.
"""

import numpy as np
from numba import njit

from . import schemes


def _jit(f):
    """``njit(cache=True)``; where no cache folder is writable (neither beside this file nor
    numba's user cache dir), numba refuses to cache, and the kernels are compiled in every
    process instead."""
    try:
        return njit(cache=True, nogil=True)(f)
    except RuntimeError:                    # "cannot cache function ...: no locator available"
        return njit(nogil=True)(f)


def _inline(f):
    """Inlined (numba IR) where it is called, so that a constant bandwidth there reaches every loop."""
    try:
        return njit(cache=True, inline="always", nogil=True)(f)
    except RuntimeError:                    # as _jit
        return njit(inline="always", nogil=True)(f)


#: The half-bandwidth compiled with constant loop bounds, the FEM's (the same operations; on
#: random diagonally dominant bands of 132 and 516 unknowns the LU is 1.7x and the products 2x
#: faster, on the FEM's own, which pivot about every other column, a step 10-20 % faster);
#: others run the same code with variable bounds.
FIXED_BAND = 7

cd_combination, cd_rhs = _jit(schemes.cd_combination), _jit(schemes.cd_rhs)
newmark_predict, alpha_predict = _jit(schemes.newmark_predict), _jit(schemes.alpha_predict)
newmark_correct = _jit(schemes.newmark_correct)


@_jit
def band_lu(W, kl, ku, piv, m):
    """Factorize in place, with partial pivoting, the matrix S (n, n) in LAPACK's band layout
    by columns: ``W[j, kl + ku + i - j] = S[i, j]`` (n, 2 kl + ku + 1; the first kl entries of
    each column start zero: the fill). As LAPACK dgbtf2: the first largest pivot of each column,
    its fill tracked up to the farthest pivot row's band, the multipliers scaled by 1/pivot.

    Afterwards W holds U and the multipliers as dgbtf2 leaves them and ``piv[j]`` the row
    swapped with j; m (kl,) is work space. Returns -1, or the first column with a zero pivot."""
    n, kv, singular, ju = W.shape[0], kl + ku, -1, 0
    for j in range(n):
        km, col_j = min(kl, n - 1 - j), W[j]
        p, big = 0, abs(col_j[kv])
        for i in range(1, km + 1):
            if abs(col_j[kv + i]) > big:
                p, big = i, abs(col_j[kv + i])
        piv[j] = j + p
        if big == 0.0:
            singular = j if singular < 0 else singular
            continue
        ju = max(ju, min(j + ku + p, n - 1))
        if p != 0:
            for col in range(j, ju + 1):
                r = kv + j - col
                W[col, r], W[col, r + p] = W[col, r + p], W[col, r]
        inv = 1.0 / col_j[kv]
        for i in range(km):
            col_j[kv + 1 + i] *= inv
            m[i] = col_j[kv + 1 + i]
        for col in range(j + 1, ju + 1):
            r = kv + j - col
            y = W[col, r]
            if y != 0.0:
                if km == kl:                    # whole columns: fixed bounds
                    for i in range(kl):
                        W[col, r + 1 + i] -= m[i] * y
                else:
                    for i in range(km):
                        W[col, r + 1 + i] -= m[i] * y
    return singular


@_jit
def band_solve(W, kl, ku, piv, b):
    """Solve S x = b in place with the factors of :func:`band_lu`, b (n,): as LAPACK dgbtrs
    (the swaps and L column by column, then U column by column, as dtbsv)."""
    n, kv = W.shape[0], kl + ku
    for j in range(n - 1):
        p = piv[j]
        if p != j:
            b[j], b[p] = b[p], b[j]
        bj = b[j]
        for i in range(1, min(kl, n - 1 - j) + 1):
            b[j + i] -= W[j, kv + i] * bj
    for j in range(n - 1, -1, -1):
        if b[j] != 0.0:
            b[j] /= W[j, kv]
            bj = b[j]
            for i in range(max(0, j - kv), j):
                b[i] -= bj * W[j, kv + i - j]


@_jit
def mv_add(A, x, y, u):
    """y += A x for a band A (n, 2u + 1), ``A[j, k] = S[j + k - u, j]``; x, y (n,). Column by
    column, as BLAS dgbmv."""
    n = A.shape[0]
    for j in range(n):
        xj = x[j]
        if u <= j < n - u:                      # a whole column (fixed bounds)
            for k in range(2 * u + 1):
                y[j - u + k] += A[j, k] * xj
        else:
            for i in range(max(0, j - u), min(n, j + u + 1)):
                y[i] += A[j, i - j + u] * xj


@_jit
def combine(W, M, C, K, am, ac, ak, u):
    """W <- a_m M + a_c C + a_k K (bands (n, 2u + 1)) in the layout of :func:`band_lu`
    (n, 3u + 1), the fill zero; K is not read when a_k = 0."""
    n = M.shape[0]
    for j in range(n):
        for r in range(u):
            W[j, r] = 0.0
        if ak != 0.0:
            for k in range(2 * u + 1):
                W[j, u + k] = am * M[j, k] + ac * C[j, k] + ak * K[j, k]
        else:
            for k in range(2 * u + 1):
                W[j, u + k] = am * M[j, k] + ac * C[j, k]


@_jit
def paired_bands(M, Cv, C1, Kp, K1, K2, Kq, BM, BC, BK):
    """Fill the zero band stacks BM, BC, BK (nt, 2n, 4n - 1; u = 2n - 1) with the coupled M, C, K
    of the paper's blocks (nt, n, n each; :class:`~flexarm.timestep.operators.PairedOps`):
    [[M, 0], [0, M]], [[Cv, C1], [-C1, Cv]], [[Kp, K1], [K2, Kq]]; entry (i, j) at [t, j, u + i - j]."""
    nt, n = M.shape[0], M.shape[1]
    u = 2 * n - 1
    for t in range(nt):
        for j in range(n):
            for i in range(n):
                d, below, above = u + i - j, u + n + i - j, u - n + i - j
                BM[t, j, d], BM[t, n + j, d] = M[t, i, j], M[t, i, j]
                BC[t, j, d], BC[t, j, below], BC[t, n + j, above], BC[t, n + j, d] = Cv[t, i, j], -C1[t, i, j], C1[t, i, j], Cv[t, i, j]
                BK[t, j, d], BK[t, j, below], BK[t, n + j, above], BK[t, n + j, d] = Kp[t, i, j], K2[t, i, j], K1[t, i, j], Kq[t, i, j]


@_jit
def _finite(x):
    for xi in x:
        if not np.isfinite(xi):
            return False
    return True


@_jit
def central_difference(M, C, K, F, k, x, x_prev, X):
    """Central difference (:class:`~flexarm.timestep.schemes.CentralDifference`) over the nt
    times of the band stacks M, C, K (nt, n, 2u + 1) and F (nt, n): from (x, x_prev) (n,),
    updated in place; the displacements into X (nt, n). k: the scheme's constants.

    Returns the number of steps done: nt, fewer after a non-finite displacement (its row the
    last written), or -(1 + step) at a singular matrix."""
    u = M.shape[2] // 2
    if u == FIXED_BAND:
        return _central_difference(M, C, K, F, k, x, x_prev, X, FIXED_BAND)
    return _central_difference(M, C, K, F, k, x, x_prev, X, u)


@_inline
def _central_difference(M, C, K, F, k, x, x_prev, X, u):
    nt, n = F.shape
    h = k[0]
    W, piv, m = np.empty((n, 3 * u + 1)), np.empty(n, np.int64), np.empty(u)
    z, Mz, Cx, Kx = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for t in range(nt):
        for i in range(n):
            z[i] = cd_combination(x[i], x_prev[i])
        Mz[:], Cx[:], Kx[:] = 0.0, 0.0, 0.0
        mv_add(M[t], z, Mz, u)
        mv_add(C[t], x_prev, Cx, u)
        mv_add(K[t], x, Kx, u)
        combine(W, M[t], C[t], K[t], 2.0, h, 0.0, u)
        if band_lu(W, u, u, piv, m) >= 0:
            return -(1 + t)
        for i in range(n):
            z[i] = cd_rhs(Mz[i], Cx[i], Kx[i], F[t, i], h)
        band_solve(W, u, u, piv, z)
        x_prev[:] = x
        x[:] = z
        X[t] = x
        if not _finite(x):
            return t + 1
    return nt


@_jit
def newmark(M, C, K, F, k, x, v, a, A, X):
    """Newmark and generalized-alpha (:class:`~flexarm.timestep.schemes.NewmarkFamily`), as
    :func:`central_difference`, from (x, v, a, A) (n,) (A unused by Newmark, n_state = 3)."""
    u = M.shape[2] // 2
    if u == FIXED_BAND:
        return _newmark(M, C, K, F, k, x, v, a, A, X, FIXED_BAND)
    return _newmark(M, C, K, F, k, x, v, a, A, X, u)


@_inline
def _newmark(M, C, K, F, k, x, v, a, A, X, u):
    nt, n = F.shape
    h, b, g, am, af, c, wm, wc, wk = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8]
    alpha = k[9] == 4.0
    W, piv, m = np.empty((n, 3 * u + 1)), np.empty(n, np.int64), np.empty(u)
    xp, vp, Ap, r = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for t in range(nt):
        for i in range(n):
            if alpha:
                xp[i], vp[i], Ap[i] = alpha_predict(x[i], v[i], a[i], A[i], h, b, g, am, af)
            else:
                xp[i], vp[i] = newmark_predict(x[i], v[i], a[i], h, b, g)
        r[:] = F[t]
        mv_add(C[t], vp, r, u)
        mv_add(K[t], xp, r, u)
        r[:] = -r
        combine(W, M[t], C[t], K[t], wm, wc, wk, u)
        if band_lu(W, u, u, piv, m) >= 0:
            return -(1 + t)
        band_solve(W, u, u, piv, r)
        for i in range(n):
            x[i], v[i] = newmark_correct(xp[i], vp[i], r[i], h, b, g, c)
            a[i] = r[i]
            if alpha:
                A[i] = Ap[i] + c * r[i]
        X[t] = x
        if not _finite(x):
            return t + 1
    return nt


#: The compiled kernel of each scheme family (:attr:`flexarm.timestep.schemes.Scheme.family`).
KERNELS = {"central-difference": central_difference, "newmark": newmark}
