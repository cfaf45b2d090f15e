"""The arm's material and section properties (SI units)."""

from __future__ import annotations

from dataclasses import dataclass

from .errors import checked

#: The largest value of each property: far past any physical arm, and small enough that no
#: product in the equations overflows (with the motion's own limits, flexarm.arm.motion).
LIMITS = {"E": (1e13, "Pa"), "rho": (1e5, "kg/m^3"), "A": (1e2, "m^2"), "I_y": (1e3, "m^4"),
          "I_z": (1e3, "m^4"), "L": (1e4, "m"), "m": (1e9, "kg; 0 is a bare arm"), "g": (1e3, "m/s^2; 0 for none")}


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
    """

    E: float
    rho: float
    A: float
    I_y: float
    I_z: float
    L: float
    m: float
    g: float = 9.81

    def __post_init__(self) -> None:
        for name, (high, unit) in LIMITS.items():
            zero = name in ("m", "g")
            ok = (lambda v: 0 <= v <= high) if zero else (lambda v: 0 < v <= high)
            object.__setattr__(self, name, checked(name, getattr(self, name), ok,
                                                   f"a finite number {'>=' if zero else '>'} 0 and <= {high:g} ({unit})"))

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
