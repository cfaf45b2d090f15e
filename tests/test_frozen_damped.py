"""Frozen-time modes with damping (docs/theory.md 9.6, :func:`flexarm.timestep.frozen.modes`):
natural frequencies, damping ratios and damped frequencies against closed forms of one and two
degrees of freedom and the modal damping ratios of tests/closed_forms.py on proportionally
damped operators built here (independent of the solvers); central difference's limit with
damping, from the spectral radius of the scheme's own step; the API of modal and fem."""

import dataclasses

import numpy as np
import pytest

import closed_forms as cf
from flexarm import fem, modal
from flexarm.arm import ParameterError, RunSpec, cases, solvers
from flexarm.cli import main
from flexarm.fem.system import FemSystem
from flexarm.modal.system import ModalSystem
from flexarm.timestep import frozen
from flexarm.timestep.driver import transition_matrices
from flexarm.timestep.operators import DenseOps
from flexarm.timestep.schemes import CentralDifference


def dense_ops(M, C, K):
    """One time's operators of the n x n matrices M, C, K (no forcing)."""
    M, C, K = (np.atleast_2d(np.asarray(A, float))[None] for A in (M, C, K))
    return DenseOps(M, C, K, np.zeros((1, M.shape[-1])))


def oscillator(omega, zeta):
    """x'' + 2 zeta omega x' + omega^2 x = 0 as operators (m = 1)."""
    return dense_ops(1.0, 2.0 * zeta * omega, omega**2)


def spectral_radius(ops, h):
    """The largest |eigenvalue| of one central-difference step of ``ops`` (the forcing's
    constant row and column left out)."""
    d = 2 * ops.n
    T = transition_matrices(CentralDifference(), ops, h, ops.n)[0, :d, :d]
    return float(np.max(np.abs(np.linalg.eigvals(T))))


# one and two degrees of freedom: closed forms

@pytest.mark.parametrize("zeta", [0.0, 0.02, 0.5, 0.99])
def test_an_underdamped_oscillator_gives_its_omega_zeta_and_omega_d(zeta):
    """omega = 7, zeta, omega_d = omega sqrt(1 - zeta^2) to 1e-13 relative (measured <= 2.6e-16)."""
    m = frozen.modes(oscillator(7.0, zeta))
    assert m.omega.shape == m.zeta.shape == m.omega_d.shape == (1, 1)
    assert m.omega[0, 0] == pytest.approx(7.0, rel=1e-13)
    assert m.zeta[0, 0] == pytest.approx(zeta, rel=1e-13, abs=1e-15)
    assert m.omega_d[0, 0] == pytest.approx(7.0 * np.sqrt(1 - zeta**2), rel=1e-13)


@pytest.mark.parametrize("zeta", [1.5, 4.0, 100.0])
def test_an_overdamped_oscillator_is_one_mode_of_its_two_real_roots(zeta):
    """Two real roots, one mode: omega = sqrt(l1 l2) = 7, zeta = -(l1 + l2) / (2 omega), omega_d = 0
    (relative 1e-11; measured <= 7.7e-13 at zeta = 100, where the slow root -omega/(2 zeta) loses
    digits against the fast one)."""
    m = frozen.modes(oscillator(7.0, zeta))
    assert m.omega.shape == (1, 1) and m.omega_d[0, 0] == 0.0
    assert m.omega[0, 0] == pytest.approx(7.0, rel=1e-11)
    assert m.zeta[0, 0] == pytest.approx(zeta, rel=1e-11)
    assert frozen.frequencies(oscillator(7.0, zeta))[0, 0] == 0.0      # the damped frequency: none


def test_a_divergent_mode_reports_its_rate_and_no_oscillation():
    """x'' + 0.6 x' - 49 x = 0 (a negative stiffness): roots -0.3 -+ sqrt(49.09), one mode with
    omega = sqrt(|l1 l2|) = 7, zeta = -(l1 + l2) / (2 omega) = 0.3 / 7, omega_d = 0 (relative 1e-13;
    measured 2.1e-15 on zeta)."""
    m = frozen.modes(dense_ops(1.0, 0.6, -49.0))
    assert m.omega[0, 0] == pytest.approx(7.0, rel=1e-13)
    assert m.zeta[0, 0] == pytest.approx(0.3 / 7.0, rel=1e-13)
    assert m.omega_d[0, 0] == 0.0


