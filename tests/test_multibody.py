"""The geometrically exact model (Exudyn) against an elastica, cantilever frequencies, the
rotating-beam frequencies of the linear model, and the FEM on a short case."""

import math
import sys
from dataclasses import replace

import numpy as np
import pytest

import flexarm
from flexarm import fem, multibody
from flexarm.arm import PAPER_ARM, ParameterError, RunSpec, cases
from flexarm.arm.cases import Case
from flexarm.arm.motion import segments
from flexarm.compare.measures import errors
from flexarm.timestep import driver

from conftest import elastica_tip, resting

exudyn = pytest.importorskip("exudyn")


@pytest.mark.parametrize("beam_weight", [True, False])
def test_static_sag_is_the_elastica_and_above_the_linear_closed_form(beam_weight):
    """The static start, mass at the tip: the ANCF cable reproduces the elastica to 1e-7 of the
    sag (its extension, N/EA ~ 1e-7, moves the tip by less). The linear closed form of THEORY 7
    overestimates the sag by a term of the order of the slope squared: measured 2.1e-4 of it
    with the arm's weight (tip slope about 0.02), 2.3e-5 with the mass's alone."""
    a = PAPER_ARM
    case = resting(a, a.L, t_end=2e-3, start="static", beam_weight=beam_weight)
    r = multibody.solve(case, n_elements=16, dt=1e-3)
    q = a.rho_A * a.g if beam_weight else 0.0
    drop, _ = elastica_tip(a.m * a.g, q, a.EI_y, a.L)
    linear = a.m * a.g * a.L**3 / (3 * a.EI_y) + q * a.L**4 / (8 * a.EI_y)
    assert abs(-r.tip_w[0] / drop - 1) < 1e-7 and abs(r.tip_v[0]) < 1e-12
    assert 0.0 < linear / drop - 1 < 1e-3


def test_resting_frequencies_are_the_cantilever_closed_form():
    """Exudyn's linearized eigenvalues of the bare resting arm: each bending frequency twice (two
    planes), l_i^2 sqrt(EI/(rho A L^4)) within twice the error measured at 16 elements (1.3e-7,
    5.1e-6, 4.0e-5 for the first three: the cubic cable's h^4)."""
    arm = replace(PAPER_ARM, m=0.0, g=0.0)
    model = multibody.build(resting(arm, 0.0), 16, "mass")
    hz = np.sort(exudyn.solver.ComputeODE2Eigenvalues(model.mbs, exudyn.SimulationSettings(),
                                                      convert2Frequencies=True)[0])
    lam = np.array([1.8751040687, 4.6940911330, 7.8547574382])
    exact = lam**2 * math.sqrt(arm.EI_z / (arm.rho_A * arm.L**4)) / (2 * math.pi)
    bending = hz[hz > 0.1][:6]
    assert np.all(np.abs(bending / np.repeat(exact, 2) - 1) < 2 * np.repeat([1.3e-7, 5.1e-6, 4.0e-5], 2))


def _fitted_frequency(t, y, guess):
    """The frequency (rad/s) of the sinusoid plus offset that best fits y(t) (least squares)."""
    from scipy.optimize import least_squares
    model = lambda p: p[0] + p[1] * np.cos(p[3] * t) + p[2] * np.sin(p[3] * t) - y
    p0 = [y.mean(), y[0] - y.mean(), 0.0, guess]
    return least_squares(model, p0, x_scale="jac", xtol=1e-14, ftol=1e-14).x[3]


def test_spinning_arm_vibrates_at_the_linear_models_frozen_frequencies():
    """A bare horizontal arm spun up to 8 rad/s about Z (a 2 s ramp), then turning steadily; the
    ramp leaves a free vibration in the plane of turning (v), the release of a light weight (g =
    0.1, from straight) one across it (w). Each, fitted, is the consistent FEM's lowest frozen
    frequency of its plane (centrifugal stiffening, and the spin's softening of v) to twice the
    measured 1.5e-5 (v) and 1.3e-5 (w). At g = 1 the v fit moves by 1.1e-4: the sag-motion
    coupling the linear model leaves out (THEORY 8), hence the light weight here."""
    spin = 8.0
    arm = replace(PAPER_ARM, m=0.0, g=0.1)
    case = Case("spin", arm, segments([(10.0, {"alpha": ("rate", spin)})]).ramped(2.0), 6.0)
    r = multibody.solve(case, n_elements=16, dt=2.5e-4)
    v_mode, w_mode = fem.frequencies(case, 3.0, 32)[:2]       # theta = 0: the planes do not couple
    free = r.t >= 2.0
    assert abs(_fitted_frequency(r.t[free], r.tip_v[free], v_mode) / v_mode - 1) < 3e-5
    assert abs(_fitted_frequency(r.t[free], r.tip_w[free], w_mode) / w_mode - 1) < 2.6e-5


