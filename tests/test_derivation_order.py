"""The terms beyond first order are Lagrange's equations of the exact kinematics: an independent
sympy derivation (docs/theory.md 8.6, check 2).

The derivation transcribes no formula of sections 8.2-8.4 (a separate section types THEORY's
formulas from the text, to check the spec itself). The Lagrangian is that of the exact
kinematics of 8.1 and the rotation of section 1, expanded in the deflections:

* arm point at arc length x: ``r = (x + u, v, w)`` in the turning frame, with the foreshortening
  of the inextensible beam ``u = int_0^x (sqrt(1 - a) - 1) dxi``, ``a = v'^2 + w'^2`` (the root
  series by sympy, to a^2: u to fourth order in the deflections);
* mass tied to the material point at ``s(t)``: ``r_m = r(s(t), t)``; every rate, of the beam and
  of the mass, is the total time derivative of the jet variables (for the mass it goes through
  s(t): the rheonomic constraint);
* kinetic energy ``|d/dt (A r)|^2 / 2 = |r_t + W r|^2 / 2`` with ``W = A^T dA/dt`` computed by
  sympy from ``A = A1(alpha(t)) A2(theta(t))`` (no hand-written angular velocity; ``A^T A = 1``
  and W skew are asserted);
* gravity ``g (third row of A) . r`` per unit mass, for the beam and the mass;
* bending ``1/2 int (EI_z v''^2 + EI_y w''^2 + EI u''^2)``: the curvature of the inextensible
  beam is ``|r''|``, and ``u'' = (sqrt(1 - a))'`` to leading order (the last term is quartic;
  it assumes EI_y = EI_z = EI, as order 3 does);
* no prescribed axial force: the tension is what the inextensibility constraint produces
  through u (the rigid-body terms in ``x u`` are the geometric stiffness of 3.1).

With ``v = phi p``, ``w = phi q``, ``phi = (xi^2, xi^3)``, ``xi = x/L``, the x-integrals (and the
running integrals u, u_t, which are polynomials) are exact; the Lagrangian is kept to quartic
order, graded by the order in (p, q), and ``d/dt dL/dz_i' - dL/dz_i`` is taken grade by grade:
an equation of order k comes from the Lagrangian of order k + 1.

The terms of section 8 are then told apart without reading their formulas:

* inside u the coordinates are a copy (``p~``, ``q~``), set equal to (p, q) after
  differentiation. Lagrange's identity holds coordinate by coordinate, so the Euler-Lagrange
  expression of (p, q) with p~ fixed is the virtual work of the transverse accelerations
  (``a_y dv + a_z dw``) and that of p~ the virtual work of the axial ones (``a_x du``). At
  order 2 the axial part is P and the transverse part Y; at order 3 the transverse part is
  zero (asserted: "no transverse acceleration term is of third order", 8.4);
* the quartic part of u (``-1/8 int a^2``) carries a tag: linear in it is C2 (the ``1/sqrt(1 - a)``
  of du), the rest of the axial part at order 3 is C3 (the tension of the foreshortening's
  own accelerations); the quartic bending is C1;
* beam (T and gravity of the beam, bending) and mass (T and gravity of the mass) are apart.

Order 0 + 1 is compared, coefficient block by coefficient block, with
``modal.matrices.blocks(axial_inertia=True)`` (3.1 + A); orders 2 and 3 with
``modal.higher_order.forces`` term by term and part by part, and the whole residual
``M z'' + C z' + K z + F + Q`` with that of the exact equations, at random states. Order 3
contains z'' (C3's small mass matrix): both sides are evaluated with the same z''. Each
comparison is also shown to fail when a term is dropped.
"""

import functools
import time

import numpy as np
import pytest
import sympy as sp
from sympy import QQ
from sympy.polys.rings import ring

from flexarm.arm import Arm, Formulation
from flexarm.arm.motion import Kinematics
from flexarm.arm.terms import TERMS, terms_of
from flexarm.modal import higher_order
from flexarm.modal.basis import integrals
from flexarm.modal.matrices import blocks

from test_derivation import P_ROWS, Q_ROWS, PolynomialBasis, block_errors, random_arm, random_kinematics

# ---------------------------------------------------------------------------------------------
# Tolerances, in one place. Each mismatch is relative to the largest entry of what is compared
# (max|Q| of the order's terms for Q and for the residuals). Measured on the states below; margins
# as stated. Every comparison is also shown to fail (by more than DETECT) when a term is dropped.
# ---------------------------------------------------------------------------------------------
#: order 0 + 1 blocks (derived vs blocks(axial_inertia=True)); measured <= 6.7e-15: margin 150x
TOL_ORDER1 = 1e-12
#: each term (P, Y / C1, C2, C3) and part (beam, mass), derived vs forces(...), rel. to max|Q| of
#: the order; measured <= 1.5e-14 (order 2), <= 8.2e-15 (order 3), and THEORY 8.3-8.4 as
#: printed <= 2.6e-15: margin 65x
TOL_TERMS = 1e-12
#: the whole residual M z'' + C z' + K z + F + Q against the exact equations, rel. to max|Q|:
#: THEORY 8.6's figures. Round-off of the first-order part bounds it: measured <= 2.5e-11 on the
#: steel arm (order 2, where |Q| ~ 1e-4 |F + K z|; margin 4x), <= 1.5e-12 on the O(1) arms, and
#: <= 1.0e-12 at order 3 (margin 200x)
TOL_RESIDUAL2, TOL_RESIDUAL3 = 1e-10, 2e-10
#: THEORY 8.6 check 3's table, printed to 7 digits (rounding <= 5e-7); measured 3.9e-7
TOL_TABLE = 1e-6
#: a dropped or wrong term must miss by more than this; measured misses >= 0.13 of max|Q|
#: (order 2: the mass part), >= 0.25 (order 3: C3's z'' part), >= 0.11 (A in Kp, Kq)
DETECT = 1e-3

