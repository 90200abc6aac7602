"""The built book in a real browser: Debian's Chromium, driven by Playwright.

Run after ``jupyter-book build`` (``scripts/test.sh`` does, as its last stage).
The built HTML is served on a local port; every chapter of ``_toc.yml`` is
opened and must load without a JavaScript error, a broken image or a broken
internal link; one static frame player is moved to another frame and must show
another picture. Screenshots go to ``_build/screenshots``. Requests to other
hosts (MathJax and widget scripts from CDNs) are blocked, as on an offline
machine: the pages must work without them.
"""

from __future__ import annotations

import functools
import sys
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import urldefrag, urlparse

import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = ROOT / "_build" / "html"
sys.path.insert(0, str(ROOT / "scripts"))
from chapters import toc_chapters  # noqa: E402

PAGES = [p.relative_to(ROOT).with_suffix(".html").as_posix() for p in toc_chapters()]
PAGES += ["book/teachers.html", "book/bibliography.html"]

KNOWN_UPSTREAM_ERRORS = ("Identifier 'THEBE_JS_URL' has already been declared",)
"""Errors of the book's toolchain, not of its pages. sphinx-thebe (pulled in by
Jupyter Book 1.x) writes its inline ``const THEBE_JS_URL`` script twice into
every page; the second copy fails, the first has already set the value, and
live code (thebe) is not switched on in this book, so nothing depends on it."""


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


@pytest.fixture(scope="module")
def site() -> Iterator[str]:
    if not (HTML / "index.html").is_file():
        pytest.fail(f"no built book in {HTML}: run jupyter-book build first (scripts/test.sh does)")
    server = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(HTML)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()


def _open(browser, site: str, path: str):
    """A page at ``path`` with other hosts blocked; returns it and the lists it fills."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    missing: list[str] = []
    host = urlparse(site).netloc

    def route(r) -> None:
        if urlparse(r.request.url).netloc in (host, "") or r.request.url.startswith("data:"):
            r.continue_()
        else:
            r.abort()

    page.route("**/*", route)
    page.on(
        "pageerror",
        lambda e: (
            None
            if any(k in str(e) for k in KNOWN_UPSTREAM_ERRORS)
            else errors.append(f"JavaScript error: {e}")
        ),
    )
    page.on(
        "response",
        lambda r: (
            missing.append(f"{r.status} {r.url}")
            if r.status >= 400
            and urlparse(r.url).netloc == host
            and not r.url.endswith("favicon.ico")
            else None
        ),
    )
    page.goto(site + path, wait_until="load")
    page.wait_for_load_state("networkidle")
    return page, errors, missing


def _status(url: str) -> int:
    try:
        with urllib.request.urlopen(url) as response:
            return response.status
    except urllib.error.HTTPError as err:
        return err.code


@pytest.mark.parametrize("path", PAGES)
def test_chapter_loads_without_errors_broken_images_or_links(browser, site, path, shots):
    page, errors, missing = _open(browser, site, path)
    try:
        broken = page.evaluate(
            "Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0))"
            ".map(i => i.currentSrc || i.src).map(s => s.slice(0, 80))"
        )
        links = page.evaluate("Array.from(document.querySelectorAll('a[href]')).map(a => a.href)")
        ids = set(page.evaluate("Array.from(document.querySelectorAll('[id]')).map(e => e.id)"))
        page.screenshot(path=str(shots / (path.replace("/", "_").removesuffix(".html") + ".png")))
    finally:
        page.close()
    here = site + path
    bad_links = []
    for target in sorted({urldefrag(u)[0] for u in links if u.startswith(site)}):
        if _status(target) != 200:
            bad_links.append(target)
    for u in links:
        base, fragment = urldefrag(u)
        if base == here and fragment and fragment not in ids:
            bad_links.append(u)
    assert not errors, errors
    assert not missing, f"{path}: files the page asked for are missing: {missing}"
    assert not broken, f"{path}: images that did not load: {broken}"
    assert not bad_links, f"{path}: broken internal links: {bad_links}"


def test_a_static_player_shows_another_frame(browser, site, shots):
    page, errors, _ = _open(browser, site, "book/data.html")
    try:
        slider = page.locator("input[id^='_anim_slider']").first
        slider.scroll_into_view_if_needed()
        player_id = slider.get_attribute("id").removeprefix("_anim_slider")
        image = page.locator(f"#_anim_img{player_id}")
        before = image.get_attribute("src")
        page.screenshot(path=str(shots / "player_before.png"))
        last = int(slider.get_attribute("max"))
        slider.evaluate(
            "(s, v) => { s.value = v; s.dispatchEvent(new Event('input')); }", last // 2
        )
        after = image.get_attribute("src")
        page.screenshot(path=str(shots / "player_after.png"))
        frame = int(slider.input_value())
    finally:
        page.close()
    assert not errors, errors
    assert frame == last // 2 and last > 2
    assert before and after and before != after, "the player's picture did not change"


def test_search_finds_the_chapters(browser, site, shots):
    page, errors, _ = _open(browser, site, "search.html?q=blendshape")
    try:
        page.wait_for_selector("#search-results li a", timeout=20_000)
        found = page.evaluate(
            "Array.from(document.querySelectorAll('#search-results li a')).map(a => a.href)"
        )
        page.screenshot(path=str(shots / "search.png"))
    finally:
        page.close()
    assert not errors, errors
    chapters = {urldefrag(u)[0].removeprefix(site) for u in found}
    assert {"book/solve.html", "book/characters.html"} <= chapters, sorted(chapters)


@pytest.mark.parametrize("path", PAGES)
def test_every_figure_of_the_main_text_is_numbered_and_captioned(browser, site, path):
    page, errors, _ = _open(browser, site, path)
    try:
        report = page.evaluate(
            """() => {
                const shown = Array.from(document.querySelectorAll('main .cell_output img'))
                    .filter(i => !i.id.startsWith('_anim_img'))  // static frame players
                    .filter(i => !i.closest('.solution, details'));  // exercise solutions
                const bare = shown.filter(i => !i.closest('figure'))
                    .map(i => i.closest('.cell').querySelector('.cell_input pre')?.innerText
                         .split('\\n')[0].slice(0, 60));
                const figures = Array.from(document.querySelectorAll('main figure'));
                const uncaptioned = figures.filter(
                    f => !f.querySelector('figcaption .caption-number')
                         || !f.querySelector('figcaption .caption-text')?.innerText.trim()
                ).length;
                return {bare, uncaptioned, figures: figures.length};
            }"""
        )
    finally:
        page.close()
    assert not errors, errors
    assert not report["bare"], f"{path}: plots outside a numbered figure: {report['bare']}"
    assert not report["uncaptioned"], f"{path}: figures without a number or caption"
