"""The axial stretch in modal (docs/theory.md 9.1, 9.4, 9.6, 9.7): flexarm.modal.axial.

(a) The stretch's blocks (the a-columns of the p- and q-rows and the a-row) are the sympy
    derivation's (derivation_arm.py) on its polynomial bases, with random values of every new
    property and in every variant; so is the whole system z = [p; q; a] of ModalSystem, with the
    stretch alone and with every other property.
(b) Physics: the bar modes are the bare arm's axial modes, Kelvin-Voigt damps them as the bending
    modes; Hamza-Cherif and Houmat's chordwise frequencies of a spinning cantilever with the
    stretch (tests/data/arm_references.toml), which the inextensible model misses; the paper's
    steel arm barely stretches; central difference's limit includes the axial modes; the
    small-stretch warning and its root strain.
"""

import math
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import derivation_arm as D
from flexarm import modal
from flexarm.arm import Arm, RunSpec, cases
from flexarm.arm.cases import Case
from flexarm.arm.errors import ModelWarning, ParameterError
from flexarm.arm.motion import Kinematics, segments
from flexarm.arm.properties import PAPER_ARM
from flexarm.arm.run import root_strain
from flexarm.modal import ModalSystem
from flexarm.modal.axial import BarModes, axial_blocks, axial_integrals
from flexarm.timestep import frozen
from flexarm.timestep.operators import PairedOps
from test_derivation import PolynomialBasis
from test_derivation_arm import CHI, PHI, SEEDS, VARIANTS, block_errors, random_params, random_state

REFERENCES = tomllib.loads((Path(__file__).parent / "data" / "arm_references.toml").read_text())
HC = REFERENCES["hamza_cherif_houmat_2004"]
RTOL = 1e-10    # relative to the largest entry of a block; measured: <= 2.8e-15 on every block
STATE = ("s", "ds", "dds", "alpha", "dalpha", "ddalpha", "theta", "dtheta", "ddtheta")


def arm_of(P, **changes):
    """The Arm of the derivation's parameters P (EA, EI_y, EI_z and rho A each as given), extensible."""
    return replace(Arm(E=P["EA"], rho=P["rhoA"], A=1.0, I_y=P["EIy"] / P["EA"], I_z=P["EIz"] / P["EA"], L=P["L"],
                       m=P["m"], g=P["g"], hub_radius=P["rh"], tip_mass=P["Mt"], tip_inertia=P["Jt"],
                       structural_damping=P["tau"], viscous_damping=P["c"], extensible=True), **changes)


def params(seed, **fixed):
    """random_params with the tip inertia within what an Arm accepts (J_t <= M_t L^2)."""
    P = random_params(seed, **fixed)
    return {**P, "Jt": min(P["Jt"], 0.9 * P["Mt"] * P["L"] ** 2)}


def kinematics(k):
    return Kinematics(**{n: np.array([k[n]]) for n in STATE})


def stretch_blocks(P, k, moving="mass", beam_weight=True, drive=True, **arm_changes):
    """modal.axial's blocks at one state on the derivation's bases, keyed as D.BLOCK_KEYS."""
    phi, chi = PHI(P["L"]), CHI(P["L"])
    b = axial_blocks(phi, chi, axial_integrals(phi, chi), arm_of(P, **arm_changes), kinematics(k), moving,
                     beam_weight, axial_inertia=not drive)
    return {("p", "a", 1): b.C_pa[0], ("p", "a", 0): b.K_pa[0], ("q", "a", 1): b.C_qa[0], ("q", "a", 0): b.K_qa[0],
            ("a", "a", 2): b.Mu[0], ("a", "p", 1): b.C_ap[0], ("a", "q", 1): b.C_aq[0], ("a", "a", 1): b.C_aa[0],
            ("a", "p", 0): b.K_ap[0], ("a", "q", 0): b.K_aq[0], ("a", "a", 0): b.K_aa[0],
            ("a", None, None): b.Fu[0]}


