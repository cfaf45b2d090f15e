"""The FEM's axial stretch (docs/theory.md 9.1-9.4, 9.6, 9.7; flexarm.fem.axial): extensible = true.

(a) The combined operators are section 9.4's Galerkin matrices on the FEM's own bases (the Hermite
    functions and the quadratic Lagrange ones), every block with every property on:
    test_derivation_arm's numpy transcription of 9.4, its quadratures split at the nodes (so
    exact); a slip in one of the stretch's terms is caught.
(b) Published values: Hamza-Cherif and Houmat's chordwise frequencies of a spinning cantilever
    with the stretch (tests/data/arm_references.toml), converging with the mesh; the bar's axial
    frequencies.
(c) Runs: the paper's steel arm barely stretches; central difference's limit includes the axial
    modes; the inextensible path is untouched.
"""

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import test_derivation_arm as T
from flexarm.arm import Arm
from flexarm.arm.cases import Case
from flexarm.arm.motion import Kinematics, segments
from flexarm.fem import FemSystem, axial, points

REFERENCES = tomllib.loads((Path(__file__).parent / "data" / "arm_references.toml").read_text())
HC = REFERENCES["hamza_cherif_houmat_2004"]


# ---------------------------------------------------------------------------------------------
# (a) the combined operators are section 9.4's matrices on the FEM's bases
# ---------------------------------------------------------------------------------------------
class HermiteBasis:
    """The FEM's bending functions of one direction, the clamped root's two removed (n_dir - 2)."""

    def __init__(self, mesh):
        self.mesh, self.n = mesh, mesh.n_dir - 2

    def evaluate(self, x):
        x = np.atleast_1d(np.asarray(x, float))
        cells = points.elements_at(self.mesh, x)
        out = []
        for local in points.shape(self.mesh, x, cells):
            full = np.zeros((len(x), self.mesh.n_dir))
            np.add.at(full, (np.arange(len(x))[:, None], 2 * cells[:, None] + np.arange(4)), local)
            out.append(full[:, 2:])
        return tuple(out)


class LagrangeBasis:
    """The stretch's functions (:class:`~flexarm.fem.axial.Stretch`), the root's removed."""

    def __init__(self, stretch):
        self.stretch = stretch
        self.free = np.flatnonzero(stretch.axial >= 0)
        self.n = len(self.free)

    def evaluate(self, x):
        st = self.stretch
        x = np.atleast_1d(np.asarray(x, float))
        cells = points.elements_at(st.mesh, x)
        out = []
        for local in axial.shape(st.element, st.mesh, x, cells):
            full = np.zeros((len(x), st.basis.N))
            np.add.at(full, (np.arange(len(x))[:, None], st.basis.element_dofs[:, cells].T), local)
            out.append(full[:, self.free])
        return tuple(out)


def _composite(nodes):
    """Gauss-Legendre on [a, b] split at the mesh's nodes: exact for the piecewise polynomials."""
    def gauss(a, b, n=16):
        cuts = np.unique(np.concatenate([[a, b], nodes[(nodes > a) & (nodes < b)]]))
        parts = [_one(lo, hi, n) for lo, hi in zip(cuts[:-1], cuts[1:])]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    return gauss


def _one(a, b, n):
    t, w = np.polynomial.legendre.leggauss(n)
    return (a + b) / 2 + (b - a) / 2 * t, (b - a) / 2 * w


def _arm(P, extensible=True):
    E = P["EIz"]
    A = P["EA"] / E
    return Arm(E=E, rho=P["rhoA"] / A, A=A, I_y=P["EIy"] / E, I_z=1.0, L=P["L"], m=P["m"], g=P["g"],
               hub_radius=P["rh"], tip_mass=P["Mt"], tip_inertia=P["Jt"], structural_damping=P["tau"],
               viscous_damping=P["c"], extensible=extensible)


