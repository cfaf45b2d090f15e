"""The two ways a run can fail, as the arm's API raises them: bad input (:class:`ParameterError`,
refused before any work) and a run gone non-finite (:class:`NonFiniteError`), both defined with
the time-stepping machinery, which raises them too; and the warning of a run that completed
outside the model's range (:class:`ModelWarning`)."""

from ..timestep.errors import NonFiniteError, ParameterError, checked, integer_in, one_of, positive

__all__ = ["ParameterError", "NonFiniteError", "ModelWarning", "checked", "integer_in", "one_of", "positive"]


class ModelWarning(UserWarning):
    """A run was computed but lies outside what the model or the time step can describe
    (deflections past the small-deflection range, a step too coarse for the arm's lowest mode)."""
