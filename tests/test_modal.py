"""The modal discretization against closed forms and published values, and its run-level behaviour."""

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from flexarm import modal
from flexarm.arm import PAPER_ARM, Formulation, cases
from flexarm.timestep import schemes
from flexarm.arm import RunSpec
from flexarm.arm.cases import Case
from flexarm.arm.run import run
from flexarm.timestep.driver import integrate
from flexarm.arm.motion import segments
from flexarm.modal import compiled
from flexarm.modal.basis import partial_gram
from flexarm.modal.matrices import blocks
from flexarm.modal.system import ModalSystem

from conftest import random_kinematics, resting, spinning_vertical_arm


# Static tip deflection, mass at the tip (docs/theory.md section 7). With n modes the error
# falls like n^-3 (tip load); measured at n = 40: 6.4e-7 (mass only) and 1.9e-7 (with the
# self-weight). Bound: 3x the measured error.
@pytest.mark.parametrize("formulation, rtol", [("paper", 2e-6), ("consistent", 6e-7)])
def test_static_tip_deflection(formulation, rtol):
    a = PAPER_ARM
    exact = a.m * a.g * a.L**3 / (3 * a.EI_y)
    if formulation == "consistent":
        exact += a.rho_A * a.g * a.L**4 / (8 * a.EI_y)
    case = resting(a, a.L, start="static")
    errors = []
    for n in (20, 40):
        system = ModalSystem(case, n, formulation)
        x = system.static_state()
        errors.append(x[n:] @ system._tip / -exact - 1)
        assert np.max(np.abs(x[:n])) == 0.0                      # no load in the horizontal plane
    assert abs(errors[1]) < rtol
    assert 2.7 < math.log2(errors[0] / errors[1]) < 3.3           # n^-3


def test_static_start_is_an_equilibrium():
    case = resting(PAPER_ARM, 0.0, t_end=0.5, start="static")
    r = modal.solve(case, n_modes=8)
    sag = PAPER_ARM.rho_A * PAPER_ARM.g * PAPER_ARM.L**4 / (8 * PAPER_ARM.EI_y)   # the mass sits at the root
    assert abs(r.tip_w[0] / -sag - 1) < 1e-5
    assert np.max(np.abs(r.tip_w - r.tip_w[0])) < 1e-12 and np.max(np.abs(r.tip_v)) == 0.0


def test_cantilever_frequencies_of_the_bare_arm():
    arm = replace(PAPER_ARM, m=0.0, I_y=2 * PAPER_ARM.I_z)       # distinct planes: v uses EI_z, w EI_y
    omega = modal.frequencies(resting(arm, 0.0), 0.0, n_modes=6)
    lam = np.array([1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349, 14.1371683910])
    v = lam**2 * np.sqrt(arm.EI_z / (arm.rho_A * arm.L**4))
    w = lam**2 * np.sqrt(arm.EI_y / (arm.rho_A * arm.L**4))
    assert np.allclose(omega[:10], np.sort(np.concatenate([v, w])), rtol=1e-9)


# Flapwise frequencies of a uniform cantilever spinning about an axis through its root,
# non-dimensional omega sqrt(rho A L^4 / EI) against Omega sqrt(rho A L^4 / EI): the
# classical values (Wright et al. 1982; Hodges and Rutkowski 1981), printed to 4 decimals.
@pytest.mark.parametrize("spin, flap", [(1.0, 3.6816), (2.0, 4.1373), (12.0, 13.1702)])
def test_spinning_arm_frequencies(spin, flap):
    arm = replace(PAPER_ARM, m=0.0, g=0.0)
    unit = math.sqrt(arm.EI_y / (arm.rho_A * arm.L**4))
    case = Case("spin", arm, segments([(1.0, {"alpha": ("rate", spin * unit)})]), 1.0)
    omega = modal.frequencies(case, 0.5, n_modes=20) / unit
    assert abs(omega[1] - flap) < 6e-5                            # w: flapwise, out of the plane of rotation
    assert abs(omega[0]**2 / (omega[1]**2 - spin**2) - 1) < 1e-10  # v: in-plane, softened by -Omega^2 M


