"""Time-stepping schemes for ``M(t) x'' + C(t) x' + K(t) x + F(t) = 0``.

A scheme is written once, on operators (:class:`~flexarm.timestep.operators.Operators`)
and states of shape (nt, n, k), so the same lines serve a run (k = 1), the transition
matrix of a step (unit states, k = state size + 1, the last column carrying the forcing)
and the amplification matrix of a stability analysis. A state is a tuple of ``n_state``
arrays (nt, n, k) whose first entry is the displacement at the current step.

The compiled kernels (:mod:`flexarm.timestep.kernels`) run the same steps: a scheme names its
``family`` (the kernel that executes it) and gives its ``constants``; the elementwise parts of
its update (predictors, correctors, right-hand sides) are the functions below, which the
numpy step calls on arrays and the compiled kernels on each entry.
"""

from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from .errors import ParameterError, checked


class Scheme(Protocol):
    """What the driver (:mod:`flexarm.timestep.driver`) needs of a scheme.

    Attributes
    ----------
    name : str
        One of :data:`INTEGRATORS`.
    explicit : bool
        True if the step is conditionally stable (the driver's caller checks the time step).
    offset : {0, 1}
        Which time's coefficients a step from t_n uses: 0, those at t_n (central
        difference); 1, those at t_{n+1} (the implicit schemes).
    n_state : int
        The number of arrays in a state.
    family : {'central-difference', 'newmark'}
        The compiled kernel that executes :meth:`step` (a key of :data:`flexarm.timestep.kernels.BY_FAMILY`).
    """

    name: str
    explicit: bool
    offset: int
    n_state: int
    family: str

    def constants(self, h):
        """The numbers the family's compiled kernel needs at step h (s): a float array."""

    def start(self, ops, h, x, v):
        """The state at the start of a segment.

        Parameters
        ----------
        ops : Operators
            The coefficients at the segment's first time (one time).
        h : float
            The segment's step (s).
        x, v : ndarray, shape (1, n, k)
            Displacement and velocity there.

        Returns
        -------
        tuple of ``n_state`` arrays (1, n, k)
        """

    def step(self, ops, h, state, w):
        """One step: the state at t_{n+1} from the state at t_n.

        Parameters
        ----------
        ops : Operators
            The coefficients at t_{n + offset}, for nt times at once or for one.
        h : float
            The step (s).
        state : tuple of arrays (nt or 1, n, k)
        w : float or ndarray (1, 1, k)
            The weight of the forcing F (1 for a run; the unit states' last column for a
            transition matrix).

        Returns
        -------
        tuple of ``n_state`` arrays (nt, n, k)
        """

    def finish(self, ops, h, state):
        """Displacement and velocity (1, n, k) each at the end of a segment.

        ops: the coefficients at the segment's last time (limit from inside) when
        ``offset == 0``, else None.
        """


@dataclass(frozen=True)
class CentralDifference:
    """The paper's central-difference scheme (Eqs. 25-40), conditionally stable.

    elimination: solve each step by the paper's elimination of p (Eqs. 31-32) when the
    operators are in the paired block form; otherwise (or if False) by a direct solve of the
    coupled system. The state is (x_n, x_{n-1}). The compiled kernel solves by a row-pivoted
    LU of the coupled matrix in the order [p; q], which eliminates p first: its Schur
    complement is the paper's K* (Eq. 32); the numbers agree to round-off (tests/test_kernels.py).
    """

    elimination: bool = True
    name: ClassVar[str] = "central-difference"
    explicit: ClassVar[bool] = True
    offset: ClassVar[int] = 0
    n_state: ClassVar[int] = 2
    family: ClassVar[str] = "central-difference"

    def constants(self, h):
        """[h]."""
        return np.array([h], float)

    def start(self, ops, h, x, v):
        """Eqs. 35-40: the initial acceleration from the equations, then x_{-1}."""
        a = ops.factorize(1.0, 0.0, 0.0)(-ops.residual(x, v))
        return x, x - h * v + 0.5 * h * h * a

    def step(self, ops, h, state, w):
        """Eqs. 27-30: (2M + h C) x_{n+1} = 4M x_n - (2M - h C) x_{n-1} - 2h^2 (K x_n + F)."""
        x, x_prev = state
        rhs = cd_rhs(ops.mv("M", cd_combination(x, x_prev)), ops.mv("C", x_prev), ops.mv("K", x), ops.force(w), h)
        solve = ops.eliminate(2.0, h) if self.elimination and ops.paired else ops.factorize(2.0, h, 0.0)
        return solve(rhs), x

    def finish(self, ops, h, state):
        """Displacement and velocity (Eq. 25) at the end of a segment, ops there from the left."""
        x_next, x = self.step(ops, h, state, 1.0)
        return x, (x_next - state[1]) / (2.0 * h)