def test_case5_without_the_arms_weight_agrees_with_the_fem():
    """The weightless arm, static start: the linear model misses the exact one by 0.19 % (v) and
    0.08 % (w) of the peak tip deflection (THEORY 8.6 check 5, 'massonly', from an independent
    exact model; this adapter measures 0.195 % and 0.084 % at 16 ANCF elements, 32 Hermite and
    dt = 1.25e-4). A coarse, fast pair (8 and 16 elements, dt = 1e-3: 0.198 % and 0.086 %) is
    held to that gap within a quarter of it either way: the adapter cannot drift off the
    physics, nor the gap close, without failing."""
    case = cases.get("case5", start="static", beam_weight=False)
    exact = multibody.solve(case, n_elements=8, dt=1e-3)
    linear = fem.solve(case, n_elements=16, dt=1e-3)
    assert np.array_equal(exact.t, linear.t)
    e = errors(linear, exact)
    assert abs(e["v_rel"] / 0.19e-2 - 1) < 0.25 and abs(e["w_rel"] / 0.08e-2 - 1) < 0.25, e


def test_the_time_grid_is_the_linear_solvers_and_every_keeps_its_samples():
    case = cases.get("case3", ramp=0.5)
    case = replace(case, t_end=1.0)
    full = multibody.solve(case, n_elements=4, dt=5e-3)
    thin = multibody.solve(case, n_elements=4, dt=5e-3, every=7)
    t = driver.times(case.t_end, 5e-3, case.motion.breaks, [(a, b, 32) for a, b in case.motion.ramp_intervals])
    assert np.array_equal(full.t, t)
    keep = np.isin(full.t, thin.t)
    assert thin.t[-1] == case.t_end and np.array_equal(full.tip_w[keep], thin.tip_w)


def test_the_spec_refuses_what_the_exact_model_does_not_model():
    with pytest.raises(ParameterError, match="formulation.*consistent with solver exudyn"):
        RunSpec("case5", "exudyn", formulation="paper")
    with pytest.raises(ParameterError, match="integrator"):
        RunSpec("case5", "exudyn", integrator="newmark")
    with pytest.raises(ParameterError, match="n_elements.*1 to 128"):
        RunSpec("case5", "exudyn", n_elements=129)
    with pytest.raises(ParameterError, match="tolerance"):
        RunSpec("case5", "exudyn", tolerance=1.0)
    with pytest.raises(ParameterError, match="tolerance.*unset with solver fem"):
        RunSpec("case5", "fem", tolerance=1e-8)
    with pytest.raises(ParameterError, match="I_y = I_z"):
        multibody.solve(Case("x", replace(PAPER_ARM, I_y=2e-8), segments([(1.0, {})]), 1.0), dt=0.1)
    spec = RunSpec("case5", "exudyn")
    assert (spec.n_elements, spec.integrator, spec.rho_inf, spec.tolerance) == (16, "generalized-alpha", 0.9, 1e-10)
    assert RunSpec.from_dict(spec.to_dict()) == spec


def test_without_exudyn_the_solver_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "exudyn", None)
    with pytest.raises(ParameterError, match=r'pip install "flexarm\[exudyn\]"'):
        flexarm.run(RunSpec("case5", "exudyn", dt=0.1))


def test_scaled_cases_scale_the_gravity_and_the_turning_only():
    from flexarm.compare.exact import scaled
    base = cases.get("case3", ramp=0.5)
    case = scaled(base, gravity=2.0, motion=0.5)
    t = np.linspace(0.0, base.t_end, 401)
    a, b = base.motion.evaluate(t), case.motion.evaluate(t)
    assert case.arm.g == 2 * base.arm.g and case.arm.m == base.arm.m
    assert np.array_equal(a.s, b.s) and np.array_equal(a.dds, b.dds)
    for q in ("alpha", "dalpha", "ddalpha", "theta", "dtheta", "ddtheta"):
        assert np.allclose(getattr(b, q), 0.5 * getattr(a, q), rtol=1e-14, atol=1e-15), q
    assert cases.from_dict(cases.to_dict(case)) == case        # sweepable and cacheable


def test_the_gap_and_origin_tables_are_the_measures_of_their_runs():
    from flexarm.compare import exact
    from flexarm.compare.measures import errors as measure
    case = replace(cases.get("case5", start="static", beam_weight=False), t_end=1.0)
    settings, linear = dict(n_elements=4, dt=5e-3), {"modal": dict(n_modes=4, dt=5e-3)}
    df = exact.gaps([case], exact=settings, linear=linear, cache=False, workers=1)
    ref, lin = multibody.solve(case, dt=5e-3, n_elements=4), flexarm.modal.solve(case, n_modes=4, dt=5e-3)
    assert len(df) == 1 and df.v_rel.iloc[0] == measure(lin, ref)["v_rel"] and df.v_peak.iloc[0] == np.abs(ref.tip_v).max()
    o = exact.origin(case, gravities=(1.0, 2.0), motions=(1.0, 2.0), exact=settings, linear=linear["modal"],
                     cache=False, workers=1)
    assert list(zip(o.gravity, o.motion)) == [(1.0, 1.0), (2.0, 1.0), (1.0, 2.0)]
    g2 = measure(flexarm.modal.solve(exact.scaled(case, gravity=2.0), n_modes=4, dt=5e-3),
                 multibody.solve(exact.scaled(case, gravity=2.0), dt=5e-3, n_elements=4))
    assert o.v_abs.iloc[1] == g2["v_abs"]
    assert o.attrs["exponents"][("gravity", "v")] == pytest.approx(math.log2(o.v_abs.iloc[1] / o.v_abs.iloc[0]))


