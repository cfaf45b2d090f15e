"""The modal terms beyond first order (docs/theory.md section 8): the checks of 8.6 on the
modal solver, against the printed per-term table and an independent continuum evaluation."""

import dataclasses
import functools

import numpy as np
import pytest

import flexarm
from flexarm.arm import PAPER_ARM, RunSpec, cases
from flexarm.arm.errors import ParameterError
from flexarm.arm.motion import Kinematics
from flexarm.arm import terms as protocol
from flexarm.arm.run import run as run_system
from flexarm.arm.terms import TERMS
from flexarm.modal import higher_order
from flexarm.modal.basis import CantileverModes, partial_gram
from flexarm.modal.system import ModalSystem

from conftest import random_kinematics
from test_derivation import PolynomialBasis


class Hermite:
    """Cubic Hermite elements on k equal elements of [0, L], the root's two DOFs removed: 2 k
    functions (value and slope at each other node), a basis with breakpoints."""

    def __init__(self, L, k=2):
        self.L, self.h, self.k, self.n = float(L), float(L) / k, k, 2 * k
        self.wavenumber = 4.0 / self.h
        self.breakpoints = tuple(self.h * np.arange(1, k))

    def evaluate(self, x):
        x = np.asarray(x, float).reshape(-1)
        e = np.clip((x // self.h).astype(int), 0, self.k - 1)
        xi, h = x / self.h - e, self.h
        shape = [(1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, h * (xi**3 - xi**2)),
                 ((-6 * xi + 6 * xi**2) / h, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / h, 3 * xi**2 - 2 * xi),
                 ((-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h, (6 - 12 * xi) / h**2, (6 * xi - 2) / h)]
        out = []
        for d in shape:
            full = np.zeros((len(x), 2 * self.k + 2))
            for c in range(4):
                full[np.arange(len(x)), 2 * e + c] = d[c]
            out.append(full[:, 2:])                       # the root's value and slope removed
        return tuple(out)


class Monomials:
    """phi_i = (x/L)^k_i, the 2 + 2 polynomial basis of docs/theory.md 8.6 (xi^2, xi^3)."""

    def __init__(self, L, powers=(2, 3)):
        self.n, self.L, self.powers = len(powers), float(L), np.array(powers)
        self.wavenumber = 4.0 / self.L          # degree <= 3: the Gauss rules are then exact

    def evaluate(self, x):
        xi, k = np.asarray(x, float).reshape(-1, 1) / self.L, self.powers
        return xi**k, k * xi**(k - 1) / self.L, k * (k - 1) * xi**(k - 2) / self.L**2


# ---------------------------------------------------------------------------------------------
# An independent evaluation of the continuum terms (docs/theory.md 8.2, 8.4): the virtual work of
# each term for dv = phi_j (dw = phi_j), with every integral of x done as it is written, nested
# Gauss rules for u, u_t, u_tt, N1 and N2 (no H, no partial Gram matrices, no Galerkin algebra).
# ---------------------------------------------------------------------------------------------
def _gl(f, a, b, cuts=(), order=12):
    """int_a^b f(x) dx by Gauss-Legendre, split at ``cuts``; a, b broadcast (shape B), f maps
    x (B..., order) to (B..., order, *rest)."""
    u, w = np.polynomial.legendre.leggauss(order)
    a, b = np.asarray(a, float)[..., None], np.asarray(b, float)[..., None]
    ends = [a, *(np.clip(c, a, b) for c in cuts), b]
    total = 0.0
    for lo, hi in zip(ends[:-1], ends[1:]):
        X = 0.5 * (lo + hi) + 0.5 * (hi - lo) * u
        F = f(X)
        extra = (1,) * (F.ndim - X.ndim)
        total = total + np.sum(w.reshape(w.shape + extra) * F, axis=X.ndim - 1) * (0.5 * (hi - lo)[..., 0]).reshape(
            (hi - lo).shape[:-1] + extra)
    return total


def _memo(f):
    """f of an array x, remembered by x's bytes (the nested rules ask for the same points often)."""
    seen = {}
    def g(X):
        X = np.asarray(X, float)
        key = (X.shape, X.tobytes())
        if key not in seen:
            seen[key] = f(X)
        return seen[key]
    return g


def continuum(system, kin, x, v, a, order=12):
    """The generalized force (n_dof,) of each term and part at one time (kin of length 1): a dict
    (term, part) -> Q, on the side of F."""
    basis, arm, n = system.basis, system.case.arm, system.basis.n
    rA, EI, g = arm.rho_A, arm.EI_z, arm.g
    m = arm.m if system.moving == "mass" else 0.0
    k = {f.name: float(getattr(kin, f.name)[0]) for f in dataclasses.fields(kin)}
    s, ds, dds, L = k["s"], k["ds"], k["dds"], arm.L
    S, Cs = np.sin(k["theta"]), np.cos(k["theta"])
    da, dda, dth, ddth = k["dalpha"], k["ddalpha"], k["dtheta"], k["ddtheta"]
    wx, wy, wz = -da * S, -dth, -da * Cs
    dwy, dwz = -ddth, -dda * Cs + da * dth * S
    Wa2 = wy**2 + wz**2
    cuts = tuple(getattr(basis, "breakpoints", ()))
    gl = lambda f, a, b: _gl(f, a, b, cuts, order)
    ev = _memo(lambda X: [d.reshape(X.shape + (n,)) for d in basis.evaluate(X.ravel())])   # phi, phi', phi''
    fld = lambda c, d: (lambda X: ev(X)[d] @ c)          # the field phi c (or its d-th x-derivative)
    (V, W), (V1, W1), (V2, W2) = [[fld(c, d) for c in (x[:n], x[n:])] for d in range(3)]
    (Vt, Wt), (Vt1, Wt1) = [[fld(c, d) for c in (v[:n], v[n:])] for d in range(2)]
    Vtt1, Wtt1 = [fld(c, 1) for c in (a[:n], a[n:])]
    pair = lambda A, B, d: (lambda X: np.concatenate([A(X)[..., None] * ev(X)[d], B(X)[..., None] * ev(X)[d]], -1))
    aa = lambda X: V1(X)**2 + W1(X)**2
    u = _memo(lambda X: -0.5 * gl(aa, 0.0, X))
    ut = _memo(lambda X: -gl(lambda Y: V1(Y) * Vt1(Y) + W1(Y) * Wt1(Y), 0.0, X))
    utt = _memo(lambda X: -gl(lambda Y: V1(Y) * Vtt1(Y) + W1(Y) * Wtt1(Y) + Vt1(Y)**2 + Wt1(Y)**2, 0.0, X))
    a_x1 = lambda X: 2 * (wy * Wt(X) - wz * Vt(X)) + dwy * W(X) - dwz * V(X) + wx * (wy * V(X) + wz * W(X))
    a_x2 = lambda X: utt(X) - Wa2 * u(X)
    N1 = _memo(lambda X: -rA * gl(a_x1, X, L))           # the beam's N1 and N2 (8.2, 8.4)
    N2 = _memo(lambda X: -rA * gl(a_x2, X, L))
    g_b = g if system.case.beam_weight else 0.0
    N0 = lambda X: rA * (Wa2 * (L * L - X * X) / 2 - g_b * S * (L - X))
    N0m = m * (Wa2 * s - (dds if system.axial_inertia else 0.0)) - arm.m * g * S
    at = lambda f: f(np.array([s]))[0]                   # a function of x at x = s
    vs, ws, v1, w1, v2, w2 = (at(f) for f in (V, W, V1, W1, V2, W2))
    Dv, Dw = at(Vt) + ds * v1, at(Wt) + ds * w1
    a_m1 = 2 * (wy * Dw - wz * Dv) + dwy * ws - dwz * vs + wx * (wy * vs + wz * ws)
    us, Du = at(u), at(ut) - 0.5 * ds * (v1**2 + w1**2)
    D2u = at(utt) + 2 * ds * -(v1 * at(Vt1) + w1 * at(Wt1)) + dds * -(v1**2 + w1**2) / 2 + ds**2 * -(v1 * v2 + w1 * w2)
    a_m2 = D2u - Wa2 * us
    f = at(ev)[0]
    on_s = gl(pair(V1, W1, 1), 0.0, s)                   # int_0^s (v' dv' + w' dw')
    kk = lambda X: EI * (V1(X) * V2(X) + W1(X) * W2(X))
    return {
        ("P", "beam"): gl(pair(lambda X: N1(X) * V1(X), lambda X: N1(X) * W1(X), 1), 0.0, L),
        ("P", "mass"): -m * a_m1 * on_s,
        ("Y", "beam"): gl(pair(lambda X: rA * (2 * wz * ut(X) + (dwz + wx * wy) * u(X)),
                               lambda X: rA * (-2 * wy * ut(X) + (wx * wz - dwy) * u(X)), 0), 0.0, L),
        ("Y", "mass"): m * np.concatenate([(2 * wz * Du + (dwz + wx * wy) * us) * f,
                                           (-2 * wy * Du + (wx * wz - dwy) * us) * f]),
        ("C1", "beam"): gl(lambda X: pair(lambda Y: kk(Y) * V2(Y), lambda Y: kk(Y) * W2(Y), 1)(X)
                           + pair(lambda Y: kk(Y) * V1(Y), lambda Y: kk(Y) * W1(Y), 2)(X), 0.0, L),
        ("C1", "mass"): np.zeros(2 * n),
        ("C2", "beam"): gl(pair(lambda X: 0.5 * N0(X) * aa(X) * V1(X), lambda X: 0.5 * N0(X) * aa(X) * W1(X), 1),
                           0.0, L),
        ("C2", "mass"): 0.5 * N0m * gl(pair(lambda X: aa(X) * V1(X), lambda X: aa(X) * W1(X), 1), 0.0, s),
        ("C3", "beam"): gl(pair(lambda X: N2(X) * V1(X), lambda X: N2(X) * W1(X), 1), 0.0, L),
        ("C3", "mass"): -m * a_m2 * on_s,
    }


def _state(rng, n, scale=0.02):
    return tuple(rng.uniform(-scale, scale, 2 * n) for _ in range(3))


# ---------------------------------------------------------------------------------------------
# docs/theory.md 8.6 check 3: the per-term table, on the basis (xi^2, xi^3), L = 2.
# The table states rho A, EI, m and L only; g = 9.81 reproduces it (9.806 or 9.80 do not, in
# the C2 row, the only one with g), EI = 2779 exactly (the paper arm's 2779.7 misses C1 by 2.5e-4),
# the full weight, the moving mass, and chi_A = 1 in C2's N0 (the third order's default).
# ---------------------------------------------------------------------------------------------
TABLE_ARM = dataclasses.replace(PAPER_ARM, E=2779.0 / PAPER_ARM.I_y, g=9.81)
TABLE_KIN = Kinematics(*(np.array([value]) for value in (1.2, 0.25, 0.125, 0.0, 0.8, 0.3, 0.5, 0.2, -0.1)))
TABLE_X = np.array([0.01, -0.004, -0.02, 0.006])
TABLE_V = np.array([0.03, 0.01, -0.01, 0.02])
TABLE_A = np.array([0.5, -0.2, 0.1, 0.3])
#: row -> (terms, parts, the printed Q.(dv = xi^2), Q.(dv = xi^3), Q.(dw = xi^2), Q.(dw = xi^3)); "A" is term A
TABLE = {
    "a": (("A",), ("beam", "mass"), "-1.314000e-04 -8.650800e-05 2.871000e-04 1.905120e-04"),
    "P beam": (("P",), ("beam",), "-2.021567e-04 -1.845878e-04 4.680613e-04 4.362512e-04"),
    "P mass": (("P",), ("mass",), "-1.962976e-05 -1.292337e-05 4.288967e-05 2.846046e-05"),
    "y beam": (("Y",), ("beam",), "1.243114e-04 1.008632e-04 -4.708761e-05 -3.855644e-05"),
    "y mass": (("Y",), ("mass",), "2.230228e-05 1.338137e-05 -7.459379e-06 -4.475628e-06"),
    "all (a+P+y)": (("A", "P", "Y"), ("beam", "mass"), "-2.065729e-04 -1.697745e-04 7.435040e-04 6.121916e-04"),
    "C1 curvature": (("C1",), ("beam", "mass"), "4.298187e-04 5.788260e-04 -1.109747e-03 -1.493514e-03"),
    "C2 N0 a/2 (beam + mass)": (("C2",), ("beam", "mass"), "-1.172109e-06 -1.100384e-06 2.723592e-06 2.599009e-06"),
    "C3 beam": (("C3",), ("beam",), "-4.402031e-06 -4.218234e-06 1.029770e-05 1.006145e-05"),
    "C3 mass": (("C3",), ("mass",), "-8.481052e-08 -5.583553e-08 1.853052e-07 1.229636e-07"),
    "C all": (("C1", "C2", "C3"), ("beam", "mass"), "4.241597e-04 5.734515e-04 -1.096541e-03 -1.480731e-03"),
}


def table_system(**options):
    case = dataclasses.replace(cases.get("case5"), arm=TABLE_ARM)
    return ModalSystem(case, basis=Monomials(TABLE_ARM.L), order=3, **options)


def term_a(kin, X):
    """Term A at the table's arm: the change of the stiffness blocks that axial_inertia makes, times z."""
    on, off = (table_system(axial_inertia=chi).blocks(kin) for chi in (True, False))
    return np.concatenate([(on.Kp - off.Kp)[0] @ X[:2], (on.Kq - off.Kq)[0] @ X[2:]])


def table_row(terms, parts):
    system = table_system()
    Q = term_a(TABLE_KIN, TABLE_X) if "A" in terms else np.zeros(4)
    rest = tuple(t for t in terms if t != "A")
    if rest:
        Q = Q + higher_order.forces(system, TABLE_KIN, TABLE_X[None], TABLE_V[None], TABLE_A[None], rest, parts)[0]
    return Q


@pytest.mark.parametrize("row", list(TABLE))
def test_the_per_term_table(row):
    """Every entry to all its printed digits (7 significant: a relative 5e-7 at worst); the digits
    beyond are checked against the continuum evaluation below, to 1e-10."""
    terms, parts, printed = TABLE[row]
    Q = table_row(terms, parts)
    assert " ".join(f"{q:.6e}" for q in Q) == " ".join(f"{float(t):.6e}" for t in printed.split())


@pytest.mark.parametrize("term", TERMS)
@pytest.mark.parametrize("part", ["beam", "mass"])
def test_the_table_state_against_the_continuum(term, part):
    """The Galerkin forms (H, G, the rules on [0, L] and [0, s]) are the continuum terms of 8.2 and
    8.4, to round-off, at the table's state. Measured: <= 3e-15 of the largest entry."""
    system = table_system()
    got = higher_order.forces(system, TABLE_KIN, TABLE_X[None], TABLE_V[None], TABLE_A[None], (term,), (part,))[0]
    want = continuum(system, TABLE_KIN, TABLE_X, TABLE_V, TABLE_A)[term, part]
    assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want)) or (term, part) == ("C1", "mass")
    if (term, part) == ("C1", "mass"):
        assert np.all(got == 0.0)


#: Bases, and the Gauss order that the continuum evaluation needs on them (their fields' 4-fold products).
BASES = {"monomials": (lambda L: Monomials(L, (2, 3, 4)), 12), "cantilever": (lambda L: CantileverModes(4, L), 40),
         "hermite": (lambda L: Hermite(L, 2), 12)}


@pytest.mark.parametrize("variant", ["mass", "load", "weightless", "no A"])
@pytest.mark.parametrize("which", list(BASES))
def test_forces_are_the_continuum_terms(which, variant, rng):
    """Any basis (smooth, or piecewise with breakpoints, the mass on either side of one), random
    kinematics and state, the moving load (no inertia of the mass), the weightless arm, chi_A = 0.
    Measured: <= 2e-14 of the largest entry."""
    case = cases.get("case5")
    if variant == "weightless":
        case = case.with_options(beam_weight=False)
    basis, order = BASES[which]
    system = ModalSystem(case, moving="load" if variant == "load" else "mass", basis=basis(case.arm.L),
                         order=3, axial_inertia=variant != "no A")
    for s in (0.7, 1.6):
        kin = random_kinematics(rng, [s])
        x, v, a = _state(rng, system.basis.n)
        Q = higher_order.forces(system, kin, x[None], v[None], a[None], parts=("beam", "mass"))[0]
        total, wanted = 0.0, continuum(system, kin, x, v, a, order)
        for term in TERMS:
            for part in ("beam", "mass"):
                got = higher_order.forces(system, kin, x[None], v[None], a[None], (term,), (part,))[0]
                want = wanted[term, part]
                assert np.max(np.abs(got - want)) <= 1e-10 * max(np.max(np.abs(want)), 1e-300), (term, part)
                total = total + got
        assert np.allclose(Q, total, rtol=1e-13, atol=0)


# ---------------------------------------------------------------------------------------------
# docs/theory.md 8.6 check 1: switch-off
# ---------------------------------------------------------------------------------------------
#: (case, moving) -> tip v, tip w at t = 0.5 and t = 1: static start, t_end = 1, 6 modes, dt = 1e-3,
#: computed by the code before the order option existed (commit 29ea295), default kernel.
BEFORE = {
    ("case5", "mass"): (9.60151128804556e-05, -0.022055846563215006, 0.0003527592736103982, -0.022153013383857948),
    ("case5", "load"): (9.601402117106431e-05, -0.02205584620832331, 0.0003526790827359927, -0.022152987194971867),
    ("case3", "mass"): (0.05611970462473271, -0.02684155694043884, 0.09613024506380598, -0.02465095166537878)}


@pytest.mark.parametrize("name, moving", list(BEFORE))
def test_order_1_is_the_linear_run_of_before(name, moving):
    case = dataclasses.replace(cases.get(name).with_options(start="static"), t_end=1.0)
    spec = RunSpec(case, "modal", n_modes=6, dt=1e-3, moving=moving, order=1)
    system = ModalSystem(case, 6, moving=moving, order=1)
    assert system.nonlinear(case.motion.evaluate([0.5])) is None and not system.lagged and not system.axial_inertia
    r = flexarm.run(spec)
    got = (r.tip_v[500], r.tip_w[500], r.tip_v[-1], r.tip_w[-1])
    assert np.allclose(got, BEFORE[name, moving], rtol=1e-12, atol=0)


@pytest.mark.parametrize("moving", ["mass", "load"])
def test_term_a_alone_is_k_minus_m_s_dd_gs(moving, rng):
    """A changes Kp and Kq by -m s'' Gs and nothing else (nothing for a moving load); no term is
    a force of the state then: forces of no term are zero."""
    case = cases.get("case5")
    s = rng.uniform(0.0, 2.0, 5)
    kin = random_kinematics(rng, s)
    on, off = (ModalSystem(case, 5, moving=moving, order=1, axial_inertia=chi) for chi in (True, False))
    b1, b0 = on.blocks(kin), off.blocks(kin)
    for name in ("M", "Cv", "C1", "K1", "K2", "Fp", "Fq"):
        assert np.array_equal(getattr(b1, name), getattr(b0, name))
    m = case.arm.m if moving == "mass" else 0.0
    change = -m * kin.dds[:, None, None] * partial_gram(on.basis, s)
    scale = np.max(np.abs(b0.Kp))
    for name in ("Kp", "Kq"):
        assert np.max(np.abs(getattr(b1, name) - getattr(b0, name) - change)) <= 1e-14 * scale
    x, v, a = (rng.normal(size=(5, 10)) for _ in range(3))
    assert np.all(higher_order.forces(on, kin, x, v, a, terms=()) == 0.0)


# ---------------------------------------------------------------------------------------------
# docs/theory.md 8.6 check 4: homogeneity, rest, the third order's static sag
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("moving", ["mass", "load"])
def test_homogeneity_and_rest(moving, rng):
    system = ModalSystem(cases.get("case5"), 6, moving=moving, order=3)
    kin = random_kinematics(rng, rng.uniform(0.0, 2.0, 4))
    x, v, a = (rng.uniform(-0.02, 0.02, (4, 12)) for _ in range(3))
    lam = 1.7
    for terms, degree in ((("P", "Y"), 2), (("P",), 2), (("Y",), 2), (("C1", "C2", "C3"), 3)):
        Q = higher_order.forces(system, kin, x, v, a, terms)
        a_scaled = lam * a if degree == 3 else 5 * a          # z'' enters only C3
        Q_lam = higher_order.forces(system, kin, lam * x, lam * v, a_scaled, terms)
        assert np.max(np.abs(Q_lam - lam**degree * Q)) <= 1e-13 * np.max(np.abs(Q_lam)) and np.any(Q != 0)
    # at rest (every rate and acceleration zero) P and Y vanish whatever the state
    assert np.all(higher_order.forces(system, kin.at_rest(), x, v, a, ("P", "Y")) == 0.0)
    assert np.all(higher_order.forces(system, kin, 0 * x, 0 * v, 0 * a) == 0.0)


def test_third_order_static_sag():
    """Case 5 at t = 0 (theta = 0, s = 0, full weight): the third order's sag is 2.1e-6 m above
    3.1's at the tip (docs/theory.md 8.6 check 4; Exudyn gives the same to 1e-8 m). Measured:
    2.13527e-6 m with 10 modes (2.13525e-6 with 8, 2.13529e-6 with 20); the second order's
    sag is 3.1's (Q = 0 at rest), exactly."""
    case = cases.get("case5").with_options(start="static")
    tip = {}
    for order in (1, 2, 3):
        system = ModalSystem(case, 10, order=order)
        x = system.static_state()
        tip[order] = x[10:] @ system._tip
        if order == 3:                      # an equilibrium of K x + F + C(x) = 0
            kin = case.motion.evaluate([0.0]).at_rest()
            ops = system.coefficients(kin)
            residual = ops.residual(x[None, :, None], np.zeros((1, 20, 1)))[0, :, 0]
            residual = residual + higher_order.forces(system, kin, x[None], 0 * x[None], 0 * x[None])[0]
            assert np.max(np.abs(residual)) <= 1e-12 * np.max(np.abs(ops.force(1.0)))
    assert tip[2] == tip[1]
    assert abs((tip[3] - tip[1]) - 2.1e-6) <= 0.05e-6


# ---------------------------------------------------------------------------------------------
# The step's force, the lag, rate steps
# ---------------------------------------------------------------------------------------------
def _block_bytes(system, kin):
    """The bytes of the step's pieces of one time (blocks of k times: k times this)."""
    return sum(y.nbytes for y in higher_order.layout(higher_order.kinematics(system, protocol.rows(kin, 0, 1))))


def test_the_systems_step_force_is_forces_time_by_time(rng, monkeypatch):
    """ModalSystem.nonlinear's per-step callable, its kinematics computed a block at a time (blocks
    of 3 times here), is :func:`higher_order.forces` time by time."""
    case = cases.get("case5")
    system = ModalSystem(case, 5, order=3)
    kin = random_kinematics(rng, rng.uniform(0.0, 2.0, 8))
    monkeypatch.setattr(protocol, "BLOCK_BYTES", 3 * _block_bytes(system, kin))
    x, v, a = (rng.uniform(-0.02, 0.02, (8, 10)) for _ in range(3))
    want = higher_order.forces(system, kin, x, v, a)
    force = system.nonlinear(kin)
    for i in (0, 4, 2, 7, 3):                                # out of order: blocks recomputed
        assert np.allclose(force(i, x[i], v[i], a[i]), want[i], rtol=1e-14, atol=1e-14 * np.max(np.abs(want)))
    assert ModalSystem(case, 5, order=2).nonlinear(kin)(5, x[5], v[5], a[5]).shape == (10,)


#: Bases of the compiled step's check: 10 cantilever modes (the runs'), the 2-function polynomial
#: basis of test_derivation.py, and Hermite elements (breakpoints: the rule on [0, s] cut there).
STEP_BASES = {"cantilever": lambda L: CantileverModes(10, L), "polynomial": PolynomialBasis,
              "hermite": lambda L: Hermite(L, 2)}


@pytest.mark.parametrize("variant", ["mass", "load", "weightless", "no A"])
@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("which", list(STEP_BASES))
def test_the_compiled_step_is_forces(which, order, variant, rng, monkeypatch):
    """The per-step callable (:func:`higher_order.stepper`: the compiled
    :func:`~flexarm.modal.kernels.step_force` on kinematics computed in blocks of 3 times) is
    :func:`higher_order.forces` (the same step on the kinematics of all the times at once) at
    random kinematics and states, for the order's terms and every single term, the parts beam,
    mass and both: to 1e-13 of the largest entry at each time, times visited out of order (the
    blocks recomputed). Measured: <= 1.6e-15 (the pieces of a block of 3 times and of all 7
    differ in round-off: the basis's values and Gram matrices evaluated in other batches)."""
    case = cases.get("case5")
    if variant == "weightless":
        case = case.with_options(beam_weight=False)
    system = ModalSystem(case, moving="load" if variant == "load" else "mass", basis=STEP_BASES[which](case.arm.L),
                         order=order, axial_inertia=variant != "no A")
    nt, n_dof = 7, system.n_dof
    kin = random_kinematics(rng, rng.uniform(0.0, case.arm.L, nt))
    X, V, A = (rng.uniform(-0.02, 0.02, (nt, n_dof)) for _ in range(3))
    monkeypatch.setattr(protocol, "BLOCK_BYTES", 3 * _block_bytes(system, kin))   # blocks of 3 times
    for terms in [None] + [(term,) for term in TERMS]:
        for parts in [("beam",), ("mass",), ("beam", "mass")]:
            want = higher_order.forces(system, kin, X, V, A, terms, parts)
            force = higher_order.stepper(system, kin, terms, parts)
            for i in (0, 4, 2, 6, 3, 1, 5):
                got = force(i, X[i], V[i], A[i])
                scale = np.max(np.abs(want[i]))
                assert got.shape == (n_dof,)
                assert np.max(np.abs(got - want[i])) <= 1e-13 * scale, (terms, parts, i)
                assert scale > 0 or np.all(got == 0.0)


@pytest.mark.parametrize("which", list(STEP_BASES))
def test_the_compiled_step_is_the_interpreted_one(which, rng):
    """:func:`~flexarm.modal.kernels.step_force` compiled (numba, free to reassociate sums) is the
    same function run by Python (``compiled=False``), for every term and part, at random
    kinematics and states: to 1e-13 of the largest entry at each time. Measured: <= 1.7e-15."""
    case = cases.get("case5")
    system = ModalSystem(case, basis=STEP_BASES[which](case.arm.L), order=3)
    kin = random_kinematics(rng, rng.uniform(0.0, case.arm.L, 2))
    X, V, A = (rng.uniform(-0.02, 0.02, (2, system.n_dof)) for _ in range(3))
    for term in TERMS:
        for part in ("beam", "mass"):
            want = higher_order.forces(system, kin, X, V, A, (term,), (part,), compiled=False)
            got = higher_order.forces(system, kin, X, V, A, (term,), (part,))
            scale = np.max(np.abs(want), axis=1, keepdims=True)
            assert np.all(np.abs(got - want) <= 1e-13 * scale), (term, part)
            assert np.any(scale > 0) or (term, part) == ("C1", "mass")


@pytest.mark.parametrize("name, start, moving", [("case3", "static", "mass"), ("case3", "straight", "load"),
                                                 ("case5", "static", "mass")])
def test_order_3_runs_as_with_the_interpreted_force(name, start, moving, monkeypatch):
    """A run of order 3 (the third order's static start, the velocity jump of case3's rate steps
    at t = 0, the lagged steps) with the compiled per-step force is the run with the same force
    run by Python (:func:`higher_order.stepper` with ``compiled=False``: no fastmath). Measured:
    <= 2e-16 relative."""
    case = dataclasses.replace(cases.get(name).with_options(start=start), t_end=0.1)
    spec = RunSpec(case, "modal", order=3, moving=moving)
    compiled = flexarm.run(spec)
    monkeypatch.setattr(higher_order, "stepper", functools.partial(higher_order.stepper, compiled=False))
    reference = flexarm.run(spec)
    for c in ("tip_v", "tip_w"):
        a, b = getattr(compiled, c), getattr(reference, c)
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(b))