# ---------------------------------------------------------------------------------------------
# The basis: phi = (xi^2, xi^3), xi = x/L (THEORY 8.6, checks 2 and 3)
# ---------------------------------------------------------------------------------------------
COEFFS = ((0, 0, 1, 0), (0, 0, 0, 1))
N = len(COEFFS)
K = 4                  # the Lagrangian is kept to quartic order in the deflections


# ---------------------------------------------------------------------------------------------
# The derivation (once per session; a polynomial ring, so it takes well under a second)
# ---------------------------------------------------------------------------------------------
PARAMS = sp.symbols("rhoA EIy EIz m g L", positive=True)
KIN = ("s", "alpha", "theta")
COORDS = tuple(f"{f}{i}" for f in "pq" for i in range(N))      # equation rows: p_0.., q_0..
PIECES = ("T_beam", "U_grav_beam", "U_bend2", "U_bend4", "T_mass", "U_grav_mass")
PART_OF = {"T_beam": "beam", "U_grav_beam": "beam", "U_bend2": "beam", "U_bend4": "beam",
           "T_mass": "mass", "U_grav_mass": "mass"}


def pieces_for(moving="mass", beam_weight=True):
    """The Lagrangian's pieces kept by a variant (docs/theory.md 3.4, 3.5)."""
    drop = ({"T_mass"} if moving == "load" else set()) | (set() if beam_weight else {"U_grav_beam"})
    return tuple(p for p in PIECES if p not in drop)


