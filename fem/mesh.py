"""The arm's mesh: a scikit-fem MeshLine on [0, L] with Hermite elements, and the forms of
:mod:`flexarm.fem.forms` assembled on it (per direction)."""

from functools import cached_property, lru_cache

import numpy as np
from scipy import sparse
from skfem import Basis, ElementLineHermite, MeshLine

from ..arm.spec import option, resolution
from . import forms
from .layout import CLAMPED


class Mesh:
    """A MeshLine on [0, L] with n_elements Hermite elements, uniform or graded.

    Parameters
    ----------
    L : float
        The arm's length (m).
    n_elements : int
        1 to :data:`flexarm.arm.spec.MAX_ELEMENTS`.
    grading : float
        The ratio of the last element's length to the first's (1: uniform; > 1 refines towards
        the root, < 1 towards the tip), a geometric progression; 1e-3 to 1e3.

    Attributes
    ----------
    nodes : ndarray, shape (n_elements + 1,)
        Node positions (m).
    basis : skfem.CellBasis
        The Hermite basis of one direction (value and slope at each node).
    n_dir, n : int
        Unknowns per direction with the root, and of the coupled system without it.
    assembled : dict
        The coupled bands and diagonals of its forms that systems on it have asked for
        (:class:`~flexarm.fem.system.FemSystem`), by key: they depend on the mesh alone.
    """

    def __init__(self, L, n_elements=32, grading=1.0):
        n_elements = resolution("fem", n_elements)
        grading = option("fem", "grading", grading)
        self.L, self.n_elements = float(L), n_elements
        if grading == 1.0 or n_elements == 1:
            nodes = np.linspace(0.0, L, n_elements + 1)
        else:
            r = grading ** (1.0 / (n_elements - 1))
            sizes = r ** np.arange(n_elements)
            nodes = np.concatenate([[0.0], np.cumsum(sizes) / np.sum(sizes) * L])
            nodes[-1] = L
        self.nodes = nodes
        self.mesh = MeshLine(nodes)
        self.element = ElementLineHermite()
        self.basis = Basis(self.mesh, self.element, intorder=8)
        self.n_dir = self.basis.N                        # DOFs per direction, root included
        self.n = 2 * self.n_dir - CLAMPED                # unknowns of the coupled system
        self.assembled = {}                              # the systems' coupled forms on it, by key

    @cached_property
    def matrices(self):
        """The per-direction matrices {name: CSR (n_dir, n_dir)} of :data:`forms.MATRICES`."""
        return {k: f.assemble(self.basis, L=self.L) for k, f in forms.MATRICES.items()}

    @cached_property
    def vectors(self):
        """The per-direction load vectors {name: (n_dir,)} of :data:`forms.VECTORS`."""
        return {k: f.assemble(self.basis) for k, f in forms.VECTORS.items()}

    @cached_property
    def tip_dofs(self):
        """The tip node's Hermite DOFs per direction: {"tip_value": its value's, "tip_slope": its
        slope's} (indices into n_dir). They are the tip's value and slope exactly, so the tip body's
        terms (docs/theory.md 9.3, its natural boundary conditions) act on them alone."""
        tip = int(np.argmax(self.mesh.p[0]))
        value, slope = self.basis.nodal_dofs[:, tip]
        return {"tip_value": int(value), "tip_slope": int(slope)}

    @cached_property
    def tip_matrices(self):
        """The tip body's per-direction matrices {name: CSR (n_dir, n_dir)}: one unit entry at the
        tip's value DOF (``tip_value``, its translation: N(L)^T N(L)) or slope DOF (``tip_slope``,
        its tilt: N'(L)^T N'(L))."""
        unit = lambda k: sparse.csr_matrix(([1.0], ([k], [k])), shape=(self.n_dir, self.n_dir))
        return {name: unit(k) for name, k in self.tip_dofs.items()}

    @cached_property
    def tip_vectors(self):
        """The tip body's per-direction load vectors {name: (n_dir,)}: N(L) (``tip_value``) and
        N'(L) (``tip_slope``), unit vectors at the tip's DOFs."""
        out = {name: np.zeros(self.n_dir) for name in self.tip_dofs}
        for name, k in self.tip_dofs.items():
            out[name][k] = 1.0
        return out

    def matrix(self, name):
        """The per-direction matrix of the form ``name``: :attr:`matrices` or :attr:`tip_matrices`."""
        return self.matrices[name] if name in forms.MATRICES else self.tip_matrices[name]

    def vector(self, name):
        """The per-direction load vector ``name``: :attr:`vectors` or :attr:`tip_vectors`."""
        return self.vectors[name] if name in forms.VECTORS else self.tip_vectors[name]

    @cached_property
    def slope_elements(self):
        """int u' v' over each element: (n_elements, 4, 4) local matrices."""
        return forms.slope_product.elemental(self.basis).tolocal()


def shared(L, n_elements=32, grading=1.0):
    """The :class:`Mesh` of these arguments (checked as there first), one per process: its forms,
    assembled once (:attr:`Mesh.matrices`, the systems' :attr:`Mesh.assembled`), serve every run
    on it."""
    return _shared(float(L), resolution("fem", n_elements), option("fem", "grading", grading))


@lru_cache(maxsize=16)
def _shared(L, n_elements, grading):
    return Mesh(L, n_elements, grading)