# ---------------------------------------------------------------------------------------------
# (a) against the derivation
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("moving,beam_weight,drive", VARIANTS, ids=str)
def test_the_stretch_blocks_are_the_derived_equations(seed, moving, beam_weight, drive):
    """Every block with an a (C_pa, K_pa, C_qa, K_qa and the a-row, Fu included) equals the
    derivation's, with random r_h, M_t, J_t, tau (and every other parameter), for the moving mass,
    the moving load, the weightless arm and the mass tied to the arm (axial_inertia)."""
    P = params(seed)
    k = random_state(seed, P["L"])
    evaluate, _, _ = D.piece_blocks()
    derived = evaluate(P, k, D.pieces_for(moving, beam_weight, drive))
    mine = stretch_blocks(P, k, moving, beam_weight, drive)
    errors = block_errors(derived, mine, keys=list(mine))
    bad = {key: e for key, e in errors.items() if not e <= RTOL}
    assert not bad, f"stretch blocks disagreeing with the derivation: {bad}"


@pytest.mark.parametrize("change,key", [({"hub_radius": 0.0}, ("a", None, None)),
                                        ({"tip_mass": 0.0, "tip_inertia": 0.0}, ("a", "a", 2)),
                                        ({"tip_inertia": 0.0}, ("p", "a", 0)),
                                        ({"structural_damping": 0.0}, ("a", "a", 1))],
                         ids=["hub", "tip mass", "tip tilt", "Kelvin-Voigt"])
def test_the_comparison_sees_each_property(change, key):
    """Each new property counts in the stretch's blocks: without it, the block that carries it
    leaves the derivation's."""
    P = params(1)
    k = random_state(1, P["L"])
    evaluate, _, _ = D.piece_blocks()
    derived = evaluate(P, k, D.pieces_for())
    assert block_errors(derived, stretch_blocks(P, k, **change), keys=[key])[key] > 1e-3


def _system_blocks(system, P, k):
    """ModalSystem's coefficients at one state as D.BLOCK_KEYS: the dense z = [p; q; a] cut into
    the families' blocks."""
    ops = system.coefficients(kinematics(k))
    M, C, K = (A[0] for A in ops.dense())
    n, na = D.N, D.NA
    cut = {"p": slice(0, n), "q": slice(n, 2 * n), "a": slice(2 * n, 2 * n + na)}
    out = {}
    for r_, rows in cut.items():
        for c_, cols in cut.items():
            for o, A in ((2, M), (1, C), (0, K)):
                out[(r_, c_, o)] = A[rows, cols]
        out[(r_, None, None)] = ops.F[0, rows]
    return out


#: The new properties off but the stretch, and all of them on (random values).
OTHERS = {"stretch alone": dict(rh=0.0, Mt=0.0, Jt=0.0, tau=0.0, c=0.0), "every property": {}}


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("moving,beam_weight,drive", VARIANTS, ids=str)
@pytest.mark.parametrize("others", OTHERS, ids=str)
def test_the_extensible_modal_system_is_the_derived_equations(seed, moving, beam_weight, drive, others):
    """ModalSystem on the derivation's bases with extensible = true, alone or with every other new
    property (random values): every block of the (2n + n_a) system, the inertia couplings between
    families (zero) included, is the derivation's, for every variant."""
    P = params(seed, **OTHERS[others])
    k = random_state(seed, P["L"])
    arm = arm_of(P)
    case = Case("at rest", arm, segments([(1.0, {})], (0.5 * arm.L, 0.0, 0.0)), 1.0, beam_weight=beam_weight)
    system = ModalSystem(case, moving=moving, basis=PHI(P["L"]), axial_basis=CHI(P["L"]), axial_inertia=not drive)
    assert system.n_dof == 2 * D.N + D.NA
    evaluate, _, _ = D.piece_blocks()
    derived = evaluate(P, k, D.pieces_for(moving, beam_weight, drive))
    errors = block_errors(derived, _system_blocks(system, P, k), keys=list(D.BLOCK_KEYS))
    bad = {key: e for key, e in errors.items() if not e <= RTOL}
    assert not bad, f"the extensible system disagreeing with the derivation: {bad}"


