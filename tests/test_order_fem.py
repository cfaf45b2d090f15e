"""The FEM's terms beyond first order (docs/theory.md 8): the checks of 8.6 (switch-off, the
per-term values, homogeneity and rest, the third-order static sag) and the lagged step against
the fixed point (8.5)."""

import functools
from dataclasses import replace

import numpy as np
import pytest

from flexarm import fem
from flexarm.arm import PAPER_ARM, NonFiniteError, ParameterError, RunSpec, cases
from flexarm.arm.motion import Kinematics
from flexarm.arm import terms as protocol
from flexarm.arm.terms import TERMS
from flexarm.fem import higher_order, points
from flexarm.fem.mesh import Mesh
from flexarm.fem.system import FemSystem
from flexarm.timestep.banded import dense_from_band

from conftest import random_kinematics, resting

#: The per-term tables of docs/theory.md 8.6 check 3: Q . (dv = xi^2, dv = xi^3, dw = xi^2, dw = xi^3).
#: The state and motion are stated there with rho A, EI, m and L only: EI = 2779 exactly (the
#: paper arm's 2779.7 moves C1 in its fourth digit) and g = 9.81 (9.80665 moves C2 in its fourth;
#: g enters only through N0) reproduce every entry.
TABLE = {
    "A": (-1.314000e-04, -8.650800e-05, 2.871000e-04, 1.905120e-04),
    "P beam": (-2.021567e-04, -1.845878e-04, 4.680613e-04, 4.362512e-04),
    "P mass": (-1.962976e-05, -1.292337e-05, 4.288967e-05, 2.846046e-05),
    "Y beam": (1.243114e-04, 1.008632e-04, -4.708761e-05, -3.855644e-05),
    "Y mass": (2.230228e-05, 1.338137e-05, -7.459379e-06, -4.475628e-06),
    "all": (-2.065729e-04, -1.697745e-04, 7.435040e-04, 6.121916e-04),
    "C1": (4.298187e-04, 5.788260e-04, -1.109747e-03, -1.493514e-03),
    "C2": (-1.172109e-06, -1.100384e-06, 2.723592e-06, 2.599009e-06),
    "C3 beam": (-4.402031e-06, -4.218234e-06, 1.029770e-05, 1.006145e-05),
    "C3 mass": (-8.481052e-08, -5.583553e-08, 1.853052e-07, 1.229636e-07),
    "C all": (4.241597e-04, 5.734515e-04, -1.096541e-03, -1.480731e-03),
}
#: Each row's terms and parts (A is in K, not in Q).
ROWS = {"P beam": (("P",), ("beam",)), "P mass": (("P",), ("mass",)), "Y beam": (("Y",), ("beam",)),
        "Y mass": (("Y",), ("mass",)), "all": (("P", "Y"), ("beam", "mass")), "C1": (("C1",), ("beam", "mass")),
        "C2": (("C2",), ("beam", "mass")), "C3 beam": (("C3",), ("beam",)), "C3 mass": (("C3",), ("mass",)),
        "C all": (("C1", "C2", "C3"), ("beam", "mass"))}
TABLE_ARM = replace(PAPER_ARM, I_y=2779.0 / PAPER_ARM.E, I_z=2779.0 / PAPER_ARM.E, g=9.81)
TABLE_KIN = Kinematics(*(np.array([x]) for x in (1.2, 0.25, 0.125, 0.0, 0.8, 0.3, 0.5, 0.2, -0.1)))
#: (p, q), (p', q'), (p'', q'') of v = p1 xi^2 + p2 xi^3, w = q1 xi^2 + q2 xi^3.
TABLE_STATE = (((0.01, -0.004), (-0.02, 0.006)), ((0.03, 0.01), (-0.01, 0.02)), ((0.5, -0.2), (0.1, 0.3)))
#: Two meshes with s = 1.2 inside an element: 3 uniform, 5 graded.
MESHES = [(3, 1.0), (5, 2.5)]
#: The lagged step against the fixed point, the finest meshes run (see the test).
LAG_TOLERANCE = 1e-8                # m, at the tip; docs/theory.md 8.5 measured 1.4e-9 (order 2), 1.9e-7 (3)


