"""The report's header, "What was run": the paper, the plan's settings, the versions, the cost."""

import os
import platform
from dataclasses import asdict
from importlib import metadata

import pandas as pd

from ... import __version__
from ...arm import cases
from .. import errata
from ..document import cell
from .words import listing

LIBRARIES = ("numpy", "scipy", "scikit-fem", "meshio", "matplotlib", "pandas", "tqdm", "numba", "exudyn")


def versions():
    out = {"flexarm": __version__, "python": platform.python_version()}
    for lib in LIBRARIES:
        try:
            out[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            pass
    return out


def covered(results):
    """The cases each section ran on, from its results: {section number: tuple of case names}
    (section 5's are its findings', section 6's its smooth cases', section 8's the arm's, the arm
    of your own's its case)."""
    out = {1: [spec.case.name for spec in results.figures], 2: list(results.agreement.case),
           3: [n for n, _, _ in results.convergence], 4: list(results.errata.case),
           5: sorted({c for _, _, *groups in errata.FINDINGS for g in groups for c, _ in g}, key=cases.names().index)}
    if results.exact is not None:
        out[6] = list(results.exact.smooth.case)
    if results.residual is not None:
        out[8] = [results.residual.attrs["case"]]
    own = getattr(results, "own_arm", None)
    if own is not None:
        out[10 if getattr(results, "outside", None) is not None else 9] = [own.effects.attrs["case"]]
    return {k: tuple(dict.fromkeys(v)) for k, v in out.items() if v}


def _sections(numbers):
    """'sections 1-4 and 6', 'section 5'."""
    runs, numbers = [], sorted(numbers)
    for n in numbers:
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    words = [f"{a}" if a == b else f"{a}-{b}" for a, b in runs]
    return f"section{'s' if len(numbers) > 1 else ''} {listing(words)}"


def coverage(results):
    """The cases of the report in words: 'case5 in sections 1-4 and 6, case1, ... in section 5'."""
    groups = {}
    for section, names in covered(results).items():
        groups.setdefault(names, []).append(section)
    return ", ".join(f"{listing(names)} in {_sections(sections)}" for names, sections in groups.items())


def write(doc, plan, results):
    """The header: what was run, its settings (``settings.csv``), versions and wall time."""
    doc.heading("What was run")
    if plan.name == "quick":
        doc.text(f"**This is the reduced report (`--quick`)**: coarse settings, on {coverage(results)}, for a "
                 "first look and for the tests. Run `flexarm reproduce` without `--quick` for the whole report.")
    doc.text("L. Zhao, \"Dynamic response of a space flexible arm with a moving mass\", Journal of "
             "Vibroengineering 25(3), 2023 (doi:10.21595/jve.2023.22227): its runs redone with the paper's "
             "assumed-mode method as printed (`paper`) and as derived afresh (`consistent`), each checked by an "
             "independent finite-element solution of the same equations; the equations, the two formulations and "
             "the six errata E1-E6 are in flexarm's `docs/theory.md`.")
    settings = pd.DataFrame([dict(setting=k, value=cell(v) if not isinstance(v, (tuple, list, dict)) else str(v))
                             for k, v in asdict(plan).items()])
    table = pd.DataFrame([dict(package=k, version=v) for k, v in versions().items()])
    t = results.timing
    where = (f"{t.computed} runs computed, the rest read from the run cache `{t.cache}`" if t.cache is not None
             else f"{t.computed} runs computed, none kept (no run cache)")
    doc.text(f"Wall time of the runs {t.seconds:.1f} s on {os.cpu_count()} cores ({platform.machine()}, "
             f"{platform.system()}); {where}. Per stage: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.stages.items())
             + ".")
    doc.table("settings", settings)
    doc.table("versions", table)