def fem_blocks(P, k, n_elements=3, moving="mass", beam_weight=True, drive=True):
    """The FEM's combined operators at state k as section 9.4's blocks (keys as derivation_arm's),
    and the two bases."""
    case = Case("blocks", _arm(P), segments([(1.0, {})], (k["s"], 0.0, 0.0)), 1.0, beam_weight=beam_weight)
    system = FemSystem(case, n_elements, moving=moving, axial_inertia=not drive)
    st = system.stretch
    kin = Kinematics(**{n: np.array([k[n]]) for n in ("s", "ds", "dds", "alpha", "dalpha", "ddalpha", "theta",
                                                      "dtheta", "ddtheta")})
    ops = system.coefficients(kin)
    dofs = np.arange(2, system.mesh.n_dir)
    chi = LagrangeBasis(st)
    index = {"p": st._index("v", dofs), "q": st._index("w", dofs), "a": st.axial[chi.free]}
    M, C, K = (A[0] for A in ops.dense())
    out = {}
    for r in "pqa":
        out[(r, None, None)] = ops.F[0][index[r]]
        for c in "pqa":
            for order, A in ((2, M), (1, C), (0, K)):
                out[(r, c, order)] = A[np.ix_(index[r], index[c])]
    return out, HermiteBasis(system.mesh), chi, system.mesh.nodes


def _stretch_keys(keys):
    return [key for key in keys if "a" in key]


@pytest.mark.parametrize("seed", T.SEEDS)
@pytest.mark.parametrize("moving,beam_weight,drive", T.VARIANTS, ids=str)
def test_the_combined_operators_are_section9(seed, moving, beam_weight, drive, monkeypatch):
    """Every block of the combined operators (the stretch's rows and columns, the bending's placed
    among them) and every forcing, with all four properties on, random values, for every variant:
    the FEM's operators equal 9.4's on the FEM's bases (relative 1e-10 of each block's largest
    entry; measured <= 1.8e-14)."""
    P = T.random_params(seed)
    P["Jt"] = min(P["Jt"], P["Mt"] * P["L"] ** 2)
    k = T.random_state(seed, P["L"])
    mine, phi, chi, nodes = fem_blocks(P, k, moving=moving, beam_weight=beam_weight, drive=drive)
    monkeypatch.setattr(T, "_gauss", _composite(nodes))
    want = T.section9_blocks(phi, chi, P, k, moving, beam_weight, drive)
    errors = T.block_errors(want, mine)
    bad = {key: e for key, e in errors.items() if not e <= 1e-10}
    assert not bad, f"blocks disagreeing with section 9.4: {bad}"


@pytest.mark.parametrize("slip", ["tilt_u_on_v", "u_on_w", "tip_v_on_u"])
def test_the_comparison_with_section9_detects_a_slip(slip, monkeypatch):
    """One of the stretch's terms with its sign flipped (the tip body's tilt in the stretch's
    equation, the Coriolis force of w on the stretch, the tip's Coriolis force of the stretch on v)
    leaves 9.4's matrices."""
    P = T.random_params(2)
    P["Jt"] = min(P["Jt"], P["Mt"] * P["L"] ** 2)
    k = T.random_state(2, P["L"])
    terms = axial.axial_terms

    def slipped(*args, **kw):
        t = terms(*args, **kw)
        flipped = tuple((op, name, -c if name == slip else c) for op, name, c in t.distributed)
        return replace(t, distributed=flipped)

    monkeypatch.setattr(axial, "axial_terms", slipped)
    mine, phi, chi, nodes = fem_blocks(P, k)
    monkeypatch.setattr(T, "_gauss", _composite(nodes))
    want = T.section9_blocks(phi, chi, P, k)
    assert max(T.block_errors(want, mine, keys=_stretch_keys(want)).values()) > 1e-3


# ---------------------------------------------------------------------------------------------
# (b) published values and the bar's frequencies
# ---------------------------------------------------------------------------------------------
def spinning(mu, slenderness=HC["slenderness"], extensible=True):
    """Hamza-Cherif and Houmat's cantilever: rho A = EI = L = 1 (so frequencies and speeds are
    their non-dimensional ones), EA = slenderness^2, spinning at mu about the vertical axis through
    its root (alpha' = mu from t = 0, theta = 0), no gravity, no mass."""
    arm = Arm(E=slenderness**2, rho=1.0, A=1.0, I_y=slenderness**-2, I_z=slenderness**-2, L=1.0, m=0.0, g=0.0,
              extensible=extensible)
    return Case("spinning", arm, segments([(1.0, {"alpha": ("rate", mu)})], (0.5, 0.0, 0.0)), 1.0)


