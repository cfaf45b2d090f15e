"""The arm of your own in the geometrically exact model (docs/theory.md section 9; flexarm.multibody):
hub radius, tip body, Kelvin-Voigt and viscous damping, the stretch, against the closed forms of
tests/closed_forms.py and the frequencies of section 9.3's continuum equations."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import least_squares

from flexarm import multibody
from flexarm.arm import PAPER_ARM, RunSpec
from flexarm.arm.cases import Case
from flexarm.arm.motion import segments

import closed_forms as cf
from conftest import elastica_tip, resting

exudyn = pytest.importorskip("exudyn")

#: Every property of section 9 away from its default.
ALL = dict(hub_radius=0.5, tip_mass=0.5, tip_inertia=0.05, structural_damping=1e-3, viscous_damping=2.0,
           extensible=True)


def _fit(t, y, guesses, decay=False):
    """The frequencies (rad/s) of the sum of an offset and one (decaying, with ``decay``) sinusoid
    per guess that best fits y(t) (least squares); with ``decay`` also their damping ratios."""
    k = len(guesses)

    def residual(p):
        out = p[0] - y
        for i in range(k):
            a, b, sigma, w = p[1 + 4 * i: 5 + 4 * i]
            out = out + np.exp(np.minimum(-sigma * t, 50.0)) * (a * np.cos(w * t) + b * np.sin(w * t))   # no overflow on a trial step
        return out
    p0 = [y[-1]]
    for i, g in enumerate(guesses):
        p0 += [y[0] - y[-1] if i == 0 else 0.0, 0.0, 0.0, g]
    fixed = np.zeros(len(p0), bool) if decay else np.isin(np.arange(len(p0)), np.arange(3, len(p0), 4))
    free = lambda q: np.where(fixed, 0.0, q)
    x = least_squares(lambda q: residual(free(q)), p0, x_scale="jac", xtol=1e-14, ftol=1e-14).x
    sigma, w = free(x)[3::4], x[4::4]
    omega = np.hypot(sigma, w)
    return (omega, sigma / omega) if decay else w


def _eigenvalues(model, damped=False):
    """Exudyn's eigenvalues of the linearized model (rad/s), the bending ones: (k,) frequencies,
    each twice (the two planes), or, ``damped``, complex, by modulus (each pair twice)."""
    if not damped:
        hz = exudyn.solver.ComputeODE2Eigenvalues(model.mbs, exudyn.SimulationSettings(), convert2Frequencies=True)[0]
        w = 2 * math.pi * np.sort(hz)
        return w[w > 1.0]
    lam = np.asarray(exudyn.solver.ComputeODE2Eigenvalues(model.mbs, exudyn.SimulationSettings(),
                                                          computeComplexEigenvalues=True, useAbsoluteValues=False)[0])
    lam = lam[np.abs(lam) > 1.0]
    return lam[np.argsort(np.abs(lam), kind="stable")]


def test_the_exact_model_carries_every_property():
    """Its record lists all six (a RunSpec of a case with every one is accepted), and with all of
    them at their defaults the model holds nothing beyond the paper's arm: no generic bodies,
    no frame forces (the default path is the one the numbers were measured on)."""
    case = resting(replace(PAPER_ARM, m=0.0, **ALL), PAPER_ARM.L)
    RunSpec(case, "exudyn", dt=1e-3)
    kinds = lambda model: [model.mbs.GetObject(i)["objectType"] for i in range(model.mbs.systemData.NumberOfObjects())]
    plain = multibody.build(resting(PAPER_ARM, 1.0), 4, "mass")
    assert plain.frame is None and plain.hub == 0.0 and "GenericODE2" not in kinds(plain)
    full = multibody.build(case, 4, "mass")
    assert full.frame is not None and kinds(full).count("GenericODE2") == 2     # the tip body, the frame forces


def test_the_hub_radius_puts_the_root_and_the_mass_on_the_arms_axis():
    """Built in an inclined, turned pose (alpha = 0.3, theta = 0.4), the root node sits at r_h e_x,
    the tip at (r_h + L) e_x and the moving mass on the material point at r_h + s, to round-off."""
    hub, s0 = 0.7, 1.2
    arm = replace(PAPER_ARM, hub_radius=hub)
    case = Case("posed", arm, segments([(1.0, {"s": ("rate", 0.0)})], (s0, 0.3, 0.4)), 1.0)
    model = multibody.build(case, 4, "mass")
    e_x = multibody.axes(np.array(0.3), np.array(0.4))[0]
    for s in (0.0, s0, arm.L):
        assert np.allclose(model.position(s), (hub + s) * e_x, rtol=0, atol=1e-14)
    mass = [i for i in range(model.mbs.systemData.NumberOfNodes()) if model.mbs.GetNode(i)["nodeType"] == "Point"]
    position = model.mbs.GetNodeOutput(mass[0], exudyn.OutputVariableType.Position)
    assert np.allclose(position, (hub + s0) * e_x, rtol=0, atol=1e-14)


@pytest.mark.parametrize("beam_weight", [True, False])
def test_the_static_sag_with_a_tip_mass(beam_weight):
    """The static start of a bare arm with a 1 kg tip mass: the elastica under the tip body's
    weight (and the arm's) to 1e-7 of the sag (measured 1.0e-8 and 5e-10); the linear closed form
    of theory 9.6 lies above it by the foreshortening, 0 < it < 1e-3 (measured 2.1e-4 with the
    arm's weight, 2.3e-5 with the tip's alone: the weightless arm keeps the tip body's weight)."""
    arm = replace(PAPER_ARM, m=0.0, tip_mass=1.0)
    r = multibody.solve(resting(arm, 0.0, t_end=2e-3, start="static", beam_weight=beam_weight), n_elements=16,
                        dt=1e-3)
    q = arm.rho_A * arm.g if beam_weight else 0.0
    drop, _ = elastica_tip(arm.tip_mass * arm.g, q, arm.EI_y, arm.L)
    linear = cf.static_tip_sag(arm.EI_y, arm.rho_A, arm.L, arm.g, arm.tip_mass, beam_weight)
    assert abs(-r.tip_w[0] / drop - 1) < 1e-7 and abs(r.tip_v[0]) < 1e-12
    assert 0.0 < linear / drop - 1 < 1e-3


@pytest.mark.parametrize("Mt, Jt", [(0.5, 0.1), (2.0, 0.5)])
def test_the_tip_body_frequencies_are_the_closed_forms(Mt, Jt):
    """Exudyn's linearized eigenvalues of the resting arm with a tip body: the roots of theory
    9.6's frequency equation, each twice (two planes), within twice the error measured at 16
    elements (the cubic cable's h^4: 7.1e-8, 1.8e-6, 9.4e-6 at M_t = 0.5, J_t = 0.1; 2.1e-8, 4.9e-7,
    6.2e-6 at M_t = 2, J_t = 0.5). Without the rotary inertia the closed form's frequencies are 1.2 %
    to 56 % higher: the body's rotation counts."""
    arm = replace(PAPER_ARM, m=0.0, g=0.0, tip_mass=Mt, tip_inertia=Jt)
    exact = cf.tip_body_frequencies(3, arm.EI_y, arm.rho_A, arm.L, Mt, Jt)
    measured = {0.5: [7.1e-8, 1.8e-6, 9.4e-6], 2.0: [2.1e-8, 4.9e-7, 6.2e-6]}[Mt]
    w = _eigenvalues(multibody.build(resting(arm, 0.0), 16, "mass"))[:6]
    assert np.all(np.abs(w / np.repeat(exact, 2) - 1) < 2 * np.repeat(measured, 2)), w / np.repeat(exact, 2) - 1
    point = cf.tip_body_frequencies(3, arm.EI_y, arm.rho_A, arm.L, Mt, 0.0)
    assert np.all(point / exact - 1 > 1e-2)


def test_a_released_tip_body_vibrates_at_the_closed_forms_frequency():
    """A bare arm with a tip body (M_t = 0.5 kg, J_t = 0.1 kg m^2) released straight under a light
    weight (g = 0.1) from rest: its tip's free vibration, fitted with the two lowest modes, has
    the closed form's lowest frequency to 1e-5 (measured -1.5e-6 at 8 elements, dt = 2.5e-4 s);
    the same body without its rotary inertia vibrates 1.2 % faster."""
    arm = replace(PAPER_ARM, m=0.0, g=0.1, tip_mass=0.5, tip_inertia=0.1)
    exact = cf.tip_body_frequencies(2, arm.EI_y, arm.rho_A, arm.L, arm.tip_mass, arm.tip_inertia)
    r = multibody.solve(resting(arm, 0.0, t_end=1.0), n_elements=8, dt=2.5e-4)
    got = _fit(r.t, r.tip_w, exact)[0]
    assert abs(got / exact[0] - 1) < 1e-5, got / exact[0] - 1


@pytest.mark.parametrize("tau, c", [(1e-3, 0.0), (0.0, 2.0), (1e-3, 2.0)])
def test_the_damping_ratios_are_the_closed_forms(tau, c):
    """The complex eigenvalues of the resting bare arm (8 elements): per bending mode, zeta_k = tau
    omega_k / 2 + c / (2 rho A omega_k) at the model's own omega_k = |l_k| to 1e-8 (measured
    <= 1.4e-10: the cable's damping is tau EI and tau EA, the drag c times the cable's own mass
    distribution, so the damping stays proportional on the mesh), and omega_k the cantilever's
    within twice its mesh error (2.1e-6, 8.0e-5 for the first two)."""
    arm = replace(PAPER_ARM, m=0.0, g=0.0, structural_damping=tau, viscous_damping=c)
    lam = _eigenvalues(multibody.build(resting(arm, 0.0), 8, "mass"), damped=True)[:8]
    omega, zeta = np.abs(lam), -lam.real / np.abs(lam)
    assert np.all(np.abs(zeta / cf.modal_damping_ratio(omega, tau, c, arm.rho_A) - 1) < 1e-8)
    exact = np.repeat(cf.tip_body_frequencies(2, arm.EI_y, arm.rho_A, arm.L), 4)
    assert np.all(np.abs(omega / exact - 1) < 2 * np.repeat([2.1e-6, 8.0e-5], 4))


@pytest.mark.parametrize("tau, c", [(1e-3, 0.0), (0.0, 2.0)])
def test_a_damped_release_decays_at_the_closed_forms_ratio(tau, c):
    """The bare arm released straight under a light weight (g = 0.1), damped: the fitted decay of
    its tip's first mode (two decaying modes fitted) is theory 9.6's zeta_1 (0.0131 for tau = 1 ms,
    0.0122 for c = 2 N s/m^2) to 2e-4 of it (measured 4.0e-5 and -1.5e-5 at 8 elements, dt = 5e-4
    s: the time step's and the fit's), its frequency the cantilever's to 5e-5 (measured -1.3e-5)."""
    arm = replace(PAPER_ARM, m=0.0, g=0.1, structural_damping=tau, viscous_damping=c)
    omega = cf.tip_body_frequencies(2, arm.EI_y, arm.rho_A, arm.L)
    want = cf.modal_damping_ratio(omega[0], tau, c, arm.rho_A)
    r = multibody.solve(resting(arm, 0.0, t_end=1.0), n_elements=8, dt=5e-4)
    got, zeta = _fit(r.t, r.tip_w, omega, decay=True)
    assert abs(zeta[0] / want - 1) < 2e-4 and abs(got[0] / omega[0] - 1) < 5e-5, (zeta[0] / want - 1, got[0] / omega[0] - 1)


def _dense(triplets, n):
    out = np.zeros((n, n))
    np.add.at(out, (triplets[:, 0].astype(int), triplets[:, 1].astype(int)), triplets[:, 2])
    return out


def test_the_frame_forces_vanish_on_the_arm_turning_rigidly_with_its_frame():
    """The drag's and the Kelvin-Voigt share's matrices (multibody.frame) at a turned pose: on the
    straight arm turning rigidly with the frame (r = (r_h + x) e_x, dr/dt = omega x r) they give no
    force (to 1e-12 of c times the rate); a rate along the arm none either; a uniform rate across
    it the drag c L per unit rate, all of it across."""
    c, hub = 2.0, 0.5
    arm = replace(PAPER_ARM, m=0.0, hub_radius=hub, viscous_damping=c, structural_damping=1e-3)
    frame = multibody.build(resting(arm, 0.0), 4, "mass").frame
    e_x, e_y = multibody.axes(np.array(0.3), np.array(0.4))[:2]
    omega = np.array([0.7, -1.1, 0.4])
    f = frame.matrices(e_x, omega)
    n = frame.size
    D, K = _dense(frame.D, n), _dense(frame.K, n)
    x = hub + np.arange(5) * arm.L / 4                                                  # the nodes
    q = np.concatenate([np.concatenate([xk * e_x, e_x]) for xk in x])                   # total coordinates
    q_t = np.concatenate([np.concatenate([np.cross(omega, xk * e_x), np.cross(omega, e_x)]) for xk in x])
    scale = c * np.abs(q_t).max()
    assert np.abs(D @ q_t + K @ q).max() < 1e-12 * scale
    assert np.allclose(K @ frame.reference + f, 0.0, rtol=0, atol=1e-12 * scale)        # f = -K q_ref
    along = np.tile(np.concatenate([e_x, np.zeros(3)]), 5)
    across = np.tile(np.concatenate([e_y, np.zeros(3)]), 5)
    assert np.abs(D @ along).max() < 1e-12 * c
    force = (D @ across).reshape(5, 2, 3)[:, 0].sum(0)                                  # on the nodes' positions
    assert np.allclose(force, c * arm.L * e_y, rtol=1e-12, atol=0)


def _steady_turn(monkeypatch=None, tau=0.0, omega_off=False, correction=True):
    """A bare arm elevated at theta = pi/4 turning steadily at alpha' = 2 rad/s (a 1 s ramp) under
    its weight, with a strong drag (c = 81 N s/m^2: every mode decays as exp(-13 t)): the tip's
    (v, w) at t = 2.5 s, when only the steady deflection is left (4 elements, dt = 2 ms).
    ``omega_off``: the drag taken relative to the ground instead of the turning frame;
    ``correction=False``: the cable's Kelvin-Voigt damping without the frame's share taken back."""
    from flexarm.multibody import frame, model
    if omega_off:
        turn = frame.FrameForces.turn
        monkeypatch.setattr(frame.FrameForces, "turn", lambda self, e_x, omega: turn(self, e_x, 0 * omega))
    if not correction:
        forces = model.FrameForces
        monkeypatch.setattr(model, "FrameForces", lambda mbs, nodes, h, ref, c, bending:
                            forces(mbs, nodes, h, ref, c, 0.0))
    arm = replace(PAPER_ARM, m=0.0, structural_damping=tau, viscous_damping=81.0)
    motion = segments([(10.0, {"alpha": ("rate", 2.0)})], (0.0, 0.0, math.pi / 4)).ramped(1.0)
    r = multibody.solve(Case("turning", arm, motion, 2.5), n_elements=4, dt=2e-3)
    return r.tip_v[-1], r.tip_w[-1]


def test_the_drag_acts_on_the_motion_relative_to_the_turning_frame(monkeypatch):
    """A steady turn leaves the arm still in the turning frame: the drag, on the rate relative to
    it, leaves no deflection across the plane of the weight (tip v within 5e-5 of w; measured
    7.4e-6, the transient's rest). The same drag on the absolute rate deflects it by more than
    the weight does."""
    v, w = _steady_turn()
    assert abs(v) < 5e-5 * abs(w), v / w
    v_abs, w_abs = _steady_turn(monkeypatch, omega_off=True)
    assert abs(v_abs) > abs(w), v_abs / w


def test_kelvin_voigt_damps_only_the_strain_rate_relative_to_the_turning_frame(monkeypatch):
    """In a steady turn the material's strain does not change: Kelvin-Voigt (tau = 10 ms) must
    leave the steady deflection as it is, within 5e-5 of w (measured -1.6e-5 in v, 2e-9 in w:
    second-order terms). The cable alone damps its curvature vector's rate in global components,
    which the spin about the arm's own axis (omega_x = -alpha' sin(theta) = -1.41 rad/s) turns:
    without the frame's share taken back, v moves by tau |omega_x| = 1.4e-2 of w."""
    v0, w0 = _steady_turn()
    v, w = _steady_turn(tau=0.01)
    assert abs(v - v0) < 5e-5 * abs(w0) and abs(w - w0) < 5e-5 * abs(w0), ((v - v0) / w0, (w - w0) / w0)
    v_raw, _ = _steady_turn(monkeypatch, tau=0.01, correction=False)
    assert abs((v_raw - v0) / w0) > 1e-2


#: A spinning arm with a hub radius and a tip body (docs/theory.md 9.3 solved by shooting).
HUB = dict(hub_radius=1.0, tip_mass=0.5, tip_inertia=0.05)


def _continuum(arm, spin, plane):
    """The lowest frequency (rad/s) of theory 9.3's equations for the bare arm spinning at ``spin``
    (rad/s, theta = 0): 9.4's Galerkin frequency on 16 Legendre functions refined by shooting."""
    from test_derivation_arm import LegendreBasis, section9_blocks, shooting_frequency
    P = dict(rhoA=arm.rho_A, EIy=arm.EI_y, EIz=arm.EI_z, EA=arm.EA, m=0.0, g=0.0, L=arm.L, rh=arm.hub_radius,
             Mt=arm.tip_mass, Jt=arm.tip_inertia, tau=0.0, c=0.0)
    k = dict(s=0.5, ds=0.0, dds=0.0, alpha=0.0, dalpha=spin, ddalpha=0.0, theta=0.0, dtheta=0.0, ddtheta=0.0)
    b = section9_blocks(LegendreBasis(16, arm.L, 2), LegendreBasis(2, arm.L, 1), P, k)
    f = "q" if plane == "flapwise" else "p"
    ritz = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(b[(f, f, 2)], b[(f, f, 0)])).real))[0]
    return shooting_frequency(P, spin, plane, ritz)


