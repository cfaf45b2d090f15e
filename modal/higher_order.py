"""The terms beyond first order in the deflections, Galerkin form (docs/theory.md 8.3-8.4).

With v = phi p, w = phi q and z = [p; q], the equations of 3.1 gain a generalized force
Q(z, z', z'', t) (n_dof,) on the side of F, ``M z'' + C z' + K z + F + Q = 0``, the sum of
the terms of :data:`~flexarm.arm.system.TERMS`:

* P: the axial force N1 of the first-order Coriolis, Euler and centrifugal accelerations
  acting on the slopes (8.3, ``-rho A H[b] z - m a_m1 Gs z``);
* Y: the rotating frame's Coriolis, Euler and centripetal effects of the foreshortening u
  (8.3, the U, Ut and u_s, Du rows);
* C1: the u''^2 part of the curvature; C2: the 1/sqrt(1 - a) of du under the axial force
  N0; C3: the axial force N2 of the foreshortening's own accelerations (8.4).

Term A (first order, linear) is in :func:`~flexarm.modal.matrices.blocks`, not here. Every
function works for any basis of :mod:`flexarm.modal.basis`: the integrals are Gauss rules
exact to round-off, with the nested integrals of 8.3 reduced to single ones through the
partial Gram matrix G(x) = int_0^x phi'^T phi' (``int_0^L Psi_j F dx = int_0^L phi_j(x)
int_0^x F dxi dx`` for any F). Arrays carry a leading time axis of length nt.

:func:`forces` is the vectorized form (the reference, and what the tests check against the
continuum); the time loop's per-step :func:`stepper` runs the same formulas compiled for one
time, :func:`flexarm.modal.kernels.step_force`.
"""

from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np

from ..arm.errors import ParameterError
from ..arm.system import TERMS
from .basis import _order, _pieces, gauss, partial_gram

PARTS = ("beam", "mass")
#: Bytes of per-time pieces (:func:`kinematics`) that :func:`stepper` keeps at a time.
BLOCK_BYTES = 8e6


@dataclass(frozen=True)
class Tables:
    """The basis integrals of the terms beyond first order, computed once per basis, SI units.

    x, w: a Gauss rule on [0, L] (nq,) exact for products of four basis functions (or their
    derivatives) and their partial integrals; phi, d1, d2: the basis and its first two
    derivatives at x (nq, n; 1, 1/m, 1/m^2); G: ``int_0^x phi'^T phi'`` at x (nq, n, n; 1/m); H: the
    tensor ``H_j = int_0^L Psi_j phi'^T phi' dx``, ``Psi_j(x) = int_x^L phi_j`` (n, n, n; dimensionless);
    ends, order: the pieces of [0, L] (cut at the basis's breakpoints) and the Gauss order on
    each, for the rules on [0, s].
    """

    x: np.ndarray
    w: np.ndarray
    phi: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    G: np.ndarray
    H: np.ndarray
    ends: np.ndarray
    order: int


def tables(basis):
    """The :class:`Tables` of a basis."""
    ends = _pieces(basis, 0.0, basis.L)
    # products of four functions vary like exp(4 k x): the rule of a basis of twice the wavenumber
    order = _order(SimpleNamespace(wavenumber=2.0 * basis.wavenumber), float(np.max(np.diff(ends)))) + 8
    x, w = gauss(ends[:-1], ends[1:], order)
    x, w = x.ravel(), w.ravel()
    phi, d1, d2 = basis.evaluate(x)
    G = partial_gram(basis, x)
    H = np.einsum("q,qj,qkl->jkl", w, phi, G)        # docs/theory.md 8.3: H_j = int Psi_j phi'^T phi'
    return Tables(x, w, phi, d1, d2, G, H, ends, order)


def _rule_to(tab, s):
    """Gauss points and weights on [0, s] for each s (nt,), cut at the basis's breakpoints:
    shapes (nt, K order)."""
    c = np.clip(tab.ends[None, :], 0.0, np.asarray(s, float)[:, None])        # (nt, K + 1)
    x, w = gauss(c[:, :-1].ravel(), c[:, 1:].ravel(), tab.order)
    return x.reshape(len(c), -1), w.reshape(len(c), -1)