def test_a_critically_damped_oscillator_has_zeta_one():
    """The double root -omega may split by round-off into a pair or two real roots: either way
    omega = 7 and zeta = 1 to 1e-7, the square root of round-off (measured: two real roots, exact)."""
    m = frozen.modes(oscillator(7.0, 1.0))
    assert m.omega[0, 0] == pytest.approx(7.0, rel=1e-7)
    assert m.zeta[0, 0] == pytest.approx(1.0, rel=1e-7)
    assert m.omega_d[0, 0] < 1e-6 * 7.0


def test_a_gyroscopic_undamped_pair_splits_and_stays_undamped():
    """M = I, K = diag(k1, k2), C = [[0, g], [-g, 0]]: l^4 + (k1 + k2 + g^2) l^2 + k1 k2 = 0, so
    omega^2 = (b -+ sqrt(b^2 - 4 k1 k2)) / 2 with b = k1 + k2 + g^2; zeta = 0 and omega_d = omega
    (relative 1e-12; measured 3e-16, zeta <= 2e-16)."""
    k1, k2, g = 4.0, 9.0, 1.5
    b = k1 + k2 + g**2
    want = np.sqrt([(b - np.sqrt(b**2 - 4 * k1 * k2)) / 2, (b + np.sqrt(b**2 - 4 * k1 * k2)) / 2])
    m = frozen.modes(dense_ops(np.eye(2), [[0.0, g], [-g, 0.0]], np.diag([k1, k2])))
    assert np.allclose(m.omega[0], want, rtol=1e-12, atol=0)
    assert np.allclose(m.omega_d[0], want, rtol=1e-12, atol=0)
    assert np.max(np.abs(m.zeta[0])) < 1e-12
    assert want[0] < 2.0 and want[1] > 3.0                    # the gyroscopic coupling split them


def rayleigh_pair(zeta1, zeta2, omega1=1.0, omega2=3.0):
    """Two degrees of freedom, M and K not diagonal (a rotation of the modes), damped
    C = a M + b K so that the modes at omega1, omega2 have zeta1, zeta2 (a/(2 omega) + b omega/2)."""
    a, b = np.linalg.solve([[1 / (2 * omega1), omega1 / 2], [1 / (2 * omega2), omega2 / 2]], [zeta1, zeta2])
    R = np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]])
    S = R @ np.diag([1.0, 2.0])                            # shapes neither orthogonal nor normalized
    Sinv = np.linalg.inv(S)
    M = Sinv.T @ Sinv
    K = Sinv.T @ np.diag([omega1**2, omega2**2]) @ Sinv
    return dense_ops(M, a * M + b * K, K)


def test_interleaved_real_roots_are_told_apart_by_their_shapes():
    """Both modes overdamped, omega 1 and 3 with zeta 3 and 1.5: the roots' magnitudes 0.17 (1),
    1.15 (2), 5.83 (1), 7.85 (2) interleave, so neither neighbours nor the outermost pair up; each
    fast root's shape gives its mode (relative 1e-12; measured 1.3e-15)."""
    ops = rayleigh_pair(3.0, 1.5)
    lam = np.sort(np.abs(frozen.eigenvalues(ops)[0].real))
    assert np.allclose(lam, [3 - np.sqrt(8), 4.5 - np.sqrt(4.5**2 - 9), 3 + np.sqrt(8), 4.5 + np.sqrt(4.5**2 - 9)])
    m = frozen.modes(ops)
    assert np.allclose(m.omega[0], [1.0, 3.0], rtol=1e-12, atol=0)
    assert np.allclose(m.zeta[0], [3.0, 1.5], rtol=1e-12, atol=0)
    assert np.array_equal(m.omega_d[0], [0.0, 0.0])


#: Kelvin-Voigt damping of the bare arm at rest: zeta_k = tau omega_k / 2 on every mode, most of
#: them overdamped, whose slow roots crowd near -1/tau (and come twice, one per bending plane).
#: Measured: within 1.6e-8 (FEM 16 elements, tau = 5 ms; 9.2e-10 at 1 ms) and 3.6e-11 (modal 20
#: modes) of tau omega / 2, the round-off of the first-order form's eigenvalues at the highest modes;
#: 5e-8 keeps a margin of 3. The highest omega is the undamped pencil's to 6e-16 (bound 1e-12).
KV_RTOL, KV_TOP_RTOL = 5e-8, 1e-12


