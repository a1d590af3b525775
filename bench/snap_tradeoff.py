"""Snap tooth size vs deviation, vertex count and time (not collected by pytest).

Run:  python bench/snap_tradeoff.py        (appends a dated table to bench/RESULTS.md)
"""
from __future__ import annotations

import datetime
import platform
import time
from pathlib import Path

import numpy as np

from maskgen.patterns import snap

CURVE = np.column_stack([
    (9 + 2.5 * np.cos(3 * t) + np.sin(2 * t)) * np.cos(t)
    for t in [np.linspace(0, 2 * np.pi, 721)]
] + [
    (9 + 2.5 * np.cos(3 * t) + np.sin(2 * t)) * np.sin(t)
    for t in [np.linspace(0, 2 * np.pi, 721)]
])


def main() -> None:
    rows = []
    for tooth in (4.0, 2.0, 1.0, 0.5, 0.25, 0.125, 0.0625):
        t0 = time.perf_counter()
        lay = snap(CURVE, lam_par=0.8, nu=0.5, tooth=tooth)
        dt = time.perf_counter() - t0
        rows.append((tooth, lay.predictions["max_deviation_mm"], lay.predictions["zigzag_vertices"],
                     len(lay.tips), dt))
    head = "| tooth mm | max deviation mm | zig-zag vertices | tips | time s |\n|---|---|---|---|---|"
    body = "\n".join(f"| {a:g} | {b:.4g} | {c} | {d} | {e:.3f} |" for a, b, c, d, e in rows)
    rate = np.polyfit(np.log([r[0] for r in rows]), np.log([r[1] for r in rows]), 1)[0]
    text = (f"\n## snap_tradeoff ({datetime.date.today()}, {platform.machine()}, "
            f"{platform.processor() or platform.platform()}, python {platform.python_version()})\n"
            "Three-lobed blob (R ~ 9 mm), lambda_par = 0.8, nu = 0.5.\n\n"
            f"{head}\n{body}\n\ndeviation ~ tooth^{rate:.2f}\n")
    print(text)
    with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
