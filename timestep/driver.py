"""The driver: steps a system over [0, t_end], restarting at breaks and applying velocity jumps.

A :class:`System` gives its coefficients at any times as operators
(:mod:`flexarm.timestep.operators`), the times where they are discontinuous (``breaks``)
and where its velocity jumps (``jump_times``). Between breaks the grid is uniform with steps
<= dt; a break ends a segment exactly, the coefficients there are the one-sided limits from
inside the segment, and the next segment restarts from the state reached (plus the jump).
This is what keeps every scheme second order across a break (docs/theory.md,
section 5).

Three kernels run a segment; each evaluates the coefficients in numpy a chunk of times at
a time (:meth:`System.operators`) and then steps through the chunk, the next chunk's
coefficients (and a lagged system's force, its kinematics-only part) evaluated on a second
thread meanwhile (the compiled loops release the GIL, so that one run takes two cores where
they are free; :func:`_segment`). ``compiled`` (the default): the scheme's family's compiled
loop (:mod:`flexarm.timestep.kernels`) on the coefficients as
:class:`~flexarm.timestep.operators.Terms`, a block of times per call. ``transition`` (small
dense systems): the scheme is applied to unit states for a whole chunk of steps at once,
giving each step as one matrix, so the time loop is one matrix-vector product per step.
``direct``: the scheme is applied step by step in Python (large or banded systems). The
numbers agree to round-off.
A system with a force of its state (:attr:`System.lagged`: the terms beyond first order) runs
that force lagged on each step's predictor (:func:`lagged_step`): compiled, a block of steps a
call of the solver's compiled lagged step where the force carries one (``force.loop``, see
:func:`_run_compiled_loop`), else one step a call of the compiled kernel; or the numpy step.
"""

import os
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from functools import cache

import numpy as np
from threadpoolctl import ThreadpoolController

from .budget import CHUNK_BYTES, TRANSITION_BYTES
from .errors import NonFiniteError, ParameterError
from .layout import dense_from_band
from .operators import Operators
from .schemes import alpha_predict, newmark_correct, newmark_predict

#: The lagged step's fixed point (:attr:`System.fixed_point`) stops when the correction is at most
#: this fraction of the largest displacement, or fails after FIXED_POINT_PASSES passes.
FIXED_POINT_TOL, FIXED_POINT_PASSES = 1e-10, 50
#: With a chunk's operators formed while the chunk before steps, a segment's first chunk (or the
#: segment, if shorter) is cut at 1/2^k of a chunk for k = AHEAD_RAMP ... 1: the steps wait for the
#: first operators of a 2^-AHEAD_RAMP part alone, and each part's are formed while the one before,
#: half its length or equal, steps.
AHEAD_RAMP = 4
TRANSITION_UP_TO = 24   # unknowns: kernel "numpy" takes the transition kernel up to here, else direct
#: The kernels that run a segment (the ``kernel`` of :func:`integrate`); "compiled" runs the
#: compiled time loops of :data:`flexarm.timestep.kernels.BY_FAMILY`.
KERNELS = ("compiled", "transition", "direct")
#: Kernel "auto" is this environment variable's value if set: "compiled" (the default) or
#: "numpy", the numpy kernels chosen by size (:attr:`System.kernel`), for comparing them.
KERNEL_VARIABLE = "FLEXARM_KERNEL"


