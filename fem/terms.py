"""The arm's equations as weak forms on the Hermite mesh, in the rotating frame's own terms.

Test function psi, trial (v, w). Per unit mass, a point of the beam at x has the acceleration
(in the arm's frame, omega its angular velocity, docs/theory.md section 1)

    a_y = v_tt - 2 wx w_t - (wx^2 + wz^2) v + (wz wy - wx') w + (wz' + wx wy) x
    a_z = w_tt + 2 wx v_t - (wx^2 + wy^2) w + (wx' + wy wz) v + (wx wz - wy') x

and the mass has the same at x = s with the total derivatives D v = v_t + s' v_x,
D^2 v = v_tt + 2 s' v_xt + s'' v_x + s'^2 v_xx, and the Coriolis force of its radial
speed, 2 wz s' and -2 wy s'. With bending, the axial force Fx u' psi' and gravity, the weak
form is the sum of the terms listed by :func:`weak_form`; the printed paper differs from it
by the switches E1..E5 (E6 acts in time: :meth:`flexarm.arm.system.ArmSystem.velocity_jump`).

The arm of your own (docs/theory.md section 9) adds, each only where its property is not zero:
the hub radius r_h, which moves every position x to r_h + x (the rigid loads, the mass at
r_h + s, the axial force's share rho A Wa^2 r_h (L - x)); the tip body, the natural boundary
conditions of 9.3 as terms on the tip node's value DOFs (its mass M_t, like the mass's at s = L,
s' = 0) and slope DOFs (its rotary inertia J_t, with b_v, b_w of 9.3), and its pull on the whole
arm; and the damping, tau times the bending form and c times the inertia form in C.
"""

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

# 2 x 2 patterns: rows are the equation (v, w), columns the unknown (v, w)
BOTH = ((1, 0), (0, 1))      # the same term in both directions
GYRO = ((0, 1), (-1, 0))     # gyroscopic: +1 in the v equation on w, -1 in the w equation on v
V_ONLY = ((1, 0), (0, 0))
W_ONLY = ((0, 0), (0, 1))
V_ON_W = ((0, 1), (0, 0))    # the v equation's term in w
W_ON_V = ((0, 0), (1, 0))    # the w equation's term in v

VALUE, SLOPE, CURVATURE = 0, 1, 2


class Term(NamedTuple):
    """A distributed term: coef (nt,) times the form (a name in :data:`flexarm.fem.forms.MATRICES`)
    with a 2 x 2 pattern, in operator op ('M', 'C' or 'K')."""

    op: str
    form: str
    pattern: tuple
    coef: np.ndarray


class PointTerm(NamedTuple):
    """A term at the mass: coef (nt,) times the Hermite functions' derivatives of orders test and
    trial there (:data:`VALUE`, :data:`SLOPE`, :data:`CURVATURE`) with a pattern, in operator op."""

    op: str
    test: int
    trial: int
    pattern: tuple
    coef: np.ndarray


class Load(NamedTuple):
    """A distributed load: coef (nt,) times the form (a name in :data:`flexarm.fem.forms.VECTORS`)
    on direction 0 (v) or 1 (w)."""

    form: str
    direction: int
    coef: np.ndarray


class PointLoad(NamedTuple):
    """A load at the mass: coef (nt,) times the Hermite functions' derivative of order test there,
    on direction 0 (v) or 1 (w)."""

    test: int
    direction: int
    coef: np.ndarray


@dataclass(frozen=True)
class WeakForm:
    """The terms of the weak form at nt times (every coefficient an array (nt,)): distributed
    (:class:`Term`), point (:class:`PointTerm`), loads (:class:`Load`), point_loads
    (:class:`PointLoad`), and axial_to_s, the coefficient of int_0^s u' v' dx (both
    directions) in K: the mass's share of the axial force on [0, s]."""

    distributed: list
    axial_to_s: np.ndarray
    point: list
    loads: list
    point_loads: list


