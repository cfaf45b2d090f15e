"""The modal solver on an arm of your own (docs/theory.md section 9): hub radius, tip body, damping.

Against the closed forms of tests/closed_forms.py (the tip body's frequencies at rest, the static
sag with a tip mass, the modal damping ratios), the continuum equations of 9.3 solved by shooting
(a spinning arm with a hub radius and a tip body), the moving mass parked at the tip (which a tip
mass is, at first order and beyond), and whole runs; and the operators' own damping of the
q-rows (``Cw``), which the time loops and the paper's elimination carry.
"""

from dataclasses import replace

import numpy as np
import pytest

import closed_forms as cf
import flexarm
from flexarm.arm import RunSpec, cases
from flexarm.arm.cases import Case
from flexarm.arm.motion import Motion, Profile
from flexarm.arm.properties import PAPER_ARM
from flexarm.modal import higher_order
from flexarm.modal.system import ModalSystem
from flexarm.timestep.banded import dense_from_band
from flexarm.timestep.operators import PairedOps
from test_derivation_arm import shooting_frequency

BARE = replace(PAPER_ARM, m=0.0, g=0.0)          # the paper's arm without the moving mass or gravity


def _at_rest(arm, start="straight"):
    return Case("rest", arm, Motion(), 1.0, start=start)


def _spinning(arm, Omega):
    """The arm horizontal (theta = 0), turning about Z at alpha' = Omega from t = 0."""
    return Case("spin", arm, Motion(alpha=Profile(rate_steps=(Omega,))), 1.0)


def _plane_frequencies(system, t, plane):
    """The natural frequencies (rad/s, ascending) of one bending plane of the frozen blocks at t,
    where the planes decouple (theta = 0): the q-rows (flapwise, w) or the p-rows (chordwise, v)."""
    b = system.blocks(system.kinematics(np.array([t])))
    K = b.Kq[0] if plane == "flapwise" else b.Kp[0]
    return np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(b.M[0], K)).real))


# ---------------------------------------------------------------------------------------------
# the tip body at rest: the closed form's frequencies
# ---------------------------------------------------------------------------------------------
#: The relative error of the first three frequencies with 16 cantilever modes, by (mu, j) =
#: (M_t / (rho A L), J_t / (rho A L^3)): measured 0 (round-off, 2.4e-13), 1.3e-4 (the third) with
#: a tip mass alone, and 5.5e-2 with a rotary inertia, whose moment the modes cannot hold
#: (phi''(L) = 0 for every mode: convergence like 1/n, docs/theory.md 9.7); each about twice that.
TIP_RTOL = {(0.0, 0.0): 1e-11, (0.5, 0.0): 3e-4, (0.5, 0.01): 0.11}


@pytest.mark.parametrize("mu,j", list(TIP_RTOL), ids=str)
def test_the_tip_body_frequencies_at_rest(mu, j):
    """The first three frequencies of the modal system (16 modes, either plane) against the tip
    body's frequency equation: from above (Rayleigh-Ritz), within :data:`TIP_RTOL`, and closer with
    32 modes than with 16 and with 16 than with 8 (the tip body slows the convergence, it does not
    stop it; measured at mu = 0.5, j = 0.01: 1.1e-1, 5.5e-2, 2.7e-2 for the third)."""
    arm = replace(BARE, tip_mass=mu * BARE.rho_A * BARE.L, tip_inertia=j * BARE.rho_A * BARE.L**3)
    want = cf.tip_body_frequencies(3, arm.EI_y, arm.rho_A, arm.L, arm.tip_mass, arm.tip_inertia)
    errors = {n: _plane_frequencies(ModalSystem(_at_rest(arm), n), 0.5, "flapwise")[:3] / want - 1
              for n in (8, 16, 32)}
    assert np.all(np.abs(errors[16]) < TIP_RTOL[(mu, j)]), errors[16]
    if mu:
        assert np.all(errors[8] > errors[16]) and np.all(errors[16] > errors[32]) and np.all(errors[32] > 0)
    # the tip body lowers every frequency; rotary inertia lowers them further
    bare = cf.tip_body_frequencies(3, arm.EI_y, arm.rho_A, arm.L)
    got = _plane_frequencies(ModalSystem(_at_rest(arm), 16), 0.5, "chordwise")[:3]
    assert np.all(got < bare) if mu else np.allclose(got, bare, rtol=1e-11)