def _terms(system, terms, parts):
    terms = tuple(system.terms if terms is None else terms)
    for name in terms:
        if name not in TERMS:
            raise ParameterError("terms", terms, f"a subset of {TERMS}")
    for name in parts:
        if name not in PARTS:
            raise ParameterError("parts", parts, f"a subset of {PARTS}")
    arm = system.case.arm
    if "C1" in terms and arm.EI_y != arm.EI_z:
        raise ParameterError("terms", terms, "without C1 when EI_y != EI_z (the curvature term assumes one "
                             "bending stiffness; otherwise torsion enters)")
    return terms, tuple(parts)


def kinematics(system, kin, terms=None, parts=PARTS):
    """The kinematics-only pieces of :func:`forces` at the nt times of ``kin``: a dict of arrays
    with a leading axis nt (rates 1/s, 1/s^2; point rows of the basis at s; Gs (nt, n, n);
    the rule on [0, s] and the basis's slopes there for C2's mass part)."""
    terms, parts = _terms(system, terms, parts)
    basis = system.basis
    S, Cs = np.sin(kin.theta), np.cos(kin.theta)
    da, dda, dth, ddth = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta
    # docs/theory.md 8: omega and omega' (wx' enters no term)
    k = dict(wx=-da * S, wy=-dth, wz=-da * Cs,
             dwy=-ddth, dwz=-dda * Cs + da * dth * S, Wa2=dth**2 + da**2 * Cs**2, S=S, s=kin.s, ds=kin.ds, dds=kin.dds)
    k = {name: np.asarray(value, float)[:, None] for name, value in k.items()}     # (nt, 1): broadcast on n
    inertia = "mass" in parts and system.moving == "mass"
    if inertia and set(terms) & {"P", "Y", "C3"}:
        k["F"] = np.stack(basis.evaluate(kin.s), axis=1)                     # (nt, 3, n): f, f1, f2
        k["Gs"] = partial_gram(basis, kin.s)
    if "C2" in terms and "mass" in parts:   # once per distinct s: the basis there costs (the mass is often parked)
        s, where = np.unique(kin.s, return_inverse=True)
        xs, ws = _rule_to(system.tables, s)
        d1s = basis.evaluate(xs.ravel())[1].reshape(*xs.shape, -1)
        k["xs"], k["ws"], k["d1s"] = xs[where], ws[where], d1s[where]
    return k


def forces(system, kin, X, V, A, terms=None, parts=PARTS):
    """The generalized force of the terms beyond first order (docs/theory.md 8.3-8.4).

    Parameters
    ----------
    system : ModalSystem
        Its basis, case (arm, beam_weight), ``moving`` and ``axial_inertia`` (chi_A in C2's N0).
    kin : Kinematics
        The prescribed motion at nt times.
    X, V, A : ndarray, shape (nt, n_dof)
        z = [p; q] (m), z' (m/s), z'' (m/s^2) at those times; A enters only through C3.
    terms : sequence of str, optional
        Any subset of :data:`~flexarm.arm.system.TERMS` (default ``system.terms``).
    parts : sequence of {'beam', 'mass'}
        The rho A integrals (and C1's EI), and the point terms of the mass at s; C2's beam part
        is its integral with N0's beam terms, its mass part with N0's [x < s] mass terms.

    Returns
    -------
    ndarray, shape (nt, n_dof)
        Q, on the side of F (``M z'' + C z' + K z + F + Q = 0``), N.
    """
    terms, parts = _terms(system, terms, parts)
    return _forces(system, kinematics(system, kin, terms, parts), np.atleast_2d(X), np.atleast_2d(V),
                   np.atleast_2d(A), terms, parts)


