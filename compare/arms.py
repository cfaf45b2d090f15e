"""The arms of your own that compare runs a paper case with (docs/theory.md section 9): each of the
arm's own properties alone, and all of them together, on the paper's steel arm.

An arm variant is named (:data:`ARMS`); :func:`with_arm` gives a case with it. The agreement table
(:mod:`.agreement`) and the report's section on the arm of your own run :data:`CASES` with each.

    >>> from flexarm.compare import arms
    >>> case = arms.with_arm("case5", "hub")
    >>> case.name, case.arm.hub_radius
    ('case5+hub', 0.5)
"""

from dataclasses import replace
from functools import cache

from ..arm import cases, solvers
from ..arm.errors import ParameterError

#: The payload of :data:`ARMS`: 0.5 kg (0.08 of the arm's 6.24 kg), its radius of gyration 5 cm
#: (1/40 of L: a point body, docs/theory.md 9.7), so J_t = 0.5 kg x (0.05 m)^2.
PAYLOAD = dict(tip_mass=0.5, tip_inertia=0.5 * 0.05**2)
#: Kelvin-Voigt damping of the paper's arm: tau = 1 ms, zeta_k = tau omega_k / 2, 1.3 % of critical on
#: its lowest bending mode (26.2 rad/s), 8.2 % on the second, overdamped past omega = 2 / tau.
STRUCTURAL = dict(structural_damping=1e-3)
#: Viscous damping of the paper's arm: c = 2 N s/m^2, zeta_k = c / (2 rho A omega_k), 1.2 % of critical
#: on its lowest bending mode, 0.19 % on the second.
VISCOUS = dict(viscous_damping=2.0)

#: The arm variants by name: the Arm fields each sets (docs/theory.md section 9), on the paper's arm.
ARMS: dict[str, dict[str, float | bool]] = {
    "hub": dict(hub_radius=0.5),
    "payload": PAYLOAD,
    "structural": STRUCTURAL,
    "viscous": VISCOUS,
    "stretch": dict(extensible=True),
    "all": dict(hub_radius=0.5, **PAYLOAD, **STRUCTURAL, **VISCOUS, extensible=True),
}
#: What each variant is, in words (for tables and the report).
WORDS = {
    "hub": "hub radius 0.5 m",
    "payload": "a 0.5 kg tip payload (J_t = 1.25e-3 kg m^2)",
    "structural": "Kelvin-Voigt damping tau = 1 ms",
    "viscous": "viscous damping c = 2 N s/m^2",
    "stretch": "axial stretch",
    "all": "all of them together",
}
#: The registered cases that the agreement table runs with every arm variant: case 5, the paper's
#: smooth case (no rate step), whose free vibration after t = 8 s shows the damping.
CASES = ("case5",)


def check(name):
    """``name`` as an arm variant's name, or ParameterError naming ``arm`` and the valid ones."""
    if not isinstance(name, str) or name not in ARMS:
        raise ParameterError("arm", name, "one of " + ", ".join(ARMS) + " (the arm variants of flexarm.compare.arms)")
    return name


def properties(name):
    """The Arm fields of variant ``name`` away from the paper's arm's, {field: value}."""
    return dict(ARMS[check(name)])


@cache
def _with_arm(case, name):
    return replace(case, name=f"{case.name}+{name}", arm=replace(case.arm, **ARMS[name]))


def with_arm(case, name, **options):
    """``case`` (a registered name, a file or a Case, with ``options`` of
    :func:`~flexarm.arm.cases.get`) with arm variant ``name`` (None: the case as it is), named
    ``<case>+<name>``; built once per case and name."""
    case = cases.get(case, **options)
    return case if name is None else _with_arm(case, check(name))


def modelled(name, solver):
    """Whether ``solver`` (a registered name) models every property of arm variant ``name``
    (its record's ``arm_properties``); True for None, the paper's arm."""
    return name is None or set(properties(name)) <= set(solvers.get(solver).arm_properties)


def unmodelled(name, solver):
    """The properties of arm variant ``name`` that ``solver`` does not model, in :data:`ARMS`'s order."""
    have = set(solvers.get(solver).arm_properties)
    return [k for k in properties(name) if k not in have]

