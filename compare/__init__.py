"""Runs both discretizations, measures their agreement and convergence, and draws the figures.

compare is the one layer that imports both :mod:`flexarm.modal` and :mod:`flexarm.fem`.
"""
