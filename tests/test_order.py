"""The order option (docs/theory.md section 8) as the run specification and the driver see it:
what is refused, and what order 1 leaves unchanged."""

from dataclasses import replace

import numpy as np
import pytest

import flexarm
from flexarm.arm import PAPER_ARM, Formulation, ParameterError, RunSpec, cases
from flexarm.arm import terms as protocol
from flexarm.arm.terms import TERMS, terms_of
from flexarm.timestep import driver

from conftest import elastica_tip, resting


#: The third-order static sag against the elastica, relative, per solver: measured 1.3e-5 (modal,
#: 10 modes, mass at the tip: the modes' own error for a point load; 4.9e-7 with it at the root)
#: and 7.0e-8 (FEM, 32 elements; 1.5e-8): twice those. The linear sag is 9.7e-5 and 2.1e-4 too deep.
STATIC_SAG = {"modal": 2.6e-5, "fem": 1.4e-7}
#: What orders 2 and 3 change in the tip deflection, modal (10 modes) against FEM (32 elements),
#: relative to the change: measured 5.1e-5 (order 2) and 6.5e-5 (order 3) on case 5 cut to 4 s,
#: where the change is 5e-4 of the peak and the solvers' own gap 2.6e-6 of it: twice 6.5e-5.
ORDER_AGREEMENT = 1.3e-4


@pytest.mark.parametrize("fields, named", [
    (dict(order=2, formulation="paper"), "order"),
    (dict(order=2, formulation="consistent-E4"), "order"),
    (dict(order=0), "order"), (dict(order=4), "order"), (dict(order=2.0), "order"), (dict(order=True), "order"),
    (dict(order=2, integrator="central-difference"), "integrator"),
    (dict(fixed_point=True), "fixed_point"),
    (dict(axial_inertia=1), "axial_inertia"), (dict(fixed_point="yes", order=2), "fixed_point"),
])
def test_the_spec_refuses_what_the_orders_do_not_define(fields, named):
    with pytest.raises(ParameterError) as e:
        RunSpec("case5", **fields)
    assert e.value.name == named


def test_the_third_order_needs_one_bending_stiffness_and_the_exact_model_has_no_order():
    case = cases.get("case5")
    case = replace(case, arm=replace(case.arm, I_y=2 * case.arm.I_z))
    RunSpec(case, "fem", order=2)
    with pytest.raises(ParameterError, match="I_y"):
        RunSpec(case, "fem", order=3)
    for name in ("order", "axial_inertia", "fixed_point"):
        with pytest.raises(ParameterError) as e:
            RunSpec("case5", "exudyn", **{name: 1 if name == "order" else False})
        assert e.value.name == name


def test_defaults_and_round_trip():
    """Order 1 without A by default, A with order >= 2 unless switched off; the spec survives
    its dict (the cache key and the CSV header)."""
    assert (RunSpec("case5").order, RunSpec("case5").axial_inertia, RunSpec("case5").fixed_point) == (1, False, False)
    assert RunSpec("case5", order=2).axial_inertia and not RunSpec("case5", order=2, axial_inertia=False).axial_inertia
    assert RunSpec("case5", axial_inertia=True).axial_inertia
    for spec in (RunSpec("case5", "fem", order=3, fixed_point=True), RunSpec("case3", axial_inertia=True)):
        assert RunSpec.from_dict(spec.to_dict()) == spec
    assert terms_of(1) == () and terms_of(2) == ("P", "Y") and terms_of(3) == TERMS


# ---------------------------------------------------------------------------------------------
# The protocol of the terms (flexarm.arm.terms), which both solvers implement
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("args, named", [
    (dict(order=2, formulation=Formulation.parse("paper")), "order"),
    (dict(order=3, arm=replace(PAPER_ARM, I_y=2 * PAPER_ARM.I_z)), "order"),
    (dict(order=2, integrator="central-difference"), "integrator"),
    (dict(order=1, fixed_point=True), "fixed_point"),
    (dict(order=4), "order"),
])
def test_the_rules_on_what_combines_are_one_function(args, named):
    """check_order refuses an order beyond its formulation, arm, integrator or fixed point, and
    takes each of them where it is given alone (the systems give no integrator)."""
    given = {"formulation": Formulation(), "arm": PAPER_ARM, **args}
    with pytest.raises(ParameterError) as e:
        protocol.check_order(**given)
    assert e.value.name == named
    assert protocol.check_order(1, Formulation.parse("paper"), PAPER_ARM, "central-difference", False) == 1
    assert protocol.check_order(2, Formulation(), replace(PAPER_ARM, I_y=2 * PAPER_ARM.I_z), "newmark", True) == 2


