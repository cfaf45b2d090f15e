"""What a report runs: the :class:`Plan` and its two settings, the full report and the quick one
(:data:`PLANS`)."""

from dataclasses import dataclass, field

from ...arm import cases
from ...arm.spec import DEFAULT_DT
from .. import errata, exact, own_arm

#: The paper's own run, as printed: its formulation, its central difference at dt = 1e-3 s, 5 modes.
PRINTED = dict(solver="modal", formulation="paper", integrator="central-difference", n_modes=5, dt=1e-3)
#: The paper's figures of responses: number, (case, moving) drawn, what they show.
FIGURES = {
    3: ([("yau-fung", "mass")], "the Yau-Fung validation: non-dimensional deflection u = v/L"),
    4: ([("case1", "mass"), ("case2", "mass"), ("case3", "mass")], "cases 1-3: rotation in one plane, the other, both"),
    5: ([("case4a", "mass"), ("case4b", "mass"), ("case4c", "mass")], "case 4: constant azimuth rate, theta = 0, pi/8, pi/4"),
    6: ([("case5", "mass"), ("case5", "load")], "case 5: moving mass vs moving load"),
}
#: The paper's cases (1 to 5: every registered case but the Yau-Fung validation), each with its
#: rate steps; and case 3, which combines the rotations of cases 1 and 2, also with 0.5 s ramps
#: in place of its rate steps. Measured on all six cases with rate steps, their ramped variants
#: behave alike (observed orders within 0.5 of case 3's, errors within a factor of 2), and the
#: five others would take the report past five minutes.
CONVERGENCE = tuple((name, None) for name in cases.names() if name != "yau-fung") + (("case3", 0.5),)
#: The mode count of the second time-step study: few enough that the steps resolve its highest
#: frequency, so that the integrator's asymptotic order shows.
FEW_MODES = 2
#: The geometrically exact solver: its gap to a linear reference is the linear model's, not a discretization's.
EXACT_SOLVER = exact.EXACT_SOLVER
#: The case of the exact model's own mesh and time-step convergence (section 6).
EXACT_CONVERGENCE_CASE = "case5"
#: Section 8's residual-vibration study: case 5's arm and its own net move (alpha by pi, theta by
#: pi/3, the mass at the tip) made rest to rest, every profile (None: flexarm.arm.motion.PROFILES),
#: modal and FEM at their default resolutions, over T = 1.5 to 4.5 s by 0.1 s (T f1 = 4.8 to 14.5:
#: its 8 s would leave little to see). dt = 2e-3 s is 155 steps a lowest period; the two solvers'
#: amplitudes agree to 0.02 % at it.
RESIDUAL = dict(case="case5", move=None, profiles=None, durations=tuple(round(1.5 + 0.1 * k, 10) for k in range(31)),
                solvers=("modal", "fem"), dt=2e-3)
#: The section on the arm of your own: case 5 (its free vibration from t = 8 s shows the damping) from
#: its static sag, with the paper's arm and each arm variant (flexarm.compare.arms), modal and FEM at
#: their defaults; against the exact model (weightless, as section 6's smooth cases) at section 6's
#: settings: one exact run per property alone, the paper's arm's shared with section 6.
OWN_ARM = dict(case="case5", start="static", variants=own_arm.VARIANTS, runs={"modal": {}, "fem": {}},
               exact=dict(variants=tuple(v for v in own_arm.VARIANTS if v != "all"), settings=exact.EXACT,
                          linear=exact.LINEAR))


