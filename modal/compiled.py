"""The matrices of paper Eqs. 23-24 on the cantilever modes, compiled (numba): a time at a time.

:func:`blocks` is :func:`flexarm.modal.matrices.blocks` (the vectorized reference, on which the
tests check it to round-off for every switch) for :class:`~flexarm.modal.basis.CantileverModes`,
with the modes evaluated in the same closed form and the partial Gram matrix by the same
cumulative Gauss rule (:func:`~flexarm.modal.basis.partial_gram`); only the order of the sums
differs, and the partial Gram matrix takes each interval's own Gauss order. The products are
small, (n, n) a time, where numpy's overhead per call outweighs the arithmetic (and a whole
compiled step); compiled, they cost a fraction of it. Compiled once per machine and cached on
disk as the time loops of :mod:`flexarm.timestep.kernels`; imported on first use.
"""

import math
from functools import lru_cache

import numpy as np

from ..timestep.jit import jit as _jit
from .basis import _leggauss, _order
from .matrices import Blocks

#: Columns of the per-time motion R: s, s', s'', alpha', alpha'', theta', theta'', sin(theta), cos(theta).
MOTION = ("s", "ds", "dds", "dalpha", "ddalpha", "dtheta", "ddtheta", "S", "C")
#: Entries of the constants: rho A, g, EI_y, EI_z, the mass's inertia (0 for a moving load), its
#: weight's m, the beam's g (0 for a weightless beam); an arm of your own's hub radius, tip mass and
#: rotary inertia, Kelvin-Voigt and viscous damping (docs/theory.md 9.4), and L.
CONSTANTS = ("rA", "g", "EIy", "EIz", "m_i", "m_g", "g_b", "rh", "Mt", "Jt", "tau", "c", "L")


@_jit
def _mode(lam, sigma, c_a, c_b, L, x):
    """phi, phi' (1/m), phi'' (1/m^2) of one mode at x (m), as CantileverModes.evaluate."""
    xi = x / L
    arg = lam * xi
    Ea, Eb = c_a * math.exp(lam * (xi - 1.0)), c_b * math.exp(-arg)
    c, s, k = math.cos(arg), math.sin(arg), lam / L
    return Ea + Eb - c + sigma * s, k * (Ea - Eb + s + sigma * c), k * k * (Ea + Eb + c - sigma * s)


@_jit
def _partial_gram(lam, sigma, c_a, c_b, L, s, order, longest, U, W, G):
    """int_0^s phi'^T phi' dx into G (nt, n, n) for s (nt,) >= 0, ``order = np.argsort(s)``: the
    sorted s cut [0, max s] into intervals, summed in order, each by the Gauss rule of the lowest
    order that integrates it to round-off (basis.partial_gram takes the longest one's for all):
    row k of U, W (nk, nk + 1) the points on [-1, 1] and weights of order k + 2 (zero-padded),
    enough for intervals up to longest[k] (m)."""
    n = lam.shape[0]
    acc, piece, slope = np.zeros((n, n)), np.empty((n, n)), np.empty(n)
    a = 0.0
    for r in range(s.shape[0]):
        t = order[r]
        b = s[t]
        if b > a:
            k = 0
            while k < longest.shape[0] - 1 and b - a > longest[k]:
                k += 1
            for i in range(n):
                for j in range(n):
                    piece[i, j] = 0.0
            for q in range(k + 2):
                x, wq = 0.5 * (a + b) + 0.5 * (b - a) * U[k, q], 0.5 * (b - a) * W[k, q]
                for i in range(n):
                    slope[i] = _mode(lam[i], sigma[i], c_a[i], c_b[i], L, x)[1]
                for i in range(n):
                    for j in range(n):
                        piece[i, j] += slope[i] * wq * slope[j]
            for i in range(n):
                for j in range(n):
                    acc[i, j] += piece[i, j]
            a = b
        for i in range(n):
            for j in range(n):
                G[t, i, j] = acc[i, j]