def test_rate_step_jump_of_case1_at_t5():
    """Stopping alpha' = 0.4 pi: the arm's material keeps moving, tip v' jumps by about -0.4 pi L."""
    expected = -0.4 * math.pi * PAPER_ARM.L
    relative = {}
    for n in (5, 40):
        system = ModalSystem(cases.get("case1"), n)
        relative[n] = system.velocity_jump(5.0, np.zeros(2 * n))[:n] @ system._tip / expected - 1
    # measured: 7.4e-3 at n = 5, 1.2e-4 at n = 40 (the modes represent x slowly: it has no free end)
    assert abs(relative[5]) < 1e-2 and abs(relative[40]) < 2e-4
    # the state reached at t = 5 adds the s-step's share, m f^T f1 x: small beside the rotation's
    system = ModalSystem(cases.get("case1"), 5)
    _, X = integrate(system, 5.0, 1e-3, *system.initial_state(), schemes.newmark(), lambda t, l, X: X)
    jump = system.velocity_jump(5.0, X[-1])[:5] @ system._tip
    assert abs(jump / expected - 1) < 2e-2 and jump != system.velocity_jump(5.0, np.zeros(10))[:5] @ system._tip


def test_paper_elimination_equals_direct_solve():
    case = cases.get("case3")
    spec = RunSpec(case, n_modes=5, dt=1e-3, formulation="paper", integrator="central-difference")
    system = ModalSystem(case, 5, "paper")
    schur = run(spec, system, schemes.CentralDifference(elimination=True))
    direct = run(spec, system, schemes.CentralDifference(elimination=False))
    scale = np.max(np.abs(direct.tip_w))
    # measured 8e-13 of the largest deflection after 10 000 steps
    assert np.max(np.abs(schur.tip_w - direct.tip_w)) < 1e-11 * scale
    assert np.max(np.abs(schur.tip_v - direct.tip_v)) < 1e-11 * scale


@pytest.mark.parametrize("formulation", ["paper", "consistent"])
def test_moving_load_differs_from_moving_mass_by_the_inertia_terms_exactly(rng, formulation):
    system = ModalSystem(cases.get("case3"), 4, formulation)
    kin = random_kinematics(rng, rng.uniform(0.1, 1.9, 3))
    f = Formulation.parse(formulation)
    b = lambda arm, moving: blocks(system.basis, system.integrals, arm, kin, f, moving)
    arm, no_g = PAPER_ARM, replace(PAPER_ARM, g=0.0)
    mass, load = b(arm, "mass"), b(arm, "load")
    inertia, bare = b(no_g, "mass"), b(replace(no_g, m=0.0), "mass")
    for name in mass.__dataclass_fields__:
        diff = getattr(mass, name) - getattr(load, name)
        assert np.allclose(diff, getattr(inertia, name) - getattr(bare, name), rtol=1e-12, atol=1e-9)
    # and the load keeps exactly the mass's weight: m g cos(theta) f^T in Fq, -[x < s] m g sin(theta) in Fx
    weightless = b(replace(arm, m=0.0), "load")
    f_s = system.basis.evaluate(kin.s)[0]
    assert np.allclose(load.Fq - weightless.Fq, (arm.m * arm.g * np.cos(kin.theta))[:, None] * f_s, rtol=1e-12)
    axial = -(arm.m * arm.g * np.sin(kin.theta))[:, None, None] * partial_gram(system.basis, kin.s)
    assert np.allclose(load.Kp - weightless.Kp, axial, rtol=1e-12, atol=1e-9)
    assert np.max(np.abs(mass.Cv - load.Cv)) > 0 and np.max(np.abs(mass.M - load.M)) > 0


# The compiled blocks (flexarm.modal.compiled: what ModalSystem evaluates on cantilever modes)
# against the numpy reference, flexarm.modal.matrices.blocks, for every switch, relative to each
# block's largest entry over the run (and each mode's rows to their largest over the points): at
# one time the scale of its own entries is ill-conditioned near the clamp, where the mass's rows
# are a cancellation of O(1) terms down to 1e-8 (40 modes, s = 1e-4 m). Measured: up to 0.66 eps
# (blocks) and 1.1 eps (rows) on machines whose numpy exp, sin, cos differ from the compiled ones
# by an ulp, bit for bit on others. Bound: 4 eps, the round-off of a reordered sum.
COMPILED_BLOCKS_RTOL = 4 * np.finfo(float).eps


