"""Headless Chromium for the report tests: load a page, return its DOM, console and a shot.

No extra dependency: Chromium's own ``--dump-dom`` (the DOM after the page's scripts ran,
with ``--virtual-time-budget`` letting timers and rendering finish) and ``--screenshot``;
console messages come from ``--enable-logging=stderr --v=0`` as ``INFO:CONSOLE`` lines.
"""

from __future__ import annotations

import re
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-logging=stderr",
    "--v=0",
    "--virtual-time-budget=20000",
)
CONSOLE = re.compile(r":CONSOLE(?:\(\d+\))?:?\d*\] (.*)")


@dataclass(frozen=True)
class PageLoad:
    dom: str
    console: list[str]
    screenshot: Path


class _Plots(HTMLParser):
    """Counts the report's plot divs and which of them hold a drawn plotly figure."""

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[int | None] = []  # index of the plot div each open div belongs to
        self.plots: list[dict[str, object]] = []
        self.tables: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        classes = (a.get("class") or "").split()
        owner = next((s for s in reversed(self.stack) if s is not None), None)
        if tag == "table" and a.get("id"):
            self.tables.add(str(a["id"]))
        if tag == "svg" and "main-svg" in classes and owner is not None:
            self.plots[owner]["svg"] = True
        if tag == "div":
            if "rl-plot" in classes:
                self.plots.append({"fig": a.get("data-fig"), "svg": False})
                self.stack.append(len(self.plots) - 1)
            else:
                self.stack.append(owner)

    def handle_endtag(self, tag: str) -> None:
        if tag == "div" and self.stack:
            self.stack.pop()


def parse_plots(dom: str) -> _Plots:
    parser = _Plots()
    parser.feed(dom)
    return parser


def run_chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        stdin=subprocess.DEVNULL,
    )


@pytest.fixture
def chromium(tmp_path: Path) -> Callable[[Path], PageLoad]:
    if not CHROMIUM.exists():
        pytest.skip("headless Chromium not installed at /usr/bin/chromium")

    def load(page: Path) -> PageLoad:
        url = page.resolve().as_uri() + "?render=all"
        dom = run_chromium(["--window-size=1280,900", "--dump-dom", url], tmp_path / "profile-dom")
        assert dom.returncode == 0, dom.stderr[-2000:]
        shot = tmp_path / "shot.png"
        pic = run_chromium(
            ["--window-size=1280,1600", "--hide-scrollbars", f"--screenshot={shot}", url],
            tmp_path / "profile-shot",
        )
        assert pic.returncode == 0, pic.stderr[-2000:]
        console = [
            m.group(1)
            for line in (dom.stderr + pic.stderr).splitlines()
            if (m := CONSOLE.search(line))
        ]
        return PageLoad(dom=dom.stdout, console=console, screenshot=shot)

    return load