def test_a_spinning_arm_with_a_hub_and_a_tip_body_vibrates_at_the_continuums_frequencies():
    """The bare arm with a 1 m hub radius and a tip body spun up to 8 rad/s about Z (a 2 s ramp),
    then turning steadily under a light weight (g = 0.1): each plane's free vibration, fitted, is
    the lowest frequency of theory 9.3's equations (the hub's and the tip's centrifugal tension,
    the propeller moment) to 6e-5 (measured -2.7e-5 in v, 8.3e-6 in w at 8 elements, dt = 5e-4 s).
    Without the hub radius the continuum's frequencies are 4.3 % (v) and 3.9 % (w) lower."""
    spin = 8.0
    arm = replace(PAPER_ARM, m=0.0, g=0.1, **HUB)
    case = Case("spin", arm, segments([(10.0, {"alpha": ("rate", spin)})]).ramped(2.0), 6.0)
    r = multibody.solve(case, n_elements=8, dt=5e-4)
    free = r.t >= 2.0
    for plane, y in (("chordwise", r.tip_v), ("flapwise", r.tip_w)):
        want = _continuum(arm, spin, plane)
        got = _fit(r.t[free], y[free], [want])[0]
        assert abs(got / want - 1) < 6e-5, (plane, got / want - 1)
        assert want / _continuum(replace(arm, hub_radius=0.0), spin, plane) - 1 > 0.03


def test_the_stretch_is_the_cables_own():
    """The ANCF cable always stretches with the arm's EA (the inextensible arm's strain, about 1e-7
    on the paper's arm, moves its tip by less): ``extensible`` changes nothing in the exact model."""
    case = replace(resting(PAPER_ARM, 1.0, t_end=0.05), name="x")
    stretched = replace(case, arm=replace(PAPER_ARM, extensible=True))
    a, b = (multibody.solve(c, n_elements=4, dt=5e-3) for c in (case, stretched))
    assert np.array_equal(a.tip_w, b.tip_w) and np.array_equal(a.mass_w, b.mass_w)