@dataclass(frozen=True)
class NewmarkFamily:
    """Newmark (alpha_m = alpha_f = 0) and generalized-alpha in Arnold and Bruls's form.

    The equations hold exactly at every step, (1 - alpha_m) A_{n+1} + alpha_m A_n =
    (1 - alpha_f) a_{n+1} + alpha_f a_n relates the true acceleration a to the one the
    Newmark update uses, A. Second order when gamma = 1/2 + alpha_f - alpha_m.
    """

    beta: float = 0.25
    gamma: float = 0.5
    alpha_m: float = 0.0
    alpha_f: float = 0.0
    name: str = "newmark"
    rho_inf: float | None = None
    explicit: ClassVar[bool] = False
    offset: ClassVar[int] = 1
    family: ClassVar[str] = "newmark"

    @property
    def n_state(self):
        """3 for Newmark, (x, v, a); 4 for generalized-alpha, (x, v, a, A)."""
        return 3 if self.alpha_m == self.alpha_f == 0.0 else 4

    @property
    def c(self):
        """A_{n+1} = A_part + c a_{n+1}: 1 for Newmark."""
        return 1.0 if self.n_state == 3 else (1.0 - self.alpha_f) / (1.0 - self.alpha_m)

    def weights(self, h):
        """(a_m, a_c, a_k) of the matrix solved each step, M + gamma' h C + beta' h^2 K."""
        c = self.c
        return 1.0, h * self.gamma * c, h * h * self.beta * c

    def constants(self, h):
        """[h, beta, gamma, alpha_m, alpha_f, c, a_m, a_c, a_k, n_state]."""
        return np.array([h, self.beta, self.gamma, self.alpha_m, self.alpha_f, self.c, *self.weights(h),
                         self.n_state], float)

    def start(self, ops, h, x, v):
        """(x, v, a[, A]) with a from the equations of motion at the start."""
        a = ops.factorize(1.0, 0.0, 0.0)(-ops.residual(x, v))
        return (x, v, a) if self.n_state == 3 else (x, v, a, a)

    def step(self, ops, h, state, w):
        """Predict, solve (M + gamma' h C + beta' h^2 K) a_{n+1} = -residual(predictor), correct."""
        x, v, a = state[:3]
        b, g, am, af, c = self.beta, self.gamma, self.alpha_m, self.alpha_f, self.c
        if self.n_state == 3:                            # Newmark: A = a
            x_pred, v_pred = newmark_predict(x, v, a, h, b, g)
        else:
            x_pred, v_pred, A_part = alpha_predict(x, v, a, state[3], h, b, g, am, af)
        a_new = ops.factorize(*self.weights(h))(-ops.residual(x_pred, v_pred, w=w))
        new = newmark_correct(x_pred, v_pred, a_new, h, b, g, c) + (a_new,)
        return new if self.n_state == 3 else new + (A_part + c * a_new,)

    def finish(self, ops, h, state):
        """(x, v) of the state."""
        return state[0], state[1]


# The elementwise parts of the updates: the numpy steps call them on arrays, the compiled
# kernels on each entry (numbers, the same expressions, so the same rounding).

def cd_combination(x, x_prev):
    """4 x_n - 2 x_{n-1}, which central difference's right-hand side multiplies by M."""
    return 4.0 * x - 2.0 * x_prev


def cd_rhs(Mz, Cx_prev, Kx, F, h):
    """Eq. 27's right-hand side from M (4 x_n - 2 x_{n-1}), C x_{n-1}, K x_n and F."""
    return Mz + h * Cx_prev - 2.0 * h * h * (Kx + F)


def newmark_predict(x, v, a, h, b, g):
    """Newmark's predictors (x_pred, v_pred)."""
    return x + h * v + (h * h * (0.5 - b)) * a, v + (h * (1.0 - g)) * a


def alpha_predict(x, v, a, A, h, b, g, am, af):
    """Generalized-alpha's predictors (x_pred, v_pred) and A_part, A_{n+1} = A_part + c a_{n+1}."""
    A_part = (af * a - am * A) / (1.0 - am)
    return x + h * v + h * h * ((0.5 - b) * A + b * A_part), v + h * ((1.0 - g) * A + g * A_part), A_part


def newmark_correct(x_pred, v_pred, a_new, h, b, g, c):
    """(x_{n+1}, v_{n+1}) from the predictors and a_{n+1}."""
    return x_pred + h * h * b * c * a_new, v_pred + h * g * c * a_new


def newmark():
    """Newmark's average-acceleration (trapezoidal) scheme: unconditionally stable, no damping."""
    return NewmarkFamily()


def generalized_alpha(rho_inf=0.9):
    """Chung and Hulbert's generalized-alpha with spectral radius ``rho_inf`` at infinite frequency."""
    r = checked("rho_inf", rho_inf, lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]")
    am, af = (2.0 * r - 1.0) / (r + 1.0), r / (r + 1.0)
    return NewmarkFamily(beta=0.25 * (1.0 - am + af) ** 2, gamma=0.5 - am + af,
                         alpha_m=am, alpha_f=af, name="generalized-alpha", rho_inf=r)


INTEGRATORS = ("central-difference", "newmark", "generalized-alpha")


def get(name, rho_inf=0.9):
    """A scheme by name (one of INTEGRATORS)."""
    if name == "central-difference":
        return CentralDifference()
    if name == "newmark":
        return newmark()
    if name == "generalized-alpha":
        return generalized_alpha(rho_inf)
    raise ParameterError("integrator", name, "one of " + ", ".join(INTEGRATORS))
