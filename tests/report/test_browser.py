"""The report in a real browser: Debian's Chromium driven by Playwright, network cut.

Each page must load without a script error or a console error, ask for nothing over
the network, and draw its 3D view: the canvas holds a shaded, coloured shape (not a
blank or one-colour canvas), and a mouse drag redraws it rotated.

Chromium and Playwright are test requirements (``.ci/run`` installs both): if either
is missing the test fails.  Only outside CI, ``MASKGEN_SKIP_BROWSER=1`` skips it.
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("MASKGEN_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--disable-quic",
        "--host-resolver-rules=MAP * ~NOTFOUND"]

#: Canvas statistics: how many pixels are not background, and how many colours there are.
CANVAS_STATS = """() => {
  const c = document.getElementById("view3d");
  const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
  let ink = 0; const colours = new Set();
  for (let i = 0; i < d.length; i += 4) {
    if (d[i] < 250 || d[i + 1] < 250 || d[i + 2] < 250) ink++;
    if (i % 64 === 0) colours.add((d[i] >> 3) * 1024 + (d[i + 1] >> 3) * 32 + (d[i + 2] >> 3));
  }
  return {ink: ink / (d.length / 4), colours: colours.size, width: c.width, height: c.height,
          signature: Array.from(d.filter((_, i) => i % 4099 === 0)).join(",")};
}"""


def _missing(what: str, how: str):
    if os.environ.get("MASKGEN_SKIP_BROWSER") == "1" and not os.environ.get("CI"):
        pytest.skip(f"{what} missing and MASKGEN_SKIP_BROWSER=1")
    pytest.fail(f"{what} is needed for the browser test: {how}", pytrace=False)


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright", "pip install -e '.[test]'")
    if not Path(CHROMIUM).is_file():
        _missing(f"Chromium ({CHROMIUM})", "apt-get install chromium")
    with sync_playwright() as p:
        instance = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield instance
        instance.close()


def test_reports_open_offline_and_draw_their_3d_view(browser, pages, tmp_path):
    for kind, blob in pages.items():
        path = tmp_path / f"{kind}.html"
        path.write_bytes(blob)
        url = path.as_uri()
        context = browser.new_context(viewport={"width": 1200, "height": 900}, offline=True)
        requested, errors = [], []
        context.route("**/*", lambda route: route.continue_() if route.request.url == url
                      else (requested.append(route.request.url), route.abort()))
        page = context.new_page()
        page.on("pageerror", lambda exc: errors.append(f"pageerror: {exc}"))
        page.on("console", lambda msg: errors.append(f"console {msg.type}: {msg.text}")
                if msg.type == "error" else None)
        page.on("request", lambda req: requested.append(req.url) if req.url != url else None)
        page.goto(url)
        page.wait_for_function("() => window.maskgenReport && window.maskgenReport.frames > 0", timeout=5000)
        state = page.evaluate("({...window.maskgenReport})")
        assert state["error"] is None and state["drawnFaces"] > 100, (kind, state)
        before = page.evaluate(CANVAS_STATS)
        assert before["width"] > 300 and before["height"] > 300, (kind, before)
        assert before["ink"] > 0.05, (kind, before)        # a shape, not a blank canvas
        assert before["colours"] > 20, (kind, before)      # shaded and coloured, not flat
        page.locator("#view3d").scroll_into_view_if_needed()
        box = page.locator("#view3d").bounding_box()
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(cx, cy)
        page.mouse.down()
        page.mouse.move(cx + 120, cy + 40, steps=4)
        page.mouse.up()
        page.wait_for_function("(n) => window.maskgenReport.frames > n", arg=state["frames"], timeout=5000)
        after = page.evaluate(CANVAS_STATS)
        assert after["signature"] != before["signature"], kind  # the drag rotated the view
        page.locator("input[value=height]").check()
        assert page.locator("#colourlabel").inner_text() == "height z (mm)"
        page.locator("button[data-zoom='5']").first.click()
        assert page.locator("button[data-zoom='5']").first.get_attribute("aria-pressed") == "true"
        assert errors == [], (kind, errors)
        assert requested == [], (kind, requested)
        context.close()