@pytest.mark.parametrize("tau", [1e-3, 5e-3])
def test_kelvin_voigt_damping_with_many_overdamped_modes_keeps_every_mode(tau):
    """Each mode is read off its fast root, not paired by shapes that the crowded slow roots mix:
    no spurious mode near 1/tau with zeta = 1, and the highest frequency is the undamped pencil's."""
    rest = cases.Case("rest", dataclasses.replace(cases.PAPER_ARM, m=0.0, structural_damping=tau),
                      cases.Motion(s=cases.Profile.constant(0.0)), 1.0)
    for found, system in ((fem.modes(rest, 0.0, n_elements=16), FemSystem(rest, 16)),
                          (modal.modes(rest, 0.0, n_modes=20), ModalSystem(rest, 20))):
        assert np.max(np.abs(found.zeta - tau * found.omega / 2) / (tau * found.omega / 2)) <= KV_RTOL
        assert np.sum(found.zeta > 1.0) > len(found.zeta) // 2          # most modes overdamped
        undamped = frozen.highest_frequency(system.operators([0.0]))[0]
        assert found.omega.max() == pytest.approx(undamped, rel=KV_TOP_RTOL)


def test_an_overdamped_and_an_underdamped_mode_together():
    """zeta 2 at omega 1 (two real roots) and 0.3 at omega 3 (a pair), ascending in omega
    (relative 1e-12; measured 9e-16)."""
    m = frozen.modes(rayleigh_pair(2.0, 0.3))
    assert np.allclose(m.omega[0], [1.0, 3.0], rtol=1e-12, atol=0)
    assert np.allclose(m.zeta[0], [2.0, 0.3], rtol=1e-12, atol=0)
    assert m.omega_d[0, 0] == 0.0 and m.omega_d[0, 1] == pytest.approx(3.0 * np.sqrt(1 - 0.09), rel=1e-12)


def test_modes_at_several_times_and_frequencies_are_their_damped_frequencies():
    """Modes of a batch are (nt, n) and per time the same as alone; :func:`frozen.frequencies`
    is the sorted damped frequencies (relative 1e-12, eigenvalues with and without eigenvectors;
    measured 4e-16)."""
    one, two = rayleigh_pair(2.0, 0.3), rayleigh_pair(0.05, 0.01)
    both = DenseOps(*(np.concatenate([a, b]) for a, b in zip(one.dense(), two.dense())), np.zeros((2, 2)))
    m = frozen.modes(both)
    assert m.omega.shape == (2, 2)
    for t, alone in enumerate((one, two)):
        assert np.allclose(np.array(m)[:, t], np.array(frozen.modes(alone))[:, 0], rtol=1e-12, atol=1e-15)
    assert np.allclose(frozen.frequencies(both), np.sort(m.omega_d, axis=-1), rtol=1e-12, atol=0)


# the modal damping ratios of the bare arm, on operators built here

def proportional_arm(n=6, tau=0.0, c=0.0, seed=3):
    """The paper's arm at rest as n cantilever modes in a basis that mixes them: M = rho A L T^T T,
    K = T^T diag(rho A L omega_k^2) T (omega_k of tests/closed_forms.py), C = tau K + (c / rho A) M:
    Kelvin-Voigt is tau times the bending stiffness, viscous damping c / (rho A) times the mass.
    Returns (ops, omega_k, rho A)."""
    arm = cases.get("case5").arm
    omega = cf.tip_body_frequencies(n, arm.E * arm.I_y, arm.rho_A, arm.L)
    T = np.eye(n) + 0.3 * np.random.default_rng(seed).standard_normal((n, n))
    M = arm.rho_A * arm.L * T.T @ T
    K = T.T @ np.diag(arm.rho_A * arm.L * omega**2) @ T
    return dense_ops(M, tau * K + c / arm.rho_A * M, K), omega, arm.rho_A


@pytest.mark.parametrize("tau, c", [(1e-4, 0.0), (0.0, 4.0), (2e-5, 1.0),
                                    (2e-3, 0.0), (0.0, 400.0), (2e-3, 300.0)],
                         ids=["kelvin-voigt", "viscous", "both", "kv-overdamps-high", "viscous-overdamps-low",
                              "both-overdamp"])
