"""The axial stretch of the assumed-mode system (docs/theory.md 9.1, 9.4): u = chi a.

With ``extensible = true`` the unknowns are z = [p; q; a], 2n + n_a of them. An *axial basis*
has the interface of a bending basis (:mod:`flexarm.modal.basis`: ``n``, ``L``, ``wavenumber``,
``evaluate(x) -> (chi, chi', chi'')`` each (len(x), n_a)) with ``chi(0) = 0`` and the tip free;
modal's own is :class:`BarModes`. This module gives the integrals of the two bases together
(:class:`AxialIntegrals`), the stretch's columns of the p- and q-rows and the a-row
(:class:`AxialBlocks`, :func:`axial_blocks`), and the whole system as dense operators
(:func:`operators`) from the p/q operators of :mod:`flexarm.modal.matrices` and these blocks.

Point rows: at the mass ``f = phi(s)``, ``f1 = phi'(s)`` and ``h, h1, h2 = chi, chi', chi''`` at
s; at the tip ``gL = phi'(L)``, ``hL = chi(L)``, ``kL = chi'(L)``; ``outer(a, b)`` is [a]^T[b],
entry (i, j) = a_i b_j. Every array carries a leading time axis of length nt.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..timestep.operators import DenseOps
from .basis import _order, gauss
from .matrices import outer


class BarModes:
    """The first n modes of a clamped-free bar on [0, L]: chi_k = sin((2k - 1) pi x / (2L)).

    They vanish at the root and have no slope at the tip (the bar's natural condition), and
    int chi_j chi_k dx = L/2 delta_jk, int chi_j' chi_k' dx = kappa_k^2 L/2 delta_jk with
    kappa_k = (2k - 1) pi / (2L) (1/m): for a bare arm at rest they are its axial modes,
    at omega_k = kappa_k sqrt(E/rho).
    """

    def __init__(self, n, L):
        self.n, self.L = int(n), float(L)
        self.kappa = (2.0 * np.arange(1, self.n + 1) - 1.0) * math.pi / (2.0 * self.L)
        self.wavenumber = float(self.kappa[-1])

    def evaluate(self, x):
        """chi, chi' (1/m), chi'' (1/m^2) at x (m), each of shape (len(x), n)."""
        arg = np.asarray(x, float).reshape(-1, 1) * self.kappa
        s, c = np.sin(arg), np.cos(arg)
        return s, self.kappa * c, -(self.kappa**2) * s


@dataclass(frozen=True)
class AxialIntegrals:
    """The integrals of a bending basis phi (n) and an axial basis chi (n_a) over [0, L] (notation
    of docs/theory.md 9.4), SI units: B = int phi^T chi (n, n_a), Chi0 = int chi^T chi and
    Chi1 = int chi'^T chi' (n_a, n_a), Xc = int chi and Xx = int x chi (n_a,); and the point rows
    at the tip, phi'(L) as gL (n,), chi(L) as hL and chi'(L) as kL (n_a,)."""

    B: np.ndarray
    Chi0: np.ndarray
    Chi1: np.ndarray
    Xc: np.ndarray
    Xx: np.ndarray
    gL: np.ndarray
    hL: np.ndarray
    kL: np.ndarray


def axial_integrals(basis, axial):
    """The :class:`AxialIntegrals` of a bending ``basis`` and an ``axial`` basis, by Gauss-Legendre
    quadrature to round-off, split at the breakpoints of both.

    A product of the two varies at most like that of the one of higher wavenumber with itself,
    so the rule of the higher of their orders integrates it (:func:`flexarm.modal.basis.integrals`'s
    reasoning, with its margin of 8 points).
    """
    L = basis.L
    inner = sorted({x for b in (basis, axial) for x in getattr(b, "breakpoints", ()) if 0.0 < x < L})
    ends = np.array([0.0, *inner, L])
    longest = float(np.max(np.diff(ends)))
    x, w = gauss(ends[:-1], ends[1:], max(_order(basis, longest), _order(axial, longest)) + 8)
    x, w = x.ravel(), w.ravel()
    phi = basis.evaluate(x)[0]
    chi, chi1, _ = axial.evaluate(x)
    gram = lambda a, b: np.einsum("q,qi,qj->ij", w, a, b)
    gL = basis.evaluate([L])[1][0]
    hL, kL = (r[0] for r in axial.evaluate([L])[:2])
    return AxialIntegrals(B=gram(phi, chi), Chi0=gram(chi, chi), Chi1=gram(chi1, chi1), Xc=w @ chi,
                          Xx=(w * x) @ chi, gL=gL, hL=hL, kL=kL)


@dataclass(frozen=True)
class AxialBlocks:
    """The stretch's blocks of docs/theory.md 9.4 at nt times: the a-columns of the p- and q-rows,
    C_pa, K_pa, C_qa, K_qa (nt, n, n_a), and the a-row, Mu, C_aa, K_aa (nt, n_a, n_a), K_ap, K_aq
    (nt, n_a, n) and Fu (nt, n_a); the a-row's rate couplings are the transposes of the columns',
    negated (:attr:`C_ap`, :attr:`C_aq`: gyroscopic, they do no work).

        p-row:  ... + C_pa a' + K_pa a
        q-row:  ... + C_qa a' + K_qa a
        a-row:  Mu a'' + C_ap p' + C_aq q' + C_aa a' + K_ap p + K_aq q + K_aa a + Fu = 0
    """

    C_pa: np.ndarray
    K_pa: np.ndarray
    C_qa: np.ndarray
    K_qa: np.ndarray
    Mu: np.ndarray
    C_aa: np.ndarray
    K_ap: np.ndarray
    K_aq: np.ndarray
    K_aa: np.ndarray
    Fu: np.ndarray

    @property
    def C_ap(self):
        """The a-row's coupling to p' (nt, n_a, n): -C_pa^T."""
        return -np.swapaxes(self.C_pa, -1, -2)

    @property
    def C_aq(self):
        """The a-row's coupling to q' (nt, n_a, n): -C_qa^T."""
        return -np.swapaxes(self.C_qa, -1, -2)


def axial_blocks(basis, axial, integrals, arm, kin, moving="mass", beam_weight=True, axial_inertia=False,
                 at_mass=None):
    """The :class:`AxialBlocks` for kinematics ``kin`` (arrays (nt,)).

    basis, axial: the bending and the axial basis; integrals: their :func:`axial_integrals`;
    arm: the Arm (its EA, hub radius, tip body and Kelvin-Voigt time enter); moving: "mass", or
    "load" (the mass's weight without its inertia, docs/theory.md 3.4); beam_weight: False drops
    every rho A g term (3.5); axial_inertia: the mass tied to the material point, its m s'' on
    the arm (section 8's term A); at_mass: ``basis.evaluate(kin.s)`` if already evaluated.

    The same in every formulation (9.5): the paper has no stretch, so there is no printed form;
    the centripetal factor is that of the kinematics, ``Wa^2 = theta'^2 + alpha'^2 cos^2(theta)``.
    """
    col = lambda a: np.asarray(a, float)[:, None, None]          # (nt,) -> (nt, 1, 1)
    vec = lambda a: np.asarray(a, float)[:, None]                 # (nt,) -> (nt, 1)
    s, ds, dds = kin.s, kin.ds, kin.dds
    da, dda, dth, ddth = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta
    S, Cs = np.sin(kin.theta), np.cos(kin.theta)
    rA, g, L, EA = arm.rho_A, arm.g, arm.L, arm.EA
    rh, Mt, Jt, tau = arm.hub_radius, arm.tip_mass, arm.tip_inertia, arm.structural_damping
    m_i = arm.m if moving == "mass" else 0.0      # the mass's inertia
    m_g = arm.m                                   # the mass's weight (kept by a moving load)
    g_b = g if beam_weight else 0.0               # the beam's weight
    I = integrals

    f, f1, _ = basis.evaluate(s) if at_mass is None else at_mass
    h, h1, h2 = axial.evaluate(s)
    fL = basis.evaluate([L])[0]                   # (1, n): broadcasts over the times
    Wa2 = dth**2 + da**2 * Cs**2                  # the centripetal factor along the arm
    e_v = 2.0 * da * dth * S - dda * Cs           # wz' + wx wy: the transverse Euler factors
    e_w = da**2 * S * Cs + ddth                   # wx wz - wy'
    # the inertia shared by the bending and the stretch: the beam's, the mass's, the tip body's
    Bm = rA * I.B + m_i * outer(f, h) + Mt * outer(fL, I.hL[None, :])          # (nt, n, n_a)
    Mu = rA * I.Chi0 + m_i * outer(h, h) + Mt * outer(I.hL[None, :], I.hL[None, :])
    tilt = outer(I.gL[None, :], I.kL[None, :])    # the tip body's tilt: e holds v' (1 - u'), w' (1 - u')
    fh1, hf1 = outer(f, h1), outer(h, f1)         # the mass's Coriolis through d/dt h(s(t)) = s' h1

    C_pa = col(-2.0 * da * Cs) * Bm
    C_qa = col(2.0 * dth) * Bm
    K_pa = col(e_v) * Bm - col(2.0 * m_i * da * Cs * ds) * fh1 - col(Jt * e_v) * tilt
    K_qa = col(e_w) * Bm + col(2.0 * m_i * dth * ds) * fh1 - col(Jt * e_w) * tilt
    BmT = np.swapaxes(Bm, -1, -2)
    tiltT = np.swapaxes(tilt, -1, -2)
    K_ap = col(dda * Cs) * BmT + col(2.0 * m_i * da * Cs * ds) * hf1 - col(Jt * e_v) * tiltT
    K_aq = col(da**2 * S * Cs - ddth) * BmT - col(2.0 * m_i * dth * ds) * hf1 - col(Jt * e_w) * tiltT
    C_aa = col(2.0 * m_i * ds) * outer(h, h1) + tau * EA * I.Chi1
    # EA's stiffness, softened by the centrifugal force of the stretched state; the mass's path terms
    K_aa = EA * I.Chi1 - col(Wa2) * Mu + m_i * (col(dds) * outer(h, h1) + col(ds**2) * outer(h, h2))
    # the axial loads: weight and centripetal pull of the beam, the mass (the drive's m s'' on the
    # arm only when the mass is tied to it) and the tip body
    Fu = (vec(rA * (g_b * S - Wa2 * rh)) * I.Xc - vec(rA * Wa2) * I.Xx
          + vec(m_g * g * S - m_i * Wa2 * (rh + s) + (m_i * dds if axial_inertia else 0.0)) * h
          + vec(Mt * (g * S - Wa2 * (rh + L))) * I.hL)
    nt = len(s)
    full = lambda A: np.ascontiguousarray(np.broadcast_to(A, (nt,) + A.shape[-2:]))
    return AxialBlocks(full(C_pa), full(K_pa), full(C_qa), full(K_qa), full(Mu), full(C_aa), full(K_ap),
                       full(K_aq), full(K_aa), Fu)


def operators(paired, b):
    """The whole system z = [p; q; a] as :class:`~flexarm.timestep.operators.DenseOps`: M, C, K
    (nt, 2n + n_a, 2n + n_a) and F (nt, 2n + n_a).

    paired: the p/q operators (any :class:`~flexarm.timestep.operators.Operators` of x = [p; q],
    :func:`flexarm.modal.matrices.paired_ops`); b: the :class:`AxialBlocks` at the same times.
    No inertia couples the families (M_pa = M_qa = 0).
    """
    M2, C2, K2 = paired.dense()
    nt, n2 = M2.shape[:2]
    n, N = n2 // 2, n2 + b.Mu.shape[-1]
    p, q, a = slice(0, n), slice(n, n2), slice(n2, N)
    out = []
    for A2, (pa, qa, ap, aq, aa) in ((M2, (None,) * 4 + (b.Mu,)), (C2, (b.C_pa, b.C_qa, b.C_ap, b.C_aq, b.C_aa)),
                                     (K2, (b.K_pa, b.K_qa, b.K_ap, b.K_aq, b.K_aa))):
        A = np.zeros((nt, N, N))
        A[:, :n2, :n2], A[:, a, a] = A2, aa
        for rows, cols, block in ((p, a, pa), (q, a, qa), (a, p, ap), (a, q, aq)):
            if block is not None:
                A[:, rows, cols] = block
        out.append(A)
    return DenseOps(*out, np.concatenate([paired.F, b.Fu], -1))


class Stretch:
    """The stretch of a modal system: an axial basis with its integrals, and the operators of
    z = [p; q; a] at a batch of kinematics.

    Parameters
    ----------
    basis : basis
        The bending basis (n functions per direction).
    axial : basis, optional
        The axial basis; default :class:`BarModes` of as many functions as ``basis`` has: the
        stretch enters the bending through the Coriolis and Euler loads ``rho A phi`` along the
        arm, whose bar-mode coefficients fall off faster than the bending's own, so n of them
        resolve it at least as well as the n bending modes resolve the bending (one number to
        choose; the central-difference limit then includes the n-th axial mode, docs/theory.md 9.6).
    """

    def __init__(self, basis, axial=None):
        self.basis = basis
        self.axial = BarModes(basis.n, basis.L) if axial is None else axial
        self.integrals = axial_integrals(basis, self.axial)
        self.n = self.axial.n

    def operators(self, paired, arm, kin, moving="mass", beam_weight=True, axial_inertia=False, at_mass=None):
        """:func:`operators` of the p/q operators ``paired`` and :func:`axial_blocks` at ``kin``
        (the other arguments as :func:`axial_blocks`)."""
        b = axial_blocks(self.basis, self.axial, self.integrals, arm, kin, moving, beam_weight, axial_inertia,
                         at_mass)
        return operators(paired, b)