def polynomial(mesh, p, q):
    """The unknowns (n_dof,) of v = p1 xi^2 + p2 xi^3, w = q1 xi^2 + q2 xi^3, xi = x/L (exact on Hermite cubics)."""
    xi = mesh.nodes / mesh.L
    nodal = lambda c: (c[0] * xi**2 + c[1] * xi**3, (2 * c[0] * xi + 3 * c[1] * xi**2) / mesh.L)
    (v, dv), (w, dw) = nodal(p), nodal(q)
    return np.stack([v, w, dv, dw], 1).ravel()[4:]


def table_system(n_elements, grading, **order):
    return FemSystem(resting(TABLE_ARM, 1.2), n_elements, grading=grading, **{"order": 3, **order})


def directions(mesh):
    """The nodal vectors of dv = xi^2, xi^3 and dw = xi^2, xi^3: (n_dof, 4)."""
    return np.stack([polynomial(mesh, (1, 0), (0, 0)), polynomial(mesh, (0, 1), (0, 0)),
                     polynomial(mesh, (0, 0), (1, 0)), polynomial(mesh, (0, 0), (0, 1))], 1)


def table_rows(n_elements, grading):
    """Every row of TABLE on a mesh: {row: (4,)}."""
    system = table_system(n_elements, grading)
    X, V, A = (polynomial(system.mesh, p, q)[None] for p, q in TABLE_STATE)
    D = directions(system.mesh)
    K = {a: table_system(n_elements, grading, axial_inertia=a).coefficients(TABLE_KIN).mv("K", X[:, :, None])[0, :, 0]
         for a in (True, False)}
    out = {"A": (K[True] - K[False]) @ D}
    for row, (terms, parts) in ROWS.items():
        out[row] = (higher_order.forces(system, TABLE_KIN, X, V, A, terms, parts) @ D)[0]
    out["all"] = out["all"] + out["A"]
    return out


@pytest.fixture(scope="module")
def rows():
    return {mesh: table_rows(*mesh) for mesh in MESHES}


def partial_gram(mesh, s):
    """int_0^s N_i' N_j' dx (n_dof, n_dof), by Gauss on [x_e, min(x_e+1, s)], apart from fem.points's."""
    t, w = np.polynomial.legendre.leggauss(4)                                # exact for degree 7
    G = np.zeros((2 * mesh.n_dir, 2 * mesh.n_dir))
    for e, (a, b) in enumerate(zip(mesh.nodes[:-1], np.minimum(mesh.nodes[1:], s))):
        if b > a:
            x = (a + b) / 2 + (b - a) / 2 * t
            N1 = points.shape(mesh, x, np.full(4, e))[1]
            local = np.einsum("q,qi,qj->ij", (b - a) / 2 * w, N1, N1)
            for d in (0, 1):                                                  # the same in v and w
                idx = 4 * e + 2 * np.arange(4) + d
                G[np.ix_(idx, idx)] += local
    return G[4:, 4:]


def test_order_1_is_the_linear_run_and_A_alone_is_the_masss_axial_inertia():
    """8.6 check 1: at order 1 no force of the state and the run of before; with A on, K gains
    exactly -m s'' int_0^s (v' dv' + w' dw') (a Gram of the slopes computed apart)."""
    case = replace(cases.get("case5", start="static"), t_end=0.1)
    before = fem.solve(case, 8, dt=1e-3)
    first = fem.solve(case, 8, dt=1e-3, order=1)
    second = fem.solve(case, 8, dt=1e-3, order=2)
    assert np.array_equal(first.tip_w, before.tip_w) and np.array_equal(first.tip_v, before.tip_v)
    assert first.params.order == 1 and first.params.axial_inertia is False
    assert second.params.order == 2 and second.params.axial_inertia is True and second.params.fixed_point is False
    assert np.max(np.abs(second.tip_w - first.tip_w)) > 1e-8                 # the order reaches the run
    system = FemSystem(case, 8)
    kin = case.motion.evaluate(np.array([0.05]))
    assert system.nonlinear(kin) is None and not system.terms
    x = np.random.default_rng(1).normal(size=(1, system.n_dof))
    assert not higher_order.forces(FemSystem(case, 8, order=3), kin, x, x, x, terms=()).any()

    for s, n_elements, grading in ((1.2, 3, 1.0), (0.8, 5, 1.0), (1.37, 4, 3.0), (2.0, 4, 1.0)):   # inside, at a node, at the tip
        kin = TABLE_KIN.replace(s=np.array([s]))
        K = {a: dense_from_band(FemSystem(resting(TABLE_ARM, s), n_elements, grading=grading, axial_inertia=a)
                                .coefficients(kin).matrix("K"), 7)[0] for a in (True, False)}
        expected = -TABLE_ARM.m * kin.dds[0] * partial_gram(Mesh(2.0, n_elements, grading), s)
        assert np.allclose(K[True] - K[False], expected, rtol=0, atol=1e-14 * np.abs(K[False]).max())   # round-off of K
        load = {a: FemSystem(resting(TABLE_ARM, s), n_elements, grading=grading, moving="load", axial_inertia=a)
                .coefficients(kin).matrix("K") for a in (True, False)}
        assert np.array_equal(load[True], load[False])                        # a load has no inertia


