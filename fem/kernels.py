"""The terms beyond first order on the Hermite mesh, each written once (docs/theory.md 8.2-8.4,
weak forms along the mesh): their force at one time and C1's tangent, compiled (numba).

:func:`step_force` is the one definition of P, Y, C1, C2 and C3 on the mesh, in plain loops
over the elements and their Gauss points for one time and one state: the fields there, the
running integrals from the root (u and its rates) and from the tip (N1, N2), the densities
assembled into the nodal force, and the rows at the mass, each term under its switch. The time
loop calls it step by step (:func:`~flexarm.fem.higher_order.stepper`), the reference
:func:`~flexarm.fem.higher_order.forces` at every time of a batch (``step_force.py_func``
interpreted, on request), which the tests check against the printed per-term tables and the
modal solver's independent transcription. :func:`curvature_band` is C1's tangent. Compiled once
per machine and cached on disk (:mod:`flexarm.timestep.jit`); imported on first use.
"""

import numpy as np

from ..timestep.jit import jit as _jit           # IEEE semantics: no fastmath
from ..timestep.kernels import lagged, newmark, newmark_fixed
from ..timestep.layout import FIXED_BAND
from .higher_order import GAUSS

_inline_jit = _jit(inline="always")

#: Columns of the per-time rates (:func:`~flexarm.fem.higher_order.layout`): the rows of
#: :attr:`~flexarm.fem.higher_order.Pieces.axial` and ``transverse`` ([k, d] at column 2 k + d),
#: Wa^2, s', s'', the beam's N0 factors (rho A Wa^2, rho A g sin(theta)) and the mass's N0 on [0, s].
RATES = ("ax00", "ax01", "ax10", "ax11", "tr00", "tr01", "tr10", "tr11", "Wa2", "ds", "dds", "N0_Wa2", "N0_g",
         "N0_mass", "N0_tip")
#: Entries of the constants: rho A, EI, the mass's inertia (0 for a moving load), the tip mass.
CONSTANTS = ("rA", "EI", "m_i", "M_t")
#: Entries of the switches (1 on, 0 off): the terms and the parts.
SWITCHES = ("P", "Y", "C1", "C2", "C3", "beam", "mass")


