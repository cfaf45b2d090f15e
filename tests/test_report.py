"""``flexarm reproduce --quick``: a complete, well-formed report, served from the cache the second time."""

import os
import re
import sys
from html.parser import HTMLParser

import pandas as pd
import pytest

from flexarm.cli import main
from flexarm.compare import errata, planned, report
from flexarm.compare.cache import Cache
from flexarm.compare.sweep import sweep

VOID = {"meta", "img", "br", "hr", "link", "input"}


class _Balanced(HTMLParser):
    """Parses a page and checks that every element is closed in order."""

    def __init__(self):
        super().__init__()
        self.open, self.tags, self.images = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.images.append(dict(attrs)["src"])
        if tag not in VOID:
            self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open and self.open.pop() == tag, f"</{tag}> closes {self.open[-1:]}"


def test_every_linked_file_exists_and_every_table_parses(reports):
    folder, *_ = reports
    index = (folder / "index.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", index)
    assert any(link.endswith(".png") for link in links) and any(link.endswith(".csv") for link in links)
    for link in set(links):
        assert (folder / link).stat().st_size > 0, link
        if link.endswith(".csv"):
            assert len(pd.read_csv(folder / link)) > 0, link
    for section in ("What was run", "1. The paper's runs", "2. Modal vs FEM", "3. Convergence", "4. The errata",
                    "5. The paper's findings", "6. Against the geometrically exact model", "7. Limits of the model",
                    "8. Motion design: residual vibration"):
        assert f"## {section}" in index
    assert "reduced report" in index


def test_the_html_parses_and_embeds_every_figure(reports):
    folder, *_ = reports
    page = _Balanced()
    page.feed((folder / "index.html").read_text())
    page.close()
    assert page.open == [] and "table" in page.tags
    figures = re.findall(r"!\[[^]]*\]\(([^)]+\.png)\)", (folder / "index.md").read_text())
    assert len(page.images) == len(figures) > 0
    assert all(src.startswith("data:image/png;base64,") for src in page.images)


def test_the_versions_and_settings_are_recorded(reports):
    folder, first, *_ = reports
    versions = dict(pd.read_csv(folder / "versions.csv").values)
    for package in ("flexarm", "python", "numpy", "scipy", "scikit-fem"):
        assert isinstance(versions[package], str) and versions[package][0].isdigit()
    settings = dict(pd.read_csv(folder / "settings.csv").values)
    assert settings["name"] == "quick" == first["plan"].name
    assert "cores" in (folder / "index.md").read_text()


def test_a_second_run_is_served_from_the_cache(reports):
    _, first, second, _ = reports
    assert first["computed"] > 0
    assert second["computed"] == 0


#: The columns of the report's tables that are wall times, the only numbers a warm report may change.
TIMINGS = {"seconds", "exact_ms", "linear_ms"}


def test_a_report_served_from_the_cache_is_the_same_but_for_its_timings(reports):
    cold, first, second, _ = reports
    warm = second["folder"]
    assert sorted(p.name for p in cold.iterdir()) == sorted(p.name for p in warm.iterdir())
    for csv in cold.glob("*.csv"):
        a, b = pd.read_csv(csv), pd.read_csv(warm / csv.name)
        keep = [c for c in a.columns if c not in TIMINGS]
        assert list(a.columns) == list(b.columns) and a[keep].equals(b[keep]), csv.name
    def untimed(folder):
        """index.md's sentences but those that quote a wall time or a cost (its tables are the CSVs)."""
        lines = [line for line in (folder / "index.md").read_text().splitlines() if not line.startswith("|")]
        return [s for line in lines for s in line.split(". ") if not re.search(r"Wall time|Per stage|cost", s)]

    assert untimed(cold) == untimed(warm)


@pytest.mark.skipif(sys.platform != "linux" or (os.cpu_count() or 1) < 2, reason="drafts are drawn by forks beside the stages")
def test_figures_drawn_while_the_stages_run_are_the_files_drawn_at_the_end(reports, tmp_path, monkeypatch):
    """The figures a section's drafts drew as soon as its results were computed (compare.report.drafts)
    are every PNG of the report, byte for byte those the report draws at the end without drafts."""
    from flexarm.compare.report import drafts
    cache = reports[3]
    taken, files = [], drafts.Drafts.files
    monkeypatch.setattr(drafts.Drafts, "files", lambda self: taken.append(files(self)) or taken[-1])
    drafted = report.reproduce(tmp_path / "drafted", quick=True, cache=Cache(cache.root), progress=False)["folder"]
    monkeypatch.setattr(drafts.Drafts, "offer", lambda self, results: None)
    plain = report.reproduce(tmp_path / "plain", quick=True, cache=Cache(cache.root), progress=False)["folder"]
    pngs = sorted(p.name for p in plain.glob("*.png"))
    assert pngs and sorted(name for name in taken[0] if name.endswith(".png")) == pngs
    assert sorted(p.name for p in drafted.iterdir()) == sorted(p.name for p in plain.iterdir())
    for name in pngs:
        assert (drafted / name).read_bytes() == (plain / name).read_bytes(), name


