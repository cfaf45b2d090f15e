"""flexarm's problem definition: the arm, its prescribed motion, the cases, the erratum
switches, the run specification and the Response. Nothing of either discretization."""

from . import cases, motion
from .cases import Case, CaseLike
from .errors import ModelWarning, NonFiniteError, ParameterError
from .formulation import CONSISTENT, PAPER, SWITCHES, Formulation
from .properties import PAPER_ARM, Arm
from .response import Response, Snapshots
from .spec import RunSpec

__all__ = ["Arm", "PAPER_ARM", "Case", "CaseLike", "Formulation", "PAPER", "CONSISTENT", "SWITCHES", "RunSpec", "Response",
           "Snapshots", "ParameterError", "NonFiniteError", "ModelWarning", "cases", "motion"]
