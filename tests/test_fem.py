"""The FEM against closed forms, skfem's own machinery, the modal matrices and the modal runs."""

import math
import tracemalloc
import xml.etree.ElementTree as ET
from dataclasses import replace

import meshio
import numpy as np
import pytest
from skfem import Basis

from flexarm import fem
from flexarm.arm import PAPER_ARM, Formulation, ParameterError, RunSpec, cases
from flexarm.timestep import driver
from flexarm.arm.cases import Case

from flexarm.compare.measures import errors
from flexarm.fem import assembly, points
from flexarm.fem.forms import bending, inertia
from flexarm.fem.mesh import Mesh
from flexarm.fem.system import FemSystem
from flexarm.modal.basis import integrals
from flexarm.modal.matrices import blocks, paired_ops

from conftest import random_kinematics, resting, spinning_vertical_arm


def test_element_matrices_are_the_hermite_closed_forms():
    mesh = Mesh(2.0, 3, grading=2.5)                       # three different element lengths
    Me = inertia.elemental(mesh.basis, L=mesh.L).tolocal()
    Ke = bending.elemental(mesh.basis, L=mesh.L).tolocal()
    for e, h in enumerate(np.diff(mesh.nodes)):
        mass = h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                   [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
        stiff = 1 / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                     [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
        assert np.allclose(Me[e], mass, rtol=1e-12, atol=1e-14)
        assert np.allclose(Ke[e], stiff, rtol=1e-11, atol=1e-9)


@pytest.mark.parametrize("n_elements", [1, 2, 8])
@pytest.mark.parametrize("formulation", ["paper", "consistent"])
def test_static_tip_deflection_is_exact(n_elements, formulation):
    """Cubic Hermite elements are exact for a tip load and, at the nodes, for a uniform load."""
    a = PAPER_ARM
    exact = a.m * a.g * a.L**3 / (3 * a.EI_y) + (a.rho_A * a.g * a.L**4 / (8 * a.EI_y)
                                                 if formulation == "consistent" else 0.0)
    system = FemSystem(resting(a, a.L, start="static"), n_elements, formulation)
    tip_v, tip_w = system.observe(np.zeros(1), np.zeros(1, bool), system.static_state()[None])[0, :2]
    assert abs(tip_w / -exact - 1) < 1e-12 and tip_v == 0.0


def test_cantilever_frequencies_converge_like_h4():
    arm = replace(PAPER_ARM, m=0.0, I_y=2 * PAPER_ARM.I_z)
    lam = np.array([1.8751040687, 4.6940911330, 7.8547574382])
    v = lam**2 * np.sqrt(arm.EI_z / (arm.rho_A * arm.L**4))
    errors = []
    for n in (4, 8, 16):
        omega = fem.frequencies(resting(arm, 0.0), 0.0, n)
        errors.append(omega[[0, 2, 4]] / v - 1)       # the v-direction family (the lower, EI_z)
    order = np.log2(np.array(errors[1]) / np.array(errors[2]))
    assert np.all(np.array(errors) > 0)                # Rayleigh-Ritz: from above
    assert np.all((3.8 < order) & (order < 4.2))


def test_fem_spinning_arm_splits_its_frequencies_by_the_spin():
    """The modal test's spinning vertical arm (frequencies omega_i -/+ Omega), on the mesh: the
    gyroscopic and the softening terms of the weak form, and the h^4 convergence."""
    case, expected = spinning_vertical_arm()
    assert np.allclose(fem.frequencies(case, 0.5, 16)[:4], expected, rtol=1e-5)   # measured 5.3e-6


@pytest.mark.parametrize("n_elements, grading", [(5, 1.0), (5, 3.0), (512, 5.0)])
def test_basis_at_the_mass_at_nodes_inside_and_at_the_tip(n_elements, grading):
    """A cubic is reproduced to round-off: eps of its size over h^k for the k-th derivative
    (skfem's own gbasis, through a power basis in the global x, is 1e-7 off on the graded 512)."""
    mesh = Mesh(2.0, n_elements, grading)
    c = np.array([0.3, -1.1, 0.7, 0.45])
    u = lambda x: c[0] + c[1] * x + c[2] * x**2 + c[3] * x**3
    du = lambda x: c[1] + 2 * c[2] * x + 3 * c[3] * x**2
    ddu = lambda x: 2 * c[2] + 6 * c[3] * x
    dofs = np.zeros(mesh.n_dir)
    dofs[0::2], dofs[1::2] = u(mesh.nodes), du(mesh.nodes)
    s = np.concatenate([mesh.nodes, [0.1234, 0.9, 1.61, 1.999999], np.random.default_rng(0).uniform(0, 2, 500)])
    cells, N, N1, N2 = points.at_mass(mesh, s)
    local = dofs[mesh.basis.element_dofs[:, cells].T]
    tol = 16 * np.finfo(float).eps * np.max(np.abs(u(mesh.nodes))) / np.min(np.diff(mesh.nodes)) ** np.arange(3)
    for k, (shape, exact) in enumerate(((N, u), (N1, du), (N2, ddu))):      # measured: 1/7 to 1/30 of tol
        assert np.max(np.abs(np.sum(shape * local, 1) - exact(s))) < tol[k]
    assert cells[mesh.n_elements] == mesh.n_elements - 1        # the tip belongs to the last element
    assert list(cells[:mesh.n_elements]) == list(range(mesh.n_elements))   # a node: the element to its right


def test_shape_functions_are_skfems_where_its_evaluation_is_accurate():
    """The closed-form shapes (fem.points.shape) are skfem's ElementLineHermite: the same DOF
    order and scaling, on 4 graded elements, where its gbasis is accurate (they differ by at most
    2.8e-14 of the functions' size, measured; the bound is about twice that)."""
    mesh = Mesh(2.0, 4, grading=2.0)
    x = np.concatenate([mesh.nodes, np.random.default_rng(1).uniform(0, 2, 200)])
    cells = points.elements_at(mesh, x)
    X = mesh.basis.mapping.invF(x[None, :, None], tind=cells)
    ref = [mesh.element.gbasis(mesh.basis.mapping, X, i, tind=cells)[0] for i in range(4)]
    ref = (np.stack([np.asarray(f)[:, 0] for f in ref], -1), np.stack([f.grad[0, :, 0] for f in ref], -1),
           np.stack([f.hess[0, 0, :, 0] for f in ref], -1))
    for got, want in zip(points.shape(mesh, x, cells), ref):
        assert np.max(np.abs(got - want)) < 6e-14 * np.max(np.abs(want))


def test_partial_axial_integral_against_a_refined_skfem_quadrature():
    """int from the element's left node to s of N_a' N_b': the mesh's 3-point rule against a
    skfem Basis restricted to that element, with 20 Gauss points mapped into [x_e, s]."""
    mesh = Mesh(2.0, 6, grading=0.5)
    for s in (0.05, 0.77, 1.31, 2.0):
        e = int(points.elements_at(mesh, [s])[0])
        got = points.slope_to(mesh, np.array([s]), np.array([e]))[0]
        a, h = mesh.nodes[e], mesh.nodes[e + 1] - mesh.nodes[e]
        u, w = np.polynomial.legendre.leggauss(20)
        X = ((0.5 * (a + s) + 0.5 * (s - a) * u) - a) / h        # reference coordinates in [0, 1]
        sub = Basis(mesh.mesh, mesh.element, elements=np.array([e]),
                    quadrature=(X[None, :], 0.5 * (s - a) / h * w))
        ref = np.array([[np.sum(sub.basis[i][0].grad[0] * sub.basis[j][0].grad[0] * sub.dx)
                         for j in range(4)] for i in range(4)])
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


class HermiteBasis:
    """The FEM's shape functions as a global basis for modal.matrices (per direction, root removed)."""

    def __init__(self, mesh):
        self.mesh, self.L, self.n = mesh, mesh.L, mesh.n_dir - 2
        self.wavenumber = 4.0 / np.min(np.diff(mesh.nodes))
        self.breakpoints = tuple(mesh.nodes[1:-1])

    def evaluate(self, x):
        x = np.asarray(x, float).ravel()
        cells = points.elements_at(self.mesh, x)
        out = []
        for shape in points.shape(self.mesh, x, cells):
            full = np.zeros((len(x), self.mesh.n_dir))
            np.put_along_axis(full, self.mesh.basis.element_dofs[:, cells].T, shape, axis=1)
            out.append(full[:, 2:])
        return tuple(out)


FORMULATIONS = ["paper", "consistent"] + [f"paper+E{k}" for k in range(1, 6)]


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("moving, beam_weight", [("mass", True), ("load", True), ("mass", False)])
def test_fem_weak_forms_equal_the_modal_matrices_on_the_same_basis(rng, formulation, moving, beam_weight):
    """Two transcriptions of the equations: modal's, in the paper's matrix notation with its own
    quadrature, and the FEM's, as weak forms in the rotating frame's terms assembled by skfem.
    Given the same functions (the Hermite basis) they must give the same matrices."""
    arm = replace(PAPER_ARM, I_y=2.1e-8, m=1.7)
    case = Case("random", arm, cases.get("case1").motion, 1.0, beam_weight=beam_weight)
    system = FemSystem(case, 5, formulation, moving, grading=1.7)
    basis = HermiteBasis(system.mesh)
    nodes = system.mesh.nodes        # the mass in every element, at the root, at a node, at the tip
    kin = random_kinematics(rng, np.concatenate([0.5 * (nodes[:-1] + nodes[1:]), [0.0, nodes[2], 2.0]]))
    b = blocks(basis, integrals(basis), arm, kin, Formulation.parse(formulation), moving, beam_weight)
    expected = paired_ops(b).dense() + (np.concatenate([b.Fp, b.Fq], 1),)
    ops = system.coefficients(kin)
    got = ops.dense() + (ops.F,)
    n = basis.n
    order = np.ravel(np.column_stack([np.arange(n), n + np.arange(n)]))   # [p; q] -> interleaved
    for name, e, g in zip("MCKF", expected, got):
        e = e[:, order][:, :, order] if e.ndim == 3 else e[:, order]
        scale = np.abs(e).max(axis=tuple(range(1, e.ndim)), keepdims=True)
        assert np.max(np.abs(g - e) / scale) < 2e-13, name         # measured 2.0e-14


@pytest.mark.parametrize("integrator, dt, tol", [("newmark", 1e-3, 1e-12), ("generalized-alpha", 1e-3, 1e-12),
                                                 ("central-difference", 2e-4, 1e-10)])
def test_blocks_and_kernels_give_the_same_run(monkeypatch, integrator, dt, tol):
    """The direct kernel forms the matrices a block of steps at a time; blocks of 3 steps (every
    block edge, pool reuse and refactorization exercised) must give the default run, and the
    transition kernel, which forms a chunk's matrices whole, the same to round-off
    (measured: blocks 0, transition 1e-13 and, for central difference, 7e-12)."""
    case = replace(cases.get("case3"), t_end=0.3)
    run = dict(n_elements=4, dt=dt, integrator=integrator)
    default, transition = fem.solve(case, **run), fem.solve(case, kernel="transition", **run)
    monkeypatch.setattr(assembly, "BLOCK_BYTES", 3 * 8 * 12 * 67)       # 3 steps of 12 unknowns
    small = fem.solve(case, **run)
    for r, bound in ((small, 1e-14), (transition, tol)):
        assert errors(r, default)["tip"] < bound


def test_systems_of_one_mesh_share_it_and_the_forms_assembled_on_it():
    """A process builds a mesh and assembles its forms once (:func:`flexarm.fem.mesh.shared`): a
    second system of the same L, n_elements and grading takes the first's mesh, with the bands it
    assembled, and runs as on a mesh of its own, bit for bit; another resolution or grading is
    another mesh, and a bad one is refused as before."""
    from flexarm.fem import mesh as meshes
    case = replace(cases.get("case3"), t_end=0.05)
    first = FemSystem(case, 6)
    run = fem.solve(case, n_elements=6, formulation="paper")
    second = FemSystem(case, 6, formulation="paper")
    assert second.mesh is first.mesh and second._assembled is first.mesh.assembled and first.mesh.assembled
    assert FemSystem(case, 7).mesh is not first.mesh and FemSystem(case, 6, grading=2.0).mesh is not first.mesh
    meshes._shared.cache_clear()
    alone = fem.solve(case, n_elements=6, formulation="paper")
    assert FemSystem(case, 6).mesh is not first.mesh
    assert all(np.array_equal(getattr(run, c), getattr(alone, c)) for c in ("tip_v", "tip_w", "mass_v", "mass_w"))
    with pytest.raises(ParameterError, match="n_elements"):
        meshes.shared(1.0, 6.0)


def test_rate_step_jump_converges_to_the_rigid_value():
    expected = -0.4 * math.pi * PAPER_ARM.L
    jumps = [FemSystem(cases.get("case1"), n).velocity_jump(5.0, np.zeros(4 * n))[-4] for n in (4, 16)]
    # measured: 9.0e-4 relative with 4 elements, 6e-11 with 16
    assert abs(jumps[0] / expected - 1) < 2e-3 and abs(jumps[1] / expected - 1) < 1e-9


def test_xdmf_time_series_reads_back(tmp_path):
    case = replace(cases.get("case2"), t_end=1.0)
    r = fem.solve(case, n_elements=4, dt=2e-3, snapshots=0.1)
    snaps = r.snapshots
    assert np.allclose(snaps.t, np.arange(11) * 0.1)
    path = fem.write_xdmf(snaps, tmp_path / "arm.xdmf")
    with meshio.xdmf.TimeSeriesReader(str(path)) as reader:
        points, _ = reader.read_points_cells()
        assert points.shape == (5, 3) and np.allclose(points[:, 0], np.linspace(0, 2, 5))
        for k in range(reader.num_steps):
            t, data, _ = reader.read_data(k)
            i = int(np.argmin(np.abs(r.t - t)))
            assert abs(data["v"][-1] - r.tip_v[i]) < 1e-15 and abs(data["w"][-1] - r.tip_w[i]) < 1e-15
    # the deformed centreline: A(t) (x, v, w) - (x, 0, 0); at the end theta = 0.04 pi lifts the tip
    theta = 0.04 * math.pi * 1.0
    expected = np.array([2 * math.cos(theta) - r.tip_w[-1] * math.sin(theta) - 2, r.tip_v[-1],
                         2 * math.sin(theta) + r.tip_w[-1] * math.cos(theta)])
    assert np.allclose(data["displacement"][-1], expected, atol=1e-12)
    root = ET.parse(path).getroot()                         # a plain XML reader sees the series too
    times = [float(e.get("Value")) for e in root.iter("Time")]
    assert np.allclose(times, snaps.t)


def test_memory_does_not_grow_with_the_number_of_steps(monkeypatch):
    """What is kept is the Response (and snapshots), never the DOF history: the driver works in
    chunks of about CHUNK_BYTES, so a 256-element run's peak memory is the same for 4 and 8
    chunks (made small here), and with the default chunks far under 1 GB. (The first chunk is
    cut in parts, whose operators are formed while a shorter part steps: a run of 2 chunks
    peaks 0.6-1.1 MB lower than a longer one, which always holds two whole chunks.)"""
    case = replace(cases.get("case3"), t_end=0.08)

    def peak(t_end):
        tracemalloc.start()
        fem.solve(replace(case, t_end=t_end), n_elements=256, dt=1e-4)
        out = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return out

    fem.solve(replace(case, t_end=1e-3), n_elements=256, dt=1e-4)     # the mesh, once a process: +33 MB at its peak
    default = peak(0.08)                                     # one chunk of 800 steps
    monkeypatch.setattr(driver, "CHUNK_BYTES", 2e6)       # 100 steps
    short, long = peak(0.04), peak(0.08)
    assert long < 1.1 * short and default < 60e6             # measured: +0.1 to +0.9 %, 22 MB (the history would add 28 %)


def test_fem_bad_inputs():
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ParameterError) as e:
            fem.solve("case1", n_elements=bad)
        assert e.value.name == "n_elements"
    with pytest.raises(ParameterError) as e:
        fem.solve("case1", grading=0.0)
    assert e.value.name == "grading"
    with pytest.raises(ParameterError) as e:
        fem.solve("case1", snapshots=-1.0)
    assert e.value.name == "snapshots"
    with pytest.raises(ParameterError) as e:
        fem.solve("case1", snapshots=1e-300)         # finer than the steps
    assert e.value.name == "snapshots"
    with pytest.raises(ParameterError) as e:
        fem.solve("case3", n_elements=8, dt=1e-3, integrator="central-difference")
    assert e.value.name == "dt" and "h^2" in str(e.value) and "newmark" in str(e.value)


def test_fem_central_difference_within_its_limit_matches_newmark():
    case = replace(cases.get("case5"), t_end=0.1)
    cd = fem.solve(case, n_elements=2, dt=2e-5, integrator="central-difference", formulation="paper")
    nm = fem.solve(case, n_elements=2, dt=2e-5, formulation="paper")
    assert errors(cd, nm)["tip"] < 1e-6                  # measured 1.7e-7


def test_the_largest_mesh_is_within_its_round_off_floor():
    """MAX_ELEMENTS is where skfem's global-monomial Hermite basis still keeps the tip deflection:
    Yau-Fung at 512 against 128 elements, measured 6.4e-6 (1.5e-4 at 1024); bound 1.3e-5 (2x)."""
    from flexarm.arm.spec import MAX_ELEMENTS
    coarse, fine = (fem.solve("yau-fung", n_elements=n, dt=0.01) for n in (128, MAX_ELEMENTS))
    assert np.abs(fine.tip_v - coarse.tip_v).max() < 1.3e-5 * np.abs(coarse.tip_v).max()
    with pytest.raises(ParameterError) as e:
        fem.solve("yau-fung", n_elements=MAX_ELEMENTS + 1)
    assert e.value.name == "n_elements" and "round-off" in str(e.value)


def test_the_default_mesh_is_the_run_specifications():
    assert FemSystem(cases.get("case5")).mesh.n_elements == RunSpec("case5", "fem").n_elements == 32


def test_the_meshs_bandwidths_are_the_compiled_kernels_constants():
    """The FEM's layout takes its half-bandwidths from flexarm.timestep.layout, whose kernels are
    compiled for them: they must be the mesh's own, per direction and coupled (v, w interleaved)."""
    from flexarm.fem import layout
    from flexarm.timestep.layout import DIRECTION_BAND, FIXED_BAND

    system = FemSystem(cases.get("case3"), 6)
    widest = lambda A: int(np.max(np.abs(np.subtract(*np.nonzero(A)))))
    for name, A in system.mesh.matrices.items():
        assert widest(A.toarray()) == DIRECTION_BAND == layout.DIRECTION_BAND, name
    matrices = system.operators(np.array([3.0]))[:].dense()      # rotating: C and K couple v and w
    assert max(widest(A[0]) for A in matrices) == FIXED_BAND == layout.HALF_BAND


@pytest.mark.parametrize("n_elements, grading", [(3, 1.0), (8, 2.0)])
def test_a_coupled_band_is_the_kronecker_product_of_form_and_pattern(n_elements, grading):
    """layout.coupled against the dense Kronecker product: entry (2i + d, 2j + e) = A[i, j] P[d, e],
    the clamped root's unknowns removed, in band storage B[j, k] = S[j + k - u, j]."""
    from flexarm.fem import layout
    from flexarm.timestep.layout import dense_from_band

    mesh = Mesh(PAPER_ARM.L, n_elements, grading)
    pattern = np.array([[0.3, -2.5], [1e-3, 7.0]])
    for name, A in mesh.matrices.items():
        S = np.kron(A.toarray(), pattern)[layout.CLAMPED:, layout.CLAMPED:]
        B = layout.coupled(A, pattern, mesh.n)
        assert B.shape == (mesh.n, 2 * layout.HALF_BAND + 1)
        np.testing.assert_array_equal(dense_from_band(B[None], layout.HALF_BAND)[0], S, err_msg=name)