def chordwise(mu, n_elements=32, extensible=True):
    """The lowest frozen-time frequency of the spinning cantilever: its first chordwise (in the
    plane of rotation) mode, below the first flapwise one at every speed of the table."""
    return float(FemSystem(spinning(mu, extensible=extensible), n_elements).frequencies(0.5)[0])


#: Relative tolerance against Table 2 at 32 elements, by speed; measured: |error| <= 1.9e-5 for
#: mu <= 10 (the table's 5 digits), +1.2e-4 at mu = 50 (the mesh's error there, +4.7e-4 of the
#: converged value, minus the table's -3.6e-4 from it).
HC_RTOL = lambda mu: 5e-5 if mu <= 10 else 5e-4


@pytest.mark.parametrize("i", range(len(HC["mu"])), ids=lambda i: f"mu={HC['mu'][i]}")
def test_the_published_chordwise_frequencies(i):
    """The first chordwise frequency of a spinning cantilever, slenderness 70, with the stretch's
    Coriolis coupling: Hamza-Cherif and Houmat's Table 2 through FemSystem.frequencies (32
    elements). The inextensible FEM misses it by more than 1.5 % from mu = 10 (measured +1.6 % at
    mu = 10, +42 % at mu = 50): the comparison can fail."""
    mu, want = HC["mu"][i], HC["chordwise"][i]
    got = chordwise(mu)
    assert abs(got / want - 1) < HC_RTOL(mu), (got, want)
    if mu >= 10:
        assert chordwise(mu, extensible=False) / want - 1 > 0.015


#: The chordwise frequency at mu = 50 converged: 256 elements give 7.3335913, 128 elements
#: 1.3e-5 more (the error falls like h^4: below 1e-6 here).
CONVERGED_MU50 = 7.3335913


def test_the_chordwise_frequency_converges_like_h4():
    """At mu = 50 (the table's hardest speed: a root strain of 0.26) the error against the converged
    value falls by more than 10 from 16 to 32 elements (measured 12.0; h^4 is 16) and more than 5
    from 8 to 16 (measured 7.6, before the asymptote), from above."""
    errors = [chordwise(50.0, n) - CONVERGED_MU50 for n in (8, 16, 32)]
    assert all(e > 0 for e in errors), errors
    assert errors[0] / errors[1] > 5 and errors[1] / errors[2] > 10, errors


def test_linear_elements_for_the_stretch_are_a_choice_too():
    """P1 elements for u give the same frequency to the mesh's error (at mu = 10 and 16 elements,
    within 3e-5 of P2's; measured 1.3e-5) and one unknown fewer per element."""
    case = spinning(10.0)
    two = FemSystem(case, 16)
    one = FemSystem(case, 16)
    one.stretch = axial.Stretch(one.mesh, "P1")
    one.n_dof = one.stretch.n
    f1, f2 = one.frequencies(0.5)[0], two.frequencies(0.5)[0]
    assert abs(f1 / f2 - 1) < 3e-5
    assert one.n_dof == two.n_dof - 16


@pytest.mark.parametrize("k,rtol", [(1, 4e-8), (2, 3e-6)])
def test_the_first_axial_frequencies_of_the_bar(k, rtol):
    """The paper's steel arm at rest, weightless, no mass: among the FEM's frequencies at 32
    elements, the bar's (2k - 1) pi / (2 L) sqrt(E / rho) (4065.5 and 12197 rad/s; measured
    4.0e-9 and 3.3e-7, falling like h^4: 6.4e-8 and 5.2e-6 at 16 elements)."""
    from flexarm.arm import PAPER_ARM
    arm = replace(PAPER_ARM, m=0.0, g=0.0, extensible=True)
    case = Case("resting", arm, segments([(1.0, {"s": ("rate", 0.0)})], (1.0, 0.0, 0.0)), 1.0)
    f = FemSystem(case, 32).frequencies(0.5)
    want = (2 * k - 1) * math.pi / (2 * arm.L) * math.sqrt(arm.E / arm.rho)
    assert abs(f[np.argmin(np.abs(f - want))] / want - 1) < rtol


# ---------------------------------------------------------------------------------------------
# (c) runs
# ---------------------------------------------------------------------------------------------
def _extensible(case, **arm):
    return replace(case, arm=replace(case.arm, extensible=True, **arm))


