"""Figures, one function each, for the CLI, the notebooks and the report. Return the Figure.

They are matplotlib Figures built without pyplot, so no backend is chosen or changed here: a
notebook shows them inline, :func:`save` writes them.
"""

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..arm.files import atomic_path


def save(fig, path):
    """Write a figure whole (temporary file, then rename); the format is the file's suffix."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".").lower() or "png")
    return path


GRID = dict(color="0.88", lw=0.6)      # solid: PostScript has no transparency


def title(spec):
    """A run's settings in one line: case and its options, solver, formulation, integrator, dt."""
    case = spec.case
    steps = [f"ramp {case.ramp:g} s"] if case.ramp else ["rate steps"] if case.motion.rate_steps else []
    options = steps + [f"{case.start} start", "beam weight" if case.beam_weight else "weightless beam"]
    return (f"{case.name} ({', '.join(options)}): {spec.solver} {spec.resolution}, {spec.formulation}, "
            f"{spec.integrator}, dt = {spec.dt:g} s")


def response(responses, title_=None):
    """Deflections against time for one or more Responses of one case: tip v, tip w, under the
    mass, and the prescribed motion (s, alpha, theta) in a panel below.

    The Yau-Fung validation is drawn non-dimensional, as the paper does: u = v/L against
    T = t / (L^2 sqrt(rho A / EI_z)). Labels name what differs between the responses; the
    title says the rest (default: the first response's settings).
    """
    if not isinstance(responses, (list, tuple)):
        responses = [responses]
    spec = responses[0].params
    case = spec.case
    yau_fung = case.name == "yau-fung"
    L = case.arm.L
    tau0 = L**2 * (case.arm.rho_A / case.arm.EI_z) ** 0.5
    time_scale, length_scale = (1 / tau0, 1 / L) if yau_fung else (1.0, 1e3)
    unit = "u = v/L" if yau_fung else "mm"
    fig = Figure(figsize=(8, 8), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True, height_ratios=(3, 3, 3, 2))
    differing = [k for k in ("solver", "formulation", "integrator", "dt", "moving")
                 if len({str(getattr(r.params, k)) for r in responses}) > 1]
    for r in responses:
        t = r.t * time_scale
        label = ", ".join(f"{getattr(r.params, k)}" for k in differing) or None
        axes[0].plot(t, length_scale * r.tip_v, lw=1, label=label)
        axes[1].plot(t, length_scale * r.tip_w, lw=1, label=label)
        axes[2].plot(t, length_scale * r.mass_v, lw=1, label=f"v {label or ''}".strip())
        axes[2].plot(t, length_scale * r.mass_w, lw=1, ls="--", label=f"w {label or ''}".strip())
    axes[0].set_ylabel(f"tip v ({unit})\nhorizontal plane")
    axes[1].set_ylabel(f"tip w ({unit})\nvertical plane")
    axes[2].set_ylabel(f"under the mass\n({unit})")
    kin = case.motion.evaluate(responses[0].t)
    t = responses[0].t * time_scale
    motion = axes[3]
    motion.plot(t, kin.s, color="k", lw=1, label="s (m)")
    motion.plot(t, kin.alpha, color="C3", lw=1, label="alpha (rad)")
    motion.plot(t, kin.theta, color="C2", lw=1, label="theta (rad)")
    motion.set_ylabel("prescribed\nmotion")
    motion.set_xlabel("T = t / (L^2 sqrt(rho A / EI_z))" if yau_fung else "t (s)")
    for ax in axes:
        ax.grid(**GRID)
    for ax in (axes[0], axes[2], axes[3]) if differing else (axes[2], axes[3]):
        ax.legend(fontsize=7, loc="upper right", framealpha=1.0)
    fig.suptitle(title(spec) if title_ is None else title_, fontsize=9)
    return fig


def spectral_radius(dt, rho, critical=None):
    """Spectral radius of the central-difference amplification matrix against dt (paper Fig. 2)."""
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(dt, rho, lw=1.5)
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    if critical is not None:
        ax.axvline(critical, color="C3", lw=0.8, ls="--", label=f"critical dt = {critical:.4f} s")
        ax.legend(framealpha=1.0)
    ax.set_xlabel("dt (s)")
    ax.set_ylabel("spectral radius")
    ax.grid(**GRID)
    return fig