#: The lagged step against the fixed point (docs/theory.md 8.5): THEORY's measured bounds (tip, m,
#: the whole of case5), the margin on them, and the window run here (the whole case takes minutes:
#: measured on it, 7.9e-11 m at order 2 and 1.7e-8 m at order 3). On the window: 2.5e-14 and
#: 1.0e-10 m; the difference falls like dt^2 at order 2 (the predictor's velocity is O(dt^2) off)
#: and like dt at order 3 (C3 takes z'' = a_n). Q taken at the step's start instead of the
#: predictor gives 1.2e-11 m and a dt^1 fall at order 2.
LAG_BOUND, LAG_MARGIN, LAG_WINDOW = {2: 1.4e-9, 3: 1.9e-7}, 2.0, 0.1


@pytest.mark.parametrize("order, rate", [(2, 4.0), (3, 2.0)])
def test_the_lag_against_the_fixed_point(order, rate):
    case = dataclasses.replace(cases.get("case5").with_options(start="static"), t_end=LAG_WINDOW)
    diff = {}
    for dt in (1e-4, 2e-4):
        lag, fixed = (flexarm.run(RunSpec(case, "modal", n_modes=10, dt=dt, order=order, fixed_point=fp))
                      for fp in (False, True))
        diff[dt] = max(np.max(np.abs(lag.tip_v - fixed.tip_v)), np.max(np.abs(lag.tip_w - fixed.tip_w)))
    assert diff[1e-4] <= LAG_MARGIN * LAG_BOUND[order]
    assert abs(diff[2e-4] / diff[1e-4] / rate - 1) < 0.1