def _forces(system, k, X, V, A, terms, parts):
    """:func:`forces` on the pieces k of :func:`kinematics`.

    The state is stacked as columns Z = [p, q, p', q', p'', q''] (nt, n, 6), so that each
    product with a point row, Gs, H or the rule's slopes is one matmul for all of them.
    """
    arm, tab, n = system.case.arm, system.tables, system.basis.n
    rA, m_i = arm.rho_A, (arm.m if system.moving == "mass" else 0.0)        # m_i: the mass's inertia
    beam, mass = "beam" in parts, "mass" in parts
    Z = np.concatenate([Y.reshape(len(Y), 2, n) for Y in (X, V, A)], axis=1).transpose(0, 2, 1)  # (nt, n, 6)
    z, dz = Z[:, :, :2], Z[:, :, 2:4]                                     # [p, q], [p', q'] (nt, n, 2)
    p, q, dp, dq = Z[:, :, 0], Z[:, :, 1], Z[:, :, 2], Z[:, :, 3]
    wx, wy, wz, dwy, dwz, Wa2 = (k[name] for name in ("wx", "wy", "wz", "dwy", "dwz", "Wa2"))
    Q = np.zeros_like(z)                                                  # [Qp, Qq] (nt, n, 2)
    inertia = mass and "Gs" in k
    if inertia:                         # the mass's point values (8.3): rows f, f1, f2 and Gs on every column
        at = k["F"] @ Z                                                   # (nt, 3, 6): f Z, f1 Z, f2 Z
        vs, ws, v1, w1, v2, w2 = (at[:, r, c:c + 1] for r in range(3) for c in range(2))  # v(s), w(s), ... (nt, 1)
        dv1, dw1 = at[:, 1, 2:3], at[:, 1, 3:4]                           # v_t'(s), w_t'(s)
        GZ = k["Gs"] @ Z                                                  # (nt, n, 6)
        quad = np.swapaxes(Z, 1, 2) @ GZ                                  # (nt, 6, 6): z_c^T Gs z_d
        Gz = GZ[:, :, :2]                                                 # Gs p, Gs q
        us = -0.5 * (quad[:, 0, 0] + quad[:, 1, 1])[:, None]             # u(s), 8.3
        f = k["F"][:, 0, :]
    if beam and ("P" in terms or "Y" in terms):
        HZ = (tab.H.reshape(n * n, n) @ z).reshape(len(Z), n, n, 2)       # (H_j z)_k for z = p, q

    if "P" in terms:     # docs/theory.md 8.3: -rho A H[b] z - m a_m1 Gs z
        if beam:
            b = 2.0 * (wy * dq - wz * dp) + dwy * q - dwz * p + wx * (wy * p + wz * q)
            Q -= rA * np.einsum("tj,tjkc->tkc", b, HZ)
        if inertia:
            Dv, Dw = at[:, 0, 2:3] + k["ds"] * v1, at[:, 0, 3:4] + k["ds"] * w1
            a_m1 = 2.0 * (wy * Dw - wz * Dv) + dwy * ws - dwz * vs + wx * (wy * vs + wz * ws)
            Q -= m_i * a_m1[:, :, None] * Gz

    if "Y" in terms:     # docs/theory.md 8.3: a_y2 = 2 wz u_t + (wz' + wx wy) u, a_z2 = -2 wy u_t + (wx wz - wy') u
        if beam:
            U = -0.5 * np.einsum("tjkc,tkc->tj", HZ, z)                   # int u phi_j
            Ut = -np.einsum("tjkc,tkc->tj", HZ, dz)                       # int u_t phi_j
            Q[:, :, 0] += rA * (2.0 * wz * Ut + (dwz + wx * wy) * U)
            Q[:, :, 1] += rA * (-2.0 * wy * Ut + (wx * wz - dwy) * U)
        if inertia:
            Du = -(quad[:, 2, 0] + quad[:, 3, 1])[:, None] - 0.5 * k["ds"] * (v1**2 + w1**2)
            Q[:, :, 0] += m_i * (2.0 * wz * Du + (dwz + wx * wy) * us) * f
            Q[:, :, 1] += m_i * (-2.0 * wy * Du + (wx * wz - dwy) * us) * f

    if beam and ("C1" in terms or "C2" in terms):
        S1 = tab.d1 @ z                                                   # v', w' at the rule's points (nt, nq, 2)
    if "C1" in terms and beam:   # docs/theory.md 8.4: EI (v'v'' + w'w'')(v'' dv' + v' dv'' + w'' dw' + w' dw'')
        S2 = tab.d2 @ z
        c = arm.EI_z * tab.w[:, None] * np.sum(S1 * S2, axis=2, keepdims=True)
        Q += tab.d1.T @ (c * S2) + tab.d2.T @ (c * S1)

    if "C2" in terms:    # docs/theory.md 8.4: 1/2 int N0 a (v' dv' + w' dw'), N0 = Fx - chi_A [x < s] m s''
        if beam:
            g_b = arm.g if system.case.beam_weight else 0.0
            L, x = arm.L, tab.x
            N0 = rA * (Wa2 * 0.5 * (L * L - x * x) - g_b * k["S"] * (L - x))    # (nt, nq), 3.1's Fx, beam
            c = (0.5 * tab.w * N0)[:, :, None] * np.sum(S1 * S1, axis=2, keepdims=True)
            Q += tab.d1.T @ (c * S1)
        if mass:
            chi = 1.0 if system.axial_inertia else 0.0
            N0 = m_i * (Wa2 * k["s"] - chi * k["dds"]) - arm.m * arm.g * k["S"]  # (nt, 1), the mass's, on [0, s]
            d1s = k["d1s"]
            S1s = d1s @ z                                                 # (nt, nqs, 2)
            c = (0.5 * N0 * k["ws"])[:, :, None] * np.sum(S1s * S1s, axis=2, keepdims=True)
            Q += np.swapaxes(d1s, 1, 2) @ (c * S1s)

    if "C3" in terms:    # docs/theory.md 8.4: int N2 (v' dv' + w' dw'), N2 from a_x2 = u_tt - Wa^2 u
        if beam:
            # N2_beam(x) = rho A int_x^L E dxi with E(xi) = int_0^xi (v' v_tt' + w' w_tt' + v_t'^2 + w_t'^2
            # - Wa^2 a / 2) = sum_kl W_kl G_kl(xi): Q = rho A (int_0^L E G dxi) z
            W = (Z[:, :, :4] @ np.swapaxes(Z[:, :, [4, 5, 2, 3]], 1, 2)
                 - 0.5 * Wa2[..., None] * (z @ np.swapaxes(z, 1, 2)))
            G2 = tab.G.reshape(len(tab.G), -1)
            E = W.reshape(len(W), -1) @ G2.T                              # (nt, nq)
            Q += rA * ((E * tab.w) @ G2).reshape(-1, n, n) @ z
        if inertia:
            u_tt = -(quad[:, 4, 0] + quad[:, 5, 1] + quad[:, 2, 2] + quad[:, 3, 3])[:, None]
            D2u = (u_tt - 2.0 * k["ds"] * (v1 * dv1 + w1 * dw1) - 0.5 * k["dds"] * (v1**2 + w1**2)
                   - k["ds"]**2 * (v1 * v2 + w1 * w2))                      # D^2 u_s, 8.4
            a_m2 = D2u - Wa2 * us
            Q -= m_i * a_m2[:, :, None] * Gz
    return Q.transpose(0, 2, 1).reshape(len(Q), 2 * n)


