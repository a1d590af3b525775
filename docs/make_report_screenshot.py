"""Screenshot of a design report for the README: python docs/make_report_screenshot.py

Writes a grey-scale disk report with maskgen itself, opens it in Debian's Chromium
through Playwright (network cut), zooms the map 5x, turns the 3D view a little and
saves the top of the page as docs/img/report.png.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

IMG = Path(__file__).resolve().parent / "img"
ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
        "--host-resolver-rules=MAP * ~NOTFOUND"]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        page_path = Path(tmp) / "negative-k.html"
        subprocess.run([sys.executable, "-m", "maskgen", "disk", "negative-k", "--radius", "10", "--hole", "5",
                        "--curvature-radius", "5.976", "--calibration", "demo", "--dpi", "600",
                        "--out", str(page_path)], check=True)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            context = browser.new_context(viewport={"width": 1150, "height": 900}, offline=True)
            page = context.new_page()
            page.goto(page_path.as_uri())
            page.wait_for_function("() => window.maskgenReport && window.maskgenReport.frames > 0")
            page.locator("button[data-zoom='5']").click()
            page.evaluate("() => window.maskgenReport.rotate(0.45, -0.2)")
            height = page.evaluate("() => document.getElementById('plots').getBoundingClientRect().top")
            page.screenshot(path=str(IMG / "report.png"), full_page=True,
                            clip={"x": 0, "y": 0, "width": 1150, "height": height + 330})
            browser.close()


if __name__ == "__main__":
    main()
