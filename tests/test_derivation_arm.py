"""docs/theory.md section 9 (the arm of your own) against its sympy derivation (derivation_arm.py).

(a) With every new property off, the derived equations are the implementation's
    :func:`flexarm.modal.matrices.blocks` (consistent formulation), as test_derivation.py checks;
    with the hub radius, the tip body and both dampings on (the stretch ignored), too.
(b) With every property on, the derived equations are the Galerkin matrices of section 9, evaluated
    here by :func:`section9_blocks`, an independent numpy transcription of the section's formulas:
    a slip in the section shows as a disagreement.
(c) Checks that could fail: the axial force that the derivation finds through the foreshortening
    has the hub-radius share ``rho A W^2 r_h (L - x)`` and the tip's ``M_t (W^2 (r_h + L) - g S)``;
    the couplings of the stretch are gyroscopic; the azimuth drops out; the transcription, on a
    larger basis, gives the published frequencies of a spinning cantilever (chordwise with the
    stretch, Hamza-Cherif and Houmat; tests/data/arm_references.toml) and the frequencies of
    section 9.3's continuum equations and tip conditions (hub radius, tip body), solved by shooting.
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import derivation_arm as D
from flexarm.arm import Arm, Formulation
from flexarm.arm.motion import Kinematics
from flexarm.modal.basis import integrals
from flexarm.modal.matrices import blocks
from test_derivation import PolynomialBasis

REFERENCES = tomllib.loads((Path(__file__).parent / "data" / "arm_references.toml").read_text())
RTOL = 1e-10    # relative to the largest entry of a block; measured: <= 2e-14 on every block (1.6e-15 with
                # every property on in the implementation's)


def _gauss(a, b, n=64):
    """Gauss-Legendre points and weights on [a, b] (exact for polynomials of degree < 2n)."""
    t, w = np.polynomial.legendre.leggauss(n)
    return (a + b) / 2 + (b - a) / 2 * t, (b - a) / 2 * w


def _gram(fa, fb, w):
    """int fa^T fb dx by the quadrature: fa (m, n_a), fb (m, n_b), weights (m,) -> (n_a, n_b)."""
    return (fa * w[:, None]).T @ fb


# ---------------------------------------------------------------------------------------------
# (b) The Galerkin matrices of docs/theory.md 9.4, transcribed
# ---------------------------------------------------------------------------------------------
def section9_blocks(phi, chi, P, k, moving="mass", beam_weight=True, drive=True):
    """The matrices of docs/theory.md 9.4 at one state, keyed as derivation_arm.BLOCK_KEYS.

    phi, chi: bending and axial bases (clamped: phi(0) = phi'(0) = 0, chi(0) = 0); P: dict of
    derivation_arm.PARAM_NAMES; k: dict of the state (s, ds, dds, alpha, dalpha, ddalpha, theta,
    dtheta, ddtheta). ``drive=False``: the mass tied to the arm (its m s'' loads [0, s]).
    """
    rA, EIy, EIz, EA, g, L = P["rhoA"], P["EIy"], P["EIz"], P["EA"], P["g"], P["L"]
    rh, Mt, Jt, tau, c = P["rh"], P["Mt"], P["Jt"], P["tau"], P["c"]
    m_i = P["m"] if moving == "mass" else 0.0          # the mass's inertia (3.4)
    m_g = P["m"]                                       # its weight
    g_b = g if beam_weight else 0.0                    # the beam's weight (3.5)
    s, ds, dds = k["s"], k["ds"], k["dds"]
    da, dda, dth, ddth = k["dalpha"], k["ddalpha"], k["dtheta"], k["ddtheta"]
    S, Cs = np.sin(k["theta"]), np.cos(k["theta"])
    W2 = dth**2 + da**2 * Cs**2                        # Wa^2
    ev = 2 * da * dth * S - dda * Cs                   # e_v
    ew = da**2 * S * Cs + ddth                         # e_w
    kvw, kwv = dda * S + 2 * da * dth * Cs, -dda * S   # K1, K2 factors
    eu_v, eu_w = dda * Cs, da**2 * S * Cs - ddth       # the axial row's factors on v, w

    xg, wg = _gauss(0.0, L)
    F0, F1, F2 = phi.evaluate(xg)
    X0, X1, _ = chi.evaluate(xg)
    Phi0, Phi2, B = _gram(F0, F0, wg), _gram(F2, F2, wg), _gram(F0, X0, wg)
    Phi1, Phix = F0.T @ wg, F0.T @ (wg * xg)
    Chi0, Chi1 = _gram(X0, X0, wg), _gram(X1, X1, wg)
    Xc, Xx = X0.T @ wg, X0.T @ (wg * xg)
    # the axial force Fx (9.2), tension positive, and G[Fx] = int Fx phi'^T phi'
    Fx = (rA * (W2 * (rh * (L - xg) + (L**2 - xg**2) / 2) - g_b * S * (L - xg))
          + Mt * (W2 * (rh + L) - g * S))
    xs, ws = _gauss(0.0, s)
    Fs = phi.evaluate(xs)[1]
    G = _gram(F1, F1, wg * Fx) + (m_i * W2 * (rh + s) - m_g * g * S
                                  - (0.0 if drive else m_i * dds)) * _gram(Fs, Fs, ws)
    f, f1, f2 = (a[0] for a in phi.evaluate(s))
    h, h1, h2 = (a[0] for a in chi.evaluate(s))
    fL, gL, _ = (a[0] for a in phi.evaluate(L))
    hL, kL, _ = (a[0] for a in chi.evaluate(L))
    o = np.outer
    Mb, Mm, Mtip, Jrot = rA * Phi0, m_i * o(f, f), Mt * o(fL, fL), Jt * o(gL, gL)
    Bm = rA * B + m_i * o(f, h) + Mt * o(fL, hL)             # n x na: beam, mass and tip shares
    Mu = rA * Chi0 + m_i * o(h, h) + Mt * o(hL, hL)
    ff1, ff2 = o(f, f1), o(f, f2)
    out = {}
    # inertia
    out[("p", "p", 2)] = out[("q", "q", 2)] = Mb + Mm + Mtip + Jrot
    out[("a", "a", 2)] = Mu
    # rates: the mass's Coriolis, damping, gyroscopic couplings
    out[("p", "p", 1)] = 2 * m_i * ds * ff1 + tau * EIz * Phi2 + c * Phi0
    out[("q", "q", 1)] = 2 * m_i * ds * ff1 + tau * EIy * Phi2 + c * Phi0
    out[("p", "q", 1)] = 2 * da * S * (Mb + Mm + Mtip + Jrot)
    out[("q", "p", 1)] = -out[("p", "q", 1)]
    out[("p", "a", 1)] = -2 * da * Cs * Bm
    out[("a", "p", 1)] = 2 * da * Cs * Bm.T
    out[("q", "a", 1)] = 2 * dth * Bm
    out[("a", "q", 1)] = -2 * dth * Bm.T
    out[("a", "a", 1)] = 2 * m_i * ds * o(h, h1) + tau * EA * Chi1
    # stiffness
    K_s = m_i * (dds * ff1 + ds**2 * ff2)
    out[("p", "p", 0)] = (EIz * Phi2 + G - da**2 * (Mb + Mm + Mtip) + K_s + Jt * (W2 - da**2) * o(gL, gL))
    out[("q", "q", 0)] = (EIy * Phi2 + G - (da**2 * S**2 + dth**2) * (Mb + Mm + Mtip) + K_s
                          + Jt * (W2 - da**2 * S**2 - dth**2) * o(gL, gL))
    out[("p", "q", 0)] = kvw * (Mb + Mm + Mtip + Jrot) + 2 * m_i * da * ds * S * ff1
    out[("q", "p", 0)] = kwv * (Mb + Mm + Mtip + Jrot) - 2 * m_i * da * ds * S * ff1
    out[("p", "a", 0)] = ev * Bm - 2 * m_i * da * Cs * ds * o(f, h1) - Jt * ev * o(gL, kL)
    out[("q", "a", 0)] = ew * Bm + 2 * m_i * dth * ds * o(f, h1) - Jt * ew * o(gL, kL)
    out[("a", "p", 0)] = eu_v * Bm.T + 2 * m_i * da * Cs * ds * o(h, f1) - Jt * ev * o(kL, gL)
    out[("a", "q", 0)] = eu_w * Bm.T - 2 * m_i * dth * ds * o(h, f1) - Jt * ew * o(kL, gL)
    out[("a", "a", 0)] = EA * Chi1 - W2 * Mu + m_i * (dds * o(h, h1) + ds**2 * o(h, h2))
    # the mass's inertia cross terms between p, q and a vanish: no (p, q, 2), (p, a, 2), ...
    for r_ in "pqa":
        for c_ in "pqa":
            if r_ != c_:
                shape = (phi.n if r_ in "pq" else chi.n, phi.n if c_ in "pq" else chi.n)
                out[(r_, c_, 2)] = np.zeros(shape)
    # forcing
    out[("p", None, None)] = (rA * ev * (Phix + rh * Phi1) + m_i * (ev * (rh + s) - 2 * ds * da * Cs) * f
                              + Mt * ev * (rh + L) * fL + Jt * ev * gL)
    out[("q", None, None)] = (rA * (ew * (Phix + rh * Phi1) + g_b * Cs * Phi1)
                              + (m_i * (ew * (rh + s) + 2 * ds * dth) + m_g * g * Cs) * f
                              + Mt * (ew * (rh + L) + g * Cs) * fL + Jt * ew * gL)
    out[("a", None, None)] = (rA * (g_b * S * Xc - W2 * (Xx + rh * Xc))
                              + (m_g * g * S - m_i * W2 * (rh + s) + (0.0 if drive else m_i * dds)) * h
                              + Mt * (g * S - W2 * (rh + L)) * hL)
    return out


# ---------------------------------------------------------------------------------------------
# States and parameters
# ---------------------------------------------------------------------------------------------
def random_params(seed, **fixed):
    r = np.random.default_rng(seed)
    P = dict(zip(D.PARAM_NAMES, r.uniform(0.5, 2.5, len(D.PARAM_NAMES))))
    P.update(fixed)
    return P


def random_state(seed, L):
    r = np.random.default_rng(100 + seed)
    u = lambda lo, hi: float(r.uniform(lo, hi))
    return dict(s=u(0.1 * L, 0.9 * L), ds=u(-2, 2), dds=u(-3, 3), alpha=u(-np.pi, np.pi),
                dalpha=u(-2, 2), ddalpha=u(-3, 3), theta=u(-np.pi / 2, np.pi / 2),
                dtheta=u(-2, 2), ddtheta=u(-3, 3))


def block_errors(a, b, keys=None):
    """max |a - b| / max(|a|, |b|) per block; 0 where both are 0."""
    out = {}
    for key in keys or a:
        x, y = np.asarray(a[key], float), np.asarray(b[key], float)
        scale = max(np.abs(x).max(initial=0.0), np.abs(y).max(initial=0.0))
        out[key] = float(np.abs(x - y).max(initial=0.0) / scale) if scale > 0 else 0.0
    return out


PHI = lambda L: PolynomialBasis(L, D.COEFFS)
CHI = lambda L: PolynomialBasis(L, D.AXIAL)
VARIANTS = [("mass", True, True), ("load", True, True), ("mass", False, True), ("mass", True, False)]
SEEDS = [1, 2, 3]


# ---------------------------------------------------------------------------------------------
# The derivation itself
# ---------------------------------------------------------------------------------------------
def test_the_derived_equations_are_exactly_linear_and_the_azimuth_drops_out():
    """Every piece's equations are exactly (linear in p, q, a and their rates) + forcing, and no
    block contains sin(alpha) or cos(alpha) after sin^2 + cos^2 = 1 (gravity is along Z)."""
    _, remainders, symbolic = D.piece_blocks()
    Sa, Ca, _, _ = D.derivation()["trig"]
    for name in D.PIECES:
        assert all(r == 0 for r in remainders[name]), name
        for key, mat in symbolic[name].items():
            assert not (mat.free_symbols & {Sa, Ca}), (name, key)


def test_the_numpy_bases_are_the_sympy_bases():
    L = 1.7
    x = sp.Symbol("x")
    pts = np.array([0.0, 0.31, 1.1, L])
    for coeffs, basis in ((D.COEFFS, PHI(L)), (D.AXIAL, CHI(L))):
        funcs = [sum(sp.Integer(c) * (x / L) ** k for k, c in enumerate(row)) for row in coeffs]
        got = basis.evaluate(pts)
        for k in range(3):
            want = np.array([[float(sp.diff(f, x, k).subs(x, xp)) for f in funcs] for xp in pts])
            assert np.allclose(got[k], want, rtol=1e-14, atol=1e-14)
        assert np.all(got[0][0] == 0)


# ---------------------------------------------------------------------------------------------
# (a) the implementation's blocks: every new property off, and every property on
# ---------------------------------------------------------------------------------------------
def _arm(P):
    """The Arm of derivation parameters P (E = EI_z, rho = rho A, A = I_z = 1)."""
    return Arm(E=P["EIz"], rho=P["rhoA"], A=1.0, I_y=P["EIy"] / P["EIz"], I_z=1.0, L=P["L"], m=P["m"], g=P["g"],
               hub_radius=P["rh"], tip_mass=P["Mt"], tip_inertia=P["Jt"], structural_damping=P["tau"],
               viscous_damping=P["c"])


def _within_the_arm(P):
    """P with the tip inertia a body's, J_t <= M_t L^2 (the Arm refuses more: docs/theory.md 9.5)."""
    return {**P, "Jt": min(P["Jt"], 0.5 * P["Mt"] * P["L"] ** 2)}


def _project(P, k, moving, beam_weight, axial_inertia, formulation="consistent"):
    arm = _arm(P)
    kin = Kinematics(**{n: np.array([k[n]]) for n in ("s", "ds", "dds", "alpha", "dalpha",
                                                      "ddalpha", "theta", "dtheta", "ddtheta")})
    basis = PHI(P["L"])
    b = blocks(basis, integrals(basis), arm, kin, Formulation.parse(formulation), moving=moving,
               beam_weight=beam_weight, axial_inertia=axial_inertia)
    z = np.zeros_like(b.M[0])
    return {("p", "p", 2): b.M[0], ("p", "p", 1): b.Cv[0], ("p", "p", 0): b.Kp[0],
            ("p", "q", 2): z, ("p", "q", 1): b.C1[0], ("p", "q", 0): b.K1[0], ("p", None, None): b.Fp[0],
            ("q", "q", 2): b.M[0], ("q", "q", 1): b.Cw[0], ("q", "q", 0): b.Kq[0],
            ("q", "p", 2): z, ("q", "p", 1): -b.C1[0], ("q", "p", 0): b.K2[0], ("q", None, None): b.Fq[0]}


OFF = dict(rh=0.0, Mt=0.0, Jt=0.0, tau=0.0, c=0.0)


@pytest.mark.parametrize("properties", ["off", "on"])
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("moving,beam_weight,drive", VARIANTS, ids=str)
def test_the_derivation_is_the_implementation(properties, seed, moving, beam_weight, drive):
    """The stretch ignored (a = 0), the derived p- and q-equations equal blocks(..., consistent)
    for the moving mass, the moving load, the weightless arm and the mass tied to the arm
    (axial_inertia, section 8's term A): with every new property off (r_h = 0, M_t = J_t = 0,
    tau = c = 0), and on, at random values (EI_y != EI_z, so Cw is not Cv)."""
    P = random_params(seed, **OFF) if properties == "off" else _within_the_arm(random_params(seed))
    k = random_state(seed, P["L"])
    evaluate, _, _ = D.piece_blocks()
    derived = evaluate(P, k, D.pieces_for(moving, beam_weight, drive))
    project = _project(P, k, moving, beam_weight, axial_inertia=not drive)
    errors = block_errors(derived, project, keys=list(project))
    bad = {key: e for key, e in errors.items() if not e <= RTOL}
    assert not bad, f"blocks disagreeing with the derivation: {bad}"


def _slipped(project, P, k):
    """Copies of the implementation's blocks, each with one deliberate slip: {name: (blocks, key)}."""
    basis = PHI(P["L"])
    xg, wg = _gauss(0.0, P["L"])
    F1 = basis.evaluate(xg)[1]
    fL, gL, _ = (a[0] for a in basis.evaluate(P["L"]))
    W2 = k["dtheta"] ** 2 + k["dalpha"] ** 2 * np.cos(k["theta"]) ** 2
    ev = 2 * k["dalpha"] * k["dtheta"] * np.sin(k["theta"]) - k["ddalpha"] * np.cos(k["theta"])
    changes = {
        "the tip's pull dropped from Fx": (("p", "p", 0), -P["Mt"] * W2 * (P["rh"] + P["L"]) * _gram(F1, F1, wg)),
        "the hub's share of Fx as r_h L": (("q", "q", 0), P["rhoA"] * W2 * P["rh"] * _gram(F1, F1, wg * xg)),
        "the propeller moment dropped": (("q", "q", 0), -P["Jt"] * (W2 - k["dalpha"] ** 2 * np.sin(k["theta"]) ** 2
                                                                      - k["dtheta"] ** 2) * np.outer(gL, gL)),
        "the tip's rotary inertia out of M": (("p", "p", 2), -P["Jt"] * np.outer(gL, gL)),
        "the tip's tilt moment dropped from Fp": (("p", None, None), -P["Jt"] * ev * gL),
        "the hub radius dropped from the tip's Euler force": (("p", None, None), -P["Mt"] * ev * P["rh"] * fL),
    }
    out = {name: ({**project, key: project[key] + change}, key) for name, (key, change) in changes.items()}
    out["Cw with the v-plane's EI_z"] = ({**project, ("q", "q", 1): project[("p", "p", 1)]}, ("q", "q", 1))
    return out


def test_the_comparison_with_the_implementation_can_fail():
    """(a) compares blocks that carry the new terms: the derivation with every property on leaves
    the implementation's with any one of them off, and a copy of the implementation's blocks with
    one deliberate slip (a share of Fx, a tip term, the planes' damping) disagrees with it."""
    evaluate, _, _ = D.piece_blocks()
    P = _within_the_arm(random_params(1))
    k = random_state(1, P["L"])
    derived = evaluate(P, k, D.pieces_for())
    for off, hit in (({"rh": 0.0}, ("p", "p", 0)), ({"Mt": 0.0, "Jt": 0.0}, ("p", "p", 2)),
                     ({"Jt": 0.0}, ("q", "q", 2)), ({"tau": 0.0}, ("q", "q", 1)), ({"c": 0.0}, ("p", "p", 1))):
        project = _project({**P, **off}, k, "mass", True, False)
        assert block_errors(derived, project, keys=[hit])[hit] > 1e-3, off
    project = _project(P, k, "mass", True, False)
    assert max(block_errors(derived, project, keys=list(project)).values()) <= RTOL
    for name, (slipped, key) in _slipped(project, P, k).items():
        assert block_errors(derived, slipped, keys=[key])[key] > 1e-3, name


@pytest.mark.parametrize("formulation", ["paper", "paper+E1", "paper+E2", "paper+E3+E4", "consistent-E5"])
def test_the_tip_body_and_the_damping_enter_every_formulation_alike(formulation):
    """docs/theory.md 9.5: the tip body's inertia, rotary terms and forcing and the damping are
    those of 9.4 in every formulation; what the tip adds to a formulation's blocks (at r_h = 0, so
    that E3 and E4 act on no new share but the tip's pull, whose E4 factor is removed here) is what
    it adds to the consistent ones, to round-off (measured <= 1e-15)."""
    P = _within_the_arm(random_params(3, rh=0.0))
    k = {**random_state(3, P["L"]), "dtheta": 0.0}           # Wa^2 = alpha'^2 cos^2: E4 differs
    added = {}
    for form in (formulation, "consistent"):
        on, off = _project(P, k, "mass", True, False, form), _project({**P, **OFF}, k, "mass", True, False, form)
        added[form] = {key: on[key] - off[key] for key in on}
    basis = PHI(P["L"])
    xg, wg = _gauss(0.0, P["L"])
    F1 = basis.evaluate(xg)[1]
    if not Formulation.parse(formulation).E4:     # the printed factor alpha'^2 in the tip's pull
        pull = P["Mt"] * (P["L"] * k["dalpha"] ** 2 * np.sin(k["theta"]) ** 2) * _gram(F1, F1, wg)
        for key in (("p", "p", 0), ("q", "q", 0)):
            added[formulation][key] = added[formulation][key] - pull
    errors = block_errors(added[formulation], added["consistent"])
    assert max(errors.values()) <= 1e-12, errors


# ---------------------------------------------------------------------------------------------
# (b) every property on: section 9's Galerkin matrices
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("moving,beam_weight,drive", VARIANTS, ids=str)
def test_section9_matrices_are_the_derived_equations(seed, moving, beam_weight, drive):
    """Every block and forcing of section 9.4 (all four properties, random values) equals the
    derivation's, for every variant."""
    P = random_params(seed)
    k = random_state(seed, P["L"])
    evaluate, _, _ = D.piece_blocks()
    derived = evaluate(P, k, D.pieces_for(moving, beam_weight, drive))
    mine = section9_blocks(PHI(P["L"]), CHI(P["L"]), P, k, moving, beam_weight, drive)
    errors = block_errors(derived, mine, keys=list(D.BLOCK_KEYS))
    bad = {key: e for key, e in errors.items() if not e <= RTOL}
    assert not bad, f"section 9 disagreeing with the derivation: {bad}"


@pytest.mark.parametrize("slip", ["hub Fx", "tip rotary stiffness", "axial Coriolis sign",
                                  "Kelvin-Voigt plane"])
def test_the_comparison_with_section9_detects_a_slip(slip):
    """A slip in the transcription (one term's factor or sign) is caught."""
    P = random_params(2)
    k = random_state(2, P["L"])
    evaluate, _, _ = D.piece_blocks()
    derived = evaluate(P, k, D.pieces_for())
    if slip == "hub Fx":            # r_h (L - x) read as r_h L in Fx
        mine = section9_blocks(PHI(P["L"]), CHI(P["L"]), P, k)
        W2 = k["dtheta"] ** 2 + k["dalpha"] ** 2 * np.cos(k["theta"]) ** 2
        xg, wg = _gauss(0.0, P["L"])
        F1 = PHI(P["L"]).evaluate(xg)[1]
        mine[("p", "p", 0)] = mine[("p", "p", 0)] + P["rhoA"] * W2 * P["rh"] * _gram(F1, F1, wg * xg)
        key = ("p", "p", 0)
    elif slip == "tip rotary stiffness":     # the propeller term J_t W^2 dropped
        mine = section9_blocks(PHI(P["L"]), CHI(P["L"]), P, k)
        gL = PHI(P["L"]).evaluate(P["L"])[1][0]
        W2 = k["dtheta"] ** 2 + k["dalpha"] ** 2 * np.cos(k["theta"]) ** 2
        mine[("q", "q", 0)] = mine[("q", "q", 0)] - P["Jt"] * W2 * np.outer(gL, gL)
        key = ("q", "q", 0)
    elif slip == "axial Coriolis sign":
        mine = section9_blocks(PHI(P["L"]), CHI(P["L"]), P, k)
        mine[("a", "p", 1)] = -mine[("a", "p", 1)]
        key = ("a", "p", 1)
    else:                            # tau EI_y in the v-plane
        swapped = section9_blocks(PHI(P["L"]), CHI(P["L"]), {**P, "EIz": P["EIy"]}, k)
        mine = {**section9_blocks(PHI(P["L"]), CHI(P["L"]), P, k), ("p", "p", 1): swapped[("p", "p", 1)]}
        key = ("p", "p", 1)
    assert block_errors(derived, mine, keys=[key])[key] > 1e-3


# ---------------------------------------------------------------------------------------------
# (c) the physics of the derivation
# ---------------------------------------------------------------------------------------------
def _symbolic_total(key):
    _, _, symbolic = D.piece_blocks()
    return sum((symbolic[name][key] for name in D.PIECES), sp.zeros(*symbolic["T_beam"][key].shape))


def _jet(name, order):
    return D.derivation()["jets"][name][order]


def test_the_hub_radius_share_of_the_axial_force():
    """d Kp / d r_h = W^2 (rho A int (L - x) phi'^T phi' + m int_0^s phi'^T phi' + M_t int_0^L
    phi'^T phi'): the hub radius adds rho A W^2 r_h (L - x) to Fx, and W^2 r_h to the pull of the
    mass and of the tip; nothing else of Kp (or of Kq) depends on r_h."""
    rhoA, EIy, EIz, EA, m, g, L, rh, Mt, Jt, tau, c = D.PARAMS
    St, Ct = D.derivation()["trig"][2:]
    x = sp.Symbol("x")
    s0, a1, t1 = _jet("s", 0), _jet("alpha", 1), _jet("theta", 1)
    W2 = t1**2 + a1**2 * Ct**2
    dphi = [sp.diff(sum(sp.Integer(cf) * (x / L) ** k for k, cf in enumerate(row)), x) for row in D.COEFFS]
    gram = lambda wgt, b: sp.Matrix(D.N, D.N, lambda i, j: sp.integrate(wgt * dphi[i] * dphi[j], (x, 0, b)))
    want = W2 * (rhoA * gram(L - x, L) + m * gram(1, s0) + Mt * gram(1, L))
    St_, Ct_ = D.derivation()["trig"][2:]
    for key in (("p", "p", 0), ("q", "q", 0)):
        got = sp.diff(_symbolic_total(key), rh)
        diff = (got - want).applyfunc(lambda e: D._pythagoras(e, (St_, Ct_)))
        assert diff == sp.zeros(D.N, D.N), key


def test_the_tip_mass_pulls_the_whole_arm():
    """d Kp / d M_t = (W^2 (r_h + L) - g S) int_0^L phi'^T phi' - alpha'^2 phi(L)^T phi(L): the tip
    mass adds M_t (W^2 (r_h + L) - g S) to Fx at every x, besides its own softening in the turning
    frame."""
    rhoA, EIy, EIz, EA, m, g, L, rh, Mt, Jt, tau, c = D.PARAMS
    St, Ct = D.derivation()["trig"][2:]
    x = sp.Symbol("x")
    a1, t1 = _jet("alpha", 1), _jet("theta", 1)
    W2 = t1**2 + a1**2 * Ct**2
    phis = [sum(sp.Integer(cf) * (x / L) ** k for k, cf in enumerate(row)) for row in D.COEFFS]
    dphi = [sp.diff(f, x) for f in phis]
    gram = sp.Matrix(D.N, D.N, lambda i, j: sp.integrate(dphi[i] * dphi[j], (x, 0, L)))
    fL = sp.Matrix([f.subs(x, L) for f in phis])
    want = (W2 * (rh + L) - g * St) * gram - a1**2 * fL * fL.T
    got = sp.diff(_symbolic_total(("p", "p", 0)), Mt)
    diff = (got - want).applyfunc(lambda e: D._pythagoras(e, (St, Ct)))
    assert diff == sp.zeros(D.N, D.N)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_couplings_of_the_stretch_are_gyroscopic(seed):
    """With the mass at rest on the arm (s' = 0) every rate coupling between different families is
    skew (C_pa = -C_ap^T, C_qa = -C_aq^T, C_pq = -C_qp^T): the Coriolis forces do no work."""
    evaluate, _, _ = D.piece_blocks()
    P = random_params(seed)
    k = {**random_state(seed, P["L"]), "ds": 0.0}
    b = evaluate(P, k)
    for r_, c_ in (("p", "a"), ("q", "a"), ("p", "q")):
        C, Ct = b[(r_, c_, 1)], b[(c_, r_, 1)]
        assert np.abs(C + Ct.T).max() <= 1e-12 * np.abs(C).max(), (r_, c_)
        assert np.abs(C).max() > 1e-3


# ---------------------------------------------------------------------------------------------
# (c) section 9 on a larger basis against published frequencies
# ---------------------------------------------------------------------------------------------
class LegendreBasis:
    """phi_k = xi^power P_k(2 xi - 1), xi = x/L, k = 0..n-1 (P_k Legendre's polynomials): power 2
    is clamped (value and slope), power 1 fixes the value; well conditioned for large n."""

    def __init__(self, n, L, power):
        self.n, self.L, self.power = n, float(L), power
        self._P = [np.polynomial.Legendre.basis(k, domain=[0.0, 1.0]) for k in range(n)]

    def evaluate(self, x):
        xi = np.asarray(x, float).reshape(-1, 1)[:, 0] / self.L
        e = self.power
        P = np.stack([p(xi) for p in self._P], axis=-1)
        P1 = np.stack([p.deriv()(xi) for p in self._P], axis=-1)
        P2 = np.stack([p.deriv(2)(xi) for p in self._P], axis=-1)
        x_e = lambda k: (np.where(xi > 0, xi, 0.0) ** (e - k) if e >= k else 0 * xi)[:, None]
        f = x_e(0) * P
        f1 = e * x_e(1) * P + x_e(0) * P1
        f2 = e * (e - 1) * x_e(2) * P + 2 * e * x_e(1) * P1 + x_e(0) * P2
        return f, f1 / self.L, f2 / self.L**2


def spinning_frequencies(mu, slenderness, n=12, plane="chordwise", extensible=True):
    """The lowest non-dimensional natural frequency omega sqrt(rho A L^4 / EI) of a cantilever
    spinning at mu = Omega sqrt(rho A L^4 / EI) about an axis through its root, perpendicular to
    it (theta = 0, no gravity, no mass), from section 9's matrices: the frozen-time gyroscopic
    eigenproblem of the in-plane (v, u) or the out-of-plane (w) motion."""
    P = dict(rhoA=1.0, EIy=1.0, EIz=1.0, EA=float(slenderness) ** 2, m=0.0, g=0.0, L=1.0,
             rh=0.0, Mt=0.0, Jt=0.0, tau=0.0, c=0.0)
    k = dict(s=0.5, ds=0.0, dds=0.0, alpha=0.0, dalpha=float(mu), ddalpha=0.0, theta=0.0,
             dtheta=0.0, ddtheta=0.0)
    b = section9_blocks(LegendreBasis(n, 1.0, 2), LegendreBasis(n, 1.0, 1), P, k)
    fam = ("p", "a") if (plane == "chordwise" and extensible) else (("p",) if plane == "chordwise" else ("q",))
    M = np.block([[b[(r, c, 2)] for c in fam] for r in fam])
    C = np.block([[b[(r, c, 1)] for c in fam] for r in fam])
    K = np.block([[b[(r, c, 0)] for c in fam] for r in fam])
    nz = len(M)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((nz, nz)), np.eye(nz)], [-Minv @ K, -Minv @ C]])
    lam = np.linalg.eigvals(A)
    return float(np.sort(np.abs(lam.imag[lam.imag > 1e-9]))[0])