@_jit
def step_force(j, R, cells, at, dy, B, BT, axial, to_point, from_point, c, on, x, v, a):
    """Q (n_dof,) at time j of a block, on the side of F (docs/theory.md 8.2-8.4).

    Per time of the block (leading axis): R the :data:`RATES` (nt, 15), cells the element
    holding the mass (nt,), at its Hermite functions at s and their slopes on [x_c, s]
    (nt, 3 + q, 4), dy those points' weights (nt, q) (:class:`~flexarm.fem.higher_order.Pieces`).
    The mesh's tables (:class:`~flexarm.fem.higher_order.Quadrature`): B (n_e, 3 q, 4), BT
    (n_e, 4, 3 q), axial (2, n_e, q), to_point, from_point (n_e, q + 1, q). c: the
    :data:`CONSTANTS`; on: the :data:`SWITCHES` (int64). The state x, v, a (n_dof,).

    The tip mass M_t (docs/theory.md 9.5) is the mass's terms at s = L, s' = s'' = 0, counted in the
    part ``mass`` (the point bodies): its axial force on the whole arm and its rows at the tip's
    value DOFs.
    """
    n_e, q = axial.shape[1], GAUSS           # a constant: the loops over an element's points unrolled
    if axial.shape[2] != q:
        raise ValueError("step_force takes tables of GAUSS points an element")
    n = x.shape[0]
    rA, EI, m_i, M_t = c[0], c[1], c[2], c[3]
    P, Y, C1, C2, C3 = on[0] != 0, on[1] != 0, on[2] != 0, on[3] != 0, on[4] != 0
    beam, mass = on[5] != 0, on[6] != 0
    ax00, ax01, ax10, ax11 = R[j, 0], R[j, 1], R[j, 2], R[j, 3]
    tr00, tr01, tr10, tr11 = R[j, 4], R[j, 5], R[j, 6], R[j, 7]
    Wa2, ds, dds, N0_Wa2, N0_g, N0_mass, N0_tip = R[j, 8], R[j, 9], R[j, 10], R[j, 11], R[j, 12], R[j, 13], R[j, 14]
    cell = cells[j]
    # the state, root included: Z[4 e + 2 k + d, x/v/a] is element e's DOF k in direction d
    Z = np.zeros((n + 4, 3))
    for k in range(n):
        Z[4 + k, 0], Z[4 + k, 1], Z[4 + k, 2] = x[k], v[k], a[k]
    running = Y or C3
    n_sl = 3 if C3 else (2 if running else 1)            # slopes of x, v (Y, C3), a (C3)
    n_r = 3 if C3 else 2                                  # the rates a, a_t/2, a_tt/2 from the root

    # the fields at the Gauss points: values of x, v (P), slopes, curvatures of x (C1)
    val = np.zeros((2, 2, n_e, q))                        # [x/v, direction, e, i]
    sl = np.zeros((3, 2, n_e, q))
    cu = np.zeros((2, n_e, q))
    for e in range(n_e):                    # sums in registers, each in the order of k, then stored
        for i in range(q):
            xv = xw = vv = vw = 0.0
            s0v = s0w = s1v = s1w = s2v = s2w = 0.0
            cv = cw = 0.0
            for k in range(4):
                b0, b1, b2 = B[e, i, k], B[e, q + i, k], B[e, 2 * q + i, k]
                row = 4 * e + 2 * k
                x0, x1, v0, v1, a0, a1 = Z[row, 0], Z[row + 1, 0], Z[row, 1], Z[row + 1, 1], Z[row, 2], Z[row + 1, 2]
                xv += b0 * x0
                xw += b0 * x1
                vv += b0 * v0
                vw += b0 * v1
                s0v += b1 * x0
                s0w += b1 * x1
                s1v += b1 * v0
                s1w += b1 * v1
                s2v += b1 * a0
                s2w += b1 * a1
                cv += b2 * x0
                cw += b2 * x1
            if P:
                val[0, 0, e, i], val[0, 1, e, i], val[1, 0, e, i], val[1, 1, e, i] = xv, xw, vv, vw
            sl[0, 0, e, i], sl[0, 1, e, i] = s0v, s0w
            if n_sl > 1:
                sl[1, 0, e, i], sl[1, 1, e, i] = s1v, s1w
            if n_sl > 2:
                sl[2, 0, e, i], sl[2, 1, e, i] = s2v, s2w
            if C1:
                cu[0, e, i], cu[1, e, i] = cv, cw
    # at s: value, slope, curvature of x/v/a (pt[r, t, d]); the slopes on [x_c, s] (part[t, d, i])
    pt = np.zeros((3, 3, 2))
    part = np.zeros((3, 2, q))
    for k in range(4):
        for d in range(2):
            row = 4 * cell + 2 * k + d
            for t in range(3):
                z = Z[row, t]
                for r in range(3):
                    pt[r, t, d] += at[j, r, k] * z
                for i in range(q):
                    part[t, d, i] += at[j, 3 + i, k] * z
    a_s = pt[1, 0, 0] * pt[1, 0, 0] + pt[1, 0, 1] * pt[1, 0, 1]

    # u, u_t (and u_tt) from the root (8.1, 8.4): run[r, e, i], and int_0^s (to_s)
    run = np.zeros((3, n_e, q))
    to_s = np.zeros(3)
    before = np.zeros(3)                                  # at the end: int_0^L, u(L) and its rates
    if running:
        f = np.zeros((3, q))
        for e in range(n_e):
            for i in range(q):
                f[0, i] = sl[0, 0, e, i] * sl[0, 0, e, i] + sl[0, 1, e, i] * sl[0, 1, e, i]
                f[1, i] = sl[0, 0, e, i] * sl[1, 0, e, i] + sl[0, 1, e, i] * sl[1, 1, e, i]
                if C3:
                    f[2, i] = (sl[0, 0, e, i] * sl[2, 0, e, i] + sl[0, 1, e, i] * sl[2, 1, e, i]
                               + sl[1, 0, e, i] * sl[1, 0, e, i] + sl[1, 1, e, i] * sl[1, 1, e, i])
            if e == cell:
                for r in range(n_r):
                    to_s[r] = before[r]
            for r in range(n_r):
                for i in range(q):
                    acc = 0.0
                    for l in range(q):
                        acc += to_point[e, i, l] * f[r, l]
                    run[r, e, i] = acc + before[r]
                whole = 0.0
                for l in range(q):
                    whole += to_point[e, q, l] * f[r, l]
                before[r] += whole
        for i in range(q):
            fp0 = part[0, 0, i] * part[0, 0, i] + part[0, 1, i] * part[0, 1, i]
            fp1 = part[0, 0, i] * part[1, 0, i] + part[0, 1, i] * part[1, 1, i]
            to_s[0] += dy[j, i] * fp0
            to_s[1] += dy[j, i] * fp1
            if C3:
                to_s[2] += dy[j, i] * (part[0, 0, i] * part[2, 0, i] + part[0, 1, i] * part[2, 1, i]
                                       + part[1, 0, i] * part[1, 0, i] + part[1, 1, i] * part[1, 1, i])
    u_s = -0.5 * to_s[0]
    Du = -to_s[1] - 0.5 * ds * a_s

    # the beam's axial forces from the tip (8.2, 8.4): N1 (P) and N2 (C3), in g
    g = np.zeros((n_e, q))
    if beam and (P or C3):
        tip = np.zeros((2, q))
        after = np.zeros(2)
        for e in range(n_e - 1, -1, -1):
            for i in range(q):
                if P:      # a_x1
                    tip[0, i] = (ax00 * val[0, 0, e, i] + ax01 * val[0, 1, e, i]
                                 + ax10 * val[1, 0, e, i] + ax11 * val[1, 1, e, i])
                if C3:     # u_tt - Wa^2 u
                    tip[1, i] = -run[2, e, i] + Wa2 * 0.5 * run[0, e, i]
            for r in range(2):
                if (r == 0 and P) or (r == 1 and C3):
                    for i in range(q):
                        acc = 0.0
                        for l in range(q):
                            acc += from_point[e, i, l] * tip[r, l]
                        g[e, i] -= rA * (acc + after[r])
                    whole = 0.0
                    for l in range(q):
                        whole += from_point[e, q, l] * tip[r, l]
                    after[r] += whole

    # the mass's axial force on [0, s]: (cm + ca a) (v' dv' + w' dw'); its rows at s
    cm, ca = 0.0, 0.0
    row_v, row_w = 0.0, 0.0
    if mass:
        if P and m_i != 0.0:      # a_m1: a_x1 at s with v_t -> D v = v_t + s' v' (8.1)
            cm -= m_i * (ax00 * pt[0, 0, 0] + ax01 * pt[0, 0, 1]
                         + ax10 * (pt[0, 1, 0] + ds * pt[1, 0, 0]) + ax11 * (pt[0, 1, 1] + ds * pt[1, 0, 1]))
        if Y and m_i != 0.0:
            row_v = m_i * (tr00 * u_s + tr10 * Du)
            row_w = m_i * (tr01 * u_s + tr11 * Du)
        if C2:
            ca += 0.5 * N0_mass
        if C3 and m_i != 0.0:     # D^2 u_s = u_tt(s) + 2 s' u_xt + s'' u_x + s'^2 u_xx
            u_xt = -(pt[1, 0, 0] * pt[1, 1, 0] + pt[1, 0, 1] * pt[1, 1, 1])
            u_xx = -(pt[1, 0, 0] * pt[2, 0, 0] + pt[1, 0, 1] * pt[2, 0, 1])
            D2u = -to_s[2] + 2.0 * ds * u_xt - 0.5 * dds * a_s + ds * ds * u_xx
            cm -= m_i * (D2u - Wa2 * u_s)

    # the tip mass's axial force on the whole arm: (ct + cat a) (v' dv' + w' dw'); its rows at the
    # tip's value DOFs (Z rows n, n + 1): the mass's at s = L with s' = s'' = 0
    tipped = mass and M_t != 0.0
    ct, cat = 0.0, 0.0
    tip_v, tip_w = 0.0, 0.0
    if tipped:
        u_L, ut_L, utt_L = -0.5 * before[0], -before[1], -before[2]
        if P:
            ct -= M_t * (ax00 * Z[n, 0] + ax01 * Z[n + 1, 0] + ax10 * Z[n, 1] + ax11 * Z[n + 1, 1])
        if Y:
            tip_v = M_t * (tr00 * u_L + tr10 * ut_L)
            tip_w = M_t * (tr01 * u_L + tr11 * ut_L)
        if C2:
            cat += 0.5 * N0_tip
        if C3:
            ct -= M_t * (utt_L - Wa2 * u_L)

    # the densities at the Gauss points, assembled: E[k, d] = sum over the points of BT times them
    out = np.zeros(n + 4)
    E = np.zeros((4, 2))
    for e in range(n_e):
        E[:, :] = 0.0
        left = mass and e < cell
        for i in range(q):
            s1v, s1w = sl[0, 0, e, i], sl[0, 1, e, i]
            aa = s1v * s1v + s1w * s1w
            gi = g[e, i]
            if C2 and beam:
                gi += 0.5 * (N0_Wa2 * axial[0, e, i] + N0_g * axial[1, e, i]) * aa
            if left:
                gi += cm + ca * aa
            if tipped:
                gi += ct + cat * aa
            dSv, dSw = gi * s1v, gi * s1w
            dVv, dVw, dCv, dCw = 0.0, 0.0, 0.0, 0.0
            if C1 and beam:
                kappa = EI * (s1v * cu[0, e, i] + s1w * cu[1, e, i])
                dSv += kappa * cu[0, e, i]
                dSw += kappa * cu[1, e, i]
                dCv, dCw = kappa * s1v, kappa * s1w
            if Y and beam:
                uu, ut = -0.5 * run[0, e, i], -run[1, e, i]
                dVv = rA * (tr00 * uu + tr10 * ut)
                dVw = rA * (tr01 * uu + tr11 * ut)
            for k in range(4):
                w0, w1, w2 = BT[e, k, i], BT[e, k, q + i], BT[e, k, 2 * q + i]
                E[k, 0] += w0 * dVv + w1 * dSv + w2 * dCv
                E[k, 1] += w0 * dVw + w1 * dSw + w2 * dCw
        if mass and e == cell:
            for k in range(4):
                E[k, 0] += at[j, 0, k] * row_v
                E[k, 1] += at[j, 0, k] * row_w
            for i in range(q):
                ap = part[0, 0, i] * part[0, 0, i] + part[0, 1, i] * part[0, 1, i]
                wgt = (cm + ca * ap) * dy[j, i]
                pv, pw = wgt * part[0, 0, i], wgt * part[0, 1, i]
                for k in range(4):
                    E[k, 0] += at[j, 3 + i, k] * pv
                    E[k, 1] += at[j, 3 + i, k] * pw
        for k in range(4):
            out[4 * e + 2 * k] += E[k, 0]
            out[4 * e + 2 * k + 1] += E[k, 1]
    out[n] += tip_v
    out[n + 1] += tip_w
    return out[4:].copy()