def convergence(df, fit=None):
    """A convergence study's errors against its parameter on log-log axes (a
    :func:`flexarm.compare.studies.convergence` table): the primary measure, v and w apart, and
    the order fitted to the rows in ``fit`` (default: every row with a non-zero error)."""
    study, name = df.attrs.get("study", "dt"), df.columns[0]
    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.subplots()
    x = df[name].to_numpy(float)
    for column, style in (("tip", dict(color="k", marker="o", lw=1.5, label="tip (v, w): primary")),
                          ("v_rel", dict(color="C0", marker=".", lw=0.8, ls="--", label="v, relative to its peak")),
                          ("w_rel", dict(color="C3", marker=".", lw=0.8, ls="--", label="w, relative to its peak"))):
        ax.loglog(x, df[column], **style)
    rows = (df["tip"] > 0) if fit is None else fit
    if rows.sum() >= 2:
        slope, intercept = np.polyfit(np.log(df["h"][rows]), np.log(df["tip"][rows]), 1)
        xs = x[rows.to_numpy()]
        ax.loglog(xs, np.exp(intercept) * df["h"][rows] ** slope, color="C2", lw=3, alpha=0.4,
                  label=f"fitted: error ~ h^{slope:.2f}")
    sensitivity = df.attrs.get("dt_sensitivity", float("nan"))
    if np.isfinite(sensitivity):
        ax.set_title(f"at matched dt; halving dt changes the finest error by {100 * sensitivity:.2g} %", fontsize=8)
    ax.set_xticks(x, [f"{v:g}" for v in x])
    ax.set_xticks([], minor=True)
    ax.set_xlabel({"modes": "modes per direction n", "mesh": "elements N", "dt": "dt (s)"}.get(study, name))
    ax.set_ylabel("error against the reference (relative)")
    ax.grid(which="both", **GRID)
    ax.legend(fontsize=7, framealpha=1.0)
    return fig


#: Markers of the lines of several cases in one plot, with the colours: no two cases alike.
MARKERS = ("o", "s", "D", "^", "v", "<", ">", "p", "h", "X")


def convergence_set(studies, title_=None):
    """One study on several cases: the primary measure of each
    :func:`flexarm.compare.studies.convergence` table against its parameter, log-log, one line
    per case. ``studies`` is a list of (label, table); a label ending in ``ramped`` is drawn
    dashed, in the colour of its case without the ramp."""
    fig = Figure(figsize=(8, 4.8), layout="constrained")
    ax = fig.subplots()
    styles, xs = {}, set()
    for label, df in studies:
        name = df.columns[0]
        case = label.removesuffix(" ramped")
        k = styles.setdefault(case, len(styles))        # a colour and a marker of its own per case
        x = df[name].to_numpy(float)
        xs.update(x)
        ax.loglog(x, df["tip"], color=f"C{k % 10}", marker=MARKERS[k % len(MARKERS)], ms=4, lw=1.2,
                  ls="-" if case == label else "--", mfc="none" if case != label else None, label=label)
    study = studies[0][1].attrs.get("study", "dt")
    xs = sorted(xs)
    ax.set_xticks(xs, [f"{v:g}" for v in xs])
    ax.set_xticks([], minor=True)
    ax.set_xlabel({"modes": "modes per direction n", "mesh": "elements N", "dt": "dt (s)"}.get(study, name))
    ax.set_ylabel("tip (v, w) error against the reference (relative)")
    ax.grid(which="both", **GRID)
    fig.legend(fontsize=7, loc="outside right upper")              # beside the data, never over it
    if title_:
        ax.set_title(title_, fontsize=9)
    return fig


def overlay(modal, fem):
    """Modal and FEM responses of one case overlaid (tip v and w), their difference below."""
    fig = Figure(figsize=(8, 6), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True, height_ratios=(3, 3, 2))
    t = modal.t
    for ax, name in zip(axes, ("tip_v", "tip_w")):
        ax.plot(fem.t, 1e3 * getattr(fem, name), color="C0", lw=1.5, label=f"fem {fem.params.resolution}")
        ax.plot(t, 1e3 * getattr(modal, name), color="C3", lw=0.8, ls="--", label=f"modal {modal.params.resolution}")
        ax.set_ylabel(f"{name.replace('_', ' ')} (mm)")
    for name, color in (("tip_v", "C0"), ("tip_w", "C3")):
        axes[2].plot(t, 1e3 * (getattr(modal, name) - np.interp(t, fem.t, getattr(fem, name))), color=color, lw=0.8,
                     label=f"{name.split('_')[1]}: modal - fem")
    axes[2].set_ylabel("difference (mm)")
    axes[2].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(**GRID)
        ax.legend(fontsize=7, loc="upper right", framealpha=1.0)
    spec = modal.params
    fig.suptitle(f"{spec.case.name}: modal vs fem, {spec.formulation}, {spec.integrator}, dt = {spec.dt:g} s", fontsize=9)
    return fig