HC = REFERENCES["hamza_cherif_houmat_2004"]


#: Relative tolerance against Table 2, by speed; measured (16 + 16 Legendre functions, converged
#: to 1e-7): chordwise <= 1.8e-5 for mu <= 10 and -3.6e-4 at mu = 50, flapwise <= 1.4e-5.
HC_RTOL = {"chordwise": lambda mu: 5e-5 if mu <= 10 else 5e-4, "flapwise": lambda mu: 5e-5}


@pytest.mark.parametrize("i", range(len(HC["mu"])), ids=lambda i: f"mu={HC['mu'][i]}")
def test_the_stretch_gives_the_published_chordwise_frequencies(i):
    """First chordwise (in-plane) and flapwise frequencies of a spinning cantilever, slenderness
    70: section 9 with the stretch's Coriolis coupling against Hamza-Cherif and Houmat's Table 2.
    The inextensible model misses the chordwise value by more than 1.5 % from mu = 10 (measured
    +1.6 % at mu = 10, +42 % at mu = 50): the comparison can fail."""
    mu = HC["mu"][i]
    for plane in ("chordwise", "flapwise"):
        got = spinning_frequencies(mu, HC["slenderness"], n=16, plane=plane)
        want = HC[plane][i]
        assert abs(got / want - 1) < HC_RTOL[plane](mu), (plane, got, want)
    inextensible = spinning_frequencies(mu, HC["slenderness"], n=16, plane="chordwise", extensible=False)
    if mu >= 10:
        assert inextensible / HC["chordwise"][i] - 1 > 0.015


