"""Stability of the paper's central-difference scheme (paper section 3.2, Eqs. 41-45).

The amplification matrix is built from the scheme itself: one step of
:class:`flexarm.timestep.schemes.CentralDifference` applied to the four unit states, not the printed
Eq. 44 (which has typos). Defaults are the paper's single-DOF example,
m = c = c1 = 1, kp = kq = 5000, k1 = k2 = 1, whose limit is dt = 0.0283 s (paper Fig. 2).
"""

import numpy as np
from scipy.optimize import brentq

from ..timestep.driver import transition_matrices
from ..timestep.operators import PairedOps
from ..timestep.schemes import CentralDifference

PAPER_EXAMPLE = dict(m=1.0, c=1.0, c1=1.0, kp=5000.0, kq=5000.0, k1=1.0, k2=1.0)


def amplification_matrix(dt, m=1.0, c=1.0, c1=1.0, kp=5000.0, kq=5000.0, k1=1.0, k2=1.0):
    """Lambda of Eq. 43, [p_{i+1}, p_i, q_{i+1}, q_i] = Lambda [p_i, p_{i-1}, q_i, q_{i-1}]: (4, 4).

    The pair is m p'' + c p' + kp p + c1 q' + k1 q = 0, m q'' + c q' + kq q - c1 p' + k2 p = 0.
    """
    a = lambda value: np.full((1, 1, 1), float(value))
    ops = PairedOps(a(m), a(c), a(c1), a(kp), a(k1), a(k2), a(kq), np.zeros((1, 1)), np.zeros((1, 1)))
    T = transition_matrices(CentralDifference(), ops, float(dt), 2)[0, :4, :4]
    order = [0, 2, 1, 3]               # scheme state (p_i, q_i, p_{i-1}, q_{i-1}) -> Eq. 43's
    return T[np.ix_(order, order)]


def spectral_radius(dt, m=1.0, c=1.0, c1=1.0, kp=5000.0, kq=5000.0, k1=1.0, k2=1.0):
    """rho(Lambda) = max |eigenvalue| (Eq. 45) for each dt (scalar or array)."""
    radius = lambda h: float(np.max(np.abs(np.linalg.eigvals(
        amplification_matrix(h, m, c, c1, kp, kq, k1, k2)))))
    dt = np.asarray(dt, float)
    return np.vectorize(radius)(dt) if dt.ndim else radius(float(dt))


def critical_dt(m=1.0, c=1.0, c1=1.0, kp=5000.0, kq=5000.0, k1=1.0, k2=1.0):
    """The smallest dt (s) at which rho(Lambda) exceeds 1."""
    args = (m, c, c1, kp, kq, k1, k2)
    omega = np.sqrt(max(kp, kq) / m)
    trial = np.linspace(0.05, 4.0, 400) / omega            # 2/omega is the undamped limit
    rho = spectral_radius(trial, *args)
    i = int(np.argmax(rho > 1.0 + 1e-12))
    if rho[i] <= 1.0 + 1e-12:
        raise ValueError("no instability found up to dt = 4/omega")
    return brentq(lambda h: spectral_radius(h, *args) - 1.0, trial[i - 1], trial[i], xtol=1e-12)
