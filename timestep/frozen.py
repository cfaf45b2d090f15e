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
    - omega^2 x = 0``). Which two: the two roots of an overdamped mode share its shape (exactly so
    for proportional damping), so real roots are paired by their shapes' cosine in the mass
    metric, ``|x_i^T M_s x_j| / sqrt(x_i^T M_s x_i x_j^T M_s x_j)``, the most alike pair first.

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
        if np.any(np.asarray(lam[t]).imag == 0):         # real roots to pair: their shapes are needed
            lam_t, vectors = np.linalg.eig(A[t])
            lam_t, shapes = np.asarray(lam_t, complex), vectors[:n]
        else:
            lam_t = lam[t]
        out[:, t] = _modes_at(lam_t, shapes, 0.5 * (M[t] + M[t].T))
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


def _modes_at(lam, shapes, Ms):
    """(omega, zeta, omega_d), each (n,), of the 2n eigenvalues ``lam`` at one time; ``shapes``
    (n, 2n) the eigenvectors' displacement parts (None if no root is real), Ms the mass's
    symmetric part (n, n)."""
    lam = np.asarray(lam, complex)
    pair = lam.imag > 0                 # LAPACK gives a real matrix's real roots with Im exactly 0
    omega, zeta, omega_d = [np.abs(lam[pair])], [-lam[pair].real / np.abs(lam[pair])], [lam[pair].imag]
    real = np.flatnonzero(lam.imag == 0)
    if len(real):
        X = shapes[:, real].real
        G = X.T @ Ms @ X
        d = np.sqrt(np.abs(np.diag(G)))
        cosine = np.abs(G) / np.outer(d, d)
        i, j = np.triu_indices(len(real), 1)
        free = np.ones(len(real), bool)
        l1, l2 = [], []
        for k in np.argsort(-cosine[i, j], kind="stable"):      # the most alike pair first
            if free[i[k]] and free[j[k]]:
                l1.append(lam[real[i[k]]].real)
                l2.append(lam[real[j[k]]].real)
                free[[i[k], j[k]]] = False
                if len(l1) == len(real) // 2:
                    break
        l1, l2 = np.array(l1), np.array(l2)
        w = np.sqrt(np.abs(l1 * l2))
        with np.errstate(divide="ignore", invalid="ignore"):
            omega, zeta, omega_d = omega + [w], zeta + [-(l1 + l2) / (2.0 * w)], omega_d + [np.zeros_like(w)]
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
