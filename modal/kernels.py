"""The terms beyond first order of the modal solver, each written once (docs/theory.md 8.3-8.4,
Galerkin form): their force at one time and C1's tangent, compiled (numba).

:func:`step_force` is the one definition of P, Y, C1, C2 and C3 in the paper's matrix notation,
in plain loops for one time and one state (the terms in the order of
:data:`~flexarm.arm.terms.TERMS`, each under its switch, its beam and mass parts apart). The
time loop calls it step by step (:func:`~flexarm.modal.higher_order.stepper`), the reference
:func:`~flexarm.modal.higher_order.forces` at every time of a batch (``step_force.py_func``
interpreted, on request), which the tests check against the continuum and the sympy
derivation. :func:`curvature_band` is C1's tangent. Compiled once per machine and cached on
disk (:mod:`flexarm.timestep.jit`); imported on first use.
"""

import numpy as np

from ..timestep.jit import REASSOCIATE, jit
from ..timestep.kernels import lagged, newmark, newmark_fixed

#: Free to reassociate sums and contract a * b + c, which lets the dot products vectorize.
_jit = jit(fastmath=REASSOCIATE)
#: The compiled lagged step: IEEE semantics, as the time loops'.
plain_jit, inline_jit = jit, jit(inline="always")
#: A point body's share of :func:`step_force`, inlined there with its fastmath.
_point_jit = jit(fastmath=REASSOCIATE, inline="always")


#: Columns of the per-time rates (:func:`~flexarm.modal.higher_order.layout`): omega, omega'
#: (8.1), Wa^2, sin(theta), s, s', s''.
RATES = ("wx", "wy", "wz", "dwy", "dwz", "Wa2", "S", "s", "ds", "dds")
#: Entries of the constants: rho A, the mass's inertia (0 for a moving load), the mass's weight's
#: m and g, the beam's g (0 for a weightless beam), L, EI, chi_A, the hub radius and the tip mass
#: (docs/theory.md 9.5).
CONSTANTS = ("rA", "m_i", "m", "g", "g_b", "L", "EI", "chi", "rh", "Mt")
#: Entries of the switches (1 on, 0 off): the terms, the parts (the mass's holds the tip body's
#: terms too), and whether the mass's point values (the rows F and Gs at s) are given.
SWITCHES = ("P", "Y", "C1", "C2", "C3", "beam", "mass", "inertia")


@_point_jit
def _point_rows(Fj, Gj, Z, at, GZ, quad):
    """A point body's values for :func:`step_force`, into the zero arrays ``at`` (3, 6), the rows
    f, f1, f2 (3, n) of the basis at the point on every row of Z (6, n); GZ (6, n), Gj Z with Gj
    (n, n) the partial Gram matrix up to the point; ``quad`` (6, 6), z_r^T Gj z_r2."""
    n = Z.shape[1]
    for r in range(6):
        for k in range(n):
            for l in range(n):
                GZ[r, k] += Gj[k, l] * Z[r, l]                # Gs Z
            for e in range(3):
                at[e, r] += Fj[e, k] * Z[r, k]                        # f Z, f1 Z, f2 Z
    for r in range(6):
        for r2 in range(6):
            for k in range(n):
                quad[r, r2] += Z[r, k] * GZ[r2, k]                    # z_r^T Gs z_r2


@_point_jit
def _point_P(Q, mass, at, GZ, ds, wx, wy, wz, dwy, dwz):
    """P's point term (8.3), ``-mass a_m1 Gs z``, into Q (2, n), for a body on the path s(t) (rate ds)."""
    vs, ws, v1, w1 = at[0, 0], at[0, 1], at[1, 0], at[1, 1]
    Dv, Dw = at[0, 2] + ds * v1, at[0, 3] + ds * w1
    a_m1 = 2.0 * (wy * Dw - wz * Dv) + dwy * ws - dwz * vs + wx * (wy * vs + wz * ws)
    for e in range(2):
        for k in range(Q.shape[1]):
            Q[e, k] -= mass * a_m1 * GZ[e, k]


@_point_jit
def _point_Y(Q, mass, at, quad, f, ds, wx, wy, wz, dwy, dwz):
    """Y's point term (8.3), the transverse accelerations of u(s) on the rows f (n,), into Q (2, n)."""
    v1, w1 = at[1, 0], at[1, 1]
    us = -0.5 * (quad[0, 0] + quad[1, 1])                             # u(s), 8.3
    Du = -(quad[2, 0] + quad[3, 1]) - 0.5 * ds * (v1**2 + w1**2)
    yp = mass * (2.0 * wz * Du + (dwz + wx * wy) * us)
    yq = mass * (-2.0 * wy * Du + (wx * wz - dwy) * us)
    for k in range(Q.shape[1]):
        Q[0, k] += yp * f[k]
        Q[1, k] += yq * f[k]


