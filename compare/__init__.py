"""The comparison layer: many runs (:func:`sweep`, cached on disk), error measures, the studies
that run both solvers (convergence, agreement, errata, the paper's findings) as tables, and
their figures.
"""

from .sweep import planned, sweep

__all__ = ["planned", "sweep"]
