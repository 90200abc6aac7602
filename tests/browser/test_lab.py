"""The students' route in a real browser: the chapters with live players, run in JupyterLab.

``bash scripts/lab.sh`` starts JupyterLab on a local port (with its own
Jupyter data, runtime and workspace folders, so that nothing of the user's is
read or written). Each chapter whose code shows a live player is opened:
before anything runs, its static players must already play (the set-up
trusted the chapter) and each live player must say, in the line that stands in
for it, that it needs the cells above it. Then the chapter runs, and its first
live player must draw, change its picture when its slider moves, and advance
on the real clock when its play button is pressed. Any JavaScript error, error
output or "Error displaying widget" fails the test. Screenshots go to
``_build/screenshots/lab-<chapter>-*.png``. ``RETARGET_LAB_CHAPTERS`` (chapter
names, separated by spaces) runs only those.

A chapter runs up to its first live player (Run All Above Selected Cell, then
that cell): the cells below cannot change the player, and nbval runs every
cell of every chapter anyway. Two chapters run at a time, one kernel each, and
each kernel computes on one thread (``chapters.ONE_THREAD``). On the 2-core CI
machine (AMD EPYC) the eight chapters took 333 s on two threads; 235 s on one,
together with the static players' cheaper encoding (``benchmarks/bench_player.py``).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
from chapters import ONE_THREAD, toc_chapters  # noqa: E402

ENVIRONMENT = dict(os.environ)
"""The environment as the test run started, before the unit tests' fixtures change it for each
test (an empty results store, the procedural actor): the chapters run as a student runs them."""

LIVE = re.compile(r"\b(live_player|LiveImagePlayer)\(")


def _live_chapters() -> list[str]:
    """The chapters of the book whose code cells show a live player."""
    found = []
    for path in toc_chapters():
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        if LIVE.search(code):
            found.append(path.stem)
    return found


ALL_CHAPTERS = _live_chapters()
_CHOSEN = os.environ.get("RETARGET_LAB_CHAPTERS", "").split()
CHAPTERS = [c for c in ALL_CHAPTERS if c in _CHOSEN] if _CHOSEN else ALL_CHAPTERS
RUN_SECONDS = 240
"""The longest a chapter may take to run in JupyterLab (the slowest takes about 80 s here)."""


SETTINGS = {
    "@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
    "@jupyterlab/apputils-extension/notification": {"fetchNews": "false"},
}
"""JupyterLab settings for the test: every cell in the page (by default JupyterLab leaves out
those far from view, so their outputs could not be checked), and no question about news."""


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> Iterator[tuple[str, str]]:
    """JupyterLab started by ``scripts/lab.sh``: its address and token."""
    home = tmp_path_factory.mktemp("jupyter")
    settings = home / "settings"
    for plugin, values in SETTINGS.items():
        path = settings / f"{plugin}.jupyterlab-settings"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(values))
    env = {
        **ENVIRONMENT,
        **ONE_THREAD,
        "JUPYTER_DATA_DIR": str(home / "data"),
        "JUPYTER_RUNTIME_DIR": str(home / "runtime"),
        "JUPYTERLAB_WORKSPACES_DIR": str(home / "workspaces"),
        "JUPYTERLAB_SETTINGS_DIR": str(settings),
    }
    log = (home / "lab.log").open("w+")
    server = subprocess.Popen(
        ["bash", str(ROOT / "scripts" / "lab.sh"), "--no-browser"],
        cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip
    try:
        base, token = _address(log, server)
        yield base, token
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
        log.close()


def _address(log, server: subprocess.Popen) -> tuple[str, str]:
    """The address lab.sh prints, once the server there answers (at most 2 minutes)."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        log.seek(0)
        text = log.read()
        found = re.search(r"(http://127\.0\.0\.1:\d+)/lab/tree/\S+\?token=(\w+)", text)
        if server.poll() is not None:
            pytest.fail(f"scripts/lab.sh stopped with {server.returncode}:\n{text[-3000:]}")
        if found:
            base, token = found.groups()
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=5)
                return base, token
            except OSError:
                pass
        time.sleep(0.5)
    pytest.fail(f"JupyterLab did not answer within 2 minutes:\n{text[-3000:]}")


def _shut_down(base: str, token: str, chapter: str) -> None:
    """End the chapter's session, and with it its kernel."""
    with urllib.request.urlopen(f"{base}/api/sessions?token={token}") as response:
        sessions = json.load(response)
    for session in sessions:
        if session["path"] == f"book/{chapter}.ipynb":
            request = urllib.request.Request(
                f"{base}/api/sessions/{session['id']}?token={token}", method="DELETE"
            )
            urllib.request.urlopen(request).close()


FINISHED = (
    "() => { const p = Array.from(document.querySelectorAll('.jp-InputPrompt'));"
    " return p.length > 0 && !p.some(e => e.innerText.includes('*')); }"
)


