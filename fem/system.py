"""A case on the Hermite mesh: the weak form's terms assembled into banded operators."""

from functools import cached_property

import numpy as np

from ..arm.solvers import FEM
from ..arm.system import ArmSystem
from ..timestep.pool import Pool
from . import higher_order, layout, points
from .axial import Stretch
from .assembly import Distributed, ElementTerms, FormedOps, Forms, Prefix
from .layout import CLAMPED, HALF_BAND
from . import mesh as meshes
from .terms import BOTH, weak_form


class FemSystem(ArmSystem):
    """A case on a Hermite mesh of ``n_elements`` (graded by ``grading``, see :class:`Mesh`; by
    default RunSpec's, :data:`flexarm.arm.solvers.FEM`).

    The unknowns x (n_dof,) are (v, w, v', w') node by node, the clamped root's removed
    (:mod:`flexarm.fem.layout`); on an extensible arm also the stretch u, in the order of
    :class:`~flexarm.fem.axial.Stretch` (``stretch``, else None). ``order``, ``axial_inertia``, ``fixed_point``: as
    :class:`~flexarm.arm.system.ArmSystem`.
    """

    kernel = "direct"       # of the numpy kernels, banded solves step by step (flexarm.timestep.driver)
    limit_scaling = "like the element size squared, h^2"

    def __init__(self, case, n_elements=FEM.resolution.default, formulation="consistent", moving="mass", grading=1.0,
                 **order):
        super().__init__(case, formulation, moving, **order)
        self.mesh = meshes.shared(case.arm.L, n_elements, grading)
        self.stretch = Stretch(self.mesh) if case.arm.extensible else None
        self.n_dof = self.mesh.n if self.stretch is None else self.stretch.n
        self.resolution = f"{self.mesh.n_elements} elements"
        self._pool, self._assembled = Pool(), self.mesh.assembled

    @property
    def step_bytes(self):
        """Per time of a batch: F, X and the element matrices (with the stretch, its bands)."""
        return 8 * (2 * self.n_dof + 400) if self.stretch is None else self.stretch.step_bytes

    def weak_form(self, kin):
        """The :class:`~flexarm.fem.terms.WeakForm` of the case for kinematics ``kin``."""
        return weak_form(kin, self.case.arm, self.formulation, self.moving, self.case.beam_weight, self.axial_inertia)

    @cached_property
    def _loads(self):
        """The coupled load vectors {(form, direction): (n,)}."""
        vectors = {**self.mesh.vectors, **self.mesh.tip_vectors}
        return {(f, d): layout.coupled_vector(b, d) for f, b in vectors.items() for d in (0, 1)}

    def _bands(self, terms):
        """The coupled bands (P, n, 15) of distributed terms ((form, pattern), ...), assembled once."""
        if terms not in self._assembled:
            mesh = self.mesh
            self._assembled[terms] = np.stack([layout.coupled(mesh.matrix(f), p, mesh.n) for f, p in terms])
        return self._assembled[terms]

    def _forms(self, names):
        """The per-direction matrices of the forms ``names`` by diagonals: (nf, 2p + 1, n_dir),
        entry [f, k, J] = A_f[J + k - p, J], p = 3 (an element spans 4 DOFs)."""
        key = ("forms",) + names
        if key not in self._assembled:
            self._assembled[key] = np.stack([layout.diagonals(self.mesh.matrix(f), layout.DIRECTION_BAND)
                                             for f in names])
        return self._assembled[key]

    def coefficients(self, kin):
        """The banded operators (:class:`~flexarm.fem.assembly.FormedOps`) at kinematics ``kin``.

        Parameters
        ----------
        kin : Kinematics
            The motion at nt times.

        Returns
        -------
        FormedOps
            M, C, K (n_dof x n_dof, half-bandwidth 7) and F (n_dof,) at the nt times; on an
            extensible arm the combined BandedOps of :meth:`~flexarm.fem.axial.Stretch.operators`.
        """
        wf = self.weak_form(kin)
        nt, mesh = len(kin.s), self.mesh
        distributed = {}
        for op in "MCK":        # coefficients (nt, P) times the forms' bands (P, n, 15)
            terms = [term for term in wf.distributed if term.op == op]
            distributed[op] = Distributed(np.column_stack([term.coef for term in terms]),
                                          self._bands(tuple((term.form, term.pattern) for term in terms)))
        cells, *shapes = points.at_mass(mesh, kin.s)
        # the mass's share of the axial force on [0, s]: the whole elements left of s ...
        columns, correction = points.slope_left_of(mesh, cells)
        prefix = Prefix(columns, wf.axial_to_s, self._bands((("slope_product", BOTH),))[0])
        # ... and the part of the element holding s, with the point terms: per time, element
        # matrices sum_p c_p(t) outer_p(t) (x) pattern_p, grouped by the product p of shapes
        pairs = ["slope"] + list(dict.fromkeys((term.test, term.trial) for term in wf.point))
        outer = np.empty((nt, len(pairs), 16))
        outer[:, 0] = (points.slope_to(mesh, kin.s, cells) + correction).reshape(nt, 16)
        for p, (test, trial) in enumerate(pairs[1:], 1):     # shapes[order]: the Hermite functions' derivative
            outer[:, p] = (shapes[test][:, :, None] * shapes[trial][:, None, :]).reshape(nt, 16)
        weights = _summed([("K", 0, BOTH, wf.axial_to_s)] + [
            (term.op, pairs.index((term.test, term.trial)), term.pattern, term.coef) for term in wf.point], len(pairs))
        elements = ElementTerms(outer, weights, cells, lambda width: layout.local_index(mesh.n_elements, width))
        F = (np.column_stack([load.coef for load in wf.loads])
             @ np.stack([self._loads[load.form, load.direction] for load in wf.loads]))
        rows = layout.element_rows(cells)
        for load in wf.point_loads:
            r = rows + load.direction
            keep = r >= 0
            F[np.broadcast_to(np.arange(nt)[:, None], r.shape)[keep], r[keep]] += (load.coef[:, None] * shapes[load.test])[keep]
        # for the compiled kernels: the same terms by form, the prefix as slope_product on the
        # columns up to node c (per direction 2 c + 2 of them)
        names = tuple(dict.fromkeys(term.form for term in wf.distributed)) + ("slope_product",)
        coef = _summed([(term.op, names.index(term.form), term.pattern, term.coef) for term in wf.distributed]
                       + [("K", len(names) - 1, BOTH, wf.axial_to_s)], len(names)).reshape(nt, 3, len(names), 2, 2)
        limit = np.full((nt, len(names)), mesh.n_dir, np.int64)
        limit[:, -1] = columns // 2 + 2
        forms = Forms(self._forms(names), coef, limit)
        ops = FormedOps(distributed, prefix, elements, F, HALF_BAND, self._pool, forms)
        if self.stretch is None:
            return ops
        return self.stretch.operators(ops, kin, self.case.arm, self.moving, self.case.beam_weight, self.axial_inertia)

    def nonlinear(self, kin):
        """The terms beyond first order (docs/theory.md 8.3-8.4) at the kinematics ``kin`` of nt
        times: None at order 1, else ``force(i, x, v, a) -> Q (n_dof,)`` at time i (see
        :meth:`~flexarm.arm.system.ArmSystem.nonlinear`), O(n_dof) a call: the compiled
        :func:`~flexarm.fem.higher_order.stepper` (the kinematics' share,
        :func:`~flexarm.fem.higher_order.pieces`, computed a block of times at a time)."""
        if not self.terms:
            return None
        return higher_order.stepper(self, kin)

    def stiffness(self, kin):
        """C1's tangent as :meth:`~flexarm.arm.system.ArmSystem.stiffness` asks: a band of the
        mesh's half-bandwidth (C1 is local to each element; it depends on x alone), compiled
        (:func:`~flexarm.fem.higher_order.compiled_stiffness`)."""
        return higher_order.compiled_stiffness(self, HALF_BAND)

    def field(self, X):
        """Nodal v and w of displacements X (nt, n_dof): two arrays (nt, n_nodes), root included."""
        X = self._bending(X)
        nt = X.shape[0]
        full = np.concatenate([np.zeros((nt, CLAMPED)), X], axis=1)
        return full[:, 0::4], full[:, 1::4]

    def observe(self, t, left, X):
        """Tip v, tip w, v and w under the mass for displacements X (nt, n_dof): (nt, 4)."""
        s = self.kinematics(t, left).s
        X = self._bending(X)
        cells, N, _, _ = points.at_mass(self.mesh, s)
        idx = layout.element_rows(cells)                     # the element's v DOFs
        rows = np.arange(len(s))[:, None]
        under = [np.sum(N * np.where(idx >= 0, X[rows, np.maximum(idx + d, 0)], 0.0), 1) for d in (0, 1)]
        return np.column_stack([X[:, -4], X[:, -3]] + under)

    def _bending(self, X):
        """The bending unknowns (nt, mesh.n) of displacements X (nt, n_dof)."""
        return X if self.stretch is None else X[:, self.stretch.bending]


def _summed(terms, n_slots):
    """Each operator's terms summed by slot: ``out[t, op, slot] = sum coef[t] pattern`` over the terms
    ``(op, slot, pattern, coef)`` (op 'M', 'C' or 'K'; pattern 2 x 2; coef (nt,)), (nt, 3, n_slots, 4),
    as one product of the coefficients (nt, T) with the patterns placed (T, 3 n_slots 4)."""
    placed = np.zeros((len(terms), 3, n_slots, 4))
    for i, (op, slot, pattern, _) in enumerate(terms):
        placed[i, "MCK".index(op), slot] = np.ravel(pattern)
    coefs = np.column_stack([coef for *_, coef in terms])
    return (coefs @ placed.reshape(len(terms), -1)).reshape(len(coefs), 3, n_slots, 4)
