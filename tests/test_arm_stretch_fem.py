"""The FEM's axial stretch (docs/theory.md 9.1-9.4, 9.6, 9.7; flexarm.fem.axial): extensible = true.

(a) The combined operators are section 9.4's Galerkin matrices on the FEM's own bases (the Hermite
    functions and the quadratic Lagrange ones), every block involving the stretch, with every
    property on, and every block with the other properties off: test_derivation_arm's numpy
    transcription of 9.4, its quadratures split at the nodes (so exact).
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
def test_the_stretch_blocks_are_section9(seed, moving, beam_weight, drive, monkeypatch):
    """Every block of the stretch's rows and columns (and its forcing) with all four properties on,
    random values, for every variant: the FEM's operators equal 9.4's on the FEM's bases (relative
    1e-10 of each block's largest entry; measured <= 3e-14)."""
    P = T.random_params(seed)
    P["Jt"] = min(P["Jt"], P["Mt"] * P["L"] ** 2)
    k = T.random_state(seed, P["L"])
    mine, phi, chi, nodes = fem_blocks(P, k, moving=moving, beam_weight=beam_weight, drive=drive)
    monkeypatch.setattr(T, "_gauss", _composite(nodes))
    want = T.section9_blocks(phi, chi, P, k, moving, beam_weight, drive)
    errors = T.block_errors(want, mine, keys=_stretch_keys(want))
    bad = {key: e for key, e in errors.items() if not e <= 1e-10}
    assert not bad, f"blocks of the stretch disagreeing with section 9.4: {bad}"


@pytest.mark.parametrize("seed", T.SEEDS)
@pytest.mark.parametrize("moving,beam_weight,drive", T.VARIANTS, ids=str)
def test_with_the_other_properties_off_every_block_is_section9(seed, moving, beam_weight, drive, monkeypatch):
    """No hub radius, tip body or damping: every block of the combined operators, the bending's
    placed among the stretch's included, is 9.4's (relative 1e-10; measured <= 3e-14)."""
    P = T.random_params(seed, rh=0.0, Mt=0.0, Jt=0.0, tau=0.0, c=0.0)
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
