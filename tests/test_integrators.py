"""The schemes against exact solutions: observed order, breaks, jumps, kernels, the paper's elimination.

``run`` uses the default kernel (the compiled one); the order tests run against the numpy
kernels too."""

import threading
from concurrent.futures import Future
from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import expm

from flexarm.timestep import driver, schemes
from flexarm.timestep.driver import KERNELS, System, integrate
from flexarm.timestep.operators import DenseOps

SCHEMES = {"central-difference": schemes.CentralDifference(), "newmark": schemes.newmark(),
           "generalized-alpha": schemes.generalized_alpha(0.8)}


class LinearSystem(System):
    """M x'' + C x' + K(t) x + F(t) = 0 for the driver: constant M, C; K and F may switch at t_b.

    breaks: declared to the driver (False hides the switch, to show what that costs);
    velocity_jumps: {t: dv}.
    """

    def __init__(self, M, C, K, F=None, t_b=None, K_after=None, F_after=None, breaks=True, velocity_jumps=None):
        self.M, self.C, self.K = (np.asarray(a, float) for a in (M, C, K))
        self.n_dof = len(self.M)
        self.F = np.zeros(self.n_dof) if F is None else np.asarray(F, float)
        self.t_b = t_b
        self.K_after = self.K if K_after is None else np.asarray(K_after, float)
        self.F_after = self.F if F_after is None else np.asarray(F_after, float)
        self.breaks = (t_b,) if (t_b is not None and breaks) else ()
        self._jumps = velocity_jumps or {}
        self.jump_times = tuple(self._jumps)

    def operators(self, t, left=None):
        t = np.asarray(t, float)
        left = np.zeros(t.shape, bool) if left is None else np.asarray(left)
        after = np.zeros(t.shape, bool) if self.t_b is None else (t > self.t_b) | ((t == self.t_b) & ~left)
        nt = len(t)
        K = np.where(after[:, None, None], self.K_after, self.K)
        F = np.where(after[:, None], self.F_after, self.F)
        return DenseOps(np.broadcast_to(self.M, (nt,) + self.M.shape), np.broadcast_to(self.C, (nt,) + self.C.shape),
                        K, F)

    def velocity_jump(self, t, x):
        return np.asarray(self._jumps[t], float)

    def exact(self, t_end, x0, v0):
        """x(t_end) by the matrix exponential of the first-order system, piece by piece."""
        pieces = sorted({0.0, t_end, *(tk for tk in ([self.t_b] if self.t_b else []) if tk < t_end),
                         *(tk for tk in self._jumps if tk < t_end)})
        y = np.concatenate([x0, v0, [1.0]])
        for a, b in zip(pieces[:-1], pieces[1:]):
            if a in self._jumps:
                y[self.n_dof:2 * self.n_dof] += self._jumps[a]
            K, F = (self.K_after, self.F_after) if (self.t_b is not None and a >= self.t_b) else (self.K, self.F)
            y = expm((b - a) * self._first_order(K, F)) @ y
        return y[:self.n_dof]

    def _first_order(self, K, F):
        n = self.n_dof
        Minv = np.linalg.inv(self.M)
        A = np.zeros((2 * n + 1, 2 * n + 1))
        A[:n, n:2 * n] = np.eye(n)
        A[n:2 * n, :n], A[n:2 * n, n:2 * n], A[n:2 * n, -1] = -Minv @ K, -Minv @ self.C, -Minv @ F
        return A


def run(system, scheme, dt, t_end, x0, v0, kernel=None):
    kernel = kernel or KERNEL
    t, X = integrate(system, t_end, dt, np.asarray(x0, float), np.asarray(v0, float), scheme,
                     lambda t, left, X: X, kernel)
    return t, X


def observed_order(system, scheme, dts, t_end, x0, v0, exact=None):
    if exact is None:
        exact = system.exact(t_end, np.asarray(x0, float), np.asarray(v0, float))
    errors = [np.max(np.abs(run(system, scheme, dt, t_end, x0, v0)[1][-1] - exact)) for dt in dts]
    return np.log2(errors[0] / errors[1]), np.log2(errors[1] / errors[2]), errors