@lru_cache(maxsize=16)
def _rules(basis):
    """The Gauss rules of orders 2 to that of the whole [0, L] (basis._order) and the longest
    interval each integrates to round-off: (longest (nk,), U, W (nk, nk + 1))."""
    top = _order(basis, basis.L)
    U, W = np.zeros((top - 1, top)), np.zeros((top - 1, top))
    for q in range(2, top + 1):
        U[q - 2, :q], W[q - 2, :q] = _leggauss(q)
    # _order's test, solved for the length: (2q) log(z / 2) - lgamma(2q + 1) <= log(1e-17), z = k h
    longest = np.array([2.0 * math.exp((math.log(1e-17) + math.lgamma(2 * q + 1)) / (2 * q)) / basis.wavenumber
                        for q in range(2, top + 1)])
    return longest, U, W


@_jit
def _fill(R, c, on, Phi0, Phi2, G2, G1, Phix, Phi1, F0, F1, F2, Gs, tip, G0, M, Cv, Cw, Kp, Kq, C1, K1, K2, Fp, Fq):
    """The blocks of Eqs. 23-24 at every time of R (nt, 9; :data:`MOTION`) into M ... Fq, from
    the rows phi, phi', phi'' (nt, n each) and Gs (nt, n, n) at s, the rows phi, phi' at the tip
    (2, n) and G0 = int_0^L phi'^T phi' (n, n); c the :data:`CONSTANTS`; on: E1..E5, the axial
    inertia and whether Cw is apart from Cv (else the same array, not written), 1 or 0 (int64).
    matrices.blocks's terms in its order, the tip body's and the damping after the rest."""
    rA, g, EIy, EIz, m_i, m_g, g_b = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    rh, Mt, Jt, tau, cvis, L = c[7], c[8], c[9], c[10], c[11], c[12]
    E1, E2, E3, E4, E5, axial = on[0] != 0, on[1] != 0, on[2] != 0, on[3] != 0, on[4] != 0, on[5] != 0
    split, has_tip, damped = on[6] != 0, Mt > 0.0, tau != 0.0 or cvis != 0.0
    n = Phi0.shape[0]
    for t in range(R.shape[0]):
        s, ds, dds, da, dda, dth, ddth, S, Cs = R[t, 0], R[t, 1], R[t, 2], R[t, 3], R[t, 4], R[t, 5], R[t, 6], R[t, 7], R[t, 8]
        f, f1, f2 = F0[t], F1[t], F2[t]
        s_h = s + rh                                                          # the mass's distance from the axes
        Wa2 = dth**2 + da**2 * (Cs**2 if E4 else 1.0)                         # Eq. 9 (E4)
        a2, a1 = rA * Wa2, -rA * g_b * S
        if rh != 0.0:                                                         # the hub's share rho A Wa^2 r_h (L - x)
            a1 += rA * Wa2 * rh
        a_s = m_i * Wa2 * s_h - m_g * g * S - (m_i * dds if axial else 0.0)
        w_v, w_w = da**2, da**2 * S**2 + dth**2                                # rotational softening
        c1 = 2.0 * da * S
        if E2:
            k1_m, k1_b, k1_f = dda * S + 2.0 * da * dth * Cs, 0.0, 2.0 * m_i * da * ds * S
        else:
            k1_m, k1_b, k1_f = 0.0, 2.0 * da * dth * Cs + dda * S, 0.0
        k2_m = -dda * S
        for i in range(n):
            for j in range(n):
                Mb, ff, ff1 = rA * Phi0[i, j], f[i] * f[j], f[i] * f1[j]
                Mij = Mb + m_i * ff
                if E1:       # d/dt phi(s(t)) = s' phi'(s)
                    cv = 2.0 * m_i * ds * ff1
                    ks = m_i * (dds * ff1 + ds**2 * (f[i] * f2[j]))
                else:        # as printed
                    cv = m_i * ds * (f1[i] * f[j] - ff1)
                    ks = m_i * (dds * ff1 - ds**2 * (f1[i] * f1[j]))
                gfx = a2 * G2[i, j] + a1 * G1[i, j] + a_s * Gs[t, i, j]           # the axial force's G_Fx
                M[t, i, j], Cv[t, i, j], C1[t, i, j] = Mij, cv, c1 * Mij
                Kp[t, i, j] = EIz * Phi2[i, j] + gfx - w_v * Mb + ks - m_i * w_v * ff
                Kq[t, i, j] = EIy * Phi2[i, j] + gfx - w_w * Mb + ks - m_i * w_w * ff
                K1[t, i, j] = k1_m * Mij + k1_b * Mb + k1_f * ff1
                K2[t, i, j] = k2_m * Mij - k1_f * ff1
        euler = 1.0 if E3 else 2.0
        p_b, p_m = rA * (2.0 * da * dth * S - euler * dda * Cs), m_i * (2.0 * s_h * da * dth * S - s_h * dda * Cs - 2.0 * ds * da * Cs)
        q_b = rA * (da**2 * S * Cs + ddth)
        q_m = m_i * (2.0 * ds * dth + s_h * da**2 * S * Cs + s_h * ddth) + m_g * g * Cs
        q_w = rA * g_b * Cs if E5 else 0.0
        p_1, q_1 = (0.0, 0.0) if E1 else (m_i * s_h * ds * da * Cs, -m_i * s_h * ds * dth)
        for i in range(n):
            Phix_i = Phix[i] + rh * Phi1[i]                                   # int (r_h + x) phi
            Fp[t, i] = p_b * Phix_i + p_m * f[i] + p_1 * f1[i]
            Fq[t, i] = q_b * Phix_i + q_m * f[i] + q_w * Phi1[i] + q_1 * f1[i]
        if has_tip:          # the tip body (9.4): Mtip + Jr in M, C1, K1, K2; its softening, pull and propeller moment
            W2 = dth**2 + da**2 * Cs**2                                       # the kinematics' Wa^2, whatever E4 says
            a_t = Mt * (Wa2 * (rh + L) - g * S)
            k1 = k1_m + k1_b                  # both forms of K1 carry the tip's Mtip + Jr (9.5)
            for i in range(n):
                for j in range(n):
                    Mtip, Jr = Mt * tip[0, i] * tip[0, j], Jt * tip[1, i] * tip[1, j]
                    dM = Mtip + Jr
                    M[t, i, j] += dM
                    C1[t, i, j] += c1 * dM
                    K1[t, i, j] += k1 * dM
                    K2[t, i, j] += k2_m * dM
                    Kp[t, i, j] += a_t * G0[i, j] - w_v * Mtip + (W2 - w_v) * Jr
                    Kq[t, i, j] += a_t * G0[i, j] - w_w * Mtip + (W2 - w_w) * Jr
            e_v, e_w = 2.0 * da * dth * S - dda * Cs, da**2 * S * Cs + ddth
            for i in range(n):
                Fp[t, i] += Mt * e_v * (rh + L) * tip[0, i] + Jt * e_v * tip[1, i]
                Fq[t, i] += Mt * (e_w * (rh + L) + g * Cs) * tip[0, i] + Jt * e_w * tip[1, i]
        if damped:           # Kelvin-Voigt tau EI Phi2 and viscous c Phi0 (9.4), the q-rows' with EI_y
            for i in range(n):
                for j in range(n):
                    if split:
                        Cw[t, i, j] = Cv[t, i, j] + (tau * EIy * Phi2[i, j] + cvis * Phi0[i, j])
                    Cv[t, i, j] += tau * EIz * Phi2[i, j] + cvis * Phi0[i, j]


