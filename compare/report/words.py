"""Numbers and settings as the report's words: shared by its sections."""

from ...arm import cases
from ...arm import solvers
from .. import arms

#: The integrators as the text names them.
INTEGRATORS = {"newmark": "Newmark", "central-difference": "central difference", "generalized-alpha": "generalized-alpha"}


def pct(x):
    return f"{100 * x:.2g} %"


def span(values, form=".3g"):
    """'1.2 to 2.3', or '1.2' if every value reads the same."""
    low, high = format(min(values), form), format(max(values), form)
    return low if low == high else f"{low} to {high}"


def listing(values):
    """'a', 'a and b', 'a, b and c'."""
    values = list(values)
    return values[0] if len(values) == 1 else ", ".join(values[:-1]) + " and " + values[-1]


def label(case, ramp):
    """A study's case as text, with ' ramped' if it has a ramp."""
    return f"{case}{'' if ramp is None or ramp != ramp else ' ramped'}"


def name(row):
    """A table row's case as text (:func:`label`)."""
    return label(row.case, row.ramp)


def integrator(spec):
    """The integrator of a RunSpec in words."""
    return INTEGRATORS.get(spec.integrator, spec.integrator)


def resolution(spec):
    """A RunSpec's resolution in words: '8 modes', '32 elements'."""
    return f"{spec.resolution} {solvers.get(spec.solver).resolution.unit}"


def studied(convergence):
    """The convergence studies' cases in words: 'case1 and case3, with their rate steps; case5 (no
    rate step); case3 also with 0.5 s ramps'."""
    sharp = [n for n, r in convergence if r is None]
    steps = [n for n in sharp if cases.get(n).motion.rate_steps]
    smooth = [n for n in sharp if n not in steps]
    ramped = {}
    for n, r in convergence:
        if r is not None:
            ramped.setdefault(r, []).append(n)
    parts = [listing(steps) + f", with {'their' if len(steps) > 1 else 'its'} rate steps"] if steps else []
    parts += [listing(smooth) + f" (no rate step{'s' if len(smooth) > 1 else ''})"] if smooth else []
    parts += [f"{listing(names)} {'also ' if set(names) <= set(sharp) else ''}with {r:g} s ramps"
              for r, names in ramped.items()]
    return "; ".join(parts)


def variants(df, keys=("case", "formulation", "moving", "start", "ramp", "arm")):
    """What a table's variants cover, in words: 'case1, case2; paper and consistent; ...'."""
    words = {"case": lambda v: ", ".join(v), "formulation": lambda v: " and ".join(v) + " formulations",
             "moving": lambda v: " and ".join(f"moving {m}" for m in v),
             "start": lambda v: " and ".join(v) + (" start" if len(v) == 1 else " starts"),
             "ramp": lambda v: "each rate-step case also with ramps of " + ", ".join(f"{r:g} s" for r in v),
             "arm": lambda v: f"{', '.join(arms.CASES)} also with the arms of your own {', '.join(v)} (compare.arms)"}
    parts = []
    for key in keys:
        if key not in df:
            continue
        values = [v for v in dict.fromkeys(df[key]) if v is not None and v == v]
        if values:
            parts.append(words[key]([str(v) for v in values] if key != "ramp" else values))
    return "; ".join(parts)


def share(x):
    """A fraction of the preset's peak as text: '3.5 % of ...', or from 2 on '12 times ...'."""
    return f"{100 * x:.3g} % of the preset's peak" if x < 2 else f"{x:.3g} times the preset's peak"


def change(d):
    """A relative change as text: 'by +7.4 %', or from +100 % on '12 times as large'."""
    return f"by {100 * d:+.3g} %" if d < 1 else f"{1 + d:.3g} times as large"


NOT_INSTALLED = "Not run: Exudyn is not installed (`pip install \"flexarm[exudyn]\"` adds it)."
