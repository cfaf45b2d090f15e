"""Frozen-time analysis: the system's coefficients held at one time, and what follows from them.

Natural frequencies come from the full quadratic eigenproblem ``(M l^2 + C l + K) x = 0``
(gyroscopic terms included). The central-difference limit comes from the highest frequency
of the symmetric pencil ``(K_s, M_s)`` (the symmetric parts of K and M): for C = 0 and a
symmetric K, ``2/omega_max`` of that pencil is the scheme's exact limit. With the arm's
gyroscopic, Coriolis and circulatory terms it stays close: against the true limit of the
frozen step (where the spectral radius of one step first exceeds the physical growth
``exp(max Re l dt)``), measured on cases 1 and 3, it agrees to 1e-6 relative for 3 and 5 modes
and 3 elements, and is 0.8 % above it at worst (2 elements, the mass at 1.2 m), inside the
guard's margin (:data:`STABILITY_MARGIN`). The quadratic eigenproblem's ``max |l|`` gives a
limit within 0.1 % of the pencil's; the pencil is used because it is a symmetric-definite
problem, for which a sparse eigensolver serves large meshes.
"""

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
    M, C, K = ops.dense()
    nt, n = M.shape[:2]
    A = np.zeros((nt, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -np.linalg.solve(M, K)
    A[:, n:, n:] = -np.linalg.solve(M, C)
    return np.linalg.eigvals(A)


def frequencies(ops):
    """Natural frequencies (rad/s) at each time of ``ops``, ascending: shape (nt, n).

    One per conjugate pair of :func:`eigenvalues`, ``|Im l|``; 0 marks a non-oscillating mode.
    """
    return np.sort(np.abs(eigenvalues(ops).imag), axis=-1)[..., ::2]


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
