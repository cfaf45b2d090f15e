"""The arm as an Exudyn multibody model: geometrically exact, extensible ANCF cable elements
(Euler-Bernoulli bending in both planes) clamped to a root whose direction is prescribed, the
moving mass as a point mass tied to the material point under it, and the arm's own properties
(docs/theory.md section 9): the root at the hub radius, a tip body on the tip node, Kelvin-Voigt
damping in the cable and the damping relative to the turning frame (:mod:`.frame`).

Everything here is in the global frame of THEORY section 1 (Z up, gravity along -Z); the
solver (:mod:`flexarm.multibody.solver`) projects the result onto the frame turning with the
root. Nothing here knows the linear model's equations.
"""

from dataclasses import dataclass

import numpy as np

from ..arm.errors import ParameterError
from .frame import FrameForces

INSTALL = 'pip install "flexarm[exudyn]"'


def exudyn():
    """The ``exudyn`` module, or a ParameterError that says how to install it."""
    try:
        import exudyn
    except ImportError:
        raise ParameterError("solver", "exudyn", f"a solver whose package is installed: {INSTALL} "
                             "(or pip install exudyn)") from None
    return exudyn


def axes(alpha, theta):
    """The rotating frame's axes e_x, e_y, e_z in global components (columns of A = A1 A2,
    paper Eq. 2), for arrays of poses: shape (3, k, 3), ``axes[i, j]`` is e_i at pose j."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    z = np.zeros_like(ca)
    return np.array([np.stack([ca * ct, -sa * ct, st], -1),        # A e_x: the arm's axis
                     np.stack([sa, ca, z], -1),                   # A e_y
                     np.stack([-ca * st, sa * st, ct], -1)])      # A e_z


@dataclass
class Model:
    """An assembled Exudyn system of the arm and handles to its parts.

    Attributes
    ----------
    mbs : exudyn MainSystem
    container : exudyn SystemContainer
        Keeps ``mbs`` alive.
    h : float
        Element length (m); ``cables[e]`` spans [e h, (e + 1) h] of the undeformed arm.
    cables : list of int
        The ANCF cable objects, root to tip.
    slope : list of int
        The three coordinate constraints that prescribe the root's slope vector (x, y, z): their
        offsets are the slope's displacement from (1, 0, 0), set before each step (:meth:`clamp`).
    root : list of int
        The three coordinate constraints that hold the root node at ``hub`` e_x: offsets ``hub``
        times the slope's (set only for ``hub > 0``).
    points : list of int
        Per element, a body-position marker that is moved to the mass along the element.
    carriers : list of int
        Per element, the spherical joint that ties the mass to ``points[e]`` (a moving mass),
        or the force ``-m g e_Z`` applied there (a moving load); one is active at a time.
    moving : {'mass', 'load'}
    hub : float
        The hub radius r_h (m): the root's distance from the origin along e_x.
    frame : FrameForces or None
        The damping relative to the turning frame (viscous, and the Kelvin-Voigt bending
        damping's frame share), set before each step (:meth:`turn`); None without damping.
    """

    mbs: object
    container: object
    h: float
    cables: list
    slope: list
    points: list
    carriers: list
    moving: str
    root: list
    hub: float = 0.0
    frame: FrameForces | None = None

    def clamp(self, offset):
        """Prescribe the root slope e_x - (1, 0, 0) = ``offset`` (3,) for the coming step (and
        the root's position r_h e_x, its displacement r_h times ``offset``)."""
        for item, value in zip(self.slope, offset):
            self.mbs.SetObjectParameter(item, "offset", float(value))
        if self.hub:
            for item, value in zip(self.root, offset):
                self.mbs.SetObjectParameter(item, "offset", self.hub * float(value))

    def turn(self, e_x, omega):
        """Set the damping relative to the turning frame for the coming step: the arm's axis
        ``e_x`` (3,) and the frame's angular velocity ``omega`` (3,, rad/s), global components."""
        if self.frame is not None:
            self.frame.turn(e_x, omega)

    def element(self, s):
        """The element holding arc length ``s`` (m) and the local coordinate there: (e, x)."""
        return _element(s, self.h, len(self.cables))

    def place(self, e_old, s, weight):
        """Move the mass (or load) to arc length ``s`` (m) from element ``e_old``; return its element."""
        e, x = self.element(s)
        mbs = self.mbs
        if e != e_old:
            if self.moving == "mass":
                mbs.SetObjectParameter(self.carriers[e_old], "activeConnector", False)
                mbs.SetObjectParameter(self.carriers[e], "activeConnector", True)
            else:
                mbs.SetLoadParameter(self.carriers[e_old], "loadVector", [0.0, 0.0, 0.0])
                mbs.SetLoadParameter(self.carriers[e], "loadVector", [0.0, 0.0, -weight])
        mbs.SetMarkerParameter(self.points[e], "localPosition", [x, 0.0, 0.0])
        return e

    def position(self, s):
        """The current global position (m) of the arm's material point at arc length ``s``: (3,)."""
        exu = exudyn()
        e, x = self.element(s)
        return np.asarray(self.mbs.GetObjectOutputBody(self.cables[e], exu.OutputVariableType.Position,
                                                       localPosition=[x, 0.0, 0.0]))


def _element(s, h, n):
    e = min(int(s // h), n - 1)
    return e, s - e * h


def build(case, n_elements, moving):
    """The Exudyn model of a case's arm, clamped at the hub radius r_h from the origin, straight
    and at rest in the t = 0 pose (its reference configuration lies along X from (r_h, 0, 0), the
    pose alpha = theta = 0; :meth:`Model.clamp` turns it), with the mass (or load) at s(0).

    The arm's own properties (docs/theory.md 9.1-9.2):

    * ``hub_radius``: node k at r_h + k h, the root held at r_h e_x(t), the mass at r_h + s;
    * ``tip_mass``, ``tip_inertia``: a generic body on the tip node's six coordinates with the
      mass matrix diag(M_t, M_t, M_t, J_t, J_t, J_t) and the weight -M_t g e_Z: the translation
      of the tip and ``J_t/2 |d r'/dt|^2``, the rotational energy of a body with no inertia about
      its axis ``e = r'/|r'|`` (``J_t/2 |de/dt|^2``) to within the tip's axial strain (the slope's
      length 1 + strain, ~1e-7 on the paper's arm);
    * ``structural_damping`` tau: the cable's bending damping tau EI (its moment EI (kappa + tau
      kappa_t)) and axial damping tau EA (its force EA (strain + tau strain_t)); the cable takes
      the curvature's rate in global components, the frame's share of which :mod:`.frame` removes;
    * ``viscous_damping`` c: :class:`~.frame.FrameForces`;
    * ``extensible``: the cable always stretches with the arm's EA (an inextensible arm is the
      same model: its strain, about 1e-7 on the paper's arm, moves the tip by less than that).

    Parameters
    ----------
    case : Case
    n_elements : int
        ANCF cable elements of equal length on [0, L].
    moving : {'mass', 'load'}
        A bare arm (m = 0) carries neither.

    Returns
    -------
    Model
    """
    exu = exudyn()
    from exudyn.itemInterface import (CoordinateConstraint, Force, LoadMassProportional, MarkerBodyMass,
                                      MarkerBodyPosition, MarkerNodeCoordinate, MarkerNodePosition, MassPoint,
                                      NodePoint, NodePointGround, NodePointSlope1, ObjectANCFCable,
                                      ObjectGenericODE2, SphericalJoint)
    arm = case.arm
    if arm.EI_y != arm.EI_z:
        raise ParameterError("case.arm", f"I_y = {arm.I_y:g}, I_z = {arm.I_z:g}", "I_y = I_z with solver exudyn "
                             "(its ANCF cable has one bending stiffness)")
    container = exu.SystemContainer()
    mbs = container.AddSystem()
    h, hub, tau = arm.L / n_elements, arm.hub_radius, arm.structural_damping
    start = case.motion.evaluate(0.0)
    turn = axes(start.alpha, start.theta)[0, 0] - [1.0, 0.0, 0.0]   # e_x(0) - e_X: the t = 0 pose's displacement
    reference = [[hub + k * h, 0.0, 0.0, 1.0, 0.0, 0.0] for k in range(n_elements + 1)]
    nodes = [mbs.AddNode(NodePointSlope1(referenceCoordinates=reference[k],
                                         initialCoordinates=[*((hub + k * h) * turn), *turn]))
             for k in range(n_elements + 1)]
    damping = dict(bendingDamping=tau * arm.EI_y, axialDamping=tau * arm.EA) if tau else {}
    cables = [mbs.AddObject(ObjectANCFCable(length=h, massPerLength=arm.rho_A, bendingStiffness=arm.EI_y,
                                            axialStiffness=arm.E * arm.A, nodeNumbers=[nodes[k], nodes[k + 1]],
                                            **damping))
              for k in range(n_elements)]
    ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
    root = [mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=k)) for k in range(6)]
    fixed = [mbs.AddObject(CoordinateConstraint(markerNumbers=[ground, root[k]])) for k in range(6)]
    slope = fixed[3:]                                      # the root stays at r_h e_x
    if hub:
        for k in range(3):
            mbs.SetObjectParameter(fixed[k], "offset", hub * float(turn[k]))
    if arm.tip_mass:                                       # the tip body, rigid on the tip node
        inertia = np.diag([arm.tip_mass] * 3 + [arm.tip_inertia] * 3)
        mbs.AddObject(ObjectGenericODE2(nodeNumbers=[nodes[-1]], massMatrix=inertia,
                                        forceVector=[0.0, 0.0, -arm.tip_mass * arm.g, 0.0, 0.0, 0.0]))
    frame = None
    if arm.viscous_damping or tau:
        frame = FrameForces(mbs, nodes, h, np.concatenate(reference), arm.viscous_damping, tau * arm.EI_y)
    if case.beam_weight and arm.g:
        for c in cables:
            mbs.AddLoad(LoadMassProportional(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=c)),
                                             loadVector=[0.0, 0.0, -arm.g]))
    s0 = float(case.motion.evaluate(0.0).s[0])
    e0, x0 = _element(s0, h, n_elements)
    points = [mbs.AddMarker(MarkerBodyPosition(bodyNumber=c, localPosition=[x0 if e == e0 else 0.0, 0, 0]))
              for e, c in enumerate(cables)]
    weight = arm.m * arm.g
    if moving == "mass" and arm.m:
        node = mbs.AddNode(NodePoint(referenceCoordinates=[hub + s0, 0.0, 0.0],
                                     initialCoordinates=list((hub + s0) * turn)))
        mbs.AddObject(MassPoint(nodeNumber=node, mass=arm.m))
        at_mass = mbs.AddMarker(MarkerNodePosition(nodeNumber=node))
        if weight:
            mbs.AddLoad(Force(markerNumber=at_mass, loadVector=[0.0, 0.0, -weight]))
        carriers = [mbs.AddObject(SphericalJoint(markerNumbers=[p, at_mass], activeConnector=e == e0))
                    for e, p in enumerate(points)]
    else:
        carriers = [mbs.AddLoad(Force(markerNumber=p, loadVector=[0.0, 0.0, -weight if e == e0 else 0.0]))
                    for e, p in enumerate(points)]
    mbs.Assemble()
    return Model(mbs, container, h, cables, slope, points, carriers, "mass" if moving == "mass" and arm.m else "load",
                 fixed[:3], hub, frame)
