"""The arm's own properties beyond first order (docs/theory.md 9.5): at order 2 Kelvin-Voigt damping
makes the fixed point the default and refuses the lag, which feeds on the time step's ringing of
the overdamped high modes after a rate step."""

from dataclasses import replace

import numpy as np
import pytest

import flexarm.arm.spec
import flexarm.arm.system
import flexarm.arm.terms
from flexarm import fem, modal
from flexarm.arm import RunSpec, cases
from flexarm.arm.errors import ParameterError
from flexarm.fem.system import FemSystem

#: Case 1 (a rate step at t = 0) for 1 s with tau = 1 ms: coarse, and enough to show the lag's growth.
DAMPED = replace(cases.get("case1").with_arm(structural_damping=1e-3), t_end=1.0)
COARSE = dict(n_elements=16, dt=1e-3)
#: Iterated, order 2 differs from order 1 by 6.9e-5 of the peak tip v on both solvers here, and
#: modal from the FEM by 6e-7 (measured): 2e-4 keeps a margin of 3.
ORDER_EFFECT = 2e-4


def test_the_fixed_point_is_the_default_at_order_2_with_structural_damping_and_the_lag_is_refused():
    for solver in ("modal", "fem"):
        assert RunSpec(DAMPED, solver, order=2).fixed_point is True
        assert RunSpec(cases.get("case1"), solver, order=2).fixed_point is False      # undamped: lagged
        with pytest.raises(ParameterError, match="fixed_point = False.*structural_damping"):
            RunSpec(DAMPED, solver, order=2, fixed_point=False)
    assert FemSystem(DAMPED, 16, order=2).fixed_point is True
    with pytest.raises(ParameterError, match="fixed_point"):
        FemSystem(DAMPED, 16, order=2, fixed_point=False)


def test_iterated_the_second_order_stays_near_the_first_on_both_solvers():
    peak = lambda r: np.max(np.abs(r.tip_v))
    first = peak(fem.solve(DAMPED, order=1, **COARSE))
    for second in (peak(fem.solve(DAMPED, order=2, **COARSE)),
                   peak(modal.solve(DAMPED, n_modes=8, dt=COARSE["dt"], order=2))):
        assert abs(second - first) <= ORDER_EFFECT * first


def test_lagged_the_second_order_runs_away_which_is_why_it_is_refused(monkeypatch):
    """The rule made to say nothing: the lagged run reaches 1.18 m in 1 s (measured) against
    0.107 m iterated."""
    for module in (flexarm.arm.terms, flexarm.arm.system, flexarm.arm.spec):
        monkeypatch.setattr(module, "default_fixed_point", lambda order, arm: False)
    with pytest.warns(UserWarning, match="small-deflection"):
        lagged = fem.solve(DAMPED, order=2, fixed_point=False, **COARSE)
    first = np.max(np.abs(fem.solve(DAMPED, order=1, **COARSE).tip_v))
    assert np.max(np.abs(lagged.tip_v)) > 5 * first
