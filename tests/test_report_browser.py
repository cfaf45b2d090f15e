"""The HTML report opened in a real browser (headless Chromium): every embedded figure decodes and
is shown, no script or resource error, every internal link resolves, and the page fits 1280 px.

Chromium is the distribution's package (.ci/run installs it). Without one the test skips, saying
why; under CI (``CI`` set) it fails instead, so that a green CI always means the page was opened.
The screenshot is left beside the report (``screenshot-1280.png``) for a person to look at.
"""

import json
import os
import re
import shutil
import subprocess
from html import unescape
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from flexarm.compare import report
from flexarm.compare.cache import Cache

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
#: Headless, offline: no sandbox (CI runs as root), no background connections (the network is closed).
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--hide-scrollbars")
WIDTH = 1280

#: Run in the page: errors as they happen, then the figures, links and width once it has loaded.
PROBE = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(String(e.message || (e.target && (e.target.src || e.target.href)))), true);
for (const level of ["error", "warn"]) {
  const original = console[level];
  console[level] = (...a) => { window.__errors.push(level + ": " + a.join(" ")); original.apply(console, a); };
}
window.addEventListener("load", () => {
  const images = [...document.images].map(i => ({alt: i.alt, ok: i.complete && i.naturalWidth > 0,
      shown: i.getBoundingClientRect().width > 0 && getComputedStyle(i).display !== "none",
      fits: i.getBoundingClientRect().right <= document.documentElement.clientWidth + 1}));
  const hrefs = [...document.querySelectorAll("a[href]")].map(a => a.getAttribute("href"));
  const ids = new Set([...document.querySelectorAll("[id]")].map(e => e.id));
  const out = {images, hrefs, missing_anchors: hrefs.filter(h => h.startsWith("#") && !ids.has(decodeURIComponent(h.slice(1)))),
               errors: window.__errors, scroll_width: document.documentElement.scrollWidth};
  const pre = document.createElement("pre");
  pre.id = "__probe";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def _browser():
    found = next((path for path in map(shutil.which, BROWSERS) if path), None)
    if found is None:
        why = f"no headless browser ({', '.join(BROWSERS)}) on PATH: install Debian's chromium"
        if os.environ.get("CI"):
            pytest.fail(f"{why}; CI must open the report in one (.ci/run installs it)")
        pytest.skip(why)
    return found


def _chromium(browser, profile, *args):
    return subprocess.run([browser, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True,
                          timeout=120, check=True)


def _probe(browser, profile, path):
    """What :data:`PROBE` sees of the page at ``path`` once loaded (a copy beside it carries the probe)."""
    probed = path.with_name("probed.html")
    probed.write_text(re.sub(r"<head[^>]*>", lambda m: m.group(0) + PROBE, path.read_text(), count=1))
    dom = _chromium(browser, profile, "--virtual-time-budget=20000", f"--window-size={WIDTH},2000", "--dump-dom",
                    probed.as_uri()).stdout
    probed.unlink()
    found = re.search(r'<pre id="__probe">(.*?)</pre>', dom, re.S)
    assert found, "the page never finished loading in the browser"
    return json.loads(unescape(found.group(1)))


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The quick report's index.html: (folder, what the probe saw in the browser)."""
    browser = _browser()
    root = tmp_path_factory.mktemp("browser")
    folder = root / "report"
    report.reproduce(folder, quick=True, cache=Cache(root / "cache"), progress=False)
    probe = _probe(browser, root / "profile", folder / "index.html")
    _chromium(browser, root / "profile", f"--window-size={WIDTH},2400", f"--screenshot={folder / 'screenshot-1280.png'}",
              (folder / "index.html").as_uri())
    return folder, probe


def test_the_probe_sees_what_is_broken(tmp_path):
    page = tmp_path / "broken.html"
    page.write_text('<html><head></head><body><img alt="broken" src="data:image/png;base64,AAAA">'
                    '<img alt="hidden" style="display:none" src="data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg==">'
                    '<a href="#nowhere">x</a><div style="width:3000px">wide</div>'
                    '<script>console.error("boom")</script></body></html>')
    probe = _probe(_browser(), tmp_path / "profile", page)
    assert [i["alt"] for i in probe["images"] if not i["ok"]] == ["broken"]
    assert [i["alt"] for i in probe["images"] if not i["shown"]] == ["hidden"]
    assert probe["missing_anchors"] == ["#nowhere"] and any("boom" in e for e in probe["errors"])
    assert probe["scroll_width"] > WIDTH


def test_every_figure_decodes_and_is_shown(page):
    _, probe = page
    images = probe["images"]
    assert len(images) >= 5
    assert [i["alt"] for i in images if not i["ok"]] == [], "figures that did not decode"
    assert [i["alt"] for i in images if not i["shown"]] == [], "figures not displayed"
    assert [i["alt"] for i in images if not i["fits"]] == [], f"figures wider than {WIDTH} px"


def test_no_script_or_resource_error(page):
    _, probe = page
    assert probe["errors"] == []


def test_every_internal_link_resolves(page):
    folder, probe = page
    assert probe["missing_anchors"] == []
    files = [h for h in probe["hrefs"] if not h.startswith("#") and not urlparse(h).scheme]
    assert [h for h in files if not (folder / unquote(h.split("#")[0])).is_file()] == []


def test_the_page_fits_1280_px_and_has_a_screenshot(page):
    folder, probe = page
    assert probe["scroll_width"] <= WIDTH
    shot = folder / "screenshot-1280.png"
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
