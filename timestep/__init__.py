"""Time stepping for ``M(t) x'' + C(t) x' + K(t) x + F(t) = 0``, knowing nothing of the arm.

:mod:`~flexarm.timestep.operators` (the coefficients at a batch of times, dense and paired),
:mod:`~flexarm.timestep.layout` (band storage, and the bandwidths the kernels compile as
constants), :mod:`~flexarm.timestep.banded` (operators on band storage),
:mod:`~flexarm.timestep.schemes` (central difference, Newmark, generalized-alpha),
:mod:`~flexarm.timestep.driver` (the time grid, breaks, velocity jumps and kernels),
:mod:`~flexarm.timestep.budget` (how much memory a run holds at a time),
:mod:`~flexarm.timestep.kernels` (the compiled time loops, numba; imported on first use),
:mod:`~flexarm.timestep.frozen` (frozen-time frequencies and the central-difference limit).
"""

from . import banded, budget, driver, frozen, layout, operators, schemes
from .driver import System, integrate
from .errors import NonFiniteError, ParameterError
from .operators import DenseOps, Operators, PairedOps
from .schemes import INTEGRATORS, Scheme

__all__ = ["System", "integrate", "Operators", "DenseOps", "PairedOps", "Scheme", "INTEGRATORS",
           "ParameterError", "NonFiniteError", "banded", "budget", "driver", "frozen", "layout", "operators",
           "schemes"]
