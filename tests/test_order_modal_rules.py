"""The rules of the modal terms beyond first order (flexarm.modal.higher_order.Tables): C2's mass
part on [0, s], read from pieces of [0, L] tabulated once and the piece up to s, is the integral
on [0, s] to round-off; C3's beam part through the rule's integral of G's products."""

import numpy as np
import pytest

from flexarm.arm import cases
from flexarm.modal import higher_order
from flexarm.modal.basis import CantileverModes, gauss
from flexarm.modal.system import ModalSystem

from conftest import random_kinematics
from test_order_modal import Hermite

#: Bases: the runs' cantilever modes (8 and 16), and Hermite elements (breakpoints at 1/3 and 2/3
#: of L: the pieces cut there).
BASES = {"cantilever 8": lambda L: CantileverModes(8, L), "cantilever 16": lambda L: CantileverModes(16, L),
         "hermite": lambda L: Hermite(L, 3)}


def _quartic(d1, w, p, q):
    """sum over a rule of w (v'^2 + w'^2) phi' v' and ... phi' w', the integrand of C2's mass part
    (docs/theory.md 8.4) for z = [p; q]: d1 (nq, n) the slopes at the rule's points, w (nq,): (2, n)."""
    v1, w1 = d1 @ p, d1 @ q
    a = w * (v1**2 + w1**2)
    return np.stack([d1.T @ (a * v1), d1.T @ (a * w1)])


@pytest.mark.parametrize("which", list(BASES))
def test_the_mass_rule_is_the_integral_on_0_s(which, rng):
    """The tabulated pieces below s and the rule on the piece up to s (:func:`higher_order.mass_rule`)
    integrate C2's mass integrand on [0, s] as a Gauss rule of order 80 on [0, s] (cut at the
    basis's breakpoints) does: to 1e-13 of its largest entry, at random s, at the cuts (a piece
    ending at s is counted once), at 0 and at L (above L: as L). Measured: <= 7e-15 (16 modes)."""
    L = cases.get("case5").arm.L
    basis = BASES[which](L)
    tab = higher_order.tables(basis)
    assert np.all(np.diff(tab.cuts) <= L / higher_order.MASS_PIECES * (1 + 1e-12))
    assert all(np.min(np.abs(tab.cuts - b)) < 1e-12 for b in getattr(basis, "breakpoints", ()))
    s = np.concatenate([rng.uniform(0.0, L, 12), tab.cuts, [L * (1 + 1e-9)]])
    below, xs, ws = higher_order.mass_rule(tab, s)
    assert below.dtype.kind == "i" and np.all(below % tab.order == 0)
    assert np.all(xs >= 0.0) and np.all(xs <= L) and np.all(ws >= 0.0)
    for i, si in enumerate(s):
        p, q = rng.normal(size=(2, basis.n)) / (1 + np.arange(basis.n)) ** 2
        got = (_quartic(tab.dm[:, :below[i]].T, tab.wm[:below[i]], p, q)
               + _quartic(basis.evaluate(xs[i])[1], ws[i], p, q))
        top = min(si, L)
        ends = np.array([0.0, *[b for b in getattr(basis, "breakpoints", ()) if b < top], top])
        x, w = gauss(ends[:-1], ends[1:], 80)
        want = _quartic(basis.evaluate(x.ravel())[1], w.ravel(), p, q)
        assert np.max(np.abs(got - want)) <= 1e-13 * max(np.max(np.abs(want)), 1e-300), (which, si)


def test_the_mass_rule_takes_fewer_points_of_the_basis():
    """For the runs' 8 cantilever modes the piece up to s takes 13 points of the basis each time
    the mass has moved (one Gauss rule on [0, s] took 55), and the tabulated pieces hold 208."""
    tab = higher_order.tables(CantileverModes(8, cases.get("case5").arm.L))
    assert tab.order == 13 and tab.wm.shape == (208,) and tab.dm.shape == (8, 208)
    assert len(tab.w) == 55


@pytest.mark.parametrize("which", ["cantilever 8", "hermite"])
def test_c3s_beam_part_is_the_rules_double_sum(which, rng):
    """C3's beam part (docs/theory.md 8.4: rho A (int_0^L E G dx) z, E = sum_kl W_kl G_kl) through
    the rule's integral of the products of G's entries is the double sum over the rule's points,
    written out here in numpy: to 1e-12 of its largest entry. Measured: <= 2.2e-15."""
    case = cases.get("case5")
    system = ModalSystem(case, basis=BASES[which](case.arm.L), order=3)
    n = system.basis.n
    kin = random_kinematics(rng, rng.uniform(0.0, case.arm.L, 3))
    X, V, A = (rng.uniform(-0.02, 0.02, (3, 2 * n)) for _ in range(3))
    got = higher_order.forces(system, kin, X, V, A, ("C3",), ("beam",))
    tab = system.tables
    Wa2 = kin.dtheta**2 + kin.dalpha**2 * np.cos(kin.theta)**2
    for i in range(3):
        p, q, dp, dq, ap, aq = X[i, :n], X[i, n:], V[i, :n], V[i, n:], A[i, :n], A[i, n:]
        W = (np.outer(p, ap) + np.outer(q, aq) + np.outer(dp, dp) + np.outer(dq, dq)
             - 0.5 * Wa2[i] * (np.outer(p, p) + np.outer(q, q)))
        E = np.einsum("kl,ikl->i", W, tab.G)                                     # E at the rule's points
        M = np.einsum("i,i,ikl->kl", tab.w, E, tab.G)
        want = case.arm.rho_A * np.concatenate([M @ p, M @ q])
        assert np.max(np.abs(got[i] - want)) <= 1e-12 * np.max(np.abs(want))
