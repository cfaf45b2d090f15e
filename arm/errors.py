"""The two ways a run can fail, as the arm's API raises them: bad input (:class:`ParameterError`,
refused before any work) and a run gone non-finite (:class:`NonFiniteError`). They are defined
with the time-stepping machinery, which raises them too."""

from ..timestep.errors import NonFiniteError, ParameterError, checked, integer_in, nonnegative, one_of, positive

__all__ = ["ParameterError", "NonFiniteError", "checked", "integer_in", "nonnegative", "one_of", "positive"]
