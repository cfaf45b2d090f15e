"""Compiled time loops (numba): the schemes' steps over a block of times, one call a block.

A kernel executes a scheme family's :meth:`~flexarm.timestep.schemes.Scheme.step` with the
family's ``constants`` and the same elementwise update functions as the numpy step
(:mod:`flexarm.timestep.schemes`), on the coefficients of a block of nt times as
:class:`~flexarm.timestep.operators.Terms`: band stacks (the modal solver's paired blocks, a dense
matrix as the band u = n - 1), or the FEM's forms, per-direction matrices with a 2 x 2
coefficient each, and the element matrices at the mass. Each step forms what it needs from them
(:func:`apply`: the products with M, C, K; :func:`combine`: the step's matrix in LAPACK's band
layout), factorizes by a banded LU with threshold partial pivoting on the symmetrically scaled
matrix (:data:`PIVOT_THRESHOLD`; dgbtf2's operations, its partial pivoting the case of unit
weights and threshold 1) and solves as dgbtrs; a step whose matrix is the step before's, bit for
bit (:func:`unchanged`: the mass at rest and the rates held, half the steps of the paper's cases
1-4), keeps its factors. The state is updated in place.

Compiled once per machine: ``cache=True`` keeps the machine code beside this file in
``__pycache__`` (or, where that is read-only, in numba's user cache dir, ``~/.cache/numba``;
``NUMBA_CACHE_DIR`` overrides both), so a new process (a sweep's worker too) loads it instead
of compiling. The first run after an install compiles what it uses (README, Kernels); a forked
sweep worker imports numba and loads the kernels in 0.5 s.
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
#: faster); others run the same code with variable bounds.
FIXED_BAND = 7

cd_combination, cd_rhs = _jit(schemes.cd_combination), _jit(schemes.cd_rhs)
newmark_predict, alpha_predict = _jit(schemes.newmark_predict), _jit(schemes.alpha_predict)
newmark_correct = _jit(schemes.newmark_correct)


#: The banded LU keeps the diagonal as pivot unless an entry below it is more than 1/PIVOT_THRESHOLD
#: times larger, both weighed by the matrix's symmetric diagonal scaling (threshold partial
#: pivoting, :func:`band_lu`). The schemes' step matrices M + a_c C + a_k K are dominated by the
#: symmetric positive definite M; scaled, every multiplier stays below 1/PIVOT_THRESHOLD, so the
#: growth of the factors is bounded as partial pivoting bounds it (by 1 + 1/threshold a column
#: instead of 2). Measured on the FEM's step matrices (case 3, 8 to 128 elements, Newmark and
#: central difference): no row swap at all, largest |U| at most 1.0 of the largest |S|, and a
#: solve 5 to 70 times more accurate than LAPACK dgbtrf's partial pivoting, which swaps rows in
#: 82 to 506 of the columns, because the Hermite mass matrix's slope diagonals are h^2 smaller
#: than its value diagonals (tests/test_kernels.py).
PIVOT_THRESHOLD = 0.1


@_jit
def pivot_weights(W, kv, g):
    """The weights g (n,) by which :func:`band_lu` compares a column's entries, 1/|S_ii| (the
    squares of the symmetric scaling to a unit diagonal; a zero diagonal: 1/ its column's largest
    |entry|, or 1), for S in :func:`band_lu`'s layout W with the diagonal in column kv."""
    n = W.shape[0]
    for i in range(n):
        a = abs(W[i, kv])
        if a == 0.0:
            for k in range(max(0, kv - i), min(W.shape[1], kv + n - i)):
                a = max(a, abs(W[i, k]))
        g[i] = 1.0 / a if a > 0.0 else 1.0