def test_the_terms_and_parts_are_checked_in_one_place():
    """A subset of TERMS and PARTS; C1 (ONE_STIFFNESS) only with EI_y = EI_z, which decides the
    highest order of an arm too; both solvers refuse through check_terms."""
    from flexarm.fem import FemSystem, higher_order as fem_terms
    from flexarm.modal import ModalSystem, higher_order as modal_terms
    unequal = replace(PAPER_ARM, I_y=2 * PAPER_ARM.I_z)
    assert protocol.check_terms(PAPER_ARM, ["C1", "P"], ["mass"]) == (("C1", "P"), ("mass",))
    assert protocol.check_terms(unequal, TERMS[:2] + TERMS[3:], protocol.PARTS)[0] == ("P", "Y", "C2", "C3")
    for terms, parts, match in ((("Q",), ("beam",), "subset"), (("P",), ("tip",), "subset"),
                                (("C1",), ("beam",), "EI_y != EI_z")):
        with pytest.raises(ParameterError, match=match):
            protocol.check_terms(unequal, terms, parts)
    assert set(protocol.ONE_STIFFNESS) <= set(terms_of(3)) and not set(protocol.ONE_STIFFNESS) & set(terms_of(2))
    case = replace(cases.get("case5"), arm=unequal)
    kin = case.motion.evaluate([1.0])
    for package, system in ((modal_terms, ModalSystem(case, 3, order=2)), (fem_terms, FemSystem(case, 2, order=2))):
        x = np.zeros((1, system.n_dof))
        with pytest.raises(ParameterError, match="EI_y != EI_z"):
            package.forces(system, kin, x, x, x, terms=("C1",))


def test_each_solver_implements_every_term():
    """Every name of TERMS is a switch of both solvers' compiled step, read by name."""
    from flexarm.fem import kernels as fem_kernels
    from flexarm.modal import kernels as modal_kernels
    for kernels in (modal_kernels, fem_kernels):
        assert set(TERMS) <= set(kernels.SWITCHES)
        assert len(set(kernels.SWITCHES)) == len(kernels.SWITCHES)


def test_the_stepper_computes_pieces_a_block_at_a_time(monkeypatch):
    """stepper: a solver's pieces computed once per block of times (BLOCK_BYTES of them), each
    call the step at its time within the block; evaluate: the step at every time, states
    broadcast against the times, a batch of another length refused."""
    kin = cases.get("case5").motion.evaluate(np.linspace(0.0, 1.0, 10))
    calls = []

    def pieces(k):
        calls.append(len(k.s))
        return (np.ascontiguousarray(k.s[:, None]),)

    step = lambda j, s, scale, x, v, a: scale[0] * s[j, 0] * x + v - a
    monkeypatch.setattr(protocol, "BLOCK_BYTES", 4 * 8)                      # 4 times a block
    force = protocol.stepper(kin, pieces, step, (np.array([2.0]),))
    x, v, a = np.ones(3), np.zeros(3), np.zeros(3)
    for i in (0, 3, 1, 9, 8, 4):
        assert np.array_equal(force(i, x, v, a), 2.0 * kin.s[i] * x)
    assert calls == [1, 4, 2, 4]                                    # the sizing time, then times 0-3, 8-9, 4-7
    Q = protocol.evaluate(kin, np.ones((1, 3)), np.zeros(3), np.zeros((10, 3)), pieces, step, (np.array([2.0]),))
    assert np.array_equal(Q, 2.0 * kin.s[:, None] * np.ones((10, 3)))
    with pytest.raises(ParameterError, match="X"):
        protocol.evaluate(kin, np.ones((3, 3)), v, a, pieces, step, (np.array([2.0]),))


def test_a_lagged_system_runs_in_a_stepwise_kernel(monkeypatch):
    """Q is evaluated step by step: the compiled Newmark kernel one step a call (the default), or
    the numpy step (direct, and FLEXARM_KERNEL=numpy); never the transition kernel."""
    class Lagged(driver.System):
        n_dof, lagged = 2, True
    assert driver.resolve("auto", Lagged()) == driver.resolve("compiled", Lagged()) == "compiled"
    assert driver.resolve("direct", Lagged()) == "direct"
    with pytest.raises(ParameterError, match="kernel"):
        driver.resolve("transition", Lagged())
    monkeypatch.setenv(driver.KERNEL_VARIABLE, "numpy")
    assert driver.resolve("auto", Lagged()) == "direct"