def test_modal_damping_ratios_of_a_proportionally_damped_arm(tau, c):
    """zeta_k = tau omega_k / 2 + c / (2 rho A omega_k) and omega_k the undamped frequencies, the
    damped ones omega_k sqrt(1 - zeta_k^2), with modes overdamped at the top (Kelvin-Voigt), at the
    bottom (viscous) or both, 0 to 3 modes of real roots (relative 1e-10; measured <= 1.5e-12 on
    zeta, 2.6e-15 on omega, the first-order form's round-off)."""
    ops, omega, rho_A = proportional_arm(tau=tau, c=c)
    m = frozen.modes(ops)
    zeta = cf.modal_damping_ratio(omega, tau, c, rho_A)
    assert np.allclose(m.omega[0], omega, rtol=1e-10, atol=0)
    assert np.allclose(m.zeta[0], zeta, rtol=1e-10, atol=0)
    assert np.allclose(m.omega_d[0], cf.damped_frequency(omega, zeta), rtol=1e-10, atol=1e-12 * omega.max())
    assert np.array_equal(m.omega_d[0] == 0, zeta > 1)                 # the overdamped ones, and only they
    if tau == 2e-3:
        assert zeta[-1] > 1                                             # Kelvin-Voigt overdamps the top
    if c >= 300.0:
        assert zeta[0] > 1                                              # viscous damping the bottom


# central difference's limit with damping

@pytest.mark.parametrize("zeta", [0.0, 0.01, 0.5, 1.0, 3.0])
def test_damping_does_not_shrink_central_differences_limit(zeta):
    """The scheme takes C x' centred ((x_{n+1} - x_{n-1}) / 2h): its one-degree-of-freedom limit is
    2/omega at every zeta. Spectral radius <= 1 at 0.999 x 2/omega and > 1 + 1e-4 at 1.001 x 2/omega
    (the escaping root is about -(1 + 2 eps / zeta): measured 1 + 6.7e-4 at zeta = 3, 1.094
    undamped, which is exactly 1 below the limit)."""
    omega = 40.0
    ops = oscillator(omega, zeta)
    assert spectral_radius(ops, 0.999 * 2 / omega) <= 1.0 + 1e-12
    assert spectral_radius(ops, 1.001 * 2 / omega) > 1.0 + 1e-4


def _lagged_velocity_radius(omega, zeta, h):
    """The spectral radius of the variant that takes the velocity a half step behind,
    x_{n+1} - 2 x_n + x_{n-1} + h 2 zeta omega (x_n - x_{n-1}) + h^2 omega^2 x_n = 0."""
    c, k = 2 * zeta * omega * h, (omega * h) ** 2
    return float(np.max(np.abs(np.roots([1.0, k - 2.0 + c, 1.0 - c]))))


@pytest.mark.parametrize("zeta", [0.1, 0.5, 2.0])
def test_the_textbook_damped_limit_is_the_lagged_velocitys(zeta):
    """(2/omega)(sqrt(1 + zeta^2) - zeta) is the limit of the variant explicit in C (stable at
    0.999 of it, unstable at 1.001), not of flexarm's scheme (stable there): docs/theory.md 9.6."""
    omega = 40.0
    textbook = 2 / omega * (np.sqrt(1 + zeta**2) - zeta)
    assert _lagged_velocity_radius(omega, zeta, 0.999 * textbook) <= 1.0
    assert _lagged_velocity_radius(omega, zeta, 1.001 * textbook) > 1.0
    assert spectral_radius(oscillator(omega, zeta), 1.001 * textbook) < 1.0


@pytest.mark.parametrize("tau, c", [(0.0, 0.0), (2e-3, 300.0)], ids=["undamped", "damped"])
def test_the_guards_omega_max_is_the_damped_arms_limit(tau, c):
    """The pencil's omega_max (:func:`frozen.highest_frequency`, damping left out) gives the limit
    of the damped many-mode arm too, its top modes overdamped: radius <= 1 at 0.999 x 2/omega_max,
    > 1 + 1e-4 at 1.001 x (measured 1 + 8.9e-4 damped, zeta = 2.2 at the top; 1.094 undamped)."""
    ops, omega, _ = proportional_arm(tau=tau, c=c)
    omega_max = frozen.highest_frequency(ops)[0]
    assert omega_max == pytest.approx(omega[-1], rel=1e-10)
    assert spectral_radius(ops, 0.999 * 2 / omega_max) <= 1.0 + 1e-12
    assert spectral_radius(ops, 1.001 * 2 / omega_max) > 1.0 + 1e-4


