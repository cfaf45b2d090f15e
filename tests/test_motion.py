"""Prescribed motions: exact integrals, one-sided values, ramps, and the cases as the paper defines them."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from flexarm.arm import PAPER_ARM, ParameterError, cases
from flexarm.arm.motion import Profile, segments

PI = math.pi


def test_positions_are_exact_integrals_of_the_rates():
    m = segments([(1.0, {"s": ("accel", 0.3)}), (2.5, {"s": ("rate", -0.1)}), (4.0, {"s": ("accel", 0.2)})],
                 initial=(0.4, 0.0, 0.0))
    rate = lambda t: m.s.evaluate(np.array([t]))[1][0]
    for t in (0.7, 1.0, 2.2, 3.9):
        exact = 0.4 + sum(quad(rate, a, min(b, t))[0] for a, b in ((0, 1), (1, 2.5), (2.5, 4)) if a < t)
        assert abs(m.s.evaluate(np.array([t]))[0][0] - exact) < 1e-13
    # the acceleration is the derivative of the rate inside segments
    t = np.array([0.5, 3.0])
    h = 1e-6
    d = (m.s.evaluate(t + h)[1] - m.s.evaluate(t - h)[1]) / (2 * h)
    assert np.allclose(d, m.s.evaluate(t)[2], atol=1e-8)


def test_one_sided_values_at_a_rate_step():
    m = cases.get("case1").motion
    t = np.array([5.0, 5.0, 0.0, 0.0])
    kin = m.evaluate(t, np.array([True, False, True, False]))
    assert kin.dalpha.tolist() == [0.4 * PI, 0.0, 0.0, 0.4 * PI]
    assert kin.ds.tolist() == [0.25, 0.0, 0.0, 0.25]
    assert np.all(kin.s[:2] == 1.25) and np.all(kin.alpha[:2] == 2 * PI)
    assert m.rate_steps == {0.0: (0.25, 0.4 * PI, 0.0), 5.0: (-0.25, -0.4 * PI, 0.0)}
    assert m.breaks == (5.0,)


@pytest.mark.parametrize("name, t1, t_end, rates, theta0", [
    ("case1", 5.0, 10.0, (0.25, 0.4 * PI, 0.0), 0.0),
    ("case2", 5.0, 10.0, (0.25, 0.0, 0.04 * PI), 0.0),
    ("case3", 5.0, 10.0, (0.25, 0.4 * PI, 0.04 * PI), 0.0),
    ("case4a", 8.0, 12.0, (0.25, PI / 8, 0.0), 0.0),
    ("case4b", 8.0, 12.0, (0.25, PI / 8, 0.0), PI / 8),
    ("case4c", 8.0, 12.0, (0.25, PI / 8, 0.0), PI / 4),
])
def test_rate_cases_as_the_paper_defines_them(name, t1, t_end, rates, theta0):
    c = cases.get(name)
    assert c.t_end == t_end and c.arm == PAPER_ARM
    t = np.linspace(1e-9, t1, 50)
    kin = c.motion.evaluate(t, np.ones(50, bool))
    assert np.allclose([kin.ds, kin.dalpha, kin.dtheta], np.array(rates)[:, None], rtol=0, atol=1e-15)
    assert np.all(kin.dds == 0) and np.all(kin.ddalpha == 0) and np.all(kin.ddtheta == 0)
    after = c.motion.evaluate(np.linspace(t1, t_end, 20))
    assert np.all(after.ds == 0) and np.all(after.dalpha == 0) and np.all(after.dtheta == 0)
    assert np.allclose(after.s, 0.25 * t1) and np.allclose(after.theta, theta0 + rates[2] * t1)
    start = c.motion.evaluate([0.0])
    assert start.s[0] == 0.0 and start.alpha[0] == 0.0 and start.theta[0] == theta0


def test_case5_accelerates_then_decelerates_to_rest_at_the_tip():
    c = cases.get("case5")
    kin = c.motion.evaluate(np.array([2.0, 6.0, 10.0]))
    assert np.allclose(kin.dds, [1 / 8, -1 / 8, 0]) and np.allclose(kin.ddalpha, [PI / 16, -PI / 16, 0])
    assert np.allclose(kin.ddtheta, [PI / 48, -PI / 48, 0])
    end = c.motion.evaluate([8.0])
    assert end.s[0] == PAPER_ARM.L and end.ds[0] == 0.0 and end.dalpha[0] == 0.0
    assert np.isclose(end.alpha[0], PI / 16 * 16) and np.isclose(end.theta[0], PI / 48 * 16)
    assert c.motion.rate_steps == {} and c.motion.breaks == (4.0, 8.0)


def test_ramps_follow_the_cosine_law_and_remove_the_steps():
    tau = 0.5
    c = cases.get("case3", ramp=tau)
    assert c.motion.rate_steps == {} and c.ramp == tau
    t = np.array([0.1, 0.3, 0.5, 2.0, 4.6, 4.9, 5.0, 6.0])
    kin = c.motion.evaluate(t)
    R = 0.4 * PI
    up = lambda t: R * (1 - np.cos(PI * t / tau)) / 2
    down = lambda t: R * (1 + np.cos(PI * (t - 5 + tau) / tau)) / 2
    expected = [up(0.1), up(0.3), R, R, down(4.6), down(4.9), 0.0, 0.0]
    assert np.allclose(kin.dalpha, expected, atol=1e-14)
    rate = lambda x: c.motion.evaluate(np.array([x])).dalpha[0]
    assert abs(kin.alpha[5] - quad(rate, 0, 4.9, points=[0.5, 4.5], epsabs=1e-13)[0]) < 1e-11
    h = 1e-6                                    # second derivative continuous at the ramp ends
    for t0 in (0.0 + h, 0.5, 4.5, 5.0 - h):
        a = c.motion.evaluate(np.array([t0 - h, t0 + h])).ddalpha
        assert abs(a[1] - a[0]) < 1e-4
    with pytest.raises(ParameterError) as e:
        cases.get("case3", ramp=3.0)
    assert e.value.name == "ramp" and "<= 2.5 s" in str(e.value)     # up and down share (0, 5]
    assert cases.get("case3", ramp=2.5).motion.rate_steps == {}


def test_yau_fung_path():
    c = cases.get("yau-fung")
    a = c.arm
    tau0 = a.L**2 * math.sqrt(a.rho_A / a.EI_z)
    assert math.isclose(c.t_end, 25 * tau0) and a.g == 0.0 and math.isclose(a.m, 0.5 * a.rho_A * a.L)
    t = np.linspace(0, c.t_end, 400)
    kin = c.motion.evaluate(t)
    assert abs(kin.s[0] / a.L - 0.2016) < 1e-4 and kin.alpha[0] == 0.0 and np.all(kin.theta == 0)
    # the mass's planar position, arm azimuth -alpha from its start direction, lies on the line
    phi0 = math.atan2(0.2, 0.025)
    x, y = kin.s / a.L * np.cos(phi0 - kin.alpha), kin.s / a.L * np.sin(phi0 - kin.alpha)
    assert np.allclose((x - 0.025) * (0.1 - 0.2) - (y - 0.2) * (0.8 - 0.025), 0, atol=1e-12)
    assert np.isclose(x[-1], 0.8) and np.isclose(y[-1], 0.1)
    # derivatives consistent with the positions
    h = 1e-7 * tau0
    tm = np.array([0.3, 2.1, 4.0]) * tau0
    lo, hi, mid = c.motion.evaluate(tm - h), c.motion.evaluate(tm + h), c.motion.evaluate(tm)
    assert np.allclose((hi.s - lo.s) / (2 * h), mid.ds, rtol=1e-6)
    assert np.allclose((hi.dalpha - lo.dalpha) / (2 * h), mid.ddalpha, rtol=1e-6)
    assert np.all(mid.dalpha > 0)          # the mass turns clockwise (eta < 0): alpha' = -eta/tau0 > 0


def test_profile_validation():
    with pytest.raises(ParameterError):
        Profile(knots=(0.0, 2.0, 1.0), accel=(0, 0, 0), rate_steps=(0, 0, 0))


@pytest.mark.parametrize("tau", [1e-3, 1e-2])
def test_a_short_ramp_keeps_its_impulse_at_a_coarse_dt(monkeypatch, tau):
    """A ramp shorter than dt used to be stepped over (1 ms at dt = 1 ms lost 80 % of the peak):
    its ends are breaks and it gets RAMP_STEPS steps. Against 256 steps in the ramp, at the
    same dt: measured 6.8e-4 and 7.0e-4 of the peak; bound 1e-3 (the 0.1 % the steps are set for)."""
    from flexarm import modal
    from flexarm.arm import system
    case = replace(cases.get("case3", ramp=tau), t_end=3.0)
    default = modal.solve(case, dt=1e-3)
    monkeypatch.setattr(system, "RAMP_STEPS", 256)
    fine = modal.solve(case, dt=1e-3)
    a, b = np.isin(default.t, fine.t), np.isin(fine.t, default.t)     # the grids agree outside the ramps
    scale = max(np.abs(fine.tip_v).max(), np.abs(fine.tip_w).max())
    error = max(np.abs(default.tip_v[a] - fine.tip_v[b]).max(), np.abs(default.tip_w[a] - fine.tip_w[b]).max())
    assert error < 1e-3 * scale and a.sum() > 2900


def test_ramps_refused_where_they_cannot_act():
    with pytest.raises(ParameterError) as e:
        cases.get("case3", ramp=1e-7)
    assert e.value.name == "ramp" and "1e-06" in str(e.value)
    for name in ("case5", "yau-fung"):                 # no rate step to ramp
        with pytest.raises(ParameterError) as e:
            cases.get(name, ramp=0.5)
        assert e.value.name == "ramp" and "no rate step" in str(e.value)