@pytest.mark.parametrize("solver, res", [("modal", dict(n_modes=10)), ("fem", dict(n_elements=32))])
def test_the_kernels_and_the_implicit_curvature_agree(solver, res):
    """The compiled and the numpy lagged steps are one algorithm (round-off apart), and solving
    C1 implicitly (its tangent in the step matrix) is what keeps the FEM stable: lagged explicitly,
    C1's EI-scaled stiffness on the mesh's highest modes goes unstable at dt = 5e-4 s (measured at
    t = 0.37 s with 32 elements); the modal basis's highest mode is far lower."""
    from flexarm.arm.run import run as run_system
    from flexarm import fem, modal
    case = replace(cases.get("case5", start="static"), t_end=0.6)
    spec = RunSpec(case, solver, dt=5e-4, order=3, **res)
    a, b = (flexarm.run(spec, kernel=k) for k in ("auto", "direct"))
    # measured 1.1e-10 (fem, 32 elements: the numpy step's dense inverse with the tangent, of an
    # ill-conditioned step matrix, against the banded LU) and 1e-15 (modal); about three times that
    assert np.max(np.abs(a.tip_w - b.tip_w)) < 3e-10 * np.max(np.abs(a.tip_w))
    system = (modal if solver == "modal" else fem).solver.system(spec)
    system.stiffness = lambda kin: None                                  # C1 lagged like the rest
    if solver == "fem":
        with pytest.raises(flexarm.arm.NonFiniteError):
            run_system(spec, system)
    else:
        c = run_system(spec, system)                                     # measured 1.3e-9: twice that
        assert np.max(np.abs(a.tip_w - c.tip_w)) < 2.6e-9 * np.max(np.abs(a.tip_w))


@pytest.mark.parametrize("solver, res, bound", [("modal", dict(n_modes=4), 2e-15), ("fem", dict(n_elements=4), 2e-13)])
def test_both_kernels_iterate_one_fixed_point(solver, res, bound, monkeypatch):
    """The compiled and the numpy lagged steps share one fixed-point loop: with fixed_point they
    agree to round-off (measured 6e-16 modal, 7e-14 fem; about three times that), and a fixed
    point that cannot converge (one pass, zero tolerance) fails in both at the first step's end,
    with the same message."""
    case = replace(cases.get("case5", start="static"), t_end=0.6)
    spec = RunSpec(case, solver, dt=1e-3, order=3, fixed_point=True, **res)
    a, b = (flexarm.run(spec, kernel=k) for k in ("auto", "direct"))
    assert np.max(np.abs(a.tip_w - b.tip_w)) < bound * np.max(np.abs(a.tip_w))
    monkeypatch.setattr(driver, "FIXED_POINT_PASSES", 1)
    monkeypatch.setattr(driver, "FIXED_POINT_TOL", 0.0)
    failures = []
    for kernel in ("auto", "direct"):
        with pytest.raises(flexarm.arm.NonFiniteError, match="did not converge in 1 passes") as e:
            flexarm.run(spec, kernel=kernel)
        failures.append((e.value.t, str(e.value)))
    assert failures[0] == failures[1] and failures[0][0] == spec.dt


@pytest.mark.parametrize("solver", ["modal", "fem"])
def test_axial_inertia_changes_only_where_the_mass_accelerates(solver):
    """Term A is m s'' on [0, s]: case 5 accelerates the mass, so the runs differ; with the mass
    sliding at a constant rate (case 1 while s' = 0.25) they are the same to round-off."""
    res = dict(n_modes=4) if solver == "modal" else dict(n_elements=8)
    run = lambda name, **f: flexarm.run(RunSpec(cases.get(name, ramp=None), solver, dt=2e-3, **res, **f))
    a, b = run("case5"), run("case5", axial_inertia=True)
    assert np.max(np.abs(a.tip_w - b.tip_w)) > 1e-6 * np.max(np.abs(a.tip_w))
    short = replace(cases.get("case1"), t_end=2.0)
    a, b = (flexarm.run(RunSpec(short, solver, dt=2e-3, **res, axial_inertia=f)) for f in (False, True))
    assert np.max(np.abs(a.tip_w - b.tip_w)) <= 1e-12 * np.max(np.abs(a.tip_w))


