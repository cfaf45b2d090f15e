"""The README and docs/: every relative link resolves, every code block marked runnable runs."""

import re
from pathlib import Path

import pytest

from flexarm.arm import cases

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: A block is run when the line before its fence is this comment (invisible on GitHub).
MARK = "<!-- runnable -->"
BLOCK = re.compile(re.escape(MARK) + r"\n```(python|toml)\n(.*?)\n```", re.S)


def _links(page):
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)          # code is not a link
    return [m for m in re.findall(r"\]\(([^)\s]+)\)", text) if not re.match(r"[a-z]+:", m)]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    links = _links(page)
    for link in links:
        target = (page.parent / link.split("#")[0]).resolve()
        assert target.exists(), f"{page.name}: {link}"


def _blocks():
    return [(page, kind, code) for page in PAGES for kind, code in BLOCK.findall(page.read_text())]


def test_the_pages_mark_runnable_blocks():
    assert {page.name for page, _, _ in _blocks()} >= {"README.md", "modal.md", "fem.md", "cases.md"}


@pytest.mark.parametrize("page, kind, code", _blocks(), ids=lambda x: getattr(x, "name", None))
def test_a_runnable_block_runs(page, kind, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                          # what a block writes lands here
    if kind == "toml":
        (tmp_path / "case.toml").write_text(code)
        case = cases.load(tmp_path / "case.toml")
        assert case.t_end > 0
        return
    exec(compile(code, f"{page.name} block", "exec"), {"__name__": "__docs__"})
