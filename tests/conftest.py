"""Shared fixtures."""

import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20231)


def spinning_vertical_arm(spin=5.0):
    """A bare, weightless arm standing on the Z axis (theta = pi/2) and turning at ``spin``
    rad/s about it, and its exact frozen-time frequencies (rad/s, the lowest four): seen from
    the turning frame the bending frequencies split into omega_i - spin and omega_i + spin."""
    import math
    from dataclasses import replace

    from flexarm.arm import PAPER_ARM
    from flexarm.arm.cases import Case
    from flexarm.arm.motion import segments
    arm = replace(PAPER_ARM, m=0.0, g=0.0)
    case = Case("spin-up", arm, segments([(1.0, {"alpha": ("rate", spin)})], (0.0, 0.0, math.pi / 2)), 1.0)
    lam = np.array([1.8751040687, 4.6940911330])
    omega = lam**2 * np.sqrt(arm.EI_z / (arm.rho_A * arm.L**4))
    return case, np.sort(np.concatenate([omega - spin, omega + spin]))