@functools.cache
def derivation():
    """Lagrange's equations of each piece of the exact Lagrangian, grade by grade.

    Returns a dict with ``eqs[piece][(part, tag, k)]``: the 2N equations (ring elements) of
    order k in the deflections; part "transverse" (variation of v, w) or "axial" (variation of
    u through p~, q~); tag: the power of the tag on u's quartic part (0 or 1). Also the ring,
    the jet symbols, and the timing.
    """
    start = time.perf_counter()
    t = sp.Symbol("t", real=True)
    rhoA, EIy, EIz, m, g, L = PARAMS
    xs, Linv, tag = sp.symbols("x Linv tag", real=True)
    tilde = tuple(c + "t" for c in COORDS)             # the same coordinates, inside u
    names = KIN + COORDS + tilde
    fn = {k: sp.Function(k, real=True)(t) for k in names}
    jets = {k: sp.symbols(f"{k}_0 {k}_1 {k}_2", real=True) for k in names}   # value, d/dt, d2/dt2
    trig = sp.symbols("Sa Ca St Ct", real=True)
    Sa, Ca, St, Ct = trig
    alpha, theta = fn["alpha"], fn["theta"]
    to_jet = {}
    for k in names:
        f = fn[k]
        to_jet[f.diff(t, 2)], to_jet[f.diff(t)], to_jet[f] = jets[k]
    trig_fn = {Sa: sp.sin(alpha), Ca: sp.cos(alpha), St: sp.sin(theta), Ct: sp.cos(theta)}
    to_jet.update({f: T for T, f in trig_fn.items()})

    gens = [xs, L, Linv, rhoA, EIy, EIz, m, g, tag, *trig] + [j for k in names for j in jets[k]]
    R, *_ = ring(gens, QQ)
    ix = {s: i for i, s in enumerate(gens)}
    P = lambda e: R.from_expr(sp.expand(sp.sympify(e).xreplace(to_jet)))    # sympy (in t) -> ring
    X, RL, RLinv = R(xs), R(L), R(Linv)

    def monomial_map(p, f):
        out = R.zero
        for mon, c in p.terms():
            out += f(list(mon), c)
        return out

    def pythagoras(p):
        """The normal form modulo sin^2 + cos^2 = 1 (cos^(2k + r) -> (1 - sin^2)^k cos^r), both
        angles: unique, so an expression identically zero (or free of an angle) is so after it."""
        for sn, cs in ((Sa, Ca), (St, Ct)):
            i, one_minus = ix[cs], 1 - R(sn) ** 2

            def f(mon, c, i=i, one_minus=one_minus):
                k, mon[i] = mon[i], mon[i] % 2
                return R({tuple(mon): c}) * one_minus ** (k // 2)
            p = monomial_map(p, f)
        return p

    def cancel_L(p):
        """L * Linv = 1 (Linv stands for 1/L: xi = x Linv)."""
        i, j = ix[L], ix[Linv]

        def f(mon, c):
            k = min(mon[i], mon[j])
            mon[i] -= k
            mon[j] -= k
            return R({tuple(mon): c})
        return monomial_map(p, f)

    def integrate(p, lo, hi):
        """Exact int_lo^hi p dx of a polynomial in x; lo, hi: ring elements (hi may be x)."""
        i = ix[xs]

        def prim(mon, c):
            mon[i] += 1
            return R({tuple(mon): c / mon[i]})
        F = monomial_map(p, prim)
        return cancel_L((F if hi == X else F.compose(X, hi)) - F.compose(X, lo))

    # d/dt: each jet to the next one; sin and cos by sympy's own derivative
    dtrig = {R(T): P(sp.diff(f, t)) for T, f in trig_fn.items()}
    steps = [(R(jets[k][o]), R(jets[k][o + 1])) for k in names for o in (0, 1)]
    tops = [R(jets[k][2]) for k in names]

    def ddt(p):
        assert all(p.diff(a) == 0 for a in tops), "a second derivative inside d/dt"
        out = R.zero
        for a, b in steps + list(dtrig.items()):
            d = p.diff(a)
            if d:
                out += d * b
        return out

    # section 1: A = A1(alpha) A2(theta); W = A^T dA/dt by sympy
    A1 = sp.Matrix([[sp.cos(alpha), sp.sin(alpha), 0], [-sp.sin(alpha), sp.cos(alpha), 0], [0, 0, 1]])
    A2 = sp.Matrix([[sp.cos(theta), 0, -sp.sin(theta)], [0, 1, 0], [sp.sin(theta), 0, sp.cos(theta)]])
    A = A1 * A2
    assert all(pythagoras(P(e)) == P(d) for e, d in zip(A.T * A, sp.eye(3))), "A is a rotation"
    W = [[pythagoras(P(e)) for e in row] for row in (A.T * A.diff(t)).tolist()]
    assert all(W[i][j] + W[j][i] == 0 for i in range(3) for j in range(3)), "A^T A' is skew"
    up = [pythagoras(P(e)) for e in A[2, :]]               # global Z in body components

    # graded quantities: lists of K + 1 ring elements, entry k of order k in the deflections
    def graded(**by_order):
        out = [R.zero] * (K + 1)
        for k, e in by_order.items():
            out[int(k[1:])] = e
        return out
    gadd = lambda *a: [sum((c[k] for c in a), R.zero) for k in range(K + 1)]
    gmul = lambda a, b: [sum((a[i] * b[k - i] for i in range(k + 1)), R.zero) for k in range(K + 1)]
    gscale = lambda c, a: [c * e for e in a]

    xi = X * RLinv
    phi = [sum((QQ(c) * xi**k for k, c in enumerate(row)), R.zero) for row in COEFFS]
    dx = lambda p: cancel_L(p.diff(X))
    field = lambda fam, suffix="": sum((ph * R(jets[f"{fam}{i}{suffix}"][0]) for i, ph in enumerate(phi)), R.zero)
    v, w, v_u, w_u = field("p"), field("q"), field("p", "t"), field("q", "t")

    # 8.1: u' = sqrt(1 - a) - 1, its series by sympy
    y = sp.Symbol("y")
    series = sp.series(sp.sqrt(1 - y) - 1, y, 0, 3).removeO()
    c1, c2 = (QQ.from_sympy(series.coeff(y, k)) for k in (1, 2))
    a_u = dx(v_u) ** 2 + dx(w_u) ** 2
    u2 = integrate(c1 * a_u, R.zero, X)
    u4 = R(tag) * integrate(c2 * a_u**2, R.zero, X)
    r = [graded(g0=X, g2=u2, g4=u4), graded(g1=v), graded(g1=w)]

    def kinetic(r):
        """|r_t + W r|^2 / 2, the rates by d/dt of the jets."""
        vel = [gadd([ddt(e) for e in r[i]], *[gscale(W[i][j], r[j]) for j in range(3) if W[i][j]])
               for i in range(3)]
        return gscale(QQ(1, 2), gadd(*[gmul(c, c) for c in vel]))

    height = lambda r: gadd(*[gscale(up[j], r[j]) for j in range(3) if up[j]])
    over_arm = lambda dens: [integrate(e, R.zero, RL) for e in dens]
    s0 = R(jets["s"][0])
    r_m = [[cancel_L(e.compose(X, s0)) for e in c] for c in r]          # r(s(t), t)

    curvature_u = dx(c1 * (dx(v) ** 2 + dx(w) ** 2))                     # u'' to leading order
    bend2 = (R(EIz) * dx(dx(v)) ** 2 + R(EIy) * dx(dx(w)) ** 2) * QQ(1, 2)
    lagrangian = {                                                        # L = T - U
        "T_beam": gscale(R(rhoA), over_arm(kinetic(r))),
        "U_grav_beam": gscale(-R(rhoA * g), over_arm(height(r))),
        "U_bend2": graded(g2=-integrate(bend2, R.zero, RL)),
        "U_bend4": graded(g4=-integrate(R(EIy) * curvature_u**2 * QQ(1, 2), R.zero, RL)),
        "T_mass": gscale(R(m), kinetic(r_m)),
        "U_grav_mass": gscale(-R(m * g), height(r_m)),
    }
    untilde = [(R(jets[c + "t"][o]), R(jets[c][o])) for c in COORDS for o in range(3)]
    i_tag = ix[tag]
    eqs = {}
    for name, lag in lagrangian.items():
        eqs[name] = {}
        for k in range(1, K + 1):
            for part, family in (("transverse", COORDS), ("axial", tilde)):
                rows = [pythagoras((ddt(lag[k].diff(R(jets[c][1]))) - lag[k].diff(R(jets[c][0])))
                                   .compose(untilde)) for c in family]
                for power in (0, 1):
                    split = [R({mon: c for mon, c in e.terms() if mon[i_tag] == power}) for e in rows]
                    eqs[name][(part, power, k - 1)] = [e.compose(R(tag), R.one) for e in split]
    return {"eqs": eqs, "ring": R, "jets": jets, "trig": trig, "Linv": Linv, "lagrangian": lagrangian,
            "seconds": time.perf_counter() - start}


# ---------------------------------------------------------------------------------------------
# The derived equations, sorted into the terms of section 8 and lambdified
# ---------------------------------------------------------------------------------------------
#: (term, grade, part of the variation, power of the quartic-u tag) -> pieces that carry it
TERM_KEYS = {
    "F": [(0, "transverse", 0), (0, "axial", 0)],
    "lin": [(1, "transverse", 0), (1, "axial", 0)],
    "P": [(2, "axial", 0)],
    "Y": [(2, "transverse", 0)],
    "C1": [(3, "transverse", 0)],          # only U_bend4 has it (T: asserted zero)
    "C2": [(3, "axial", 1)],
    "C3": [(3, "axial", 0)],
}


def _expr(d, e):
    return e.as_expr().xreplace({d["Linv"]: 1 / PARAMS[-1]})


@functools.cache
def derived_terms(pieces):
    """{(term, part): [2N sympy expressions]} for the Lagrangian made of ``pieces``."""
    d = derivation()
    out = {}
    for term, keys in TERM_KEYS.items():
        for part in ("beam", "mass"):
            rows = [d["ring"].zero] * (2 * N)
            for name in pieces:
                if PART_OF[name] != part:
                    continue
                for k, var, power in keys:
                    rows = [a + b for a, b in zip(rows, d["eqs"][name][(var, power, k)])]
            out[(term, part)] = [_expr(d, e) for e in rows]
    return out


def _state_symbols():
    d = derivation()
    J = d["jets"]
    kin = [J[k][o] for k in KIN for o in range(3)]
    z = [[J[c][o] for c in COORDS] for o in range(3)]
    return kin, z


@functools.cache
def derived_forces(pieces):
    """A function (arm, kin, X, V, Acc) -> {(term, part): (nt, 2N)} of the derived equations."""
    d = derivation()
    terms = derived_terms(pieces)
    kin_syms, z = _state_symbols()
    args = list(PARAMS) + kin_syms + list(d["trig"]) + z[0] + z[1] + z[2]
    keys = list(terms)
    f = sp.lambdify(args, [terms[k] for k in keys], "numpy", cse=True)

    def evaluate(arm, kin, X, V, Acc):
        par = (arm.rho_A, arm.EI_y, arm.EI_z, arm.m, arm.g, arm.L)
        st = [getattr(kin, a) for a in ("s", "ds", "dds", "alpha", "dalpha", "ddalpha",
                                         "theta", "dtheta", "ddtheta")]
        tr = (np.sin(kin.alpha), np.cos(kin.alpha), np.sin(kin.theta), np.cos(kin.theta))
        vals = f(*par, *st, *tr, *X.T, *V.T, *Acc.T)
        nt = len(kin.s)
        return {k: np.stack([np.broadcast_to(np.asarray(e, float), (nt,)) for e in val], axis=1)
                for k, val in zip(keys, vals)}
    return evaluate


@functools.cache
def derived_blocks(pieces):
    """The order 0 + 1 equations as coefficient blocks: (function (arm, kin) -> {block: array},
    remainders of the linear extraction)."""
    d = derivation()
    terms = derived_terms(pieces)
    eqs = [sp.expand(sum(terms[(t, part)][k] for t in ("F", "lin") for part in ("beam", "mass")))
           for k in range(2 * N)]
    J = d["jets"]
    unknowns = lambda fam, order: [J[f"{fam}{j}"][order] for j in range(N)]
    zero = {u: 0 for fam in "pq" for o in range(3) for u in unknowns(fam, o)}
    out, remainders = {}, []
    for rows, eq_slice in ((P_ROWS, eqs[:N]), (Q_ROWS, eqs[N:])):
        for block, spec in rows.items():
            if spec is None:
                out[block] = sp.Matrix([e.xreplace(zero) for e in eq_slice])
            else:
                out[block] = sp.Matrix([[sp.diff(e, u) for u in unknowns(*spec)] for e in eq_slice])
        for i, e in enumerate(eq_slice):
            linear = sum(out[b][i, j] * u for b, spec in rows.items() if spec is not None
                         for j, u in enumerate(unknowns(*spec)))
            force = out["Fp" if rows is P_ROWS else "Fq"][i]
            remainders.append(sp.expand(e - linear - force))
    kin_syms, _ = _state_symbols()
    args = list(PARAMS) + kin_syms + list(d["trig"])
    names = list(out)
    f = sp.lambdify(args, [out[b] for b in names], "numpy")

    def evaluate(arm, kin):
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
    return evaluate, remainders


def project_blocks(arm, kin, moving="mass", beam_weight=True, axial_inertia=True):
    basis = PolynomialBasis(arm.L, COEFFS)
    b = blocks(basis, integrals(basis), arm, kin, Formulation.parse("consistent"),
               moving=moving, beam_weight=beam_weight, axial_inertia=axial_inertia)
    z = np.zeros_like(b.M)
    return {"M": b.M, "Cv": b.Cv, "Kp": b.Kp, "Mpq": z, "C1": b.C1, "K1": b.K1, "Fp": b.Fp,
            "Mq": b.M, "Cw": b.Cv, "Kq": b.Kq, "Mqp": z, "C2": -b.C1, "K2": b.K2, "Fq": b.Fq}


# ---------------------------------------------------------------------------------------------
# Random states and the implementation's side
# ---------------------------------------------------------------------------------------------
def equal_stiffness(arm):
    """The arm with EI_y = EI_z (order 3's curvature term assumes one bending stiffness)."""
    from dataclasses import replace
    return replace(arm, I_y=arm.I_z)


def random_state(seed, nt=4):
    """(X, V, Acc), each (nt, 2N): deflections ~0.1, rates ~0.3, accelerations ~1 (O(1) arms)."""
    r = np.random.default_rng(2000 + (seed or 0))
    return (r.uniform(-0.1, 0.1, (nt, 2 * N)), r.uniform(-0.3, 0.3, (nt, 2 * N)),
            r.uniform(-1.0, 1.0, (nt, 2 * N)))


def modal_system(arm, order, moving="mass", beam_weight=True):
    from flexarm.arm.cases import Case
    from flexarm.arm.motion import segments
    from flexarm.modal.system import ModalSystem
    case = Case("derivation", arm, segments([(1.0, {"s": ("rate", 0.0)})], (0.5 * arm.L, 0.0, 0.0)), 1.0,
                beam_weight=beam_weight)
    return ModalSystem(case, basis=PolynomialBasis(arm.L, COEFFS), moving=moving, order=order)


def linear_residual(arm, kin, X, V, Acc, moving="mass", beam_weight=True, axial_inertia=True):
    """M z'' + C z' + K z + F of blocks(...) (3.1, + A if axial_inertia): (nt, 2N)."""
    b = project_blocks(arm, kin, moving, beam_weight, axial_inertia)
    p, q = (slice(0, N), slice(N, 2 * N))
    mv = lambda Mx, z: np.einsum("tij,tj->ti", Mx, z)
    rp = (mv(b["M"], Acc[:, p]) + mv(b["Cv"], V[:, p]) + mv(b["Kp"], X[:, p]) + mv(b["C1"], V[:, q])
          + mv(b["K1"], X[:, q]) + b["Fp"])
    rq = (mv(b["Mq"], Acc[:, q]) + mv(b["Cw"], V[:, q]) + mv(b["Kq"], X[:, q]) + mv(b["C2"], V[:, p])
          + mv(b["K2"], X[:, p]) + b["Fq"])
    return np.concatenate([rp, rq], axis=1)


def mismatch(a, b, scale):
    """max over states of max|a - b| / max|scale| (per state)."""
    return float(np.max(np.abs(a - b).max(axis=1) / np.abs(scale).max(axis=1)))


VARIANTS = [("mass", True), ("load", True), ("mass", False)]
ARMS = [None, 1, 2, 3]
ids_arm = lambda s: "steel" if s is None else f"arm{s}"


# ---------------------------------------------------------------------------------------------
# Tests: the derivation itself
# ---------------------------------------------------------------------------------------------
def test_the_derivation_is_fast_and_has_the_structure_of_section_8():
    """Internal checks, free of the implementation: the derivation takes well under a second;
    the tag on u's quartic part enters at most linearly; the kinetic energy's transverse part
    has no third-order equation (8.4: "no transverse acceleration term is of third order"); the
    second-order terms contain no z'' (8.3: Q(z, z')); alpha drops out (gravity is along Z)."""
    d = derivation()
    assert d["seconds"] < 5.0, d["seconds"]
    R = d["ring"]
    i_tag = R.symbols.index(sp.Symbol("tag", real=True))
    for name, lag in d["lagrangian"].items():
        assert all(mon[i_tag] <= (1 if k == K else 0) for k in range(K + 1) for mon in lag[k].monoms())
    for name in ("T_beam", "T_mass"):
        assert all(e == 0 for e in d["eqs"][name][("transverse", 0, 3)]), name
    terms = derived_terms(pieces_for())
    _, z = _state_symbols()
    Sa, Ca, _, _ = d["trig"]
    for (term, part), rows in terms.items():
        free = set().union(*(e.free_symbols for e in rows))
        assert not (free & {Sa, Ca}), (term, part)
        if term in ("F", "P", "Y"):
            assert not free & set(z[2]), (term, part)
    assert any(set(z[2]) & e.free_symbols for e in terms[("C3", "mass")])     # C3's mass matrix


def test_order_two_vanishes_at_rest_and_is_homogeneous():
    """8.5 step 1: with every rate zero (motion and z'), P and Y vanish; C3 too, while C1 and C2
    do not (the sagged arm's stiffening, 8.5's static start). Homogeneity of degree k + 1 in
    (z, z', z'') is numerical here (the grades are exact by construction)."""
    terms = derived_terms(pieces_for())
    d = derivation()
    J = d["jets"]
    rest = {J[k][o]: 0 for k in KIN for o in (1, 2)} | {J[c][o]: 0 for c in COORDS for o in (1, 2)}
    for (term, part), rows in terms.items():
        at_rest = [sp.expand(e.xreplace(rest)) for e in rows]
        if term in ("P", "Y", "C3"):
            assert all(e == 0 for e in at_rest), (term, part)
    assert any(e != 0 for e in (sp.expand(r.xreplace(rest)) for r in terms[("C1", "beam")]))
    assert any(e != 0 for e in (sp.expand(r.xreplace(rest)) for r in terms[("C2", "beam")]))
    arm = equal_stiffness(random_arm(1))
    kin = random_kinematics(1, arm.L)
    X, V, Acc = random_state(1)
    f = derived_forces(pieces_for())
    one, two = f(arm, kin, X, V, Acc), f(arm, kin, 0.5 * X, 0.5 * V, 0.5 * Acc)
    for (term, part), val in one.items():
        k = {"P": 2, "Y": 2, "C1": 3, "C2": 3, "C3": 3}.get(term)
        if k:
            assert np.allclose(two[(term, part)], 0.5**k * val, rtol=1e-12, atol=0), (term, part)


@pytest.mark.parametrize("seed", ARMS, ids=ids_arm)
@pytest.mark.parametrize("moving,beam_weight", VARIANTS, ids=str)
def test_order_one_of_the_exact_lagrangian_is_3_1_plus_A(seed, moving, beam_weight):
    """The first-order part of the exact Euler-Lagrange equations is exactly 3.1 + A: no
    prescribed axial force, yet the x u terms of T and the gravity of u give G[Fx], and the
    mass's m s' Du gives -m s'' Gs (A). Every block of blocks(axial_inertia=True) equals the
    derived one (measured: <= 6.7e-15 relative)."""
    arm = random_arm(seed)
    kin = random_kinematics(seed, arm.L)
    evaluate, remainders = derived_blocks(pieces_for(moving, beam_weight))
    assert all(r == 0 for r in remainders)
    errors = block_errors(evaluate(arm, kin), project_blocks(arm, kin, moving, beam_weight))
    bad = {k: v for k, v in errors.items() if not v <= TOL_ORDER1}
    assert not bad, f"blocks disagreeing with the exact Lagrangian (relative error): {bad}"


@pytest.mark.parametrize("seed", [1, 2, 3], ids=ids_arm)
def test_order_one_without_A_is_not_the_exact_lagrangian(seed):
    """The comparison detects A: 3.1 alone (axial_inertia=False) misses in Kp and Kq only, by
    -m s'' Gs (relative misses 0.11-0.47 on these arms); with a moving load (no inertia) A is absent."""
    arm = random_arm(seed)
    kin = random_kinematics(seed, arm.L)
    evaluate, _ = derived_blocks(pieces_for())
    errors = block_errors(evaluate(arm, kin), project_blocks(arm, kin, axial_inertia=False))
    assert {k for k, v in errors.items() if v > DETECT} == {"Kp", "Kq"}, errors
    assert all(v <= TOL_ORDER1 for k, v in errors.items() if k not in ("Kp", "Kq")), errors
    evaluate, _ = derived_blocks(pieces_for("load"))
    errors = block_errors(evaluate(arm, kin), project_blocks(arm, kin, "load", axial_inertia=False))
    assert max(errors.values()) <= TOL_ORDER1, errors


#: THEORY 8.6 check 3: the state and its table (first, second and third order), g = 9.81
TABLE_STATE = dict(rho_A=3.12, EI=2779.0, m=1.0, g=9.81, L=2.0,
                   kin=(1.2, 0.25, 0.125, 0.0, 0.8, 0.3, 0.5, 0.2, -0.1),
                   X=(0.01, -0.004, -0.02, 0.006), V=(0.03, 0.01, -0.01, 0.02), Acc=(0.5, -0.2, 0.1, 0.3))
TABLE = {
    "A": (-1.314000e-04, -8.650800e-05, 2.871000e-04, 1.905120e-04),
    ("P", "beam"): (-2.021567e-04, -1.845878e-04, 4.680613e-04, 4.362512e-04),
    ("P", "mass"): (-1.962976e-05, -1.292337e-05, 4.288967e-05, 2.846046e-05),
    ("Y", "beam"): (1.243114e-04, 1.008632e-04, -4.708761e-05, -3.855644e-05),
    ("Y", "mass"): (2.230228e-05, 1.338137e-05, -7.459379e-06, -4.475628e-06),
    ("C1", "beam"): (4.298187e-04, 5.788260e-04, -1.109747e-03, -1.493514e-03),
    "C2": (-1.172109e-06, -1.100384e-06, 2.723592e-06, 2.599009e-06),
    ("C3", "beam"): (-4.402031e-06, -4.218234e-06, 1.029770e-05, 1.006145e-05),
    ("C3", "mass"): (-8.481052e-08, -5.583553e-08, 1.853052e-07, 1.229636e-07),
}


@functools.cache
def _axial_inertia_term():
    """A from the derivation: the s''-part of the mass's axial (du) first-order equations, a
    function (arm, kin, X) -> (nt, 2N)."""
    d = derivation()
    s2 = d["jets"]["s"][2]
    rows = [_expr(d, e) for e in d["eqs"]["T_mass"][("axial", 0, 1)]]
    kin_syms, z = _state_symbols()
    f = sp.lambdify(list(PARAMS) + kin_syms + list(d["trig"]) + z[0], [s2 * sp.diff(e, s2) for e in rows])

    def evaluate(arm, kin, X):
        st = [getattr(kin, a) for a in ("s", "ds", "dds", "alpha", "dalpha", "ddalpha", "theta", "dtheta", "ddtheta")]
        tr = (np.sin(kin.alpha), np.cos(kin.alpha), np.sin(kin.theta), np.cos(kin.theta))
        vals = f(arm.rho_A, arm.EI_y, arm.EI_z, arm.m, arm.g, arm.L, *st, *tr, *X.T)
        return np.stack([np.broadcast_to(np.asarray(e, float), kin.s.shape) for e in vals], axis=1)
    return evaluate


def _table_values(g=None):
    st = TABLE_STATE
    arm = Arm(E=st["EI"], rho=st["rho_A"], A=1.0, I_y=1.0, I_z=1.0, L=st["L"], m=st["m"], g=g or st["g"])
    kin = Kinematics(*[np.array([v]) for v in st["kin"]])
    X, V, Acc = (np.array([st[k]]) for k in ("X", "V", "Acc"))
    got = {k: v[0] for k, v in derived_forces(pieces_for())(arm, kin, X, V, Acc).items()}
    got["C2"] = got[("C2", "beam")] + got[("C2", "mass")]
    got["A"] = _axial_inertia_term()(arm, kin, X)[0]
    return got


def table_errors(got):
    return {k: float(np.max(np.abs(got[k] - np.array(v)) / np.abs(v))) for k, v in TABLE.items()}


def test_the_derivation_reproduces_the_table_of_check_3():
    """The independent derivation gives THEORY 8.6 check 3's per-term values (g = 9.81, which the
    table does not state; only C2 depends on it) to the table's 7 digits. The mass's s'' enters
    the first-order equations only through A, so A is their s''-part here."""
    errors = table_errors(_table_values())
    assert max(errors.values()) <= TOL_TABLE, errors
    # the check can fail: with g = 9.80 instead of 9.81, C2 misses the table
    assert table_errors(_table_values(g=9.80))["C2"] > 10 * TOL_TABLE


# ---------------------------------------------------------------------------------------------
# THEORY 8.3-8.4 as printed (typed from the text, numpy polynomials, exact): a check of the spec
# itself, independent of the implementation
# ---------------------------------------------------------------------------------------------
def theory_terms(arm, kin, X, V, Acc, wrong=None):
    """{(term, part): (nt, 2N)} of THEORY 8.3 (P, Y: Galerkin form) and 8.4 (C1, C2, C3:
    continuum form). ``wrong``: a deliberate error, to show the comparison can fail
    ("Du without s'", "C3 with D^2 u_s = u_tt(s)")."""
    from numpy.polynomial import Polynomial as Poly
    L, rA, m, EI, g = arm.L, arm.rho_A, arm.m, arm.EI_y, arm.g
    phi = [Poly(np.array(r, float) / L ** np.arange(len(r))) for r in COEFFS]      # of x
    d = lambda P, k=1: P.deriv(k)
    over = lambda P, a, b: P.integ()(b) - P.integ()(a)
    Psi = [ph.integ()(L) - ph.integ() for ph in phi]                             # int_x^L phi_j
    H = np.array([[[over(Psi[j] * d(a) * d(b), 0, L) for b in phi] for a in phi] for j in range(N)])
    out = {}
    for i in range(len(kin.s)):
        S, Cs = np.sin(kin.theta[i]), np.cos(kin.theta[i])
        da, dda, dth, ddth = kin.dalpha[i], kin.ddalpha[i], kin.dtheta[i], kin.ddtheta[i]
        s, ds, dds = kin.s[i], kin.ds[i], kin.dds[i]
        wx, wy, wz = -da * S, -dth, -da * Cs
        wyd, wzd = -ddth, -dda * Cs + da * dth * S          # wx' enters no term
        Wa2 = dth**2 + da**2 * Cs**2
        p, q, pd, qd = X[i, :N], X[i, N:], V[i, :N], V[i, N:]
        # 8.3
        b = 2 * (wy * qd - wz * pd) + wyd * q - wzd * p + wx * (wy * p + wz * q)
        Hb = np.einsum("j,jab->ab", b, H)
        f = np.array([ph(s) for ph in phi])
        f1 = np.array([d(ph)(s) for ph in phi])
        Gs = np.array([[over(d(a) * d(b_), 0, s) for b_ in phi] for a in phi])
        U = -0.5 * (np.einsum("a,jab,b->j", p, H, p) + np.einsum("a,jab,b->j", q, H, q))
        Ut = -(np.einsum("a,jab,b->j", p, H, pd) + np.einsum("a,jab,b->j", q, H, qd))
        vs, ws = f @ p, f @ q
        Dv, Dw = f @ pd + ds * (f1 @ p), f @ qd + ds * (f1 @ q)
        us = -0.5 * (p @ Gs @ p + q @ Gs @ q)
        Du = -(p @ Gs @ pd + q @ Gs @ qd)
        if wrong != "Du without s'":
            Du -= ds / 2 * ((f1 @ p) ** 2 + (f1 @ q) ** 2)
        am1 = 2 * (wy * Dw - wz * Dv) + (wyd * ws - wzd * vs) + wx * (wy * vs + wz * ws)
        row = {("P", "beam"): np.concatenate([-rA * Hb @ p, -rA * Hb @ q]),
               ("P", "mass"): np.concatenate([-m * am1 * Gs @ p, -m * am1 * Gs @ q]),
               ("Y", "beam"): np.concatenate([rA * (2 * wz * Ut + (wzd + wx * wy) * U),
                                              rA * (-2 * wy * Ut + (wx * wz - wyd) * U)]),
               ("Y", "mass"): np.concatenate([m * (2 * wz * Du + (wzd + wx * wy) * us) * f,
                                              m * (-2 * wy * Du + (wx * wz - wyd) * us) * f])}
        # 8.4
        field = lambda c: sum((ci * ph for ci, ph in zip(c, phi)), Poly([0.0]))
        v, w, vt, wt = field(p), field(q), field(pd), field(qd)
        vtt, wtt = field(Acc[i, :N]), field(Acc[i, N:])
        a = d(v) ** 2 + d(w) ** 2
        u = -0.5 * a.integ()
        utt = -(d(v) * d(vtt) + d(w) * d(wtt) + d(vt) ** 2 + d(wt) ** 2).integ()
        slopes = lambda weight, hi: np.array([over(weight * d(v) * d(ph), 0, hi) for ph in phi]
                                             + [over(weight * d(w) * d(ph), 0, hi) for ph in phi])
        k = d(v) * d(v, 2) + d(w) * d(w, 2)
        row[("C1", "beam")] = np.array([over(EI * k * (d(v, 2) * d(ph) + d(v) * d(ph, 2)), 0, L) for ph in phi]
                                       + [over(EI * k * (d(w, 2) * d(ph) + d(w) * d(ph, 2)), 0, L) for ph in phi])
        Fx_beam = rA * (Wa2 * Poly([L**2, 0, -1]) / 2 - g * S * Poly([L, -1]))
        N0_mass = m * (Wa2 * s - g * S) - m * dds                                # chi_A = 1
        row[("C2", "beam")], row[("C2", "mass")] = slopes(0.5 * Fx_beam * a, L), slopes(0.5 * N0_mass * a, s)
        ax2 = utt - Wa2 * u
        ux, uxt, uxx = -a / 2, -(d(v) * d(vt) + d(w) * d(wt)), -k
        D2us = utt(s) + (0 if wrong == "C3 with D^2 u_s = u_tt(s)" else
                         2 * ds * uxt(s) + dds * ux(s) + ds**2 * uxx(s))
        row[("C3", "beam")] = slopes(-rA * (ax2.integ()(L) - ax2.integ()), L)
        row[("C3", "mass")] = slopes(Poly([-m * (D2us - Wa2 * u(s))]), s)
        for key, val in row.items():
            out.setdefault(key, []).append(val)
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("seed", ARMS, ids=ids_arm)
def test_theory_8_3_and_8_4_as_printed_are_the_exact_lagrangian(seed):
    """THEORY's formulas for P, Y (8.3) and C1, C2, C3 (8.4), typed from the text, equal the
    derived terms, each for the beam and for the mass, to TOL_TERMS (measured:
    <= 2.3e-15 of max|Q| and <= 2.6e-15 of max|C|); a deliberate error in Du or in D^2 u_s is caught
    (misses >= 0.04 and >= 2e-3 on the random arms)."""
    arm = equal_stiffness(random_arm(seed))
    kin = random_kinematics(seed, arm.L)
    X, V, Acc = random_state(seed)
    derived = derived_forces(pieces_for())(arm, kin, X, V, Acc)
    theory = theory_terms(arm, kin, X, V, Acc)
    Q, C = _total(theory, ("P", "Y")), _total(theory, ("C1", "C2", "C3"))
    errors = {k: mismatch(theory[k], derived[k], Q if k[0] in "PY" else C) for k in theory}
    bad = {k: e for k, e in errors.items() if not e <= TOL_TERMS}
    assert not bad, bad
    if seed is not None:
        wrong = theory_terms(arm, kin, X, V, Acc, wrong="Du without s'")
        assert mismatch(_total(wrong, ("P", "Y")), _total(derived, ("P", "Y")), Q) > DETECT
        wrong = theory_terms(arm, kin, X, V, Acc, wrong="C3 with D^2 u_s = u_tt(s)")
        assert mismatch(_total(wrong, ("C3",)), _total(derived, ("C3",)), C) > DETECT


def _total(values, terms):
    return sum(values[(t, part)] for t in terms for part in ("beam", "mass") if (t, part) in values)


# ---------------------------------------------------------------------------------------------
# Tests: the implementation (flexarm.modal.higher_order) against the derivation
# ---------------------------------------------------------------------------------------------
def _compare(seed, order, moving="mass", beam_weight=True, nt=4):
    """Both sides at random states: (derived {(term, part)}, implemented {(term, part)}, arm,
    kin, X, V, Acc)."""
    ho = higher_order
    arm = random_arm(seed) if order == 2 else equal_stiffness(random_arm(seed))
    kin = random_kinematics(seed, arm.L, nt)
    X, V, Acc = random_state(seed, nt)
    system = modal_system(arm, order, moving, beam_weight)
    derived = derived_forces(pieces_for(moving, beam_weight))(arm, kin, X, V, Acc)
    terms = terms_of(order)
    implemented = {(t, part): np.asarray(ho.forces(system, kin, X, V, Acc, terms=(t,), parts=(part,)), float)
                   for t in terms for part in ("beam", "mass")}
    return derived, implemented, (arm, kin, X, V, Acc), system, ho


@pytest.mark.parametrize("seed", ARMS, ids=ids_arm)
@pytest.mark.parametrize("moving,beam_weight", VARIANTS, ids=str)
def test_order_two_is_the_exact_lagrangian(seed, moving, beam_weight):
    """3.1 + A + P + Y is the exact Lagrangian's equations to second order: each of P and Y, for
    the beam and for the mass, matches the derived one to TOL_TERMS of max|Q|; the whole residual
    M z'' + C z' + K z + F + Q (blocks(axial_inertia=True) + forces) matches the derived
    equations of order 0-2 to TOL_RESIDUAL2 of max|Q|."""
    derived, impl, (arm, kin, X, V, Acc), system, ho = _compare(seed, 2, moving, beam_weight)
    Q = _total(impl, ("P", "Y"))
    errors = {k: mismatch(impl[k], derived[k], Q) for k in impl}
    assert max(errors.values()) <= TOL_TERMS, errors
    whole = np.asarray(ho.forces(system, kin, X, V, Acc), float)      # the system's terms: P, Y
    assert mismatch(whole, Q, Q) <= TOL_TERMS
    exact = _total(derived, ("F", "lin", "P", "Y"))
    model = linear_residual(arm, kin, X, V, Acc, moving, beam_weight) + whole
    assert mismatch(model, exact, Q) <= TOL_RESIDUAL2


@pytest.mark.parametrize("seed", [1, 2, 3], ids=ids_arm)
def test_order_two_comparison_detects_a_missing_term(seed):
    """Without Y, without P, or without A (3.1 + P + Y), the order-2 residual misses the exact
    equations by a good fraction of max|Q| (8.6 check 2: "without A the mismatch is O(|Q|)")."""
    derived, impl, (arm, kin, X, V, Acc), _, _ = _compare(seed, 2)
    Q = _total(impl, ("P", "Y"))
    exact = _total(derived, ("F", "lin", "P", "Y"))
    lin = linear_residual(arm, kin, X, V, Acc)
    misses = {"no Y": mismatch(lin + _total(impl, ("P",)), exact, Q),
              "no P": mismatch(lin + _total(impl, ("Y",)), exact, Q),
              "no A": mismatch(linear_residual(arm, kin, X, V, Acc, axial_inertia=False) + Q, exact, Q),
              "no mass part": mismatch(lin + impl[("P", "beam")] + impl[("Y", "beam")], exact, Q)}
    assert min(misses.values()) > DETECT, misses


@pytest.mark.parametrize("seed", ARMS, ids=ids_arm)
@pytest.mark.parametrize("moving,beam_weight", VARIANTS, ids=str)
def test_order_three_is_the_exact_lagrangian(seed, moving, beam_weight):
    """+ C1 + C2 + C3 is the exact Lagrangian's equations to third order (EI_y = EI_z): each of
    C1 (beam), C2 and C3 (beam, mass) matches the derived one to TOL_TERMS of max|C|, with the
    same z'' on both sides (C3's small mass matrix); the whole residual of order 0-3 to
    TOL_RESIDUAL3 of max|Q| (P, Y and C)."""
    derived, impl, (arm, kin, X, V, Acc), system, ho = _compare(seed, 3, moving, beam_weight)
    C = _total(impl, ("C1", "C2", "C3"))
    errors = {k: mismatch(impl[k], derived[k], C) for k in impl if k[0] in ("C1", "C2", "C3")}
    assert max(errors.values()) <= TOL_TERMS, errors
    whole = np.asarray(ho.forces(system, kin, X, V, Acc), float)      # P, Y, C1, C2, C3
    Q = whole
    exact = _total(derived, ("F", "lin") + TERMS)
    model = linear_residual(arm, kin, X, V, Acc, moving, beam_weight) + whole
    assert mismatch(model, exact, Q) <= TOL_RESIDUAL3


@pytest.mark.parametrize("seed", [1, 2, 3], ids=ids_arm)
def test_order_three_comparison_detects_a_missing_term(seed):
    """Dropping any one of C1, C2, C3 (or C3's z'' part) from the order-3 model makes it miss the
    exact equations of order 3 by a good fraction of max|C|."""
    derived, impl, (arm, kin, X, V, Acc), system, ho = _compare(seed, 3)
    C = _total(impl, ("C1", "C2", "C3"))
    exact3 = _total(derived, ("C1", "C2", "C3"))
    misses = {f"no {t}": mismatch(C - _total(impl, (t,)), exact3, C) for t in ("C1", "C2", "C3")}
    no_acc = np.asarray(ho.forces(system, kin, X, V, 0 * Acc, terms=("C3",)), float)
    misses["C3 without z''"] = mismatch(C - _total(impl, ("C3",)) + no_acc, exact3, C)
    assert min(misses.values()) > DETECT, misses