@_jit
def _rows(lam, sigma, c_a, c_b, L, s, F):
    """phi, phi', phi'' at each s (nt,) into F (3, nt, n)."""
    for t in range(s.shape[0]):
        for i in range(lam.shape[0]):
            F[0, t, i], F[1, t, i], F[2, t, i] = _mode(lam[i], sigma[i], c_a[i], c_b[i], L, s[t])


def _modes_of(basis):
    return basis.lam, basis.sigma, basis.c_a, basis.c_b, basis.L


def partial_gram(basis, s, out=None):
    """:func:`flexarm.modal.basis.partial_gram` for cantilever modes, compiled (each interval its
    own Gauss order): int_0^s phi'^T phi' dx for s (nt,) >= 0, (nt, n, n), into ``out`` if given."""
    s = np.ascontiguousarray(s, float)
    G = np.empty((len(s), basis.n, basis.n)) if out is None else out
    _partial_gram(*_modes_of(basis), s, np.argsort(s), *_rules(basis), G)
    return G


def rows(basis, s):
    """``basis.evaluate(s)`` for cantilever modes, compiled: phi, phi', phi'' at s (nt,), (nt, n) each."""
    s = np.ascontiguousarray(s, float)
    F = np.empty((3, len(s), basis.n))
    _rows(*_modes_of(basis), s, F)
    return F[0], F[1], F[2]


