"""flexarm: the dynamics of a flexible arm turning in two planes while a mass slides along it.

It implements the assumed-mode method of L. Zhao, "Dynamic response of a space flexible arm
with a moving mass", J. Vibroengineering 25(3), 2023 (:mod:`flexarm.modal`), checks it with
an independent Hermite-beam FEM (:mod:`flexarm.fem`), and carries two formulations of the
equations, the paper's as printed and a consistent one, switchable erratum by erratum.

    >>> import flexarm
    >>> spec = flexarm.arm.RunSpec("case5", "fem", n_elements=4, dt=0.01)
    >>> response = flexarm.run(spec)
    >>> response.params is spec, response.tip_w.shape
    (True, (1201,))

Subpackages: :mod:`~flexarm.arm` (the problem), :mod:`~flexarm.timestep` (time stepping),
:mod:`~flexarm.modal`, :mod:`~flexarm.fem`, :mod:`~flexarm.compare`. They are imported on
first use, so ``import flexarm`` stays cheap.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import time
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:                       # what __getattr__ imports on first use, for type checkers
    from . import arm, compare, fem, modal, multibody, timestep
    from .arm import Response, RunSpec

__version__ = "0.1.0"
__all__ = ["arm", "timestep", "modal", "fem", "multibody", "compare", "run", "__version__"]
_SUBPACKAGES = ("arm", "timestep", "modal", "fem", "multibody", "compare")


def run(spec: RunSpec, **options: Any) -> Response:
    """Run a run specification with its solver (its record, :mod:`flexarm.arm.solvers`).

    Parameters
    ----------
    spec : flexarm.arm.RunSpec
    **options
        For the solver's ``run``: ``kernel``, ``progress``, ``every``; for fem also ``snapshots``.

    Returns
    -------
    flexarm.arm.Response
        Its ``params`` is ``spec``; its ``wall_time`` the seconds the run took, setting up included.

    Raises
    ------
    ParameterError
        Before any work: ``spec`` is not a RunSpec, or an option is not the solver's.
    flexarm.arm.solvers.SolverError
        A solver that is not flexarm's raised an error of its own, or any solver returned
        something other than a Response of the run (the solver named).
    """
    from .arm import NonFiniteError, ParameterError, RunSpec, solvers
    if not isinstance(spec, RunSpec):
        raise ParameterError("spec", spec, "a flexarm.arm.RunSpec (e.g. RunSpec('case3', 'fem'))")
    solver = solvers.get(spec.solver)
    solver_run = solver.load("run")
    parameters = inspect.signature(solver_run).parameters
    known = [p for p in parameters if p != "spec"]
    if not any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
        for name in options:
            if name not in known:
                raise ParameterError(name, options[name], f"unset with solver {spec.solver} (its options: "
                                     f"{', '.join(known)})")
    start = time.perf_counter()
    try:
        response = solver_run(spec, **options)
    except (ParameterError, NonFiniteError, solvers.SolverError, MemoryError, OSError):
        raise
    except Exception as e:
        if solver.builtin:
            raise
        raise solvers.SolverError(f"solver {solver.name} ({solver.origin}) failed: {type(e).__name__}: {e}") from e
    solvers.check_response(solver, spec, response)
    return dataclasses.replace(response, wall_time=time.perf_counter() - start)


def __getattr__(name: str) -> Any:
    if name in _SUBPACKAGES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SUBPACKAGES))
