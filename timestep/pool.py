"""A pool of arrays reused from one batch of times to the next."""

import threading

import numpy as np


class Pool:
    """Arrays handed back by finished blocks and batches, reused by the next ones (a reused
    array is still in cache; freeing and reallocating large ones costs page faults). It keeps
    the ``keep`` most recently returned. Safe for threads (the driver forms a chunk's operators
    while the chunk before steps)."""

    def __init__(self, keep=8):
        self.free, self.keep, self._lock = [], keep, threading.Lock()

    def take(self, shape):
        """An array of ``shape`` (uninitialised): a returned one if there is one, else new."""
        with self._lock:
            for i in range(len(self.free) - 1, -1, -1):
                if self.free[i].shape == shape:
                    return self.free.pop(i)
        return np.empty(shape)

    def give(self, arrays):
        """Return arrays (or views: their base is kept) for reuse."""
        with self._lock:
            self.free.extend(a if a.base is None else a.base for a in arrays)
            del self.free[:-self.keep]