@_jit
def curvature_band(S1, S2, W, u, x):
    """C1's tangent dC1/dx (docs/theory.md 8.4) at x (n_dof,) as the band (n_dof, 2u + 1) of the
    operators' stacks (entry [c, r - c + u] is row r of column c), and its product with x:
    :func:`~flexarm.fem.higher_order.curvature_stiffness`. S1, S2: the Hermite functions' slopes
    and curvatures at the Gauss points, (q, 4, n_e) (:func:`~flexarm.fem.higher_order.tangent_tables`);
    W: EI times the points' weights (q, n_e), N m^3.

    Each element's 8 x 8 matrix T is summed point by point over its Gauss points, the elements
    side by side in the innermost loops (each element's sums in the order of the points and of
    k: no sum reordered), then placed into the band element after element."""
    q, n_e = W.shape
    n = x.shape[0]
    Z = np.empty((8, n_e))                  # element e's unknown c: x[4 e + c - 4], the root's zero
    for c in range(8):
        for e in range(n_e):
            k = 4 * e + c - 4
            Z[c, e] = x[k] if k >= 0 else 0.0
    T = np.zeros((8, 8, n_e))
    s = np.empty((4, n_e))                  # v', w', v'', w'' at the point
    g = np.empty((8, n_e))                  # g = d kappa / dz = N'' v' + N' v'' (and w)
    kappa = np.empty(n_e)
    for i in range(q):
        for e in range(n_e):
            s1v = s1w = s2v = s2w = 0.0
            for k in range(4):
                s1v += S1[i, k, e] * Z[2 * k, e]
                s1w += S1[i, k, e] * Z[2 * k + 1, e]
                s2v += S2[i, k, e] * Z[2 * k, e]
                s2w += S2[i, k, e] * Z[2 * k + 1, e]
            s[0, e], s[1, e], s[2, e], s[3, e] = s1v, s1w, s2v, s2w
        for e in range(n_e):
            kappa[e] = W[i, e] * (s[0, e] * s[2, e] + s[1, e] * s[3, e])
        for k in range(4):
            for e in range(n_e):
                g[2 * k, e] = S2[i, k, e] * s[0, e] + S1[i, k, e] * s[2, e]
                g[2 * k + 1, e] = S2[i, k, e] * s[1, e] + S1[i, k, e] * s[3, e]
        for r in range(8):                  # W g g^T, its upper triangle (T is symmetric)
            for c in range(r, 8):
                for e in range(n_e):
                    T[r, c, e] += (W[i, e] * g[r, e]) * g[c, e]
        for k in range(4):                  # kappa (N' N''^T + N'' N'^T), each direction
            for l in range(k, 4):
                for e in range(n_e):
                    m = kappa[e] * (S1[i, k, e] * S2[i, l, e] + S2[i, k, e] * S1[i, l, e])
                    T[2 * k, 2 * l, e] += m
                    T[2 * k + 1, 2 * l + 1, e] += m
    for r in range(8):
        for c in range(r):
            for e in range(n_e):
                T[r, c, e] = T[c, r, e]
    Tz = np.zeros((8, n_e))                 # T z, element by element
    for r in range(8):
        for c in range(8):
            for e in range(n_e):
                Tz[r, e] += T[r, c, e] * Z[c, e]
    band, out = np.zeros((n, 2 * u + 1)), np.zeros(n + 4)
    for e in range(n_e):                    # placed in the order of the elements (shared nodes summed)
        first = 4 if e == 0 else 0          # the root's unknowns are not in the band
        for c in range(first, 8):
            col = 4 * e + c - 4
            for r in range(first, 8):
                band[col, r - c + u] += T[r, c, e]
        for r in range(8):
            out[4 * e + r] += Tz[r, e]
    return band, out[4:].copy()


