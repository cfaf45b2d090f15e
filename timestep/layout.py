"""Band storage: the layout of every banded matrix in :mod:`flexarm.timestep`, and the bandwidths
the compiled kernels take as constants.

A matrix with half-bandwidth u (entries (i, j) with |i - j| <= u) is stored column by column:
``B[j, k] = A[j + k - u, j]``, shape (n, 2u + 1), so that ``B.T`` is LAPACK's band storage
``ab[k, j]`` in Fortran order. A batch of nt times is a stack (nt, n, 2u + 1). This module
depends on numpy alone: :mod:`~flexarm.timestep.operators`, :mod:`~flexarm.timestep.banded` and
:mod:`~flexarm.timestep.kernels` all read it, and a discretization lays out its matrices by it.
"""

import numpy as np

#: The per-direction half-bandwidth of the forms (:class:`~flexarm.timestep.operators.Terms`) that
#: the compiled kernels take as a constant in their loops: that of a beam of cubic Hermite
#: elements, 4 consecutive DOFs (value and slope at two nodes) a direction. It is defined here,
#: not in the FEM (:mod:`flexarm.fem.layout` takes it from here), because the kernels are
#: compiled for it and :mod:`flexarm.timestep` imports no solver.
DIRECTION_BAND = 3
#: The half-bandwidth the compiled kernels take as a constant in their loops (the same operations
#: as with variable bounds, faster: the bounds known, numba unrolls and vectorizes them; other
#: bandwidths run the general code): two directions interleaved, unknown 2 J + d, each with
#: forms of :data:`DIRECTION_BAND`; entry (2 (J + k - p) + d, 2 J + e) is 2p + 1 from the diagonal
#: at most.
FIXED_BAND = 2 * DIRECTION_BAND + 1


def band_from_coo(rows, cols, vals, n, u):
    """The band (n, 2u + 1) of a sparse n x n matrix given by COO triplets (summed)."""
    B = np.zeros((n, 2 * u + 1))
    np.add.at(B, (cols, u + rows - cols), vals)
    return B


def band_from_dense(A):
    """The band stacks (nt, n, 2n - 1) of dense stacks A (nt, n, n): u = n - 1. Column j of A
    goes to row j from entry n - 1 - j, written through a strided view of the band."""
    nt, n, _ = A.shape
    B = np.zeros((nt, n, 2 * n - 1))
    s0, s1, s2 = B.strides
    np.lib.stride_tricks.as_strided(B[:, :, n - 1:], (nt, n, n), (s0, s1 - s2, s2))[...] = A.transpose(0, 2, 1)
    return B


def dense_from_band(B, u):
    """The dense matrices (nt, n, n) of band stacks (nt, n, 2u + 1)."""
    nt, n, _ = B.shape
    out = np.zeros((nt, n, n))
    j = np.arange(n)
    for k in range(2 * u + 1):
        i = j + k - u
        ok = (i >= 0) & (i < n)
        out[:, i[ok], j[ok]] = B[:, j[ok], k]
    return out
