"""The compiled kernels against today's numpy kernels, the pivoting banded LU against LAPACK's,
and non-finite detection in the compiled loop."""

import multiprocessing
import warnings
from dataclasses import replace

import mpmath
import numpy as np
import pytest
from scipy.linalg import lapack, solve_banded

from flexarm import fem, modal
from flexarm.fem import FemSystem
from flexarm.fem.solver import system as fem_system
from flexarm.modal import ModalSystem
from flexarm.arm import RunSpec, cases
from flexarm.arm.errors import ModelWarning
from flexarm.timestep import NonFiniteError, ParameterError, driver, kernels, schemes
from flexarm.timestep.layout import band_from_dense, dense_from_band
from flexarm.timestep.driver import integrate
from flexarm.timestep.operators import PairedOps

from test_integrators import LinearSystem

#: Compiled vs today's kernel (modal: transition, with the coefficients in numpy as before they
#: were compiled, flexarm.modal.compiled; fem: direct), max |difference| of the four
#: observations over the tip's peak, on every registered case, both formulations, 2 modes / 4
#: elements (band storage): it must be under the issue's 1e-12, or under twice the round-off of
#: a reordered sum: how far today's two kernels (transition and direct) differ on the same runs,
#: and for the FEM also how far today's kernel moves when its weak form's terms are summed in
#: the reverse order (the compiled kernel forms M, C, K from the forms in its own order, and
#: pivots less, :data:`~flexarm.timestep.kernels.PIVOT_THRESHOLD`; central difference solves by the
#: inertia form's factors, :func:`~flexarm.timestep.kernels.kron_solve`). Measured, compiled /
#: today's round-off: fem central difference 2.7e-12 / 1.2e-11, Newmark 1.5e-12 / 2.4e-12,
#: generalized-alpha 1.5e-12 / 2.6e-12; modal 2.6e-14 / 2.1e-14, 3.2e-15 / 3.2e-15, 4.3e-15 /
#: 4.3e-15. (The FEM's Hermite mass matrix is ill-conditioned, so any reordering of its sums
#: moves the run by ~1e-12.)
AGREEMENT, REORDERED = 1e-12, 2.0
#: solve, resolution, today's kernel, central difference's dt (under its limit) and horizon
#: (s; the FEM's 4e4 steps to the first break would cost 20 s here: its break is covered by
#: the implicit integrators, at dt = 0.02 s, and by the modal runs)
SOLVERS = {"modal": (modal.solve, dict(n_modes=2), "transition", 1e-2, None),
           "fem": (fem.solve, dict(n_elements=4), "direct", 2.5e-4, 0.5)}


def reversed_sums(weak_form):
    """FemSystem.weak_form with its terms in the reverse order: the same equations, summed otherwise."""
    def reverse(self, kin):
        wf = weak_form(self, kin)
        return replace(wf, distributed=wf.distributed[::-1], point=wf.point[::-1], loads=wf.loads[::-1],
                       point_loads=wf.point_loads[::-1])
    return reverse


def short(name, t_end=None):
    """A registered case up to t_end, or 0.1 s past its first break (0.5 s without one)."""
    case = cases.get(name)
    breaks = [b for b in case.motion.breaks if b < case.t_end]
    return replace(case, t_end=t_end or min(case.t_end, breaks[0] + 0.1 if breaks else 0.5))


def observations(r):
    return np.column_stack([r.tip_v, r.tip_w, r.mass_v, r.mass_w])