# ---------------------------------------------------------------------------------------------
# (c) section 9.3's continuum equations and tip conditions against 9.4's Galerkin frequencies
# ---------------------------------------------------------------------------------------------
def shooting_frequency(P, Omega, plane, guess):
    """The natural frequency near ``guess`` of the spinning arm (theta = 0, alpha' = Omega, no
    gravity, no moving mass, inextensible) from docs/theory.md 9.3's equations, with no basis: in
    the flapwise plane ``EI W'''' - (Fx W')' - rho A omega^2 W = 0`` with ``EI W''(L) = J_t
    (omega^2 - Omega^2) W'(L)`` (the propeller moment) and ``EI W'''(L) - Fx(L) W'(L) = -M_t omega^2
    W(L)``; in the chordwise plane ``omega^2 -> omega^2 + Omega^2`` in the beam and the tip's
    translation, and no propeller moment. Integrated from the clamp (two solutions), the tip's 2 x 2
    determinant's root found by Brent's method."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq
    rA, EI, L, rh, Mt, Jt = P["rhoA"], P["EIy"], P["L"], P["rh"], P["Mt"], P["Jt"]
    W2 = Omega**2
    Fx = lambda x: rA * W2 * (rh * (L - x) + (L**2 - x**2) / 2) + Mt * W2 * (rh + L)
    dFx = lambda x: -rA * W2 * (rh + x)

    def residual(omega):
        shift = 0.0 if plane == "flapwise" else W2
        lam = rA * (omega**2 + shift)
        rhs = lambda x, y: [y[1], y[2], y[3], (dFx(x) * y[1] + Fx(x) * y[2] + lam * y[0]) / EI]
        tips = []
        for y0 in ([0, 0, 1, 0], [0, 0, 0, 1]):
            y = solve_ivp(rhs, (0, L), y0, rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]
            rot = Jt * (omega**2 - (W2 if plane == "flapwise" else 0.0))
            tips.append([EI * y[2] - rot * y[1],
                         EI * y[3] - Fx(L) * y[1] + Mt * (omega**2 + shift) * y[0]])
        return tips[0][0] * tips[1][1] - tips[0][1] * tips[1][0]

    return brentq(residual, 0.97 * guess, 1.03 * guess, xtol=1e-13)


@pytest.mark.parametrize("plane", ["flapwise", "chordwise"])
def test_the_continuum_equations_are_the_galerkin_equations(plane):
    """Hub radius, tip mass and tip rotary inertia on a spinning arm: the first two frequencies of
    9.4's matrices (16 Legendre functions) are those of 9.3's differential equation and tip
    conditions solved by shooting (relative 1e-8; measured <= 4e-10). The propeller moment and the
    tip's pull on Fx count: without them the first frequency moves by 1.1 % and 23 % (flapwise),
    the pull by 54 % (chordwise)."""
    P = dict(rhoA=1.1, EIy=1.7, EIz=1.7, EA=1e6, m=0.0, g=0.0, L=1.3, rh=0.6, Mt=0.4, Jt=0.03,
             tau=0.0, c=0.0)
    Omega = 3.0
    k = dict(s=0.5, ds=0.0, dds=0.0, alpha=0.0, dalpha=Omega, ddalpha=0.0, theta=0.0, dtheta=0.0,
             ddtheta=0.0)
    b = section9_blocks(LegendreBasis(16, P["L"], 2), LegendreBasis(2, P["L"], 1), P, k)
    fam = "q" if plane == "flapwise" else "p"
    M, K = b[(fam, fam, 2)], b[(fam, fam, 0)]
    ritz = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))[:2]
    for want in ritz:
        got = shooting_frequency(P, Omega, plane, want)
        assert abs(got / want - 1) < 1e-8, (plane, got, want)
    # the comparison can fail: 9.4's matrices without the tip's pull on Fx, or (flapwise) without
    # the propeller moment J_t Omega^2 gL^T gL, miss the continuum's first frequency
    basis = LegendreBasis(16, P["L"], 2)
    xg, wg = _gauss(0.0, P["L"])
    F1 = basis.evaluate(xg)[1]
    gL = basis.evaluate(P["L"])[1][0]
    slips = [P["Mt"] * Omega**2 * (P["rh"] + P["L"]) * _gram(F1, F1, wg)]
    if plane == "flapwise":
        slips.append(P["Jt"] * Omega**2 * np.outer(gL, gL))
    first = shooting_frequency(P, Omega, plane, ritz[0])
    for slip in slips:
        wrong = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K - slip)).real))[0]
        assert abs(wrong / first - 1) > 1e-3