def test_rotary_inertia_lowers_the_modal_frequencies():
    """With the same tip mass, J_t lowers each of the first three modal frequencies (16 modes;
    measured 1.4 %, 20 % and 34 % at j = 0.01), as the closed form says it lowers the exact ones."""
    mass = replace(BARE, tip_mass=0.5 * BARE.rho_A * BARE.L)
    body = replace(mass, tip_inertia=0.01 * BARE.rho_A * BARE.L**3)
    low, high = (_plane_frequencies(ModalSystem(_at_rest(a), 16), 0.5, "flapwise")[:3] for a in (body, mass))
    assert np.all(low < high * (1 - 5e-3)), low / high


# ---------------------------------------------------------------------------------------------
# the static sag with a tip mass
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("Mt", [0.5, 3.0])
def test_the_static_sag_with_a_tip_mass(Mt):
    """The static state of the horizontal arm under its weight and a tip mass (start = "static",
    :meth:`ModalSystem.static_state`): the tip's w is minus closed_forms.static_tip_sag, within
    1.2e-5 with 16 modes (measured 1.8e-6 at M_t = 0.5 kg, 5.6e-6 at 3 kg), approached from below
    (the modes' sag is a Ritz solution: too stiff) and eight times closer with each doubling."""
    arm = replace(PAPER_ARM, m=0.0, tip_mass=Mt)
    want = cf.static_tip_sag(arm.EI_y, arm.rho_A, arm.L, arm.g, Mt)
    error = {}
    for n in (8, 16):
        system = ModalSystem(_at_rest(arm, start="static"), n)
        x0, _ = system.initial_state()
        assert np.array_equal(x0, system.static_state())
        tip_w = system.observe(np.array([0.0]), np.array([False]), x0[None])[0, 1]
        error[n] = -tip_w / want - 1
    assert -1.2e-5 < error[16] < 0 and 6 < error[8] / error[16] < 10, error


