"""The compiled kernels against today's numpy kernels, the pivoting banded LU against LAPACK's,
and non-finite detection in the compiled loop."""

import multiprocessing
import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import lapack, solve_banded

from flexarm import fem, modal
from flexarm.arm import cases
from flexarm.arm.errors import ModelWarning
from flexarm.timestep import NonFiniteError, ParameterError, driver, kernels, schemes
from flexarm.timestep.banded import band_from_dense, dense_from_band
from flexarm.timestep.driver import integrate
from flexarm.timestep.operators import PairedOps

from test_integrators import LinearSystem

#: Compiled vs today's kernel (modal: transition, fem: direct), max |difference| of the four
#: observations over the tip's peak, on every registered case, both formulations, 2 modes / 4
#: elements (band storage): it must be under the issue's 1e-12, or under twice the round-off of
#: a reordered sum, which is how far today's two kernels (transition and direct) differ on the
#: same runs. Measured, compiled / today's two: fem central difference 9.8e-13 / 1.2e-11, Newmark
#: 5.8e-13 / 6.3e-13, generalized-alpha 4.5e-13 / 7.3e-13; modal 2.7e-14 / 2.1e-14, 3.2e-15 /
#: 3.2e-15, 4.3e-15 / 4.3e-15. (The FEM's Hermite mass matrix is ill-conditioned, so any
#: reordering of its sums moves the run by ~1e-12.)
AGREEMENT, REORDERED = 1e-12, 2.0
#: solve, resolution, today's kernel, central difference's dt (under its limit) and horizon
#: (s; the FEM's 4e4 steps to the first break would cost 20 s here: its break is covered by
#: the implicit integrators, at dt = 0.02 s, and by the modal runs)
SOLVERS = {"modal": (modal.solve, dict(n_modes=2), "transition", 1e-2, None),
           "fem": (fem.solve, dict(n_elements=4), "direct", 2.5e-4, 0.5)}


def short(name, t_end=None):
    """A registered case up to t_end, or 0.1 s past its first break (0.5 s without one)."""
    case = cases.get(name)
    breaks = [b for b in case.motion.breaks if b < case.t_end]
    return replace(case, t_end=t_end or min(case.t_end, breaks[0] + 0.1 if breaks else 0.5))


def observations(r):
    return np.column_stack([r.tip_v, r.tip_w, r.mass_v, r.mass_w])


@pytest.mark.parametrize("integrator", schemes.INTEGRATORS)
@pytest.mark.parametrize("solver", SOLVERS)
def test_compiled_kernel_agrees_with_todays_on_every_case(solver, integrator):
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
                a, b, c = (solve(case, kernel=kernel, **run) for kernel in ("compiled", old, other))
                assert np.array_equal(a.t, b.t)
                scale = np.max(np.hypot(b.tip_v, b.tip_w))
                worst = max(worst, np.max(np.abs(observations(a) - observations(b))) / scale)
                today = max(today, np.max(np.abs(observations(c) - observations(b))) / scale)
    print(f"{solver} {integrator}: compiled {worst:.2g}, today's two kernels {today:.2g}")
    assert 0.0 < worst < max(AGREEMENT, REORDERED * today)        # > 0: really different code


def band_matrix(rng, n, u, pivoting):
    """A random band matrix (n, n) of half-bandwidth u; ``pivoting``: a tiny diagonal, so that
    partial pivoting must swap rows."""
    A = np.triu(np.tril(rng.normal(size=(n, n)), u), -u)
    np.fill_diagonal(A, 1e-3 * rng.normal(size=n) if pivoting else 4 * u + rng.normal(size=n))
    return A


def factor(A, u):
    """band_lu's factors of A (n, n) in LAPACK's layout (n, 3u + 1), pivots and the return code."""
    B = band_from_dense(A[None])[0, :, len(A) - 1 - u:len(A) + u]
    W, piv = np.zeros((len(A), 3 * u + 1)), np.empty(len(A), np.int64)
    kernels.combine(W, B, B, B, 1.0, 0.0, 0.0, u)
    return W, piv, kernels.band_lu(W, u, u, piv, np.empty(u))


@pytest.mark.parametrize("n, u", [(40, 7), (12, 11), (5, 1)])        # 7: kernels.FIXED_BAND
def test_band_lu_pivots_as_lapack_dgbtrf(rng, n, u):
    A = band_matrix(rng, n, u, pivoting=True)
    W, piv, info = factor(A, u)
    ab = np.zeros((3 * u + 1, n))                  # LAPACK's band storage of the same matrix
    for j in range(n):
        for i in range(max(0, j - u), min(n, j + u + 1)):
            ab[2 * u + i - j, j] = A[i, j]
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


def test_band_lu_reports_a_zero_pivot(rng):
    A = band_matrix(rng, 10, 2, pivoting=False)
    A[:, 4] = 0.0
    assert factor(A, 2)[2] == 4


def test_band_stacks_of_dense_and_paired_matrices(rng):
    A = rng.normal(size=(3, 6, 6))
    assert np.array_equal(dense_from_band(band_from_dense(A), 5), A)
    assert band_from_dense(A).shape == (3, 6, 11)
    ops = PairedOps(*rng.normal(size=(7, 4, 3, 3)), *rng.normal(size=(2, 4, 3)))
    *stacks, F = ops.stacks(1, 3)
    for band, dense in zip(stacks, ops[1:3].dense()):
        assert np.array_equal(dense_from_band(band, 5), dense)
    assert np.array_equal(F, ops.F[1:3])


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
