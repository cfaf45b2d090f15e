"""The FEM's operators formed from their terms: the assembled bands of the weak forms times
their coefficients, the mass's share of the axial force (a prefix of a band) and the
element matrices at the mass, summed into the bands of :mod:`flexarm.timestep.banded`.
"""

from dataclasses import dataclass

import numpy as np

from ..timestep.banded import BandedOps
from ..timestep.budget import BLOCK_BYTES
from ..timestep.operators import Terms
from ..timestep.pool import Pool
from .layout import CLAMPED


@dataclass(frozen=True)
class Distributed:
    """The distributed terms of one operator: ``sum_p coefs[:, p] bands[p]``.

    coefs: (nt, P), the terms' coefficients at each time; bands: (P, n, 2u + 1), the
    assembled band of each term's form and pattern, constant in time.
    """

    coefs: np.ndarray
    bands: np.ndarray


@dataclass(frozen=True)
class Prefix:
    """The mass's share of the axial force on the whole elements left of it, a term of K:
    ``coef[t]`` times the band's first ``columns[t]`` matrix columns (rows of the band
    storage), the others zero. columns, coef: (nt,); band: (n, 2u + 1)."""

    columns: np.ndarray
    coef: np.ndarray
    band: np.ndarray


@dataclass(frozen=True)
class Forms:
    """The distributed terms of M, C and K by form, as the compiled kernels read them
    (:class:`~flexarm.timestep.operators.Terms`): ``forms[f]`` (2p + 1, n_dir) form f's
    per-direction matrix by diagonals, ``coef[t, op, f]`` (nt, 3, nf, 2, 2) the sum of op's terms
    on form f, each its coefficient times its pattern (rows the equation's direction, columns the
    unknown's), op 0, 1, 2 for M, C, K, and ``limit[t, f]`` (nt, nf) the per-direction columns
    where form f acts (all but for the mass's share of the axial force on [0, s])."""

    forms: np.ndarray
    coef: np.ndarray
    limit: np.ndarray


@dataclass(frozen=True)
class ElementTerms:
    """The terms local to the element holding the mass: per time, products of its Hermite
    functions (or their derivatives) at the mass, and their weights in each operator.

    outer: (nt, P, 16), entry [t, p, (a, b)] of product p, a and b the element's DOFs per
    direction (test, trial); weights: (nt, 3, P, 4), entry [t, op, p, (d, e)], op 0, 1, 2 for
    M, C, K and d, e the directions; the element matrix of op holds sum_p outer weights at entry
    (2a + d, 2b + e). cells: (nt,); index: ``index(width) -> (n_elements, 64)``, where each
    entry goes in a band of that width (:func:`flexarm.fem.layout.local_index`).
    """

    outer: np.ndarray
    weights: np.ndarray
    cells: np.ndarray
    index: object

    def matrices(self, op, a, b):
        """op's ('M', 'C' or 'K') element matrices at times a:b, (b - a, 16, 4): [t, (a, b), (d, e)]."""
        return np.matmul(self.outer[a:b].transpose(0, 2, 1), self.weights[a:b, "MCK".index(op)])

    def blocks(self, a, b):
        """The element matrices at times a:b as dense blocks (b - a, 3, 8, 8), entry (2a + d, 2b + e),
        compiled (:func:`~flexarm.fem.kernels.element_blocks`)."""
        from .kernels import element_blocks
        out = np.empty((b - a, 3, 8, 8))
        element_blocks(np.ascontiguousarray(self.outer[a:b]), np.ascontiguousarray(self.weights[a:b]), out)
        return out