def _rows(kin, a, b):
    """Times a:b of a Kinematics."""
    return replace(kin, **{name: getattr(kin, name)[a:b] for name in kin.__dataclass_fields__})


def layout(k):
    """The pieces k of :func:`kinematics` (nt times) as the contiguous float arrays that
    :func:`~flexarm.modal.kernels.step_force` takes: the rates (nt, 10) in the order of
    :data:`~flexarm.modal.kernels.RATES`, F (nt, 3, n), Gs (nt, n, n), the rule on [0, s]'s
    weights (nt, nqs) and the basis's slopes there (nt, nqs, n); those of no term empty."""
    from .kernels import RATES

    nt = len(k["s"])
    rates = np.ascontiguousarray(np.concatenate([k[name] for name in RATES], axis=1))
    empty = lambda name, ndim: (np.ascontiguousarray(k[name], dtype=float) if name in k
                                else np.zeros((nt,) + (0,) * (ndim - 1)))
    return rates, empty("F", 3), empty("Gs", 3), empty("ws", 2), empty("d1s", 3)


def switches(system, terms, parts, inertia):
    """The constants (float64) and switches (int64) of :func:`~flexarm.modal.kernels.step_force`,
    in the order of its :data:`~flexarm.modal.kernels.CONSTANTS` and
    :data:`~flexarm.modal.kernels.SWITCHES`; ``inertia``: whether :func:`kinematics` gives the
    mass's point rows (F, Gs)."""
    from .kernels import CONSTANTS, SWITCHES

    arm = system.case.arm
    c = dict(rA=arm.rho_A, m_i=arm.m if system.moving == "mass" else 0.0, m=arm.m, g=arm.g,
             g_b=arm.g if system.case.beam_weight else 0.0, L=arm.L, EI=arm.EI_z,
             chi=1.0 if system.axial_inertia else 0.0)
    on = {name: name in terms for name in TERMS}
    on.update(beam="beam" in parts, mass="mass" in parts, inertia=inertia)
    return np.array([c[name] for name in CONSTANTS], float), np.array([on[name] for name in SWITCHES], np.int64)


