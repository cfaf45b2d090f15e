"""The FEM carries the arm of your own (docs/theory.md section 9): hub radius, tip body, damping.

(a) The weak form is 9.4's Galerkin matrices: on a graded mesh of Hermite elements, given to
    test_derivation_arm's numpy transcription of 9.4 as its basis, every block is the FEM's.
(b) Closed forms and independent solutions (tests/closed_forms.py, test_derivation_arm's
    shooting of 9.3's differential equations): the tip body's frequencies at rest and their mesh
    convergence, the static sag with a tip mass, the damping ratios of the bare arm, the spinning
    arm's frequencies with a hub radius and a tip body.
(c) The printed formulation's switches act on the hub's positions as 9.5 says (E3, E4, E1).
(d) Beyond first order: a tip mass is the moving mass parked at the tip; the hub radius enters C2
    through the axial force.
(e) The kernels: the compiled and the numpy runs agree with each property; with every property at
    its default the weak form has no new term. XDMF points at r_h + x.
"""

from dataclasses import replace

import meshio
import numpy as np
import pytest
from scipy.linalg import eig, eigh

import test_derivation_arm as derivation
from closed_forms import modal_damping_ratio, static_tip_sag, tip_body_frequencies
from conftest import random_kinematics, resting
from flexarm import fem
from flexarm.arm import PAPER_ARM, Arm, ParameterError, RunSpec, cases
from flexarm.arm.cases import Case
from flexarm.arm.motion import segments
from flexarm.compare.measures import errors
from flexarm.fem import higher_order, points, xdmf
from flexarm.fem.system import FemSystem
from test_fem import HermiteBasis

#: Every property of section 9 but the stretch, on the paper's arm (the tip inertia within tip_mass L^2).
OWN = dict(hub_radius=0.5, tip_mass=0.5, tip_inertia=0.01, structural_damping=1e-3, viscous_damping=0.5)


def _split_gauss(nodes):
    """A Gauss rule on [a, b] split at the mesh's nodes (16 points a piece: exact for the piecewise
    polynomials of the Hermite basis), in place of test_derivation_arm's whole-interval rule."""
    t, w = np.polynomial.legendre.leggauss(16)

    def gauss(a, b, n=16):
        cuts = np.concatenate([[a], nodes[(nodes > a) & (nodes < b)], [b]])
        lo, hi = cuts[:-1, None], cuts[1:, None]
        return ((lo + hi) / 2 + (hi - lo) / 2 * t).ravel(), ((hi - lo) / 2 * w).ravel()

    return gauss


def _by_direction(n):
    """The FEM's coupled unknowns of v (p) and of w (q): interleaved (v, w, v', w') node by node."""
    return {"p": np.arange(0, 2 * n, 2), "q": np.arange(1, 2 * n, 2)}


def _tip_change(a, b):
    """The largest distance of two runs' tip vectors (v, w) over the largest of b's (runs of
    different problems, which compare.measures.errors refuses to compare)."""
    diff = np.hypot(a.tip_v - b.tip_v, a.tip_w - b.tip_w)
    return float(np.max(diff) / np.max(np.hypot(b.tip_v, b.tip_w)))


def _arm_of(P):
    """The Arm of test_derivation_arm's parameters P (E = A = 1: EI and rho A as given)."""
    return Arm(E=1.0, rho=P["rhoA"], A=1.0, I_y=P["EIy"], I_z=P["EIz"], L=P["L"], m=P["m"], g=P["g"],
               hub_radius=P["rh"], tip_mass=P["Mt"], tip_inertia=P["Jt"], structural_damping=P["tau"],
               viscous_damping=P["c"])


