"""Figures, one function each, for the CLI, the notebooks and the report. Return the Figure.

They are matplotlib Figures built without pyplot, so no backend is chosen or changed here: a
notebook shows them inline, :func:`save` writes them.
"""

from pathlib import Path

from matplotlib.figure import Figure

from ..arm.files import atomic_path


def save(fig, path):
    """Write a figure whole (temporary file, then rename); the format is the file's suffix."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".").lower() or "png")
    return path


def response(responses, title=""):
    """Tip v and w (mm) against t (s) for one or more Responses, labelled by their params."""
    if not isinstance(responses, (list, tuple)):
        responses = [responses]
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for r in responses:
        p = r.params
        label = f"{p.case.name}, {p.solver}, {p.formulation}, {p.integrator}" if p is not None else ""
        axes[0].plot(r.t, 1e3 * r.tip_v, lw=1, label=label)
        axes[1].plot(r.t, 1e3 * r.tip_w, lw=1, label=label)
    axes[0].set_ylabel("tip v (mm)\nhorizontal plane")
    axes[1].set_ylabel("tip w (mm)\nvertical plane")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def spectral_radius(dt, rho, critical=None):
    """Spectral radius of the central-difference amplification matrix against dt (paper Fig. 2)."""
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(dt, rho, lw=1.5)
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    if critical is not None:
        ax.axvline(critical, color="C3", lw=0.8, ls="--", label=f"critical dt = {critical:.4f} s")
        ax.legend()
    ax.set_xlabel("dt (s)")
    ax.set_ylabel("spectral radius")
    ax.grid(alpha=0.3)
    return fig
