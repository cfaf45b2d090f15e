"""The coefficient matrices of paper Eqs. 23-24 in the paper's own notation, both formulations.

    M p'' + Cv p' + Kp p + C1 q' + K1 q + Fp = 0
    M q'' + Cw q' + Kq q + C2 p' + K2 p + Fq = 0        (Cw = Cv, C2 = -C1)

Point rows at the mass: f = phi(s), f1 = phi'(s), f2 = phi''(s); ``outer(a, b)`` is the
paper's [a]^T[b], entry (i, j) = a_i b_j. Each switch of the formulation (E1..E5; E6
acts in time, not here) selects the printed or the consistent form of its terms,
docs/theory.md sections 3-4. Every array carries a leading time axis of length nt.
"""

from dataclasses import dataclass

import numpy as np

from ..timestep.operators import PairedOps
from .basis import partial_gram


@dataclass(frozen=True)
class Blocks:
    """The matrices of Eqs. 23-24 at nt times: (nt, n, n) each, Fp and Fq (nt, n); C2 = -C1."""

    M: np.ndarray
    Cv: np.ndarray
    Kp: np.ndarray
    Kq: np.ndarray
    C1: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    Fp: np.ndarray
    Fq: np.ndarray


def outer(a, b):
    """[a]^T[b] for each time: a, b (nt, n) -> (nt, n, n)."""
    return a[:, :, None] * b[:, None, :]


def blocks(basis, integrals, arm, kin, formulation, moving="mass", beam_weight=True, axial_inertia=False,
           at_mass=None):
    """The :class:`Blocks` for kinematics ``kin`` (arrays (nt,)).

    basis, integrals: a basis and its :func:`~flexarm.modal.basis.integrals`; arm: the Arm;
    formulation: a :class:`flexarm.arm.Formulation`; moving: "mass", or "load" (the mass's
    weight without its inertia, docs/theory.md 3.4); beam_weight: False drops every rho A g
    term (3.5); axial_inertia: term A (8.2), the mass's axial inertia m s'' compresses [0, s];
    at_mass: ``basis.evaluate(kin.s)`` if already evaluated.
    """
    col = lambda a: np.asarray(a, float)[:, None, None]          # (nt,) -> (nt, 1, 1)
    vec = lambda a: np.asarray(a, float)[:, None]                 # (nt,) -> (nt, 1)
    s, ds, dds = kin.s, kin.ds, kin.dds
    da, dda, dth, ddth = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta      # alpha', alpha'', theta', theta''
    S, Cs = np.sin(kin.theta), np.cos(kin.theta)
    rA, g, EIy, EIz = arm.rho_A, arm.g, arm.EI_y, arm.EI_z
    m_i = arm.m if moving == "mass" else 0.0      # the mass's inertia
    m_g = arm.m                                   # the mass's weight (kept by a moving load)
    g_b = g if beam_weight else 0.0               # the beam's weight

    f, f1, f2 = basis.evaluate(s) if at_mass is None else at_mass
    ff, ff1 = outer(f, f), outer(f, f1)
    Mb = rA * integrals.Phi0
    Mm = m_i * ff
    M = Mb + Mm

    # Axial force, tension positive (Eq. 9; E4 picks its centripetal factor)
    Wa2 = dth**2 + da**2 * (Cs**2 if formulation.E4 else 1.0)
    G_Fx = (col(rA * Wa2) * integrals.G2 - col(rA * g_b * S) * integrals.G1
            + col(m_i * Wa2 * s - m_g * g * S - (m_i * dds if axial_inertia else 0.0)) * partial_gram(basis, s))

    if formulation.E1:       # d/dt phi(s(t)) = s' phi'(s): Coriolis and centripetal terms of a moving mass
        Cv = col(2.0 * m_i * ds) * ff1
        K_s = m_i * (col(dds) * ff1 + col(ds**2) * outer(f, f2))
    else:                    # as printed: phi(s) differentiated as if s were constant
        Cv = col(m_i * ds) * (outer(f1, f) - ff1)
        K_s = m_i * (col(dds) * ff1 - col(ds**2) * outer(f1, f1))
    w_v, w_w = da**2, da**2 * S**2 + dth**2        # rotational softening, v and w
    Kp = EIz * integrals.Phi2 + G_Fx - col(w_v) * Mb + K_s - col(m_i * w_v) * ff
    Kq = EIy * integrals.Phi2 + G_Fx - col(w_w) * Mb + K_s - col(m_i * w_w) * ff

    C1 = col(2.0 * da * S) * M
    if formulation.E2:       # the mass's own gyroscopic and Euler coupling
        K1 = col(dda * S + 2.0 * da * dth * Cs) * M + col(2.0 * m_i * da * ds * S) * ff1
        K2 = -col(dda * S) * M - col(2.0 * m_i * da * ds * S) * ff1
    else:
        K1 = col(2.0 * da * dth * Cs + dda * S) * Mb
        K2 = -col(dda * S) * M

    euler = 1.0 if formulation.E3 else 2.0       # the factor of alpha'' in the beam's Fp
    Fp = (vec(rA * (2.0 * da * dth * S - euler * dda * Cs)) * integrals.Phix
          + vec(m_i * (2.0 * s * da * dth * S - s * dda * Cs - 2.0 * ds * da * Cs)) * f)
    Fq = (vec(rA * (da**2 * S * Cs + ddth)) * integrals.Phix
          + vec(m_i * (2.0 * ds * dth + s * da**2 * S * Cs + s * ddth) + m_g * g * Cs) * f)
    if formulation.E5:       # the beam's own weight across the arm
        Fq = Fq + vec(rA * g_b * Cs) * integrals.Phi1
    if not formulation.E1:   # the printed f1^T forcing rows
        Fp = Fp + vec(m_i * s * ds * da * Cs) * f1
        Fq = Fq - vec(m_i * s * ds * dth) * f1
    nt = len(s)
    full = lambda A: np.broadcast_to(A, (nt,) + A.shape[-2:])
    return Blocks(full(M), full(Cv), full(Kp), full(Kq), full(C1), full(K1), full(K2), Fp, Fq)


def paired_ops(b, pool=None):
    """The blocks as the integrators' ops (x = [p; q]), in the paper's block form (``pool``:
    where the blocks came from, :class:`~flexarm.timestep.operators.PairedOps`)."""
    return PairedOps(b.M, b.Cv, b.C1, b.Kp, b.K1, b.K2, b.Kq, b.Fp, b.Fq, pool)