def weak_form(kin, arm, formulation, moving="mass", beam_weight=True, axial_inertia=False):
    """The weak form's terms at the kinematics of nt times.

    Parameters
    ----------
    kin : Kinematics
        The motion at nt times (arrays (nt,), SI units).
    arm : Arm
    formulation : Formulation
    moving : {'mass', 'load'}
        The moving mass, or its weight without its inertia.
    beam_weight : bool
        False drops every rho A g term.
    axial_inertia : bool
        Term A (docs/theory.md 8.2): the mass's axial inertia m s'' compresses [0, s].

    Returns
    -------
    WeakForm
    """
    S, C = np.sin(kin.theta), np.cos(kin.theta)
    s, ds, dds = kin.s, kin.ds, kin.dds
    dalpha, ddalpha, dtheta, ddtheta = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta
    wx, wy, wz = -dalpha * S, -dtheta, -dalpha * C                   # the frame's angular velocity
    dwx, dwy, dwz = -(ddalpha * S + dalpha * dtheta * C), -ddtheta, -(ddalpha * C - dalpha * dtheta * S)
    rA, g = arm.rho_A, arm.g
    m_i = arm.m if moving == "mass" else 0.0                         # inertia of the mass
    m_g = arm.m                                                      # weight of the mass
    g_b = g if beam_weight else 0.0
    soft_v, soft_w = wx**2 + wz**2, wx**2 + wy**2                    # centrifugal softening
    couple_vw, couple_wv = wz * wy - dwx, dwx + wy * wz               # cross terms of a_y, a_z
    rigid_v, rigid_w = dwz + wx * wy, wx * wz - dwy                   # accelerations of the undeformed arm
    Wa2 = wy**2 + wz**2 if formulation.E4 else dtheta**2 + dalpha**2   # centripetal factor along the arm
    one = np.ones_like(s)
    r_h = arm.hub_radius
    x_m = s + r_h                                                    # the mass's distance from the axes

    distributed = [
        Term("M", "inertia", BOTH, rA * one),
        Term("C", "inertia", GYRO, -2 * wx * rA),
        Term("K", "bending", ((arm.EI_z, 0.0), (0.0, arm.EI_y)), one),          # EI_z v_xx, EI_y w_xx
        Term("K", "inertia", V_ONLY, -soft_v * rA), Term("K", "inertia", W_ONLY, -soft_w * rA),
        Term("K", "inertia", V_ON_W, couple_vw * rA), Term("K", "inertia", W_ON_V, couple_wv * rA),
        Term("K", "axial_rotation", BOTH, rA * Wa2),
        Term("K", "axial_weight", BOTH, -rA * g_b * S),
    ]
    euler_v = rigid_v if formulation.E3 else rigid_v - ddalpha * C   # printed: alpha'' counted twice
    loads = [Load("moment_arm", 0, rA * euler_v), Load("moment_arm", 1, rA * rigid_w)]
    if formulation.E5:
        loads.append(Load("weight", 1, rA * g_b * C))
    if r_h:                 # the beam's points at r_h + x: its share of Fx, rho A Wa^2 r_h (L - x), and the rigid loads
        distributed.append(Term("K", "axial_weight", BOTH, rA * Wa2 * r_h))
        loads += [Load("weight", 0, rA * euler_v * r_h), Load("weight", 1, rA * rigid_w * r_h)]
    distributed += _damping(arm, one)
    tip = _tip_body(arm, S, C, wx, wy, wz, Wa2, soft_v, soft_w, couple_vw, couple_wv, rigid_v, rigid_w, one)
    distributed += tip.distributed
    loads += tip.loads

    N, N1, N2 = VALUE, SLOPE, CURVATURE
    point = [
        PointTerm("M", N, N, BOTH, m_i * one),
        PointTerm("C", N, N, GYRO, -2 * wx * m_i),
        PointTerm("K", N, N, V_ONLY, -soft_v * m_i), PointTerm("K", N, N, W_ONLY, -soft_w * m_i),
        PointTerm("K", N, N, W_ON_V, couple_wv * m_i),
        PointTerm("K", N, N1, BOTH, m_i * dds),
    ]
    if formulation.E1:      # D^2 v of the moving mass: 2 s' v_xt and s'^2 v_xx
        point += [PointTerm("C", N, N1, BOTH, 2 * m_i * ds), PointTerm("K", N, N2, BOTH, m_i * ds**2)]
    else:                   # printed: phi(s) differentiated as if s stood still
        point += [PointTerm("C", N1, N, BOTH, m_i * ds), PointTerm("C", N, N1, BOTH, -m_i * ds),
                  PointTerm("K", N1, N1, BOTH, -m_i * ds**2)]
    if formulation.E2:      # the mass's own share of the cross terms, and the convective part of -2 wx D w
        point += [PointTerm("K", N, N, V_ON_W, couple_vw * m_i),
                  PointTerm("K", N, N1, V_ON_W, -2 * wx * ds * m_i), PointTerm("K", N, N1, W_ON_V, 2 * wx * ds * m_i)]
    point_loads = [PointLoad(N, 0, m_i * (rigid_v * x_m + 2 * wz * ds)),
                   PointLoad(N, 1, m_i * (rigid_w * x_m - 2 * wy * ds) + m_g * g * C)]
    if not formulation.E1:
        point_loads += [PointLoad(N1, 0, m_i * x_m * ds * dalpha * C), PointLoad(N1, 1, -m_i * x_m * ds * dtheta)]
    axial_to_s = m_i * Wa2 * x_m - m_g * g * S - (m_i * dds if axial_inertia else 0.0)
    return WeakForm(distributed, axial_to_s, point, loads, point_loads)


