"""A tour of the built documentation site: every page's local links and images point
at files (and anchors) that exist, and a few pages render in headless Chromium
(Debian's `chromium`, installed by .ci/run) with every image loaded and no request
leaving the disk.

The site is built once per run (`python -m sphinx -W` into a temporary folder, as
`make docs` does), or taken from GTC_DOCS_HTML, a folder `make docs` already wrote."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import numpy as np
import pytest

from gtc.viz.browser import Browser, find_chromium

ROOT = Path(__file__).resolve().parents[1]
# pages opened in the browser: the front page, pages with figures, a reference page
TOURED = ("index.html", "concepts.html", "tutorials/own_arm.html", "tutorials/reproduce.html", "api.html")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    given = os.environ.get("GTC_DOCS_HTML")
    if given:
        out = Path(given)
        assert (out / "index.html").is_file(), f"GTC_DOCS_HTML={given}: no index.html there"
        return out
    out = tmp_path_factory.mktemp("site") / "html"
    res = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(ROOT / "docs"), str(out)],
                         capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, f"the docs build failed:\n{res.stderr[-4000:]}"
    return out


class _Page(HTMLParser):
    """The ids of a page and its link targets (href of a, link; src of img, script, iframe)."""

    def __init__(self):
        super().__init__()
        self.ids, self.targets = set(), []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("name"):
            self.ids.add(a["name"])
        for key in ("href", "src"):
            if a.get(key) is not None and (tag, key) in {("a", "href"), ("link", "href"), ("img", "src"),
                                                         ("script", "src"), ("iframe", "src"), ("source", "src")}:
                self.targets.append((tag, a[key]))


def parse(page: Path) -> _Page:
    p = _Page()
    p.feed(page.read_text(errors="replace"))
    return p


def local_target(page: Path, url: str):
    """(file, fragment) of a link that stays on the site, or None for another site,
    a mail address or a data URL."""
    parts = urlsplit(url)
    if parts.scheme in ("http", "https", "mailto", "data", "javascript") or url.startswith("//"):
        return None
    target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
    if target.is_dir():
        target = target / "index.html"
    return target, unquote(parts.fragment)


def broken_links(root: Path) -> list:
    pages = sorted(root.rglob("*.html"))
    ids = {p.resolve(): parse(p).ids for p in pages}
    broken = []
    for page in pages:
        for tag, url in parse(page).targets:
            t = local_target(page, url)
            if t is None:
                continue
            target, fragment = t
            if not target.is_file():
                broken.append(f"{page.relative_to(root)}: <{tag}> {url}: no such file")
            elif fragment and target.suffix == ".html" and fragment not in (ids[target] if target in ids else parse(target).ids):
                broken.append(f"{page.relative_to(root)}: <{tag}> {url}: no such anchor")
    return broken


def test_the_link_checker_finds_a_missing_file_and_a_missing_anchor(tmp_path):
    (tmp_path / "a.html").write_text('<p id="here"></p><a href="b.html#there">b</a><img src="x.png">'
                                     '<a href="#here">self</a><a href="https://example.org/">out</a>')
    (tmp_path / "b.html").write_text('<p id="elsewhere"></p>')
    assert broken_links(tmp_path) == ["a.html: <a> b.html#there: no such anchor", "a.html: <img> x.png: no such file"]


def test_every_local_link_and_image_of_the_site_exists(site):
    pages = sorted(site.rglob("*.html"))
    assert len(pages) > 20
    expected = {"index.html", "concepts.html", "hardware.html", "faq.html", "performance.html",
                "tutorials/own_arm.html", "tutorials/viz_and_loops.html"}
    assert expected <= {p.relative_to(site).as_posix() for p in pages}
    assert broken_links(site) == []


def test_pages_render_in_chromium_with_every_image_loaded(site):
    if find_chromium() is None:
        pytest.skip("no chromium on PATH (apt-get install chromium; .ci/run does)")
    import matplotlib.image as mpimg

    with Browser(1000, 800) as b:
        for name in TOURED:
            b.open(site / name)
            images = b.evaluate("Array.from(document.images).map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0])")
            assert all(ok for _, ok in images), f"{name}: images that did not load: {[s for s, ok in images if not ok]}"
            if name in ("index.html", "tutorials/own_arm.html", "tutorials/reproduce.html"):
                assert images, f"{name}: expected its figures"
            assert b.evaluate("document.title") and b.evaluate("document.body.innerText.length") > 500, name
            img = mpimg.imread(io.BytesIO(b.screenshot()), format="png")[..., :3]
            assert img.reshape(-1, 3).std(axis=0).max() > 0.05, f"{name}: a blank screenshot"
        leaving = [u for u in b.requests if not (u.startswith("file://") or u.startswith("data:") or u == "about:blank")]
        assert leaving == [], f"requests that left the disk: {leaving[:5]}"
        assert not [c for c in b.console if c.startswith("exception")]
