"""The arm's equations as weak forms on the Hermite mesh, in the rotating frame's own terms.

Test function psi, trial (v, w). Per unit mass, a point of the beam at x has the acceleration
(in the arm's frame, omega its angular velocity, docs/theory.md section 1)

    a_y = v_tt - 2 wx w_t - (wx^2 + wz^2) v + (wz wy - wx') w + (wz' + wx wy) x
    a_z = w_tt + 2 wx v_t - (wx^2 + wy^2) w + (wx' + wy wz) v + (wx wz - wy') x

and the mass has the same at x = s with the total derivatives D v = v_t + s' v_x,
D^2 v = v_tt + 2 s' v_xt + s'' v_x + s'^2 v_xx, and the Coriolis force of its radial
speed, 2 wz s' and -2 wy s'. With bending, the axial force Fx u' psi' and gravity, the weak
form is the sum of the terms listed by :func:`weak_form`; the printed paper differs from it
by the switches E1..E5 (E6 acts in time, in arm.system).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from arm.system import ArmSystem

from .banded import LazyBandedOps, Pool
from .mesh import CLAMPED, HALF_BAND, Mesh

# 2 x 2 patterns: rows are the equation (v, w), columns the unknown (v, w)
I = ((1, 0), (0, 1))
J = ((0, 1), (-1, 0))        # gyroscopic: +1 in the v equation on w, -1 in the w equation on v
V = ((1, 0), (0, 0))
W = ((0, 0), (0, 1))
VW = ((0, 1), (0, 0))        # the v equation's term in w
WV = ((0, 0), (1, 0))        # the w equation's term in v

VALUE, SLOPE, CURVATURE = 0, 1, 2


@dataclass
class WeakForm:
    """The terms of the weak form at nt times; every coefficient is an array (nt,).

    distributed: (operator, form, pattern, coefficient), form a name in Mesh.matrices;
    axial_to_s: coefficient of int_0^s u' v' dx (identity pattern), in K;
    point: (operator, (test, trial), pattern, coefficient), test and trial derivative
    orders of the Hermite functions at the mass; loads: (form, direction, coefficient),
    form a name in Mesh.vectors; point_loads: (test, direction, coefficient).
    """

    distributed: list
    axial_to_s: np.ndarray
    point: list
    loads: list
    point_loads: list


def weak_form(kin, arm, formulation, moving="mass", beam_weight=True):
    """The weak form's terms for kinematics ``kin`` (arrays (nt,))."""
    F = formulation
    S, C = np.sin(kin.theta), np.cos(kin.theta)
    da, dda, dt, ddt, s, ds, dds = kin.dalpha, kin.ddalpha, kin.dtheta, kin.ddtheta, kin.s, kin.ds, kin.dds
    wx, wy, wz = -da * S, -dt, -da * C                               # the frame's angular velocity
    dwx, dwy, dwz = -(dda * S + da * dt * C), -ddt, -(dda * C - da * dt * S)
    rA, g = arm.rho_A, arm.g
    m_i = arm.m if moving == "mass" else 0.0                         # inertia of the mass
    m_g = arm.m                                                      # weight of the mass
    g_b = g if beam_weight else 0.0
    soft_v, soft_w = wx**2 + wz**2, wx**2 + wy**2                    # centrifugal softening
    couple_vw, couple_wv = wz * wy - dwx, dwx + wy * wz               # cross terms of a_y, a_z
    rigid_v, rigid_w = dwz + wx * wy, wx * wz - dwy                   # accelerations of the undeformed arm
    Wa2 = wy**2 + wz**2 if F.E4 else dt**2 + da**2                   # centripetal factor along the arm
    one = np.ones_like(s)

    distributed = [
        ("M", "inertia", I, rA * one),
        ("C", "inertia", J, -2 * wx * rA),
        ("K", "bending", ((arm.EI_z, 0.0), (0.0, arm.EI_y)), one),          # EI_z v_xx, EI_y w_xx
        ("K", "inertia", V, -soft_v * rA), ("K", "inertia", W, -soft_w * rA),
        ("K", "inertia", VW, couple_vw * rA), ("K", "inertia", WV, couple_wv * rA),
        ("K", "axial_rotation", I, rA * Wa2),
        ("K", "axial_weight", I, -rA * g_b * S),
    ]
    euler_v = rigid_v if F.E3 else rigid_v - dda * C                # printed: alpha'' counted twice
    loads = [("moment_arm", 0, rA * euler_v), ("moment_arm", 1, rA * rigid_w)]
    if F.E5:
        loads.append(("weight", 1, rA * g_b * C))

    N, N1, N2 = VALUE, SLOPE, CURVATURE
    point = [
        ("M", (N, N), I, m_i * one),
        ("C", (N, N), J, -2 * wx * m_i),
        ("K", (N, N), V, -soft_v * m_i), ("K", (N, N), W, -soft_w * m_i),
        ("K", (N, N), WV, couple_wv * m_i),
        ("K", (N, N1), I, m_i * dds),
    ]
    if F.E1:     # D^2 v of the moving mass: 2 s' v_xt and s'^2 v_xx
        point += [("C", (N, N1), I, 2 * m_i * ds), ("K", (N, N2), I, m_i * ds**2)]
    else:        # printed: phi(s) differentiated as if s stood still
        point += [("C", (N1, N), I, m_i * ds), ("C", (N, N1), I, -m_i * ds),
                  ("K", (N1, N1), I, -m_i * ds**2)]
    if F.E2:     # the mass's own share of the cross terms, and the convective part of -2 wx D w
        point += [("K", (N, N), VW, couple_vw * m_i),
                  ("K", (N, N1), VW, -2 * wx * ds * m_i), ("K", (N, N1), WV, 2 * wx * ds * m_i)]
    point_loads = [(N, 0, m_i * (rigid_v * s + 2 * wz * ds)),
                   (N, 1, m_i * (rigid_w * s - 2 * wy * ds) + m_g * g * C)]
    if not F.E1:
        point_loads += [(N1, 0, m_i * s * ds * da * C), (N1, 1, -m_i * s * ds * dt)]
    axial_to_s = m_i * Wa2 * s - m_g * g * S
    return WeakForm(distributed, axial_to_s, point, loads, point_loads)