def test_every_term_matches_the_tables(rows):
    """8.6 check 3. The tables print 7 significant digits, so a relative 1e-8 against them is
    below their rounding (up to 5e-7): each entry must round to the printed value, and both
    meshes (uniform and graded, s inside an element) must give the same numbers to 1e-8 of
    the row, which the exact integration of the cubic fields gives (measured 1e-14)."""
    for row, expected in TABLE.items():
        expected = np.array(expected)
        for mesh in MESHES:
            got = rows[mesh][row]
            half_unit = 0.5e-6 * 10.0 ** np.floor(np.log10(np.abs(expected)))   # of the 7th digit printed
            assert np.all(np.abs(got - expected) <= half_unit * (1 + 1e-6)), (row, mesh, got)
        a, b = (rows[mesh][row] for mesh in MESHES)
        assert np.max(np.abs(a - b)) <= 1e-8 * np.max(np.abs(a)), row


def test_the_systems_step_force_is_forces_time_by_time(rng):
    """nonlinear(kin)'s per-step force is forces() at each time, C3's acceleration included."""
    system = FemSystem(resting(TABLE_ARM, 1.0), 6, grading=0.5, order=3)
    kin = random_kinematics(rng, np.array([0.0, 0.45, 1.0, 1.3, 2.0]))
    X, V, A = (rng.normal(size=(5, system.n_dof)) * 1e-2 for _ in range(3))
    Q, force = higher_order.forces(system, kin, X, V, A), system.nonlinear(kin)
    for i in range(5):
        assert np.allclose(force(i, X[i], V[i], A[i]), Q[i], rtol=0, atol=1e-15 * np.abs(Q).max())
    assert np.abs(Q).max() > 0
    parts = sum(higher_order.forces(system, kin, X, V, A, (t,), (p,)) for t in TERMS for p in ("beam", "mass"))
    assert np.allclose(parts, Q, rtol=0, atol=1e-14 * np.abs(Q).max())


def test_homogeneity_and_rest(rng):
    """8.6 check 4: P and Y are homogeneous of degree 2 in (z, z'), the C terms of degree 3 in
    (z, z', z''); P and Y vanish at rest (every rate zero, z' = 0), whatever z."""
    system = FemSystem(resting(PAPER_ARM, 1.0), 7, order=3)
    kin = random_kinematics(rng, np.array([0.3, 1.1, 1.75]))
    X, V, A = (rng.normal(size=(3, system.n_dof)) * 1e-2 for _ in range(3))
    for terms, degree in ((("P",), 2), (("Y",), 2), (("C1",), 3), (("C2",), 3), (("C3",), 3)):
        Q = higher_order.forces(system, kin, X, V, A, terms)
        scaled = higher_order.forces(system, kin, 3 * X, 3 * V, 3 * A, terms)
        assert np.abs(Q).max() > 0
        assert np.allclose(scaled, 3.0**degree * Q, rtol=0, atol=1e-13 * np.abs(scaled).max()), terms
    rest = higher_order.forces(system, kin.at_rest(), X, 0 * V, A, ("P", "Y"))
    assert np.abs(rest).max() == 0.0