class System:
    """``M(t) x'' + C(t) x' + K(t) x + F(t) = 0`` with ``n_dof`` unknowns, as the driver sees it.

    A subclass sets ``n_dof`` and implements :meth:`operators` (and :meth:`velocity_jump` if
    it has ``jump_times``); the other attributes have working defaults.

    Attributes
    ----------
    n_dof : int
        The number of unknowns.
    breaks : tuple of float
        Times (s) where the coefficients are discontinuous; segments end there.
    jump_times : tuple of float
        The subset of ``breaks`` (and possibly 0) where the velocity jumps.
    min_steps : tuple of (float, float, int)
        ``(a, b, n)``: every segment inside [a, b] gets at least n steps, whatever dt (a
        short feature of the coefficients that dt would step over).
    kernel : {'transition', 'direct'} or None
        The numpy kernel that kernel "auto" takes when :data:`KERNEL_VARIABLE` is "numpy"; None chooses
        by size (transition up to :data:`TRANSITION_UP_TO` unknowns).
    lagged : bool
        True if the equations carry a force of the state, ``M x'' + C x' + K x + F + Q(x, x', x'') = 0``
        (:meth:`extra`): each step then adds Q at the step's predictor to F (:func:`lagged_step`),
        in the compiled Newmark kernel one step a call, or in the numpy step (kernel direct).
    fixed_point : bool
        With ``lagged``: re-evaluate Q at the corrected state and re-solve until the step's
        correction is at most :data:`FIXED_POINT_TOL` of the largest displacement.
    """

    n_dof: int
    breaks = ()
    jump_times = ()
    min_steps = ()
    kernel: str | None = None
    lagged = False
    fixed_point = False

    @property
    def step_bytes(self):
        """Bytes of coefficients per time of a batch; sets how many times the direct kernel
        evaluates at once (about :data:`CHUNK_BYTES`). Default: three dense matrices."""
        return 24 * self.n_dof ** 2

    def operators(self, t, left):
        """The coefficients at times t (nt,), as operators of nt times.

        ``left`` (bool (nt,)) asks for the one-sided limit from before t (at a break). The driver
        calls it for a segment's chunks in order, the first in the calling thread, the others on a
        second thread while the chunk before steps and is observed: it must not change what the
        operators it returned before, or ``observe``, read.
        """
        raise NotImplementedError

    def velocity_jump(self, t, x):
        """The jump of the velocity (n_dof,) at a time of ``jump_times``, displacement x (n_dof,)."""
        raise NotImplementedError

    def extra(self, t, left):
        """With :attr:`lagged`, for times t (nt,) (``left`` as in :meth:`operators`): a callable
        ``force(i, x, v, a) -> Q (n_dof,)`` at time i for the state x, v, a (n_dof,) each. The
        driver asks for a chunk's, and its :meth:`extra_stiffness`, with its :meth:`operators`, on
        the same thread: what :meth:`operators` says of threads holds here."""
        raise NotImplementedError

    def extra_stiffness(self, t, left):
        """With :attr:`lagged`, for times t: None, or a callable ``stiffness(i, x) -> (B, B x)``:
        the tangent B = dQ/dx of the part of Q too stiff to lag (in the band layout of the
        operators' :meth:`~flexarm.timestep.operators.Operators.terms`, (n_dof, 2u + 1)) and its
        product with x. The step then solves that part implicitly, linearized at its predictor."""
        return None


def _segments(t_end, dt, breaks, min_steps):
    """The segments' edges (k + 1,) and step counts (k,), floats (inf where dt is too small)."""
    edges = np.array([0.0] + sorted(b for b in set(breaks) if 0.0 < b < t_end) + [float(t_end)])
    with np.errstate(over="ignore"):
        n = np.maximum(1.0, np.ceil(np.diff(edges) / dt - 1e-9))
    for lo, hi, k in min_steps:
        inside = (edges[:-1] >= lo) & (edges[1:] <= hi)
        n[inside] = np.maximum(n[inside], k)
    return edges, n


def grid(t_end, dt, breaks=(), min_steps=()):
    """Per segment between breaks, (h, t): t of shape (n_steps + 1,), uniform steps h <= dt.

    min_steps: ``(a, b, n)``: a segment inside [a, b] gets at least n steps.
    """
    edges, steps = _segments(t_end, dt, breaks, min_steps)
    out = []
    for a, b, n in zip(edges[:-1].tolist(), edges[1:].tolist(), steps.astype(int).tolist()):
        h = (b - a) / n
        t = a + h * np.arange(n + 1)
        t[-1] = b
        out.append((h, t))
    return out