class FemSystem(ArmSystem):
    """A case on a Hermite mesh: x holds (v, w, v', w') node by node, the root's removed."""

    kernel = "direct"       # banded solves step by step (arm.integrate)

    def __init__(self, case, n_elements=32, formulation="consistent", moving="mass", grading=1.0):
        super().__init__(case, formulation, moving)
        self.mesh = Mesh(case.arm.L, n_elements, grading)
        self.n_dof = self.mesh.n
        self.step_bytes = 8 * (2 * self.n_dof + 400)     # per time of a batch: F, X, element matrices
        self._pool, self._assembled = Pool(), {}

    def weak_form(self, kin):
        return weak_form(kin, self.case.arm, self.formulation, self.moving, self.case.beam_weight)

    @cached_property
    def _loads(self):
        """The coupled load vectors {(form, direction): (n,)}."""
        mesh = self.mesh
        return {(f, d): mesh.coupled_vector(mesh.vectors[f], d) for f in mesh.vectors for d in (0, 1)}

    def _pieces(self, terms):
        """The coupled bands (P, n, 15) of distributed terms ((form, pattern), ...), assembled once."""
        if terms not in self._assembled:
            mesh = self.mesh
            self._assembled[terms] = np.stack([mesh.coupled(mesh.matrices[f], p) for f, p in terms])
        return self._assembled[terms]

    def coefficients(self, kin):
        wf = self.weak_form(kin)
        nt, mesh = len(kin.s), self.mesh
        parts = {}
        for op in "MCK":        # distributed: coefficients (nt, P) times the forms' bands (P, n, 15)
            terms = [(form, pattern, c) for o, form, pattern, c in wf.distributed if o == op]
            parts[op] = (np.column_stack([c for *_, c in terms]), self._pieces(tuple(t[:2] for t in terms)))
        cells, *shapes = mesh.at_mass(kin.s)
        # the mass's share of the axial force on [0, s]: the whole elements left of s ...
        columns, correction = mesh.slope_left_of(cells)
        prefix = (columns, wf.axial_to_s, self._pieces((("slope_product", I),))[0])
        # ... and the part of the element holding s, with the point terms: per time, element
        # matrices sum_k c_k(t) outer_k(t) (x) pattern_k, grouped by the product of shapes
        outer = {"slope": (mesh.slope_to(kin.s, cells) + correction).reshape(nt, 16)}
        weights = {("K", "slope"): wf.axial_to_s[:, None] * np.ravel(I)}
        for op, (test, trial), pattern, c in wf.point:
            if (test, trial) not in outer:
                outer[test, trial] = (shapes[test][:, :, None] * shapes[trial][:, None, :]).reshape(nt, 16)
            w = weights.setdefault((op, (test, trial)), np.zeros((nt, 4)))
            w += c[:, None] * np.ravel(pattern)
        local = {}                                           # [t, (a, b), (d, e)]: entry (2a + d, 2b + e)
        for op in "MCK":
            keys = [key for o, key in weights if o == op]
            local[op] = np.matmul(np.stack([outer[k] for k in keys], -1), np.stack([weights[op, k] for k in keys], 1))
        F = np.column_stack([c for *_, c in wf.loads]) @ np.stack([self._loads[f, d] for f, d, _ in wf.loads])
        rows = 4 * cells[:, None] - CLAMPED + 2 * np.arange(4)[None, :]
        for test, d, c in wf.point_loads:
            r = rows + d
            keep = r >= 0
            F[np.broadcast_to(np.arange(nt)[:, None], r.shape)[keep], r[keep]] += (c[:, None] * shapes[test])[keep]
        return LazyBandedOps(parts, prefix, local, cells, mesh.local_index, F, HALF_BAND, self._pool)

    def field(self, X):
        """Nodal v and w of displacements X (nt, n_dof): two arrays (nt, n_nodes), root included."""
        nt = X.shape[0]
        full = np.concatenate([np.zeros((nt, CLAMPED)), X], axis=1)
        return full[:, 0::4], full[:, 1::4]

    def observe(self, t, left, X):
        """Tip v, tip w, v and w under the mass for displacements X (nt, n_dof): (nt, 4)."""
        s = self.case.motion.evaluate(t, left).s
        cells, N, _, _ = self.mesh.at_mass(s)
        idx = 4 * cells[:, None] - CLAMPED + 2 * np.arange(4)[None, :]      # the element's v DOFs
        rows = np.arange(len(s))[:, None]
        under = [np.sum(N * np.where(idx >= 0, X[rows, np.maximum(idx + d, 0)], 0.0), 1) for d in (0, 1)]
        return np.column_stack([X[:, -4], X[:, -3]] + under)
