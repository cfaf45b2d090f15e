"""Frozen-time analysis: the system's coefficients held at one time, and what follows from them.

The modes come from the full quadratic eigenproblem ``(M l^2 + C l + K) x = 0`` (gyroscopic
terms and damping included): :func:`modes` gives each mode's natural frequency ``|l|``, damping
ratio ``-Re(l) / |l|`` and damped frequency ``|Im l|``; :func:`frequencies` the damped
frequencies alone (docs/theory.md 9.6).

The central-difference limit comes from the highest frequency of the symmetric pencil
``(K_s, M_s)`` (the symmetric parts of K and M): for a symmetric K, ``2/omega_max`` of that
pencil is the scheme's exact limit, whatever the damping. The scheme takes ``C x'`` centred,
``C (x_{n+1} - x_{n-1}) / (2h)`` (it solves ``2M + hC`` each step), so with M and K symmetric,
``C = D + G``, D positive semi-definite and G skew, the step keeps
``E_n = 1/2 d^T (M - h^2 K/4) d + 1/2 m^T K m`` (``d = (x_{n+1} - x_n) / h``,
``m = (x_{n+1} + x_n) / 2``) from growing, ``E_n - E_{n-1} = -h c^T D c`` (``c`` the centred
velocity): it is stable while ``M - h^2 K / 4`` is positive definite, ``h < 2/omega_max``, and
for one degree of freedom unstable past it at any damping ratio. (The
``(2/omega)(sqrt(1 + zeta^2) - zeta)`` of the damped textbook limit belongs to the variant that
takes the velocity a half step behind, explicit in C.) With the arm's gyroscopic, Coriolis and
circulatory terms the pencil's limit stays close: against the true limit of the
frozen step (where the spectral radius of one step first exceeds the physical growth
``exp(max Re l dt)``), measured on cases 1 and 3, it agrees to 1e-6 relative for 3 and 5 modes
and 3 elements, and is 0.8 % above it at worst (2 elements, the mass at 1.2 m), inside the
guard's margin (:data:`STABILITY_MARGIN`). The quadratic eigenproblem's ``max |l|`` gives a
limit within 0.1 % of the pencil's; the pencil is used because it is a symmetric-definite
problem, for which a sparse eigensolver serves large meshes.
"""

from typing import NamedTuple

import numpy as np
from scipy import sparse
from scipy.linalg import eigh
from scipy.sparse.linalg import eigsh

from .errors import ParameterError

#: Central difference is refused past this fraction of 2/omega_max.
STABILITY_MARGIN = 0.9
DENSE_UP_TO = 600       # unknowns; a larger pencil goes to the sparse eigensolver


def eigenvalues(ops):
    """Eigenvalues l of ``(M l^2 + C l + K) x = 0`` at each time of ``ops``: shape (nt, 2n)."""
    return np.linalg.eigvals(_first_order(*ops.dense()))


def frequencies(ops):
    """Damped frequencies (rad/s) at each time of ``ops``, ascending: shape (nt, n).

    One per conjugate pair of :func:`eigenvalues`, ``|Im l|``; 0 marks a non-oscillating mode
    (two real roots). They are the natural frequencies ``|l|`` when C is skew (undamped, the
    moving mass at rest on the arm); :func:`modes` gives both and the damping ratios.
    """
    return np.sort(np.abs(eigenvalues(ops).imag), axis=-1)[..., ::2]


class Modes(NamedTuple):
    """The frozen-time modes of ``(M l^2 + C l + K) x = 0`` at nt times, k modes each, ascending
    in ``omega`` (see :func:`modes`).

    Attributes
    ----------
    omega : ndarray, shape (nt, k)
        Natural frequency (rad/s): ``|l|`` of a conjugate pair, ``sqrt(|l1 l2|)`` of a mode's two
        real roots.
    zeta : ndarray, shape (nt, k)
        Damping ratio: ``-Re(l) / |l|``, ``-(l1 + l2) / (2 omega)``; 1 or more for an overdamped
        mode, negative for a mode the system feeds (the moving mass's drive, a flutter).
    omega_d : ndarray, shape (nt, k)
        Damped frequency (rad/s): ``|Im l|``; 0 for a mode of real roots (overdamped or divergent).
    """

    omega: np.ndarray
    zeta: np.ndarray
    omega_d: np.ndarray


def modes(ops):
    """Natural frequencies, damping ratios and damped frequencies at each time of ``ops``.

    The 2n eigenvalues of ``(M l^2 + C l + K) x = 0`` (:func:`eigenvalues`, as eigenpairs of its
    first-order form) are n modes. A conjugate pair ``l, conj(l)`` is one mode: ``omega = |l|``,
    ``zeta = -Re(l) / |l|``, ``omega_d = |Im l|`` (docs/theory.md 9.6). Real roots come in an even
    number; two of them, l1 and l2, make one mode, that of the oscillator
    ``x'' + 2 zeta omega x' + omega^2 x = 0`` whose roots they are: ``omega = sqrt(l1 l2)``,
    ``zeta = -(l1 + l2) / (2 omega) >= 1``, ``omega_d = 0`` (an overdamped mode; for l1 l2 < 0, a
    divergent one under a negative stiffness, ``omega = sqrt(|l1 l2|)`` of ``x'' + 2 zeta omega x'
    - omega^2 x = 0``). That oscillator is read off each real root's own shape x: ``x^T (l^2 M +
    l C + K) x = 0`` is the scalar quadratic ``m l^2 + c l + k = 0`` (m = x^T M x, ...; the skew
    parts drop out), whose roots are the mode's two, exactly so for proportional damping. Each
    mode is taken from its fast root (``|l| >= omega``): ``omega = sqrt(|k / m|)``,
    ``zeta = c / (2 m omega)``. Its slow root is not used: the slow roots of heavily damped modes
    crowd together (Kelvin-Voigt: all near ``-1/tau``), and so their computed shapes mix.

    Parameters
    ----------
    ops : Operators
        The coefficients at nt times, n unknowns.

    Returns
    -------
    Modes
        ``omega``, ``zeta``, ``omega_d``, each of shape (nt, n), ascending in ``omega``.
    """
    M, C, K = ops.dense()
    A = _first_order(M, C, K)
    lam = np.linalg.eigvals(A)
    nt, n = M.shape[:2]
    out = np.empty((3, nt, n))
    for t in range(nt):
        shapes = None
        if np.any(_real(lam[t])):                          # real roots to pair: their shapes are needed
            lam_t, vectors = np.linalg.eig(A[t])
            lam_t, shapes = np.asarray(lam_t, complex), vectors[:n]
        else:
            lam_t = lam[t]
        out[:, t] = _modes_at(lam_t, shapes, M[t], C[t], K[t])
    order = np.argsort(out[0], axis=-1, kind="stable")
    return Modes(*(np.take_along_axis(a, order, axis=-1) for a in out))


