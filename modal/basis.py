"""Cantilever (clamped-free) mode shapes, stable to high order, and the integrals of a basis.

A *basis* is anything with ``n``, ``L``, ``wavenumber`` (the highest spatial rate of its
functions, 1/m, which sets the quadrature order) and ``evaluate(x) -> (phi, phi', phi'')``
each of shape (len(x), n), vanishing with its slope at x = 0. A piecewise basis also lists
its ``breakpoints`` (the x where it is not smooth), and the quadratures are split there.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


def cantilever_roots(n):
    """The first n roots of 1 + cosh(l) cos(l) = 0 (paper Eq. 21), shape (n,).

    Written as cos(l) + 1/cosh(l) = 0, which has exactly one root in each ((i-1) pi, i pi).
    """
    from scipy.optimize import brentq      # here: the install's compile imports this module without scipy

    f = lambda l: math.cos(l) + 2.0 * math.exp(-l) / (1.0 + math.exp(-2.0 * l))
    return np.array([brentq(f, (i - 1) * math.pi, i * math.pi, xtol=1e-15)
                     for i in range(1, n + 1)])


class CantileverModes:
    """The first n cantilever modes on [0, L], normalised so that int phi_i phi_j dx = L delta_ij.

    The printed form (paper Eq. 20), cosh - cos - sigma (sinh - sin), cancels cosh
    against sigma sinh. Here cosh(l xi) - sigma sinh(l xi) is rewritten exactly as
    c_a exp(l (xi - 1)) + c_b exp(-l xi) with c_a, c_b, sigma computed from exp(-l), so
    no term exceeds 1 in size and all n are evaluated to round-off.
    """

    def __init__(self, n, L):
        self.n, self.L = n, float(L)
        lam = cantilever_roots(n)
        e = np.exp(-lam)
        D = 1.0 - e * e + 2.0 * e * np.sin(lam)
        self.lam = lam
        self.sigma = (1.0 + e * e + 2.0 * e * np.cos(lam)) / D
        self.c_a = (np.sin(lam) - np.cos(lam) - e) / D
        self.c_b = 0.5 * (1.0 + self.sigma)
        self.wavenumber = lam[-1] / self.L

    def evaluate(self, x):
        """phi, phi' (1/m), phi'' (1/m^2) at x (m), each of shape (len(x), n)."""
        xi = np.asarray(x, float).reshape(-1, 1) / self.L
        arg = self.lam * xi
        Ea = self.c_a * np.exp(self.lam * (xi - 1.0))
        Eb = self.c_b * np.exp(-arg)
        c, s = np.cos(arg), np.sin(arg)
        k = self.lam / self.L
        return (Ea + Eb - c + self.sigma * s,
                k * (Ea - Eb + s + self.sigma * c),
                k * k * (Ea + Eb + c - self.sigma * s))


@lru_cache(maxsize=64)
def _leggauss(order):
    return np.polynomial.legendre.leggauss(order)


def gauss(a, b, order):
    """Gauss-Legendre points and weights on each interval [a_k, b_k]: shapes (K, order)."""
    u, w = _leggauss(order)
    a, b = np.atleast_1d(a)[:, None], np.atleast_1d(b)[:, None]
    return 0.5 * (a + b) + 0.5 * (b - a) * u, 0.5 * (b - a) * w


def _order(basis, length):
    """Gauss order that integrates products of the basis (or its derivatives) over ``length``
    to round-off.

    The products vary at most like exp(2 k x), k = basis.wavenumber: on an interval of
    length h the Q-point rule's error is about (z/2)^(2Q)/(2Q)! of the integrand, z = k h.
    """
    z = basis.wavenumber * length
    q = 2
    while (2 * q) * math.log(max(z, 1e-300) / 2) - math.lgamma(2 * q + 1) > math.log(1e-17):
        q += 1
    return q


@dataclass(frozen=True)
class Integrals:
    """The integrals of a basis over [0, L] (notation of docs/theory.md section 3), SI units.

    Phi0 = int phi^T phi, Phi2 = int phi''^T phi'', Phix = int x phi, Phi1 = int phi,
    G2 = int (L^2 - x^2)/2 phi'^T phi', G1 = int (L - x) phi'^T phi'. Matrices (n, n), vectors (n,).
    """

    Phi0: np.ndarray
    Phi2: np.ndarray
    Phix: np.ndarray
    Phi1: np.ndarray
    G2: np.ndarray
    G1: np.ndarray


def _pieces(basis, a, b):
    """[a, b] cut at the basis's breakpoints: the sub-interval ends (k + 1,)."""
    inner = [x for x in getattr(basis, "breakpoints", ()) if a < x < b]
    return np.array([a, *inner, b])


def integrals(basis):
    """The :class:`Integrals` of a basis, by Gauss-Legendre quadrature to round-off."""
    L = basis.L
    ends = _pieces(basis, 0.0, L)
    x, w = gauss(ends[:-1], ends[1:], _order(basis, float(np.max(np.diff(ends)))) + 8)
    x, w = x.ravel(), w.ravel()
    phi, d1, d2 = basis.evaluate(x)
    gram = lambda a, b, weight: np.einsum("q,qi,qj->ij", w * weight, a, b)
    return Integrals(Phi0=gram(phi, phi, 1.0), Phi2=gram(d2, d2, 1.0), Phix=(w * x) @ phi,
                     Phi1=w @ phi, G2=gram(d1, d1, 0.5 * (L * L - x * x)), G1=gram(d1, d1, L - x))


def partial_gram(basis, s):
    """int_0^s phi'^T phi' dx for each s (shape (nt,)): shape (nt, n, n).

    The axial force carries the mass's share only on [0, s], so the integrand jumps at
    x = s: the quadrature is split there. The sorted values of s cut [0, max s] into
    intervals, each integrated by Gauss-Legendre to round-off, and cumulative sums give
    every s at once.
    """
    s = np.asarray(s, float)
    breaks = [x for x in getattr(basis, "breakpoints", ()) if 0.0 < x < np.max(s, initial=0.0)]
    knots, where = np.unique(np.concatenate([[0.0], s, breaks]), return_inverse=True)
    where = where[1:len(s) + 1]
    if len(knots) == 1:
        return np.zeros((len(s), basis.n, basis.n))
    a, b = knots[:-1], knots[1:]
    x, w = gauss(a, b, _order(basis, float(np.max(b - a))))
    _, d1, _ = basis.evaluate(x.ravel())
    d1 = d1.reshape(*x.shape, -1)
    pieces = np.swapaxes(d1 * w[..., None], 1, 2) @ d1
    cumulative = np.concatenate([np.zeros((1,) + pieces.shape[1:]), np.cumsum(pieces, axis=0)])
    return cumulative[where]