# ---------------------------------------------------------------------------------------------
# (a) the weak form is section 9.4
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("moving, beam_weight", [("mass", True), ("load", True), ("mass", False)])
def test_the_weak_form_is_section_9_4(monkeypatch, seed, moving, beam_weight):
    """All five properties on, random parameters and states, the mass inside an element: the
    FEM's assembled M, C, K and F (bands, point terms at the mass, tip forms) are 9.4's matrices on
    its own Hermite basis, block by block (relative 1e-12; measured <= 3.1e-15)."""
    P = derivation.random_params(seed, EA=1.0)
    P["Jt"] = 0.3 * P["Mt"] * P["L"] ** 2 * P["Jt"] / 2.5            # within tip_mass L^2
    arm = _arm_of(P)
    system = FemSystem(Case("random", arm, cases.get("case1").motion, 1.0, beam_weight=beam_weight), 3, "consistent",
                       moving, grading=1.7)
    basis = HermiteBasis(system.mesh)
    monkeypatch.setattr(derivation, "_gauss", _split_gauss(system.mesh.nodes))
    s = 0.37 * P["L"]
    kin = random_kinematics(np.random.default_rng(seed), [s])
    state = {name: float(getattr(kin, name)[0]) for name in kin.__dataclass_fields__}
    want = derivation.section9_blocks(basis, derivation.CHI(P["L"]), P, state, moving, beam_weight)
    ops = system.coefficients(kin)
    M, C, K = (A[0] for A in ops.dense())
    fam = _by_direction(basis.n)
    worst = 0.0
    for (row, col, order), expected in want.items():
        if "a" in (row, col):                                       # the stretch: not this solver's part
            continue
        got = ops.F[0][fam[row]] if order is None else {2: M, 1: C, 0: K}[order][np.ix_(fam[row], fam[col])]
        scale = np.abs(expected).max()
        error = np.abs(got - expected).max() / scale if scale else np.abs(got).max()
        assert error < 1e-12, ((row, col, order), error)
        worst = max(worst, error)
    assert worst > 0.0                                              # the comparison compared something


def test_the_comparison_with_section_9_4_can_fail(monkeypatch):
    """The same comparison misses a tip body whose rotary inertia the FEM would leave out of the
    propeller moment: 9.4's K differs where J_t (Wa^2 - alpha'^2) gL^T gL stands (measured 2.8e-4 of
    the block, eight decades above the comparison's bound)."""
    P = derivation.random_params(1, EA=1.0, Jt=0.1)
    system = FemSystem(Case("random", _arm_of(P), cases.get("case1").motion, 1.0), 3, grading=1.7)
    basis = HermiteBasis(system.mesh)
    monkeypatch.setattr(derivation, "_gauss", _split_gauss(system.mesh.nodes))
    kin = random_kinematics(np.random.default_rng(1), [0.37 * P["L"]])
    state = {name: float(getattr(kin, name)[0]) for name in kin.__dataclass_fields__}
    wrong = derivation.section9_blocks(basis, derivation.CHI(P["L"]), dict(P, Jt=0.0), state)
    right = derivation.section9_blocks(basis, derivation.CHI(P["L"]), P, state)
    K = system.coefficients(kin).dense()[2][0]
    fam = _by_direction(basis.n)["p"]
    got = K[np.ix_(fam, fam)]
    scale = np.abs(right[("p", "p", 0)]).max()
    assert np.abs(got - right[("p", "p", 0)]).max() / scale < 1e-12
    assert np.abs(got - wrong[("p", "p", 0)]).max() / scale > 1e-6


# ---------------------------------------------------------------------------------------------
# (b) closed forms and independent solutions
# ---------------------------------------------------------------------------------------------
BARE = replace(PAPER_ARM, m=0.0, g=0.0)


def _at_rest_pencil(arm, n_elements):
    """M, C, K (dense) of the arm at rest, horizontal (the case of conftest.resting)."""
    M, C, K = (A[0] for A in FemSystem(resting(arm, arm.L / 2), n_elements).operators(np.array([0.5])).dense())
    return M, C, K


def _undamped(M, K, direction):
    """The frequencies (rad/s, ascending) of one bending direction (0 for v, 1 for w)."""
    keep = np.arange(direction, len(M), 2)
    return np.sqrt(eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True))


#: Relative error of the first four frequencies with a tip body (mu = M_t / (rho A L) = 1,
#: j = J_t / (rho A L^3)) on 16 elements, measured: j = 0, 4.8e-9, 2.5e-6, 2.6e-5, 1.1e-4;
#: j = 0.01, 4.9e-9, 1.1e-6, 5.9e-6, 4.0e-5 (on 8 elements 15.5 to 16 times more: h^4). Bounds
#: twice the measured.
TIP_BODY_ERROR_16 = {0.0: np.array([1e-8, 5e-6, 5.2e-5, 2.3e-4]), 0.01: np.array([1e-8, 2.2e-6, 1.2e-5, 8e-5])}