def test_the_static_stretch_of_an_inclined_arm():
    """At rest at theta = pi/4 (start = 'static'), the stretch under the weights along the arm: the
    beam's, the mass's at s = 1 m (a node) and a tip body's, EA u(x) = -g S (rho A (L x - x^2 / 2)
    + m min(x, s) + M_t x). Quadratic elements hold it exactly at the nodes (relative 1e-9 of u(L);
    measured 6.4e-13); the bending's sag is the inextensible arm's (at rest nothing couples them)."""
    from flexarm.arm import PAPER_ARM
    arm = replace(PAPER_ARM, tip_mass=0.3)
    case = Case("inclined", arm, segments([(1.0, {"s": ("rate", 0.0)})], (1.0, 0.0, math.pi / 4)), 1.0,
                start="static")
    system = FemSystem(_extensible(case), 32)
    x = system.static_state()
    st = system.stretch
    X = system.mesh.nodes
    want = -arm.g * math.sin(math.pi / 4) * (arm.rho_A * (arm.L * X - X**2 / 2) + arm.m * np.minimum(X, 1.0)
                                             + arm.tip_mass * X) / arm.EA
    u = st.field(x[None])[0]
    assert u[0] == 0.0 and np.abs(u - want).max() < 1e-9 * abs(want[-1]), np.abs(u - want).max() / abs(want[-1])
    sag = FemSystem(replace(case, arm=replace(arm, tip_mass=0.0)), 32).static_state()
    x0 = FemSystem(_extensible(case, tip_mass=0.0), 32).static_state()
    assert np.allclose(x0[st.bending], sag, rtol=0, atol=1e-12 * np.abs(sag).max())


def test_the_steel_arm_barely_stretches():
    """Case 5's first second on the paper's steel arm (root strain of order 1e-7): the extensible
    tip deflection is the inextensible one to 1e-7 of its peak (measured 7.2e-9), and not the same
    numbers (the stretch is in the run)."""
    from flexarm import fem
    from flexarm.arm import cases
    case = replace(cases.get("case5"), t_end=1.0)
    a, b = fem.solve(case, dt=1e-3), fem.solve(_extensible(case), dt=1e-3)
    peak = np.max(np.hypot(a.tip_v, a.tip_w))
    change = np.max(np.hypot(a.tip_v - b.tip_v, a.tip_w - b.tip_w)) / peak
    assert 1e-11 < change < 1e-7, change


def test_the_kernels_agree_with_the_stretch():
    """The compiled and the direct (numpy, banded LU) kernels on the combined banded operators,
    through case 1's rate step (its velocity jump, E6), to round-off (measured 1.4e-13 of the peak)."""
    from flexarm import fem
    from flexarm.arm import cases
    case = _extensible(replace(cases.get("case1"), t_end=0.3))
    a = fem.solve(case, n_elements=8, dt=1e-3, kernel="compiled")
    b = fem.solve(case, n_elements=8, dt=1e-3, kernel="direct")
    peak = np.max(np.hypot(a.tip_v, a.tip_w))
    assert peak > 0
    assert np.max(np.hypot(a.tip_v - b.tip_v, a.tip_w - b.tip_w)) < 1e-10 * peak


def _bar_highest(arm, n_elements):
    """The highest frequency of the clamped-free bar on n_elements quadratic elements, from the
    element matrices written out (stiffness EA/(3h) [[7, 1, -8], [1, 7, -8], [-8, -8, 16]], mass
    rho A h/30 [[4, -1, 2], [-1, 4, 2], [2, 2, 16]], local order: the ends, then the middle)."""
    from scipy.linalg import eigh
    h, n = arm.L / n_elements, 2 * n_elements + 1
    k = arm.EA / (3 * h) * np.array([[7, 1, -8], [1, 7, -8], [-8, -8, 16]])
    m = arm.rho_A * h / 30 * np.array([[4, -1, 2], [-1, 4, 2], [2, 2, 16]])
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_elements):
        dofs = np.array([2 * e, 2 * e + 2, 2 * e + 1])
        K[np.ix_(dofs, dofs)] += k
        M[np.ix_(dofs, dofs)] += m
    return math.sqrt(eigh(K[1:, 1:], M[1:, 1:], eigvals_only=True)[-1])


