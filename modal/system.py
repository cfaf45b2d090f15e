"""A case discretized by n cantilever modes per direction: x = [p; q], 2n unknowns (with the
axial stretch, z = [p; q; a], 2n + n_a: :mod:`flexarm.modal.axial`)."""

from functools import cached_property

import numpy as np

from ..arm.solvers import MODAL
from ..arm.system import ArmSystem
from ..timestep.pool import Pool
from . import higher_order
from .axial import Stretch
from .basis import CantileverModes, integrals
from .matrices import blocks, paired_ops


class ModalSystem(ArmSystem):
    """The assumed-mode system of paper Eqs. 23-24 for a case (v = phi p, w = phi q).

    n_modes: cantilever modes per direction (default: the modal solver's, :data:`~flexarm.arm.solvers.MODAL`);
    basis: any basis (:mod:`flexarm.modal.basis`) in place of ``n_modes`` cantilever modes;
    axial_basis: with ``case.arm.extensible``, any axial basis (:mod:`flexarm.modal.axial`) in place
    of as many bar modes as bending modes (:class:`~flexarm.modal.axial.Stretch`);
    ``order``, ``axial_inertia``, ``fixed_point``: as :class:`~flexarm.arm.system.ArmSystem`.
    """

    limit_scaling = "as modes are added, like 1/n^2"

    def __init__(self, case, n_modes=MODAL.resolution.default, formulation="consistent", moving="mass", basis=None,
                 axial_basis=None, **order):
        super().__init__(case, formulation, moving, **order)
        if basis is None:
            basis = CantileverModes(MODAL.resolution.check(n_modes), case.arm.L)
        self.basis = basis
        self.integrals = integrals(self.basis)
        self.stretch = Stretch(self.basis, axial_basis) if case.arm.extensible else None
        self.n_dof = 2 * self.basis.n + (self.stretch.n if self.stretch else 0)
        self._pool = Pool(keep=12)      # the compiled blocks' memory: a batch's seven and Gs, (nt, n, n)
        self.resolution = f"{self.basis.n} modes" + (f" and {self.stretch.n} axial modes" if self.stretch else "")
        if self.stretch:            # the bar modes' frequencies grow like their number, the bending's like its square
            self.limit_scaling = "as modes are added, like 1/n^2 (bending) or 1/n (axial)"
        self._tip = self.basis.evaluate([case.arm.L])[0][0]

    def blocks(self, kin, pool=None):
        """The paper-notation :class:`~flexarm.modal.matrices.Blocks` for kinematics ``kin``:
        compiled on cantilever modes (:func:`flexarm.modal.compiled.blocks`, the blocks taken
        from ``pool`` if given), else :func:`flexarm.modal.matrices.blocks`."""
        fast = self._compiled()
        args = (self.basis, self.integrals, self.case.arm, kin, self.formulation, self.moving, self.case.beam_weight,
                self.axial_inertia, self.at_mass(kin.s))
        return fast.blocks(*args, pool) if fast else blocks(*args)

    def at_mass(self, s):
        """The basis at the mass's positions s (nt,): (phi, phi', phi'') (nt, n) each; the last two
        calls' kept (the driver observes a chunk at the kinematics of its coefficients while the
        next chunk's are evaluated)."""
        recent = self._recent_at_mass
        for held, rows in recent:
            if held is s:                           # held here, so no other array takes its id
                return rows
        fast = self._compiled()
        rows = fast.rows(self.basis, s) if fast else self.basis.evaluate(s)
        self._recent_at_mass = ((s, rows),) + recent[:1]        # one assignment: safe for threads
        return rows

    _recent_at_mass: tuple = ()

    def _compiled(self):
        """:mod:`flexarm.modal.compiled` (numba, imported on first use) for cantilever modes, else None."""
        if type(self.basis) is not CantileverModes:
            return None
        from . import compiled
        return compiled

    def coefficients(self, kin):
        """The blocks as :class:`~flexarm.timestep.operators.PairedOps` (nt times, 2n unknowns);
        compiled, in memory reused from batch to batch (the ops's ``release`` hands it back).
        With the stretch, :class:`~flexarm.timestep.operators.DenseOps` of z = [p; q; a]."""
        if self.stretch:
            return self.stretch.operators(paired_ops(self.blocks(kin)), self.case.arm, kin, self.moving,
                                          self.case.beam_weight, self.axial_inertia, self.at_mass(kin.s))
        pool = self._pool if self._compiled() else None
        return paired_ops(self.blocks(kin, pool), pool)

    @cached_property
    def tables(self):
        """The basis integrals of the terms beyond first order (:func:`~flexarm.modal.higher_order.tables`)."""
        return higher_order.tables(self.basis)

    def nonlinear(self, kin):
        """The terms beyond first order (docs/theory.md 8.3-8.4) at the nt times of ``kin``: None
        at order 1, else ``force(i, x, v, a) -> Q (n_dof,)`` (:func:`~flexarm.modal.higher_order.stepper`)."""
        return higher_order.stepper(self, kin) if self.terms else None

    def stiffness(self, kin):
        """C1's tangent as :meth:`~flexarm.arm.system.ArmSystem.stiffness` asks: dense, as the
        band of u = 2n - 1 that the paired operators' stacks use (it depends on z alone;
        compiled, :func:`~flexarm.modal.kernels.curvature_band`, which
        :func:`~flexarm.modal.higher_order.curvature_stiffness` gives as a dense matrix)."""
        from .kernels import curvature_band         # numba, on first use
        tab, EI = self.tables, self.case.arm.EI_z
        d1, d2 = higher_order.by_function(tab.d1), higher_order.by_function(tab.d2)
        w = np.ascontiguousarray(tab.w, float)
        return lambda i, x: curvature_band(d1, d2, w, EI, np.ascontiguousarray(x, dtype=float))

    def observe(self, t, left, X):
        """Tip v, tip w, v and w under the mass for displacements X (nt, n_dof): (nt, 4)."""
        n = self.basis.n
        p, q = X[:, :n], X[:, n:2 * n]
        f = self.at_mass(self.kinematics(t, left).s)[0]
        return np.column_stack([p @ self._tip, q @ self._tip, np.sum(f * p, 1), np.sum(f * q, 1)])