DTS = (0.02, 0.01, 0.005)
KERNEL = "auto"


@pytest.fixture(params=KERNELS)
def kernel(request, monkeypatch):
    """Runs the test with each kernel as the default of ``run``."""
    monkeypatch.setitem(globals(), "KERNEL", request.param)
    return request.param


@pytest.mark.parametrize("name", SCHEMES)
def test_damped_oscillator_second_order(name, kernel):
    omega, zeta, t_end = 3.0, 0.05, 4.0
    sys_ = LinearSystem([[1.0]], [[2 * zeta * omega]], [[omega**2]])
    wd = omega * np.sqrt(1 - zeta**2)
    exact = np.exp(-zeta * omega * t_end) * (np.cos(wd * t_end) + zeta * omega / wd * np.sin(wd * t_end))
    p1, p2, _ = observed_order(sys_, SCHEMES[name], DTS, t_end, [1.0], [0.0], exact=np.array([exact]))
    assert 1.9 < p1 < 2.1 and 1.9 < p2 < 2.1


def gyroscopic_pair(**kw):
    g, c = 1.3, 0.2
    return LinearSystem(np.eye(2), [[c, g], [-g, c]], [[9.0, 0.5], [0.3, 16.0]], F=[0.4, -0.7], **kw)


@pytest.mark.parametrize("name", SCHEMES)
def test_gyroscopic_pair_second_order(name, kernel):
    p1, p2, _ = observed_order(gyroscopic_pair(), SCHEMES[name], DTS, 3.0, [0.1, -0.2], [0.3, 0.0])
    assert 1.9 < p1 < 2.1 and 1.9 < p2 < 2.1


@pytest.mark.parametrize("name", SCHEMES)
def test_second_order_across_a_break_and_first_order_without_it(name, kernel):
    kw = dict(t_b=1.25, K_after=[[12.0, 0.5], [0.3, 10.0]], F_after=[-1.0, 0.6])
    p1, p2, _ = observed_order(gyroscopic_pair(**kw), SCHEMES[name], DTS, 3.0, [0.1, -0.2], [0.3, 0.0])
    assert 1.9 < p1 < 2.1 and 1.9 < p2 < 2.1
    # The same switch hidden from the driver: at the grid point t_b the coefficients are
    # taken from one side only and the scheme is not restarted: first order.
    exact = gyroscopic_pair(**kw).exact(3.0, np.array([0.1, -0.2]), np.array([0.3, 0.0]))
    p1, p2, _ = observed_order(gyroscopic_pair(breaks=False, **kw), SCHEMES[name], (0.002, 0.001, 0.0005),
                               3.0, [0.1, -0.2], [0.3, 0.0], exact=exact)
    assert 0.9 < p1 < 1.15 and 0.9 < p2 < 1.15


@pytest.mark.parametrize("name", SCHEMES)
def test_velocity_jump_applied_and_restarted(name, kernel):
    sys_ = gyroscopic_pair(t_b=1.0, velocity_jumps={1.0: [0.5, -0.25]})
    p1, p2, errors = observed_order(sys_, SCHEMES[name], DTS, 2.5, [0.1, -0.2], [0.3, 0.0])
    assert 1.9 < p1 < 2.1 and 1.9 < p2 < 2.1
    no_jump = gyroscopic_pair(t_b=1.0).exact(2.5, np.array([0.1, -0.2]), np.array([0.3, 0.0]))
    assert np.max(np.abs(sys_.exact(2.5, np.array([0.1, -0.2]), np.array([0.3, 0.0])) - no_jump)) > 100 * errors[-1]


