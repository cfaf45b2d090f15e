"""The report's folder is written whole: a previous report there is replaced with all its files,
a folder of other files is refused before any work, and a failed write leaves the old one."""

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