def _first_order(M, C, K):
    """The first-order form's matrix (nt, 2n, 2n) of ``M z'' + C z' + K z = 0``, state [z; z']."""
    nt, n = M.shape[:2]
    A = np.zeros((nt, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -np.linalg.solve(M, K)
    A[:, n:, n:] = -np.linalg.solve(M, C)
    return A


#: A pair ``l, conj(l)`` with ``|Im l| <= REAL * |l|`` is two real roots: a real double root (the two
#: bending planes' alike, or the slow roots of heavily damped modes crowding near -1/tau) that
#: round-off has split (measured: by 5e-13 of |l|). As a pair it would be a mode of zeta > 1 - 5e-15.
REAL = 1e-7


def _real(lam):
    """Which of the eigenvalues ``lam`` are real, to :data:`REAL`."""
    lam = np.asarray(lam, complex)
    return np.abs(lam.imag) <= REAL * np.abs(lam)


def _modes_at(lam, shapes, M, C, K):
    """(omega, zeta, omega_d), each (n,), of the 2n eigenvalues ``lam`` at one time; ``shapes``
    (n, 2n) the eigenvectors' displacement parts (None if no root is real), M, C, K (n, n)."""
    lam = np.asarray(lam, complex)
    real = _real(lam)
    pair = ~real & (lam.imag > 0)
    omega, zeta, omega_d = [np.abs(lam[pair])], [-lam[pair].real / np.abs(lam[pair])], [lam[pair].imag]
    real = np.flatnonzero(real)
    if len(real):           # a double real root split into a pair by round-off: its two real shapes
        X = np.where(lam[real].imag >= 0, shapes[:, real].real, shapes[:, real].imag)
        m, c, k = (np.einsum("ij,ik,kj->j", X, A, X) for A in (M, C, K))     # x^T A x of each shape
        w = np.sqrt(np.abs(k / m))
        fast = np.argsort(-np.abs(lam[real].real) / w, kind="stable")[:len(real) // 2]
        omega, zeta, omega_d = omega + [w[fast]], zeta + [c[fast] / (2.0 * m[fast] * w[fast])], \
            omega_d + [np.zeros(len(fast))]
    return np.concatenate(omega), np.concatenate(zeta), np.concatenate(omega_d)


def highest_frequency(ops):
    """The highest frequency (rad/s) of the symmetric pencil (K_s, M_s) at each time: (nt,).

    It sets central difference's step, 2/omega_max (see the module's docstring). Each time's
    pencil comes from :meth:`Operators.pencil`, so banded operators are never made dense
    beyond :data:`DENSE_UP_TO` unknowns.
    """
    dense = lambda A: A.toarray() if sparse.issparse(A) else A
    out = []
    for t in range(len(ops)):
        Ks, Ms = ops.pencil(t)
        n = Ks.shape[0]
        if n <= DENSE_UP_TO:
            lam = eigh(dense(Ks), dense(Ms), eigvals_only=True, subset_by_index=[n - 1, n - 1])[0]
        else:
            lam = eigsh(sparse.csr_matrix(Ks), k=1, M=sparse.csr_matrix(Ms), which="LA", return_eigenvectors=False)[0]
        out.append(np.sqrt(max(lam, 0.0)))
    return np.array(out)


def check_central_difference(dt, omega_max, what, shrinks):
    """Refuse a central-difference step past ``STABILITY_MARGIN * 2/omega_max``.

    Parameters
    ----------
    dt : float
        The step (s).
    omega_max : float
        The system's highest frequency over the run (rad/s), :func:`highest_frequency`.
    what, shrinks : str
        The discretization ("5 modes") and how the limit scales ("as modes are added"),
        for the message.

    Returns
    -------
    float
        The limit (s).

    Raises
    ------
    ParameterError
        If dt exceeds it; the message gives the limit and suggests an implicit integrator.
    """
    limit = STABILITY_MARGIN * 2.0 / omega_max
    if dt > limit:
        raise ParameterError("dt", dt, f"<= {limit:.4g} s for central difference on this system "
                             f"({STABILITY_MARGIN} x 2/omega_max, omega_max = {omega_max:.5g} rad/s with "
                             f"{what}; the limit shrinks {shrinks}): use a smaller dt, or an implicit "
                             "integrator (newmark or generalized-alpha), which has no limit")
    return limit