def _damping(arm, one):
    """The damping's terms of C (docs/theory.md 9.2, Rayleigh's D): Kelvin-Voigt tau EI on the
    bending form (each direction its EI), viscous c on the inertia form; none where both are 0."""
    tau, c = arm.structural_damping, arm.viscous_damping
    out = []
    if tau:
        out.append(Term("C", "bending", ((tau * arm.EI_z, 0.0), (0.0, tau * arm.EI_y)), one))
    if c:
        out.append(Term("C", "inertia", BOTH, c * one))
    return out


class TipTerms(NamedTuple):
    """The tip body's distributed terms (:class:`Term`, on the tip forms and the whole arm's
    slope_product) and loads (:class:`Load`)."""

    distributed: list
    loads: list


def _tip_body(arm, S, C, wx, wy, wz, Wa2, soft_v, soft_w, couple_vw, couple_wv, rigid_v, rigid_w, one):
    """The tip body's terms (docs/theory.md 9.3's tip conditions): M_t times the acceleration of the
    point r_h + L on the tip's value DOFs (``tip_value``) with its weight, J_t times b_v, b_w on its
    slope DOFs (``tip_slope``: the tilt's inertia, its gyroscopic, Euler and propeller moments), and
    its pull M_t (Wa^2 (r_h + L) - g S) on the whole arm's slopes. Wa2 is the formulation's
    centripetal factor of Fx (E4); the propeller moment's is the kinematics' wy^2 + wz^2. The same in
    every formulation (9.5): the paper has no tip body. None where M_t = J_t = 0."""
    M_t, J_t = arm.tip_mass, arm.tip_inertia
    distributed, loads = [], []
    if not (M_t or J_t):
        return TipTerms(distributed, loads)
    x_t = arm.hub_radius + arm.L                                     # the tip's distance from the axes
    for form, inertia, spin_v, spin_w, rigid in (
            ("tip_value", M_t, -soft_v, -soft_w, x_t),
            # b_v, b_w: (Wa^2 - wx^2 - wz^2) v', (Wa^2 - wx^2 - wy^2) w', the tilt's rigid rate (1 - u') = 1
            ("tip_slope", J_t, wy**2 - wx**2, wz**2 - wx**2, 1.0)):
        if not inertia:
            continue
        distributed += [
            Term("M", form, BOTH, inertia * one),
            Term("C", form, GYRO, -2 * wx * inertia),
            Term("K", form, V_ONLY, spin_v * inertia), Term("K", form, W_ONLY, spin_w * inertia),
            Term("K", form, V_ON_W, couple_vw * inertia), Term("K", form, W_ON_V, couple_wv * inertia),
        ]
        loads += [Load(form, 0, inertia * rigid_v * rigid), Load(form, 1, inertia * rigid_w * rigid)]
    if M_t:
        loads.append(Load("tip_value", 1, M_t * arm.g * C))      # its weight
        distributed.append(Term("K", "slope_product", BOTH, M_t * (Wa2 * x_t - arm.g * S)))
    return TipTerms(distributed, loads)