def test_central_difference_sees_the_axial_modes():
    """On 2 elements the bending's highest frequency is 1628 rad/s and the stretch's 36483 rad/s:
    the extensible system's omega_max is the bar's (written out here, relative 1e-9; measured
    equal), so central difference at dt = 1 ms, stable without the stretch, is refused with it; at
    4e-5 s (below 0.9 x 2 / omega_max) it runs, the inextensible run's tip to 1e-9 of its peak
    (measured 9e-12)."""
    from flexarm import fem
    from flexarm.arm import cases
    from flexarm.arm.errors import ParameterError
    case = replace(cases.get("case5"), t_end=0.05)
    stretchy = _extensible(case)
    omega = FemSystem(stretchy, 2).highest_frequency(1e-3)
    assert abs(omega / _bar_highest(stretchy.arm, 2) - 1) < 1e-9
    assert FemSystem(case, 2).highest_frequency(1e-3) < 0.1 * omega
    fem.solve(case, n_elements=2, dt=1e-3, integrator="central-difference")
    with pytest.raises(ParameterError, match="dt"):
        fem.solve(stretchy, n_elements=2, dt=1e-3, integrator="central-difference")
    a = fem.solve(case, n_elements=2, dt=4e-5, integrator="central-difference")
    b = fem.solve(stretchy, n_elements=2, dt=4e-5, integrator="central-difference")
    peak = np.max(np.hypot(a.tip_v, a.tip_w))
    assert np.max(np.hypot(a.tip_v - b.tip_v, a.tip_w - b.tip_w)) < 1e-9 * peak


def test_the_inextensible_path_is_the_default_one():
    """extensible = false (the default): no stretch, the bending unknowns alone and the FEM's own
    formed operators, which the compiled kernels read by forms."""
    from flexarm.arm import cases
    from flexarm.fem.assembly import FormedOps
    case = cases.get("case5")
    system = FemSystem(case, 8)
    assert system.stretch is None and system.n_dof == system.mesh.n
    assert type(system.operators(np.array([0.5]))) is FormedOps
    stretchy = FemSystem(_extensible(case), 8)
    assert stretchy.n_dof == system.n_dof + 2 * 8 and stretchy.stretch.half_band == 10


def test_the_stretch_beyond_first_order_is_refused():
    """Order 2 and 3 foreshorten an inextensible arm (docs/theory.md 9.5): refused, naming the key."""
    from flexarm import fem
    from flexarm.arm import cases
    from flexarm.arm.errors import ParameterError
    with pytest.raises(ParameterError, match="extensible"):
        fem.solve(_extensible(cases.get("case5")), order=2)


def test_an_unknown_element_for_the_stretch_is_refused():
    """Stretch takes the Lagrange elements it has, else a ParameterError naming them."""
    from flexarm.arm.errors import ParameterError
    from flexarm.fem import Mesh
    with pytest.raises(ParameterError, match="P1, P2"):
        axial.Stretch(Mesh(1.0, 4), "P3")


def _eigenvalues(ops):
    """l of (l^2 M + l C + K) z = 0 at the first time of ops: (2n,)."""
    M, C, K = (A[0] for A in ops.dense())
    n = len(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return np.linalg.eigvals(A)


def test_kelvin_voigt_damps_the_stretch_like_the_bending():
    """The paper's steel arm at rest, weightless, tau = 1e-5 s: the damping is tau times the
    stiffness in the stretch (tau EA) as in the bending (tau EI), so every mode, the axial ones
    included, has zeta = tau omega / 2 (docs/theory.md 9.6; relative 1e-9 on the first two axial
    modes, measured 9e-13). Without tau EA the axial modes are not damped at all (zeta 1e-15)."""
    from flexarm.arm import PAPER_ARM
    tau = 1e-5
    arm = replace(PAPER_ARM, m=0.0, g=0.0, extensible=True, structural_damping=tau)
    case = Case("resting", arm, segments([(1.0, {"s": ("rate", 0.0)})], (1.0, 0.0, 0.0)), 1.0)
    lam = _eigenvalues(FemSystem(case, 16).operators(np.array([0.5])))
    first = math.pi / (2 * arm.L) * math.sqrt(arm.E / arm.rho)
    for k in (1, 2):
        l = lam[np.argmin(np.abs(np.abs(lam) - (2 * k - 1) * first))]
        zeta = -l.real / abs(l)
        assert abs(zeta / (tau * abs(l) / 2) - 1) < 1e-9, (k, zeta, tau * abs(l) / 2)
