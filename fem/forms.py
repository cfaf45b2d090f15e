"""The distributed terms of the arm's weak form, per unit coefficient, as scikit-fem forms
(u: trial, v: test, on the Hermite basis of one direction, v or w)."""

from skfem import BilinearForm, LinearForm
from skfem.helpers import dd, grad


@BilinearForm
def inertia(u, v, w):
    """int u v dx (times rho A: the beam's inertia, its centrifugal softening, its gyroscopic terms)."""
    return u * v


@BilinearForm
def bending(u, v, w):
    """int u'' v'' dx (times EI)."""
    return dd(u)[0, 0] * dd(v)[0, 0]


@BilinearForm
def axial_rotation(u, v, w):
    """int (L^2 - x^2)/2 u' v' dx: the beam's centripetal axial force per unit rho A Wa^2."""
    x = w.x[0]
    return 0.5 * (w.L**2 - x**2) * grad(u)[0] * grad(v)[0]


@BilinearForm
def axial_weight(u, v, w):
    """int (L - x) u' v' dx: the beam's axial weight per unit rho A g sin(theta) (compressive)."""
    return (w.L - w.x[0]) * grad(u)[0] * grad(v)[0]


@BilinearForm
def slope_product(u, v, w):
    """int u' v' dx, element by element: the mass's share of the axial force acts on [0, s]."""
    return grad(u)[0] * grad(v)[0]


@LinearForm
def moment_arm(v, w):
    """int x v dx: the rigid-body (Euler and centripetal) loads on the beam per unit rho A."""
    return w.x[0] * v


@LinearForm
def weight(v, w):
    """int v dx: the beam's weight across the arm per unit rho A g cos(theta)."""
    return v


#: The bilinear forms by name; the arm's terms (:mod:`flexarm.fem.terms`) refer to these names.
MATRICES = {"inertia": inertia, "bending": bending, "axial_rotation": axial_rotation,
            "axial_weight": axial_weight, "slope_product": slope_product}
#: The linear forms by name.
VECTORS = {"moment_arm": moment_arm, "weight": weight}