@pytest.mark.parametrize("j", [0.0, 0.01])
def test_tip_body_frequencies_converge_to_the_frequency_equation(j):
    """A cantilever at rest with a tip body: the FEM's frequencies converge from above like h^4
    to the roots of 9.6's frequency equation, in both bending planes; rotary inertia lowers
    them (mu = 1, j = 0.01: the third frequency by 37 %)."""
    rA, L, EI = BARE.rho_A, BARE.L, BARE.EI_z
    arm = replace(BARE, tip_mass=rA * L, tip_inertia=j * rA * L**3)
    want = tip_body_frequencies(4, EI, rA, L, arm.tip_mass, arm.tip_inertia)
    error = {}
    for n in (8, 16):
        M, _, K = _at_rest_pencil(arm, n)
        for d in (0, 1):
            got = _undamped(M, K, d)[:4]
            assert np.all(got > want * (1 - 1e-12)), (n, d)             # from above: a Ritz method
            error[n, d] = got / want - 1
    for d in (0, 1):
        assert np.all(error[16, d] < TIP_BODY_ERROR_16[j]), error[16, d]
        assert np.all(error[8, d][1:] / error[16, d][1:] > 12)          # h^4: measured 15.5-16
    if j:       # rotary inertia adds kinetic energy only
        without = tip_body_frequencies(4, EI, rA, L, arm.tip_mass, 0.0)
        assert np.all(want < without) and want[2] / without[2] < 0.7


@pytest.mark.parametrize("beam_weight", [True, False])
def test_static_sag_with_a_tip_mass_is_the_closed_form(beam_weight):
    """The horizontal arm's static tip sag under its weight and a tip mass, M_t g L^3/(3 EI) +
    rho A g L^4/(8 EI): cubic Hermite elements are exact at the nodes for both loads (relative
    1e-11; measured 1.0e-14)."""
    arm = replace(PAPER_ARM, m=0.0, tip_mass=0.5)
    system = FemSystem(resting(arm, 1.0, beam_weight=beam_weight), 4)
    sag = -system.static_state()[-3]
    want = static_tip_sag(arm.EI_y, arm.rho_A, arm.L, arm.g, arm.tip_mass, beam_weight)
    assert abs(sag / want - 1) < 1e-11
    bare = -FemSystem(resting(replace(arm, tip_mass=0.0), 1.0, beam_weight=beam_weight), 4).static_state()[-3]
    assert sag - bare == pytest.approx(arm.tip_mass * arm.g * arm.L**3 / (3 * arm.EI_y), rel=1e-10)