def _band_lu(W, kl, ku, piv, m, g, tau):
    """Factorize in place, with threshold partial pivoting, the matrix S (n, n) in LAPACK's band
    layout by columns: ``W[j, kl + ku + i - j] = S[i, j]`` (n, 2 kl + ku + 1; the first kl entries
    of each column start zero: the fill). As LAPACK dgbtf2 (its fill tracked up to the farthest
    pivot row's band, the multipliers scaled by 1/pivot), except for the choice of pivot: with
    weights g (n,) (:func:`pivot_weights`; permuted here with the rows), the diagonal stays
    unless ``g_j S_jj^2 < tau^2 max_i g_i S_ij^2``, then the first largest ``g_i S_ij^2``. With
    g = 1 and tau = 1 this is dgbtf2 itself: the same pivots, fill and operations.

    Afterwards W holds U and the multipliers as dgbtf2 leaves them and ``piv[j]`` the row
    swapped with j; m (kl,) is work space. Returns -1, or the first column with a zero pivot."""
    n, kv, tau2 = W.shape[0], kl + ku, tau * tau
    j = 0
    while j < n - max(kl, ku):                  # until the first swap: whole columns, no fill
        col_j = W[j]
        big = 0.0
        for i in range(1, kl + 1):
            big = max(big, g[j + i] * col_j[kv + i] * col_j[kv + i])
        keep = g[j] * col_j[kv] * col_j[kv]
        if keep == 0.0 or keep < tau2 * big:
            break
        piv[j] = j
        inv = 1.0 / col_j[kv]
        for i in range(kl):
            col_j[kv + 1 + i] *= inv
        for c in range(1, ku + 1):
            col = W[j + c]
            y = col[kv - c]
            for i in range(kl):
                col[kv - c + 1 + i] -= col_j[kv + 1 + i] * y
        j += 1
    singular, ju = -1, min(j - 1 + ku, n - 1) if j > 0 else 0
    for j in range(j, n):
        km, col_j = min(kl, n - 1 - j), W[j]
        p, big = 0, g[j] * col_j[kv] * col_j[kv]
        for i in range(1, km + 1):
            if g[j + i] * col_j[kv + i] * col_j[kv + i] > big:
                p, big = i, g[j + i] * col_j[kv + i] * col_j[kv + i]
        if p != 0 and g[j] * col_j[kv] * col_j[kv] >= tau2 * big:
            p = 0
        piv[j] = j + p
        if big == 0.0:
            singular = j if singular < 0 else singular
            continue
        ju = max(ju, min(j + ku + p, n - 1))
        if p != 0:
            g[j], g[j + p] = g[j + p], g[j]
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
                for i in range(km):
                    W[col, r + 1 + i] -= m[i] * y
    return singular


def _band_solve(W, kl, ku, piv, b):
    """Solve S x = b in place with the factors of :func:`band_lu`, b (n,): as LAPACK dgbtrs
    (the swaps and L column by column, then U column by column, as dtbsv)."""
    n, kv = W.shape[0], kl + ku
    for j in range(n - 1):
        p = piv[j]
        if p != j:
            b[j], b[p] = b[p], b[j]
        bj = b[j]
        if j + kl < n:
            for i in range(1, kl + 1):
                b[j + i] -= W[j, kv + i] * bj
        else:
            for i in range(1, n - j):
                b[j + i] -= W[j, kv + i] * bj
    for j in range(n - 1, -1, -1):
        if b[j] != 0.0:
            b[j] /= W[j, kv]
            bj = b[j]
            for i in range(max(0, j - kv), j):
                b[i] -= bj * W[j, kv + i - j]


def _mv_add(A, x, y, u):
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


def _axpy(y, a, x, m):
    """y[:m] += a[:m] x[:m], for m > 0."""
    for i in range(m):
        y[i] += a[i] * x[i]


def _scaled_add(y, a, c, m):
    """y[:m] += c a[:m], for m > 0."""
    for i in range(m):
        y[i] += c * a[i]


