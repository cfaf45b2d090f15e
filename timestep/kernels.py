"""Compiled time loops (numba): the schemes' steps over a block of times, one call a block.

A kernel executes a scheme family's :meth:`~flexarm.timestep.schemes.Scheme.step` with the
family's ``constants`` and the same elementwise update functions as the numpy step
(:mod:`flexarm.timestep.schemes`; central difference's right-hand side is one product of M, C,
K with the states scaled first, Eq. 27 reassociated), on the coefficients of a block of nt times as
:class:`~flexarm.timestep.operators.Terms`: band stacks (the modal solver's paired blocks, a dense
matrix as the band u = n - 1), or the FEM's forms, per-direction matrices with a 2 x 2
coefficient each, and the element matrices at the mass. Each step forms what it needs from them
(:func:`apply`: the products with M, C, K; :func:`combine`: the step's matrix in LAPACK's band
layout), factorizes by a banded LU with threshold partial pivoting on the symmetrically scaled
matrix (:data:`PIVOT_THRESHOLD`; dgbtf2's operations, its partial pivoting the case of unit
weights and threshold 1) and solves with dgbtrs's operations (a narrow band's row by row, in the
same order: :func:`band_solve`); a step whose matrix is the step before's, bit for bit
(:func:`unchanged`: the mass at rest and the rates held, half the steps of the paper's cases
1-4), keeps its factors. Central difference's matrix 2 M + h C on the FEM is one form (the
inertia) times a 2 x 2 coefficient plus the mass's element block (:func:`kron_form`): it is
solved with that form's factors, computed once a block, by the Woodbury identity
(:func:`kron_solve`). The state is updated in place.

Compiled once per machine: ``cache=True`` keeps the machine code beside this file in
``__pycache__`` (or, where that is read-only, in numba's user cache dir, ``~/.cache/numba``;
``NUMBA_CACHE_DIR`` overrides both), so a new process (a sweep's worker too) loads it instead
of compiling. The install compiles what runs use (flexarm.precompile; README, Kernels).
"""

import numpy as np
from numba import uint64 as _u

from . import schemes
from .jit import jit
from .layout import DIRECTION_BAND, FIXED_BAND

assert FIXED_BAND == 7, "the band LU's multipliers are written out for a half-bandwidth of 7"

_jit = jit                          # flexarm.timestep.jit: cached on disk, IEEE semantics
_inline = jit(inline="always")      # a constant bandwidth where it is called reaches every loop
_vector_jit = jit(vectorize=True)   # loops over a bandwidth known at run time: LLVM vectorizes them


cd_combination = _jit(schemes.cd_combination)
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
    g = 1 and tau = 1 this is dgbtf2 itself: the same pivots, fill and operations, but that until
    the first swap the updates by a column's and its row's trailing zeros (exact no-ops) are left
    out.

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
        # the profile: row j's entries beyond its last nonzero one update nothing (their y is 0),
        # nor, in the general loops, do the column's multipliers beyond its last nonzero one (the
        # FEM's node blocks of 4 unknowns leave 7 - (j mod 4) of the 7 nonzero); skipped, the
        # factors are the same
        nu = ku
        while nu > 0 and W[j + nu, kv - nu] == 0.0:
            nu -= 1
        if kl == FIXED_BAND and ku == FIXED_BAND:
            # the multipliers a tuple, in registers, not reloaded after each store; written out
            # (numba's to_fixed_tuple builds it through memory: a third of the LU's time)
            l = (col_j[kv + 1], col_j[kv + 2], col_j[kv + 3], col_j[kv + 4], col_j[kv + 5], col_j[kv + 6], col_j[kv + 7])
            for c in range(1, nu + 1):
                col = W[j + c]
                y = col[kv - c]
                for i in range(FIXED_BAND):
                    col[kv - c + 1 + i] -= l[i] * y
        else:
            nl = kl
            while nl > 0 and col_j[kv + nl] == 0.0:
                nl -= 1
            for c in range(1, nu + 1):
                col = W[j + c]
                y = col[kv - c]
                for i in range(nl):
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
    """Solve S x = b in place with the factors of :func:`band_lu`, b (n,): the numbers of LAPACK
    dgbtrs (the swaps and L column by column, then U column by column, as dtbsv). For a band of
    at most :data:`FIXED_BAND` on either side where no row was swapped, L and U are applied row
    by row instead: each entry takes the same updates in the same order, summed in a register
    (one dependent product a row, where a column's updates store and reload each entry), and
    U's fill, zero then, is not read. Wider bands keep the columns, whose updates vectorize."""
    n, kv = W.shape[0], kl + ku
    swapped = False
    for j in range(n - 1):
        swapped = swapped or piv[j] != j
    if not swapped and kl <= FIXED_BAND and ku <= FIXED_BAND:  # the first kl and last ku rows apart: constant loops
        for j in range(1, min(kl, n)):          # b_j -= L[j, j - i] b_{j - i}, i = kl..1
            bj = b[j]
            for i in range(j, 0, -1):
                bj -= W[j - i, kv + i] * b[j - i]
            b[j] = bj
        for j in range(kl, n):
            bj = b[j]
            for i in range(kl, 0, -1):
                bj -= W[j - i, kv + i] * b[j - i]
            b[j] = bj
        for j in range(n - 1, max(n - 1 - ku, -1), -1):     # b_j = (b_j - U[j, j + i] b_{j + i}, i = ku..1) / U_jj
            bj = b[j]
            for i in range(n - 1 - j, 0, -1):
                bj -= b[j + i] * W[j + i, kv - i]
            b[j] = bj / W[j, kv]
        for j in range(n - 1 - ku, -1, -1):
            bj = b[j]
            for i in range(ku, 0, -1):
                bj -= b[j + i] * W[j + i, kv - i]
            b[j] = bj / W[j, kv]
        return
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
    top = kv if swapped else ku                 # U's band: ku above the diagonal unless rows were swapped
    for j in range(n - 1, -1, -1):
        if b[j] != 0.0:
            b[j] /= W[j, kv]
            bj = b[j]
            for i in range(max(0, j - top), j):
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