@pytest.mark.parametrize("tau, c", [(1e-3, 0.0), (0.0, 5.0), (2e-4, 3.0)])
def test_damping_ratios_of_the_bare_arm_at_rest(tau, c):
    """Kelvin-Voigt and viscous damping on the bare arm at rest: the eigenvalues of the dense
    (M, C, K), l^2 M + l C + K, give omega_k = |l_k| (the undamped frequencies: the damping is
    proportional) and zeta_k = -Re(l_k) / |l_k| = tau omega_k / 2 + c / (2 rho A omega_k) (9.6),
    for the lowest 16 underdamped modes (past omega = 2 / tau the modes are overdamped; tau = 1e-3
    leaves 10 on 8 elements). Relative 5e-9; measured: omega 1.2e-10, zeta 4.7e-10 (the eigensolver's
    round-off on the companion pencil, largest on the highest modes kept)."""
    arm = replace(BARE, structural_damping=tau, viscous_damping=c)
    M, C, K = _at_rest_pencil(arm, 8)
    assert np.abs(C).max() > 0
    n = len(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    lam = eig(A, B, right=False)
    under = lam[lam.imag > 0]                                        # one of each complex pair
    k = min(16, len(under))                                          # the underdamped, lowest first
    assert k >= 10
    omega = np.sort(np.abs(under))[:k]
    undamped = np.sort(np.concatenate([_undamped(M, K, 0), _undamped(M, K, 1)]))[:k]
    assert np.allclose(omega, undamped, rtol=5e-9, atol=0)
    by_omega = under[np.argsort(np.abs(under))][:k]
    zeta = -by_omega.real / np.abs(by_omega)
    want = modal_damping_ratio(np.abs(by_omega), tau, c, arm.rho_A)
    assert np.allclose(zeta, want, rtol=5e-9, atol=0), np.max(np.abs(zeta / want - 1))


#: Relative error of the first two frequencies per plane against the shooting solution, 16
#: elements, measured: flapwise 6.6e-7 and 7.5e-7, chordwise 7.0e-7 and 1.4e-6; bound 3e-6.
SPIN_RTOL = 3e-6


@pytest.mark.parametrize("plane, direction", [("flapwise", 1), ("chordwise", 0)])
def test_spinning_with_a_hub_radius_and_a_tip_body_is_the_continuum(plane, direction):
    """An arm spinning about the vertical (theta = 0, alpha' = Omega) with a hub radius, a tip mass
    and rotary inertia, weightless: the FEM's frozen frequencies are those of 9.3's differential
    equation and tip conditions solved by shooting (test_derivation_arm.shooting_frequency, no
    basis). The hub radius counts: without it the first frequency is 15 % (chordwise) and 33 %
    (flapwise) lower."""
    P = dict(rhoA=1.1, EIy=1.7, EIz=1.7, EA=1e6, m=0.0, g=0.0, L=1.3, rh=0.6, Mt=0.4, Jt=0.03, tau=0.0, c=0.0)
    Omega = 3.0
    arm = _arm_of(P)
    moving = segments([(2.0, {"alpha": ("rate", Omega)})], (0.5, 0.0, 0.0))
    got = {}
    for r_h in (P["rh"], 0.0):
        system = FemSystem(Case("spinning", replace(arm, hub_radius=r_h), moving, 2.0), 16)
        M, C, K = (A[0] for A in system.operators(np.array([1.0])).dense())
        assert np.abs(C).max() == 0.0                                 # theta = 0: no gyroscopic coupling
        got[r_h] = _undamped(M, 0.5 * (K + K.T), direction)[:2]
    for omega in got[P["rh"]]:
        want = derivation.shooting_frequency(P, Omega, plane, omega)
        assert abs(omega / want - 1) < SPIN_RTOL, (plane, omega, want)
    assert abs(got[0.0][0] / got[P["rh"]][0] - 1) > 1e-2


# ---------------------------------------------------------------------------------------------
# (c) the printed formulation's switches on the hub radius (docs/theory.md 9.5)
# ---------------------------------------------------------------------------------------------
def test_the_errata_switches_act_on_the_positions_from_the_axes(rng):
    """E3 doubles the beam's whole Euler forcing rho A alpha'' Cs (Phix + r_h Phi1); E4's
    centripetal factor is that of every share of Fx, the hub's and the tip's included; the
    printed E1 rows carry r_h + s. Each checked as the difference of two formulations against its
    formula on the FEM's own forms (relative 1e-12, E4's of K's largest entry 1e-14; measured 6e-15,
    8e-17)."""
    arm = replace(PAPER_ARM, **OWN)
    case = Case("random", arm, cases.get("case1").motion, 1.0)
    kin = random_kinematics(rng, [0.83])
    mesh = FemSystem(case, 5).mesh
    ops = {f: FemSystem(case, 5, f).coefficients(kin) for f in ("consistent", "consistent-E3", "consistent-E4",
                                                                "consistent-E1")}
    S, Cs = np.sin(kin.theta[0]), np.cos(kin.theta[0])
    rA, r_h, L = arm.rho_A, arm.hub_radius, arm.L
    # E3 printed: F's v rows (the coupled system's even entries; per direction the root's two removed)
    # gain -rho A alpha'' Cs (Phix + r_h Phi1)
    moment = mesh.vectors["moment_arm"] + r_h * mesh.vectors["weight"]
    want = -rA * kin.ddalpha[0] * Cs * moment[2:]
    diff = ops["consistent-E3"].F[0] - ops["consistent"].F[0]
    assert np.allclose(diff[0::2], want, rtol=0, atol=1e-12 * np.abs(want).max()) and np.abs(want).max() > 0
    assert np.all(diff[1::2] == 0)
    # E4 printed: K gains alpha'^2 sin^2 theta times the shares of Fx on the slopes (more tension): the
    # beam's with its hub share, the mass's on [0, s] at r_h + s, the tip's on the whole arm
    extra = kin.dalpha[0] ** 2 * S**2
    slope = mesh.matrices["slope_product"].toarray()
    beam = rA * (mesh.matrices["axial_rotation"].toarray() + r_h * mesh.matrices["axial_weight"].toarray())
    tip = arm.tip_mass * (r_h + L) * slope
    s = kin.s[0]
    cells = points.elements_at(mesh, [s])
    to_s = np.zeros_like(slope)
    for e in range(cells[0]):
        dofs = mesh.basis.element_dofs[:, e]
        to_s[np.ix_(dofs, dofs)] += mesh.slope_elements[e]
    dofs = mesh.basis.element_dofs[:, cells[0]]
    to_s[np.ix_(dofs, dofs)] += points.slope_to(mesh, np.array([s]), cells)[0]
    mass = arm.m * (r_h + s) * to_s
    want = extra * (beam + mass + tip)[2:, 2:]
    K = {f: ops[f].dense()[2][0] for f in ("consistent", "consistent-E4")}
    diff = K["consistent-E4"] - K["consistent"]
    scale = np.abs(K["consistent"]).max()                             # the difference's round-off is K's
    assert np.allclose(diff[0::2, 0::2], want, rtol=0, atol=1e-14 * scale) and np.abs(want).max() > 1e-6 * scale
    assert np.allclose(diff[1::2, 1::2], want, rtol=0, atol=1e-14 * scale)
    # E1 printed: F gains the rows m (r_h + s) s' alpha' Cs N'(s) on v and -m (r_h + s) s' theta' N'(s)
    # on w (its other changes are in the mass's point terms of C and K)
    _, _, f1, _ = points.at_mass(mesh, np.array([s]))
    full = np.zeros((2, mesh.n_dir))
    for d, factor in ((0, kin.dalpha[0] * Cs), (1, -kin.dtheta[0])):
        full[d, dofs] = arm.m * (r_h + s) * kin.ds[0] * factor * f1[0]
    want = np.ravel(full[:, 2:].T)                                    # interleaved (v, w) per DOF
    diff = ops["consistent-E1"].F[0] - ops["consistent"].F[0]
    assert np.allclose(diff, want, rtol=0, atol=1e-12 * np.abs(want).max()) and np.abs(want).max() > 0


@pytest.mark.parametrize("switch", ["E2", "E5"])
def test_the_moving_mass_and_weight_switches_leave_the_tip_body_alone(rng, switch):
    """9.5: E2 printed drops the moving mass's share of the p-q coupling, not the tip body's; E5
    printed drops the beam's weight across the arm, not the tip's. So what the switch changes is the
    same with every property on as on the paper's arm (to the round-off of the operators, 1e-14 of
    each one's largest entry; measured 0 and, E5's F, 7e-17), and it changes something."""
    kin = random_kinematics(rng, [0.83])
    motion = cases.get("case1").motion
    change = {}
    for name, arm in (("paper", PAPER_ARM), ("own", replace(PAPER_ARM, **OWN))):
        ops = {f: FemSystem(Case("c", arm, motion, 1.0), 5, f).coefficients(kin)
               for f in ("consistent", f"consistent-{switch}")}
        change[name] = [b - a for a, b in zip(*(o.dense() + (o.F,) for o in ops.values()))]
        scale = [np.abs(A).max() for A in ops["consistent"].dense() + (ops["consistent"].F,)]
    for a, b, size in zip(change["paper"], change["own"], scale):
        assert np.abs(a - b).max() <= 1e-14 * size
    assert max(np.abs(a).max() for a in change["own"]) > 0


# ---------------------------------------------------------------------------------------------
# (d) beyond first order
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("terms", [("P",), ("Y",), ("C2",), ("C3",), ("P", "Y", "C1", "C2", "C3")])
def test_beyond_first_order_a_tip_mass_is_the_mass_parked_at_the_tip(rng, terms):
    """9.5: a tip mass at order >= 2 is section 8's moving-mass terms at s = L, s' = s'' = 0. With a
    hub radius, the arm with a tip mass M_t and no moving mass and the arm with the mass M_t parked
    at the tip give the same force of each term and the same linear operators (relative 1e-13;
    measured <= 4e-16), and the tip mass's share is not zero."""
    L, mass = PAPER_ARM.L, 0.7
    kin = random_kinematics(rng, np.full(4, L)).replace(ds=np.zeros(4), dds=np.zeros(4))
    motion = cases.get("case5").motion
    tipped = FemSystem(Case("tip", replace(PAPER_ARM, m=0.0, tip_mass=mass, hub_radius=0.3), motion, 1.0), 6, order=3)
    parked = FemSystem(Case("mass", replace(PAPER_ARM, m=mass, hub_radius=0.3), motion, 1.0), 6, order=3)
    bare = FemSystem(Case("bare", replace(PAPER_ARM, m=0.0, hub_radius=0.3), motion, 1.0), 6, order=3)
    X, V, A = (1e-2 * rng.normal(size=(4, tipped.n_dof)) for _ in range(3))
    for parts in (("beam", "mass"), ("mass",)):
        Q = {name: higher_order.forces(s, kin, X, V, A, terms=terms, parts=parts) for name, s in
             (("tip", tipped), ("mass", parked))}
        scale = np.abs(Q["mass"]).max()
        assert np.abs(Q["tip"] - Q["mass"]).max() < 1e-13 * scale
    # the point bodies' part is far above the round-off of the whole (measured: 1.6e-5 of it with C1's
    # bending, 0.05 to 1 without)
    assert scale > 1e-7 * np.abs(higher_order.forces(bare, kin, X, V, A, terms=terms)).max()
    for a, b in zip(tipped.coefficients(kin).dense(), parked.coefficients(kin).dense()):
        assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max()


def test_beyond_first_order_the_hub_radius_enters_c2_through_the_axial_force(rng):
    """C2 = 1/2 int N0 a (v' dv' + w' dw'), a = v'^2 + w'^2 (8.3): the hub radius adds
    rho A Wa^2 r_h (L - x) to the beam's N0 and Wa^2 r_h to the mass's on [0, s]; the difference of
    C2 with and without it, against that integral by an independent Gauss rule (relative 1e-11;
    measured 2.2e-14)."""
    r_h = 0.4
    motion = cases.get("case5").motion
    arm = replace(PAPER_ARM, m=0.0)
    kin = random_kinematics(rng, [1.3])
    with_hub = FemSystem(Case("hub", replace(arm, hub_radius=r_h), motion, 1.0), 4, order=3)
    without = FemSystem(Case("axes", arm, motion, 1.0), 4, order=3)
    X = 1e-2 * rng.normal(size=(1, with_hub.n_dof))
    zero = np.zeros_like(X)
    diff = (higher_order.forces(with_hub, kin, X, zero, zero, terms=("C2",))
            - higher_order.forces(without, kin, X, zero, zero, terms=("C2",)))[0]
    mesh = with_hub.mesh
    Wa2 = kin.dtheta[0] ** 2 + kin.dalpha[0] ** 2 * np.cos(kin.theta[0]) ** 2
    t, w = np.polynomial.legendre.leggauss(12)
    full = np.concatenate([np.zeros(4), X[0]])
    want = np.zeros(len(full))
    for e in range(mesh.n_elements):
        a, b = mesh.nodes[e], mesh.nodes[e + 1]
        x = (a + b) / 2 + (b - a) / 2 * t
        N1 = points.shape(mesh, x, np.full(len(x), e))[1]            # (q, 4)
        rows = 4 * e + 2 * np.arange(4)
        slopes = np.stack([N1 @ full[rows + d] for d in (0, 1)])     # v', w' at the points
        density = 0.5 * arm.rho_A * Wa2 * r_h * (arm.L - x) * (slopes**2).sum(0) * (b - a) / 2 * w
        for d in (0, 1):
            want[rows + d] += N1.T @ (density * slopes[d])
    want = want[4:]
    assert np.abs(diff - want).max() < 1e-11 * np.abs(want).max() and np.abs(want).max() > 0


# ---------------------------------------------------------------------------------------------
# (e) kernels, defaults, XDMF
# ---------------------------------------------------------------------------------------------
def test_with_every_property_at_its_default_the_weak_form_has_no_new_term():
    """The paper's arm: no tip form, no damping in C, no second axial-weight term (so the compiled
    path and central difference's one-form solve are those of the paper's arm); each property
    alone brings its own."""
    kin = random_kinematics(np.random.default_rng(0), [0.5, 1.5])
    forms_of = lambda arm: [(t.op, t.form) for t in FemSystem(Case("c", arm, cases.get("case1").motion, 1.0),
                                                                4).weak_form(kin).distributed]
    default = forms_of(PAPER_ARM)
    assert [t for t in default if t[0] == "C"] == [("C", "inertia")]
    assert not any(f.startswith("tip") for _, f in default)
    assert default.count(("K", "axial_weight")) == 1
    new = {name: set(forms_of(replace(PAPER_ARM, **{name: value, **({"tip_mass": 0.5} if name == "tip_inertia"
                                                                     else {})}))) - set(default)
           for name, value in OWN.items()}
    assert new["structural_damping"] == {("C", "bending")}
    assert ("M", "tip_value") in new["tip_mass"] and ("K", "slope_product") in new["tip_mass"]
    assert ("M", "tip_slope") in new["tip_inertia"]
    assert new["viscous_damping"] == set()          # c on the inertia form: one more term on it
    assert forms_of(replace(PAPER_ARM, viscous_damping=0.5)).count(("C", "inertia")) == 2
    assert forms_of(replace(PAPER_ARM, hub_radius=0.5)).count(("K", "axial_weight")) == 2


#: The compiled and the numpy kernels on case 5 (0.5 s, 8 elements): measured <= 9.6e-13 relative
#: (tip-vector measure) for Newmark and generalized-alpha; each property moves the tip by 1e-2
#: (hub radius) to 0.9 (tip mass) of its largest deflection.
@pytest.mark.parametrize("properties", [dict(hub_radius=0.5), dict(tip_mass=0.5), dict(tip_mass=0.5, tip_inertia=0.01),
                                        dict(structural_damping=1e-3), dict(viscous_damping=0.5), OWN],
                         ids=lambda p: "+".join(p))
@pytest.mark.parametrize("integrator, dt, tol", [("newmark", 1e-3, 1e-10), ("generalized-alpha", 2e-3, 1e-10)])
def test_the_compiled_and_the_numpy_kernels_agree(properties, integrator, dt, tol):
    base = cases.get("case5")
    case = replace(base, arm=replace(base.arm, **properties), t_end=0.5)
    run = dict(n_elements=8, dt=dt, integrator=integrator)
    compiled, direct = fem.solve(case, kernel="compiled", **run), fem.solve(case, kernel="direct", **run)
    paper = fem.solve(replace(case, arm=base.arm), kernel="compiled", **run)
    assert np.all(np.isfinite(compiled.tip_w)) and np.all(np.isfinite(compiled.tip_v))
    assert errors(compiled, direct)["tip"] < tol
    assert _tip_change(compiled, paper) > 1e-4                        # the property does something


def test_central_difference_with_damping_agrees_with_newmark():
    """Central difference (the step's matrix 2 M + h C holds the bending form with Kelvin-Voigt
    damping, two forms with a tip body) against Newmark at a step far inside its limit (measured
    7e-8 relative at dt = 2e-5 s, 4 elements; bound 1e-6), compiled and numpy agreeing to the
    round-off of 15000 explicit steps (measured 1.6e-9, each property alone 4e-11 to 3e-10, the
    paper's arm 8e-11; bound 1e-8)."""
    base = cases.get("case5")
    case = replace(base, arm=replace(base.arm, **OWN), t_end=0.3)
    cd = fem.solve(case, n_elements=4, dt=2e-5, integrator="central-difference", kernel="compiled")
    direct = fem.solve(case, n_elements=4, dt=2e-5, integrator="central-difference", kernel="direct")
    nm = fem.solve(case, n_elements=4, dt=2e-5, integrator="newmark")
    assert errors(cd, direct)["tip"] < 1e-8
    assert errors(cd, nm)["tip"] < 1e-6


@pytest.mark.parametrize("order", [2, 3])
def test_beyond_first_order_runs_with_a_hub_radius_a_tip_mass_and_damping(order):
    """Order 2 (viscous and Kelvin-Voigt damping) and 3 (viscous) with a hub radius and a tip mass:
    finite, the compiled lagged loop and the numpy steps agree (measured 2.5e-13; bound 1e-10), and
    the terms beyond first order move the response (measured 1.2e-4 at order 2, 7.7e-4 at 3)."""
    base = cases.get("case5")
    props = dict(hub_radius=0.5, tip_mass=0.5, viscous_damping=0.5)
    if order == 2:
        props["structural_damping"] = 1e-3
    case = replace(base, arm=replace(base.arm, **props), t_end=0.5)
    run = dict(n_elements=6, dt=1e-3, order=order)
    compiled, direct = fem.solve(case, kernel="compiled", **run), fem.solve(case, kernel="direct", **run)
    first = fem.solve(case, n_elements=6, dt=1e-3)
    assert np.all(np.isfinite(compiled.tip_w))
    assert errors(compiled, direct)["tip"] < 1e-10
    assert _tip_change(compiled, first) > 3e-5


def test_the_fem_record_carries_the_properties():
    """RunSpec takes a FEM case with each property (the record's arm_properties), and refuses the
    orders the theory excludes (9.5) with the property named."""
    for name, value in OWN.items():
        extra = {"tip_mass": 0.5} if name == "tip_inertia" else {}
        case = replace(cases.get("case5"), arm=replace(PAPER_ARM, **{name: value, **extra}))
        assert RunSpec(case, "fem").case.arm.extensions
    with pytest.raises(ParameterError, match="tip_inertia"):
        RunSpec(replace(cases.get("case5"), arm=replace(PAPER_ARM, tip_mass=0.5, tip_inertia=0.01)), "fem", order=2)


def test_xdmf_points_sit_at_the_hub_radius_plus_x(tmp_path):
    """The written mesh's points at r_h + x along X, and the deformed centreline A (r_h + x, v, w)
    = points + displacement; a negative hub radius refused before anything is written."""
    r_h = 0.5
    case = replace(cases.get("case2"), arm=replace(PAPER_ARM, hub_radius=r_h), t_end=0.2)
    snaps = fem.solve(case, n_elements=4, dt=2e-3, snapshots=0.1).snapshots
    assert snaps.hub_radius == r_h and snaps.u is None
    path = fem.write_xdmf(snaps, tmp_path / "arm.xdmf")
    with meshio.xdmf.TimeSeriesReader(str(path)) as reader:
        pts, _ = reader.read_points_cells()
        _, data, _ = reader.read_data(len(snaps.t) - 1)
    assert np.allclose(pts[:, 0], r_h + snaps.x, rtol=0, atol=1e-15) and np.allclose(pts[:, 1:], 0)
    assert "u" not in data
    A = xdmf.rotation(snaps.alpha[-1:], snaps.theta[-1:])[0]
    centre = np.column_stack([r_h + snaps.x, snaps.v[-1], snaps.w[-1]]) @ A.T
    assert np.allclose(pts + data["displacement"], centre, rtol=0, atol=1e-12)
    with pytest.raises(ParameterError, match="hub_radius"):
        fem.write_xdmf(replace(snaps, hub_radius=-1.0), tmp_path / "bad.xdmf")
    assert not (tmp_path / "bad.xdmf").exists()


def test_xdmf_of_an_extensible_arm_writes_its_stretch(tmp_path):
    """An extensible arm's snapshots carry the stretch u at the nodes (Stretch.field), which the
    XDMF writes as point data and in the displacement along the arm: A (r_h + x + u, v, w)."""
    case = replace(cases.get("case2"), arm=replace(PAPER_ARM, hub_radius=0.25, extensible=True), t_end=0.2)
    snaps = fem.solve(case, n_elements=4, dt=2e-4, snapshots=0.1).snapshots
    assert snaps.u.shape == snaps.v.shape and np.all(snaps.u[:, 0] == 0.0) and np.any(snaps.u[-1] != 0.0)
    path = fem.write_xdmf(snaps, tmp_path / "arm.xdmf")
    with meshio.xdmf.TimeSeriesReader(str(path)) as reader:
        pts, _ = reader.read_points_cells()
        _, data, _ = reader.read_data(len(snaps.t) - 1)
    assert np.array_equal(data["u"], snaps.u[-1])
    A = xdmf.rotation(snaps.alpha[-1:], snaps.theta[-1:])[0]
    centre = np.column_stack([0.25 + snaps.x + snaps.u[-1], snaps.v[-1], snaps.w[-1]]) @ A.T
    assert np.allclose(pts + data["displacement"], centre, rtol=0, atol=1e-12)


def test_the_last_two_kinematics_are_kept_and_no_older(monkeypatch):
    """The driver observes chunk k's steps while chunk k + 1's operators are formed: both
    chunks' motion is kept, evaluated once each; a third evicts the oldest."""
    system = FemSystem(replace(cases.get("case3"), t_end=0.2), 4)
    motion = type(system.case.motion)
    evaluated, evaluate = [], motion.evaluate
    monkeypatch.setattr(motion, "evaluate", lambda self, t, left=None: evaluated.append(t[0]) or evaluate(self, t, left))
    a, b, c = (np.linspace(t0, t0 + 0.01, 5) for t0 in (0.0, 0.05, 0.1))
    kin_a, kin_b = system.kinematics(a), system.kinematics(b)
    assert system.kinematics(a) is kin_a and system.kinematics(b) is kin_b and evaluated == [0.0, 0.05]
    system.kinematics(c)
    assert system.kinematics(b) is kin_b and system.kinematics(a) is not kin_a and evaluated == [0.0, 0.05, 0.1, 0.0]