@pytest.mark.parametrize("n_modes", [1, 5, 40])
def test_the_compiled_blocks_are_the_reference_blocks(rng, n_modes):
    system = ModalSystem(cases.get("case3"), n_modes)
    basis, L = system.basis, system.basis.L
    s = np.r_[0.7, 0.0, 1e-4, rng.uniform(0, L, 12), L, 0.7, 0.0, 0.3 + 2.5e-4, 0.3]    # unsorted, repeated
    kin = random_kinematics(rng, s)
    for bits in itertools.product([False, True], repeat=5):
        for moving, beam_weight, axial in itertools.product(["mass", "load"], [True, False], [False, True]):
            args = (basis, system.integrals, PAPER_ARM, kin, Formulation(*bits), moving, beam_weight, axial)
            ref, new = blocks(*args), compiled.blocks(*args)
            for name in ref.__dataclass_fields__:
                A, B = getattr(ref, name), getattr(new, name)
                assert np.all(np.abs(B - A) <= COMPILED_BLOCKS_RTOL * np.max(np.abs(A))), (bits, moving, beam_weight,
                                                                                          axial, name)
    for x, y in zip(compiled.rows(basis, s), basis.evaluate(s)):
        assert np.all(np.abs(x - y) <= COMPILED_BLOCKS_RTOL * np.max(np.abs(y), axis=0, keepdims=True))
    G = compiled.partial_gram(basis, s)
    whole = np.max(np.abs(partial_gram(basis, [L])[0]))
    assert np.max(np.abs(G - partial_gram(basis, s))) <= 2e-15 * whole     # measured up to 8.4e-16
    assert np.all(G[s == 0.0] == 0.0)
    # and ModalSystem takes it: its blocks are the compiled ones
    assert np.array_equal(system.blocks(kin).Kp, compiled.blocks(basis, system.integrals, system.case.arm, kin,
                                                                  system.formulation).Kp)


def test_moving_load_and_moving_mass_responses_differ():
    mass = modal.solve("case5", n_modes=5, dt=1e-3, integrator="newmark")
    load = modal.solve("case5", n_modes=5, dt=1e-3, integrator="newmark", moving="load")
    assert np.max(np.abs(mass.tip_w - load.tip_w)) > 1e-2 * np.max(np.abs(mass.tip_w))


def test_integrators_agree_on_a_smooth_case():
    """Case 5 has no rate steps: all three schemes converge to the same answer at dt = 1e-3."""
    runs = {name: modal.solve("case5", n_modes=5, dt=1e-3, formulation="paper", integrator=name)
            for name in schemes.INTEGRATORS}
    ref = runs["newmark"].tip_w
    for r in runs.values():
        assert np.max(np.abs(r.tip_w - ref)) < 1.2e-2 * np.max(np.abs(ref))   # measured 5.5e-3


def test_an_arm_spinning_about_its_own_axis_splits_its_frequencies_by_the_spin():
    """theta = pi/2, alpha' = Omega: the arm stands on the spin axis. Seen from the turning frame
    its bending frequencies split into omega_i - Omega and omega_i + Omega (the gyroscopic
    C1 = 2 alpha' sin(theta) M, and -Omega^2 M in both planes), and it is not stretched (E4):
    with the printed centripetal factor it would be, and the frequencies rise."""
    case, expected = spinning_vertical_arm()
    assert np.allclose(modal.frequencies(case, 0.5, n_modes=10)[:4], expected, rtol=1e-9)
    printed = modal.frequencies(case, 0.5, n_modes=10, formulation="consistent-E4")[:4]
    assert np.all(printed > expected * (1 + 2e-3))


def test_the_default_number_of_modes_is_the_run_specifications():
    assert ModalSystem(cases.get("case5")).basis.n == RunSpec("case5", "modal").n_modes == 8