def errata(df, quantity="d_peak_tip"):
    """An errata impact table (:func:`flexarm.compare.errata.impact`) as two heat maps, flipped
    from paper and reverted from consistent: one row per case variant (case, ramp, start), one
    column per switch, the ratio of ``quantity`` to the base's in each cell, coloured on a log
    scale centred on 1 (the changes span from 1e-6 to 30x, so no two variants share a colour by
    accident of a cycle, and any number of them stays legible)."""
    key = lambda case, ramp, start: (case, None if ramp is None or ramp != ramp else float(ramp), start)
    switches = list(dict.fromkeys(df["switch"]))
    variants = list(dict.fromkeys(map(key, df["case"], df["ramp"], df["start"])))
    names = [f"{c}{'' if r is None else f' ramped {r:g} s'}, {s} start" for c, r, s in variants]
    ratios = {}
    for base in ("paper", "consistent"):
        R = np.full((len(variants), len(switches)), np.nan)
        for row in df[df["base"] == base].itertuples():
            R[variants.index(key(row.case, row.ramp, row.start)), switches.index(row.switch)] = 1.0 + getattr(row, quantity)
        ratios[base] = R
    logs = np.log10(np.concatenate([R.ravel() for R in ratios.values()]))
    span = max(float(np.nanmax(np.abs(logs[np.isfinite(logs)]), initial=0.0)), 0.1)
    fig = Figure(figsize=(10, 1.6 + 0.3 * len(variants)), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (base, R) in zip(axes, ratios.items()):
        with np.errstate(divide="ignore", invalid="ignore"):
            image = ax.imshow(np.log10(R), cmap="RdBu_r", vmin=-span, vmax=span, aspect="auto")
        for (i, j), r in np.ndenumerate(R):
            if np.isfinite(r):
                dark = abs(np.log10(r)) > 0.6 * span if r > 0 else True
                ax.text(j, i, f"{r:.3g}", ha="center", va="center", fontsize=6.5, color="w" if dark else "k")
        ax.set_xticks(np.arange(len(switches)), switches)
        ax.set_title(f"from {base}: each switch {'flipped' if base == 'paper' else 'reverted'} alone", fontsize=9)
    axes[0].set_yticks(np.arange(len(variants)), names, fontsize=7)
    bar = fig.colorbar(image, ax=axes, shrink=0.9)
    bar.set_label(f"{quantity[2:].replace('_', ' ')} / the base's (log10)", fontsize=8)
    return fig


#: A response figure draws at most about this many points a line (every k-th step): some hundred a
#: period of the arm's lowest mode, so a peak is drawn within a fraction of a percent.
POINTS = 6000


def paper_figure(groups, title_):
    """One of the paper's response figures, redone: tip v (top) and tip w (bottom), as printed
    (left: the paper's run and the FEM of the printed equations) and consistent (right: modal
    and FEM), one colour per case, modal thin and dark over FEM thick and light.

    groups: ``[((case, moving), [printed, paper_fem, modal, fem]), ...]`` of Responses. The
    Yau-Fung validation is drawn non-dimensional (u = v/L against T), tip and under the mass.
    """
    yau_fung = groups[0][0][0] == "yau-fung"
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True, sharey="row")
    rows = (("tip_v", "tip u = v/L"), ("mass_v", "under the mass, v/L")) if yau_fung else \
        (("tip_v", "tip v (mm)\nhorizontal plane"), ("tip_w", "tip w (mm)\nvertical plane"))
    for k, ((name, moving), runs) in enumerate(groups):
        case = runs[0].params.case
        tau0 = case.arm.L**2 * (case.arm.rho_A / case.arm.EI_z) ** 0.5
        time_scale, length_scale = (1 / tau0, 1 / case.arm.L) if yau_fung else (1.0, 1e3)
        label = f"{name}{' load' if moving == 'load' else ''}"
        for col, (modal, fem) in enumerate((runs[:2], runs[2:])):
            for row, (field, _) in enumerate(rows):
                ax = axes[row, col]
                for r, style in ((fem, dict(lw=2.5, alpha=0.35)), (modal, dict(lw=0.8))):
                    every = slice(None, None, max(1, len(r.t) // POINTS))
                    ax.plot(r.t[every] * time_scale, length_scale * getattr(r, field)[every], color=f"C{k}",
                            label=f"{label}: {r.params.solver}" if row == 0 else None, **style)
    printed, consistent = groups[0][1][0].params, groups[0][1][2].params
    axes[0, 0].set_title(f"as printed: paper, {printed.integrator} dt = {printed.dt:g} s, {printed.n_modes} modes; "
                         f"fem {groups[0][1][1].params.n_elements} el.", fontsize=8)
    axes[0, 1].set_title(f"consistent: modal {consistent.n_modes} modes, fem {groups[0][1][3].params.n_elements} el., "
                         f"{consistent.integrator} dt = {consistent.dt:g} s", fontsize=8)
    for row, (_, ylabel) in enumerate(rows):
        axes[row, 0].set_ylabel(ylabel)
    for ax in axes.flat:
        ax.grid(**GRID)
    for ax in axes[1]:
        ax.set_xlabel("T = t / (L^2 sqrt(rho A / EI_z))" if yau_fung else "t (s)")
    handles, labels = axes[0, 1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", fontsize=7, ncols=2 * len(groups), framealpha=1.0)
    fig.suptitle(title_, fontsize=10)
    return fig


#: Line styles of the solvers in a residual-vibration plot, in the table's order of solvers.
SOLVER_STYLES = (dict(lw=1.2, ls="-"), dict(lw=1.2, ls="--", marker=".", ms=3), dict(lw=1.0, ls=":"))


def residual(df, title_=None):
    """The classic plot of a residual-vibration table (:func:`flexarm.compare.residual.residual`):
    the residual amplitude of the tip in v (left) and w (right) against T f1, log y, one colour
    per profile, one line style per solver. A zero amplitude (a plane the move does not excite)
    has no place on a log axis and is left out; a panel without any says so."""
    fig = Figure(figsize=(10, 4.5), layout="constrained")
    axes = fig.subplots(1, 2, sharex=True)
    profiles, names = list(dict.fromkeys(df["profile"])), list(dict.fromkeys(df["solver"]))
    for ax, (plane, words) in zip(axes, (("v", "horizontal plane"), ("w", "vertical plane"))):
        drawn = False
        for k, profile in enumerate(profiles):
            for j, solver in enumerate(names):
                rows = df[(df.profile == profile) & (df.solver == solver)].sort_values("T_f1")
                y = rows[plane].to_numpy(float)
                y = np.where(y > 0.0, y, np.nan)
                if not np.isfinite(y).any():
                    continue
                drawn = True
                ax.plot(rows["T_f1"], 1e3 * y, color=f"C{k % 10}", label=profile if j == 0 else None,
                        **SOLVER_STYLES[j % len(SOLVER_STYLES)])
        if drawn:
            ax.set_yscale("log")
            for j, solver in enumerate(names):          # the solvers' styles, in black
                ax.plot([], [], color="k", label=solver, **SOLVER_STYLES[j % len(SOLVER_STYLES)])
            ax.legend(fontsize=7, framealpha=1.0)
        else:
            ax.text(0.5, 0.5, f"no residual vibration in {plane}", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(f"tip {plane}, {words}", fontsize=9)
        ax.set_xlabel("T f1 (move duration x lowest frequency at the final pose)")
        ax.grid(which="both", **GRID)
    axes[0].set_ylabel("residual amplitude (mm)")
    move = df.attrs.get("move", {})
    fig.suptitle(title_ or (f"{df.attrs.get('case', '')}: rest-to-rest move "
                            + ", ".join(f"{c} {v:+.3g}" for c, v in move.items())
                            + f", held {df.attrs.get('hold_periods', float('nan')):g} periods"), fontsize=9)
    return fig


def own_arm(groups, title_=""):
    """Tip v and tip w against time of one case with each arm of your own, one row per variant
    against the first of ``groups`` (the paper's arm, grey): ``groups`` is a list of (label,
    [Response, ...]) per arm variant, the first solver's run drawn thin and dark, the others thick
    and light in the same colour (where they coincide, the solvers agree)."""
    (base_label, base), rest = groups[0], groups[1:] or groups[:1]
    fig = Figure(figsize=(8, 1.6 * len(rest) + 0.9), layout="constrained")
    axes = fig.subplots(len(rest), 2, sharex=True, squeeze=False)
    for n, (label, responses) in enumerate(rest):
        for col, field in enumerate(("tip_v", "tip_w")):
            ax = axes[n, col]
            ax.plot(base[0].t, 1e3 * getattr(base[0], field), color="0.6", lw=0.8,
                    label=base_label if n == col == 0 else None)
            for k, r in enumerate(responses):
                style = dict(color=f"C{n % 10}", lw=0.9) if k == 0 else dict(color=f"C{n % 10}", lw=3, alpha=0.35)
                ax.plot(r.t, 1e3 * getattr(r, field), **style)
            ax.grid(**GRID)
        axes[n, 0].set_title(label, fontsize=8, loc="left", color=f"C{n % 10}")
    axes[0, 0].set_ylabel("tip v (mm)")
    axes[0, 1].set_ylabel("tip w (mm)")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.legend(loc="outside lower center", fontsize=7, framealpha=1.0)
    if title_:
        fig.suptitle(title_, fontsize=9)
    return fig