@pytest.mark.parametrize("integrator", schemes.INTEGRATORS)
@pytest.mark.parametrize("solver", SOLVERS)
def test_compiled_kernel_agrees_with_todays_on_every_case(solver, integrator, monkeypatch):
    solve, resolution, old, dt, t_end = SOLVERS[solver]
    other = "direct" if old == "transition" else "transition"
    if integrator != "central-difference":
        dt, t_end = 0.02, None
    worst, today = 0.0, 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)                  # coarse on purpose
        for name in cases.names():
            case = short(name, t_end)
            for formulation in ("paper", "consistent"):
                run = dict(dt=dt, formulation=formulation, integrator=integrator, **resolution)
                a = solve(case, kernel="compiled", **run)
                with monkeypatch.context() as m:         # today's: the modal coefficients in numpy too
                    m.setattr(ModalSystem, "_compiled", lambda self: None)
                    b, c = (solve(case, kernel=kernel, **run) for kernel in (old, other))
                assert np.array_equal(a.t, b.t)
                scale = np.max(np.hypot(b.tip_v, b.tip_w))
                worst = max(worst, np.max(np.abs(observations(a) - observations(b))) / scale)
                today = max(today, np.max(np.abs(observations(c) - observations(b))) / scale)
                if solver == "fem":
                    with monkeypatch.context() as m:
                        m.setattr(FemSystem, "weak_form", reversed_sums(FemSystem.weak_form))
                        d = solve(case, kernel=old, **run)
                    today = max(today, np.max(np.abs(observations(d) - observations(b))) / scale)
    print(f"{solver} {integrator}: compiled {worst:.2g}, today's round-off {today:.2g}")
    assert 0.0 < worst < max(AGREEMENT, REORDERED * today)        # > 0: really different code


def band_matrix(rng, n, u, pivoting):
    """A random band matrix (n, n) of half-bandwidth u; ``pivoting``: a tiny diagonal, so that
    partial pivoting must swap rows."""
    A = np.triu(np.tril(rng.normal(size=(n, n)), u), -u)
    np.fill_diagonal(A, 1e-3 * rng.normal(size=n) if pivoting else 4 * u + rng.normal(size=n))
    return A


def lu_layout(A, u):
    """A (n, n) in band_lu's layout (n, 3u + 1), the fill zero."""
    n = len(A)
    W = np.zeros((n, 3 * u + 1))
    for j in range(n):
        for i in range(max(0, j - u), min(n, j + u + 1)):
            W[j, 2 * u + i - j] = A[i, j]
    return W


def factor(A, u, tau=1.0, weighed=False):
    """band_lu's factors of A (n, n) in LAPACK's layout (n, 3u + 1), pivots and the return code:
    dgbtf2's partial pivoting (tau = 1, unit weights), or threshold pivoting on the weights."""
    W, piv, g = lu_layout(A, u), np.empty(len(A), np.int64), np.ones(len(A))
    if weighed:
        kernels.pivot_weights(W, 2 * u, g)
    return W, piv, kernels.band_lu(W, u, u, piv, np.empty(u), g, tau)


@pytest.mark.parametrize("n, u", [(40, 7), (12, 11), (5, 1)])        # 7: layout.FIXED_BAND
def test_band_lu_pivots_as_lapack_dgbtrf(rng, n, u):
    A = band_matrix(rng, n, u, pivoting=True)
    W, piv, info = factor(A, u)
    ab = lu_layout(A, u).T.copy()                  # LAPACK's band storage of the same matrix
    lu, lapack_piv, lapack_info = lapack.dgbtrf(ab, u, u)
    assert info == -1 and lapack_info == 0
    assert np.array_equal(piv, lapack_piv) and np.any(piv != np.arange(n))    # the same row swaps, and some
    assert np.allclose(W, lu.T, rtol=1e-12, atol=1e-12 * np.abs(lu).max())
    b = rng.normal(size=n)
    x = b.copy()
    kernels.band_solve(W, u, u, piv, x)
    expected = solve_banded((u, u), ab[u:], b)
    assert np.max(np.abs(x - expected)) < 1e-12 * np.max(np.abs(expected))
    # backward stable: the tiny diagonal, unpivoted, would have amplified the round-off
    assert np.max(np.abs(A @ x - b)) < 1e-10 * np.max(np.abs(b))


#: Threshold pivoting's backward error, |A x - b| over max|A| max|x|: measured at most 3.2e-15 on
#: 80 such random matrices; twice that, rounded up.
BACKWARD = 7e-15