def _axpy_pair(y0, y1, a, x0, x1, m):
    """y0[:m] += a[:m] x0[:m] and y1[:m] += a[:m] x1[:m], for m > 0."""
    for i in range(m):
        y0[i] += a[i] * x0[i]
        y1[i] += a[i] * x1[i]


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
        if bands.shape[1] == 3:
            for op in range(first, last + 1):
                _mv_add_inline(bands[t, op], xs[op], y, u)
        elif last == 2:                         # K's band alone
            _mv_add_inline(bands[t, 0], xs[2], y, u)
    nf = forms.shape[0]
    if nf > 0:
        X, Z, Y, _ = scratch
        p, nd = forms.shape[1] // 2, forms.shape[2]
        for op in range(first, last + 1):       # the vectors by direction, the clamped unknowns zero
            for J in range(skip // 2 + 1):
                X[op, 0, J], X[op, 1, J] = 0.0, 0.0
            for i in range(n):
                X[op, _u((i + skip) & 1), _u((i + skip) >> 1)] = xs[op, i]
        for d in range(2):
            for J in range(nd):
                Y[d, J] = 0.0
        for f in range(nf):
            L = limit[t, f]
            used = (_form_input(t, coef, f, 0, first, last, X, Z[0], L),
                    _form_input(t, coef, f, 1, first, last, X, Z[1], L))
            for k in range(2 * p + 1):          # Y_d[J + o] += A_f[J + o, J] Z_d[J], o = k - p
                o = k - p                       # (views, so that every index is >= 0: vectorized)
                if used[0] and used[1]:         # both at once: A_f read once
                    if o >= 0:
                        _axpy_pair(Y[0, o:], Y[1, o:], forms[f, k], Z[0], Z[1], min(L, nd - o))
                    else:
                        _axpy_pair(Y[0], Y[1], forms[f, k, -o:], Z[0, -o:], Z[1, -o:], L + o)
                else:
                    for d in range(2):
                        if used[d]:
                            if o >= 0:
                                _axpy(Y[d, o:], forms[f, k], Z[d], min(L, nd - o))
                            else:
                                _axpy(Y[d], forms[f, k, -o:], Z[d, -o:], L + o)
        for i in range(n):
            y[i] += Y[_u((i + skip) & 1), _u((i + skip) >> 1)]
    m, o = local.shape[2], offset[t]
    for op in range(first, last + 1):
        for r in range(m):
            if 0 <= o + r < n:
                acc = 0.0
                for q in range(max(0, -o), min(m, n - o)):
                    acc += local[t, op, r, q] * xs[op, o + q]
                y[o + r] += acc


def _form_input(t, coef, f, d, first, last, X, z, L):
    """z[:L] <- sum over op = first..last, e of coef[t, op, f, d, e] X[op, e] (:func:`_apply`: what
    form f takes in equation d); False, z untouched, where every such coefficient is zero."""
    used = False
    for op in range(first, last + 1):
        used = used or coef[t, op, f, d, 0] != 0.0 or coef[t, op, f, d, 1] != 0.0
    if used:
        for J in range(L):
            z[J] = 0.0
        for op in range(first, last + 1):
            for e in range(2):
                if coef[t, op, f, d, e] != 0.0:
                    _scaled_add(z, X[op, e], coef[t, op, f, d, e], L)
    return used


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


def _combine_k_band(W, K, ak, u):
    """W <- a_k K (a band (n, 2u + 1)) in the layout of :func:`band_lu` (n, 3u + 1), the fill
    zero: :func:`_combine_bands` with M = C = 0, the same numbers (but the sign of a zero)."""
    n = K.shape[0]
    for j in range(n):
        for r in range(u):
            W[j, r] = 0.0
        for k in range(2 * u + 1):
            W[j, u + k] = ak * K[j, k]


def _combine(t, terms, w, W, u, scratch):
    """W (n, 3u + 1) <- w[0] M + w[1] C + w[2] K at time t of a block's Terms (as :func:`_apply`)
    in the layout of :func:`band_lu`, the fill zero; an op of zero weight is not read."""
    bands, forms, coef, limit, local, offset, skip = terms
    n = W.shape[0]
    if bands.shape[0] == 0:
        flat = W.reshape(-1)
        for i in range(flat.shape[0]):
            flat[i] = 0.0
    elif bands.shape[1] == 3:                   # the fill zero, the band w M + w C + w K
        _combine_bands(W, bands[t, 0], bands[t, 1], bands[t, 2], w[0], w[1], w[2], u)
    else:                                       # K's band alone
        _combine_k_band(W, bands[t, 0], w[2], u)
    if forms.shape[0] > 0:
        p = forms.shape[1] // 2
        if p == DIRECTION_BAND and u == FIXED_BAND:         # the FEM's: constants in the loops
            _combine_forms(t, forms, coef, limit, skip, w, W, FIXED_BAND, DIRECTION_BAND, scratch[3])
        else:
            _combine_forms(t, forms, coef, limit, skip, w, W, u, p, scratch[3])
    m, o = local.shape[2], offset[t]
    for r in range(m):
        row = o + r
        if 0 <= row < n:
            for q in range(m):
                col = o + q
                if 0 <= col < n:
                    W[col, 2 * u + row - col] += (w[0] * local[t, 0, r, q] + w[1] * local[t, 1, r, q]
                                                  + w[2] * local[t, 2, r, q])


def _combine_forms(t, forms, coef, limit, skip, w, W, u, p, B):
    """W += the forms' share of w[0] M + w[1] C + w[2] K at time t (:func:`_combine`), B (2, 2,
    2p + 1, nd) work."""
    n, nf, nd = W.shape[0], forms.shape[0], forms.shape[2]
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
    # entry (2 (J + k - p) + d, 2 J + e) - skip of S; J0 <= J < J1: every row and column inside
    J0, J1 = (skip + 2 * p + 1) // 2, (n + skip - 2 * p) // 2
    for J in range(J0, J1):                 # (unsigned indices: numba adds no negative-index wraparound)
        for e in range(2):
            Wc = W[_u(2 * J + e - skip)]
            for d in range(2):
                Bd = B[d, e]
                for k in range(2 * p + 1):
                    Wc[_u(2 * (u + k - p) + d - e)] += Bd[_u(k), _u(J)]
    for J in range(nd):                     # the others
        if J0 <= J < J1:
            continue
        for e in range(2):
            col = 2 * J + e - skip
            if 0 <= col < n:
                for d in range(2):
                    for k in range(2 * p + 1):
                        row = col + 2 * (k - p) + d - e
                        if 0 <= row < n:
                            W[col, 2 * u + row - col] += B[d, e, k, J]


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
        if bands.shape[0] > 0 and (bands.shape[1] == 3 or op == 2):
            b = op if bands.shape[1] == 3 else 0
            now, before = bands[t, b].reshape(-1), bands[t - 1, b].reshape(-1)
            for i in range(now.shape[0]):
                if now[i] != before[i]:
                    return False
    return True


def _work(terms, n):
    """The work arrays of :func:`_apply` and :func:`_combine` for a block's Terms."""
    forms = terms[1]
    nd, w = forms.shape[2], forms.shape[1]
    return np.empty((3, 2, nd)), np.empty((2, nd)), np.empty((2, nd)), np.empty((2, 2, w, nd))


# The LU, the solve and the products with a band are compiled alone (for the tests and other
# callers) and inlined into the kernels, where the half-bandwidth FIXED_BAND reaches their loops as
# a constant; apply and combine are called (inlined, they cost compile time and no speed).
band_lu, _band_lu_inline = _jit(_band_lu), _inline(_band_lu)
band_solve, _band_solve_inline = _jit(_band_solve), _inline(_band_solve)
_mv_add_inline = _inline(_mv_add)
_axpy, _axpy_pair, _scaled_add = _inline(_axpy), _inline(_axpy_pair), _inline(_scaled_add)
_form_input, _combine_bands, _combine_forms = _inline(_form_input), _inline(_combine_bands), _inline(_combine_forms)
_combine_k_band = _inline(_combine_k_band)
apply, combine = _jit(_apply), _jit(_combine)
unchanged, _unchanged_inline = _jit(_unchanged), _inline(_unchanged)
work = _jit(_work)


@_jit
def paired_bands(M, Cv, Cw, C1, Kp, K1, K2, Kq, B):
    """Fill the zero band stacks B (nt, 3, 2n, 4n - 1; u = 2n - 1) with the coupled M, C, K
    of the paper's blocks (nt, n, n each; :class:`~flexarm.timestep.operators.PairedOps`):
    [[M, 0], [0, M]], [[Cv, C1], [-C1, Cw]], [[Kp, K1], [K2, Kq]]; entry (i, j) at [t, op, j, u + i - j]."""
    nt, n = M.shape[0], M.shape[1]
    u = 2 * n - 1
    for t in range(nt):
        BM, BC, BK = B[t, 0], B[t, 1], B[t, 2]
        for j in range(n):
            for i in range(n):
                d, below, above = u + i - j, u + n + i - j, u - n + i - j
                BM[j, d], BM[n + j, d] = M[t, i, j], M[t, i, j]
                BC[j, d], BC[j, below], BC[n + j, above], BC[n + j, d] = Cv[t, i, j], -C1[t, i, j], C1[t, i, j], Cw[t, i, j]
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
        combine(t, terms, weights, W, np.int64(u), scratch)     # int64, not a literal: one compilation for every u
        pivot_weights(W, 2 * u, g)
        if _band_lu_inline(W, u, u, piv, m, g, PIVOT_THRESHOLD) >= 0:
            return False
    _band_solve_inline(W, u, u, piv, y)
    return True


@_jit
def kron_form(terms, w):
    """The form f of the step's matrix S = w . (M, C, K) at every time of a block, or -1.

    Where S holds one form of the :class:`~flexarm.timestep.operators.Terms` (on all its
    columns, no bands; the FEM's inertia in central difference's 2 M + h C) and the clamped
    entries are the same in both directions, S = A_f (x) G(t) + the local block at the mass,
    G (2, 2) its coefficient: :func:`kron_solve` then solves with the factors of A_f alone."""
    bands, forms, coef, limit, local, offset, skip = terms
    if bands.shape[0] > 0 or forms.shape[0] == 0 or skip % 2 != 0:
        return -1
    found = -1
    for f in range(forms.shape[0]):
        used = False
        for t in range(coef.shape[0]):
            for op in range(3):
                for de in range(4):
                    used = used or (w[op] != 0.0 and coef[t, op, f, de // 2, de % 2] != 0.0)
        if used:
            if found >= 0:
                return -1
            found = f
    if found < 0:
        return -1
    G = np.empty((2, 2))
    for t in range(coef.shape[0]):
        if limit[t, found] != forms.shape[2] or _kron_coefficient(coef, t, found, w, G) == 0.0:
            return -1
    return found


@_jit
def _kron_coefficient(coef, t, f, w, G):
    """G (2, 2) <- sum_op w[op] coef[t, op, f]; returns its determinant."""
    for d in range(2):
        for e in range(2):
            G[d, e] = 0.0
            for op in range(3):
                if w[op] != 0.0:
                    G[d, e] += w[op] * coef[t, op, f, d, e]
    return G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]


@_jit
def kron_factor(forms, f, skip):
    """Form f's per-direction matrix without its first skip / 2 (clamped) entries, factorized by
    :func:`band_lu` (its threshold pivoting) in its layout: (W (nd, 3p + 1), pivots, -1 or the
    first zero pivot), nd = n_dir - skip / 2."""
    p, c = forms.shape[1] // 2, skip // 2
    nd = forms.shape[2] - c
    W, piv, g = np.zeros((nd, 3 * p + 1)), np.empty(nd, np.int64), np.empty(nd)
    for J in range(nd):                 # A[J + k - p, J] = forms[f, k, J + c], rows inside
        for k in range(2 * p + 1):
            if 0 <= J + k - p < nd:
                W[J, p + k] = forms[f, k, J + c]
    pivot_weights(W, 2 * p, g)
    return W, piv, band_lu(W, p, p, piv, np.empty(p), g, PIVOT_THRESHOLD)


@_jit
def kron_work(terms, nd):
    """The work arrays of :func:`kron_solve` for a block's terms, nd = A's order: G, G^-1 (2, 2),
    the two directions (2, nd), A^-1's columns (q, nd), the first's entry (1,), B, U^T Z and
    I + B U^T Z (m, m), the latter's pivots (m,), and vectors (m,), (q, 2), (n,)."""
    m, n = terms[4].shape[2], 2 * nd
    q = (m + 3) // 2
    return (np.empty((2, 2)), np.empty((2, 2)), np.empty((2, nd)), np.empty((q, nd)), np.full(1, -1),
            np.empty((m, m)), np.empty((m, m)), np.empty((m, m)), np.empty(m, np.int64), np.empty(m),
            np.empty((q, 2)), np.empty(n))


@_jit
def kron_solve(t, terms, f, w, WA, pivA, kw, y):
    """y (n,) <- S^-1 y for S = A (x) G(t) + B, A of :func:`kron_factor` (WA, pivA), G of
    :func:`kron_form`'s form f, B = w . local[t] at rows and columns offset[t] + (0..m-1), by the
    Woodbury identity and one step of iterative refinement. With S0 = A (x) G, S0^-1 = A^-1 (x)
    G^-1, and U the unit columns of B's unknowns, x = y0 - Z (I + B U^T Z)^-1 B U^T y0, y0 =
    S0^-1 y, Z = S0^-1 U. Where the mass's block outweighs its element's own inertia (fine
    meshes) x is a small difference of large terms and loses digits; x += S^-1 (y - S x) restores
    them: the solve is then as accurate as the band LU's (tests/test_kernels.py). A^-1's columns
    of the element's entries are kept in ``kw`` (:func:`kron_work`) while the mass stays in it.
    Unknown i is direction i % 2's entry i // 2 (the clamped ones removed). Returns False where
    I + B U^T Z is singular."""
    bands, forms, coef, limit, local, offset, skip = terms
    G, Gi, Y, columns, first, B, P, cap, cpiv, rhs, Cw, res = kw
    n, nd, p = y.shape[0], WA.shape[0], forms.shape[1] // 2
    det = _kron_coefficient(coef, t, f, w, G)
    Gi[0, 0], Gi[0, 1], Gi[1, 0], Gi[1, 1] = G[1, 1] / det, -G[0, 1] / det, -G[1, 0] / det, G[0, 0] / det
    m, o = local.shape[2], offset[t]
    lo = max(0, o)
    k, J0 = min(n, o + m) - lo, lo >> 1         # B's unknowns inside the matrix
    if k > 0:
        if first[0] != J0:                      # A^-1's columns of the element's entries
            first[0] = J0
            for q in range(columns.shape[0]):
                col = columns[q]
                for J in range(nd):
                    col[J] = 0.0
                if J0 + q < nd:
                    col[J0 + q] = 1.0
                    band_solve(WA, p, p, pivA, col)
        for r in range(k):
            for q in range(k):
                B[r, q] = 0.0
                for op in range(3):
                    if w[op] != 0.0:
                        B[r, q] += w[op] * local[t, op, lo - o + r, lo - o + q]
        for c in range(k):                      # U^T Z: [c, q] = G^-1[d_c, d_q] A^-1[J_c, J_q]
            i = lo + c
            for q in range(k):
                j = lo + q
                P[c, q] = Gi[i & 1, j & 1] * columns[(j >> 1) - J0, i >> 1]
        for r in range(k):                      # I + B U^T Z
            for q in range(k):
                acc = 1.0 if r == q else 0.0
                for c in range(k):
                    acc += B[r, c] * P[c, q]
                cap[r, q] = acc
        if not _dense_lu(cap, cpiv, k):
            return False
    for i in range(n):
        res[i] = y[i]
    _kron_update(WA, pivA, p, Gi, columns, J0, B, cap, cpiv, rhs, Cw, Y, lo, k, y)
    for J in range(nd):                         # res = y - S x: (A (x) G) x by A's diagonals, then B
        for d in range(2):
            Y[d, J] = G[d, 0] * y[2 * J] + G[d, 1] * y[2 * J + 1]
    if p == DIRECTION_BAND:
        _forms_product_pair(forms[f], DIRECTION_BAND, skip // 2, Y, res)
    else:
        _forms_product_pair(forms[f], p, skip // 2, Y, res)
    for r in range(k):
        acc = 0.0
        for q in range(k):
            acc += B[r, q] * y[lo + q]
        res[lo + r] -= acc
    _kron_update(WA, pivA, p, Gi, columns, J0, B, cap, cpiv, rhs, Cw, Y, lo, k, res)
    for i in range(n):
        y[i] += res[i]
    return True


@_jit
def _kron_update(WA, pivA, p, Gi, columns, J0, B, cap, cpiv, rhs, Cw, Y, lo, k, y):
    """y <- S^-1 y by the Woodbury identity, with the factors of :func:`kron_solve`."""
    nd = WA.shape[0]
    for J in range(nd):                         # y0 = (A^-1 (x) G^-1) y
        Y[0, J], Y[1, J] = y[2 * J], y[2 * J + 1]
    if p == DIRECTION_BAND:                     # the FEM's: a constant in the loops
        _band_solve_pair(WA, DIRECTION_BAND, pivA, Y)
    else:
        _band_solve_pair(WA, p, pivA, Y)
    for J in range(nd):
        y[2 * J] = Gi[0, 0] * Y[0, J] + Gi[0, 1] * Y[1, J]
        y[2 * J + 1] = Gi[1, 0] * Y[0, J] + Gi[1, 1] * Y[1, J]
    if k <= 0:
        return
    for r in range(k):                          # w = (I + B U^T Z)^-1 B U^T y0
        acc = 0.0
        for q in range(k):
            acc += B[r, q] * y[lo + q]
        rhs[r] = acc
    _dense_lu_solve(cap, cpiv, k, rhs)
    for q in range(Cw.shape[0]):                # y -= Z w = sum_q (A^-1 e_Jq) (x) (G^-1 e_dq) w_q
        Cw[q, 0], Cw[q, 1] = 0.0, 0.0
    for q in range(k):
        j = lo + q
        Cw[(j >> 1) - J0, 0] += Gi[0, j & 1] * rhs[q]
        Cw[(j >> 1) - J0, 1] += Gi[1, j & 1] * rhs[q]
    for q in range(Cw.shape[0]):
        col, c0, c1 = columns[q], Cw[q, 0], Cw[q, 1]
        for J in range(nd):
            y[2 * J] -= col[J] * c0
            y[2 * J + 1] -= col[J] * c1


@_inline
def _forms_product_pair(A, p, c, Y, res):
    """res[2 J + d] -= (A Y_d)[J] for a form's diagonals A (2p + 1, n_dir) (``A[k, K] = A[K + k - p, K]``)
    without its first c entries, and Y (2, n_dir - c)."""
    nd = Y.shape[1]
    for J in range(nd):                         # A[J, K], K = J - k + p
        a0, a1 = 0.0, 0.0
        for k in range(max(0, J + p - nd + 1), min(2 * p + 1, J + p + 1)):
            K = J - k + p
            a = A[k, K + c]
            a0 += a * Y[0, K]
            a1 += a * Y[1, K]
        res[2 * J] -= a0
        res[2 * J + 1] -= a1


@_inline
def _band_solve_pair(W, p, piv, Y):
    """:func:`band_solve` (kl = ku = p) of the two right-hand sides Y (2, nd) at once, in place."""
    n, kv = W.shape[0], 2 * p
    for j in range(n - 1):
        q = piv[j]
        if q != j:
            for r in range(2):
                Y[r, j], Y[r, q] = Y[r, q], Y[r, j]
        a, b = Y[0, j], Y[1, j]
        for i in range(1, min(p, n - 1 - j) + 1):
            l = W[j, kv + i]
            Y[0, j + i] -= l * a
            Y[1, j + i] -= l * b
    for j in range(n - 1, -1, -1):
        inv = 1.0 / W[j, kv]
        Y[0, j] *= inv
        Y[1, j] *= inv
        a, b = Y[0, j], Y[1, j]
        for i in range(max(0, j - kv), j):
            u = W[j, kv + i - j]
            Y[0, i] -= a * u
            Y[1, i] -= b * u


@_jit
def _dense_lu(A, piv, k):
    """Factorize A[:k, :k] in place (Gaussian elimination with partial pivoting, the row swapped
    with j in piv[j]); False if it is singular."""
    for j in range(k):
        p = j
        for i in range(j + 1, k):
            if abs(A[i, j]) > abs(A[p, j]):
                p = i
        piv[j] = p
        if A[p, j] == 0.0:
            return False
        if p != j:
            for c in range(k):
                A[j, c], A[p, c] = A[p, c], A[j, c]
        for i in range(j + 1, k):
            A[i, j] /= A[j, j]
            for c in range(j + 1, k):
                A[i, c] -= A[i, j] * A[j, c]
    return True


@_jit
def _dense_lu_solve(A, piv, k, b):
    """b[:k] <- A^-1 b with the factors of :func:`_dense_lu`."""
    for j in range(k):                          # the swaps (whole rows were swapped), then L
        b[j], b[piv[j]] = b[piv[j]], b[j]
    for j in range(k):
        for i in range(j + 1, k):
            b[i] -= A[i, j] * b[j]
    for j in range(k - 1, -1, -1):
        for c in range(j + 1, k):
            b[j] -= A[j, c] * b[c]
        b[j] /= A[j, j]


@_vector_jit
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
    xs, weights, c = np.empty((3, n)), np.array([2.0, h, 0.0]), -2.0 * h * h
    y = np.empty(n)
    f = kron_form(terms, weights)               # S = A_f (x) G + the mass's block: A_f's factors alone
    WA, pivA, info = np.zeros((0, 1)), np.zeros(0, np.int64), -1
    if f >= 0:
        WA, pivA, info = kron_factor(terms[1], f, terms[6])
    if info >= 0:
        f = -1
    kw = kron_work(terms, WA.shape[0])
    for t in range(nt):
        for i in range(n):      # Eq. 27's right-hand side, M (4 x_n - 2 x_n-1) + C h x_n-1 - 2 h^2 (K x_n + F), in one pass
            xs[0, i], xs[1, i], xs[2, i] = cd_combination(x[i], x_prev[i]), h * x_prev[i], c * x[i]
            y[i] = c * F[t, i]
        apply(t, terms, xs, y, np.int64(0), np.int64(2), scratch)
        if f >= 0:
            if not kron_solve(t, terms, f, weights, WA, pivA, kw, y):
                return -(1 + t)
        elif not _step_solve(t, terms, weights, W, u, piv, m, d, scratch, y):
            return -(1 + t)
        for i in range(n):
            x_prev[i] = x[i]
            x[i] = y[i]
            X[t, i] = y[i]
        if not _finite(x):
            return t + 1
    return nt


@_vector_jit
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
        apply(t, terms, xs, r, np.int64(1), np.int64(2), scratch)     # F + C v_pred + K x_pred (int64: see combine)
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


#: The compiled time loop of each scheme family (:attr:`flexarm.timestep.schemes.Scheme.family`),
#: and its variant for the half-bandwidth FIXED_BAND (each compiled when first used). Not the
#: driver's :data:`~flexarm.timestep.driver.KERNELS`, the names of the ways to run a segment, of
#: which "compiled" runs these.
BY_FAMILY = {"central-difference": central_difference, "newmark": newmark}
FIXED_BY_FAMILY = {"central-difference": central_difference_fixed, "newmark": newmark_fixed}


def kernel(family, terms):
    """The compiled kernel of a scheme family for a block's :class:`~flexarm.timestep.operators.Terms`."""
    fixed = _half_band(terms.bands, terms.forms, terms.local) == FIXED_BAND
    return (FIXED_BY_FAMILY if fixed else BY_FAMILY)[family]


# The lagged step (:func:`flexarm.timestep.driver.lagged_step`) compiled: a solver's per-step force
# and C1 tangent are called inside the time loop instead of from Python a step at a time. The loop
# is written once, here, with the force and the tangent as arguments; a solver compiles it with
# its own (:func:`flexarm.modal.kernels.lagged_newmark`, :func:`flexarm.fem.kernels.lagged_newmark`):
# inlined there, with the solver's functions as globals, so that it is cached on disk (numba
# caches no function that takes another as an argument).

#: The status of :func:`lagged`: every step done, a non-finite displacement, a singular step
#: matrix, a fixed point that did not converge.
LAGGED_DONE, LAGGED_NONFINITE, LAGGED_SINGULAR, LAGGED_DIVERGED = 0, 1, 2, 3


def _lagged(terms, F, t0, t1, p0, k, x, v, a, A, X, kernel, step, pieces, fixed, stiffness, stiff_fixed, width,
            stiff, fixed_point, tol, passes, info, change):
    """Steps t0..t1 - 1 of a block's :class:`~flexarm.timestep.operators.Terms` (a tuple of its
    fields but F, and F (nb, n)) by the lagged Newmark-family step (docs/theory.md 8.5), from
    (x, v, a, A) (n,) (A unused by Newmark, n_state = 3), updated in place; the displacements into X (nb, n) at
    the same rows. k: the scheme's constants; ``kernel``: :func:`newmark`, or :func:`newmark_fixed`
    where the step's matrix has the half-bandwidth :data:`FIXED_BAND` (called, not inlined: one
    compilation serves both the first order's loop and this one).

    Each step evaluates Q = ``step(p0 + t - t0, pieces, fixed, x, v, a)`` (n,) (the solver's step
    on its tuples of arrays) at the state the step gives for an unchanged acceleration
    (:func:`~flexarm.timestep.driver._lagged_guess`), and with ``stiff``, the tangent (B, B x) =
    ``stiffness(stiff_fixed, x)`` there, B a band (n, ``width``) added to K and Q - B x in place
    of Q; then solves the step with F + Q, one step a call of ``kernel``. ``fixed_point``:
    re-evaluate Q at the state found and re-solve, from the step's start, until the correction
    of the displacement is at most ``tol`` of its largest entry, at most ``passes`` times. Returns
    the status (:data:`LAGGED_DONE` ...) and writes the row of the step that ended the loop into
    info[0], a failed fixed point's last correction into change[0]."""
    nb, n = F.shape
    bands = terms[0]
    alpha = k[9] == 4.0
    h, b, g, am, af, c = k[0], k[1], k[2], k[3], k[4], k[5]
    guess, solved = np.empty((3, n)), np.empty((2, 4, n))
    start = np.empty((4, n))
    one_F = np.empty((1, n))
    # the step's bands with the tangent added to K: M, C, K where the block has bands, else K alone
    one_bands = np.zeros((1, 3 if bands.shape[0] > 0 else 1, n, width if (stiff or bands.shape[0] > 0) else 0))
    if stiff and bands.shape[0] > 0 and (bands.shape[2] != n or bands.shape[3] != width):
        raise ValueError("the tangent's band and the step's bands differ in shape")
    tries = passes + 1 if fixed_point else 1
    for t in range(t0, t1):
        info[0] = t
        for i in range(n):
            if alpha:
                xp, vp, _ = alpha_predict(x[i], v[i], a[i], A[i], h, b, g, am, af)
            else:
                xp, vp = newmark_predict(x[i], v[i], a[i], h, b, g)
            guess[0, i], guess[1, i] = newmark_correct(xp, vp, a[i], h, b, g, c)
            guess[2, i] = a[i]
            start[0, i], start[1, i], start[2, i] = x[i], v[i], a[i]
            start[3, i] = A[i] if alpha else 0.0
        j = p0 + t - t0
        converged = not fixed_point
        done = solved[0]
        for p in range(tries):      # the first solve at the guess, then (fixed point) at the last solve's state
            at, done = (guess if p == 0 else solved[(p - 1) % 2]), solved[p % 2]
            # one call site: the solver's force, tangent and step are compiled into the loop once
            if not _lagged_solve(terms, F, t, j, k, start, at[0], at[1], at[2], done, X, kernel, step, pieces,
                                 fixed, stiffness, stiff_fixed, stiff, one_bands, one_F, alpha):
                return LAGGED_SINGULAR
            if p > 0:
                step_change, top = 0.0, 0.0
                for i in range(n):
                    step_change = max(step_change, abs(done[0, i] - at[0, i]))
                    top = max(top, abs(done[0, i]))
                change[0] = step_change
                if not step_change > tol * top:
                    converged = True
                    break
        if not converged:
            return LAGGED_DIVERGED
        for i in range(n):
            x[i], v[i], a[i] = done[0, i], done[1, i], done[2, i]
            if alpha:
                A[i] = done[3, i]
        if not _finite(x):
            return LAGGED_NONFINITE
    return LAGGED_DONE


def _lagged_solve(terms, F, t, j, k, start, zx, zv, za, y, X, kernel, step, pieces, fixed, stiffness, stiff_fixed,
                  stiff, one_bands, one_F, alpha):
    """One solve of :func:`lagged`'s step at row t from the state ``start`` (4, n) into y (4, n),
    with Q (and with ``stiff`` the tangent) at the state zx, zv, za (n,): False where the step's
    matrix is singular."""
    bands, forms, coef, limit, local, offset, skip = terms
    n = one_F.shape[1]
    Q = step(j, pieces, fixed, zx, zv, za)
    if stiff:
        B, Bx = stiffness(stiff_fixed, zx)
        for i in range(n):
            one_F[0, i] = F[t, i] + (Q[i] - Bx[i])
        # element by element: numba compiles an array assignment with its shape check's message,
        # seconds of string formatting (the shapes checked here instead, the message a constant)
        w = one_bands.shape[3]
        if B.shape[0] != n or B.shape[1] != w:
            raise ValueError("the tangent's band is not of the step's unknowns and width")
        if bands.shape[0] > 0:
            for op in range(3):
                for i in range(n):
                    for c in range(w):
                        one_bands[0, op, i, c] = bands[t, op, i, c]
            for i in range(n):
                for c in range(w):
                    one_bands[0, 2, i, c] += B[i, c]
        else:                                   # K's band alone: the tangent
            for i in range(n):
                for c in range(w):
                    one_bands[0, 0, i, c] = B[i, c]
        one = one_bands[0:1]
    else:
        for i in range(n):
            one_F[0, i] = F[t, i] + Q[i]
        one = bands[t:t + 1] if bands.shape[0] > 0 else bands
    for i in range(n):
        y[0, i], y[1, i], y[2, i], y[3, i] = start[0, i], start[1, i], start[2, i], start[3, i]
    return kernel(one, forms, coef[t:t + 1], limit[t:t + 1], local[t:t + 1], offset[t:t + 1], skip, one_F, k, y[0],
                  y[1], y[2], y[3] if alpha else y[3, :0], X[t:t + 1]) >= 0


_lagged_solve = _inline(_lagged_solve)
lagged = _inline(_lagged)
