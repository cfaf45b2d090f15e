"""An independent scikit-fem discretization of the arm: Hermite beam elements (value and slope
DOFs) for v and w, weak forms in the rotating frame's own terms, the moving mass as point
terms, the arm's own properties (docs/theory.md section 9: hub radius, tip body on the tip node's
DOFs, damping) as terms of their own. It shares only the problem definition, the integrators and
the Response with modal."""

from ..arm.response import Snapshots
from . import forms, higher_order, layout, points
from .mesh import Mesh
from .solver import frequencies, modes, run, solve
from .system import FemSystem
from .terms import weak_form
from .xdmf import write_xdmf

__all__ = ["solve", "run", "frequencies", "modes", "FemSystem", "Mesh", "Snapshots", "weak_form", "write_xdmf", "forms",
           "layout", "points", "higher_order"]
