"""Spiral-sector masks written to every mask format and checked back (issue 12).

For arms 1..6, lit fractions 0.2/0.5/0.8 and radii 3 and 5 mm: each spiral is
rendered to SVG, DXF and GDSII, read back, and checked against the azimuthal
director the file records -- pass/fail, the segment count against the in-memory
layout's (a cut sheet-edge chord taken for an interface shows as extra segments),
and the largest angle error.  GDSII splits polygons of more than 199 points, so the
one or two big lit polygons of few, wide arms are the ones that get cut.

    python bench/spiral_formats.py
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from maskgen.api import check_file, render_layout
from maskgen.check import check_layout
from maskgen.patterns.spiral import spiral


def main() -> None:
    t0, c0 = time.perf_counter(), time.process_time()
    worst = {"svg": 0.0, "dxf": 0.0, "gds": 0.0}
    failures = 0
    with tempfile.TemporaryDirectory(prefix="maskgen-bench-") as tmp:
        for radius in (3.0, 5.0):
            for arms in range(1, 7):
                for fraction in (0.2, 0.5, 0.8):
                    layout = spiral(arms=arms, lit_fraction=fraction, radius=radius)
                    n = check_layout(layout).n_segments
                    row = [f"R={radius:g} arms={arms} F={fraction}: layout {n}"]
                    for fmt in worst:
                        path = Path(tmp) / f"s.{fmt}"
                        path.write_bytes(render_layout(layout, fmt))
                        r = check_file(path)
                        bad = not r.success or r.n_segments != n
                        failures += bad
                        worst[fmt] = max(worst[fmt], r.max_angle_error_deg)
                        row.append(f"{fmt} {'FAIL' if bad else 'ok'} {r.n_segments} "
                                   f"{r.max_angle_error_deg:.3g} deg")
                    print(" | ".join(row), flush=True)
    print(f"{failures} failing of 108; worst angle error (deg): "
          + ", ".join(f"{k} {v:.3g}" for k, v in worst.items()))
    print(f"wall {time.perf_counter() - t0:.1f} s, CPU {time.process_time() - c0:.1f} s")


if __name__ == "__main__":
    main()
