"""The paper's stability analysis (section 3.2) rebuilt from the scheme, and the guard on real runs."""

import numpy as np
import pytest

from flexarm import modal
from flexarm.arm import ParameterError
from flexarm.modal import stability


def test_critical_dt_of_the_paper_example():
    assert abs(stability.critical_dt() - 0.0283) < 5e-5          # paper Fig. 2
    assert stability.spectral_radius(0.0280) < 1.0 < stability.spectral_radius(0.0286)


def test_amplification_matrix_equals_the_printed_eq_44_but_for_its_last_row():
    dt, xi, xi1, wp2, wq2, w12, w22 = 0.01, 1.0, 1.0, 5000.0, 5000.0, 1.0, 1.0
    den = 4 + 4 * xi * dt + dt**2 * (xi**2 + xi1**2)
    printed = np.array([
        [8 + 4 * dt * xi - 4 * dt**2 * wp2 + 2 * dt**3 * (xi1 * w22 - xi * wp2), -4 + dt**2 * (xi**2 + xi1**2),
         -4 * dt * xi1 - 4 * dt**2 * w12 + 2 * dt**3 * (xi1 * wq2 - xi * w12), 4 * dt * xi1],
        [den, 0, 0, 0],
        [4 * dt * xi1 - 4 * dt**2 * w22 - 2 * dt**3 * (xi * w22 + xi1 * wp2), -4 * dt * xi1,
         8 + 4 * dt * xi - 4 * dt**2 * wq2 - 2 * dt**3 * (xi1 * w12 + xi * wq2), -4 + dt**2 * (xi**2 + xi1**2)],
        [0, 0, 0, den]]) / den
    built = stability.amplification_matrix(dt)
    assert np.allclose(built[:3], printed[:3], rtol=1e-12, atol=1e-15)
    # the printed last row is a typo: q_i of the new state is the q_i of the old, column 3
    assert np.array_equal(built[3], [0.0, 0.0, 1.0, 0.0]) and not np.allclose(built[3], printed[3])


def test_central_difference_refuses_an_unstable_dt_and_says_why():
    with pytest.raises(ParameterError) as e:
        modal.solve("case3", n_modes=6, dt=1e-3, integrator="central-difference")
    message = str(e.value)
    assert e.value.name == "dt" and "newmark" in message and "generalized-alpha" in message
    limit = float(message.split("<= ")[1].split(" s")[0])
    assert 5e-4 < limit < 1e-3                                    # 0.9 x 2/omega_6, omega_6 ~ 2228 rad/s
    modal.solve("case3", n_modes=6, dt=0.95 * limit, integrator="central-difference")   # accepted
    modal.solve("case3", n_modes=6, dt=1e-3, integrator="newmark")                      # no limit


def test_a_dt_past_the_true_limit_goes_non_finite_without_the_guard():
    """The guard is not decorative: past 2/omega_max the paper's scheme blows up."""
    from flexarm.arm import NonFiniteError, cases
    from flexarm.timestep import schemes
    from flexarm.timestep.driver import integrate
    from flexarm.modal.system import ModalSystem
    system = ModalSystem(cases.get("case3"), 6)
    with pytest.raises(NonFiniteError) as e:
        integrate(system, 10.0, 1e-3, *system.initial_state(), schemes.CentralDifference(), system.observe)
    assert 0.0 < e.value.t < 5.0 and f"t = {e.value.t:.6g} s" in str(e.value) and "unstable" in str(e.value)


def _true_limit(ops, n, h_guess):
    """The largest dt for which one central-difference step of the frozen system ``ops`` grows
    no faster than the physics, exp(max Re l dt) (the frozen rotating arm may grow slowly)."""
    from scipy.optimize import brentq
    from flexarm.timestep import frozen
    from flexarm.timestep.driver import transition_matrices
    from flexarm.timestep.schemes import CentralDifference
    growth = max(float(np.max(frozen.eigenvalues(ops).real)), 0.0)
    excess = lambda h: (np.max(np.abs(np.linalg.eigvals(transition_matrices(CentralDifference(), ops, h, n)[0, :-1, :-1])))
                        - np.exp(growth * h) - 1e-6)
    hs = np.linspace(0.5 * h_guess, 1.5 * h_guess, 201)
    i = int(np.argmax([excess(h) > 0 for h in hs]))
    return brentq(excess, hs[i - 1], hs[i], xtol=1e-12 * h_guess)


@pytest.mark.parametrize("solver, n", [("modal", 5), ("fem", 2), ("fem", 3)])
@pytest.mark.parametrize("t", [0.0, 2.5, 4.9])
def test_the_guards_limit_is_the_steps_true_limit(solver, n, t):
    """The guard's 2/omega_max (symmetric pencil) against the frozen step's spectral radius, case 3:
    measured equal to 1e-6 but at fem 2 elements, t = 4.9 (0.8 % above the true limit), so the
    guard's margin of 0.9 never admits an unstable step; bound: 1 % (measured 0.8 %, margin 1.25x)."""
    from flexarm.arm import cases
    from flexarm.fem.system import FemSystem
    from flexarm.modal.system import ModalSystem
    from flexarm.timestep.frozen import STABILITY_MARGIN, highest_frequency
    case = cases.get("case3")
    system = ModalSystem(case, n) if solver == "modal" else FemSystem(case, n)
    ops = system.operators([t])
    pencil = 2.0 / highest_frequency(ops)[0]
    true = _true_limit(ops, system.n_dof, pencil)
    assert abs(pencil / true - 1) < 1e-2 and STABILITY_MARGIN * pencil < true