@_point_jit
def _point_C3(Q, mass, at, GZ, quad, ds, dds, Wa2):
    """C3's point term (8.4), ``-mass (D^2 u(s) - Wa^2 u(s)) Gs z``, into Q (2, n)."""
    v1, w1, v2, w2, dv1, dw1 = at[1, 0], at[1, 1], at[2, 0], at[2, 1], at[1, 2], at[1, 3]
    us = -0.5 * (quad[0, 0] + quad[1, 1])
    u_tt = -(quad[4, 0] + quad[5, 1] + quad[2, 2] + quad[3, 3])
    D2u = (u_tt - 2.0 * ds * (v1 * dv1 + w1 * dw1) - 0.5 * dds * (v1**2 + w1**2)
           - ds**2 * (v1 * v2 + w1 * w2))                          # D^2 u_s, 8.4
    a_m2 = D2u - Wa2 * us
    for e in range(2):
        for k in range(Q.shape[1]):
            Q[e, k] -= mass * a_m2 * GZ[e, k]


@_jit
def step_force(j, R, F, Gs, rule_s, d1s, below, H, GG, d1, d2, w, xq, FL, GL, wm, dm, c, on, x, v, a):
    """Q (n_dof,) at time j of a block, on the side of F (docs/theory.md 8.3-8.4).

    Per time of the block (leading axis): R the :data:`RATES` (nt, 10); F the rows f, f1, f2 of
    the basis at s (nt, 3, n) and Gs (nt, n, n), read where ``inertia``; with C2's mass part, its
    rule on [0, s] (:func:`~flexarm.modal.higher_order.mass_rule`): the piece up to s's weights
    rule_s (nt, nqs) and the basis's slopes there d1s (nt, n, nqs; a row per function), and the
    number of the tabulated points below s, below (nt,). The basis tables
    (:class:`~flexarm.modal.higher_order.Tables`): H (n, n, n), GG (nu, nu) the rule's integral
    of the products of G's upper triangles (nu = n (n + 1) / 2, row by row: ``int_0^L G_kl
    G_k'l' dx`` for k <= l, k' <= l'), d1, d2 (n, nq; a row per function), the rule w, xq (nq,),
    the rows at the tip FL (3, n) and G there GL (n, n), read where the tip mass is not 0 (with
    the mass's part: the moving mass's terms at s = L, s' = s'' = 0, docs/theory.md 9.5), the
    mass rule's tabulated weights wm (nm,) and slopes dm (n, nm). c: the :data:`CONSTANTS`; on:
    the :data:`SWITCHES` (int64). The state x, v, a (2n,): z = [p; q], z', z''.
    """
    n = x.shape[0] // 2
    rA, m_i, m, g, g_b, L, EI, chi, rh, Mt = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9]
    P, Y, C1, C2, C3 = on[0] != 0, on[1] != 0, on[2] != 0, on[3] != 0, on[4] != 0
    beam, mass, inertia = on[5] != 0, on[6] != 0, on[7] != 0
    tip = mass and Mt > 0.0
    wx, wy, wz, dwy, dwz, Wa2 = R[j, 0], R[j, 1], R[j, 2], R[j, 3], R[j, 4], R[j, 5]
    S, s, ds, dds = R[j, 6], R[j, 7], R[j, 8], R[j, 9]
    # the state as rows Z = [p, q, p', q', p'', q''] (6, n); Q = [Qp, Qq] (2, n)
    Z = np.empty((6, n))
    for k in range(n):
        Z[0, k], Z[1, k], Z[2, k], Z[3, k], Z[4, k], Z[5, k] = x[k], x[n + k], v[k], v[n + k], a[k], a[n + k]
    Q = np.zeros((2, n))
    at, GZ, quad, HZ = np.zeros((3, 6)), np.zeros((6, n)), np.zeros((6, 6)), np.zeros((2, n, n))
    at_t, GZ_t, quad_t = at, GZ, quad

    if inertia:                         # the mass's point values (8.3): rows f, f1, f2 and Gs on every row of Z
        _point_rows(F[j], Gs[j], Z, at, GZ, quad)
    if tip:                             # the tip body's: a mass at rest at s = L
        at_t, GZ_t, quad_t = np.zeros((3, 6)), np.zeros((6, n)), np.zeros((6, 6))
        _point_rows(FL, GL, Z, at_t, GZ_t, quad_t)
    if beam and (P or Y):               # (H_j z)_k = sum_l H[j, k, l] z_l for z = p, q
        for jj in range(n):
            for k in range(n):
                hp, hq = 0.0, 0.0
                for l in range(n):
                    hp += H[jj, k, l] * Z[0, l]
                    hq += H[jj, k, l] * Z[1, l]
                HZ[0, jj, k], HZ[1, jj, k] = hp, hq

    if P:                # docs/theory.md 8.3: -rho A H[b] z - m a_m1 Gs z
        if beam:
            for jj in range(n):
                b = (2.0 * (wy * Z[3, jj] - wz * Z[2, jj]) + dwy * Z[1, jj] - dwz * Z[0, jj]
                     + wx * (wy * Z[0, jj] + wz * Z[1, jj]))
                for e in range(2):
                    for k in range(n):
                        Q[e, k] -= rA * b * HZ[e, jj, k]
        if inertia:
            _point_P(Q, m_i, at, GZ, ds, wx, wy, wz, dwy, dwz)
        if tip:
            _point_P(Q, Mt, at_t, GZ_t, 0.0, wx, wy, wz, dwy, dwz)

    if Y:                # docs/theory.md 8.3: a_y2 = 2 wz u_t + (wz' + wx wy) u, a_z2 = -2 wy u_t + (wx wz - wy') u
        if beam:
            for jj in range(n):
                U, Ut = 0.0, 0.0                                          # int u phi_j, int u_t phi_j
                for e in range(2):
                    for k in range(n):
                        U -= 0.5 * HZ[e, jj, k] * Z[e, k]
                        Ut -= HZ[e, jj, k] * Z[2 + e, k]
                Q[0, jj] += rA * (2.0 * wz * Ut + (dwz + wx * wy) * U)
                Q[1, jj] += rA * (-2.0 * wy * Ut + (wx * wz - dwy) * U)
        if inertia:
            _point_Y(Q, m_i, at, quad, F[j, 0], ds, wx, wy, wz, dwy, dwz)
        if tip:
            _point_Y(Q, Mt, at_t, quad_t, FL[0], 0.0, wx, wy, wz, dwy, dwz)

    if (beam and (C1 or C2)) or (tip and C2):       # v', w' (and v'', w'') at the rule's points
        N0_tip = Mt * (Wa2 * (rh + L) - g * S) if tip else 0.0       # the tip's pull on all of [0, L] (9.2)
        nq = w.shape[0]
        sl, cv = np.zeros((4, nq)), np.zeros((4, nq))   # v', w', v'', w''; the coefficients of phi', phi''
        for k in range(n):
            for i in range(nq):
                sl[0, i] += d1[k, i] * Z[0, k]
                sl[1, i] += d1[k, i] * Z[1, k]
                sl[2, i] += d2[k, i] * Z[0, k]
                sl[3, i] += d2[k, i] * Z[1, k]
        for i in range(nq):
            s1v, s1w, s2v, s2w = sl[0, i], sl[1, i], sl[2, i], sl[3, i]
            if C1 and beam:   # docs/theory.md 8.4: EI (v'v'' + w'w'')(v'' dv' + v' dv'' + w'' dw' + w' dw'')
                cc = EI * w[i] * (s1v * s2v + s1w * s2w)
                cv[0, i] += cc * s2v
                cv[1, i] += cc * s2w
                cv[2, i] += cc * s1v
                cv[3, i] += cc * s1w
            if C2:   # docs/theory.md 8.4: 1/2 int N0 a (v' dv' + w' dw'), N0 = Fx (3.1's and 9.2's, the beam's and the tip's)
                N0 = N0_tip
                if beam:
                    N0 += rA * (Wa2 * 0.5 * (L * L - xq[i] * xq[i]) - g_b * S * (L - xq[i]))
                    if rh != 0.0:       # the hub's share rho A Wa^2 r_h (L - x)
                        N0 += rA * Wa2 * rh * (L - xq[i])
                cc = 0.5 * w[i] * N0 * (s1v * s1v + s1w * s1w)
                cv[0, i] += cc * s1v
                cv[1, i] += cc * s1w
        for k in range(n):
            qv, qw = 0.0, 0.0
            for i in range(nq):
                qv += d1[k, i] * cv[0, i] + d2[k, i] * cv[2, i]
                qw += d1[k, i] * cv[1, i] + d2[k, i] * cv[3, i]
            Q[0, k] += qv
            Q[1, k] += qw

    if C2 and mass:      # docs/theory.md 8.4: the mass's N0 = m (Wa^2 (r_h + s) - chi_A s'') - m g S, on [0, s]
        N0 = m_i * (Wa2 * s - chi * dds) - m * g * S
        if rh != 0.0:
            N0 += m_i * Wa2 * rh
        for part in range(2):           # the tabulated pieces below s, then the piece up to s
            D, wr, nr = (dm, wm, below[j]) if part == 0 else (d1s[j], rule_s[j], rule_s.shape[1])
            sv, sw = np.zeros(nr), np.zeros(nr)
            for k in range(n):
                for i in range(nr):
                    sv[i] += D[k, i] * Z[0, k]
                    sw[i] += D[k, i] * Z[1, k]
            for i in range(nr):
                cc = 0.5 * N0 * wr[i] * (sv[i] * sv[i] + sw[i] * sw[i])
                sv[i] *= cc
                sw[i] *= cc
            for k in range(n):
                qv, qw = 0.0, 0.0
                for i in range(nr):
                    qv += D[k, i] * sv[i]
                    qw += D[k, i] * sw[i]
                Q[0, k] += qv
                Q[1, k] += qw

    if C3:               # docs/theory.md 8.4: int N2 (v' dv' + w' dw'), N2 from a_x2 = u_tt - Wa^2 u
        if beam:
            # N2_beam(x) = rho A int_x^L E dxi with E(xi) = int_0^xi (v' v_tt' + w' w_tt' + v_t'^2 + w_t'^2
            # - Wa^2 a / 2) = sum_kl W_kl G_kl(xi): Q = rho A (int_0^L E G dxi) z, int_0^L E G = GG W
            # G is symmetric in (k, l): on its upper triangles (n (n + 1) / 2), W symmetrized
            Wu = np.empty(GG.shape[0])
            t = 0
            for k in range(n):
                for l in range(k, n):
                    Wu[t] = (Z[0, k] * Z[4, l] + Z[1, k] * Z[5, l] + Z[2, k] * Z[2, l] + Z[3, k] * Z[3, l]
                             - 0.5 * Wa2 * (Z[0, k] * Z[0, l] + Z[1, k] * Z[1, l]))
                    if l != k:
                        Wu[t] += (Z[0, l] * Z[4, k] + Z[1, l] * Z[5, k] + Z[2, l] * Z[2, k] + Z[3, l] * Z[3, k]
                                  - 0.5 * Wa2 * (Z[0, l] * Z[0, k] + Z[1, l] * Z[1, k]))
                    t += 1
            M = np.empty((n, n))                                          # int_0^L E G dxi
            t = 0
            for k in range(n):
                for l in range(k, n):
                    mu = 0.0
                    for t2 in range(GG.shape[1]):
                        mu += GG[t, t2] * Wu[t2]
                    M[k, l] = M[l, k] = mu
                    t += 1
            for e in range(2):
                for k in range(n):
                    mz = 0.0
                    for l in range(n):
                        mz += M[k, l] * Z[e, l]
                    Q[e, k] += rA * mz
        if inertia:
            _point_C3(Q, m_i, at, GZ, quad, ds, dds, Wa2)
        if tip:
            _point_C3(Q, Mt, at_t, GZ_t, quad_t, 0.0, 0.0, Wa2)
    return Q.reshape(2 * n)