@pytest.mark.parametrize("n, u", [(40, 7), (12, 11)])
def test_threshold_pivoting_swaps_where_the_diagonal_is_small(rng, n, u):
    """Tiny diagonals force swaps under the threshold too, and the solve stays backward stable;
    on a diagonally dominant matrix it swaps nothing."""
    for pivoting in (True, False):
        A = band_matrix(rng, n, u, pivoting)
        W, piv, info = factor(A, u, kernels.PIVOT_THRESHOLD, weighed=True)
        b = rng.normal(size=n)
        x = b.copy()
        kernels.band_solve(W, u, u, piv, x)
        assert info == -1 and np.any(piv != np.arange(n)) == pivoting
        assert np.max(np.abs(A @ x - b)) < BACKWARD * np.max(np.abs(A)) * np.max(np.abs(x))


@pytest.mark.parametrize("integrator", ["newmark", "central-difference"])
@pytest.mark.parametrize("n_elements", [8, 32])
def test_threshold_pivoting_on_the_fems_step_matrices(integrator, n_elements):
    """The FEM's step matrices (case 3): no swap, no growth of the factors, and a solve at least as
    accurate as LAPACK dgbtrf's partial pivoting (which swaps in most columns), both against an
    exact solve in 40-digit arithmetic. Measured: dgbtrf 6.8e-15 to 7.3e-13 of the solution,
    threshold pivoting 1.5e-15 to 7.1e-14."""
    case = short("case3")
    scheme = schemes.get(integrator)
    system = fem_system(RunSpec(case, "fem", dt=1e-3, n_elements=n_elements))
    h = 1e-3 if integrator == "newmark" else 0.5 * 2.0 / system.highest_frequency(1e-3)
    ops = system.operators(np.array([0.3]), np.zeros(1, bool))
    M, C, K = (dense_from_band(B[:1], 7)[0] for B in (ops.M, ops.C, ops.K))
    a_m, a_c, a_k = scheme.weights(h) if integrator == "newmark" else (2.0, h, 0.0)
    S = a_m * M + a_c * C + a_k * K
    b = S @ np.random.default_rng(0).normal(size=len(S))
    mpmath.mp.dps = 40
    exact = np.array(mpmath.lu_solve(mpmath.matrix(S.tolist()), mpmath.matrix(b.tolist())).tolist(), float).ravel()
    W, piv, info = factor(S, 7, kernels.PIVOT_THRESHOLD, weighed=True)
    x = b.copy()
    kernels.band_solve(W, 7, 7, piv, x)
    lu, lapack_piv, _ = lapack.dgbtrf(lu_layout(S, 7).T.copy(), 7, 7)
    error = lambda y: np.max(np.abs(y - exact)) / np.max(np.abs(exact))
    assert info == -1 and np.array_equal(piv, np.arange(len(S))) and np.any(lapack_piv != np.arange(len(S)))
    assert np.max(np.abs(np.triu(dense_from_band(W[None, :, 7:], 7)[0]))) <= (1 + 1e-9) * np.max(np.abs(S))
    assert error(x) <= error(lapack.dgbtrs(lu, 7, 7, b, lapack_piv)[0])


@pytest.mark.parametrize("n_elements, formulation, moving, times",
                         [(8, f, m, (0.3, 1.7, 3.1)) for f in ("paper", "consistent") for m in ("mass", "load")]
                         + [(32, "consistent", "mass", (1.7,))])        # the heavy mass on small elements