def test_an_inextensible_arm_keeps_the_paired_operators():
    """The stretch is built only for an extensible arm: the paper's arm keeps its 2n unknowns and
    the paired (compiled) operators."""
    kin = cases.get("case5").motion.evaluate(np.array([1.0, 2.0]))
    plain = ModalSystem(cases.get("case5"), 5)
    assert plain.stretch is None and plain.n_dof == 10 and isinstance(plain.coefficients(kin), PairedOps)
    ext = ModalSystem(replace(cases.get("case5"), arm=replace(PAPER_ARM, extensible=True)), 5)
    assert ext.n_dof == 15 and ext.coefficients(kin).dense()[0].shape == (2, 15, 15)


# ---------------------------------------------------------------------------------------------
# (b) physics
# ---------------------------------------------------------------------------------------------
def test_the_bar_modes_are_the_bare_arms_axial_modes():
    """With no moving mass and at rest, the axial frequencies of the extensible paper arm are the
    clamped-free bar's, (2k - 1) pi / (2L) sqrt(E/rho) (the first 4065.5 rad/s), to round-off
    (measured 3e-16); the bending ones are the inextensible arm's."""
    arm = replace(PAPER_ARM, m=0.0, extensible=True)
    rest = Case("rest", arm, segments([(1.0, {})], (1.0, 0.0, 0.0)), 1.0)
    n = 5
    got = ModalSystem(rest, n).frequencies(0.5)
    bar = (2 * np.arange(1, n + 1) - 1) * math.pi / (2 * arm.L) * math.sqrt(arm.E / arm.rho)
    assert bar[0] == pytest.approx(4065.5, abs=0.1)
    bending = ModalSystem(replace(rest, arm=replace(arm, extensible=False)), n).frequencies(0.5)
    want = np.sort(np.concatenate([bending, bar]))
    assert np.max(np.abs(got / want - 1)) < 1e-12
    basis = BarModes(3, arm.L)
    chi, d1, _ = basis.evaluate([0.0, arm.L])
    assert np.all(chi[0] == 0) and np.max(np.abs(d1[1])) < 1e-12 * basis.wavenumber


def test_kelvin_voigt_damps_the_stretch_as_the_bending():
    """Kelvin-Voigt damping is tau times the stiffness, axial (tau EA Chi1) as bending: on the bare
    arm at rest, horizontal and weightless, every mode of z = [p; q; a] has zeta = tau omega / 2
    (docs/theory.md 9.6; measured to 2e-13), the axial ones included (the first at 4065 rad/s)."""
    tau = 1e-5
    arm = replace(PAPER_ARM, m=0.0, g=0.0, structural_damping=tau, extensible=True)
    rest = Case("rest", arm, segments([(1.0, {})], (1.0, 0.0, 0.0)), 1.0)
    lam = frozen.eigenvalues(ModalSystem(rest, 4).operators([0.5]))[0]
    omega, zeta = np.abs(lam), -lam.real / np.abs(lam)
    assert np.max(np.abs(zeta / (tau * omega / 2) - 1)) < 1e-10
    assert np.any(np.abs(omega / 4065.5 - 1) < 1e-4)


def spinning(mu, extensible=True, slenderness=HC["slenderness"]):
    """A cantilever spinning at mu = Omega sqrt(rho A L^4 / EI) about Z through its root, theta = 0,
    no gravity and no mass, in units where rho A = EI = L = 1: EA = slenderness^2."""
    arm = Arm(E=slenderness**2, rho=1.0, A=1.0, I_y=slenderness**-2, I_z=slenderness**-2, L=1.0, m=0.0, g=0.0,
              extensible=extensible)
    motion = segments([(1.0, {"s": ("rate", 0.0), "alpha": ("rate", float(mu)), "theta": ("rate", 0.0)})],
                      (0.5, 0.0, 0.0))
    return Case("spinning", arm, motion, 1.0)


def chordwise(mu, n, extensible=True):
    """The lowest frequency of the spinning cantilever (the first chordwise one at theta = 0: the
    flapwise one is higher at every speed of the table), non-dimensional."""
    f = ModalSystem(spinning(mu, extensible), n).frequencies(0.5)
    return float(f[f > 1e-9][0])


