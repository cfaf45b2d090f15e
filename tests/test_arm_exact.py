"""The linear model beyond first order against the geometrically exact one with the arm's own
properties (docs/theory.md 9.5, 9.9): on the weightless case 5 (static start, its first 6 s), the
FEM at order 3 with a hub radius or a tip mass, and at order 2 with both dampings (order 3 refuses
Kelvin-Voigt), meets Exudyn's cable as closely as on the paper's arm (1.0e-5), and order 1 stays
10-200 times farther: the terms beyond first order carry the new properties right."""

from dataclasses import replace

import pytest

from flexarm import fem, multibody
from flexarm.arm import cases
from flexarm.compare.measures import errors

pytest.importorskip("exudyn")

CASE = replace(cases.get("case5", start="static", beam_weight=False), t_end=6.0)
#: The exact model at 16 cables and the FEM at 32 elements on one grid of dt = 2.5e-4 s.
EXACT, LINEAR = dict(n_elements=16, dt=2.5e-4), dict(n_elements=32, dt=2.5e-4)
#: (arm, order, measured tip gap at that order, at order 1); the bound is twice the measured gap,
#: and order 1 at least 10 times the bound's gap (measured ratios 54, 196 and 19).
VARIANTS = [
    (dict(hub_radius=0.5), 3, 1.91e-5, 1.03e-3),
    (dict(tip_mass=0.5), 3, 7.57e-6, 1.48e-3),
    (dict(structural_damping=1e-3, viscous_damping=2.0), 2, 1.36e-5, 2.63e-4),
]


@pytest.mark.parametrize("arm, order, measured, first", VARIANTS, ids=["hub_radius", "tip_mass", "damping"])
def test_beyond_first_order_the_linear_model_meets_the_exact_one_with_each_property(arm, order, measured, first):
    case = CASE.with_arm(**arm)
    exact = multibody.solve(case, **EXACT)
    gap = errors(fem.solve(case, order=order, **LINEAR), exact)["tip"]
    gap_1 = errors(fem.solve(case, order=1, **LINEAR), exact)["tip"]
    assert gap <= 2 * measured, (gap, measured)
    assert gap_1 >= 10 * gap and gap_1 == pytest.approx(first, rel=0.25), (gap_1, first)