@_jit
def element_blocks(outer, weights, out):
    """The element matrices at the mass (:class:`~flexarm.fem.assembly.ElementTerms`) as dense
    blocks: ``out[t, op, 2a + d, 2b + e] = sum_p outer[t, p, 4a + b] weights[t, op, p, 2d + e]``,
    outer (nt, P, 16), weights (nt, 3, P, 4), out (nt, 3, 8, 8)."""
    nt, P = outer.shape[0], outer.shape[1]
    for t in range(nt):
        for op in range(3):
            block = out[t, op]
            for i in range(8):
                for j in range(8):
                    block[i, j] = 0.0
            for p in range(P):
                w = weights[t, op, p]
                if w[0] == 0.0 and w[1] == 0.0 and w[2] == 0.0 and w[3] == 0.0:
                    continue
                o = outer[t, p]
                for a in range(4):
                    for b in range(4):
                        for d in range(2):
                            for e in range(2):
                                block[2 * a + d, 2 * b + e] += o[4 * a + b] * w[2 * d + e]


@_inline_jit
def _step_of(j, pieces, fixed, x, v, a):
    """:func:`step_force` on its pieces and fixed arrays as tuples, inlined into the lagged loop
    (no library of its own, which numba would optimize with step_force's code linked in)."""
    R, cells, at, dy = pieces
    B, BT, axial, to_point, from_point, c, on = fixed
    return step_force(j, R, cells, at, dy, B, BT, axial, to_point, from_point, c, on, x, v, a)


