"""A third, geometrically exact opinion: the arm in Exudyn's flexible multibody dynamics (the
optional extra ``flexarm[exudyn]``). It takes the same cases and returns the same Response as
:mod:`flexarm.modal` and :mod:`flexarm.fem`, but shares none of their equations: it models the
consistent physics without linearizing it, so where it departs from them the linear model
itself stops being right."""

from .model import axes, build
from .solver import run, solve

__all__ = ["solve", "run", "build", "axes"]