@pytest.mark.parametrize("name", ["case4b", "case4c"])
def test_a_straight_start_in_an_inclined_pose_starts_there(name):
    """Cases 4b and 4c start straight at theta = pi/8 and pi/4: the arm is built in that pose, at
    rest, and agrees with the FEM (the arm built along X, its slope clamped to the pose, was a
    constraint violation at t = 0 that Exudyn's first step could not solve)."""
    case = replace(cases.get(name, ramp=0.5), t_end=0.3)
    exact = multibody.solve(case, n_elements=4, dt=1e-3)
    linear = fem.solve(case, n_elements=8, dt=1e-3)
    assert np.array_equal(exact.t, linear.t) and abs(exact.tip_w[0]) < 1e-12 and abs(exact.tip_v[0]) < 1e-12
    assert errors(linear, exact)["tip"] < 1e-2


def test_a_run_too_long_for_memory_is_refused_before_its_grid_is_built(monkeypatch):
    """dt = 1e-9 on case 5 is 1.2e10 steps: refused as the linear solvers refuse it (naming dt),
    not a MemoryError from building the grid of times first."""
    from flexarm.multibody import solver

    def grid(*args):
        raise AssertionError("the grid was built before the cost was checked")
    monkeypatch.setattr(solver, "grid", grid)
    with pytest.raises(ParameterError, match="dt.*fits in memory"):
        multibody.solve("case5", dt=1e-9)


@pytest.mark.parametrize("every", [1, 60])
def test_a_failed_newton_iteration_says_when_whatever_is_kept(every):
    """A rate of 300 rad/s stepped in at t = 0.1 s: Exudyn's Newton iteration fails there, and the
    error says so, not the time of the last kept sample (0.06 s with every=60) nor of the last
    sample before the failing segment began."""
    from flexarm.arm import NonFiniteError
    case = Case("huge", PAPER_ARM, segments([(0.1, {}), (0.3, {"alpha": ("rate", 300.0)})]), 0.3)
    with pytest.raises(NonFiniteError) as failed:
        multibody.solve(case, n_elements=4, dt=1e-3, every=every)
    assert 0.1 <= failed.value.t < 0.3 and f"after t = {failed.value.t:.6g} s" in str(failed.value)


def test_ctrl_c_during_a_run_is_a_keyboard_interrupt():
    """Ctrl-C (a real SIGINT, mostly landing while Exudyn's C++ loop runs) stops the run as a
    KeyboardInterrupt, which the command line reports in one line with exit 130; Python raising
    it inside the pre-step function made it Exudyn's ModelError, a traceback and exit 1."""
    import os
    import signal
    import threading
    before = signal.signal(signal.SIGINT, signal.default_int_handler)   # as in a command line (a test
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))  # before may have left another)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            multibody.solve(replace(cases.get("case5"), t_end=12.0), n_elements=16, dt=2.5e-4)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, before)


def test_the_default_mesh_study_of_the_exact_model_stays_in_its_range(monkeypatch):
    """flexarm converge case5 --study mesh --solver exudyn (docs/multibody.md) refused its own
    default values ("--elements = 256 is invalid"): they are the fem's. The exact model's go to
    64 elements, its reference 128, its limit."""
    from flexarm.compare import studies
    asked = []

    def sweep(specs, **options):
        asked.extend(specs)
        raise RuntimeError("stop")
    monkeypatch.setattr(studies, "sweep", sweep)
    with pytest.raises(RuntimeError, match="stop"):
        studies.convergence(RunSpec("case5", "exudyn", dt=1e-3), "mesh")
    assert [s.n_elements for s in asked[:8]] == [2, 4, 8, 16, 32, 64, 128, 128]


def test_the_spec_refuses_an_arm_with_two_bending_stiffnesses():
    """I_y != I_z is refused when the RunSpec is built, like every other input the exact model
    does not model, not when the run starts (in a sweep, in a worker, after other runs)."""
    case = Case("x", replace(PAPER_ARM, I_y=2e-8), segments([(1.0, {})]), 1.0)
    with pytest.raises(ParameterError, match="I_y = I_z with solver exudyn"):
        RunSpec(case, "exudyn", dt=0.1)
    RunSpec(case, "fem", dt=0.1)


def test_a_large_deflection_is_no_warning_in_the_exact_model():
    """The small-deflection warning is the linear models': the exact model describes a tip sag
    of 59 % of L (200 kg at the tip) and says nothing of it; the dt warning stays."""
    import warnings
    case = resting(replace(PAPER_ARM, m=200.0), PAPER_ARM.L, t_end=0.01, start="static")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = multibody.solve(case, n_elements=8, dt=1e-3)
    assert -r.tip_w[0] > 0.5 * PAPER_ARM.L
