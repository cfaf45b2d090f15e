"""Shared fixtures."""

import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20231)


def spinning_vertical_arm(spin=5.0):
    """A bare, weightless arm standing on the Z axis (theta = pi/2) and turning at ``spin``
    rad/s about it, and its exact frozen-time frequencies (rad/s, the lowest four): seen from
    the turning frame the bending frequencies split into omega_i - spin and omega_i + spin."""
    import math
    from dataclasses import replace

    from flexarm.arm import PAPER_ARM
    from flexarm.arm.cases import Case
    from flexarm.arm.motion import segments
    arm = replace(PAPER_ARM, m=0.0, g=0.0)
    case = Case("spin-up", arm, segments([(1.0, {"alpha": ("rate", spin)})], (0.0, 0.0, math.pi / 2)), 1.0)
    lam = np.array([1.8751040687, 4.6940911330])
    omega = lam**2 * np.sqrt(arm.EI_z / (arm.rho_A * arm.L**4))
    return case, np.sort(np.concatenate([omega - spin, omega + spin]))


def resting(arm, s0, t_end=1.0, **options):
    """A case with the mass parked at s0 and the arm at rest; options go to Case."""
    from flexarm.arm.cases import Case
    from flexarm.arm.motion import segments
    return Case("resting", arm, segments([(t_end, {"s": ("rate", 0.0)})], (s0, 0.0, 0.0)), t_end, **options)


def elastica_tip(P, q, EI, L):
    """The tip of an inextensible cantilever (elastica) under a tip load P and a uniform load q
    (N/m), both along -Z: its drop and its reach (m), from the BVP EI phi'' = -(P + q (L - s)) cos phi."""
    from scipy.integrate import quad, solve_bvp
    rhs = lambda s, y: np.vstack([y[1], -(P + q * (L - s)) * np.cos(y[0]) / EI])
    s = np.linspace(0.0, L, 201)
    sol = solve_bvp(rhs, lambda a, b: np.array([a[0], b[1]]), s, np.zeros((2, s.size)), tol=1e-12, max_nodes=10**5)
    assert sol.success
    along = lambda f: quad(lambda x: f(sol.sol(x)[0]), 0.0, L, epsabs=1e-15, epsrel=1e-13)[0]
    return along(np.sin), along(np.cos)


def random_kinematics(rng, s):
    """Kinematics at len(s) times with the mass at s and random rates and accelerations."""
    from flexarm.arm.motion import Kinematics
    u = lambda lo, hi: rng.uniform(lo, hi, len(s))
    return Kinematics(np.asarray(s, float), u(-0.5, 0.5), u(-0.3, 0.3), u(-1, 1), u(-1.5, 1.5), u(-1, 1),
                      u(0.1, 1.2), u(-0.5, 0.5), u(-0.4, 0.4))


@pytest.fixture(scope="session")
def reports(tmp_path_factory):
    """The quick report written twice with one cache, cold into ``out`` and warm (served from the
    cache) into ``warm``: (folder, first result, second result, cache). Shared by the report's
    tests and the browser's: it is the suite's longest fixture."""
    from flexarm.compare import report
    from flexarm.compare.cache import Cache
    root = tmp_path_factory.mktemp("report")
    cache = Cache(root / "cache")
    first = report.reproduce(root / "out", quick=True, cache=cache, progress=False)
    second = report.reproduce(root / "warm", quick=True, cache=Cache(root / "cache"), progress=False)
    return root / "out", first, second, cache


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory, monkeypatch):
    """No test reads or writes the user's run cache."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("xdg-cache")))
