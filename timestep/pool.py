"""A pool of arrays reused from one batch of times to the next."""

import numpy as np


class Pool:
    """Arrays handed back by finished blocks and batches, reused by the next ones (a reused
    array is still in cache; freeing and reallocating large ones costs page faults). It keeps
    the ``keep`` most recently returned."""

    def __init__(self, keep=8):
        self.free, self.keep = [], keep

    def take(self, shape):
        """An array of ``shape`` (uninitialised): a returned one if there is one, else new."""
        for i in range(len(self.free) - 1, -1, -1):
            if self.free[i].shape == shape:
                return self.free.pop(i)
        return np.empty(shape)

    def give(self, arrays):
        """Return arrays (or views: their base is kept) for reuse."""
        self.free.extend(a if a.base is None else a.base for a in arrays)
        del self.free[:-self.keep]
