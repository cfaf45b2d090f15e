"""The paper's assumed-mode method: cantilever modes, the matrices of Eqs. 23-24, the
central-difference scheme and its stability analysis."""

from . import basis, higher_order, matrices, stability
from .solver import frequencies, modes, run, solve
from .system import ModalSystem

__all__ = ["solve", "run", "frequencies", "modes", "ModalSystem", "basis", "higher_order", "matrices", "stability"]