def test_the_paper_examples_limit_is_two_over_omega_at_any_damping():
    """The paper's single-DOF pair (modal.stability, C = c I + the skew c1) with c from 0.01 to
    1e4 (zeta = c / (2 sqrt(kp)) from 7e-5 to 71): critical dt = 2/sqrt(kp) to 1e-9 (measured 1e-12;
    the circulatory k1, k2 set to 0, which shift it)."""
    from flexarm.modal import stability
    for c in (0.01, 1.0, 100.0, 1e4):
        assert stability.critical_dt(c=c, k1=0.0, k2=0.0) == pytest.approx(2 / np.sqrt(5000.0), rel=1e-9)


# the paper's cases and the API

def test_the_paper_cases_modes_are_undamped_and_frequencies_unchanged_at_rest():
    """case5 at t = 0 (the mass at rest on the arm): zeta = 0 and omega = omega_d = frequencies
    (relative 1e-12, absolute zeta 1e-9; measured 0 and 3e-17), for both solvers."""
    for m, f in ((modal.modes("case5", 0.0, n_modes=4), modal.frequencies("case5", 0.0, n_modes=4)),
                 (fem.modes("case5", 0.0, n_elements=4), fem.frequencies("case5", 0.0, n_elements=4))):
        assert m.omega.shape == f.shape
        assert np.allclose(m.omega, f, rtol=1e-12, atol=0) and np.allclose(m.omega_d, f, rtol=1e-12, atol=0)
        assert np.max(np.abs(m.zeta)) < 1e-9


def test_a_moving_mass_makes_natural_and_damped_frequencies_differ():
    """Why ``frequencies`` stays ``|Im l|``: at case3's t = 2 s (s' = 0.25 m/s, a point that
    benchmarks/check_numbers.py records) the frozen C is not skew and ``|l|`` is 1.07e-7 above
    ``|Im l|`` (measured), beyond the numbers' 1e-8; the frozen zeta is the drive's, below 1e-3."""
    spec = RunSpec("case3", "modal", n_modes=6)
    system = solvers.get("modal").load("system")(spec)
    assert system.kinematics([2.0]).ds[0] != 0.0
    m, f = system.modes(2.0), system.frequencies(2.0)
    assert np.allclose(np.sort(m.omega_d), f, rtol=1e-12, atol=0)
    gap = np.max(np.abs(m.omega - f) / f)
    assert 1e-8 < gap < 1e-6
    assert 0 < np.max(np.abs(m.zeta)) < 1e-3


def test_modes_refuse_a_time_outside_the_run():
    with pytest.raises(ParameterError, match="t_end"):
        modal.modes("case1", 11.0)
    with pytest.raises(ParameterError, match="t_end"):
        fem.modes("case1", -1.0, n_elements=2)


def test_the_stability_command_says_damping_leaves_the_limit(tmp_path, capsys, monkeypatch):
    """A damped arm's `flexarm stability CASE`: the limit of the same arm undamped, and a line
    with the highest mode's zeta saying why it does not shrink it. (The modal record is widened
    here to carry the damping whether or not its matrices do yet.)"""
    monkeypatch.setattr(solvers, "_registry", dict(solvers._registry))
    modal_record = solvers.get("modal")
    wider = dataclasses.replace(modal_record, arm_properties=tuple(
        dict.fromkeys(modal_record.arm_properties + ("structural_damping", "viscous_damping"))))
    solvers._registry["modal"] = wider
    out = {}
    for name, arm in (("plain", ""), ("damped", "structural_damping = 1e-4\nviscous_damping = 0.5\n")):
        path = tmp_path / f"{name}.toml"
        path.write_text(f"[arm]\n{arm}[[segment]]\nuntil = 1.0\n")
        assert main(["stability", str(path), "--modes", "3"]) == 0
        out[name] = capsys.readouterr().out
    first = lambda text: text.splitlines()[0].split(": ", 1)[1]
    assert first(out["plain"]) == first(out["damped"])
    assert "zeta" not in out["plain"]
    assert "damping ratio" in out["damped"] and "zeta = " in out["damped"] and "does not shrink" in out["damped"]