class FormedOps(BandedOps):
    """Banded operators whose M, C, K and their combinations are formed on demand from terms:
    ``{op: Distributed}``, a :class:`Prefix` (in K) and :class:`ElementTerms`; the compiled
    kernels read them as :meth:`terms` (with ``forms``, :class:`Forms`) and form each time's
    matrices themselves.

    For the numpy kernels, a time's matrices are formed with those of its block of times, one matrix product per
    run of times in one element and one scatter, sized to stay in cache until the steps use
    them (:data:`BLOCK_BYTES`). What a time's :class:`~flexarm.timestep.banded.BandedStep`
    hands out (its bands, its solver's factors) is a view of the block: valid until a time of
    another block of the same matrix is used, or :meth:`release`; the schemes use each at once.
    """

    def __init__(self, distributed, prefix, elements, F, u, pool=None, forms=None):
        super().__init__(None, None, None, F, u)          # the bands are formed by matrix()
        self._distributed, self._prefix, self._elements, self._forms = distributed, prefix, elements, forms
        self._blocks, self._cache = {}, {}
        self._pool = pool if pool is not None else Pool()
        n = F.shape[1]
        self.numpy_block = int(np.clip(BLOCK_BYTES // (8 * n * (3 * (2 * u + 1) + 3 * u + 1)), 1, 128))

    def release(self):
        """Hand this batch's matrices back to the pool for the next batch; the ops is unusable after."""
        self._pool.give([a for a in self._bands.values() if a is not None] + [a for _, a in self._blocks.values()])
        self._bands, self._blocks, self._pivots = dict.fromkeys("MCK"), {}, {}

    def _pieces(self, used, width):
        """The pieces of ops ``used``, padded to the width: (P, n * width), with one more row
        for K's prefix term, which :meth:`_form` rewrites for each run of times."""
        key = (used, width)
        if key not in self._cache:
            pieces = np.concatenate([self._distributed[op].bands for op in used])
            rows = max(2, len(pieces) + ("K" in used))     # matmul over an inner dimension of 1 is slow
            padded = np.zeros((rows, self.n, width))
            padded[:len(pieces), :, width - (2 * self.u + 1):] = pieces
            self._cache[key] = padded.reshape(rows, -1)
            band = np.zeros((self.n, width))
            band[:, width - (2 * self.u + 1):] = self._prefix.band
            self._cache["prefix", width] = band.reshape(-1)
        return self._cache[key]

    def _form(self, weights, width, a, b):
        """sum_op weights[op] op at times a:b, as bands (b - a, n, width) with the band in the
        last 2u + 1 columns."""
        used = tuple(op for op in "MCK" if weights.get(op))
        pieces, nb, n = self._pieces(used, width), b - a, self.n
        coefs = [weights[op] * self._distributed[op].coefs[a:b] for op in used]
        out = self._pool.take((self.numpy_block if nb <= self.numpy_block else nb, n, width))[:nb]   # one shape per width
        flat = out.reshape(nb, n * width)
        if "K" in used:                 # the prefix band's first columns, run by run of one element
            columns, coef = self._prefix.columns, self._prefix.coef
            coefs = np.concatenate(coefs + [weights["K"] * coef[a:b, None]], axis=1)
            prefix, columns = self._cache["prefix", width], columns[a:b] * width
            starts = [0] + list(np.flatnonzero(columns[1:] != columns[:-1]) + 1)
            for r0, r1 in zip(starts, starts[1:] + [nb]):
                c = columns[r0]
                pieces[-1, :c] = prefix[:c]
                pieces[-1, c:] = 0.0
                np.matmul(coefs[r0:r1], pieces, out=flat[r0:r1])
        else:
            coefs = np.concatenate(coefs + [np.zeros((nb, len(pieces) - sum(c.shape[1] for c in coefs)))], axis=1)
            np.matmul(coefs, pieces, out=flat)
        elements = self._elements
        local = sum(weights[op] * elements.matrices(op, a, b) for op in used)
        index = elements.index(width)[elements.cells[a:b]] + (n * width) * np.arange(nb)[:, None]
        out.reshape(-1)[index] += local.reshape(nb, 64)      # repeated only at the unread [0, 0]
        return out

    def matrix(self, op):
        """M, C or K of the whole batch (nt, n, 2u + 1), formed on first use."""
        if self._bands[op] is None:
            self._bands[op] = self._form({op: 1.0}, 2 * self.u + 1, 0, len(self))
        return self._bands[op]

    def terms(self, a, b):
        """The terms at times a:b as the compiled kernels form them (:class:`~flexarm.timestep.operators.Terms`):
        the forms with their coefficients (:class:`Forms`), and the element matrices at the mass
        as dense 8 x 8 blocks at the element's first unknown."""
        forms, elements = self._forms, self._elements
        return Terms(np.zeros((0, 3, self.n, 2 * self.u + 1)), forms.forms, np.ascontiguousarray(forms.coef[a:b]),
                     np.ascontiguousarray(forms.limit[a:b]), elements.blocks(a, b),
                     np.ascontiguousarray(4 * elements.cells[a:b] - CLAMPED, np.int64), CLAMPED,
                     np.ascontiguousarray(self.F[a:b], float))

    def factorize(self, a_m, a_c, a_k):
        if len(self) == 1:                          # one time: its block is the batch
            return self.at(0).factorize(a_m, a_c, a_k)
        return self[:].factorize(a_m, a_c, a_k)     # on whole-batch matrices: a block serves one time at a time

    def _at(self, key, t):
        """Time t of matrix key: an op ('M', 'C' or 'K', band (n, 2u + 1)) or a combination
        (a_m, a_c, a_k) laid out for dgbtrf (n, 3u + 1); its block is formed when first needed."""
        first, array = self._blocks.get(key, _NO_BLOCK)
        if not first <= t < first + len(array):
            first, array = self._block(key, t)
        return array[t - first]

    def band(self, op, t):
        return self._at(op, t)

    def lu_band(self, key, t):
        return self._at(key, t)

    def _block(self, key, t):
        """Form the block of times holding t of matrix key (the previous block of the same
        matrix goes back to the pool): (first time, array)."""
        _, array = self._blocks.pop(key, (0, None))
        if array is not None:
            self._pool.give([array])
        if isinstance(key, str):
            weights, width = {key: 1.0}, 2 * self.u + 1
        else:
            weights, width = dict(zip("MCK", key)), 3 * self.u + 1
        first = t - t % self.numpy_block
        block = self._blocks[key] = (first, self._form(weights, width, first, min(first + self.numpy_block, len(self))))
        self._pivots.pop(key, None)
        return block


_NO_BLOCK = (0, ())


