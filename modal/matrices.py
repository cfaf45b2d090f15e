"""The coefficient matrices of paper Eqs. 23-24 in the paper's own notation, both formulations.

    M p'' + Cv p' + Kp p + C1 q' + K1 q + Fp = 0
    M q'' + Cw q' + Kq q + C2 p' + K2 p + Fq = 0        (C2 = -C1)

Point rows at the mass: f = phi(s), f1 = phi'(s), f2 = phi''(s); at the tip fL = phi(L),
gL = phi'(L); ``outer(a, b)`` is the paper's [a]^T[b], entry (i, j) = a_i b_j. Each switch of
the formulation (E1..E5; E6 acts in time, not here) selects the printed or the consistent form
of its terms, docs/theory.md sections 3-4. The arm's own properties (section 9.4: hub radius,
tip body, damping) enter every formulation the same way (9.5). Every array carries a leading
time axis of length nt.
"""

from dataclasses import dataclass

import numpy as np

from ..timestep.operators import PairedOps
from .basis import partial_gram


@dataclass(frozen=True)
class Blocks:
    """The matrices of Eqs. 23-24 at nt times: (nt, n, n) each, Fp and Fq (nt, n); C2 = -C1.

    Cw, the q-rows' damping, is Cv itself (the same array) when the two planes damp alike (no
    Kelvin-Voigt damping, or EI_y = EI_z); None given is Cv.
    """

    M: np.ndarray
    Cv: np.ndarray
    Kp: np.ndarray
    Kq: np.ndarray
    C1: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    Fp: np.ndarray
    Fq: np.ndarray
    Cw: np.ndarray | None = None

    def __post_init__(self):
        if self.Cw is None:
            object.__setattr__(self, "Cw", self.Cv)


def outer(a, b):
    """[a]^T[b] for each time: a, b (nt, n) -> (nt, n, n)."""
    return a[:, :, None] * b[:, None, :]