def test_a_moving_load_keeps_only_its_weight_and_a_weightless_beam_none():
    """3.4 and 3.5 in the new terms: a load has no P, Y, C3 share; C2's mass share is its weight's
    -m g sin(theta) on [0, s]; beam_weight false drops the rho A g of C2's beam share."""
    system = lambda **kw: FemSystem(resting(TABLE_ARM, 1.2, **kw.pop("case", {})), 3, order=3, **kw)
    mass, load = system(), system(moving="load")
    X, V, A = (polynomial(mass.mesh, p, q)[None] for p, q in TABLE_STATE)
    Q = lambda s, terms, parts, kin=TABLE_KIN: higher_order.forces(s, kin, X, V, A, terms, parts)
    for terms in (("P",), ("Y",), ("C3",)):
        assert not Q(load, terms, ("mass",)).any()
        assert np.array_equal(Q(load, terms, ("beam",)), Q(mass, terms, ("beam",)))
    k, arm = TABLE_KIN, TABLE_ARM
    S, Wa2 = np.sin(k.theta[0]), k.dtheta[0]**2 + (k.dalpha[0] * np.cos(k.theta[0]))**2
    share = -arm.m * arm.g * S / (arm.m * (Wa2 * k.s[0] - k.dds[0]) - arm.m * arm.g * S)
    assert np.allclose(Q(load, ("C2",), ("mass",)), share * Q(mass, ("C2",), ("mass",)), rtol=1e-13, atol=0)
    weightless = system(case={"beam_weight": False})
    still = TABLE_KIN.replace(dalpha=np.zeros(1), dtheta=np.zeros(1))      # Wa^2 = 0: N0's beam share is its weight
    assert np.abs(Q(mass, ("C2",), ("beam",), still)).max() > 0
    assert not Q(weightless, ("C2",), ("beam",), still).any()


def test_third_order_static_sag_is_2_1_micrometres_above_the_linear_one():
    """8.6 check 4: case 5's static start (theta = 0, s = 0, full weight): tip w of order 3 is
    2.1e-6 m above order 1's (measured 2.1353e-6 m at 32 elements), order 2's is order 1's."""
    case = cases.get("case5", start="static")
    tip_w = {order: FemSystem(case, 32, order=order).initial_state()[0][-3] for order in (1, 2, 3)}
    assert tip_w[2] == tip_w[1]
    assert 2.05e-6 <= tip_w[3] - tip_w[1] <= 2.15e-6


def test_the_lag_agrees_with_the_fixed_point():
    """8.5: the step's force at the predictor against the iterated step (fixed_point), case 5
    from its static start: order 2 on 128 elements, order 3 on 32 at the default dt (the lag's
    limit, below). Measured over these 0.5 s and 0.25 s: 7e-11 and 4.5e-10 m; over the whole
    12 s at dt = 1e-4: see docs/fem.md."""
    case = cases.get("case5", start="static")
    for order, n_elements, dt, t_end in ((2, 128, 1e-3, 0.5), (3, 32, 1.25e-4, 0.25)):
        lag, fixed = (fem.solve(replace(case, t_end=t_end), n_elements, dt=dt, order=order, fixed_point=f)
                      for f in (False, True))
        diff = max(np.max(np.abs(lag.tip_v - fixed.tip_v)), np.max(np.abs(lag.tip_w - fixed.tip_w)))
        assert 0 < diff <= LAG_TOLERANCE, (order, diff)


def test_the_implicit_curvature_removes_the_lags_step_limit():
    """C1's tangent is about e K (e the slope squared, 2e-4 here): lagged at the predictor,
    Newmark goes unstable once e (dt omega_max / 2)^2 > 1/2, dt > 5e-5 s at 64 elements (omega_max
    = 1.8e6 rad/s). The step solves C1 linearized at the predictor (its tangent in the step
    matrix, :meth:`FemSystem.stiffness`), which stays stable and agrees with the fixed point."""
    from flexarm.arm.run import run as run_system
    case = replace(cases.get("case5", start="static"), t_end=0.1)
    lagged = fem.solver.system(RunSpec(case, "fem", n_elements=64, dt=1e-4, order=3))
    lagged.stiffness = lambda kin: None
    with pytest.raises(NonFiniteError):
        run_system(RunSpec(case, "fem", n_elements=64, dt=1e-4, order=3), lagged)
    implicit = fem.solve(case, 64, dt=1e-4, order=3)
    fixed = fem.solve(case, 64, dt=1e-4, order=3, fixed_point=True)
    assert np.max(np.abs(implicit.tip_w - fixed.tip_w)) < 1e-8 * np.max(np.abs(fixed.tip_w))    # measured 4.5e-9