@dataclass(frozen=True)
class Plan:
    """What a report runs.

    Attributes
    ----------
    name : str
    figures : tuple of int
        The paper's figures of responses redone (:data:`FIGURES`).
    figure_dt : float
        dt (s) of the runs drawn beside the printed ones (modal and FEM at their default
        resolutions, Newmark).
    agreement : dict
        Keywords of :func:`~flexarm.compare.agreement.variants`.
    convergence : tuple of (case, ramp)
        The cases of the mode, mesh and time-step studies (:data:`CONVERGENCE`: every case of
        the paper, 1 to 5, with its rate steps, and case 3 also with 0.5 s ramps).
    modes, mesh, dts : tuple
        The studies' values (mode and mesh studies at ``study_dt``; the time-step study with
        the default modes and with :data:`FEW_MODES`, whose highest frequency the steps resolve,
        so that Newmark's asymptotic order shows). The mesh study stops at 64 elements, against
        128: run to 128 against 256, on every case the step from 128 to 256 elements either no
        longer fell (the round-off of 256 elements, docs/fem.md) or was dominated by the time
        error left at matched dt (halving dt changed it by 40 % or more).
    settings_modes, settings_dts : tuple
        The (n_modes, dt) tried for the cheapest settings of each accuracy, on every case of
        ``convergence``. No 12 modes: tried on every case 1-5, they were never the cheapest for
        1 % (4 or 6 modes were), and 0.1 % they reached only where 8 modes did too.
    defaults : tuple of str or None
        Cases whose default runs are checked against a converged reference (None: every one).
    reference_modes, reference_dt : int, float
        That reference: Richardson's extrapolation of modal runs at 2 dt and dt.
    errata : dict
        Keywords of :func:`~flexarm.compare.errata.impact`.
    exact : dict
        The geometrically exact model's section (run only where Exudyn is installed): ``smooth``
        (case, ramp) variants for :func:`~flexarm.compare.exact.gaps`, ``rough`` the paper's cases
        as it runs them, ``origin`` (case, ramp) for :func:`~flexarm.compare.exact.origin`,
        ``settings`` (the exact model's n_elements and dt), and its own convergence on
        :data:`EXACT_CONVERGENCE_CASE`: ``mesh`` (elements, coarse to the reference) at
        ``mesh_dt`` and ``dts`` (to the reference); ``orders``, the orders study of section 7
        (:func:`~flexarm.compare.exact.orders`): its (case, ramp) ``cases`` with the arm
        ``weights``, ``gravities``, ``orders``, the exact model's ``settings``, ``fem`` (the
        (case, ramp) the FEM runs, weighted at g x1 only; None: every variant) and ``no_exact``
        (the paper's cases whose orders are run without an exact run, peaks only), or None.
    findings : dict
        The discretization of the paper's findings' runs (keywords of RunSpec; default
        :data:`~flexarm.compare.errata.RUN`).
    residual : dict
        Section 8's residual-vibration study: ``case``, ``move``, ``profiles``, ``durations``,
        ``solvers`` and ``dt`` of :func:`~flexarm.compare.residual.residual` (:data:`RESIDUAL`).
    solvers : tuple of str
        The solvers of section 9 (:mod:`.outside`, ``flexarm reproduce --solvers``): every pair's
        agreement on the ``agreement`` variants, and the convergence of each that is not
        flexarm's own on the first ``convergence`` case; empty (default): no section 9.
    own_arm : dict or None
        The section on the arm of your own (:mod:`.own_arm`, :data:`OWN_ARM`): ``case``,
        ``start``, ``variants`` and ``runs`` of :func:`~flexarm.compare.own_arm.effects`, and
        ``exact`` (``variants``, the exact model's ``settings`` and ``linear``, of
        :func:`~flexarm.compare.own_arm.exact_gaps`; None: no exact run); None: no section.
    """

    name: str
    figures: tuple = tuple(FIGURES)
    figure_dt: float = DEFAULT_DT
    agreement: dict = field(default_factory=dict)
    convergence: tuple = CONVERGENCE
    study_dt: float = 1e-3
    modes: tuple = (1, 2, 3, 4, 6, 8, 12, 16)
    mode_reference: int = 24
    mesh: tuple = (2, 4, 8, 16, 32, 64)
    mesh_reference: int = 128
    dts: tuple = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4)
    settings_modes: tuple = (4, 6, 8)
    settings_dts: tuple = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
    defaults: tuple | None = None
    reference_modes: int = 16
    reference_dt: float = 1.25e-4
    errata: dict = field(default_factory=dict)
    findings: dict = field(default_factory=lambda: dict(errata.RUN))
    exact: dict = field(default_factory=lambda: dict(smooth=exact.SMOOTH, rough=exact.ROUGH, origin=("case5", None),
                                                     settings=exact.EXACT, linear=exact.LINEAR, mesh=(4, 8, 16),
                                                     mesh_dt=exact.EXACT["dt"], dts=(1e-3, 5e-4, 2.5e-4, 1.25e-4),
                                                     orders=dict(cases=exact.ORDER_CASES, weights=(False, True),
                                                                 gravities=(1.0, 2.0), orders=(1, 2, 3),
                                                                 settings=exact.ORDER_EXACT, fem=None,
                                                                 no_exact=("case4a", "case4b", "case4c"))))
    residual: dict = field(default_factory=lambda: dict(RESIDUAL))
    solvers: tuple = ()
    own_arm: dict | None = field(default_factory=lambda: dict(OWN_ARM))


PLANS = {
    "full": Plan("full"),
    "quick": Plan("quick", figures=(6,), figure_dt=1e-3, agreement=dict(names=["case5"], starts=("straight",)),
                  convergence=(("case5", None),), study_dt=2e-3, modes=(2, 4, 8), mode_reference=16,
                  mesh=(4, 8, 16), mesh_reference=32, dts=(4e-3, 2e-3, 1e-3), settings_modes=(4, 8),
                  settings_dts=(2e-3, 1e-3), defaults=("case5",), reference_modes=12, reference_dt=5e-4,
                  errata=dict(names=["case5"], starts=("straight",)), findings=dict(errata.RUN, n_modes=5, dt=2e-3),
                  exact=dict(smooth=(("case5", None),), rough=(), origin=None, settings=dict(n_elements=8, dt=1e-3),
                             linear={"modal": dict(n_modes=8, dt=1e-3), "fem": dict(n_elements=16, dt=1e-3)},
                             mesh=(2, 4, 8), mesh_dt=2e-3, dts=(4e-3, 2e-3, 1e-3),
                             orders=dict(cases=(("case5", None),), weights=(True,), gravities=(1.0,), orders=(1, 2, 3),
                                         settings=dict(n_elements=8, dt=1e-3), fem=(("case5", None),), no_exact=())),
                  residual=dict(RESIDUAL, durations=(1.5, 2.5, 3.5, 4.5)),
                  own_arm=dict(OWN_ARM, runs={"modal": dict(n_modes=8, dt=2e-3), "fem": dict(n_elements=16, dt=2e-3)},
                               exact=None)),
}