def _apply(t, terms, xs, y, first, last, scratch):
    """y (n,) += sum over op = first..last of op(t) xs[op], op 0, 1, 2 for M, C, K at time t of a
    block's :class:`~flexarm.timestep.operators.Terms` (a tuple of its arrays but F, and skip);
    xs (3, n). scratch: :func:`work`'s arrays."""
    bands, forms, coef, limit, local, offset, skip = terms
    n = y.shape[0]
    if bands.shape[0] > 0:
        u = bands.shape[3] // 2
        for op in range(first, last + 1):
            _mv_add_inline(bands[t, op], xs[op], y, u)
    nf = forms.shape[0]
    if nf > 0:
        X, Z, Y, _ = scratch
        p, nd = forms.shape[1] // 2, forms.shape[2]
        for op in range(first, last + 1):       # the vectors by direction, the clamped unknowns zero
            for J in range(skip // 2 + 1):
                X[op, 0, J], X[op, 1, J] = 0.0, 0.0
            for i in range(n):
                X[op, (i + skip) & 1, (i + skip) >> 1] = xs[op, i]
        for d in range(2):
            for J in range(nd):
                Y[d, J] = 0.0
        for f in range(nf):
            L = limit[t, f]
            for d in range(2):                  # equation d: sum_op,e coef[d, e] (A_f x_op,e)
                used = False
                for op in range(first, last + 1):
                    used = used or coef[t, op, f, d, 0] != 0.0 or coef[t, op, f, d, 1] != 0.0
                if not used:
                    continue
                for J in range(L):
                    Z[J] = 0.0
                for op in range(first, last + 1):
                    for e in range(2):
                        if coef[t, op, f, d, e] != 0.0:
                            _scaled_add(Z, X[op, e], coef[t, op, f, d, e], L)
                for k in range(2 * p + 1):      # Y_d[J + o] += A_f[J + o, J] Z[J], o = k - p
                    o = k - p
                    if o >= 0:                  # (views, so that every index is >= 0: vectorized)
                        _axpy(Y[d, o:], forms[f, k], Z, min(L, nd - o))
                    else:
                        _axpy(Y[d], forms[f, k, -o:], Z[-o:], L + o)
        for i in range(n):
            y[i] += Y[(i + skip) & 1, (i + skip) >> 1]
    m, o = local.shape[2], offset[t]
    for op in range(first, last + 1):
        for r in range(m):
            if 0 <= o + r < n:
                acc = 0.0
                for q in range(max(0, -o), min(m, n - o)):
                    acc += local[t, op, r, q] * xs[op, o + q]
                y[o + r] += acc


def _combine_bands(W, M, C, K, am, ac, ak, u):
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


def _combine(t, terms, w, W, u, scratch):
    """W (n, 3u + 1) <- w[0] M + w[1] C + w[2] K at time t of a block's Terms (as :func:`_apply`)
    in the layout of :func:`band_lu`, the fill zero; an op of zero weight is not read."""
    bands, forms, coef, limit, local, offset, skip = terms
    n = W.shape[0]
    if bands.shape[0] > 0:                      # the fill zero, the band w M + w C + w K
        _combine_bands(W, bands[t, 0], bands[t, 1], bands[t, 2], w[0], w[1], w[2], u)
    else:
        flat = W.reshape(-1)
        for i in range(flat.shape[0]):
            flat[i] = 0.0
    nf = forms.shape[0]
    if nf > 0:
        _, _, _, B = scratch
        p, nd = forms.shape[1] // 2, forms.shape[2]
        for d in range(2):                      # block (d, e): sum_f (sum_op w coef[d, e]) A_f
            for e in range(2):
                Bde = B[d, e]
                for k in range(2 * p + 1):
                    for J in range(nd):
                        Bde[k, J] = 0.0
                for f in range(nf):
                    c = 0.0
                    for op in range(3):
                        if w[op] != 0.0:
                            c += w[op] * coef[t, op, f, d, e]
                    if c != 0.0:
                        L = limit[t, f]
                        for k in range(2 * p + 1):
                            _scaled_add(Bde[k], forms[f, k], c, L)
        for J in range(nd):                     # entry (2 (J + k - p) + d, 2 J + e) - skip of S
            for e in range(2):
                col = 2 * J + e - skip
                if col < 0 or col >= n:
                    continue
                Wc = W[col]
                if col - 2 * p - e >= 0 and col + 2 * p + 1 - e < n:      # every row inside: no checks
                    for d in range(2):
                        Bd = B[d, e]
                        for k in range(2 * p + 1):
                            Wc[2 * (u + k - p) + d - e] += Bd[k, J]
                else:
                    for d in range(2):
                        for k in range(2 * p + 1):
                            row = col + 2 * (k - p) + d - e
                            if 0 <= row < n:
                                Wc[2 * u + row - col] += B[d, e, k, J]
    m, o = local.shape[2], offset[t]
    for r in range(m):
        row = o + r
        if 0 <= row < n:
            for q in range(m):
                col = o + q
                if 0 <= col < n:
                    W[col, 2 * u + row - col] += (w[0] * local[t, 0, r, q] + w[1] * local[t, 1, r, q]
                                                  + w[2] * local[t, 2, r, q])


def _unchanged(t, terms, w):
    """Whether w[0] M + w[1] C + w[2] K at time t of a block is the one at t - 1, bit for bit (its
    terms the same): then so are its factors, which the kernels keep from the step before."""
    bands, forms, coef, limit, local, offset, skip = terms
    if t == 0 or offset[t] != offset[t - 1]:
        return False
    for f in range(limit.shape[1]):
        if limit[t, f] != limit[t - 1, f]:
            return False
    for op in range(3):
        if w[op] == 0.0:
            continue
        now, before = coef[t, op].reshape(-1), coef[t - 1, op].reshape(-1)
        for i in range(now.shape[0]):
            if now[i] != before[i]:
                return False
        now, before = local[t, op].reshape(-1), local[t - 1, op].reshape(-1)
        for i in range(now.shape[0]):
            if now[i] != before[i]:
                return False
        if bands.shape[0] > 0:
            now, before = bands[t, op].reshape(-1), bands[t - 1, op].reshape(-1)
            for i in range(now.shape[0]):
                if now[i] != before[i]:
                    return False
    return True


def _work(terms, n):
    """The work arrays of :func:`_apply` and :func:`_combine` for a block's Terms."""
    forms = terms[1]
    nd, w = forms.shape[2], forms.shape[1]
    return np.empty((3, 2, nd)), np.empty(nd), np.empty((2, nd)), np.empty((2, 2, w, nd))


# The LU, the solve and the products with a band are compiled alone (for the tests and other
# callers) and inlined into the kernels, where the half-bandwidth FIXED_BAND reaches their loops as
# a constant; apply and combine are called (inlined, they cost compile time and no speed).
band_lu, _band_lu_inline = _jit(_band_lu), _inline(_band_lu)
band_solve, _band_solve_inline = _jit(_band_solve), _inline(_band_solve)
_mv_add_inline = _inline(_mv_add)
_axpy, _scaled_add, _combine_bands = _inline(_axpy), _inline(_scaled_add), _inline(_combine_bands)
apply, combine = _jit(_apply), _jit(_combine)
unchanged, _unchanged_inline = _jit(_unchanged), _inline(_unchanged)
work = _jit(_work)


@_jit
def paired_bands(M, Cv, C1, Kp, K1, K2, Kq, B):
    """Fill the zero band stacks B (nt, 3, 2n, 4n - 1; u = 2n - 1) with the coupled M, C, K
    of the paper's blocks (nt, n, n each; :class:`~flexarm.timestep.operators.PairedOps`):
    [[M, 0], [0, M]], [[Cv, C1], [-C1, Cv]], [[Kp, K1], [K2, Kq]]; entry (i, j) at [t, op, j, u + i - j]."""
    nt, n = M.shape[0], M.shape[1]
    u = 2 * n - 1
    for t in range(nt):
        BM, BC, BK = B[t, 0], B[t, 1], B[t, 2]
        for j in range(n):
            for i in range(n):
                d, below, above = u + i - j, u + n + i - j, u - n + i - j
                BM[j, d], BM[n + j, d] = M[t, i, j], M[t, i, j]
                BC[j, d], BC[j, below], BC[n + j, above], BC[n + j, d] = Cv[t, i, j], -C1[t, i, j], C1[t, i, j], Cv[t, i, j]
                BK[j, d], BK[j, below], BK[n + j, above], BK[n + j, d] = Kp[t, i, j], K2[t, i, j], K1[t, i, j], Kq[t, i, j]


@_jit
def _finite(x):
    for xi in x:
        if not np.isfinite(xi):
            return False
    return True


@_inline
def _step_solve(t, terms, weights, W, u, piv, m, g, scratch, y):
    """y <- S^-1 y for the step's matrix S = weights . (M, C, K) at time t of a block, factorized
    into W, piv (g, m work) unless it is the step before's (:func:`unchanged`), whose factors W
    holds already. False where S is singular."""
    if not _unchanged_inline(t, terms, weights):
        combine(t, terms, weights, W, u, scratch)
        pivot_weights(W, 2 * u, g)
        if _band_lu_inline(W, u, u, piv, m, g, PIVOT_THRESHOLD) >= 0:
            return False
    _band_solve_inline(W, u, u, piv, y)
    return True


@_jit
def central_difference(bands, forms, coef, limit, local, offset, skip, F, k, x, x_prev, X):
    """Central difference (:class:`~flexarm.timestep.schemes.CentralDifference`) over the nt
    times of a block's :class:`~flexarm.timestep.operators.Terms` (its fields in order, F
    (nt, n) last): from (x, x_prev) (n,), updated in place; the displacements into X (nt, n).
    k: the scheme's constants.

    Returns the number of steps done: nt, fewer after a non-finite displacement (its row the
    last written), or -(1 + step) at a singular matrix."""
    terms = (bands, forms, coef, limit, local, offset, skip)
    return _central_difference(terms, F, k, x, x_prev, X, _half_band(bands, forms, local))


@_jit
def central_difference_fixed(bands, forms, coef, limit, local, offset, skip, F, k, x, x_prev, X):
    """:func:`central_difference` for the half-bandwidth :data:`FIXED_BAND`, a constant in its loops."""
    terms = (bands, forms, coef, limit, local, offset, skip)
    return _central_difference(terms, F, k, x, x_prev, X, FIXED_BAND)


@_jit
def _half_band(bands, forms, local):
    """The half-bandwidth of the matrices a block's terms form."""
    u = bands.shape[3] // 2 if bands.shape[0] > 0 else 0
    return max(u, forms.shape[1] if forms.shape[0] > 0 else 0, local.shape[2] - 1)


@_inline
def _central_difference(terms, F, k, x, x_prev, X, u):
    nt, n = F.shape
    h = k[0]
    scratch = work(terms, n)
    W, piv, m, d = np.empty((n, 3 * u + 1)), np.empty(n, np.int64), np.empty(u), np.empty(n)
    xs, Mz, Cx, Kx, weights = np.empty((3, n)), np.empty(n), np.empty(n), np.empty(n), np.array([2.0, h, 0.0])
    y = np.empty(n)
    for t in range(nt):
        for i in range(n):
            xs[0, i], xs[1, i], xs[2, i] = cd_combination(x[i], x_prev[i]), x_prev[i], x[i]
            Mz[i], Cx[i], Kx[i] = 0.0, 0.0, 0.0
        apply(t, terms, xs, Mz, 0, 0, scratch)
        apply(t, terms, xs, Cx, 1, 1, scratch)
        apply(t, terms, xs, Kx, 2, 2, scratch)
        for i in range(n):
            y[i] = cd_rhs(Mz[i], Cx[i], Kx[i], F[t, i], h)
        if not _step_solve(t, terms, weights, W, u, piv, m, d, scratch, y):
            return -(1 + t)
        for i in range(n):
            x_prev[i] = x[i]
            x[i] = y[i]
            X[t, i] = y[i]
        if not _finite(x):
            return t + 1
    return nt


@_jit
def newmark(bands, forms, coef, limit, local, offset, skip, F, k, x, v, a, A, X):
    """Newmark and generalized-alpha (:class:`~flexarm.timestep.schemes.NewmarkFamily`), as
    :func:`central_difference`, from (x, v, a, A) (n,) (A unused by Newmark, n_state = 3)."""
    terms = (bands, forms, coef, limit, local, offset, skip)
    return _newmark(terms, F, k, x, v, a, A, X, _half_band(bands, forms, local))


@_jit
def newmark_fixed(bands, forms, coef, limit, local, offset, skip, F, k, x, v, a, A, X):
    """:func:`newmark` for the half-bandwidth :data:`FIXED_BAND`, a constant in its loops."""
    terms = (bands, forms, coef, limit, local, offset, skip)
    return _newmark(terms, F, k, x, v, a, A, X, FIXED_BAND)


@_inline
def _newmark(terms, F, k, x, v, a, A, X, u):
    nt, n = F.shape
    h, b, g, am, af, c = k[0], k[1], k[2], k[3], k[4], k[5]
    weights, alpha = k[6:9].copy(), k[9] == 4.0
    scratch = work(terms, n)
    W, piv, m, d = np.empty((n, 3 * u + 1)), np.empty(n, np.int64), np.empty(u), np.empty(n)
    xs, r, Ap = np.zeros((3, n)), np.empty(n), np.empty(n)
    for t in range(nt):
        for i in range(n):
            if alpha:
                xs[2, i], xs[1, i], Ap[i] = alpha_predict(x[i], v[i], a[i], A[i], h, b, g, am, af)
            else:
                xs[2, i], xs[1, i] = newmark_predict(x[i], v[i], a[i], h, b, g)
            r[i] = F[t, i]
        apply(t, terms, xs, r, 1, 2, scratch)               # F + C v_pred + K x_pred
        for i in range(n):
            r[i] = -r[i]
        if not _step_solve(t, terms, weights, W, u, piv, m, d, scratch, r):
            return -(1 + t)
        for i in range(n):
            x[i], v[i] = newmark_correct(xs[2, i], xs[1, i], r[i], h, b, g, c)
            a[i] = r[i]
            if alpha:
                A[i] = Ap[i] + c * r[i]
            X[t, i] = x[i]
        if not _finite(x):
            return t + 1
    return nt


#: The compiled kernel of each scheme family (:attr:`flexarm.timestep.schemes.Scheme.family`), and
#: its variant for the half-bandwidth FIXED_BAND (each compiled when first used).
KERNELS = {"central-difference": central_difference, "newmark": newmark}
FIXED = {"central-difference": central_difference_fixed, "newmark": newmark_fixed}


def kernel(family, terms):
    """The compiled kernel of a scheme family for a block's :class:`~flexarm.timestep.operators.Terms`."""
    return (FIXED if _half_band(terms.bands, terms.forms, terms.local) == FIXED_BAND else KERNELS)[family]
