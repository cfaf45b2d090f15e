"""Cantilever roots and modes against closed forms and an independent high-precision evaluation."""

import mpmath
import numpy as np
import pytest

from flexarm.modal import compiled
from flexarm.modal.basis import CantileverModes, cantilever_roots, gauss, integrals, partial_gram

L = 2.0
PRINTED_ROOTS = [1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349, 14.1371683910]


def test_roots_match_the_reference_values_and_the_asymptote():
    lam = cantilever_roots(40)
    assert np.allclose(lam[:5], PRINTED_ROOTS, rtol=0, atol=1e-10)
    i = np.arange(1, 41)
    # 1 + cosh l cos l = 0  <=>  cos l = -1/cosh l, so l_i - (2i - 1) pi/2 ~ 2 (-1)^(i+1) e^(-l_i)
    assert np.allclose(lam[5:], (2 * i[5:] - 1) * np.pi / 2, rtol=0, atol=1e-6)
    assert np.all(np.abs(1 + np.cosh(lam[:12]) * np.cos(lam[:12])) < 1e-12 * np.cosh(lam[:12]))


def test_orthonormality_to_1e_10_for_40_modes():
    b = CantileverModes(40, L)
    I = integrals(b)
    assert np.max(np.abs(I.Phi0 / L - np.eye(40))) < 1e-10
    stiffness = b.lam**4 / L**3                      # int phi''_i phi''_j = l_i^4 / L^3 delta_ij
    assert np.max(np.abs(I.Phi2 / np.sqrt(np.outer(stiffness, stiffness)) - np.eye(40))) < 1e-10


def _printed_mode(lam, xi, derivative):
    """Paper Eq. 20 and its x-derivatives in 150-digit arithmetic, where its cancellation is harmless."""
    mpmath.mp.dps = 150
    lam, z = mpmath.mpf(lam), mpmath.mpf(xi) * mpmath.mpf(lam)
    ch, sh, c, s = mpmath.cosh(z), mpmath.sinh(z), mpmath.cos(z), mpmath.sin(z)
    sigma = (mpmath.cosh(lam) + mpmath.cos(lam)) / (mpmath.sinh(lam) + mpmath.sin(lam))
    value = [ch - c - sigma * (sh - s), sh + s - sigma * (ch - c), ch + c - sigma * (sh + s)][derivative]
    return float(value * (lam / mpmath.mpf(L)) ** derivative)


@pytest.mark.parametrize("derivative", [0, 1, 2])
def test_stable_modes_equal_the_printed_formula_in_high_precision(derivative):
    b = CantileverModes(40, L)
    xi = np.array([0.0, 0.013, 0.37, 0.5, 0.81, 0.999, 1.0])
    got = b.evaluate(xi * L)[derivative]
    for i in (0, 4, 11, 25, 39):
        ref = [_printed_mode(b.lam[i], x, derivative) for x in xi]
        scale = (b.lam[i] / L) ** derivative
        assert np.max(np.abs(got[:, i] - ref)) < 1e-10 * scale


def test_clamp_and_free_end():
    b = CantileverModes(40, L)
    phi, d1, d2 = b.evaluate([0.0, L])
    k = b.lam / L
    assert np.max(np.abs(phi[0])) < 1e-12 and np.max(np.abs(d1[0] / k)) < 1e-12
    assert np.max(np.abs(d2[1] / k**2)) < 1e-10        # no moment at the tip
    assert np.allclose(np.abs(phi[1]), 2.0, atol=1e-10)  # |phi_i(L)| = 2 with this normalisation


def test_the_printed_formula_fails_in_double_precision():
    """Why the stable form exists: Eq. 20 as printed loses its digits past about 8 modes."""
    lam = cantilever_roots(14)[-1]
    xi = np.linspace(0, 1, 101)
    sigma = (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))
    printed = np.cosh(lam * xi) - np.cos(lam * xi) - sigma * (np.sinh(lam * xi) - np.sin(lam * xi))
    stable = CantileverModes(14, 1.0).evaluate(xi)[0][:, -1]
    assert np.max(np.abs(printed - stable)) > 1e-3


@pytest.mark.parametrize("gram", [partial_gram, compiled.partial_gram], ids=["numpy", "compiled"])
def test_partial_gram_against_refined_quadrature(gram):
    b = CantileverModes(12, L)
    s = np.array([0.0, 1e-4, 0.3, 0.3 + 2.5e-4, 1.0, 1.999, L])
    P = gram(b, s)
    for k, sk in enumerate(s):
        x, w = gauss(np.linspace(0, sk, 41)[:-1], np.linspace(0, sk, 41)[1:], 30)
        d1 = b.evaluate(x.ravel())[1]
        ref = (d1 * w.ravel()[:, None]).T @ d1
        assert np.max(np.abs(P[k] - ref)) < 1e-11 * np.max(np.abs(partial_gram(b, [L])[0]))
    # the whole-arm value is the plain Gram matrix int phi'^T phi'
    x, w = gauss(0.0, L, 80)
    d1 = b.evaluate(x.ravel())[1]
    assert np.allclose(P[-1], (d1 * w.ravel()[:, None]).T @ d1, rtol=0, atol=1e-10 * np.abs(P[-1]).max())
