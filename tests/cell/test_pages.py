"""The HTML pages of a session (`cell report S --html`) and of a scenario run, opened in headless
Chromium (Debian's package, driven by Playwright): a row per journaled attempt, every image loads,
nothing is fetched from anywhere but the page itself."""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from playwright.sync_api import Browser, Page, Route, sync_playwright

from cell.cli import main
from cell.journal import read_journal
from cell.lab.scenario_page import RUN_PAGE
from cell.lab.scenario_runner import run_suite
from cell.lab.scenario_suite import load_suite
from cell.session_page import SESSION_PAGE
from tests.conftest import REPO

# A src or href that names a scheme other than data: (an absolute URL of any kind).
EXTERNAL_ATTRIBUTE = re.compile(r'(?:src|href)\s*=\s*"(?!data:)[a-zA-Z][a-zA-Z0-9+.-]*:')
CHROMIUM = Path("/usr/bin/chromium")  # Debian's package (.ci/run installs it)
# As this machine's own probe starts it: no sandbox as root, no background connections out.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@contextmanager
def chromium() -> Iterator[Browser]:
    """Headless Chromium; opened after the sim work (Playwright's sync API holds an event loop)."""
    assert CHROMIUM.is_file(), "the page tests need Debian's chromium: apt-get install chromium"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@dataclass(frozen=True)
class Opened:
    page: Page
    external: list[str]  # every request the page made that was not to itself (file: or data:)


def open_page(browser: Browser, path: Path) -> Opened:
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    external: list[str] = []

    def route(r: Route) -> None:
        url = r.request.url
        if url.startswith(("file:", "data:")):
            r.continue_()
        else:
            external.append(url)
            r.abort()

    page.route("**/*", route)
    page.goto(path.as_uri(), wait_until="load")
    return Opened(page, external)


def images_loaded(page: Page) -> tuple[int, int]:
    """(images, images that loaded with pixels)."""
    result = page.evaluate(
        "() => { const im = [...document.images];"
        " return [im.length, im.filter(i => i.complete && i.naturalWidth > 0).length]; }"
    )
    return int(result[0]), int(result[1])


def screenshot_has_content(page: Page, out: Path) -> bool:
    page.screenshot(path=str(out), full_page=True)
    img = cv2.imread(str(out))
    return img is not None and img.shape[0] > 500 and float(np.std(img)) > 10.0


def test_the_session_page_has_a_row_per_attempt_and_loads_offline(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(REPO / "configs" / "ur5_sim.yaml"), "--objects", "3", "--seed", "3"]) == 0
    (folder,) = list((tmp_path / "runs").iterdir())
    assert main(["report", str(folder), "--html"]) == 0
    attempts = [r for r in read_journal(folder / "journal.jsonl") if r["kind"] == "attempt"]
    with chromium() as browser:
        check_session_page(browser, folder, attempts, tmp_path / "session.png")


def check_session_page(browser: Browser, folder: Path, attempts: list[dict], shot: Path) -> None:
    opened = open_page(browser, folder / SESSION_PAGE)
    page = opened.page
    tables = page.locator("table")
    rows = tables.last.locator("tbody tr")
    assert rows.count() == len(attempts) >= 3
    for i, a in enumerate(attempts):
        text = rows.nth(i).inner_text()
        assert str(a["index"]) in text
        assert ("success" if a["success"] else a["failure"]) in text
    images, loaded = images_loaded(page)
    assert images == len(attempts) + 1 == loaded  # a frame per attempt and the plots
    assert "session ended cleared" in page.inner_text("body")
    assert opened.external == []
    assert not EXTERNAL_ATTRIBUTE.search((folder / SESSION_PAGE).read_text(encoding="utf-8"))
    assert screenshot_has_content(page, shot)


def test_the_scenario_page_links_every_scene_page(tmp_path: Path) -> None:
    suite = load_suite(REPO / "configs" / "scenarios" / "single.yaml")
    report = run_suite(suite, ["ur5"], 2, workers=2, root=tmp_path)
    folder = Path(report["folder"])
    assert main(["report", str(folder), "--html"]) == 0
    with chromium() as browser:
        check_scenario_page(browser, folder)


def check_scenario_page(browser: Browser, folder: Path) -> None:
    opened = open_page(browser, folder / RUN_PAGE)
    page = opened.page
    body = page.inner_text("body")
    assert "ur5" in body and "grasp success" in body and "paper" in body
    links = page.locator("a")
    assert links.count() == 2
    for i in range(links.count()):
        target = (folder / links.nth(i).get_attribute("href")).resolve()  # type: ignore[operator]
        assert target.name == SESSION_PAGE and target.is_file()
    images, loaded = images_loaded(page)
    assert images == loaded == 1  # the run's plot
    assert not EXTERNAL_ATTRIBUTE.search((folder / RUN_PAGE).read_text(encoding="utf-8"))
    assert opened.external == []

    scene = open_page(browser, (folder / links.first.get_attribute("href")).resolve())  # type: ignore[operator]
    assert scene.page.locator("table").last.locator("tbody tr").count() >= 1
    assert scene.external == []