@_jit
def curvature_band(d1, d2, w, EI, x):
    """C1's tangent (docs/theory.md 8.4) at z = x (2n,) as the band (2n, 4n - 1) of the paired
    operators' stacks (u = 2n - 1: entry [c, r - c + u] is row r of column c), and its product
    with x (:func:`~flexarm.modal.higher_order.curvature_stiffness`: the dense tangent).
    d1, d2 (n, nq): the basis's slopes and curvatures at the rule's points, a row per function
    (:func:`~flexarm.modal.higher_order.by_function`), w (nq,) the rule's weights.

    B = EI sum_k w_k (g_k g_k^T + kappa_k (phi' phi''^T + phi'' phi'^T) per direction), each entry
    one sum over the rule's points (the innermost loops run along the points: they vectorize)."""
    n, nq = d1.shape
    m = 2 * n
    s1, s2 = np.zeros((2, nq)), np.zeros((2, nq))          # v', w' and v'', w'' at the points
    for e in range(2):
        for i in range(n):
            xi = x[e * n + i]
            for k in range(nq):
                s1[e, k] += d1[i, k] * xi
                s2[e, k] += d2[i, k] * xi
    wk, kw = np.empty(nq), np.empty(nq)
    for k in range(nq):
        wk[k] = EI * w[k]
        kw[k] = wk[k] * (s1[0, k] * s2[0, k] + s1[1, k] * s2[1, k])      # w kappa
    g, wg = np.empty((m, nq)), np.empty((m, nq))            # g = d kappa / dz = phi'' z' + phi' z'' per direction
    for e in range(2):
        for i in range(n):
            for k in range(nq):
                gk = d2[i, k] * s1[e, k] + d1[i, k] * s2[e, k]
                g[e * n + i, k], wg[e * n + i, k] = gk, wk[k] * gk
    u = 2 * n - 1
    band, Bx = np.zeros((m, 2 * u + 1)), np.zeros(m)
    for r in range(m):                        # the upper triangle: B is symmetric
        for c in range(r, m):
            b = 0.0
            for k in range(nq):
                b += wg[r, k] * g[c, k]
            band[c, r - c + u] = b
    for i in range(n):                        # kappa (phi' phi''^T + phi'' phi'^T), each direction
        for j in range(i, n):
            b = 0.0
            for k in range(nq):
                b += kw[k] * (d1[i, k] * d2[j, k] + d2[i, k] * d1[j, k])
            band[j, i - j + u] += b
            band[n + j, i - j + u] += b
    for r in range(m):                        # the lower triangle mirrored; B x
        for c in range(r):
            band[c, r - c + u] = band[r, c - r + u]
        for c in range(m):
            Bx[r] += band[c, r - c + u] * x[c]
    return band, Bx


