"""Grey-scale disk knobs: quadrature order, radial samples, grey depth, dpi (not collected by pytest).

Run:  python bench/disk_tradeoff.py      (appends dated tables to bench/RESULTS.md)
"""
from __future__ import annotations

import datetime
import platform
import time
from importlib import resources
from pathlib import Path

import numpy as np

from maskgen import disk
from maskgen.calibration import loads
from maskgen.disk import closed_forms
from maskgen.render.grey import GreyOptions, render_disk


def timed(f, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main() -> None:
    cal = loads(resources.files("maskgen").joinpath("data/demo_calibration.json").read_bytes())
    A, radius = 7.0, 8.0
    target = disk.SphereCap(curvature_radius=A)
    rows_q = []
    for order in (4, 8, 12, 20):
        for rtol in (1e-6, 1e-10, 1e-13):
            d, dt = timed(lambda: disk.design(target, radius, order=order, rtol=rtol, lam_min=0.4))
            exact = closed_forms.sphere_R(d.rho_mm[1:], A)
            err = float(np.max(np.abs(d.R_mm[1:] - exact) / exact))
            rows_q.append((order, rtol, err, dt))
    d = disk.design(target, radius, lam_min=0.4)
    rows_r = []
    for bits in (8, 16):
        for samples in (65, 257, 1025, 4097):
            for dpi in (300, 1200, 2400):
                m, dt = timed(lambda: render_disk(d.lambda_at, d.radius, 0.0, cal,
                                                  GreyOptions(dpi=dpi, bits=bits, radial_samples=samples)), 1)
                rows_r.append((bits, samples, dpi, m.quantisation_error, m.interpolation_error,
                               m.pixels.shape[0], dt))
    text = (f"\n## disk_tradeoff ({datetime.date.today()}, {platform.machine()}, "
            f"python {platform.python_version()})\n"
            f"Sphere cap A = {A} mm on a {radius} mm disk, nu = 1/2, demo calibration.\n\n"
            "Inverse design (eq. 6) vs the closed form (eq. 9):\n\n"
            "| Gauss order | rtol | max rel. error in R | design time s |\n|---|---|---|---|\n"
            + "\n".join(f"| {a} | {b:g} | {c:.1e} | {e:.4f} |" for a, b, c, e in rows_q)
            + "\n\nGrey map (lambda_par errors):\n\n"
              "| bits | radial samples | dpi | quantisation | interpolation | px | time s |\n"
              "|---|---|---|---|---|---|---|\n"
            + "\n".join(f"| {a} | {b} | {c} | {d_:.2e} | {e:.1e} | {f} | {g:.2f} |"
                        for a, b, c, d_, e, f, g in rows_r) + "\n")
    print(text)
    with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