def test_terms_and_parts_are_checked():
    system = FemSystem(resting(PAPER_ARM, 1.0), 4, order=2)
    x, kin = np.zeros((1, system.n_dof)), TABLE_KIN
    for bad in ({"terms": ("Q",)}, {"parts": ("tip",)}):
        with pytest.raises(ParameterError):
            higher_order.forces(system, kin, x, x, x, **bad)
    unequal = FemSystem(resting(replace(PAPER_ARM, I_y=2 * PAPER_ARM.I_z), 1.0), 4, order=2)
    assert not higher_order.forces(unequal, kin, x, x, x).any()              # P and Y: any EI
    with pytest.raises(ParameterError, match="C1"):
        higher_order.forces(unequal, kin, x, x, x, terms=("C1",))


# The compiled per-step force (flexarm.fem.kernels.step_force)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", ["mass", "load", "weightless"])
@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("n_elements, grading", [(5, 1.0), (7, 2.0)])
def test_the_compiled_step_is_forces(n_elements, grading, order, variant, rng, monkeypatch):
    """The per-step callable (:func:`higher_order.stepper`: the compiled
    :func:`~flexarm.fem.kernels.step_force` on pieces computed in blocks of 3 times) is
    :func:`higher_order.forces` (the same step on the pieces of all the times at once) at random
    kinematics and states, for the order's terms and every single term, the parts beam, mass and
    both, on uniform and graded meshes, the mass inside elements, at an inner node, at the root
    and at the tip: to 1e-13 of the largest entry at each time, times visited out of order (the
    blocks recomputed). Measured: equal."""
    case = cases.get("case5")
    if variant == "weightless":
        case = case.with_options(beam_weight=False)
    system = FemSystem(case, n_elements, grading=grading, moving="load" if variant == "load" else "mass", order=order)
    nodes = system.mesh.nodes
    s = np.concatenate([rng.uniform(0.0, case.arm.L, 4), nodes[[2, 0, -1]]])
    nt, n_dof = len(s), system.n_dof
    kin = random_kinematics(rng, s)
    X, V, A = (rng.uniform(-0.02, 0.02, (nt, n_dof)) for _ in range(3))
    one = sum(y.nbytes for y in higher_order.layout(higher_order.pieces(system, protocol.rows(kin, 0, 1))))
    monkeypatch.setattr(protocol, "BLOCK_BYTES", 3 * one)                   # blocks of 3 times
    for terms in [None] + [(term,) for term in TERMS]:
        for parts in [("beam",), ("mass",), ("beam", "mass")]:
            want = higher_order.forces(system, kin, X, V, A, terms, parts)
            force = higher_order.stepper(system, kin, terms, parts)
            for i in (0, 4, 2, 6, 3, 1, 5):                                # out of order: blocks recomputed
                got = force(i, X[i], V[i], A[i])
                scale = np.max(np.abs(want[i]))
                assert got.shape == (n_dof,)
                assert np.max(np.abs(got - want[i])) <= 1e-13 * scale, (terms, parts, i)
                assert scale > 0 or np.all(got == 0.0)


@pytest.mark.parametrize("n_elements, grading", [(5, 1.0), (7, 2.0)])
def test_the_compiled_step_is_the_interpreted_one(n_elements, grading, rng):
    """:func:`~flexarm.fem.kernels.step_force` compiled (numba) is the same function run by
    Python (``compiled=False``), for every term and part, the mass inside an element and at a
    node: to 1e-13 of the largest entry at each time. Measured: equal."""
    system = FemSystem(cases.get("case5"), n_elements, grading=grading, order=3)
    kin = random_kinematics(rng, np.array([rng.uniform(0.0, 2.0), system.mesh.nodes[2]]))
    X, V, A = (rng.uniform(-0.02, 0.02, (2, system.n_dof)) for _ in range(3))
    for term in TERMS:
        for part in ("beam", "mass"):
            want = higher_order.forces(system, kin, X, V, A, (term,), (part,), compiled=False)
            got = higher_order.forces(system, kin, X, V, A, (term,), (part,))
            scale = np.max(np.abs(want), axis=1, keepdims=True)
            assert np.all(np.abs(got - want) <= 1e-13 * scale), (term, part)
            assert np.any(scale > 0) or (term, part) == ("C1", "mass")


