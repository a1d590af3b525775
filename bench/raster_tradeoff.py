"""PNG raster resolution vs lit-area error, time and memory (not collected by pytest).

Run:  python bench/raster_tradeoff.py      (appends a dated table to bench/RESULTS.md)
"""
from __future__ import annotations

import datetime
import math
import platform
import time
import tracemalloc
from pathlib import Path

import numpy as np

from maskgen.patterns import array, snap
from maskgen.render.options import PngMode, RenderOptions, Tone
from maskgen.render.png import png_image


def lit_fraction_error(layout, options) -> float:
    """Relative lit-area error: lit-opaque, so the opaque coverage of the sheet's box (grown
    by 0.5 mm, which holds no annotation: the director arrow sits further out) is the lit
    area."""
    grey = np.asarray(png_image(layout, options).convert("L"), dtype=float) / 255.0
    p = options.pixel_mm
    x0, y0, x1, y1 = layout.sheet.bounds
    m, grow = options.margin_mm, 0.5
    c0, c1 = math.floor((m - grow) / p), math.ceil((m + x1 - x0 + grow) / p)
    r0, r1 = math.floor((m - grow) / p), math.ceil((m + y1 - y0 + grow) / p)
    return (1.0 - grey[r0:r1, c0:c1]).sum() * p * p / layout.lit.area - 1


def main() -> None:
    t = np.linspace(0, 2 * np.pi, 721)
    r = 9 + 2.5 * np.cos(3 * t) + np.sin(2 * t)
    scenes = {
        "array 4x4, 40 mm": array(lam_par=0.8, size=40, nx=4, ny=4),
        "snap blob, 30 mm": snap(np.column_stack([r * np.cos(t), r * np.sin(t)]), lam_par=0.8,
                                 tooth=0.5, sheet_bounds=(-15, -15, 15, 15)),
    }
    rows = []
    for name, lay in scenes.items():
        for dpi in (300, 600, 1200, 2400, 4800):
            for mode in (PngMode.GREY, PngMode.BILEVEL):
                opts = RenderOptions(tone=Tone.LIT_OPAQUE, dpi=dpi, png_mode=mode, marks=False,
                                     label=False, scale_bar=False, margin_mm=5.0)
                tracemalloc.start()
                t0 = time.perf_counter()
                err = lit_fraction_error(lay, opts)
                dt = time.perf_counter() - t0
                peak = tracemalloc.get_traced_memory()[1] / 2**20
                tracemalloc.stop()
                rows.append((name, dpi, mode.value, err, dt, peak))
    head = ("| scene | dpi | mode | lit-area error | time s | peak MiB |\n"
            "|---|---|---|---|---|---|")
    body = "\n".join(f"| {a} | {b} | {c} | {d:+.2e} | {e:.2f} | {f:.0f} |" for a, b, c, d, e, f in rows)
    text = (f"\n## raster_tradeoff ({datetime.date.today()}, {platform.machine()}, "
            f"python {platform.python_version()})\n"
            "Lit area summed from the PNG (coverage x pixel area) vs the vector area; "
            "labels and marks off.\n\n"
            f"{head}\n{body}\n")
    print(text)
    with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
