"""The comparison layer: for now the figures (:mod:`~flexarm.compare.plots`) and the agreement
thresholds between the two discretizations (:mod:`~flexarm.compare.thresholds`); the studies
that run both solvers (sweeps, convergence, errata) are built here on them.
"""