def test_the_compiled_force_refuses_tables_of_another_rule(rng):
    """The compiled :func:`~flexarm.fem.kernels.step_force` unrolls its loops over an element's
    :data:`~flexarm.fem.higher_order.GAUSS` points: tables of another rule are refused, not read
    past their ends."""
    system = FemSystem(cases.get("case5"), 4, order=3)
    pieces, step, fixed = higher_order._protocol(system, TERMS, ("beam", "mass"))
    kin = random_kinematics(rng, np.array([0.3, 0.7]))
    x = rng.uniform(-0.02, 0.02, system.n_dof)
    assert np.all(np.isfinite(step(0, *pieces(kin), *fixed, x, x, x)))
    axial = np.ascontiguousarray(fixed[2][:, :, :-1])         # (2, n_e, q): a point fewer
    with pytest.raises(ValueError, match="GAUSS points"):
        step(0, *pieces(kin), *fixed[:2], axial, *fixed[3:], x, x, x)


#: The compiled force's run against the interpreted force's, relative (see the test).
RUN_TOLERANCE = 1e-11


@pytest.mark.parametrize("name, start, moving", [("case5", "static", "mass"), ("case3", "straight", "load")])
def test_order_3_runs_as_with_the_interpreted_force(name, start, moving, monkeypatch):
    """A short run of order 3 (the static start, the lagged steps, C1 implicit) with the compiled
    per-step force and C1 tangent is the run with the same functions run by Python
    (:func:`higher_order.stepper` and :func:`higher_order.compiled_stiffness` with
    ``compiled=False``), to :data:`RUN_TOLERANCE` of the largest tip deflection. Measured: equal."""
    import flexarm
    case = replace(cases.get(name).with_options(start=start), t_end=0.05)
    spec = RunSpec(case, "fem", order=3, moving=moving)
    compiled = flexarm.run(spec)
    monkeypatch.setattr(higher_order, "stepper", functools.partial(higher_order.stepper, compiled=False))
    monkeypatch.setattr(higher_order, "compiled_stiffness",
                        functools.partial(higher_order.compiled_stiffness, compiled=False))
    reference = flexarm.run(spec)
    for c in ("tip_v", "tip_w"):
        a, b = getattr(compiled, c), getattr(reference, c)
        assert np.max(np.abs(b)) > 0
        assert np.max(np.abs(a - b)) <= RUN_TOLERANCE * np.max(np.abs(b)), c


@pytest.mark.parametrize("n_elements, grading", [(5, 1.0), (7, 2.0), (32, 1.0)])
def test_the_compiled_curvature_tangent_is_the_interpreted_one(n_elements, grading, rng):
    """FemSystem.stiffness's per-step callable (:func:`~flexarm.fem.kernels.curvature_band`) is
    the same function run by Python (``compiled=False``): the band and its product with x, to
    1e-13 of the largest entry; and the product is 3 C1(x) (C1 is cubic). Measured: equal."""
    from flexarm.fem.layout import HALF_BAND
    system = FemSystem(cases.get("case5"), n_elements, grading=grading, order=3)
    stiffness = system.stiffness(None)
    interpreted = higher_order.compiled_stiffness(system, HALF_BAND, compiled=False)
    for _ in range(3):
        x = rng.uniform(-0.02, 0.02, system.n_dof)
        (band, Bx), (want, want_x) = stiffness(0, x), interpreted(0, x)
        assert band.shape == want.shape and Bx.shape == want_x.shape
        assert np.max(np.abs(band - want)) <= 1e-13 * np.max(np.abs(want))
        assert np.max(np.abs(Bx - want_x)) <= 1e-13 * np.max(np.abs(want_x))
        assert np.allclose(Bx, 3 * higher_order.forces(system, TABLE_KIN, x[None], x[None], x[None], ("C1",))[0],
                           rtol=0, atol=1e-12 * np.max(np.abs(want_x)))