@pytest.mark.parametrize("order", [2, 3])
def test_modal_and_fem_agree_beyond_first_order(order):
    """The two discretizations of the terms beyond first order are independent transcriptions
    (docs/theory.md 8.3: the Galerkin tensor H against running integrals along the mesh): on
    case 5 (static start, cut to 4 s) what the order changes in the tip deflection is the same
    in both to :data:`ORDER_AGREEMENT` of itself."""
    case = replace(cases.get("case5", start="static"), t_end=4.0)
    run = lambda solver, o, **res: flexarm.run(RunSpec(case, solver, dt=5e-4, order=o, **res))
    tip = lambda r: np.column_stack([r.tip_v, r.tip_w])
    (m1, f1), (m, f) = [(tip(run("modal", o, n_modes=10)), tip(run("fem", o, n_elements=32))) for o in (1, order)]
    change = np.max(np.abs(m - m1))
    assert change > 1e-4 * np.max(np.abs(m1))                            # the terms do something
    assert np.max(np.abs((m - m1) - (f - f1))) < ORDER_AGREEMENT * change


@pytest.mark.parametrize("solver, res", [("modal", dict(n_modes=10)), ("fem", dict(n_elements=32))])
@pytest.mark.parametrize("s0", [0.0, PAPER_ARM.L])
def test_the_third_order_static_sag_is_the_elastica(solver, res, s0):
    """The static start at order 3 solves K z + F + C(z) = 0 (docs/theory.md 8.5): the sag of the
    inextensible arm to third order. Against the elastica (scipy's BVP, independent of both), the
    arm's weight and the mass at the root (case 5's pose) or at the tip: the linear sag is
    too deep by a term of the slope squared, the third-order one is not."""
    a = PAPER_ARM
    case = resting(a, s0, t_end=2e-3, start="static")
    drop, _ = elastica_tip(a.m * a.g if s0 == a.L else 0.0, a.rho_A * a.g, a.EI_y, a.L)
    linear, third = (-flexarm.run(RunSpec(case, solver, dt=1e-3, order=o, **res)).tip_w[0] for o in (1, 3))
    assert linear / drop - 1 > 5e-5                                       # the slope squared
    assert abs(third / drop - 1) < STATIC_SAG[solver]


@pytest.mark.parametrize("solver, res", [("modal", dict(n_modes=6)), ("fem", dict(n_elements=6))])
def test_the_curvature_tangent_is_the_derivative_of_c1(solver, res, rng):
    """The step's C1 tangent (the band the driver adds to K) is dC1/dz: against central
    differences of the solver's own C1 force (measured 1.3e-9 modal, 6.9e-10 FEM: the
    differences' own error; twice the larger), and
    exactly 3 C1(z) times z (C1 is cubic)."""
    from flexarm import fem, modal
    from flexarm.timestep.banded import dense_from_band
    package = modal if solver == "modal" else fem
    case = cases.get("case5", start="static")
    system = package.solver.system(RunSpec(case, solver, order=3, **res))
    kin = case.motion.evaluate(np.array([1.0]))
    C1 = lambda x: package.higher_order.forces(system, kin, x[None], 0 * x[None], 0 * x[None], terms=("C1",))[0]
    x = 0.01 * rng.normal(size=system.n_dof)
    band, Bx = system.stiffness(kin)(0, x)
    B = dense_from_band(band[None], (band.shape[1] - 1) // 2)[0]
    e = 1e-6
    J = np.column_stack([(C1(x + e * d) - C1(x - e * d)) / (2 * e) for d in np.eye(system.n_dof)])
    assert np.max(np.abs(B - J)) < 2.7e-9 * np.max(np.abs(B))
    assert np.max(np.abs(Bx - 3 * C1(x))) < 1e-13 * np.max(np.abs(Bx))
    assert np.max(np.abs(B @ x - Bx)) < 1e-13 * np.max(np.abs(Bx))
    if solver == "modal":                   # the compiled band is the function run by Python (no fastmath)
        from flexarm.modal.kernels import curvature_band
        tab = system.tables
        interpreted, _ = curvature_band.py_func(tab.d1.T, tab.d2.T, tab.w, case.arm.EI_z, x)
        assert np.max(np.abs(band - interpreted)) < 1e-13 * np.max(np.abs(B))
        assert np.array_equal(modal.higher_order.curvature_stiffness(system, x), B)