def test_central_difference_solves_with_the_inertia_forms_factors(n_elements, formulation, moving, times):
    """Central difference's step matrix 2 M + h C on the FEM is the inertia form (x) a 2 x 2
    coefficient plus the mass's element block: kernels.kron_form finds it (and refuses Newmark's,
    whose K holds every form), and kron_solve (Woodbury, refined) solves with it at least as
    accurately as LAPACK dgbtrf, both against an exact solve in 40-digit arithmetic, at times of
    case 3 (the mass in different elements). Measured, 8 and 32 elements: 2.6e-15 to 1.3e-13 of
    the solution, dgbtrf 7.2e-14 to 1.3e-12 (the band LU's threshold pivoting 3.3e-15 to 5.8e-14);
    without the refinement, 2.6e-12 at 32 elements."""
    system = fem_system(RunSpec(cases.get("case3"), "fem", dt=1e-3, n_elements=n_elements,
                                formulation=formulation, moving=moving))
    h = 0.5 * 2.0 / system.highest_frequency(1e-3)
    t = np.array(times)
    ops = system.operators(t, np.zeros(len(t), bool))
    terms = ops.terms(0, len(t))
    part, w = tuple(terms[:-1]), np.array([2.0, h, 0.0])
    f = kernels.kron_form(part, w)
    assert f >= 0 and kernels.kron_form(part, np.array(schemes.get("newmark").weights(1e-3))) == -1
    WA, pivA, info = kernels.kron_factor(terms.forms, f, terms.skip)
    kw = kernels.kron_work(part, WA.shape[0])
    assert info == -1
    mpmath.mp.dps = 40
    for j in range(len(t)):
        M, C = (dense_from_band(B[j:j + 1], 7)[0] for B in (ops.M, ops.C))
        S = 2.0 * M + h * C
        b = S @ np.random.default_rng(j).normal(size=len(S))
        exact = np.array(mpmath.lu_solve(mpmath.matrix(S.tolist()), mpmath.matrix(b.tolist())).tolist(), float).ravel()
        x = b.copy()
        assert kernels.kron_solve(j, part, f, w, WA, pivA, kw, x)
        lu, piv, _ = lapack.dgbtrf(lu_layout(S, 7).T.copy(), 7, 7)
        error = lambda y: np.max(np.abs(y - exact)) / np.max(np.abs(exact))
        assert error(x) <= error(lapack.dgbtrs(lu, 7, 7, b, piv)[0])


def test_the_fixed_bands_lu_is_the_general_loops_bit_for_bit(rng):
    """At kl = ku = FIXED_BAND the LU holds its multipliers in registers (a tuple); the same matrix
    with one more, zero, superdiagonal (ku = FIXED_BAND + 1) takes the general loop: the same
    factors and pivots, bit for bit, on the FEM's kind of matrix (no swap) and past a swap."""
    n, u = 60, kernels.FIXED_BAND
    for pivoting in (False, True):
        A = band_matrix(rng, n, u, pivoting)
        W, piv, g = lu_layout(A, u), np.empty(n, np.int64), np.ones(n)
        assert kernels.band_lu(W, u, u, piv, np.empty(u), g, kernels.PIVOT_THRESHOLD) == -1
        wide = np.zeros((n, 3 * u + 2))                 # kl = u, ku = u + 1: the diagonal one column on
        wide[:, 1:] = lu_layout(A, u)
        wide_piv, g = np.empty(n, np.int64), np.ones(n)
        assert kernels.band_lu(wide, u, u + 1, wide_piv, np.empty(u), g, kernels.PIVOT_THRESHOLD) == -1
        assert np.array_equal(piv, wide_piv) and np.any(piv != np.arange(n)) == pivoting
        assert np.array_equal(W, wide[:, 1:]) and not np.any(wide[:, 0])


def test_the_narrow_bands_solve_by_rows_is_the_columns_bit_for_bit(rng):
    """Without a swap, a band of at most FIXED_BAND is solved row by row; the same factors with one
    more, zero, superdiagonal (ku = FIXED_BAND + 1) are solved column by column, as dgbtrs: the
    same solution, bit for bit, on the FEM's kind of matrix and on a full band."""
    u = kernels.FIXED_BAND
    for A in (node_block_matrix(rng, 15, False), band_matrix(rng, 60, u, False)):
        n = len(A)
        W, piv, info = factor(A, u, kernels.PIVOT_THRESHOLD, weighed=True)
        assert info == -1 and np.array_equal(piv, np.arange(n))
        wide = np.zeros((n, 3 * u + 2))
        wide[:, 1:] = W
        b = rng.normal(size=n)
        x, y = b.copy(), b.copy()
        kernels.band_solve(W, u, u, piv, x)
        kernels.band_solve(wide, u, u + 1, piv, y)
        assert np.array_equal(x, y) and np.max(np.abs(A @ x - b)) < BACKWARD * np.max(np.abs(A)) * np.max(np.abs(x))


