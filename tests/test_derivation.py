"""The modal matrices are Lagrange's equations of the energies: an independent sympy derivation.

Nothing here transcribes a matrix formula. The equations of motion are derived from the
kinematics and the energies of docs/theory.md sections 1-2 and the consistent formulation of
section 3.1 (with the moving-load variant of 3.4 and the weightless arm of 3.5):

* rotation ``A = A1(alpha) A2(theta)``, body point ``r = (x, v, w)``, global ``R = A r``; the
  velocity is ``d/dt (A r)`` computed by sympy from ``A(alpha(t), theta(t))`` (no hand-written
  angular velocity);
* beam: kinetic energy ``rho A / 2 |dR/dt|^2``, bending ``(EI_z v''^2 + EI_y w''^2) / 2``,
  geometric ``F_x (v'^2 + w'^2) / 2`` with the prescribed axial force (an input, tension
  positive) ``F_x = rho A (Wa2 (L^2 - x^2)/2 - g S (L - x)) + [x < s] m (Wa2 s - g S)``,
  ``Wa2 = theta'^2 + alpha'^2 cos^2(theta)``, gravity ``rho A g (x sin(theta) + w cos(theta))``;
* moving mass at ``r_m = (s(t), v(s(t), t), w(s(t), t))``: kinetic energy
  ``m / 2 |d/dt (A r_m)|^2`` with sympy's chain rule through ``s(t)`` (the total derivative),
  gravity ``m g (s sin(theta) + w(s, t) cos(theta))``;
* assumed modes ``v = phi p``, ``w = phi q`` with a generic two-function polynomial basis
  (clamped: ``phi(0) = phi'(0) = 0``), the x-integrals done exactly by sympy, then
  ``d/dt dL/dp_i' - dL/dp_i = 0`` (L = T - U), and likewise for q_i.

The coefficient of ``p_j''``, ``p_j'``, ``p_j``, ``q_j''``, ``q_j'``, ``q_j`` in equation i, and the
remainder (the forcing), are compared one by one with :func:`modal.matrices.blocks` at random
states and random arm parameters.
"""

import functools
import time

import numpy as np
import pytest
import sympy as sp

from flexarm.arm import Arm, Formulation
from flexarm.arm.motion import Kinematics
from flexarm.modal.basis import integrals
from flexarm.modal.matrices import blocks

# ---------------------------------------------------------------------------------------------
# The basis: phi_i(x) = sum_k COEFFS[i][k] (x/L)^k. Both functions vanish with their slope at
# x = 0 and are deliberately not symmetric in any sense (phi_1 phi_2' != phi_1' phi_2).
# ---------------------------------------------------------------------------------------------
COEFFS = ((0, 0, 1, 0), (0, 0, -2, 3))
N = len(COEFFS)

RTOL = 1e-10   # relative to the largest entry of a block; measured: <= 6e-15 on every block


class PolynomialBasis:
    """The basis ``coeffs`` (default COEFFS: rows of coefficients of (x/L)^k, degree <= 3) as the
    project's basis protocol (numpy, vectorised)."""

    def __init__(self, L, coeffs=COEFFS):
        self.n, self.L = len(coeffs), float(L)
        self.wavenumber = 4.0 / self.L          # degree <= 3: the Gauss rules are then exact
        P = np.polynomial.polynomial
        c = [np.asarray(row, float) for row in coeffs]
        self._c = [c, [P.polyder(r) for r in c], [P.polyder(r, 2) for r in c]]

    def evaluate(self, x):
        xi = np.asarray(x, float).reshape(-1) / self.L
        P = np.polynomial.polynomial
        return tuple(np.stack([P.polyval(xi, r) for r in rows], axis=-1) / self.L**k
                     for k, rows in enumerate(self._c))


# ---------------------------------------------------------------------------------------------
# The derivation (once per session)
# ---------------------------------------------------------------------------------------------
PARAMS = sp.symbols("rhoA EIy EIz m g L", positive=True)
KIN = ("s", "alpha", "theta")
#: Rows of the p- and q-equations: block name -> (unknown family, time-derivative order) of the
#: unknowns whose coefficients it holds; None is the forcing (the terms free of p and q).
P_ROWS = {"M": ("p", 2), "Cv": ("p", 1), "Kp": ("p", 0), "Mpq": ("q", 2), "C1": ("q", 1),
          "K1": ("q", 0), "Fp": None}