@pytest.mark.parametrize("name", SCHEMES)
@pytest.mark.parametrize("other", ["transition", "compiled"])
def test_kernels_agree_to_round_off(name, other):
    sys_ = gyroscopic_pair(t_b=0.77, K_after=[[12.0, 0.5], [0.3, 10.0]], velocity_jumps={0.77: [0.1, 0.2]})
    _, a = run(sys_, SCHEMES[name], 0.01, 2.0, [0.1, -0.2], [0.3, 0.0], kernel=other)
    t, b = run(sys_, SCHEMES[name], 0.01, 2.0, [0.1, -0.2], [0.3, 0.0], kernel="direct")
    assert len(t) == 201 and np.isclose(t[77], 0.77)
    assert np.max(np.abs(a - b)) < 1e-12 * np.max(np.abs(b))


def test_generalized_alpha_damps_high_frequencies_newmark_does_not():
    sys_ = LinearSystem([[1.0]], [[0.0]], [[1e6]])      # omega h = 10 at h = 0.01
    _, nm = run(sys_, SCHEMES["newmark"], 0.01, 1.0, [1.0], [0.0])
    _, ga = run(sys_, SCHEMES["generalized-alpha"], 0.01, 1.0, [1.0], [0.0])
    assert np.max(np.abs(nm[-20:])) > 0.9 and np.max(np.abs(ga[-20:])) < 0.01


class RecordingPair(LinearSystem):
    """The gyroscopic pair, 16 times a chunk; records each call of operators (first time, times,
    thread) and raises ValueError for times past ``fail_after``."""

    step_bytes = 10 ** 12                   # the driver's smallest chunk, 16 steps

    def __init__(self, fail_after=np.inf):
        g, c = 1.3, 0.2
        super().__init__(np.eye(2), [[c, g], [-g, c]], [[9.0, 0.5], [0.3, 16.0]], F=[0.4, -0.7])
        self.calls, self.fail_after = [], fail_after

    def operators(self, t, left=None):
        self.calls.append((float(t[0]), len(t), threading.current_thread().name))
        if t[-1] > self.fail_after:
            raise ValueError(f"no coefficients past t = {self.fail_after}")
        return super().operators(t, left)


@pytest.mark.parametrize("name", SCHEMES)
def test_each_chunk_formed_once_ahead_in_order(name):
    sys_ = RecordingPair()
    t, X = run(sys_, SCHEMES[name], 0.01, 1.0, [0.1, -0.2], [0.3, 0.0], kernel="compiled")
    offset = SCHEMES[name].offset
    chunks = sys_.calls[1:-1] if offset == 0 else sys_.calls[1:]    # without the start's (and the end's)
    firsts = np.array([first for first, _, _ in chunks])
    lengths = np.array([length for _, length, _ in chunks])
    # the first chunk in parts from 16 / 2^AHEAD_RAMP, each at most twice the one before: the later ones as
    # without the thread
    parts = np.flatnonzero(np.cumsum(lengths) == 16)[0] + 1
    ramp = lengths[:parts]
    assert ramp[0] == 16 // 2**driver.AHEAD_RAMP and len(ramp) == driver.AHEAD_RAMP + 1
    assert np.all(ramp[1:] >= ramp[:-1]) and np.all(ramp[1:] <= 2 * ramp[:-1]) and set(lengths[parts:-1]) == {16}
    assert np.allclose(firsts, t[np.cumsum(np.r_[0, lengths[:-1]]) + offset]) and lengths.sum() == 100
    assert all(thread.startswith("flexarm-operators") for _, _, thread in chunks[1:])
    assert chunks[0][2] == threading.current_thread().name
    _, direct = run(RecordingPair(), SCHEMES[name], 0.01, 1.0, [0.1, -0.2], [0.3, 0.0], kernel="direct")
    assert np.max(np.abs(X - direct)) < 1e-12 * np.max(np.abs(direct))


