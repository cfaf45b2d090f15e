"""What both discretizations share once they can evaluate their coefficients.

A discretization subclasses :class:`ArmSystem` and implements :meth:`ArmSystem.coefficients`
(its operators for a batch of kinematics, :mod:`flexarm.timestep.operators`) and
:meth:`ArmSystem.observe`. This base turns them into what the driver
(:mod:`flexarm.timestep.driver`) needs: coefficients at times, the breaks of the motion, the
velocity jumps of rate steps (E6), the starting states and the frozen-time analysis.
"""

import numpy as np

from ..timestep import frozen
from ..timestep.driver import System, grid
from .errors import checked, one_of
from .formulation import Formulation

MOVING = ("mass", "load")
#: Steps across each cosine ramp at least, whatever dt: its acceleration is a half sine, which
#: one step across the ramp does not see at all. Measured on case3, 5 modes, Newmark, dt = 1e-3,
#: ramps of 1 and 10 ms, against 256 steps: 16 steps 2.8e-3, 32 steps 7e-4 of the peak tip
#: deflection (second order), so 32 keeps a ramp's own error under 0.1 %.
RAMP_STEPS = 32


class ArmSystem(System):
    """A case discretized: ``M(t) x'' + C(t) x' + K(t) x + F(t) = 0`` with n_dof unknowns.

    Parameters
    ----------
    case : Case
    formulation : str or Formulation
        See :meth:`Formulation.parse`.
    moving : {'mass', 'load'}
        The moving mass, or its weight alone (a moving load).

    Attributes
    ----------
    resolution : str
        The discretization in words ("5 modes"), for messages; set by the subclass.
    limit_scaling : str
        How central difference's stable step shrinks with the resolution, for messages.
    """

    resolution = ""
    limit_scaling = ""

    def __init__(self, case, formulation="consistent", moving="mass"):
        self.case = case
        self.formulation = Formulation.parse(formulation)
        self.moving = one_of("moving", moving, MOVING)
        self.breaks = case.motion.breaks
        self.jump_times = tuple(case.motion.rate_steps) if self.formulation.E6 else ()
        self.min_steps = tuple((a, b, RAMP_STEPS) for a, b in case.motion.ramp_intervals)

    def coefficients(self, kin):
        """The operators at the kinematics ``kin`` (a :class:`~flexarm.arm.motion.Kinematics`
        of nt times): M, C, K (n_dof x n_dof) and F (n_dof,) at each time.

        The subclass's discretization of docs/theory.md section 3 for this case, formulation
        and moving model. Every coefficient must be linear in the motion's second derivatives
        (:meth:`velocity_jump` relies on it).
        """
        raise NotImplementedError

    def observe(self, t, left, X):
        """Tip v, tip w, v and w under the mass (m) for displacements X (nt, n_dof) at times t
        (nt,), ``left`` as in :meth:`operators`: shape (nt, 4)."""
        raise NotImplementedError

    def operators(self, t, left=None):
        """Coefficients at times t (nt,), one-sided where ``left`` says (docs/theory.md 5)."""
        return self.coefficients(self.case.motion.evaluate(t, left))

    def velocity_jump(self, t, x):
        """The velocity jump (n_dof,) of the rate step at t (docs/theory.md 5.3), x of shape (n_dof,).

        The coefficients are linear in the second derivatives of the motion, so
        K_a x + F_a etc. are differences of two evaluations: accelerations set to the
        step sizes, and to zero. M [x'] = -(sum of d (K_d x + F_d)).
        """
        d_s, d_alpha, d_theta = self.case.motion.rate_steps[t]
        kin = self.case.motion.evaluate([t]).at_rest()
        with_step = self.coefficients(kin.replace(dds=np.array([d_s]), ddalpha=np.array([d_alpha]),
                                                  ddtheta=np.array([d_theta])))
        at_rest = self.coefficients(kin)
        x = np.asarray(x, float)[None, :, None]
        impulse = with_step.residual(x) - at_rest.residual(x)
        return -with_step.factorize(1.0, 0.0, 0.0)(impulse)[0, :, 0]

    def static_state(self, t=0.0):
        """Static equilibrium under gravity at the pose of time t, all rates zero: K x = -F."""
        ops = self.coefficients(self.case.motion.evaluate([t]).at_rest())
        return ops.factorize(0.0, 0.0, 1.0)(-ops.force(1.0))[0, :, 0]

    def initial_state(self):
        """(x0, v0) for the case's ``start``: straight (the paper's) or static, at rest."""
        x0 = self.static_state() if self.case.start == "static" else np.zeros(self.n_dof)
        return x0, np.zeros(self.n_dof)

    def frequencies(self, t):
        """Frozen-time natural frequencies (rad/s) at time t (the limit from after t at a
        break), gyroscopic terms included: shape (n_dof,), ascending."""
        t = checked("t", t, lambda v: 0.0 <= v <= self.case.t_end, f"0 <= t <= t_end = {self.case.t_end:g} s")
        return frozen.frequencies(self.operators([t]))[0]

    def highest_frequency(self, dt):
        """The highest frequency (rad/s) of the symmetric pencil over a run with steps <= dt:
        at both ends of every segment and 16 times between (:func:`frozen.highest_frequency`)."""
        t, left = [], []
        for _, tk in grid(self.case.t_end, dt, self.breaks, self.min_steps):
            t += list(np.linspace(tk[0], tk[-1], 18))
            left += [False] * 17 + [True]
        return float(np.max(frozen.highest_frequency(self.operators(np.array(t), np.array(left)))))
