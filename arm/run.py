"""Run a discretized case into a Response: what every solver's ``solve`` shares."""

from ..timestep.driver import integrate
from ..timestep.frozen import check_central_difference
from .response import Response


def run(spec, system, scheme=None, observe=None, kernel="auto"):
    """Integrate a discretized case and return its Response.

    Parameters
    ----------
    spec : RunSpec
        The run; it becomes ``Response.params``.
    system : ArmSystem
        ``spec.case`` discretized as the spec says.
    scheme : Scheme, optional
        Default: ``spec.scheme()``. An explicit scheme's time step is checked first against
        the system's stability limit (before any work).
    observe : callable, optional
        What to keep of each step (:func:`flexarm.timestep.driver.integrate`); default the
        system's own, the tip and under-the-mass deflections.
    kernel : {'auto', 'transition', 'direct'}

    Returns
    -------
    Response
    """
    scheme = spec.scheme() if scheme is None else scheme
    if scheme.explicit:
        check_central_difference(spec.dt, system.highest_frequency(spec.dt), system.resolution, system.limit_scaling)
    x0, v0 = system.initial_state()
    t, Y = integrate(system, spec.case.t_end, spec.dt, x0, v0, scheme, observe or system.observe, kernel)
    return Response(t, *Y.T, params=spec)
