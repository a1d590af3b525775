"""Design report sizes, build times, and browser draw times: python bench/report_sizes.py

For typical designs: the HTML report's size, the time to build it (library call, the
process start-up excluded), its 3D mesh, and -- in Debian's Chromium through
Playwright, network cut -- the time from navigation to the first frame of the 3D view
and for one redraw (the cost of a drag step).  Prints a Markdown table; --append adds
it to bench/RESULTS.md.
"""
from __future__ import annotations

import argparse
import platform
import re
import sys
import tempfile
import time
from datetime import date
from importlib import resources
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _disk(target, radius, hole=None, dpi=1200.0):
    from maskgen import disk
    from maskgen.calibration import loads
    from maskgen.render.grey import GreyOptions, render_disk
    from maskgen.report.design import disk_html

    calibration = loads(resources.files("maskgen").joinpath("data/demo_calibration.json").read_bytes(), "demo")
    lo, hi = calibration.lambda_range
    d = disk.design(target, radius, hole=hole, lam_min=lo)
    options = GreyOptions(dpi=dpi)
    grey = render_disk(lambda R: np.clip(d.lambda_at(R), lo, hi), d.radius, d.hole, calibration, options)
    return disk_html(d, grey, calibration, options, {"command": "bench", "calibration": {"source": "demo"}})


def _relax(layout, quality_fraction=1 / 16, tol=1e-8):
    from maskgen.report.design import relax_html
    from maskgen.scenes import layout_scene, measure, run_preview

    x0, y0, x1, y1 = layout.sheet.bounds
    length = 0.5 * min(x1 - x0, y1 - y0)
    scene = layout_scene(layout, thickness=0.02 * length, element_size=quality_fraction * 2 * length)
    preview = run_preview(scene, tol=tol)
    return relax_html(preview, measure(preview), name=layout.name, model="shell relaxation",
                      command="bench", parameters={})


def cases():
    from maskgen import disk, patterns
    from maskgen.render import RenderOptions, provenance
    from maskgen.report.design import layout_html

    def pattern(layout):
        return lambda: layout_html(layout, RenderOptions(), provenance(layout, command="bench"))

    return {
        "cone 20 mm (isometry)": pattern(patterns.cone(lam_par=0.8, size=20.0)),
        "array 2x2 (isometry)": pattern(patterns.array(lam_par=0.8, size=40.0, nx=2, ny=2)),
        "array 20x20 (isometry)": pattern(patterns.array(lam_par=0.8, size=400.0, nx=20, ny=20)),
        "bistrip zig-zag (draft relax)": pattern(patterns.bistrip(lam_par=0.8, teeth=4)),
        "disk sphere 10 mm, 1200 dpi": lambda: _disk(disk.SphereCap(curvature_radius=7.0), 10.0),
        "disk sphere 10 mm, 4800 dpi": lambda: _disk(disk.SphereCap(curvature_radius=7.0), 10.0, dpi=4800.0),
        "disk negative-K annulus": lambda: _disk(disk.NegativeK(inner_radius=5.0, curvature_radius=5.976),
                                                 10.0, hole=5.0),
        "relax cone, normal (L/16)": lambda: _relax(patterns.cone(lam_par=0.8, size=20.0)),
    }


def browser_times(blob: bytes) -> tuple[float, float]:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        path = Path(tmp) / "r.html"
        path.write_bytes(blob)
        browser = p.chromium.launch(executable_path="/usr/bin/chromium",
                                    args=["--no-sandbox", "--disable-gpu", "--host-resolver-rules=MAP * ~NOTFOUND"])
        page = browser.new_context(viewport={"width": 1200, "height": 900}, offline=True).new_page()
        t = time.perf_counter()
        page.goto(path.as_uri())
        page.wait_for_function("() => window.maskgenReport && window.maskgenReport.frames > 0")
        load = time.perf_counter() - t
        redraw = page.evaluate("""() => { const t = performance.now();
            for (let k = 0; k < 5; k++) window.maskgenReport.rotate(0.05, 0.0);
            return (performance.now() - t) / 5000; }""")
        browser.close()
    return load, redraw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--append", action="store_true", help="append the table to bench/RESULTS.md")
    args = parser.parse_args()
    from maskgen.report.html import MAX_BYTES

    rows = []
    for name, build in cases().items():
        t = time.perf_counter()
        blob = build()
        built = time.perf_counter() - t
        faces = int(re.search(rb"(\d+) triangles", blob).group(1))
        load, redraw = browser_times(blob)
        rows.append(f"| {name} | {len(blob) / 1e3:.0f} | {faces} | {built:.2f} | {load:.2f} | {1000 * redraw:.0f} |")
        print(rows[-1], flush=True)
    text = (f"\n## report_sizes ({date.today().isoformat()}, {platform.machine()}, 2 cores, "
            f"python {platform.python_version()})\n"
            "`python bench/report_sizes.py --append`. Size of the HTML design report (limit "
            f"{MAX_BYTES / 1e6:.0f} MB), triangles of its 3D view, time to build it (library call), "
            "and in Debian's Chromium (Playwright, network cut) the time from navigation to the first "
            "frame and the time of one redraw (one drag step).\n\n"
            "| design | size kB | triangles | build s | first frame s | redraw ms |\n|---|---|---|---|---|---|\n"
            + "\n".join(rows) + "\n")
    print(text)
    if args.append:
        with open(HERE / "RESULTS.md", "a", encoding="utf-8") as fh:
            fh.write(text)


if __name__ == "__main__":
    sys.exit(main())