def count_steps(t_end, dt, breaks=(), min_steps=()):
    """The number of steps of :func:`grid` (a float: inf if dt is too small to count them), without
    building it."""
    return float(np.sum(_segments(t_end, dt, breaks, min_steps)[1]))


def times(t_end, dt, breaks=(), min_steps=()):
    """Every time of the grid of :func:`grid`, in order, each once: shape (nt,)."""
    return np.concatenate([np.zeros(1)] + [t[1:] for _, t in grid(t_end, dt, breaks, min_steps)])


def integrate(system, t_end, dt, x0, v0, scheme, observe, kernel="auto", progress=None, every=1):
    """Integrate a :class:`System` from (x0, v0) at t = 0 to t_end with a scheme.

    Parameters
    ----------
    system : System
    t_end, dt : float
        End time and largest step (s).
    x0, v0 : ndarray, shape (n_dof,)
        Displacement and velocity at t = 0 (before a velocity jump there).
    scheme : Scheme
    observe : callable
        ``observe(t, left, X) -> (nt, k)``: what to keep of the displacements X (nt, n_dof)
        at times t (nt,); ``left`` (nt,) flags the one-sided limits at segment ends. X's memory
        serves the next chunk: an observation that shares it (X itself, say) is copied, but
        ``observe`` must not keep views of X.
    kernel : {'auto', 'compiled', 'transition', 'direct'}
        'auto': 'compiled', or the numpy kernel chosen by size when the environment variable
        :data:`KERNEL_VARIABLE` is "numpy".
    progress : callable, optional
        ``progress(n)`` after every chunk of n steps (a tqdm bar's ``update``).
    every : int
        Observe every ``every``-th step only (and t = 0 and the last): the output, and so the
        memory, shrinks by that factor; the steps do not change.

    Returns
    -------
    t : ndarray, shape (nt,)
        The times of :func:`times` (every ``every``-th of them).
    Y : ndarray, shape (nt, k)
        The observations.

    Raises
    ------
    NonFiniteError
        When the displacements overflow; its ``t`` is the first time they do.
    """
    kernel = resolve(kernel, system)
    with _one_blas_thread() if kernel == "compiled" or system.lagged else nullcontext():
        return _integrate(system, t_end, dt, x0, v0, scheme, observe, kernel, progress, every)


@cache
def _blas():
    return ThreadpoolController()


def _one_blas_thread():
    """BLAS on one thread while the compiled kernel, or a lagged system's direct steps, run: their
    numpy parts are small products (the FEM's band forming, say), too small for BLAS's threads
    to share, which then only contend for the cores."""
    return _blas().limit(limits=1, user_api="blas")


def _integrate(system, t_end, dt, x0, v0, scheme, observe, kernel, progress, every):
    """:func:`integrate` with a kernel of :data:`KERNELS`."""
    x, v = np.asarray(x0, float), np.asarray(v0, float)
    jump_times = set(system.jump_times)
    if 0.0 in jump_times:
        v = v + system.velocity_jump(0.0, x)
    t_out, out = [np.zeros(1)], [observe(np.zeros(1), np.zeros(1, bool), x[None])]
    segments = grid(t_end, dt, system.breaks, system.min_steps)
    last, first = sum(len(t) - 1 for _, t in segments), 0
    with ThreadPoolExecutor(1, thread_name_prefix="flexarm-operators") as ahead:
        for h, t in segments:
            left = np.zeros(len(t), bool)
            left[-1] = True
            kept = None
            if every > 1:
                index = first + np.arange(1, len(t))              # the steps' numbers, from 1
                kept = (index % every == 0) | (index == last)
            x, v = _segment(system, scheme, h, t, left, x, v, observe, out, kernel, progress, kept, ahead)
            t_out.append(t[1:] if kept is None else t[1:][kept])
            first += len(t) - 1
            if t[-1] in jump_times and t[-1] < t_end:
                v = v + system.velocity_jump(t[-1], x)
    return np.concatenate(t_out), np.concatenate(out)


