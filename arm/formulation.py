"""The six erratum switches E1..E6 and their presets ``paper`` and ``consistent``."""

from __future__ import annotations

import re
from dataclasses import dataclass, fields

from .errors import ParameterError

#: What each switch changes, in the project's words (docs/theory.md section 4).
SWITCHES = {
    "E1": "moving-mass kinematics: d/dt phi(s(t)) = s' phi'(s) (Coriolis, centripetal, s'' terms)",
    "E2": "the mass's own terms in the p-q coupling K1, K2",
    "E3": "Euler force on the beam: alpha'' with factor 1, not 2, in Fp",
    "E4": "centripetal factor theta'^2 + alpha'^2 cos^2(theta) in the axial force",
    "E5": "the beam's own weight across the arm, rho A g cos(theta) Phi1 in Fq",
    "E6": "rate steps apply their impulse as a velocity jump",
}


@dataclass(frozen=True)
class Formulation:
    """The six erratum switches (:data:`SWITCHES`): True takes the consistent form, False the
    printed one. ``PAPER`` has all six False, ``CONSISTENT`` all True; build any mix with
    :meth:`parse`.

    Attributes
    ----------
    E1, E2, E3, E4, E5, E6 : bool
    """

    E1: bool = True
    E2: bool = True
    E3: bool = True
    E4: bool = True
    E5: bool = True
    E6: bool = True

    @classmethod
    def parse(cls, spec: str | Formulation) -> Formulation:
        """A Formulation from its name.

        Parameters
        ----------
        spec : str or Formulation
            ``paper``, ``consistent``, or a preset with switches flipped (``paper+E1+E4``,
            ``consistent-E5``); a Formulation passes through unchanged.

        Returns
        -------
        Formulation

        Raises
        ------
        ParameterError
            For anything else, a flip that repeats the preset (``paper-E1``) or a switch
            flipped twice (``paper+E1+E1``).

        Examples
        --------
        >>> f = Formulation.parse("paper+E1+E4")
        >>> f.E1, f.E2, f.E4
        (True, False, True)
        >>> str(f), str(Formulation.parse("consistent-E5"))
        ('paper+E1+E4', 'consistent-E5')
        >>> Formulation.parse("consistent") == CONSISTENT
        True
        """
        if isinstance(spec, cls):
            return spec
        valid = "paper or consistent, optionally followed by +En or -En (n = 1..6), e.g. paper+E1+E4"
        m = re.fullmatch(r"(paper|consistent)((?:[+-]E[1-6])*)", str(spec).strip())
        if m is None:
            raise ParameterError("formulation", spec, valid)
        preset = m.group(1) == "consistent"
        state = {f.name: preset for f in fields(cls)}
        flips = re.findall(r"([+-])(E[1-6])", m.group(2))
        names = [name for _, name in flips]
        for sign, name in flips:
            if (sign == "+") == preset:
                raise ParameterError("formulation", spec, valid + f" ({sign}{name} repeats the preset)")
            if names.count(name) > 1:
                raise ParameterError("formulation", spec, valid + f" ({name} flipped more than once)")
            state[name] = sign == "+"
        return cls(**state)

    def __str__(self) -> str:
        on = [f.name for f in fields(self) if getattr(self, f.name)]
        off = [f.name for f in fields(self) if not getattr(self, f.name)]
        if len(on) <= len(off):
            return "paper" + "".join("+" + n for n in on)
        return "consistent" + "".join("-" + n for n in off)


PAPER = Formulation(*(False,) * 6)
CONSISTENT = Formulation()