#: (modes, relative tolerance) by speed: measured errors against Table 2 at 16 modes <= 2.0e-5
#: for mu <= 10 (the table's rounding and the cantilever modes' convergence, as 9.8's 1.8e-5 on
#: Legendre functions); at mu = 50 the centrifugal tension (Fx(0) = 1250 EI / L^2) makes the
#: cantilever modes converge slowly (+5.5e-2 at 8 modes, +6.0e-3 at 16, +9.4e-4 at 24) and 40 modes
#: give -2.1e-4 (9.8's converged value is -3.6e-4).
HC_MODES = {50.0: (40, 5e-4)}


@pytest.mark.parametrize("i", range(len(HC["mu"])), ids=lambda i: f"mu={HC['mu'][i]}")
def test_the_published_chordwise_frequencies_with_the_stretch(i):
    """Hamza-Cherif and Houmat's first chordwise frequencies (slenderness 70) through
    ModalSystem.frequencies on a spinning case; the inextensible model misses them by more than
    1.5 % from mu = 10 (measured +1.59 % at mu = 10, +42.4 % at mu = 50, 40 modes)."""
    mu, want = HC["mu"][i], HC["chordwise"][i]
    n, tol = HC_MODES.get(mu, (16, 5e-5))
    assert abs(chordwise(mu, n) / want - 1) < tol
    if mu >= 10:
        assert chordwise(mu, n, extensible=False) / want - 1 > (0.4 if mu == 50 else 0.015)


def test_the_chordwise_frequency_converges_with_the_modes():
    """At mu = 50 the error falls with every 8 modes more (measured +5.5e-2, +6.0e-3, +9.4e-4,
    +2.7e-5 at 8, 16, 24, 32). The bar modes converge far faster than the bending: with 10
    bending modes, 1, 2, 5 and 10 bar modes differ from 40 by 4.3e-4, 1.3e-5, 3.3e-7 and 6.9e-9,
    so the default (as many as the bending modes) leaves the error to the bending basis (3e-2)."""
    want = HC["chordwise"][HC["mu"].index(50.0)]
    errors = [abs(chordwise(50.0, n) / want - 1) for n in (8, 16, 24, 32)]
    assert all(a > 2 * b for a, b in zip(errors, errors[1:])), errors
    lowest = lambda f: float(f[f > 1e-9][0])
    by_axial = [lowest(ModalSystem(spinning(50.0), 10, axial_basis=BarModes(na, 1.0)).frequencies(0.5))
                for na in (1, 2, 5, 40)]
    changes = [abs(f / by_axial[-1] - 1) for f in by_axial[:-1]]
    assert all(a > 10 * b for a, b in zip(changes, changes[1:])), changes
    default = lowest(ModalSystem(spinning(50.0), 10).frequencies(0.5))
    assert abs(default / by_axial[-1] - 1) < 1e-7


def _extensible(case):
    return replace(case, arm=replace(case.arm, extensible=True))


#: (case, start, bound) and the measured change at 5 modes, dt = 1 ms: case5 1.23e-6, from its
#: static sag 1.7e-7; case1 1.16e-5 (its rate step's impulse sets the axial modes ringing).
BARELY = [("case5", "straight", 1e-5), ("case5", "static", 1e-6), ("case1", "straight", 5e-5)]


@pytest.mark.parametrize("name,start,bound", BARELY, ids=lambda v: str(v))
def test_the_paper_arm_barely_stretches(name, start, bound):
    """The extensible paper arm (steel: EA = 8.4e7 N) on case 5 and on case 1 (a rate step, E6's
    velocity jump of z = [p; q; a]): the tip deflections are finite and within ``bound`` of the
    inextensible arm's (tip-vector measure; the stretch's coupling is of order
    (alpha' / omega_axial)^2, with the weight's axial load), but not equal (above 1e-8: the stretch
    is in the run); no small-stretch warning."""
    case = cases.get(name, start=start)
    plain = modal.solve(case, n_modes=5, dt=1e-3)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ext = modal.solve(_extensible(case), n_modes=5, dt=1e-3)
    assert not [w for w in caught if "axial strain" in str(w.message)]
    assert np.all(np.isfinite(ext.tip_v)) and np.all(np.isfinite(ext.tip_w))
    peak = np.max(np.hypot(plain.tip_v, plain.tip_w))
    change = np.max(np.hypot(ext.tip_v - plain.tip_v, ext.tip_w - plain.tip_w)) / peak
    assert 1e-8 < change < bound, change


