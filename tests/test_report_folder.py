"""The report's folder is written whole: a previous report there is replaced with all its files,
a folder of other files is refused before any work, and a failed write leaves the old one."""

import os
import sys

import pytest

from flexarm.arm import ParameterError
from flexarm.cli import main
from flexarm.compare import report
from flexarm.compare.document import Document


@pytest.fixture
def bare(monkeypatch):
    """The report without its sections (its title only): the folder mechanics, without the studies."""
    monkeypatch.setattr(report, "SECTIONS", ())
    return lambda out: report.write(report.PLANS["quick"], None, out)


def _previous(folder):
    folder.mkdir()
    (folder / "index.md").write_text(f"# {report.TITLE}\n\nold\n")
    (folder / "stale_figure.png").write_bytes(b"old")
    return folder


def test_a_previous_report_is_replaced_with_all_its_files(tmp_path, bare):
    out = bare(_previous(tmp_path / "r"))
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "index.md"]
    assert "old" not in (out / "index.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]          # nothing left beside it


def test_a_new_and_an_empty_folder_are_taken(tmp_path, bare):
    (tmp_path / "empty").mkdir()
    for name in ("new", "empty"):
        assert (bare(tmp_path / name) / "index.html").is_file()


def test_a_folder_of_other_files_is_refused_before_any_work(tmp_path, capsys):
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("keep me")
    with pytest.raises(ParameterError, match="thesis.tex"):
        report.target(home)
    assert main(["reproduce", "--quick", "--out", str(home), "--cache", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "replaces its folder whole" in err
    assert [p.name for p in home.iterdir()] == ["thesis.tex"] and not (tmp_path / "c").exists()


def test_a_failed_write_keeps_the_previous_report(tmp_path, bare, monkeypatch):
    out = _previous(tmp_path / "r")
    def half(self, folder):
        (folder / "index.md").write_text("half")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(Document, "write", half)
    with pytest.raises(OSError):
        bare(out)
    assert (out / "index.md").read_text().endswith("old\n") and (out / "stale_figure.png").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_figures_drawn_on_every_core_are_the_files_drawn_one_by_one(tmp_path, monkeypatch):
    """Document.write draws its figures in forked processes (compare.document.save_all): the
    files are byte for byte those drawn here one after another, and the HTML embeds them."""
    from matplotlib.figure import Figure
    from flexarm.compare import document

    doc = Document("figures")
    for k in range(3):
        fig = Figure(figsize=(3, 2))
        fig.add_subplot().plot(range(10), [x ** (k + 1) for x in range(10)])
        doc.figure(f"f{k}", fig, f"figure {k}")
    forked = doc.write(tmp_path / "forked")
    monkeypatch.setattr(document.os, "cpu_count", lambda: 1)        # the one-by-one path
    here = doc.write(tmp_path / "here")
    for k in range(3):
        assert (forked / f"f{k}.png").read_bytes() == (here / f"f{k}.png").read_bytes()
    assert (forked / "index.html").read_text() == (here / "index.html").read_text()
    assert document._PENDING == []


@pytest.mark.skipif(sys.platform != "linux" or (os.cpu_count() or 1) < 2, reason="drafts are drawn by forks")
def test_a_drafted_figure_is_the_section_s_and_its_warnings_are_given_here(tmp_path):
    """A section whose READS are computed is drawn by a drawer (compare.report.drafts); the file
    is the one its write makes, and a warning its figure gave is given in the report's process."""
    import warnings
    from types import SimpleNamespace
    from matplotlib.figure import Figure
    from flexarm.compare.report import Results, drafts

    def plot():
        warnings.warn("a warning of the figure's", UserWarning)
        fig = Figure(figsize=(2, 2))
        fig.add_subplot().plot([0, 1], [1, 0])
        return fig

    section = SimpleNamespace(READS=("errata",), write=lambda doc, plan, results: doc.figure("drafted", plot, "x"))
    later = SimpleNamespace(READS=("residual",), write=lambda doc, plan, results: doc.figure("later", plot, "y"))
    d = drafts.Drafts(None, [section, later], tmp_path / "scratch")
    d.offer(Results(errata="computed"))
    with pytest.warns(UserWarning, match="of the figure's"):
        files = d.files()
    assert sorted(files) == ["drafted.png"] and later in d.waiting
    assert files["drafted.png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