def blocks(basis, integrals, arm, kin, formulation, moving="mass", beam_weight=True, axial_inertia=False,
           at_mass=None):
    """The :class:`Blocks` for kinematics ``kin`` (arrays (nt,)).

    basis, integrals: a basis and its :func:`~flexarm.modal.basis.integrals`; arm: the Arm (its
    hub radius, tip body and damping as docs/theory.md 9.4 writes them); formulation: a
    :class:`flexarm.arm.Formulation`; moving: "mass", or "load" (the mass's weight without its
    inertia, docs/theory.md 3.4; the tip body keeps its inertia); beam_weight: False drops every
    rho A g term (3.5; the tip body keeps its weight); axial_inertia: term A (8.2), the mass's
    axial inertia m s'' compresses [0, s]; at_mass: ``basis.evaluate(kin.s)`` if already evaluated.
    """
    col = lambda a: np.asarray(a, float)[:, None, None]          # (nt,) -> (nt, 1, 1)
    vec = lambda a: np.asarray(a, float)[:, None]                 # (nt,) -> (nt, 1)
    s, ds, dds = kin.s, kin.ds, kin.dds
    da, dda, dth, ddth = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta      # alpha', alpha'', theta', theta''
    S, Cs = np.sin(kin.theta), np.cos(kin.theta)
    rA, g, EIy, EIz = arm.rho_A, arm.g, arm.EI_y, arm.EI_z
    rh, Mt, Jt = arm.hub_radius, arm.tip_mass, arm.tip_inertia        # docs/theory.md 9.1
    m_i = arm.m if moving == "mass" else 0.0      # the mass's inertia
    m_g = arm.m                                   # the mass's weight (kept by a moving load)
    g_b = g if beam_weight else 0.0               # the beam's weight
    tip = Mt > 0.0                                # the tip body (J_t > 0 needs M_t > 0)
    s_h = s + rh                                  # the mass's distance from the axes (9.1)

    f, f1, f2 = basis.evaluate(s) if at_mass is None else at_mass
    ff, ff1 = outer(f, f), outer(f, f1)
    Mb = rA * integrals.Phi0
    Mm = m_i * ff
    if tip:                  # the tip body's translation and the tilt of its axis (9.4: Mtip, Jr)
        fL, gL, _ = (a[0] for a in basis.evaluate([basis.L]))
        gg = np.outer(gL, gL)
        Mtip = Mt * np.outer(fL, fL)
        Mb_t = Mb + Mtip                          # the bodies that turn with the frame, but the moving mass
        Mb_r = Mb_t + Jt * gg                     # and with the tip's rotary inertia
    else:
        Mb_t = Mb_r = Mb
    M = Mb_r + Mm

    # Axial force, tension positive (Eq. 9 and 9.2; E4 picks its centripetal factor for every share)
    Wa2 = dth**2 + da**2 * (Cs**2 if formulation.E4 else 1.0)
    G_Fx = (col(rA * Wa2) * integrals.G2 - col(rA * g_b * S) * integrals.G1
            + col(m_i * Wa2 * s_h - m_g * g * S - (m_i * dds if axial_inertia else 0.0)) * partial_gram(basis, s))
    if rh:                   # the hub's share rho A Wa^2 r_h (L - x)
        G_Fx = G_Fx + col(rA * Wa2 * rh) * integrals.G1
    if tip:                  # the tip's pull on the whole arm, M_t (Wa^2 (r_h + L) - g S) int_0^L phi'^T phi'
        G_Fx = G_Fx + col(Mt * (Wa2 * (rh + basis.L) - g * S)) * partial_gram(basis, [basis.L])[0]

    if formulation.E1:       # d/dt phi(s(t)) = s' phi'(s): Coriolis and centripetal terms of a moving mass
        Cv = col(2.0 * m_i * ds) * ff1
        K_s = m_i * (col(dds) * ff1 + col(ds**2) * outer(f, f2))
    else:                    # as printed: phi(s) differentiated as if s were constant
        Cv = col(m_i * ds) * (outer(f1, f) - ff1)
        K_s = m_i * (col(dds) * ff1 - col(ds**2) * outer(f1, f1))
    Cw = Cv
    tau, c = arm.structural_damping, arm.viscous_damping
    if tau or c:             # Kelvin-Voigt tau EI Phi2 and viscous c Phi0 (9.4); the planes differ by EI
        Cv = Cv + (tau * EIz * integrals.Phi2 + c * integrals.Phi0)
        Cw = Cv if (tau == 0.0 or EIy == EIz) else Cw + (tau * EIy * integrals.Phi2 + c * integrals.Phi0)
    w_v, w_w = da**2, da**2 * S**2 + dth**2        # rotational softening, v and w
    Kp = EIz * integrals.Phi2 + G_Fx - col(w_v) * Mb_t + K_s - col(m_i * w_v) * ff
    Kq = EIy * integrals.Phi2 + G_Fx - col(w_w) * Mb_t + K_s - col(m_i * w_w) * ff
    W2 = dth**2 + da**2 * Cs**2                    # the kinematics' Wa^2, whatever E4 says (9.5)
    if Jt:                   # the propeller moment J_t (Wa^2 - wx^2 - wz^2) gL^T gL, and the w-plane's
        Kp = Kp + col(Jt * (W2 - w_v)) * gg
        Kq = Kq + col(Jt * (W2 - w_w)) * gg

    C1 = col(2.0 * da * S) * M
    if formulation.E2:       # the mass's own gyroscopic and Euler coupling
        K1 = col(dda * S + 2.0 * da * dth * Cs) * M + col(2.0 * m_i * da * ds * S) * ff1
        K2 = -col(dda * S) * M - col(2.0 * m_i * da * ds * S) * ff1
    else:                    # printed: without the moving mass's (the tip body's kept, 9.5)
        K1 = col(2.0 * da * dth * Cs + dda * S) * Mb_r
        K2 = -col(dda * S) * M

    euler = 1.0 if formulation.E3 else 2.0       # the factor of alpha'' in the beam's Fp
    Phix = integrals.Phix + rh * integrals.Phi1 if rh else integrals.Phix      # int (r_h + x) phi
    Fp = (vec(rA * (2.0 * da * dth * S - euler * dda * Cs)) * Phix
          + vec(m_i * (2.0 * s_h * da * dth * S - s_h * dda * Cs - 2.0 * ds * da * Cs)) * f)
    Fq = (vec(rA * (da**2 * S * Cs + ddth)) * Phix
          + vec(m_i * (2.0 * ds * dth + s_h * da**2 * S * Cs + s_h * ddth) + m_g * g * Cs) * f)
    if formulation.E5:       # the beam's own weight across the arm
        Fq = Fq + vec(rA * g_b * Cs) * integrals.Phi1
    if not formulation.E1:   # the printed f1^T forcing rows
        Fp = Fp + vec(m_i * s_h * ds * da * Cs) * f1
        Fq = Fq - vec(m_i * s_h * ds * dth) * f1
    if tip:                  # the tip body's Euler and centripetal forcing and its weight, its tilt's moments
        e_v, e_w = 2.0 * da * dth * S - dda * Cs, da**2 * S * Cs + ddth
        rL = rh + basis.L
        Fp = Fp + vec(Mt * e_v * rL) * fL + vec(Jt * e_v) * gL
        Fq = Fq + vec(Mt * (e_w * rL + g * Cs)) * fL + vec(Jt * e_w) * gL
    nt = len(s)
    full = lambda A: np.broadcast_to(A, (nt,) + A.shape[-2:])
    Cv, Cw = (full(Cv), full(Cw)) if Cw is not Cv else (full(Cv),) * 2
    return Blocks(full(M), Cv, full(Kp), full(Kq), full(C1), full(K1), full(K2), Fp, Fq, Cw)


def paired_ops(b, pool=None):
    """The blocks as the integrators' ops (x = [p; q]), in the paper's block form (``pool``:
    where the blocks came from, :class:`~flexarm.timestep.operators.PairedOps`)."""
    return PairedOps(b.M, b.Cv, b.C1, b.Kp, b.K1, b.K2, b.Kq, b.Fp, b.Fq, pool, Cw=b.Cw)