class _Chapter:
    """One chapter's tab: opened and checked, run, then its live player tried."""

    def __init__(self, context, base: str, token: str, name: str, shots: Path) -> None:
        self.name, self.shots = name, shots
        self.problems: list[str] = []
        self.page = context.new_page()
        self.page.on("pageerror", lambda e: self.problems.append(f"JavaScript error: {e}"))
        self.page.on(
            "console",
            lambda m: (
                self.problems.append(f"console error: {m.text}") if m.type == "error" else None
            ),
        )
        # a workspace of its own, so that the tabs do not open each other's notebooks
        self.page.goto(f"{base}/lab/workspaces/{name}/tree/book/{name}.ipynb?token={token}")
        self.page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
        self.page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']")
        self.started = time.monotonic()

    def check_opened(self) -> None:
        """Before anything runs: the static players play, the live ones say what they need."""
        page = self.page
        static = page.evaluate(
            "Array.from(document.querySelectorAll(\"img[id^='_anim_img']\"))"
            ".map(i => (i.getAttribute('src') || '').slice(0, 22))"
        )
        if not static or any(s != "data:image/png;base64," for s in static):
            self.problems.append(f"static players whose scripts did not run: {static}")
        waiting = page.get_by_text(re.compile(r"run the cells above it \(Run All\)"))
        if waiting.count() < 1:
            self.problems.append("no live player says, before the kernel runs, what it needs")
        page.screenshot(path=str(self.shots / f"lab-{self.name}-opened.png"))

    def run_to_the_player(self) -> None:
        """Run every cell above the first live player's, then that cell."""
        cell = self.page.locator(".jp-CodeCell").filter(has_text=LIVE).first
        cell.locator(".jp-InputPrompt").click()  # selects the cell, in command mode
        for item in ("Run All Above Selected Cell", "Run Selected Cell"):
            self.page.get_by_role("menuitem", name="Run", exact=True).click()
            self.page.get_by_text(item, exact=True).click()
        self.started = time.monotonic()

    def finished(self) -> bool:
        if time.monotonic() - self.started > RUN_SECONDS:
            raise TimeoutError(f"the chapter did not finish in {RUN_SECONDS} s")
        return bool(self.page.evaluate(FINISHED))

    def try_player(self) -> None:
        """The first live player: it draws, its slider changes the picture, play advances."""
        page = self.page
        page.bring_to_front()
        failures = page.evaluate(
            "Array.from(document.querySelectorAll('.jp-OutputArea-output'))"
            ".map(o => o.innerText).filter(t => t.includes('Traceback (most recent call last)')"
            " || t.includes('Error displaying widget')).map(t => t.slice(0, 600))"
        )
        assert not failures, f"outputs with errors: {failures}"
        player = page.locator(".jp-OutputArea-output:has(.widget-play)").first
        player.scroll_into_view_if_needed()
        image = player.locator("img.widget-image").first
        page.wait_for_function("i => i.complete && i.naturalWidth > 0", arg=image.element_handle())
        first = image.get_attribute("src")
        handle = player.locator(".noUi-handle").first
        handle.focus()
        for _ in range(5):
            handle.press("ArrowRight")
        page.wait_for_function(
            "([i, s]) => i.getAttribute('src') !== s && i.complete && i.naturalWidth > 0",
            arg=[image.element_handle(), first],
            timeout=20_000,
        )
        assert _readout(player) == 5, "five presses of the arrow key did not reach frame 6"
        page.screenshot(path=str(self.shots / f"lab-{self.name}-frame-6.png"))

        last = int(handle.get_attribute("aria-valuemax").split(".")[0])
        play = player.locator(".widget-play button").first
        started = time.monotonic()
        play.click()
        page.wait_for_timeout(1000)
        reached = _readout(player)
        elapsed = time.monotonic() - started
        play.click()  # pause
        page.screenshot(path=str(self.shots / f"lab-{self.name}-played.png"))
        assert reached > 5, "play did not advance the frame"
        pace = player.locator(".widget-label").filter(has_text="real time").inner_text()
        assert pace.startswith("1× real time"), pace
        skip = re.search(r"1 frame in (\d+)", pace)
        step = int(skip.group(1)) if skip else 1
        # at least half the capture's 120 frames a second, unless the end came first (play
        # stops short of the last frame when a step would pass it)
        assert reached >= min(last - step, 5 + 60 * elapsed), (
            f"{reached - 5} frames in {elapsed:.2f} s, expected about {120 * elapsed:.0f}"
        )


def _readout(player) -> int:
    return int(player.locator(".widget-slider .widget-readout").inner_text())


AT_ONCE = 2
"""Chapters run side by side, one kernel each (the CI machine has two cores)."""


@pytest.fixture(scope="module")
def played(browser, lab, shots) -> dict[str, list[str]]:
    """Every chapter with a live player run in JupyterLab, two at a time: its problems."""
    base, token = lab
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    waiting, running, problems = list(CHAPTERS), [], {}

    def end(chapter: _Chapter, error: Exception | None = None) -> None:
        if error is not None:
            chapter.problems.append(f"{type(error).__name__}: {error}")
        problems[chapter.name] = chapter.problems
        chapter.page.close()
        _shut_down(base, token, chapter.name)
        running.remove(chapter)

    try:
        while waiting or running:
            while waiting and len(running) < AT_ONCE:
                chapter = _Chapter(context, base, token, waiting.pop(0), shots)
                running.append(chapter)
                try:
                    chapter.check_opened()
                    chapter.run_to_the_player()
                except Exception as error:  # recorded, and the other chapters go on
                    end(chapter, error)
            for chapter in list(running):
                try:
                    if chapter.finished():
                        chapter.try_player()
                        end(chapter)
                except Exception as error:
                    end(chapter, error)
            if running:
                running[0].page.wait_for_timeout(500)
    finally:
        context.close()
    return problems


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_a_live_player_plays_in_jupyterlab(played, chapter):
    assert played[chapter] == [], f"{chapter}: {played[chapter]}"


def test_every_chosen_chapter_has_a_live_player():
    unknown = set(_CHOSEN) - set(ALL_CHAPTERS)
    assert not unknown, f"RETARGET_LAB_CHAPTERS names chapters without a live player: {unknown}"
    assert len(ALL_CHAPTERS) >= 8, ALL_CHAPTERS
