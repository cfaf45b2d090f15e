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
from .errors import NonFiniteError, checked, one_of
from .formulation import Formulation
# the protocol of the terms beyond first order
from .terms import ORDERS, TERMS, check_order, default_fixed_point, terms_of

__all__ = ["ArmSystem", "MOVING", "ORDERS", "TERMS", "check_order", "terms_of", "STATIC_TOL", "STATIC_PASSES",
           "RAMP_STEPS"]

MOVING = ("mass", "load")
#: The third-order static start iterates z <- -K^-1 (F + C(z)) to this relative change. Each pass
#: shrinks the change about 3e-4 times (case5), down to the round-off of C: on the FEM mesh its
#: curvatures' cancellation leaves changes of up to 5e-11 (128 elements) and 5e-10 (512) of the sag.
STATIC_TOL, STATIC_PASSES = 1e-8, 100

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
    order : {1, 2, 3}
        The order in the deflections (:data:`ORDERS`); 2 and 3 need the consistent formulation,
        3 also EI_y = EI_z.
    axial_inertia : bool, optional
        Term A: the moving mass's axial inertia ``m s''`` compresses [0, s] (the mass tied to the
        material point) instead of reacting at the root. Default: on at order >= 2, off at 1.

    Attributes
    ----------
    resolution : str
        The discretization in words ("5 modes"), for messages; set by the subclass.
    limit_scaling : str
        How central difference's stable step shrinks with the resolution, for messages.
    """

    resolution = ""
    limit_scaling = ""

    def __init__(self, case, formulation="consistent", moving="mass", order=1, axial_inertia=None, fixed_point=None):
        self.case = case
        self.formulation = Formulation.parse(formulation)
        self.moving = one_of("moving", moving, MOVING)
        self.order = check_order(order, self.formulation, case.arm)
        self.axial_inertia = self.order >= 2 if axial_inertia is None else bool(axial_inertia)
        self.terms = terms_of(self.order)
        if fixed_point is None:
            fixed_point = default_fixed_point(self.order, case.arm)
        check_order(self.order, self.formulation, case.arm, fixed_point=bool(fixed_point))
        self.lagged, self.fixed_point = self.order >= 2, bool(fixed_point)
        self.breaks = case.motion.breaks
        self.jump_times = tuple(case.motion.rate_steps) if self.formulation.E6 else ()
        self.min_steps = (tuple((a, b, RAMP_STEPS) for a, b in case.motion.ramp_intervals)
                          + case.motion.min_steps)          # the ramps', and each move's own count

    def coefficients(self, kin):
        """The operators at the kinematics ``kin`` (a :class:`~flexarm.arm.motion.Kinematics`
        of nt times): M, C, K (n_dof x n_dof) and F (n_dof,) at each time.

        The subclass's discretization of docs/theory.md section 3 for this case, formulation
        and moving model. Every coefficient must be linear in the motion's second derivatives
        (:meth:`velocity_jump` relies on it).
        """
        raise NotImplementedError

    def nonlinear(self, kin):
        """The terms beyond first order (docs/theory.md 8.3-8.4) for the kinematics ``kin`` of
        nt times, or None at order 1.

        Returns
        -------
        force : callable or None
            ``force(i, x, v, a) -> Q (n_dof,)``: the generalized force of :attr:`terms` at time
            i of ``kin`` for the state x, v, a (n_dof,) each, on the side of F (the equations
            are ``M a + C v + K x + F + Q = 0``); ``a`` enters only through C3.
        """
        return None

    def stiffness(self, kin):
        """The tangent of the stiff part of :meth:`nonlinear` (C1, the curvature's, at order 3),
        for the kinematics ``kin``: None, or ``stiffness(i, x) -> (B, B x)`` with B the band
        (n_dof, 2u + 1) of :meth:`~flexarm.timestep.operators.Operators.stacks`. Lagged, C1's
        EI-scaled stiffness would be explicit on the highest modes (on the FEM mesh, unstable
        past dt of about 1e-4 s at 32 elements); the step solves it implicitly, linearized."""
        return None

    def extra(self, t, left):
        """:meth:`nonlinear` at times t (the driver's view)."""
        return self.nonlinear(self.kinematics(t, left))

    def extra_stiffness(self, t, left):
        """:meth:`stiffness` at times t (the driver's view)."""
        return self.stiffness(self.kinematics(t, left)) if "C1" in self.terms else None

    def kinematics(self, t, left=None):
        """The motion at times t (nt,), ``left`` as in :meth:`operators`: the case's
        :meth:`~flexarm.arm.motion.Motion.evaluate`, the last two calls' kept (the driver observes
        an implicit scheme's steps at the times whose coefficients it has just evaluated, while it
        evaluates the next chunk's)."""
        t = np.asarray(t, float)
        left = np.zeros(t.shape, bool) if left is None else np.asarray(left, bool)
        recent = self._recent_kinematics
        for times, sides, kin in recent:
            if np.array_equal(times, t) and np.array_equal(sides, left):
                return kin
        kin = self.case.motion.evaluate(t, left)
        self._recent_kinematics = ((t.copy(), left.copy(), kin),) + recent[:1]    # one assignment: safe for threads
        return kin

    _recent_kinematics: tuple = ()

    def observe(self, t, left, X):
        """Tip v, tip w, v and w under the mass (m) for displacements X (nt, n_dof) at times t
        (nt,), ``left`` as in :meth:`operators`: shape (nt, 4)."""
        raise NotImplementedError

    def operators(self, t, left=None):
        """Coefficients at times t (nt,), one-sided where ``left`` says (docs/theory.md 5)."""
        return self.coefficients(self.kinematics(t, left))

    def velocity_jump(self, t, x):
        """The velocity jump (n_dof,) of the rate step at t (docs/theory.md 5.3), x of shape (n_dof,).

        The coefficients are linear in the second derivatives of the motion, so
        K_a x + F_a etc. are differences of two evaluations: accelerations set to the
        step sizes, and to zero. M [x'] = -(sum of d (K_d x + F_d)).
        """
        d_s, d_alpha, d_theta = self.case.motion.rate_steps[t]
        kin = self.case.motion.evaluate([t]).at_rest()
        step_kin = kin.replace(dds=np.array([d_s]), ddalpha=np.array([d_alpha]), ddtheta=np.array([d_theta]))
        with_step = self.coefficients(step_kin)
        at_rest = self.coefficients(kin)
        x = np.asarray(x, float)
        impulse = (with_step.residual(x[None, :, None]) - at_rest.residual(x[None, :, None]))[0, :, 0]
        if self.order >= 2:     # Q is linear in the accelerations too, its factors depend on x alone (8.5 step 4)
            zero = np.zeros_like(x)
            impulse = impulse + self.nonlinear(step_kin)(0, x, zero, zero) - self.nonlinear(kin)(0, x, zero, zero)
        return -with_step.factorize(1.0, 0.0, 0.0)(impulse[None, :, None])[0, :, 0]

    def static_state(self, t=0.0):
        """Static equilibrium under gravity at the pose of time t, all rates zero: K x = -F; at
        order 3, K x + F + C(x) = 0 by the fixed point x <- -K^-1 (F + C(x)) from the linear sag
        (docs/theory.md 8.5 step 1; at rest the second-order terms vanish)."""
        kin = self.case.motion.evaluate([t]).at_rest()
        ops = self.coefficients(kin)
        solve, F = ops.factorize(0.0, 0.0, 1.0), ops.force(1.0)[0, :, 0]
        x = solve(-F[None, :, None])[0, :, 0]
        if self.order < 3:
            return x
        force, zero = self.nonlinear(kin), np.zeros_like(x)
        for _ in range(STATIC_PASSES):
            x_new = solve(-(F + force(0, x, zero, zero))[None, :, None])[0, :, 0]
            change, x = np.max(np.abs(x_new - x)), x_new
            if change <= STATIC_TOL * np.max(np.abs(x)):
                return x
        raise NonFiniteError(t, f"the third-order static start did not converge in {STATIC_PASSES} passes "
                             f"(last change {change:.3g} m): the sag is too large for the model")

    def initial_state(self):
        """(x0, v0) for the case's ``start``: straight (the paper's) or static, at rest."""
        x0 = self.static_state() if self.case.start == "static" else np.zeros(self.n_dof)
        return x0, np.zeros(self.n_dof)

    def frequencies(self, t):
        """Frozen-time frequencies (rad/s) at time t (the limit from after t at a break),
        gyroscopic terms included: the damped frequencies ``|Im l|`` of :func:`frozen.frequencies`,
        shape (n_dof,), ascending; 0 marks a mode that does not oscillate. Undamped with the mass
        at rest on the arm they are the natural frequencies; :meth:`modes` gives both."""
        return frozen.frequencies(self.operators([self._frozen_time(t)]))[0]

    def modes(self, t):
        """Frozen-time modes at time t (the limit from after t at a break): natural frequencies
        (rad/s), damping ratios and damped frequencies (rad/s), each of shape (n_dof,), ascending
        in the natural frequency (:func:`frozen.modes`, docs/theory.md 9.6).

        Returns
        -------
        Modes
            ``omega``, ``zeta``, ``omega_d``, each (n_dof,).
        """
        return frozen.Modes(*(a[0] for a in frozen.modes(self.operators([self._frozen_time(t)]))))

    def _frozen_time(self, t):
        """t (s) checked against the run, 0 <= t <= t_end."""
        return checked("t", t, lambda v: 0.0 <= v <= self.case.t_end, f"0 <= t <= t_end = {self.case.t_end:g} s")

    def highest_frequency(self, dt):
        """The highest frequency (rad/s) of the symmetric pencil over a run with steps <= dt:
        at both ends of every segment and 16 times between (:func:`frozen.highest_frequency`)."""
        t, left = [], []
        for _, tk in grid(self.case.t_end, dt, self.breaks, self.min_steps):
            t += list(np.linspace(tk[0], tk[-1], 18))
            left += [False] * 17 + [True]
        return float(np.max(frozen.highest_frequency(self.operators(np.array(t), np.array(left)))))