def test_central_difference_sees_the_axial_modes():
    """The central-difference limit includes the axial modes: with 5 modes the paper arm's highest
    bending frequency (about 1490 rad/s) allows dt = 1 ms, the first axial mode (4065 rad/s, and
    the fifth at 9 times it) does not: refused before any work, the message saying the axial
    modes' limit shrinks like 1/n."""
    case = cases.get("case5")
    assert ModalSystem(case, 5).highest_frequency(1e-3) < 0.9 * 2 / 1e-3
    ext = _extensible(case)
    assert ModalSystem(ext, 5).highest_frequency(1e-3) > 9 * 4065.0
    with pytest.raises(ParameterError, match=r"5 modes and 5 axial modes.*1/n \(axial\)"):
        modal.solve(ext, n_modes=5, dt=1e-3, integrator="central-difference")


@pytest.mark.parametrize("Omega,bound", [(5.0, 1e-5), (20.0, 1e-4)])
def test_the_root_strain_is_the_stretch_of_the_spinning_arm(Omega, bound):
    """The warning's root strain Fx(0)/EA (hub radius, the moving mass at the tip, a tip mass) is
    EA u'(0) of the stretch in steady spin (K z = -F at a constant alpha', horizontal and
    weightless) on an axial basis that holds it (x^1..x^4: every load is at the tip or smooth): they
    differ by the stretch's own centrifugal softening, of order (Omega / omega_axial)^2 (measured
    2.4e-6 at Omega = 5 rad/s, 3.8e-5 at 20)."""
    arm = replace(PAPER_ARM, m=1.0, g=0.0, hub_radius=0.5, tip_mass=0.8, extensible=True)
    case = Case("spin", arm, segments([(1.0, {"alpha": ("rate", Omega)})], (arm.L, 0.0, 0.0)), 1.0)
    monomials = PolynomialBasis(arm.L, [[0] * k + [1] + [0] * (4 - k) for k in range(1, 5)])
    ops = ModalSystem(case, 3, axial_basis=monomials).operators(np.array([0.5]))
    z = np.linalg.solve(ops.dense()[2][0], -ops.F[0])
    assert np.max(np.abs(z[:6])) <= 1e-12 * abs(z[6])     # no bending in a horizontal steady spin
    stretch = z[6] / arm.L                                # u'(0): only x^1 has a slope at the root
    strain = root_strain(RunSpec(case, "modal", n_modes=3, dt=1e-3), np.array([0.5]))
    assert abs(stretch / strain[0, 0] - 1) < bound and strain[1, 0] == strain[0, 0]


def test_the_small_stretch_warning():
    """Spinning at mu = 50, slenderness 70, the root strain is rho A Omega^2 L^2 / (2 EA) = 0.255:
    warned, with the value; the same arm inextensible, or spinning at mu = 10 (0.0102 -> 1.02e-2
    > 1e-2: warned; mu = 9, 0.0083: not), is not warned about the stretch."""
    def strain_warnings(case):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            modal.solve(replace(case, t_end=0.01), n_modes=3, dt=1e-3)
        return [str(w.message) for w in caught
                if issubclass(w.category, ModelWarning) and "axial strain" in str(w.message)]

    fired = strain_warnings(spinning(50.0))
    assert len(fired) == 1 and "0.255" in fired[0] and "past 0.01" in fired[0]
    assert strain_warnings(spinning(50.0, extensible=False)) == []
    assert len(strain_warnings(spinning(10.0))) == 1
    assert strain_warnings(spinning(9.0)) == []