# ---------------------------------------------------------------------------------------------
# damping ratios of the bare arm at rest
# ---------------------------------------------------------------------------------------------
def _damped_eigenvalues(system, t):
    """The eigenvalues l of (l^2 M + l C + K) x = 0 of the dense frozen operators at t, one of
    each conjugate pair (Im l > 0), by |l|."""
    M, C, K = (a[0] for a in system.operators(np.array([t])).dense())
    n = len(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    return lam[np.argsort(np.abs(lam))]


def test_the_damping_ratios_of_the_bare_arm():
    """Kelvin-Voigt and viscous damping on the bare arm at rest, I_y = 2 I_z (so the q-rows' Cw is
    not Cv): every mode of the dense (M, C, K) (8 modes a plane, all underdamped, zeta up to 0.29)
    has zeta = -Re(l)/|l| = tau omega / 2 + c / (2 rho A omega) at omega = |l| (relative 1e-9;
    measured 1.3e-12), and the omega are the cantilever's of the two planes (relative 1e-12; measured
    2e-15). With Cw = Cv (the v-plane's tau EI_z in the w-plane too) the w-plane's ratios miss it."""
    arm = replace(BARE, I_y=2 * BARE.I_z, structural_damping=1e-4, viscous_damping=2.0)
    lam = _damped_eigenvalues(ModalSystem(_at_rest(arm), 8), 0.5)
    omega, zeta = np.abs(lam), -lam.real / np.abs(lam)
    assert len(lam) == 16 and zeta.max() < 1
    assert np.allclose(zeta, cf.modal_damping_ratio(omega, arm.structural_damping, arm.viscous_damping,
                                                    arm.rho_A), rtol=1e-9, atol=0)
    planes = np.sort(np.concatenate([cf.tip_body_frequencies(8, EI, arm.rho_A, arm.L)
                                     for EI in (arm.EI_y, arm.EI_z)]))
    assert np.allclose(omega, planes, rtol=1e-12, atol=0)
    # the comparison can fail: the w-plane damped as the v-plane
    ops = ModalSystem(_at_rest(arm), 8).operators(np.array([0.5]))
    assert ops.Cw is not ops.Cv
    one = PairedOps(ops.M, ops.Cv, ops.C1, ops.Kp, ops.K1, ops.K2, ops.Kq, ops.F[:, :8], ops.F[:, 8:])
    M, C, K = (a[0] for a in one.dense())
    n = len(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    wrong = np.linalg.eigvals(A)
    wrong = wrong[wrong.imag > 0]
    miss = np.abs(-wrong.real / np.abs(wrong) / cf.modal_damping_ratio(np.abs(wrong), arm.structural_damping,
                                                                       arm.viscous_damping, arm.rho_A) - 1)
    assert miss.max() > 0.1


def test_damping_only_where_it_is_asked():
    """Viscous damping alone, or Kelvin-Voigt with I_y = I_z, damps both planes alike: Cw is Cv
    itself (one array, the operators' fast path); the paper's arm has no damping (Cv is the moving
    mass's 2 m s' f^T f1 alone, zero with the mass at rest)."""
    for arm in (replace(BARE, I_y=2 * BARE.I_z, viscous_damping=1.0), replace(BARE, structural_damping=1e-4)):
        ops = ModalSystem(_at_rest(arm), 4).operators(np.array([0.5]))
        assert ops.Cw is ops.Cv and np.abs(ops.Cv).max() > 0
    ops = ModalSystem(_at_rest(BARE), 4).operators(np.array([0.5]))
    assert ops.Cw is ops.Cv and not np.any(ops.Cv)


# ---------------------------------------------------------------------------------------------
# a spinning arm with a hub radius and a tip body: the continuum's frequencies
# ---------------------------------------------------------------------------------------------
#: Relative error of the first two frequencies with 16 modes against the shooting of 9.3: measured
#: <= 4.4e-9 with a hub radius (r_h = 1 m, chordwise), 1.0e-4 with the tip body's rotary inertia
#: (the second frequency; the modes cannot hold its moment, 9.7); each about twice that.
SPIN_RTOL = {"hub": 1e-8, "tip body": 2e-4}


@pytest.mark.parametrize("plane", ["flapwise", "chordwise"])
def test_a_hub_radius_raises_the_spinning_frequencies(plane):
    """The arm spinning at 10 rad/s about Z: its first two frequencies (16 modes) are those of 9.3's
    differential equation and tip conditions (shooting, tests/test_derivation_arm.py) with r_h = 0,
    0.5 and 1 m and with a tip body, within :data:`SPIN_RTOL`; and they rise with the hub radius
    (the centrifugal tension grows by rho A Omega^2 r_h (L - x); the first, measured: +2.4 % flapwise
    and +2.7 % chordwise at r_h = 0.5 m, about as much again at 1 m), as Southwell's rule says they
    rise with the speed."""
    Omega = 10.0
    first = []
    for rh, Mt, Jt in ((0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, 0.5, 0.01)):
        arm = replace(BARE, hub_radius=rh, tip_mass=Mt, tip_inertia=Jt)
        P = dict(rhoA=arm.rho_A, EIy=arm.EI_y, EIz=arm.EI_z, L=arm.L, rh=rh, Mt=Mt, Jt=Jt)
        got = _plane_frequencies(ModalSystem(_spinning(arm, Omega), 16), 0.5, plane)[:2]
        want = np.array([shooting_frequency(P, Omega, plane, guess) for guess in got])
        rtol = SPIN_RTOL["tip body" if Mt else "hub"]
        assert np.all(np.abs(got / want - 1) < rtol), (rh, Mt, Jt, got / want - 1)
        if not Mt:
            first.append(got[0])
    assert first[0] * 1.01 < first[1] < first[2] / 1.01, first


# ---------------------------------------------------------------------------------------------
# a tip mass is the moving mass parked at the tip (docs/theory.md 9.4, and 9.5 beyond first order)
# ---------------------------------------------------------------------------------------------
def _tip_and_parked(Mt=0.7, **arm):
    """Case 5 with a tip mass M_t and no moving mass, and with the moving mass M_t parked at s = L
    (s' = s'' = 0) and no tip mass: two ModalSystems (order 3) and their kinematics at five times."""
    case = cases.get("case5")
    tip = replace(case, arm=replace(case.arm, m=0.0, tip_mass=Mt, **arm))
    parked = replace(case, arm=replace(case.arm, m=Mt, **arm))
    kin = case.motion.evaluate(np.linspace(0.3, 7.7, 5))
    kin_parked = kin.replace(s=np.full(5, case.arm.L), ds=np.zeros(5), dds=np.zeros(5))
    return ModalSystem(tip, 5, order=3), kin, ModalSystem(parked, 5, order=3), kin_parked


def test_a_tip_mass_is_the_moving_mass_parked_at_the_tip():
    """The first-order blocks of a tip mass (hub radius 0.3 m) equal the moving mass's of the same
    mass at s = L at rest on the arm, every block to round-off (measured 4e-16 of the largest
    entry; measured 1.3e-16): its inertia, its pull on the whole arm, its forcing."""
    tip, kin, parked, kin_parked = _tip_and_parked(hub_radius=0.3)
    a, b = tip.blocks(kin), parked.blocks(kin_parked)
    for name in ("M", "Cv", "Cw", "Kp", "Kq", "C1", "K1", "K2", "Fp", "Fq"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max() <= 1e-13 * np.abs(y).max(), name


@pytest.mark.parametrize("terms", [("P",), ("Y",), ("C2",), ("C3",), ("P", "Y", "C1", "C2", "C3")], ids=str)
def test_beyond_first_order_a_tip_mass_is_the_parked_moving_mass(terms):
    """docs/theory.md 9.5: a tip mass at order >= 2 is section 8's moving-mass terms at s = L,
    s' = s'' = 0. The terms' force Q of the two systems at random states agrees to round-off
    (measured <= 1e-15 of the largest entry, compiled); the tip's own share is not small (more
    than 1e-2 of the beam's part of the same terms but C1, which has no point term; measured >= 0.36).
    """
    tip, kin, parked, kin_parked = _tip_and_parked(hub_radius=0.3)
    rng = np.random.default_rng(4)
    X, V, A = (1e-2 * rng.normal(size=(5, 10)) for _ in range(3))
    for parts in (("mass",), ("beam", "mass")):
        q_tip = higher_order.forces(tip, kin, X, V, A, terms=terms, parts=parts)
        q_parked = higher_order.forces(parked, kin_parked, X, V, A, terms=terms, parts=parts)
        assert np.abs(q_tip - q_parked).max() <= 1e-13 * np.abs(q_parked).max(), parts
    without = ModalSystem(replace(tip.case, arm=replace(tip.case.arm, tip_mass=0.0)), 5, order=3)
    q_tip = higher_order.forces(tip, kin, X, V, A, terms=terms, parts=("mass",))
    q_none = higher_order.forces(without, kin, X, V, A, terms=terms, parts=("mass",))
    q_beam = higher_order.forces(without, kin, X, V, A, terms=tuple(set(terms) - {"C1"}), parts=("beam",))
    assert not np.any(q_none) and np.abs(q_tip).max() > 1e-2 * np.abs(q_beam).max()


def test_the_hub_radius_in_the_second_tension():
    """Beyond first order the hub radius enters only C2's zeroth-order tension (docs/theory.md
    9.5): Q(r_h) - Q(0) is C2's 1/2 int N a (v' dv' + w' dw') with N = rho A Omega^2 r_h (L - x) +
    [x < s] m Wa^2 r_h, computed here by its own quadrature (relative 1e-10; measured 1.1e-14); P,
    Y and C3 do not change."""
    case = cases.get("case5")
    kin = case.motion.evaluate(np.array([2.0, 5.0]))
    rh = 0.4
    near, far = (ModalSystem(replace(case, arm=replace(case.arm, hub_radius=r)), 5, order=3) for r in (0.0, rh))
    rng = np.random.default_rng(5)
    X, V, A = (1e-2 * rng.normal(size=(2, 10)) for _ in range(3))
    for terms in (("P",), ("Y",), ("C3",)):
        assert np.array_equal(higher_order.forces(far, kin, X, V, A, terms=terms),
                              higher_order.forces(near, kin, X, V, A, terms=terms)), terms
    got = higher_order.forces(far, kin, X, V, A, terms=("C2",)) - higher_order.forces(near, kin, X, V, A, terms=("C2",))
    arm, basis = case.arm, near.basis
    u, w = np.polynomial.legendre.leggauss(60)
    Wa2 = kin.dtheta**2 + kin.dalpha**2 * np.cos(kin.theta) ** 2
    want = np.empty_like(got)
    for i in range(2):
        x, wx = 0.5 * arm.L * (u + 1), 0.5 * arm.L * w                  # [0, L]: the beam's share
        xs, ws = 0.5 * kin.s[i] * (u + 1), 0.5 * kin.s[i] * w            # [0, s]: the mass's
        Q = np.zeros(10)
        for pts, wts, N in ((x, wx, arm.rho_A * Wa2[i] * rh * (arm.L - x)), (xs, ws, arm.m * Wa2[i] * rh)):
            d1 = basis.evaluate(pts)[1]
            sv, sw = d1 @ X[i, :5], d1 @ X[i, 5:]
            c = 0.5 * wts * N * (sv**2 + sw**2)
            Q += np.concatenate([d1.T @ (c * sv), d1.T @ (c * sw)])
        want[i] = Q
    assert np.abs(got - want).max() <= 1e-10 * np.abs(want).max() and np.abs(want).max() > 0


# ---------------------------------------------------------------------------------------------
# the compiled blocks carry every property
# ---------------------------------------------------------------------------------------------
#: The compiled blocks against the numpy reference with every property on, relative to each block's
#: largest entry: measured <= 2.9e-16, 1.3 eps (the tip's and the damping's terms are added after the rest,
#: in another order than the reference's); the bound of test_modal's comparison, 4 eps.
COMPILED_RTOL = 4 * np.finfo(float).eps


@pytest.mark.parametrize("split", [True, False], ids=["Cw apart", "Cw is Cv"])
def test_the_compiled_blocks_carry_every_property(rng, split):
    """flexarm.modal.compiled.blocks (what ModalSystem forms on cantilever modes) with a hub radius,
    a tip body and both dampings (I_y = 2 I_z, or viscous damping alone so that Cw is Cv) equals
    flexarm.modal.matrices.blocks for every switch of the formulation and every variant, within
    :data:`COMPILED_RTOL`; and its new terms are not zero (the arm's blocks leave the paper arm's)."""
    import itertools

    from flexarm.arm import Formulation
    from flexarm.arm.motion import Kinematics
    from flexarm.modal import compiled
    from flexarm.modal.matrices import blocks
    props = (dict(I_y=2 * PAPER_ARM.I_z, structural_damping=1e-3, viscous_damping=3.0) if split
             else dict(viscous_damping=3.0))
    arm = replace(PAPER_ARM, hub_radius=0.4, tip_mass=0.6, tip_inertia=0.05, **props)
    system = ModalSystem(Case("own", arm, Motion(), 1.0), 6)
    nt = 7
    kin = Kinematics(rng.uniform(0, arm.L, nt), *rng.normal(size=(8, nt)))
    for bits in itertools.product([False, True], repeat=5):
        for moving, beam_weight, axial in itertools.product(["mass", "load"], [True, False], [False, True]):
            args = (system.basis, system.integrals, arm, kin, Formulation(*bits), moving, beam_weight, axial)
            ref, new = blocks(*args), compiled.blocks(*args)
            assert (new.Cw is new.Cv) == (ref.Cw is ref.Cv) == (not split)
            for name in ref.__dataclass_fields__:
                A, B = getattr(ref, name), getattr(new, name)
                assert np.all(np.abs(B - A) <= COMPILED_RTOL * np.max(np.abs(A))), (bits, moving, beam_weight, axial,
                                                                                    name)
    paper = compiled.blocks(system.basis, system.integrals, PAPER_ARM, kin, Formulation())
    mine = system.blocks(kin)
    for name in ("M", "Cv", "Cw", "Kp", "Kq", "C1", "K1", "K2", "Fp", "Fq"):
        A, B = getattr(paper, name), getattr(mine, name)
        assert np.abs(B - A).max() > 1e-6 * np.abs(A).max(), name


# ---------------------------------------------------------------------------------------------
# the paired operators with the q-rows' own damping
# ---------------------------------------------------------------------------------------------
def test_the_paired_operators_carry_their_own_Cw(rng):
    """PairedOps with Cw != Cv: mv, dense, the band stacks of the compiled kernels, factorize and
    the paper's elimination (Eqs. 29-32 with A_w = a_m M + a_c Cw) all solve the same coupled system
    (relative 1e-12; measured 4e-17 of the largest entry), and slicing keeps Cw; taking Cw for Cv
    changes the solution."""
    nt, n = 4, 3
    M = rng.normal(size=(nt, n, n)) + 5 * np.eye(n)
    Cv, Cw, C1, Kp, K1, K2, Kq = rng.normal(size=(7, nt, n, n))
    Fp, Fq = rng.normal(size=(2, nt, n))
    ops = PairedOps(M, Cv, C1, Kp, K1, K2, Kq, Fp, Fq, Cw=Cw)
    Md, Cd, Kd = ops.dense()
    assert np.array_equal(Cd[:, n:, n:], Cw) and np.array_equal(Cd[:, :n, :n], Cv)
    x = rng.normal(size=(nt, 2 * n, 2))
    for which, D in (("M", Md), ("C", Cd), ("K", Kd)):
        assert np.allclose(ops.mv(which, x), D @ x, rtol=1e-12, atol=1e-12)
    terms = ops.terms(0, nt)
    for band, dense in zip(np.moveaxis(terms.bands, 1, 0), (Md, Cd, Kd)):
        assert np.array_equal(dense_from_band(band, 2 * n - 1), dense)
    rhs = rng.normal(size=(nt, 2 * n, 1))
    want = np.linalg.solve(2.0 * Md + 0.3 * Cd, rhs)
    for solve in (ops.factorize(2.0, 0.3, 0.0), ops.eliminate(2.0, 0.3)):
        assert np.allclose(solve(rhs), want, rtol=1e-12, atol=1e-12)
    assert np.allclose(ops.factorize(1.0, 0.3, 0.7)(rhs), np.linalg.solve(Md + 0.3 * Cd + 0.7 * Kd, rhs))
    part = ops[1:3]
    assert np.array_equal(part.Cw, Cw[1:3]) and part.Cw is not part.Cv
    same = PairedOps(M, Cv, C1, Kp, K1, K2, Kq, Fp, Fq)
    part = same[0:2]
    assert same.Cw is same.Cv and part.Cw is part.Cv
    assert np.abs(same.eliminate(2.0, 0.3)(rhs) - want).max() > 1e-3


# ---------------------------------------------------------------------------------------------
# whole runs
# ---------------------------------------------------------------------------------------------
def _peak(r):
    return float(np.sqrt(r.tip_v**2 + r.tip_w**2).max())


def _residual(r, after=9.0):
    """The peak-to-peak tip v and w (m) after the motion of case 5 has stopped (t >= 9 s)."""
    k = r.t >= after
    return float(np.ptp(r.tip_v[k])), float(np.ptp(r.tip_w[k]))


@pytest.fixture(scope="module")
def paper_run():
    return flexarm.run(RunSpec("case5", "modal", n_modes=5, dt=2e-3))


#: Each property on case 5 (5 modes, dt = 2 ms, Newmark): the largest change of the tip vector over
#: the run relative to the paper's arm's peak, measured 2.5e-2 (r_h = 0.5 m), 1.19 (a 0.5 kg tip
#: mass: a heavier, slower arm whose vibration is out of phase), 0.44 (tau = 1 ms), 0.47
#: (c = 5 N s/m^2); each checked above a fifth of it.
CHANGES = [({"hub_radius": 0.5}, 2.5e-2), ({"tip_mass": 0.5}, 1.19), ({"tip_mass": 0.5, "tip_inertia": 0.02}, 1.19),
           ({"structural_damping": 1e-3}, 0.44), ({"viscous_damping": 5.0}, 0.47)]


@pytest.mark.parametrize("props,change", CHANGES, ids=lambda v: str(v) if isinstance(v, dict) else "")
def test_each_property_in_a_run(paper_run, props, change):
    """Case 5 with each property through flexarm.run (the modal record lists it, RunSpec takes
    it): finite, different from the paper's arm by about the measured amount (:data:`CHANGES`), and
    central difference (dt = 1 ms) within 2 % of the run's peak of Newmark (measured <= 0.25 %)."""
    case = cases.get("case5")
    case = replace(case, arm=replace(case.arm, **props))
    r = flexarm.run(RunSpec(case, "modal", n_modes=5, dt=2e-3))
    assert np.isfinite(r.tip_v).all() and np.isfinite(r.tip_w).all()
    moved = np.sqrt((r.tip_v - paper_run.tip_v) ** 2 + (r.tip_w - paper_run.tip_w) ** 2).max() / _peak(paper_run)
    assert change / 5 < moved < 5 * change, moved
    cd = flexarm.run(RunSpec(case, "modal", n_modes=5, dt=1e-3, integrator="central-difference"))
    assert abs(_peak(cd) / _peak(r) - 1) < 2e-2


@pytest.mark.parametrize("props", [{"structural_damping": 1e-3}, {"viscous_damping": 5.0}], ids=str)
def test_damping_decays_the_residual_vibration(paper_run, props):
    """After case 5's motion stops (8 s) the undamped arm rings on (peak-to-peak tip v 4.2e-2 m over
    9-12 s); Kelvin-Voigt damping (tau = 1 ms) leaves 3.1e-3 m, viscous damping (c = 5 N s/m^2)
    4.7e-4 m: each below a fifth of the undamped, and the tip w's below half."""
    case = cases.get("case5")
    r = flexarm.run(RunSpec(replace(case, arm=replace(case.arm, **props)), "modal", n_modes=5, dt=2e-3))
    (v, w), (v0, w0) = _residual(r), _residual(paper_run)
    assert v < v0 / 5 and w < w0 / 2, (v, w, v0, w0)


def test_order_two_carries_the_hub_radius_and_the_tip_mass():
    """Case 5 at order 2 with a hub radius and a tip mass (and viscous damping): finite, close to the
    first order (the terms beyond it are small on the paper's arm: measured 4.8e-3 of the peak) and
    not equal to it."""
    case = cases.get("case5")
    case = replace(case, arm=replace(case.arm, hub_radius=0.5, tip_mass=0.5, viscous_damping=2.0))
    first = flexarm.run(RunSpec(case, "modal", n_modes=5, dt=2e-3))
    second = flexarm.run(RunSpec(case, "modal", n_modes=5, dt=2e-3, order=2))
    diff = np.sqrt((first.tip_v - second.tip_v) ** 2 + (first.tip_w - second.tip_w) ** 2).max() / _peak(first)
    assert np.isfinite(second.tip_v).all() and 1e-3 < diff < 2e-2, diff


def test_the_basis_at_the_last_two_mass_paths_is_kept_and_no_older(monkeypatch):
    """The driver observes chunk k's steps while chunk k + 1's operators are formed: the basis
    at both chunks' mass positions is kept, evaluated once each; a third evicts the oldest."""
    from flexarm.modal import compiled
    system = ModalSystem(cases.get("case3"), 4)
    evaluated, rows = [], compiled.rows
    monkeypatch.setattr(compiled, "rows", lambda basis, s: evaluated.append(s[0]) or rows(basis, s))
    a, b, c = (np.linspace(s0, s0 + 0.1, 5) for s0 in (0.1, 0.3, 0.5))
    at_a, at_b = system.at_mass(a), system.at_mass(b)
    assert system.at_mass(a) is at_a and system.at_mass(b) is at_b and evaluated == [0.1, 0.3]
    system.at_mass(c)
    assert system.at_mass(b) is at_b and system.at_mass(a) is not at_a and evaluated == [0.1, 0.3, 0.5, 0.1]
    assert np.array_equal(system.at_mass(a)[0], at_a[0])