def stepper(system, kin, terms=None, parts=PARTS):
    """The per-step force of :func:`forces` over the nt times of ``kin``: ``force(i, x, v, a)
    -> Q (n_dof,)`` at time i for the state x, v, a (n_dof,) each.

    The kinematics-only pieces are computed a block of times at a time (at most
    :data:`BLOCK_BYTES` of them) and laid out by :func:`layout`; each call is one call of the
    compiled :func:`~flexarm.modal.kernels.step_force` (numba: imported, and compiled or loaded
    from its cache, on first use), which does only the state's products.
    """
    from .kernels import step_force

    terms, parts = _terms(system, terms, parts)
    tab, upper = system.tables, np.triu_indices(system.basis.n)
    fixed = tuple(np.ascontiguousarray(t, dtype=float)
                  for t in (tab.H, tab.G[:, upper[0], upper[1]], tab.d1, tab.d2, tab.w, tab.x))
    one = kinematics(system, _rows(kin, 0, 1), terms, parts)
    fixed = fixed + switches(system, terms, parts, "Gs" in one)
    size = max(1, int(BLOCK_BYTES // max(1, sum(v.nbytes for v in one.values()))))
    block = {"start": None}
    flat = lambda y: np.ascontiguousarray(y, dtype=float)

    def force(i, x, v, a):
        start = i - i % size
        if block["start"] != start:
            block["start"] = start
            block["k"] = layout(kinematics(system, _rows(kin, start, start + size), terms, parts))
        return step_force(i - start, *block["k"], *fixed, flat(x), flat(v), flat(a))

    return force


def curvature_stiffness(system, x):
    """The tangent dC1/dz (2n, 2n) of the curvature term C1 (docs/theory.md 8.4) at z = x (2n,):
    C1 = dE/dz with E = EI/2 int (v'v'' + w'w'')^2, so the tangent is EI int (g g^T + kappa
    (phi' phi''^T + phi'' phi'^T) per direction), kappa = v'v'' + w'w'', g_c = phi'' z_c' + phi' z_c''
    the rows of d kappa / dz; C1 is cubic, so the tangent times z is 3 C1(z)."""
    tab, n, EI = system.tables, system.basis.n, system.case.arm.EI_z
    z = np.asarray(x, float).reshape(2, n).T                              # [p, q] (n, 2)
    S1, S2 = tab.d1 @ z, tab.d2 @ z                                       # v', w' and v'', w'' (nq, 2)
    kappa = np.sum(S1 * S2, axis=1)
    g = np.concatenate([tab.d2 * S1[:, c:c + 1] + tab.d1 * S2[:, c:c + 1] for c in range(2)], axis=1)    # (nq, 2n)
    mixed = (tab.d1.T * (tab.w * kappa)) @ tab.d2
    B = (g.T * tab.w) @ g
    B[:n, :n] += mixed + mixed.T
    B[n:, n:] += mixed + mixed.T
    return EI * B