def test_the_findings_are_the_ones_computed_here(reports):
    folder, _, _, cache = reports
    run = report.PLANS["quick"].findings
    expected = errata.findings(run=run, cache=cache, progress=False)
    written = pd.read_csv(folder / "findings.csv")
    assert list(written["holds"]) == list(expected["holds"])
    assert list(written["values"]) == list(expected["values"])


def test_the_figure_peaks_are_the_runs_peaks(reports):
    folder, _, _, cache = reports
    plan = report.PLANS["quick"]
    table = pd.read_csv(folder / "fig6_peaks.csv")
    (key, specs), *_ = report._figure_runs(plan, 6)
    printed, *_ = sweep(specs, cache=cache, progress=False)
    row = table[(table.case == key[0]) & (table.moving == key[1]) & (table.column == "printed")].iloc[0]
    assert row.modal_peak_v == pytest.approx(abs(printed.tip_v).max(), rel=1e-12)


def test_planned_collects_a_studys_runs_without_running_them(tmp_path):
    cache = Cache(tmp_path)
    specs = planned(lambda: errata.impact(["case5"], starts=("straight",), cache=cache))
    assert len(specs) == len(errata.flips()) and cache.stores == 0


def test_reproduce_refuses_a_file_as_its_folder(tmp_path, capsys):
    target = tmp_path / "report.txt"
    target.write_text("keep me")
    assert main(["reproduce", "--quick", "--out", str(target)]) == 2
    assert "--out" in capsys.readouterr().err and target.read_text() == "keep me"


def test_the_text_describes_only_what_was_run(reports):
    folder, first, *_ = reports
    index = (folder / "index.md").read_text()
    assert first["plan"].convergence == (("case5", None),) and " ramped" not in index
    assert "case5; paper and consistent formulations; moving mass and moving load; straight start" in index
    summary = pd.read_csv(folder / "convergence_summary.csv")
    two, eight = (summary[summary.study == s].order for s in ("dt-2-modes", "dt"))
    assert ("shows Newmark's order 2" in index) == bool(two.min() > 1.8 > eight.max())   # claimed where measured


def test_the_full_plan_studies_every_case_of_the_paper():
    """The full report's convergence section is the whole set: every study on every case 1-5."""
    from flexarm.arm import cases
    plan = report.PLANS["full"]
    paper = set(cases.names()) - {"yau-fung"}
    assert {n for n, ramp in plan.convergence if ramp is None} == paper
    assert ("case3", 0.5) in plan.convergence
    run = {(n, ramp, study) for n, ramp, study, _ in report._convergence_studies(plan)}
    assert run == {(n, ramp, s) for n, ramp in plan.convergence for s in ("modes", "mesh", "dt", "dt-2-modes")}
    # each study's reference is finer than its values (the stated errors are against it)
    assert plan.mode_reference > max(plan.modes) and plan.mesh_reference > max(plan.mesh)
    text = report._studied(plan.convergence)
    assert all(n in text for n in paper) and "case3 also with 0.5 s ramps" in text and "case5 (no rate step)" in text


def test_the_convergence_section_draws_one_figure_per_study(reports):
    folder, first, *_ = reports
    index = (folder / "index.md").read_text()
    for study in ("modes", "mesh", "dt", "dt-2-modes"):
        assert f"](converge_{study}.png)" in index and (folder / f"converge_case5_{study}.csv").stat().st_size
    assert "Each study runs on case5 (no rate step)" in index


def test_the_limits_section_measures_every_order_against_the_exact_model(reports):
    """Section 7's orders study: each order, both solvers, against the exact model, and its text
    quotes the gaps it measured."""
    pytest.importorskip("exudyn")
    folder, *_ = reports
    index = (folder / "index.md").read_text()
    df = pd.read_csv(folder / "orders.csv")
    assert set(df.solver) == {"modal", "fem"}
    assert {f"{c} order {k}" for c in ("v_rel", "w_rel") for k in (1, 2, 3)} <= set(df.columns)
    assert "### Beyond first order" in index.split("## 7. Limits of the model")[1]
    worst = max(df[f"{c} order 1"].max() for c in ("v_rel", "w_rel"))
    assert f"{100 * worst:.2g} % at order 1" in index