Q_ROWS = {"Mq": ("q", 2), "Cw": ("q", 1), "Kq": ("q", 0), "Mqp": ("p", 2), "C2": ("p", 1),
          "K2": ("p", 0), "Fq": None}
#: The pieces of the Lagrangian L = T - U, each integrated over the arm where it lives.
PIECES = ("T_beam", "U_bend", "U_geo_beam_rot", "U_geo_beam_weight", "U_geo_mass_rot",
          "U_geo_mass_weight", "U_grav_beam", "T_mass", "U_grav_mass")


def pieces_for(moving, beam_weight):
    """The Lagrangian's pieces kept by a variant (docs/theory.md 3.4, 3.5)."""
    drop = set()
    if moving == "load":            # the mass's weight without its inertia
        drop |= {"T_mass", "U_geo_mass_rot"}
    if not beam_weight:             # no rho A g term
        drop |= {"U_geo_beam_weight", "U_grav_beam"}
    return tuple(p for p in PIECES if p not in drop)


def _integrate(expr, x, a, b):
    """Exact integral over [a, b] of a polynomial in x (coefficients free of x)."""
    poly = sp.Poly(expr, x)
    prim = poly.integrate().as_expr()
    return sp.expand(prim.subs(x, b) - prim.subs(x, a))


def _pythagoras(expr, *pairs):
    """The normal form of ``expr`` modulo sin^2 + cos^2 = 1 for each (sin, cos) symbol pair:
    every cos^(2k + r) becomes (1 - sin^2)^k cos^r. Unique, so an expression that is
    identically zero (or free of an angle) is exactly so after this."""
    expr = sp.expand(expr)
    for sn, cs in pairs:
        poly = sp.Poly(expr, cs)
        expr = sp.expand(sum(c * (1 - sn**2) ** (k // 2) * cs ** (k % 2)
                             for (k,), c in poly.terms()))
    return expr


@functools.lru_cache(maxsize=None)
def derivation():
    """Lagrange's equations of each piece of the Lagrangian, linear coefficients extracted.

    Returns a dict with ``eqs[piece]``: a list of the 2 N equations (p_0.., then q_0..) as
    expanded sympy expressions in "jet" symbols, the symbol tables, and the timing.
    """
    start = time.perf_counter()
    t = sp.Symbol("t", real=True)
    x = sp.Symbol("x", real=True)
    rhoA, EIy, EIz, m, g, L = PARAMS
    names = list(KIN) + [f"p{i}" for i in range(N)] + [f"q{i}" for i in range(N)]
    fn = {k: sp.Function(k, real=True)(t) for k in names}
    jets = {k: sp.symbols(f"{k}_0 {k}_1 {k}_2", real=True) for k in names}   # value, d/dt, d2/dt2
    Sa, Ca, St, Ct = sp.symbols("Sa Ca St Ct", real=True)
    alpha, theta, s = fn["alpha"], fn["theta"], fn["s"]

    # functions of t -> plain symbols (xreplace matches the largest subtree first)
    to_jet = {}
    for k in names:
        f = fn[k]
        to_jet[f.diff(t, 2)], to_jet[f.diff(t)], to_jet[f] = jets[k][2], jets[k][1], jets[k][0]
    to_jet.update({sp.sin(alpha): Sa, sp.cos(alpha): Ca, sp.sin(theta): St, sp.cos(theta): Ct})
    to_fn = {v: k for k, v in to_jet.items()}
    jet = lambda e: sp.expand(sp.sympify(e).xreplace(to_jet))

    def ddt(e):
        """The total time derivative, by sympy, of an expression in jet symbols."""
        return jet(sp.diff(e.xreplace(to_fn), t))

    xi = x / L
    phi = [sum(sp.Integer(c) * xi**k for k, c in enumerate(row)) for row in COEFFS]
    p = [fn[f"p{i}"] for i in range(N)]
    q = [fn[f"q{i}"] for i in range(N)]
    v = sum(ph * c for ph, c in zip(phi, p))
    w = sum(ph * c for ph, c in zip(phi, q))

    A1 = sp.Matrix([[sp.cos(alpha), sp.sin(alpha), 0], [-sp.sin(alpha), sp.cos(alpha), 0], [0, 0, 1]])
    A2 = sp.Matrix([[sp.cos(theta), 0, -sp.sin(theta)], [0, 1, 0], [sp.sin(theta), 0, sp.cos(theta)]])
    A = A1 * A2

    # beam: velocity d/dt (A r) by sympy
    R_dot = (A * sp.Matrix([x, v, w])).diff(t)
    # the mass: r_m = (s(t), v(s(t), t), w(s(t), t)), total derivative through s(t) by sympy
    Rm_dot = (A * sp.Matrix([s, v.subs(x, s), w.subs(x, s)])).diff(t)

    s0 = jets["s"][0]
    Wa2 = jets["theta"][1] ** 2 + jets["alpha"][1] ** 2 * Ct**2     # input: centripetal factor
    vx2 = jet(sp.diff(v, x) ** 2 + sp.diff(w, x) ** 2)              # v'^2 + w'^2
    densities = {     # (density in x, upper limit of the x-integral) or (point term, None)
        "T_beam": (rhoA / 2 * R_dot.dot(R_dot), L),
        "U_bend": ((EIz * sp.diff(v, x, 2) ** 2 + EIy * sp.diff(w, x, 2) ** 2) / 2, L),
        "U_geo_beam_rot": (rhoA * Wa2 * (L**2 - x**2) / 2 * vx2 / 2, L),
        "U_geo_beam_weight": (-rhoA * g * St * (L - x) * vx2 / 2, L),
        "U_geo_mass_rot": (m * Wa2 * s0 * vx2 / 2, s0),              # [x < s]
        "U_geo_mass_weight": (-m * g * St * vx2 / 2, s0),            # [x < s]
        "U_grav_beam": (rhoA * g * (A[2, :] * sp.Matrix([x, v, w]))[0], L),
        "T_mass": (m / 2 * Rm_dot.dot(Rm_dot), None),
        "U_grav_mass": (m * g * (A[2, :] * sp.Matrix([s, v.subs(x, s), w.subs(x, s)]))[0], None),
    }
    lagrangian = {}
    for name, (dens, upper) in densities.items():
        e = jet(dens)
        e = e if upper is None else _integrate(e, x, 0, upper)
        lagrangian[name] = e if name.startswith("T") else -e

    coords = [jets[f"p{i}"] for i in range(N)] + [jets[f"q{i}"] for i in range(N)]
    eqs = {name: [_pythagoras(ddt(sp.diff(Lg, c[1])) - sp.diff(Lg, c[0]), (Sa, Ca), (St, Ct))
                  for c in coords]
           for name, Lg in lagrangian.items()}
    return {"eqs": eqs, "jets": jets, "trig": (Sa, Ca, St, Ct),
            "seconds": time.perf_counter() - start}


def _unknowns(d, family, order):
    return [d["jets"][f"{family}{j}"][order] for j in range(N)]


@functools.lru_cache(maxsize=None)
def derived_blocks(pieces):
    """Lambdified coefficient blocks of the equations of the Lagrangian made of ``pieces``.

    Returns (function of (arm, kinematics) -> {block: array}, linearity remainders,
    {block: sympy Matrix}).
    """
    d = derivation()
    eqs = [sp.expand(sum(d["eqs"][name][k] for name in pieces)) for k in range(2 * N)]
    unknowns = [u for fam in "pq" for order in range(3) for u in _unknowns(d, fam, order)]
    zero = {u: 0 for u in unknowns}
    out, remainders = {}, []
    for rows, eq_slice in ((P_ROWS, eqs[:N]), (Q_ROWS, eqs[N:])):
        for block, spec in rows.items():
            if spec is None:
                out[block] = sp.Matrix([e.xreplace(zero) for e in eq_slice])
            else:
                u = _unknowns(d, *spec)
                out[block] = sp.Matrix([[sp.diff(e, uj) for uj in u] for e in eq_slice])
    for k, e in enumerate(eqs):        # an equation must be exactly: linear part + forcing
        rows = P_ROWS if k < N else Q_ROWS
        linear = sum(out[b][k % N, j] * u_j for b, spec in rows.items() if spec is not None
                     for j, u_j in enumerate(_unknowns(d, *spec)))
        force = out["Fp" if k < N else "Fq"][k % N]
        remainders.append(sp.expand(e - linear - force))
    Sa, Ca, St, Ct = d["trig"]
    args = list(PARAMS) + [d["jets"][k][o] for k in KIN for o in (0, 1, 2)] + [Sa, Ca, St, Ct]
    names = list(out)
    f = sp.lambdify(args, [out[b] for b in names], "numpy")

    def evaluate(arm, kin):
        """The derived blocks at the states of ``kin``: {name: (nt, n, n) or (nt, n)}."""
        par = (arm.rho_A, arm.EI_y, arm.EI_z, arm.m, arm.g, arm.L)
        res = {b: [] for b in names}
        for i in range(len(kin.s)):
            st = [getattr(kin, a)[i] for a in ("s", "ds", "dds", "alpha", "dalpha", "ddalpha",
                                                "theta", "dtheta", "ddtheta")]
            vals = f(*par, *st, np.sin(kin.alpha[i]), np.cos(kin.alpha[i]),
                     np.sin(kin.theta[i]), np.cos(kin.theta[i]))
            for b, val in zip(names, vals):
                val = np.asarray(val, float)
                res[b].append(val[:, 0] if b in ("Fp", "Fq") else val)
        return {b: np.array(v) for b, v in res.items()}

    return evaluate, remainders, out


# ---------------------------------------------------------------------------------------------
# Random states and arms
# ---------------------------------------------------------------------------------------------
def random_arm(seed):
    """Seed None: the paper's steel arm with I_y != I_z; otherwise O(1) values, all different."""
    if seed is None:
        return Arm(E=209e9, rho=7800.0, A=4e-4, I_y=1.33e-8, I_z=2.07e-8, L=2.0, m=1.0, g=9.81)
    r = np.random.default_rng(seed)
    E, rho, A, I_y, I_z, L, m, g = r.uniform(0.5, 3.0, 8)
    return Arm(E=E, rho=rho, A=A, I_y=I_y, I_z=I_z, L=L, m=m, g=g)


def random_kinematics(seed, L, nt=4):
    r = np.random.default_rng(1000 + (seed or 0))
    u = lambda lo, hi: r.uniform(lo, hi, nt)
    return Kinematics(s=u(0.1 * L, 0.9 * L), ds=u(-2, 2), dds=u(-3, 3),
                      alpha=u(-np.pi, np.pi), dalpha=u(-2, 2), ddalpha=u(-3, 3),
                      theta=u(-np.pi / 2, np.pi / 2), dtheta=u(-2, 2), ddtheta=u(-3, 3))


def project_blocks(arm, kin, formulation="consistent", moving="mass", beam_weight=True):
    basis = PolynomialBasis(arm.L)
    b = blocks(basis, integrals(basis), arm, kin, Formulation.parse(formulation),
               moving=moving, beam_weight=beam_weight)
    z = np.zeros_like(b.M)
    # the derived blocks by name; Cw = Cv, one M for both equations, no cross inertia
    return {"M": b.M, "Cv": b.Cv, "Kp": b.Kp, "Mpq": z, "C1": b.C1, "K1": b.K1, "Fp": b.Fp,
            "Mq": b.M, "Cw": b.Cv, "Kq": b.Kq, "Mqp": z, "C2": -b.C1, "K2": b.K2, "Fq": b.Fq}


def block_errors(derived, project):
    """max |derived - project| / max(|derived|, |project|) per block, per state; 0 if both are 0."""
    out = {}
    for name, e in derived.items():
        a = project[name]
        axes = tuple(range(1, e.ndim))
        scale = np.maximum(np.abs(e).max(axis=axes), np.abs(a).max(axis=axes))
        diff = np.abs(e - a).max(axis=axes)
        out[name] = float(np.max(np.where(scale > 0, diff / np.where(scale > 0, scale, 1), 0.0)))
    return out


VARIANTS = [("mass", True), ("load", True), ("mass", False), ("load", False)]
ARMS = [None, 1, 2, 3]


# ---------------------------------------------------------------------------------------------
# Tests
# ---------------------------------------------------------------------------------------------
def test_the_numpy_basis_is_the_sympy_basis():
    """The two sides use the same functions: values and x-derivatives agree, and the clamp holds."""
    L = 1.7
    x = sp.Symbol("x")
    phi = [sum(sp.Integer(c) * (x / L) ** k for k, c in enumerate(row)) for row in COEFFS]
    pts = np.array([0.0, 0.13, 0.71, 1.2, L])
    got = PolynomialBasis(L).evaluate(pts)
    for k in range(3):
        want = np.array([[float(sp.diff(f, x, k).subs(x, xp)) for f in phi] for xp in pts])
        assert np.allclose(got[k], want, rtol=1e-14, atol=1e-14)
    assert np.all(got[0][0] == 0) and np.all(got[1][0] == 0)


def test_the_derivation_is_fast_and_exactly_linear():
    """Each Lagrange equation is exactly (linear in p, q and their rates) + forcing: no higher
    order term exists (the energies are quadratic in the deflections) and the extraction loses
    nothing."""
    for variant in VARIANTS:
        _, remainders, _ = derived_blocks(pieces_for(*variant))
        assert all(r == 0 for r in remainders), variant


@pytest.mark.parametrize("seed", ARMS, ids=lambda s: "steel" if s is None else f"arm{s}")
@pytest.mark.parametrize("moving,beam_weight", VARIANTS, ids=lambda v: str(v))
def test_blocks_are_the_lagrange_equations(seed, moving, beam_weight):
    """Every coefficient block and the forcing of blocks(...) (consistent) equals the derived one."""
    arm = random_arm(seed)
    kin = random_kinematics(seed, arm.L)
    evaluate, _, _ = derived_blocks(pieces_for(moving, beam_weight))
    derived = evaluate(arm, kin)
    errors = block_errors(derived, project_blocks(arm, kin, moving=moving, beam_weight=beam_weight))
    bad = {k: v for k, v in errors.items() if not v <= RTOL}
    assert not bad, f"blocks disagreeing with the derivation (relative error): {bad}"


def test_the_extraction_tells_phi_i_dphi_j_from_dphi_i_phi_j():
    """At s' != 0 the derived Cv is far from symmetric, so a transposed Cv (or a swapped
    phi_i phi_j' / phi_i' phi_j anywhere) is caught by the comparison."""
    arm = random_arm(1)
    kin = random_kinematics(1, arm.L)
    assert np.all(np.abs(kin.ds) > 1e-3)
    evaluate, _, _ = derived_blocks(pieces_for("mass", True))
    d = evaluate(arm, kin)
    Cv = d["Cv"]
    asym = np.abs(Cv - np.swapaxes(Cv, 1, 2)).max(axis=(1, 2)) / np.abs(Cv).max(axis=(1, 2))
    assert np.all(asym > 0.05)
    proj = project_blocks(arm, kin)
    transposed = {k: (np.swapaxes(v, 1, 2) if k in ("Cv", "Kp") else v) for k, v in proj.items()}
    errors = block_errors(d, transposed)
    assert errors["Cv"] > 1e-3 and errors["Kp"] > 1e-6


def test_the_azimuth_drops_out_of_the_derived_equations():
    """Gravity is along Z, so the equations cannot depend on alpha itself: a check of the
    derivation. After sin^2 + cos^2 = 1 no block contains sin(alpha) or cos(alpha), and the
    evaluated blocks do not change with alpha."""
    Sa, Ca, _, _ = derivation()["trig"]
    for variant in VARIANTS:
        _, _, sym = derived_blocks(pieces_for(*variant))
        for name, mat in sym.items():
            assert not (mat.free_symbols & {Sa, Ca}), (variant, name)
    arm = random_arm(2)
    kin = random_kinematics(2, arm.L)
    evaluate, _, _ = derived_blocks(pieces_for("mass", True))
    a = evaluate(arm, kin)
    b = evaluate(arm, kin.replace(alpha=kin.alpha + 1.234))
    errors = block_errors(a, b)
    assert max(errors.values()) < 1e-12, errors


@pytest.mark.parametrize("spec,blocks_hit", [
    ("consistent-E1", {"Cv", "Kp", "Kq"}),
    ("consistent-E2", {"K1", "K2"}),
    ("consistent-E3", {"Fp"}),
    ("consistent-E4", {"Kp", "Kq"}),
    ("consistent-E5", {"Fq"}),
    ("paper", {"Cv", "Kp", "Kq", "K1", "K2", "Fp", "Fq"}),
])
def test_the_comparison_detects_each_printed_erratum(spec, blocks_hit):
    """The comparison has the power to fail: flipping any one erratum switch of section 3.3 back
    to the printed form makes the blocks it touches disagree with the derivation."""
    arm = random_arm(3)
    kin = random_kinematics(3, arm.L)
    evaluate, _, _ = derived_blocks(pieces_for("mass", True))
    errors = block_errors(evaluate(arm, kin), project_blocks(arm, kin, formulation=spec))
    failing = {k for k, v in errors.items() if v > 1e-6}
    assert blocks_hit <= failing, (spec, errors)