def resolve(kernel, system):
    """The kernel that ``kernel`` ('auto' or one of :data:`KERNELS`) names for a system."""
    if system.lagged:                       # a force of the state, evaluated each step in Python
        if kernel not in ("auto", "compiled", "direct"):
            raise ParameterError("kernel", kernel, "auto, compiled or direct for equations with terms beyond first "
                                 "order (their force of the state is evaluated step by step)")
        return "direct" if kernel == "direct" or os.environ.get(KERNEL_VARIABLE) == "numpy" else "compiled"
    if kernel == "auto":
        kernel = os.environ.get(KERNEL_VARIABLE) or "compiled"
        if kernel == "numpy":
            kernel = system.kernel or ("transition" if system.n_dof <= TRANSITION_UP_TO else "direct")
        elif kernel != "compiled":
            raise ParameterError(KERNEL_VARIABLE, kernel, "compiled or numpy (or unset)")
    if kernel not in KERNELS:
        raise ParameterError("kernel", kernel, "auto, " + ", ".join(KERNELS))
    return kernel


def _col(x):
    return np.asarray(x, float)[None, :, None]


def _segment(system, scheme, h, t, left, x, v, observe, out, kernel, progress=None, kept=None, ahead=None):
    """Run one segment (steps h between breaks) from (x, v) (n_dof,) at t[0]; append the
    observations at t[1:] (where ``kept``, bool (len(t) - 1,), if given) to ``out`` chunk by
    chunk and return (x, v) at t[-1]. With ``ahead`` (an executor of one thread), each chunk's
    operators (and for a lagged system, its force with its first block's pieces) are formed
    there while the chunk before steps (the compiled kernels release the GIL): the same
    operators, formed in the same order."""
    n_steps, n = len(t) - 1, system.n_dof
    first = system.operators(t[:1], left[:1])
    state = scheme.start(first, h, _col(x), _col(v))
    if system.lagged:                       # the start's acceleration with Q (its C3 part at the linear one)
        state = scheme.start(Forced(first, system.extra(t[:1], left[:1])(0, x, v, state[2][0, :, 0])), h,
                             _col(x), _col(v))
    d = scheme.n_state * n
    if kernel == "transition":              # about TRANSITION_BYTES of step matrices at a time
        chunk = int(np.clip(TRANSITION_BYTES // (8 * (d + 1) ** 2), 64, 8192))
    else:                                   # about CHUNK_BYTES of coefficients at a time
        chunk = int(np.clip(CHUNK_BYTES // system.step_bytes, 16, 4096))
    displacements = np.empty((min(chunk, n_steps), n))     # a chunk's, the compiled kernels': reused
    ends = list(range(chunk, n_steps, chunk)) + [n_steps]
    if ahead is not None:                   # the first chunk in doubling parts: each next one formed sooner
        ends[:0] = sorted(c for c in {chunk // 2**k for k in range(1, AHEAD_RAMP + 1)} if 0 < c < ends[0])
    chunks = list(zip([0] + ends[:-1], ends))

    def formed(i0, i1):
        """The chunk's operators; for a compiled kernel, the terms of a batch taken whole; for a
        lagged system, its force (a stepper's first block of pieces evaluated) and tangent."""
        k = np.arange(i0, i1) + scheme.offset
        ops = system.operators(t[k], left[k])
        whole = ops.terms(0, len(ops)) if kernel == "compiled" and ops.block is None else None
        force = stiffness = None
        if system.lagged:
            force, stiffness = system.extra(t[k], left[k]), system.extra_stiffness(t[k], left[k])
            if getattr(force, "loop", None) is not None:
                force.block(0)
        return ops, whole, force, stiffness

    coming = None
    for c, (i0, i1) in enumerate(chunks):
        k = np.arange(i0, i1) + scheme.offset
        ops, whole, force, stiffness = formed(i0, i1) if coming is None else coming.result()
        coming = ahead.submit(formed, *chunks[c + 1]) if ahead is not None and c + 1 < len(chunks) else None
        X = displacements[:i1 - i0]
        with np.errstate(over="ignore", invalid="ignore"):      # detected just below
            if kernel == "transition":
                state, X = _run_transition(scheme, ops, h, state, n, d)
            elif kernel == "compiled" and system.lagged:
                state, X = _run_compiled_lagged(scheme, ops, h, state, t[i0 + 1:i1 + 1], force, system.fixed_point,
                                                stiffness, X, whole)
            elif kernel == "compiled":
                state, X = _run_compiled(scheme, ops, h, state, t[i0 + 1:i1 + 1], X, whole)
            elif system.lagged:
                state, X = _run_direct(scheme, ops, h, state, step=lambda o, h, state, i: lagged_step(
                    scheme, o, h, state, lambda x, v, a: force(i, x, v, a), system.fixed_point, t[k[i]],
                    None if stiffness is None else lambda x: stiffness(i, x)))
            else:
                state, X = _run_direct(scheme, ops, h, state)
        if not np.isfinite(X).all():
            bad = int(np.argmin(np.isfinite(X).all(axis=1)))
            raise NonFiniteError(t[i0 + 1 + bad], "the displacements overflowed; the time step may "
                                 "be unstable for this integrator, or the system diverges")
        if kept is None:
            seen = observe(t[i0 + 1:i1 + 1], left[i0 + 1:i1 + 1], X)
        else:
            keep = kept[i0:i1]
            seen = observe(t[i0 + 1:i1 + 1][keep], left[i0 + 1:i1 + 1][keep], X[keep])
        out.append(np.array(seen) if np.may_share_memory(seen, displacements) else seen)
        ops.release()                       # its memory serves the next chunk
        del ops
        if progress is not None:
            progress(i1 - i0)
    ops_end = system.operators(t[-1:], left[-1:]) if scheme.offset == 0 else None
    x, v = scheme.finish(ops_end, h, state)
    return x[0, :, 0], v[0, :, 0]


def transition_matrices(scheme, ops, h, n):
    """The step as matrices: z_{k+1} = T[k] z_k with z = [state components..., 1].

    Built by applying the scheme to the unit states; T has shape (nt, d + 1, d + 1),
    d = n_state * n.
    """
    d = scheme.n_state * n
    eye = np.eye(d + 1)
    state = tuple(eye[None, j * n:(j + 1) * n] for j in range(scheme.n_state))
    new = scheme.step(ops, h, state, eye[None, d:])
    T = np.zeros((len(ops), d + 1, d + 1))
    for j, part in enumerate(new):
        T[:, j * n:(j + 1) * n] = part
    T[:, d, d] = 1.0
    return T


def _run_transition(scheme, ops, h, state, n, d, sub=1024, check=256):
    """The transition kernel on a chunk of nt steps: each step's matrix (:func:`transition_matrices`,
    ``sub`` at a time), then one matrix-vector product a step. Returns the final state and
    the displacements (nt, n), NaN after a non-finite one (checked every ``check`` steps)."""
    Z = np.full((len(ops) + 1, d + 1), np.nan)
    Z[0, :d] = np.concatenate([s[0, :, 0] for s in state])
    Z[0, d] = 1.0
    dot = np.dot
    for j in range(0, len(ops), sub):            # sub-chunks keep the temporaries in cache
        T = transition_matrices(scheme, ops[j:j + sub], h, n)
        for i in range(j, j + len(T)):
            dot(T[i - j], Z[i], out=Z[i + 1])
            if i % check == check - 1 and not np.isfinite(Z[i + 1]).all():
                return state, Z[1:, :n]              # stop: the caller reports the first bad step
    last = Z[-1]
    return tuple(_col(last[j * n:(j + 1) * n]) for j in range(scheme.n_state)), Z[1:, :n]


def _run_direct(scheme, ops, h, state, check=64, step=None):
    """The direct kernel on a chunk of nt steps: the scheme on each time's operators
    (:meth:`Operators.at`), or ``step(ops_i, h, state, i)``. Returns the final state and the
    displacements (nt, n), NaN after a non-finite one (checked every ``check`` steps)."""
    X = np.full((len(ops), state[0].shape[1]), np.nan)
    for i in range(len(ops)):
        state = scheme.step(ops.at(i), h, state, 1.0) if step is None else step(ops.at(i), h, state, i)
        X[i] = state[0][0, :, 0]
        if i % check == check - 1 and not np.isfinite(X[i]).all():
            break                                    # stop: the caller reports the first bad step
    return state, X


class Forced:
    """Operators with a force Q (n,) added to F, and a stiffness B (a band (n, 2u + 1) as in
    :meth:`Operators.terms`, optional) added to K: what a step sees of
    ``M a + C v + (K + B) x + F + Q = 0``. With B, its solves are dense."""

    def __init__(self, ops, Q, B=None):
        self.ops, self.Q = ops, np.asarray(Q, float)[None, :, None]
        self.B = None if B is None else dense_from_band(B[None], (B.shape[-1] - 1) // 2)

    def __getattr__(self, name):
        return getattr(self.ops, name)

    def force(self, w):
        return self.ops.force(w) + self.Q * w

    def mv(self, which, x):
        out = self.ops.mv(which, x)
        return out + self.B @ x if which == "K" and self.B is not None else out

    def factorize(self, a_m, a_c, a_k):
        if self.B is None or not a_k:
            return self.ops.factorize(a_m, a_c, a_k)
        M, C, K = self.ops.dense()
        return lambda rhs, S=np.linalg.inv(a_m * M + a_c * C + a_k * (K + self.B)): S @ rhs

    residual = Operators.residual


def _lagged_guess(scheme, h, x, v, a, A=None):
    """The state (x, v, a) (n,) each at the end of a step whose acceleration does not change
    (a_{n+1} := a_n), from the state at its start: where the lagged step evaluates Q."""
    b, g = scheme.beta, scheme.gamma
    if scheme.n_state == 3:
        x_pred, v_pred = newmark_predict(x, v, a, h, b, g)
    else:
        x_pred, v_pred, _ = alpha_predict(x, v, a, A, h, b, g, scheme.alpha_m, scheme.alpha_f)
    return newmark_correct(x_pred, v_pred, a, h, b, g, scheme.c) + (a,)


def _check_family(scheme):
    if scheme.family != "newmark":
        raise ParameterError("integrator", scheme.name, "newmark or generalized-alpha for equations with terms "
                             "beyond first order (their force is lagged on the implicit step's predictor)")


def _lagged_force(force, stiffness, index, x, v, a):
    """(Q, None), Q = ``force(*index, x, v, a)``; with ``stiffness``, (Q - B x, B), (B, B x) =
    ``stiffness(*index, x)``: the step adds B to K, and so solves with Q(x) + B (x_{n+1} - x), Q's
    stiff part linearized at x. ``index``: () or the step's (i,)."""
    Q = force(*index, x, v, a)
    if stiffness is None:
        return Q, None
    B, Bx = stiffness(*index, x)
    return Q - Bx, B


def _fixed_point(solve, guess, fixed_point, t):
    """The lagged step (:func:`lagged_step`) from ``solve(s)``, the step solved with Q evaluated
    at the state s (x, v, a first): ``solve(guess)``, and with ``fixed_point`` re-solved with Q
    at the state found until the correction of the displacement is at most
    :data:`FIXED_POINT_TOL` of its largest entry; ``t``, the step's end, names a failure."""
    new = solve(guess)
    if not fixed_point:
        return new
    for _ in range(FIXED_POINT_PASSES):
        again = solve(new)
        change, new = np.max(np.abs(again[0] - new[0])), again
        if not change > FIXED_POINT_TOL * np.max(np.abs(new[0])):
            return new
    raise NonFiniteError(t, f"the fixed point of the step did not converge in {FIXED_POINT_PASSES} passes "
                         f"(last correction {change:.3g})")


def _run_compiled_lagged(scheme, ops, h, state, t, force, fixed_point, stiffness, X, whole=None, check=64):
    """:func:`lagged_step` in the compiled Newmark kernel, one step a call: each step's Q is
    evaluated in Python at :func:`_lagged_guess` and added to its F (and with ``stiffness``, its
    stiff part's tangent to K). Returns the final state and the displacements X (nt, n, filled
    here), NaN after a non-finite one (checked every ``check`` steps)."""
    from .kernels import kernel as compiled             # imported (numba, its cache) on first use

    _check_family(scheme)
    if getattr(force, "loop", None) is not None:
        return _run_compiled_loop(scheme, ops, h, state, t, force, fixed_point, stiffness is not None, X, whole)
    k = scheme.constants(h)
    X.fill(np.nan)
    flat = [np.array(s[0, :, 0]) for s in state]
    A = flat[3] if scheme.n_state == 4 else np.empty(0)
    i = j = done = 0
    terms = kernel = None

    def solve(at):
        """Step i (the block's j) from ``flat`` with Q at ``at``: in place, or on a copy where the
        fixed point solves it again; ``done``: the least of the kernel's counts of steps done."""
        nonlocal done
        Q, B = _lagged_force(force, stiffness, (i,), *at[:3])
        y = [s.copy() for s in flat] if fixed_point else flat
        one = terms.at(j, B, terms.F[j] + Q)
        done = min(done, kernel(*one, k, *y[:3], y[3] if len(y) == 4 else A, X[i:i + 1]))
        return y

    for a0, terms in _blocks(ops, whole):
        kernel = compiled("newmark", terms)
        for j in range(len(terms.F)):
            i, done = a0 + j, 1
            guess = _lagged_guess(scheme, h, *flat)
            flat[:] = _fixed_point(solve, guess, fixed_point, t[i]) if fixed_point else solve(guess)
            if done < 0:
                raise np.linalg.LinAlgError(f"singular matrix at t = {t[i]:.6g} s")
            if i % check == check - 1 and not np.isfinite(X[i]).all():
                return tuple(_col(s) for s in flat), X
    return tuple(_col(s) for s in flat), X


def _run_compiled_loop(scheme, ops, h, state, t, force, fixed_point, stiff, X, whole=None):
    """:func:`_run_compiled_lagged` for a ``force`` that carries its solver's compiled lagged step
    (``force.loop``, a :class:`flexarm.arm.terms.Loop`; ``force.block(i)`` its pieces of the
    block holding step i): the same steps, a block of them a call, with the solver's C1 tangent
    where ``stiff``. Returns the final state and the displacements X (nt, n, filled here), up to
    the first non-finite one (NaN after it)."""
    from .kernels import LAGGED_DIVERGED, LAGGED_NONFINITE, LAGGED_SINGULAR, _half_band
    from .layout import FIXED_BAND

    loop = force.loop
    k = scheme.constants(h)
    X.fill(np.nan)
    flat = [np.array(s[0, :, 0]) for s in state]
    A = flat[3] if scheme.n_state == 4 else np.empty(0)
    info, change = np.zeros(1, np.int64), np.zeros(1)
    for a0, terms in _blocks(ops, whole):
        nb = len(terms.F)
        u = max(_half_band(terms.bands, terms.forms, terms.local), loop.band if stiff else 0)
        kernel = loop.kernels[u == FIXED_BAND]
        t0 = 0
        while t0 < nb:
            start, stop, pieces = force.block(a0 + t0)
            t1 = min(nb, stop - a0)
            status = kernel(*terms, t0, t1, a0 + t0 - start, k, *flat[:3], A, X[a0:a0 + nb], stiff,
                            bool(fixed_point), FIXED_POINT_TOL, FIXED_POINT_PASSES, info, change, *pieces,
                            *force.fixed, *loop.stiffness)
            i = a0 + int(info[0])
            if status == LAGGED_SINGULAR:
                raise np.linalg.LinAlgError(f"singular matrix at t = {t[i]:.6g} s")
            if status == LAGGED_DIVERGED:
                raise NonFiniteError(t[i], f"the fixed point of the step did not converge in {FIXED_POINT_PASSES} "
                                     f"passes (last correction {change[0]:.3g})")
            if status == LAGGED_NONFINITE:
                return tuple(_col(s) for s in flat), X
            t0 = t1
    return tuple(_col(s) for s in flat), X


def lagged_step(scheme, ops, h, state, force, fixed_point=False, t=None, stiffness=None):
    """One step of a Newmark-family scheme with the state-dependent force Q = ``force(x, v, a)``
    (docs/theory.md 8.5).

    Q is evaluated once, at the step's predictor with a_{n+1} := a_n (the state the scheme's
    update gives for an unchanged acceleration, so within O(h^3) of the step's end), and the
    step is solved with Q added to F: one solve with the linear step's matrix. ``fixed_point``:
    then re-evaluate Q at the corrected state and re-solve until the correction is at most
    :data:`FIXED_POINT_TOL` of the largest displacement (``t``, the step's end, names a failure).
    ``stiffness(x) -> (B, B x)``: the tangent of Q's part too stiff to lag, solved implicitly
    linearized at the state where Q is evaluated (:meth:`System.extra_stiffness`).
    """
    _check_family(scheme)

    def solve(at):
        Q, B = _lagged_force(force, stiffness, (), *(y[0, :, 0] for y in at[:3]))
        return scheme.step(Forced(ops, Q, B), h, state, 1.0)

    guess = _lagged_guess(scheme, h, *(y[0, :, 0] for y in state))
    return _fixed_point(solve, tuple(_col(y) for y in guess), fixed_point, t)


def _blocks(ops, whole=None):
    """(first time, :meth:`~Operators.terms`) of each block of ``ops`` the compiled kernels take at a
    call (:attr:`Operators.block` times); ``whole``: the terms of the batch taken whole
    (``block`` None), if formed already."""
    nt = len(ops)
    if whole is not None:
        yield 0, whole
        return
    block = ops.block or nt
    for a in range(0, nt, block):
        yield a, ops.terms(a, min(a + block, nt))


def _run_compiled(scheme, ops, h, state, t, X, whole=None):
    """The compiled kernel of the scheme's family on a chunk of nt steps (at times t, (nt,)),
    :attr:`Operators.block` times a call (``whole``: the terms of the batch taken whole, if formed
    already). Returns the final state and the displacements X (nt, n, filled here: memory reused
    from chunk to chunk, where fresh pages cost more than filling them), NaN after a non-finite
    one."""
    from .kernels import kernel                         # imported (numba, its cache) on first use

    k = scheme.constants(h)
    X.fill(np.nan)
    flat = [np.array(s[0, :, 0]) for s in state]
    args = flat + [np.empty(0)] * (scheme.family == "newmark" and scheme.n_state == 3)     # Newmark: no A
    for a, terms in _blocks(ops, whole):
        b = a + len(terms.F)
        done = kernel(scheme.family, terms)(*terms, k, *args, X[a:b])
        if done < 0:
            raise np.linalg.LinAlgError(f"singular matrix at t = {t[a - 1 - done]:.6g} s")
        if done < b - a:
            break                                       # stop: the caller reports the first bad step
    return tuple(_col(s) for s in flat), X
