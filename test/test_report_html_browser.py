"""The demo's one page, opened the way a newcomer opens it: ``report/index.html`` in a real
headless browser (Debian's chromium driven by playwright, ``executable_path`` set; browser
downloads are not reachable here).

One short demo (both runs, 8 s of sim time each) writes the bags and the page; the page must
load every plot of both runs, and its verdicts and comparison table must show exactly what the
console printed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("html") / "demo"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run(
        [sys.executable, "-m", "liftsim_ros.cli", "demo", "--duration", "8", "--out", str(out),
         "--domain", str(140 + os.getpid() % 40)],
        capture_output=True, text=True, timeout=1200, env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc.stdout


def _browser() -> str:
    path = shutil.which("chromium")
    if path is None:
        if os.environ.get("LIFTSIM_REQUIRE_BROWSER"):
            pytest.fail("chromium is not installed (.ci/run installs it: apt-get install -y chromium)")
        pytest.skip("chromium not installed (apt-get install chromium); .ci/run requires it")
    return path


def console_table(stdout: str) -> list[list[str]]:
    """The comparison table's rows below its header line, as the console printed them (cells split on
    runs of 2+ spaces)."""
    lines = stdout.split("=== before and after", 1)[1].splitlines()[2:]
    rows = []
    for line in lines:
        if not line.strip():
            break
        rows.append([c for c in re.split(r"\s{2,}", line.strip())])
    return rows


def test_page_loads_every_plot_and_shows_the_printed_numbers(demo: tuple[Path, str]) -> None:
    from playwright.sync_api import sync_playwright

    out, stdout = demo
    index = out / "report" / "index.html"
    assert f"report: {index}" in stdout
    pngs = sorted(p.relative_to(out / "report").as_posix() for p in (out / "report").rglob("*.png"))
    assert len(pngs) >= 10, pngs  # both runs: displacement, envelopes, orbits, frequencies, monitors, ...
    table = console_table(stdout)
    assert table[0][0] == "contact events (all ropes)" and len(table) >= 7
    verdicts = re.findall(r"^verdict: (.*)$", stdout, flags=re.M)
    assert len(verdicts) == 2
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=_browser(), headless=True, args=["--no-sandbox"])
        try:
            page = browser.new_page()
            page.goto(index.as_uri())
            page.wait_for_load_state("load")
            images = page.eval_on_selector_all(
                "img", "els => els.map(e => [e.getAttribute('src'), e.complete, e.naturalWidth])"
            )
            rows = page.eval_on_selector_all(
                "#comparison tr", "trs => trs.map(tr => [...tr.children].map(c => c.textContent.trim()))"
            )
            shown = page.eval_on_selector_all("p.verdict", "ps => ps.map(p => p.textContent)")
        finally:
            browser.close()
    assert sorted(src for src, _, _ in images) == pngs  # every plot is on the page
    broken = [src for src, complete, width in images if not (complete and width > 0)]
    assert not broken, f"images that did not load: {broken}"
    assert rows[0][1:] == ["without control", "with sway_operation"]
    assert rows[1:] == table, "the page's comparison table differs from the console's"
    for v in verdicts:
        assert any(s.endswith(v) for s in shown), f"verdict {v!r} not on the page: {shown}"