@_inline_jit
def _tangent_of(fixed, x):
    """:func:`curvature_band` on (S1, S2, W, u) as a tuple, inlined into the lagged loop (as
    :func:`_step_of`)."""
    S1, S2, W, u = fixed
    return curvature_band(S1, S2, W, u, x)


@_jit
def lagged_newmark(bands, forms, coef, limit, local, offset, skip, F, t0, t1, p0, k, x, v, a, A, X, stiff,
                   fixed_point, tol, passes, info, change, R, cells, at, dy, B, BT, axial, to_point, from_point, c,
                   on, S1, S2, W, band):
    """The FEM's compiled lagged step, for any half-bandwidth of the step's matrix:
    :func:`flexarm.timestep.kernels.lagged` (its arguments first) with :func:`step_force` (its
    pieces and fixed arrays, as there) and C1's tangent :func:`curvature_band` (its tables S1, S2,
    W; a band of half-bandwidth ``band``)."""
    return lagged((bands, forms, coef, limit, local, offset, skip), F, t0, t1, p0, k, x, v, a, A, X, newmark,
                  _step_of, (R, cells, at, dy), (B, BT, axial, to_point, from_point, c, on), _tangent_of,
                  (S1, S2, W, band), 2 * band + 1, stiff, fixed_point, tol, passes, info, change)


@_jit
def lagged_newmark_fixed(bands, forms, coef, limit, local, offset, skip, F, t0, t1, p0, k, x, v, a, A, X, stiff,
                         fixed_point, tol, passes, info, change, R, cells, at, dy, B, BT, axial, to_point,
                         from_point, c, on, S1, S2, W, band):
    """:func:`lagged_newmark` for the half-bandwidth :data:`~flexarm.timestep.layout.FIXED_BAND`
    (a constant in its loops, C1's tangent's too): its steps by
    :func:`~flexarm.timestep.kernels.newmark_fixed`."""
    if band != FIXED_BAND:
        raise ValueError("the tangent's half-bandwidth is not FIXED_BAND")
    return lagged((bands, forms, coef, limit, local, offset, skip), F, t0, t1, p0, k, x, v, a, A, X,
                  newmark_fixed, _step_of, (R, cells, at, dy), (B, BT, axial, to_point, from_point, c, on), _tangent_of,
                  (S1, S2, W, FIXED_BAND), 2 * FIXED_BAND + 1, stiff, fixed_point, tol, passes, info, change)
