"""The two ways a run can fail: bad input (refused before any work) and a run gone non-finite,
and the checks that refuse bad input with a message naming the parameter and its valid range."""

import math
import numbers


class ParameterError(ValueError):
    """A parameter is outside its valid range; the message names it, its value and the range."""

    def __init__(self, name, value, valid):
        self.name, self.value, self.valid = name, value, valid
        super().__init__(f"{name} = {value!r} is invalid: valid is {valid}")

    def __reduce__(self):                      # it crosses to another process whole (a sweep's worker)
        return type(self), (self.name, self.value, self.valid)


class NonFiniteError(ArithmeticError):
    """The state went non-finite; ``t`` is the first time (s) at which it did."""

    def __init__(self, t, why):
        self.t, self.why = t, why
        super().__init__(f"the run went non-finite at t = {t:.6g} s: {why}")

    def __reduce__(self):
        return type(self), (self.t, self.why)


def positive(name, value, unit=""):
    """Return ``float(value)`` if it is finite and > 0, else raise ParameterError."""
    return checked(name, value, lambda v: v > 0, f"a finite number > 0{unit}")


def one_of(name, value, choices):
    """Return ``value`` if it is one of ``choices``, else raise ParameterError."""
    if value not in choices:
        raise ParameterError(name, value, "one of " + ", ".join(map(str, choices)))
    return value


def integer_in(name, value, low, high, why=""):
    """Return ``int(value)`` if it is an integer (not a bool) in [low, high], else raise
    ParameterError (``why``: the reason for the range, added to the message)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= value <= high:
        raise ParameterError(name, value, f"an integer from {low} to {high}" + (f" ({why})" if why else ""))
    return int(value)


def checked(name, value, ok, valid):
    """Return ``float(value)`` if it is a finite number (not a bool) with ``ok(value)``, else raise
    ParameterError with ``valid`` as the valid range."""
    if isinstance(value, (str, bytes)):
        raise ParameterError(name, value, valid)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, valid) from None
    if isinstance(value, bool) or not math.isfinite(v) or not ok(v):
        raise ParameterError(name, value, valid)
    return v
