"""The FEM's banded ops against dense linear algebra; the timestep package's imports."""

import ast
from pathlib import Path

import numpy as np
import pytest

import flexarm.timestep
from flexarm.timestep.banded import BandedOps
from flexarm.timestep.layout import dense_from_band


def random_band(rng, nt, n, u):
    A = np.zeros((nt, n, n))
    for i in range(n):
        for j in range(max(0, i - u), min(n, i + u + 1)):
            A[:, i, j] = rng.normal(size=nt)
    A += 4 * u * np.eye(n)
    B = np.zeros((nt, n, 2 * u + 1))
    for i in range(n):
        for j in range(max(0, i - u), min(n, i + u + 1)):
            B[:, j, u + i - j] = A[:, i, j]
    return A, B


@pytest.mark.parametrize("n, u", [(20, 3), (9, 7)])          # 9 < 2u + 1: dgbmv's limit, dense path
def test_banded_ops_equal_dense_algebra(rng, n, u):
    nt = 3
    (M, Mb), (C, Cb), (K, Kb) = (random_band(rng, nt, n, u) for _ in range(3))
    F = rng.normal(size=(nt, n))
    ops = BandedOps(Mb, Cb, Kb, F, u)
    assert np.array_equal(dense_from_band(Mb, u), M)
    x, v = rng.normal(size=(nt, n, 2)), rng.normal(size=(nt, n, 2))
    assert np.allclose(ops.mv("C", x), C @ x, atol=1e-12)
    assert np.allclose(ops.residual(x, v), C @ v + K @ x + F[..., None], atol=1e-12)
    S = 1.0 * M + 0.3 * C + 0.02 * K
    assert np.allclose(ops.factorize(1.0, 0.3, 0.02)(x), np.linalg.solve(S, x), atol=1e-12)
    step = ops[1:2]                                              # one time, as the direct kernel uses it
    assert np.allclose(step.mv("K", x[1:2, :, :1]), K[1] @ x[1, :, :1], atol=1e-12)
    assert np.allclose(step.factorize(1.0, 0.3, 0.02)(x[1:2, :, :1]), np.linalg.solve(S[1], x[1, :, :1]), atol=1e-12)
    # the factors are computed once and reused: a second solver gives the same answer
    assert np.allclose(ops[1:2].factorize(1.0, 0.3, 0.02)(x[1:2, :, :1]), np.linalg.solve(S[1], x[1, :, :1]), atol=1e-12)


def test_lazy_blocks_in_any_order(rng, monkeypatch):
    """The FEM's ops form a block of times at a time; going back to an earlier block forms it
    again, unfactored, and its solves and products must still be right."""
    from flexarm.arm import cases
    from flexarm.fem import assembly
    from flexarm.fem.system import FemSystem

    monkeypatch.setattr(assembly, "BLOCK_BYTES", 2 * 8 * 20 * 67)       # 2 times of 20 unknowns
    system = FemSystem(cases.get("case3"), 5)
    t = np.linspace(0.0, 3.0, 7)
    ops = system.operators(t, np.zeros(len(t), bool))
    assert ops.numpy_block == 2
    M, C, K = ops[:].dense()                                         # the whole batch at once
    x = rng.normal(size=(1, system.n_dof, 1))
    for i in (0, 5, 1, 4, 0, 6, 5):
        step = ops.at(i)
        S = M[i] + 0.3 * C[i] + 0.02 * K[i]
        assert np.allclose(step.factorize(1.0, 0.3, 0.02)(x)[0], np.linalg.solve(S, x[0]), rtol=1e-10, atol=0)
        assert np.allclose(step.mv("K", x)[0], K[i] @ x[0], rtol=1e-12, atol=1e-12 * np.abs(K[i]).max())


def _imports(path):
    """The modules of flexarm.timestep that a module of it imports, at its top or inside a function."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            out |= {node.module} if node.module else {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level > 1:
            out.add("..")                                   # outside the package
    return out


def test_the_timestep_modules_import_each_other_without_a_cycle_and_no_solver():
    """Every import between the modules of flexarm.timestep, deferred ones included, goes one way
    (a cycle would make the first module imported see the other half-initialized), and none
    reaches outside the package (timestep knows nothing of the arm or its solvers)."""
    folder = Path(flexarm.timestep.__file__).parent
    graph = {p.stem: _imports(p) for p in folder.glob("*.py") if p.stem != "__init__"}
    assert all(".." not in targets for targets in graph.values()), graph
    done, active = set(), []

    def visit(module):
        assert module not in active, f"import cycle: {' -> '.join(active + [module])}"
        if module in done or module not in graph:
            return
        active.append(module)
        for target in sorted(graph[module]):
            visit(target)
        active.pop()
        done.add(module)

    for module in sorted(graph):
        visit(module)
    assert {"layout", "operators"} <= graph["banded"] and "banded" not in graph["operators"]
