"""The arm's material and section properties (SI units)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError, checked

#: The largest value of each property: far past any physical arm, and small enough that no
#: product in the equations overflows (with the motion's own limits, flexarm.arm.motion).
LIMITS = {"E": (1e13, "Pa"), "rho": (1e5, "kg/m^3"), "A": (1e2, "m^2"), "I_y": (1e3, "m^4"),
          "I_z": (1e3, "m^4"), "L": (1e4, "m"), "m": (1e9, "kg; 0 is a bare arm"), "g": (1e3, "m/s^2; 0 for none"),
          "hub_radius": (1e4, "m"), "tip_mass": (1e9, "kg"), "tip_inertia": (1e17, "kg m^2"),
          "structural_damping": (1e3, "s"), "viscous_damping": (1e12, "N s/m^2")}
#: The properties that may be zero (the others are > 0).
ZERO_OK = ("m", "g", "hub_radius", "tip_mass", "tip_inertia", "structural_damping", "viscous_damping")
#: The properties of an arm of your own (docs/theory.md section 9), each off at its default: with
#: every one at it the arm is the paper's.
EXTENSIONS = {"hub_radius": 0.0, "tip_mass": 0.0, "tip_inertia": 0.0, "structural_damping": 0.0,
              "viscous_damping": 0.0, "extensible": False}


@dataclass(frozen=True)
class Arm:
    """A uniform Euler-Bernoulli arm carrying a point mass; checked when built (each property
    finite and at most its :data:`LIMITS`).

    Parameters
    ----------
    E : float
        Young's modulus (Pa), > 0.
    rho : float
        Density (kg/m^3), > 0.
    A : float
        Section area (m^2), > 0.
    I_y, I_z : float
        Second moments of area (m^4), > 0: I_y for bending in the vertical plane (w), I_z in
        the horizontal plane (v).
    L : float
        Length (m), > 0.
    m : float
        The moving mass (kg), >= 0 (0 is a bare arm).
    g : float
        Gravity (m/s^2), >= 0 (0 for none).
    hub_radius : float
        The clamp's distance (m), >= 0, from the point where the two rotation axes cross, along
        the arm's axis (docs/theory.md 9.1).
    tip_mass : float
        A payload fixed at the tip (kg), >= 0, beside the moving mass.
    tip_inertia : float
        The payload's rotary inertia (kg m^2) about the axes through the tip perpendicular to the
        arm, the same in both bending planes; > 0 needs ``tip_mass > 0`` and at most
        ``tip_mass L^2`` (a radius of gyration within the arm's length).
    structural_damping : float
        Kelvin-Voigt retardation time tau (s), >= 0: stress = E (strain + tau strain rate).
    viscous_damping : float
        A force of -c times the deflection rate per unit length (N s/m^2), >= 0.
    extensible : bool
        The axial stretch with its stiffness EA (docs/theory.md 9.1); False: inextensible.
    """

    E: float
    rho: float
    A: float
    I_y: float
    I_z: float
    L: float
    m: float
    g: float = 9.81
    hub_radius: float = 0.0
    tip_mass: float = 0.0
    tip_inertia: float = 0.0
    structural_damping: float = 0.0
    viscous_damping: float = 0.0
    extensible: bool = False

    def __post_init__(self) -> None:
        for name, (high, unit) in LIMITS.items():
            zero = name in ZERO_OK
            ok = (lambda v: 0 <= v <= high) if zero else (lambda v: 0 < v <= high)
            object.__setattr__(self, name, checked(name, getattr(self, name), ok,
                                                   f"a finite number {'>=' if zero else '>'} 0 and <= {high:g} ({unit})"))
        if isinstance(self.extensible, np.bool_):
            object.__setattr__(self, "extensible", bool(self.extensible))
        if not isinstance(self.extensible, bool):
            raise ParameterError("extensible", self.extensible, "True or False (the axial stretch)")
        if self.tip_inertia > 0 and self.tip_mass == 0:          # docs/theory.md 9.5
            raise ParameterError("tip_inertia", self.tip_inertia, "0 with tip_mass = 0 (a body with rotary "
                                 "inertia has mass)")
        if self.tip_inertia > self.tip_mass * self.L**2:
            raise ParameterError("tip_inertia", self.tip_inertia, f"<= tip_mass L^2 = {self.tip_mass * self.L**2:g} "
                                 "kg m^2 (a radius of gyration within the arm's length: the tip body is a point body)")

    @property
    def extensions(self) -> dict[str, float | bool]:
        """The properties of :data:`EXTENSIONS` away from their defaults, {name: value}: empty for
        the paper's arm."""
        return {k: getattr(self, k) for k, off in EXTENSIONS.items() if getattr(self, k) != off}

    @property
    def EA(self) -> float:
        """Axial stiffness (N)."""
        return self.E * self.A

    @property
    def rho_A(self) -> float:
        """Mass per unit length (kg/m)."""
        return self.rho * self.A

    @property
    def EI_y(self) -> float:
        """Bending stiffness in the vertical plane, for w (N m^2)."""
        return self.E * self.I_y

    @property
    def EI_z(self) -> float:
        """Bending stiffness in the horizontal plane, for v (N m^2)."""
        return self.E * self.I_z


#: The steel arm of the paper's section 4.2.
PAPER_ARM = Arm(E=209e9, rho=7800.0, A=4e-4, I_y=1.33e-8, I_z=1.33e-8, L=2.0, m=1.0, g=9.81)