@inline_jit
def _step_of(j, pieces, fixed, x, v, a):
    """:func:`step_force` on its pieces and fixed arrays as tuples, inlined into the lagged loop
    (no library of its own, which numba would optimize with step_force's code linked in)."""
    R, Fs, Gs, rule_s, d1s, below = pieces
    H, GG, d1, d2, w, xq, FL, GL, wm, dm, c, on = fixed
    return step_force(j, R, Fs, Gs, rule_s, d1s, below, H, GG, d1, d2, w, xq, FL, GL, wm, dm, c, on, x, v, a)


@inline_jit
def _tangent_of(fixed, x):
    """:func:`curvature_band` on (d1, d2, w, EI) as a tuple, inlined into the lagged loop (as
    :func:`_step_of`)."""
    d1, d2, w, EI = fixed
    return curvature_band(d1, d2, w, EI, x)


@plain_jit
def lagged_newmark(bands, forms, coef, limit, local, offset, skip, F, t0, t1, p0, k, x, v, a, A, X, stiff,
                   fixed_point, tol, passes, info, change, R, Fs, Gs, rule_s, d1s, below, H, GG, d1, d2, w, xq, FL, GL,
                   wm, dm, c, on):
    """The modal solver's compiled lagged step, for any half-bandwidth of the step's matrix:
    :func:`flexarm.timestep.kernels.lagged` (its arguments first) with :func:`step_force` (its
    pieces and fixed arrays, as there) and C1's tangent :func:`curvature_band`
    (EI = c[6]; the band of the paired operators' stacks, 4n - 1 wide for x (2n,))."""
    return lagged((bands, forms, coef, limit, local, offset, skip), F, t0, t1, p0, k, x, v, a, A, X, newmark,
                  _step_of, (R, Fs, Gs, rule_s, d1s, below), (H, GG, d1, d2, w, xq, FL, GL, wm, dm, c, on), _tangent_of,
                  (d1, d2, w, c[6]),
                  2 * x.shape[0] - 1, stiff, fixed_point, tol, passes, info, change)


@plain_jit
def lagged_newmark_fixed(bands, forms, coef, limit, local, offset, skip, F, t0, t1, p0, k, x, v, a, A, X, stiff,
                         fixed_point, tol, passes, info, change, R, Fs, Gs, rule_s, d1s, below, H, GG, d1, d2, w, xq,
                         FL, GL, wm, dm, c, on):
    """:func:`lagged_newmark` for the half-bandwidth :data:`~flexarm.timestep.layout.FIXED_BAND`
    (a constant in its loops): its steps by :func:`~flexarm.timestep.kernels.newmark_fixed`."""
    return lagged((bands, forms, coef, limit, local, offset, skip), F, t0, t1, p0, k, x, v, a, A, X,
                  newmark_fixed, _step_of, (R, Fs, Gs, rule_s, d1s, below),
                  (H, GG, d1, d2, w, xq, FL, GL, wm, dm, c, on),
                  _tangent_of, (d1, d2, w, c[6]),
                  2 * x.shape[0] - 1, stiff, fixed_point, tol, passes, info, change)
