"""The order option (docs/theory.md section 8) as the run specification and the driver see it:
what is refused, and what order 1 leaves unchanged."""

from dataclasses import replace

import numpy as np
import pytest

import flexarm
from flexarm.arm import ParameterError, RunSpec, cases
from flexarm.arm.system import TERMS, terms_of
from flexarm.timestep import driver


@pytest.mark.parametrize("fields, named", [
    (dict(order=2, formulation="paper"), "order"),
    (dict(order=2, formulation="consistent-E4"), "order"),
    (dict(order=0), "order"), (dict(order=4), "order"), (dict(order=2.0), "order"), (dict(order=True), "order"),
    (dict(order=2, integrator="central-difference"), "integrator"),
    (dict(fixed_point=True), "fixed_point"),
    (dict(axial_inertia=1), "axial_inertia"), (dict(fixed_point="yes", order=2), "fixed_point"),
])
def test_the_spec_refuses_what_the_orders_do_not_define(fields, named):
    with pytest.raises(ParameterError) as e:
        RunSpec("case5", **fields)
    assert e.value.name == named


def test_the_third_order_needs_one_bending_stiffness_and_the_exact_model_has_no_order():
    case = cases.get("case5")
    case = replace(case, arm=replace(case.arm, I_y=2 * case.arm.I_z))
    RunSpec(case, "fem", order=2)
    with pytest.raises(ParameterError, match="I_y"):
        RunSpec(case, "fem", order=3)
    for name in ("order", "axial_inertia", "fixed_point"):
        with pytest.raises(ParameterError) as e:
            RunSpec("case5", "exudyn", **{name: 1 if name == "order" else False})
        assert e.value.name == name


def test_defaults_and_round_trip():
    """Order 1 without A by default, A with order >= 2 unless switched off; the spec survives
    its dict (the cache key and the CSV header)."""
    assert (RunSpec("case5").order, RunSpec("case5").axial_inertia, RunSpec("case5").fixed_point) == (1, False, False)
    assert RunSpec("case5", order=2).axial_inertia and not RunSpec("case5", order=2, axial_inertia=False).axial_inertia
    assert RunSpec("case5", axial_inertia=True).axial_inertia
    for spec in (RunSpec("case5", "fem", order=3, fixed_point=True), RunSpec("case3", axial_inertia=True)):
        assert RunSpec.from_dict(spec.to_dict()) == spec
    assert terms_of(1) == () and terms_of(2) == ("P", "Y") and terms_of(3) == TERMS


def test_a_lagged_system_runs_in_the_direct_kernel_only():
    class Lagged(driver.System):
        n_dof, lagged = 2, True
    assert driver.resolve("auto", Lagged()) == "direct"
    for kernel in ("compiled", "transition"):
        with pytest.raises(ParameterError, match="kernel"):
            driver.resolve(kernel, Lagged())


@pytest.mark.parametrize("solver", ["modal", "fem"])
def test_axial_inertia_changes_only_where_the_mass_accelerates(solver):
    """Term A is m s'' on [0, s]: case 5 accelerates the mass, so the runs differ; with the mass
    sliding at a constant rate (case 1 while s' = 0.25) they are the same to round-off."""
    res = dict(n_modes=4) if solver == "modal" else dict(n_elements=8)
    run = lambda name, **f: flexarm.run(RunSpec(cases.get(name, ramp=None), solver, dt=2e-3, **res, **f))
    a, b = run("case5"), run("case5", axial_inertia=True)
    assert np.max(np.abs(a.tip_w - b.tip_w)) > 1e-6 * np.max(np.abs(a.tip_w))
    short = replace(cases.get("case1"), t_end=2.0)
    a, b = (flexarm.run(RunSpec(short, solver, dt=2e-3, **res, axial_inertia=f)) for f in (False, True))
    assert np.max(np.abs(a.tip_w - b.tip_w)) <= 1e-12 * np.max(np.abs(a.tip_w))