def blocks(basis, integrals, arm, kin, formulation, moving="mass", beam_weight=True, axial_inertia=False,
           at_mass=None, pool=None):
    """:func:`flexarm.modal.matrices.blocks` (the same arguments) for cantilever modes ``basis``,
    compiled; the (nt, n, n) blocks taken from ``pool`` (a :class:`~flexarm.timestep.pool.Pool`)
    if given: reused memory, where fresh pages of a large batch cost more than filling them."""
    s = np.ascontiguousarray(kin.s, float)
    nt, n = len(s), basis.n
    take = np.empty if pool is None else pool.take
    f, f1, f2 = rows(basis, s) if at_mass is None else (np.ascontiguousarray(a, float) for a in at_mass)
    Gs = partial_gram(basis, s, take((nt, n, n)))
    R = np.column_stack([s, kin.ds, kin.dds, kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta,
                         np.sin(kin.theta), np.cos(kin.theta)])
    m_i = arm.m if moving == "mass" else 0.0
    c = np.array([arm.rho_A, arm.g, arm.EI_y, arm.EI_z, m_i, arm.m, arm.g if beam_weight else 0.0, arm.hub_radius,
                  arm.tip_mass, arm.tip_inertia, arm.structural_damping, arm.viscous_damping, basis.L])
    split = arm.structural_damping != 0.0 and arm.EI_y != arm.EI_z          # Cw apart from Cv
    on = np.array([formulation.E1, formulation.E2, formulation.E3, formulation.E4, formulation.E5, axial_inertia,
                   split], np.int64)
    M, Cv, Kp, Kq, C1, K1, K2 = (take((nt, n, n)) for _ in range(7))
    Cw = take((nt, n, n)) if split else Cv
    Fp, Fq = np.empty((nt, n)), np.empty((nt, n))
    I = integrals
    _fill(R, c, on, I.Phi0, I.Phi2, I.G2, I.G1, I.Phix, I.Phi1, f, f1, f2, Gs, *_tip(basis, arm.tip_mass > 0.0),
          M, Cv, Cw, Kp, Kq, C1, K1, K2, Fp, Fq)
    if pool is not None:
        pool.give([Gs])
    return Blocks(M, Cv, Kp, Kq, C1, K1, K2, Fp, Fq, Cw)


@lru_cache(maxsize=16)
def _tip_of(basis):
    """:func:`_tip`'s arrays for a basis, computed once."""
    L = np.array([basis.L])
    f, f1, _ = rows(basis, L)
    return np.ascontiguousarray(np.stack([f[0], f1[0]])), partial_gram(basis, L)[0]


def _tip(basis, needed):
    """The rows phi, phi' at the tip (2, n) and int_0^L phi'^T phi' (n, n) for :func:`_fill` where
    an arm carries a tip body, else zeros of those shapes (not read)."""
    return _tip_of(basis) if needed else (np.zeros((2, basis.n)), np.zeros((basis.n, basis.n)))