def test_rate_steps_at_order_2_are_the_limit_of_ramps():
    """Case 3 (static start, the first 0.2 s, 5 modes): ramps of the t = 0 rate step over tau ->
    0 give the order-2 effect (order 2 minus order 1) of the jump, which includes Q's impulse
    (docs/theory.md 8.5 step 4). Measured: the effect of the ramps is 1.38e-5, 7.0e-6 m off
    at tau = 4, 2 ms (first order in tau); extrapolated linearly to tau = 0 it is 7.1e-7 m off
    the jump, and 6.9e-6 m off a jump without Q's impulse (which is 6.3e-6 m off the jump)."""
    base = cases.get("case3").with_options(start="static")
    t = np.linspace(0.0, 0.2, 201)

    def tips(case, order, jump_without_q=False):
        spec = RunSpec(dataclasses.replace(case, t_end=0.2), "modal", n_modes=5, dt=2e-4, order=order)
        system = ModalSystem(spec.case, 5, order=order)
        if jump_without_q:                  # the jump of the linear terms and A only
            system.velocity_jump = ModalSystem(spec.case, 5, order=1, axial_inertia=True).velocity_jump
        r = run_system(spec, system)
        return np.stack([np.interp(t, r.t, r.tip_v), np.interp(t, r.t, r.tip_w)])

    linear = tips(base, 1)
    jump, jump_without_q = tips(base, 2) - linear, tips(base, 2, True) - linear
    taus = (0.008, 0.004, 0.002)
    ramps = [tips(base.with_options(ramp=tau), 2) - tips(base.with_options(ramp=tau), 1) for tau in taus]
    off = [np.max(np.abs(r - jump)) for r in ramps]
    assert all(1.8 < a / b < 2.2 for a, b in zip(off, off[1:]))            # first order in tau
    limit = 2 * ramps[2] - ramps[1]                                        # linear extrapolation to tau = 0
    impulse = np.max(np.abs(jump_without_q - jump))                         # what Q's impulse does
    to_jump, to_jump_without_q = np.max(np.abs(limit - jump)), np.max(np.abs(limit - jump_without_q))
    assert to_jump < 0.25 * impulse and to_jump < 0.25 * to_jump_without_q


def test_refused_terms():
    case = cases.get("case5")
    system = ModalSystem(case, 3, order=2)
    kin, x = case.motion.evaluate([1.0]), np.zeros((1, 6))
    with pytest.raises(ParameterError, match="subset"):
        higher_order.forces(system, kin, x, x, x, terms=("Q",))
    with pytest.raises(ParameterError, match="subset"):
        higher_order.forces(system, kin, x, x, x, parts=("tip",))
    arm = dataclasses.replace(case.arm, I_y=2 * case.arm.I_z)
    planes = ModalSystem(dataclasses.replace(case, arm=arm), 3, order=2)
    assert np.all(higher_order.forces(planes, kin, x, x, x, terms=("P", "Y", "C2", "C3")) == 0.0)
    with pytest.raises(ParameterError, match="EI_y != EI_z"):
        higher_order.forces(planes, kin, x, x, x, terms=("C1",))
