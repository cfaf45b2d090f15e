"""Where the unknowns of the coupled (v, w) system sit, and the band layout that follows.

Per direction (v or w) the unknowns are skfem's Hermite DOFs: value and slope at each node,
DOF 2i and 2i + 1 at node i. The coupled system interleaves the directions, combined index
2 * dof + d (d = 0 for v, 1 for w), so an element's eight unknowns are contiguous and every
matrix is banded with half-bandwidth 7; the clamped root's four unknowns are removed.
"""

from functools import lru_cache

import numpy as np
from scipy import sparse

from ..timestep.layout import DIRECTION_BAND, FIXED_BAND

# The bandwidths are the compiled kernels' constants (flexarm.timestep.layout), which are this
# layout's: one direction, an element spans 4 consecutive DOFs (DIRECTION_BAND = 3); the coupled
# system, 8 consecutive unknowns (HALF_BAND = 7).
HALF_BAND = FIXED_BAND
CLAMPED = 4            # v, w, v', w' at the root


def element_rows(cells):
    """The coupled index of v's four DOFs of each element (w's are one more): (len(cells), 4);
    negative at the clamped root."""
    return 4 * np.asarray(cells)[:, None] - CLAMPED + 2 * np.arange(4)[None, :]


def coupled(A, pattern, n):
    """The coupled-system band (n, 2 HALF_BAND + 1) of a per-direction matrix A and a 2 x 2
    pattern: entry (2i + d, 2j + e) = A[i, j] pattern[d, e]; root unknowns removed."""
    D = diagonals(A, DIRECTION_BAND)                              # D[k, j] = A[j + k - p, j]
    into, entry, de = _coupled_index(D.shape[1], n)
    B = np.zeros((n, 2 * HALF_BAND + 1))
    B.reshape(-1)[into] += D.reshape(-1)[entry] * np.asarray(pattern, float).reshape(-1)[de]   # each entry once
    return B


@lru_cache(maxsize=16)
def _coupled_index(n_dir, n):
    """Where :func:`coupled` puts each product: flat indices into the band (n, 2 HALF_BAND + 1),
    into the diagonals (2p + 1, n_dir) and into the 2 x 2 pattern, of the entries in the band."""
    p = DIRECTION_BAND
    k, j, d, e = np.meshgrid(np.arange(2 * p + 1), np.arange(n_dir), np.arange(2), np.arange(2), indexing="ij")
    rows, cols = 2 * (j + k - p) + d - CLAMPED, 2 * j + e - CLAMPED
    keep = (rows >= 0) & (rows < n) & (cols >= 0) & (cols < n)
    into = cols * (2 * HALF_BAND + 1) + HALF_BAND + rows - cols
    return into[keep], (k * n_dir + j)[keep], (2 * d + e)[keep]


def coupled_vector(b, direction):
    """A per-direction load vector (n_dir,) on direction 0 (v) or 1 (w) of the coupled system: (n,)."""
    out = np.zeros(2 * len(b))
    out[direction::2] = b
    return out[CLAMPED:]


@lru_cache(maxsize=16)
def local_index(n_elements, width):
    """Where element e's coupled matrix goes in a band (n, width) holding the band in its
    last 2 HALF_BAND + 1 columns: flat indices (n_elements, 64) of the entries (a, b, d, e),
    a, b the element's DOFs per direction and d, e the directions, in that order: entry
    (2a + d, 2b + e) of the 8 x 8 matrix. The clamped root's entries all go to position
    [0, 0], which no band operation reads."""
    a, b, d, e = np.meshgrid(*[np.arange(k) for k in (4, 4, 2, 2)], indexing="ij")
    first = 4 * np.arange(n_elements)[:, None, None, None, None] - CLAMPED
    rows, cols = first + 2 * a + d, first + 2 * b + e
    flat = cols * width + (width - 1 - HALF_BAND) + rows - cols
    return np.where((rows >= 0) & (cols >= 0), flat, 0).reshape(n_elements, 64)


def diagonals(A, p):
    """A per-direction matrix A (sparse, n_dir x n_dir, half-bandwidth <= p) by diagonals:
    (2p + 1, n_dir), entry [k, j] = A[j + k - p, j] (zero outside the matrix)."""
    A = sparse.coo_matrix(A)
    if A.nnz and np.max(np.abs(A.row - A.col)) > p:
        raise ValueError(f"the matrix is wider than the half-bandwidth {p}")
    out = np.zeros((2 * p + 1, A.shape[1]))
    np.add.at(out, (A.row - A.col + p, A.col), A.data)
    return out