def test_a_segment_shorter_than_a_chunk_is_cut_as_a_first_chunk():
    """12 steps, a chunk of 16: the parts from 16 / 2^AHEAD_RAMP, each at most twice the one before,
    all but the first formed on the second thread."""
    sys_ = RecordingPair()
    run(sys_, SCHEMES["newmark"], 0.01, 0.12, [0.1, -0.2], [0.3, 0.0], kernel="compiled")
    parts = sys_.calls[1:]                    # without the start's (Newmark asks for none at the end)
    lengths = np.array([length for _, length, _ in parts])
    assert lengths.sum() == 12 and lengths[0] == 16 // 2**driver.AHEAD_RAMP and len(lengths) > 2
    assert np.all(lengths[1:] >= lengths[:-1]) and np.all(lengths[1:] <= 2 * lengths[:-1])
    assert all(thread.startswith("flexarm-operators") for _, _, thread in parts[1:])


def test_a_chunk_formed_ahead_that_fails_stops_the_run_with_its_error():
    threads = threading.active_count()
    with pytest.raises(ValueError, match="no coefficients past t = 0.5"):
        run(RecordingPair(fail_after=0.5), SCHEMES["newmark"], 0.01, 1.0, [0.1, -0.2], [0.3, 0.0], kernel="compiled")
    assert threading.active_count() == threads


class InLine:
    """A stand-in for the driver's executor that forms each chunk at once, in the calling thread."""

    def __init__(self, *args, **kwargs):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def submit(self, f, *args):
        done = Future()
        done.set_result(f(*args))
        return done


@pytest.mark.parametrize("solver", ["fem", "modal"])
def test_the_lagged_force_of_each_later_chunk_is_evaluated_on_the_second_thread(solver, monkeypatch):
    """At order 3 the compiled lagged step's force, its kinematics-only pieces (the solvers'
    ``higher_order.pieces`` and ``kinematics``), of every chunk but the first is evaluated on the
    second thread with the chunk's operators: after the thread's first evaluation, none on the
    calling thread."""
    from flexarm import run
    from flexarm.arm import RunSpec, cases
    from flexarm.fem import higher_order as fem_terms
    from flexarm.modal import higher_order as modal_terms

    module, name = (fem_terms, "pieces") if solver == "fem" else (modal_terms, "kinematics")
    threads, evaluate = [], getattr(module, name)

    def recorded(*args, **kwargs):
        threads.append(threading.current_thread().name)
        return evaluate(*args, **kwargs)

    monkeypatch.setattr(module, name, recorded)
    monkeypatch.setattr(driver, "CHUNK_BYTES", 2e5)
    case = replace(cases.get("case5"), t_end=0.4)
    run(RunSpec(case, solver, dt=1e-3, order=3, **({"n_elements": 8} if solver == "fem" else {"n_modes": 4})))
    ahead = [thread.startswith("flexarm-operators") for thread in threads]
    first = ahead.index(True)
    assert first > 0 and all(ahead[first:]) and sum(ahead) >= 4


@pytest.mark.parametrize("solver,order,arm", [("fem", 1, {}), ("fem", 3, {}), ("fem", 1, {"extensible": True}),
                                              ("modal", 1, {}), ("modal", 3, {})], ids=str)
def test_chunks_formed_on_the_second_thread_give_the_numbers_formed_in_line(solver, order, arm, monkeypatch):
    """Many small chunks (the FEM's and the modal arrays' pools, the extensible arm's bands formed
    on the second thread while the chunk before steps): the same numbers bit for bit as each
    chunk formed in line, in the same chunks."""
    from flexarm import run
    from flexarm.arm import RunSpec, cases

    monkeypatch.setattr(driver, "CHUNK_BYTES", 2e5)
    case = cases.get("case5")
    case = replace(case, t_end=0.4, start="static", arm=replace(case.arm, **arm))
    spec = RunSpec(case, solver, dt=1e-3, order=order, **({"n_elements": 8} if solver == "fem" else {"n_modes": 4}))
    threaded = run(spec)
    monkeypatch.setattr(driver, "ThreadPoolExecutor", InLine)
    in_line = run(spec)
    assert np.array_equal(threaded.tip_v, in_line.tip_v) and np.array_equal(threaded.tip_w, in_line.tip_w)
    assert np.max(np.abs(threaded.tip_w)) > 0.0