def node_block_matrix(rng, n_nodes, pivoting):
    """A block-tridiagonal matrix of 4 x 4 node blocks (the FEM's profile: row and column 4I + r
    reach 7 - r unknowns beyond the diagonal, half-bandwidth 7), diagonally dominant unless
    ``pivoting`` (then one tiny diagonal mid-way forces a swap)."""
    n = 4 * n_nodes
    A = np.zeros((n, n))
    for I in range(n_nodes):
        for J in range(max(0, I - 1), min(n_nodes, I + 2)):
            A[4 * I:4 * I + 4, 4 * J:4 * J + 4] = rng.normal(size=(4, 4))
    np.fill_diagonal(A, 30.0 + rng.normal(size=n))
    if pivoting:
        A[n // 2, n // 2] = 1e-9
    return A


@pytest.mark.parametrize("pivoting", [False, True])
def test_band_lu_skips_the_profiles_zeros_and_factors_as_lapack(rng, pivoting):
    """The LU leaves out the updates by a column's and a row's trailing zeros (the node blocks'
    profile): the factors, pivots and solve are still LAPACK dgbtrf's and dgbtrs's, before and
    after a swap, and for the fixed bandwidth's registers and the general loops alike."""
    for u in (kernels.FIXED_BAND, kernels.FIXED_BAND + 1):
        A = node_block_matrix(rng, 12, pivoting)
        n = len(A)
        W, piv, info = factor(A, u)
        lu, lapack_piv, lapack_info = lapack.dgbtrf(lu_layout(A, u).T.copy(), u, u)
        assert info == -1 and lapack_info == 0
        assert np.array_equal(piv, lapack_piv) and np.any(piv != np.arange(n)) == pivoting
        assert np.allclose(W, lu.T, rtol=1e-12, atol=1e-12 * np.abs(lu).max())
        b = rng.normal(size=n)
        x = b.copy()
        kernels.band_solve(W, u, u, piv, x)
        assert np.max(np.abs(x - lapack.dgbtrs(lu, u, u, b, lapack_piv)[0])) < 1e-12 * np.max(np.abs(x))


def test_band_solve_reads_us_fill_only_after_a_swap(rng):
    """Without a row swap U's fill (the first u entries of each column) stays zero and the solve
    does not read it: NaN there leaves the solution as it is; after a swap it is read."""
    n, u = 40, kernels.FIXED_BAND
    for pivoting in (False, True):
        A = band_matrix(rng, n, u, pivoting)
        W, piv, info = factor(A, u, kernels.PIVOT_THRESHOLD, weighed=True)
        assert info == -1 and np.any(piv != np.arange(n)) == pivoting
        b = rng.normal(size=n)
        x = b.copy()
        kernels.band_solve(W, u, u, piv, x)
        if not pivoting:
            assert not np.any(W[:, :u])
        poisoned, y = W.copy(), b.copy()
        poisoned[:, :u] = np.where(W[:, :u] == 0.0, np.nan, W[:, :u])
        kernels.band_solve(poisoned, u, u, piv, y)
        assert np.array_equal(y, x) != pivoting


def test_band_lu_reports_a_zero_pivot(rng):
    A = band_matrix(rng, 10, 2, pivoting=False)
    A[:, 4] = 0.0
    assert factor(A, 2)[2] == 4


def test_band_stacks_of_dense_and_paired_matrices(rng):
    A = rng.normal(size=(3, 6, 6))
    assert np.array_equal(dense_from_band(band_from_dense(A), 5), A)
    assert band_from_dense(A).shape == (3, 6, 11)
    ops = PairedOps(*rng.normal(size=(7, 4, 3, 3)), *rng.normal(size=(2, 4, 3)))
    for a, b in [(1, 3), (0, 4), (2, 3)]:          # one buffer, reused from call to call
        terms = ops.terms(a, b)
        for band, dense in zip(np.moveaxis(terms.bands, 1, 0), ops[a:b].dense()):
            assert np.array_equal(dense_from_band(band, 5), dense)
        assert np.array_equal(terms.F, ops.F[a:b])


@pytest.mark.parametrize("kernel", ["compiled", "transition"])
def test_an_observation_of_the_displacements_themselves_outlives_their_chunk(kernel):
    """The compiled kernels' displacements reuse one buffer from chunk to chunk; an observation
    that is that buffer (or a view of it) is copied before the next chunk overwrites it."""
    system = ModalSystem(cases.get("case3"), 3)
    run = lambda observe: integrate(system, 1.0, 1e-4, *system.initial_state(), schemes.newmark(), observe, kernel)
    t, X = run(lambda t, left, X: X)                        # 10 000 steps: 3 chunks
    _, copied = run(lambda t, left, X: X.copy())
    _, tip = run(lambda t, left, X: X[:, :3])
    assert len(t) > 2 * 4096 and np.array_equal(X, copied) and np.array_equal(X[:, :3], tip)


#: The compiled forming against today's matrices, over their largest entry: measured 6.0e-16
#: (products) and 6.1e-16 (the step's matrix) on these runs; twice that.
FORMED = 1.2e-15


@pytest.mark.parametrize("formulation", ["paper", "consistent"])
@pytest.mark.parametrize("moving", ["mass", "load"])
def test_fem_terms_form_the_operators_of_todays_kernels(formulation, moving):
    """The compiled kernels' M, C, K from the FEM's terms (per-direction forms, the mass's element,
    an added band as the lagged stiffness adds one) against the matrices today's kernels form,
    to round-off, at times along case 3 (the mass in every element); the added band as K's alone
    (the compiled lagged step's layout) gives the same products and step matrix, bit for bit."""
    case = cases.get("case3")
    system = fem_system(RunSpec(case, "fem", dt=1e-3, n_elements=6, formulation=formulation, moving=moving))
    t = np.linspace(0.0, case.t_end, 40)
    ops = system.operators(t, np.zeros(len(t), bool))
    terms, rng = ops.terms(0, len(t)), np.random.default_rng(1)
    n, u = ops.n, 7
    extra = rng.normal(size=(n, 2 * u + 1))
    for i in range(len(t)):
        M, C, K = (dense_from_band(B[i:i + 1], u)[0] for B in (ops.M, ops.C, ops.K))
        for one, K_added in ((terms, K), (terms.at(i, extra), K + dense_from_band(extra[None], u)[0])):
            j = i if one is terms else 0
            part = tuple(one[:-1])
            scratch = kernels.work(part, n)
            xs, y, W, w = rng.normal(size=(3, n)), np.zeros(n), np.empty((n, 3 * u + 1)), np.array([1.0, 0.3, 0.01])
            kernels.apply(j, part, xs, y, 0, 2, scratch)
            expected = M @ xs[0] + C @ xs[1] + K_added @ xs[2]
            assert np.max(np.abs(y - expected)) < FORMED * np.max(np.abs(expected))
            kernels.combine(j, part, w, W, u, scratch)
            S = w[0] * M + w[1] * C + w[2] * K_added
            assert np.max(np.abs(dense_from_band(W[None, :, u:], u)[0] - S)) < FORMED * np.max(np.abs(S))
            assert not np.any(W[:, :u])                 # the fill starts zero
            if one is not terms:                        # K's band alone (M's, C's zero): the same
                alone = (np.ascontiguousarray(extra[None, None]),) + part[1:]
                y_alone, W_alone = np.zeros(n), np.full_like(W, np.nan)
                kernels.apply(0, alone, xs, y_alone, 0, 2, kernels.work(alone, n))
                kernels.combine(0, alone, w, W_alone, u, kernels.work(alone, n))
                assert np.array_equal(y_alone, y) and np.array_equal(W_alone, W)


@pytest.mark.parametrize("integrator", ["newmark", "central-difference"])
def test_an_unchanged_step_matrix_keeps_its_factors_with_the_same_numbers(integrator):
    """From t = 5 s on case 3 the mass rests and the rates hold, so a step's matrix is the one
    before, bit for bit, and the kernels reuse its factors: the block in one call must give the
    very numbers of one call a step (each factorizing afresh), across the mass's stop."""
    system = fem_system(RunSpec(cases.get("case3"), "fem", dt=1e-3, n_elements=4))
    t = np.linspace(4.9, 5.1, 41)
    terms = system.operators(t, np.zeros(len(t), bool)).terms(0, len(t))
    scheme = schemes.get(integrator)
    k, n = scheme.constants(1e-3), system.n_dof
    weights = np.array(scheme.weights(1e-3) if integrator == "newmark" else (2.0, 1e-3, 0.0))
    reused = [kernels.unchanged(j, tuple(terms[:-1]), weights) for j in range(len(t))]
    assert 0 < sum(reused) < len(t) - 1 and not any(reused[:20]) and all(reused[21:])
    start = np.random.default_rng(2).normal(size=(scheme.n_state, n)) * 1e-3
    runs = []
    for calls in (["block"], range(len(t))):
        state, X = [s.copy() for s in start], np.empty((len(t), n))
        extra = [] if integrator == "central-difference" or scheme.n_state == 4 else [np.empty(0)]
        for j in calls:
            one = terms if j == "block" else terms.at(j)
            rows = slice(None) if j == "block" else slice(j, j + 1)
            assert kernels.kernel(scheme.family, one)(*one, k, *state, *extra, X[rows]) == len(one.F)
        runs.append(X)
    assert np.array_equal(runs[0], runs[1])


def test_non_finite_run_stops_at_the_same_time_as_todays_kernels():
    """x grows 1.2x a step: the step that overflows 1.8e308 is decided by round-off, so the
    kernels agree to one step."""
    unstable = LinearSystem([[1.0, 0.0], [0.0, 1.0]], np.zeros((2, 2)), [[-400.0, 0.0], [0.0, 1.0]])
    times = {}
    for kernel in ("compiled", "transition", "direct"):
        with pytest.raises(NonFiniteError) as info:
            integrate(unstable, 500.0, 0.01, np.array([1.0, 0.0]), np.zeros(2), schemes.newmark(), lambda t, l, X: X, kernel)
        times[kernel] = info.value.t
    assert 35.0 < times["compiled"] < 35.2
    assert abs(times["compiled"] - times["direct"]) <= 0.01 and abs(times["compiled"] - times["transition"]) <= 0.01


def _forked_run(_):
    return fem.solve(short("case3"), n_elements=3, dt=0.01).tip_w


def test_forked_workers_run_the_compiled_kernel():
    here = fem.solve(short("case3"), n_elements=3, dt=0.01).tip_w
    with multiprocessing.get_context("fork").Pool(2) as pool:
        for tip_w in pool.map(_forked_run, range(2)):
            assert np.array_equal(tip_w, here)


def test_kernel_variable_selects_todays_kernels_or_is_refused(monkeypatch):
    system = LinearSystem([[1.0]], [[0.0]], [[4.0]])
    assert driver.resolve("auto", system) == "compiled"
    monkeypatch.setenv(driver.KERNEL_VARIABLE, "numpy")
    assert driver.resolve("auto", system) == "transition" and driver.resolve("direct", system) == "direct"
    monkeypatch.setenv(driver.KERNEL_VARIABLE, "fast")
    with pytest.raises(ParameterError, match="FLEXARM_KERNEL"):
        driver.resolve("auto", system)
    with pytest.raises(ParameterError, match="kernel"):
        driver.resolve("numba", system)


def test_singular_step_matrix_is_refused_like_todays_kernels():
    """Newmark's M + beta h^2 K is zero for K = -M / (beta h^2)."""
    h, beta = 0.01, schemes.newmark().beta
    singular = LinearSystem([[1.0]], [[0.0]], [[-1.0 / (beta * h * h)]])
    for kernel in ("compiled", "direct"):
        with pytest.raises(np.linalg.LinAlgError):
            integrate(singular, 1.0, h, np.array([1.0]), np.zeros(1), schemes.newmark(), lambda t, l, X: X, kernel)


def test_ieee_kernels_are_optimized_at_their_own_level(tmp_path, monkeypatch):
    """flexarm.timestep.jit compiles a kernel of IEEE semantics at LLVM level IEEE_OPT, one with
    fastmath flags or ``vectorize`` at numba's own (read while numba compiles each; cached
    functions, so that compile_once wraps them), and leaves numba's level as it was."""
    from numba.core import config, event
    from flexarm.timestep import jit
    if jit._USER_OPT:
        pytest.skip("NUMBA_OPT is set: flexarm leaves numba's level alone")
    (tmp_path / "opt_probe.py").write_text(
        "from flexarm.timestep.jit import REASSOCIATE, jit\n\n@jit\ndef plain(x):\n    return x + 1.0\n\n"
        "@jit(fastmath=REASSOCIATE)\ndef fast(x):\n    return x * 2.0\n\n"
        "@jit(vectorize=True)\ndef wide(x):\n    return x - 1.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import opt_probe
    seen = {}

    class Levels(event.Listener):
        def on_start(self, e):
            seen[e.data["dispatcher"].py_func.__name__] = int(config.OPT)

        def on_end(self, e):
            pass

    with event.install_listener("numba:compile", Levels()):
        assert opt_probe.plain(1.0) == 2.0 and opt_probe.fast(1.5) == 3.0 and opt_probe.wide(1.5) == 0.5
    numba_level = int(jit._NUMBA_OPT)
    assert seen == {"plain": jit.IEEE_OPT, "fast": numba_level, "wide": numba_level} and jit.IEEE_OPT != numba_level
    assert config.OPT == jit._NUMBA_OPT


def test_one_jit_configuration_keeps_each_kernels_options():
    """flexarm.timestep.jit compiles every kernel: nogil, cached on disk, and each kernel's own
    options (fastmath flags change the round-off): the modal terms reassociate, the FEM's and the
    time loops do not, the inlined pieces are inlined; where no cache folder can be found (a
    function without a file) it compiles without caching."""
    from flexarm.fem import kernels as fem_kernels
    from flexarm.modal import kernels as modal_kernels
    from flexarm.timestep.jit import REASSOCIATE, jit
    for f in (modal_kernels.step_force, modal_kernels.curvature_band):
        assert f.targetoptions["fastmath"] == set(REASSOCIATE)
    for f in (fem_kernels.step_force, fem_kernels.curvature_band, kernels.band_lu, kernels.apply):
        assert "fastmath" not in f.targetoptions and f.targetoptions["nogil"]
        assert type(f._cache).__name__ == "FunctionCache"                      # cached on disk
    assert kernels._band_lu_inline.targetoptions["inline"] == "always"
    assert "inline" not in kernels.band_lu.targetoptions
    namespace = {}
    exec("def f(x):\n    return 2.0 * x + 1.0\n", namespace)                     # no file: no cache locator
    compiled = jit(namespace["f"])
    assert compiled(1.5) == 4.0 and type(compiled._cache).__name__ == "NullCache"
    assert jit(fastmath=REASSOCIATE)(lambda x: x + 1.0).targetoptions["fastmath"] == set(REASSOCIATE)


def test_a_kernel_cached_before_the_time_loops_changed_is_compiled_again(tmp_path, monkeypatch):
    """numba checks a cached kernel against its own file alone, and a callee's machine code is
    linked into its caller's: flexarm's jit stamps each kernel's cache with the sources of the
    time loops and of the kernel's own package too (``sources_stamp``), so a kernel cached
    before one of them changed is compiled again, not loaded; with them unchanged it is loaded."""
    import sys
    from flexarm.timestep import jit
    stamp_of = jit.sources_stamp
    (tmp_path / "stamp_probe.py").write_text("from flexarm.timestep.jit import jit\n\n@jit\ndef f(x):\n"
                                             "    return x + 1.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    stats = []
    for stamp in ("before", "before", "after"):
        monkeypatch.setattr(jit, "sources_stamp", lambda package, stamp=stamp: stamp)
        sys.modules.pop("stamp_probe", None)
        import stamp_probe
        assert stamp_probe.f(1.0) == 2.0
        stats.append((sum(stamp_probe.f.stats.cache_hits.values()), sum(stamp_probe.f.stats.cache_misses.values())))
    sys.modules.pop("stamp_probe", None)
    assert stats == [(0, 1), (1, 0), (0, 1)]
    assert len({stamp_of("flexarm.fem"), stamp_of("flexarm.modal"), stamp_of("")}) == 3
