"""Figures stay legible however many variants they show: every line a style of its own, no
legend over the data, units on the axes."""

import numpy as np
import pandas as pd

from flexarm.compare import plots

SWITCHES = ("all", "E1", "E2", "E3", "E4", "E5", "E6")


def _impact(n_cases):
    rng = np.random.default_rng(0)
    rows = [dict(case=f"case{c}", ramp=r, start=s, base=b, switch=w, d_peak_tip=10 ** rng.uniform(-3, 1.5) - 1)
            for c in range(n_cases) for r in (None, 0.5) for s in ("straight", "static")
            for b in ("paper", "consistent") for w in SWITCHES]
    return pd.DataFrame(rows)


def test_the_errata_figure_gives_every_variant_a_row_and_every_cell_its_number():
    df = _impact(6)                                          # 24 variants, more than any colour cycle
    fig = plots.errata(df)
    left, right = fig.axes[:2]
    labels = [t.get_text() for t in left.get_yticklabels()]
    assert len(labels) == len(set(labels)) == 24 and "case0 ramped 0.5 s, static start" in labels
    assert [t.get_text() for t in left.get_xticklabels()] == list(SWITCHES)
    assert len(left.texts) == len(right.texts) == 24 * len(SWITCHES)      # the ratio written in each cell
    assert all(ax.get_legend() is None for ax in fig.axes) and "base's" in fig.axes[-1].get_ylabel()


def test_a_convergence_set_gives_every_case_its_own_style_beside_the_data():
    studies = []
    for k, label in enumerate(["case1", "case2", "case3", "case4a", "case4b", "case4c", "case5", "yau-fung",
                               "case3 ramped", "case5 ramped", "extra1", "extra2"]):
        df = pd.DataFrame({"n_modes": [2, 4, 8], "tip": np.array([1e-1, 1e-2, 1e-3]) * (1 + k)})
        df.attrs["study"] = "modes"
        studies.append((label, df))
    fig = plots.convergence_set(studies)
    ax = fig.axes[0]
    styles = [(line.get_color(), line.get_marker(), line.get_linestyle(), str(line.get_markerfacecolor()))
              for line in ax.get_lines()]
    assert len(styles) == len(set(styles)) == len(studies)
    assert ax.get_legend() is None and len(fig.legends) == 1                   # the legend is the figure's
    assert "relative" in ax.get_ylabel()
