"""Relaxer speed/accuracy trade: mesh size x quality preset x scene (not collected by pytest).

Scenes: the uniform-disk cone, a designed sphere cap, the discrete cone, the anti-cone,
both bi-strip joins. For each: vertices, iterations, wall time (mesh + metric + relax),
peak memory of the relaxation (tracemalloc), and the error against theory.

Run:  python bench/relax_tradeoff.py [--quick]   (appends a dated table to bench/RESULTS.md
and writes bench/out/relax_tradeoff.png)
"""
from __future__ import annotations

import datetime
import math
import platform
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from maskgen import disk
from maskgen.patterns import anticone, bistrip, cone
from maskgen.scenes import PRESETS, Quality, disk_scene, layout_scene, measure, run_preview


def scenes():
    cone_disk = disk.design(disk.UniformCone(lam_par=0.8), 10.0)
    cap = disk.design(disk.SphereCap(curvature_radius=7.0), 10.0)
    theory_angle = math.degrees(math.asin(0.8**1.5))

    def err_cone(m):
        return m["cone_semi_angle_deg"] - theory_angle, "deg (semi-angle)"

    def err_cap(m):
        return m["sphere_radius_mm"] / 7.0 - 1, "rel. (sphere radius)"

    def err_tip(m):
        t = m["tips"][0]
        return t["measured_deg"] / t["predicted_deg"] - 1, "rel. (tip curvature)"

    return [
        ("disk cone", lambda h: disk_scene(cone_disk, thickness=0.2, element_size=h), 10.0, err_cone),
        ("sphere cap", lambda h: disk_scene(cap, thickness=0.2, element_size=h), 10.0, err_cap),
        ("cone", lambda h: layout_scene(cone(lam_par=0.8, size=20), thickness=0.2, element_size=h), 10.0, err_tip),
        ("anticone", lambda h: layout_scene(anticone(lam_par=0.8, size=20), thickness=0.2, element_size=h),
         10.0, err_tip),
        ("bistrip zigzag", lambda h: layout_scene(bistrip(lam_par=0.8, width=20, height=10, teeth=2),
                                                  thickness=0.05, element_size=h), 5.0, None),
        ("bistrip straight", lambda h: layout_scene(bistrip(lam_par=0.8, width=20, height=10, teeth=2,
                                                            join="straight"),
                                                    thickness=0.05, element_size=h), 5.0, None),
    ]


def main(quick: bool = False) -> None:
    fractions = [1 / 8, 1 / 16, 1 / 32] if quick else [1 / 12, 1 / 16, 1 / 32, 1 / 64, 1 / 96, 1 / 128]
    budget_s = 30 if quick else 150  # skip a scene's finer meshes once one run takes longer
    rows = []
    for name, make, length, err in scenes():
        over = False
        for frac in fractions:
            if over:
                break
            for quality in (Quality.DRAFT, Quality.NORMAL, Quality.FINE):
                if quality is not Quality.NORMAL and frac not in (1 / 16, 1 / 32):
                    continue
                tol = PRESETS[quality][1]
                t0 = time.perf_counter()
                sc = make(frac * 2 * length)
                t_mesh = time.perf_counter() - t0
                tracemalloc.start()
                pv = run_preview(sc, tol=tol, max_iter=400)
                peak = tracemalloc.get_traced_memory()[1] / 2**20
                tracemalloc.stop()
                wall = time.perf_counter() - t0
                m = measure(pv)
                e, unit = err(m) if err else (pv.stretch_energy, "stretch energy")
                rows.append((name, sc.mesh.n_vertices, quality.value, pv.result.nit, t_mesh, wall, peak,
                             pv.result.status.value, e, unit))
                print(rows[-1], flush=True)
                over = over or wall > budget_s
    head = ("| scene | vertices | tol preset | iterations | mesh+metric s | total s | peak MiB | status "
            "| error vs theory |\n|---|---|---|---|---|---|---|---|---|")
    body = "\n".join(f"| {a} | {b} | {c} | {d} | {e:.2f} | {f:.2f} | {g:.0f} | {h} | {i:+.3g} {j} |"
                     for a, b, c, d, e, f, g, h, i, j in rows)
    cones = [(r[1], r[5]) for r in rows if r[0] == "disk cone" and r[2] == "normal"]
    if len(cones) > 2:
        slope = np.polyfit(np.log([c[0] for c in cones]), np.log([c[1] for c in cones]), 1)[0]
        scaling = f"\nDisk cone, normal preset: time ~ vertices^{slope:.2f}.\n"
    else:
        scaling = ""
    text = (f"\n## relax_tradeoff ({datetime.date.today()}, {platform.machine()}, 2 cores, "
            f"python {platform.python_version()}{', quick' if quick else ''})\n"
            "lambda_par = 0.8, nu = 1/2; disks R = 10 mm, t/R = 0.02; cone/anti-cone 20 mm, t/l = 0.02; "
            "bi-strips 20 x 10 mm, t/l = 0.01. Seeds: exact isometries (flat for the bi-strips).\n\n"
            f"Finer meshes of a scene are skipped once one run exceeds {budget_s} s.\n\n"
            f"{head}\n{body}\n{scaling}")
    print(text)
    with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
        fh.write(text)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        for name in dict.fromkeys(r[0] for r in rows):
            pts = sorted((r[1], r[5]) for r in rows if r[0] == name and r[2] == "normal")
            ax.loglog(*zip(*pts), "o-", label=name)
        ax.set_xlabel("vertices")
        ax.set_ylabel("wall time (s)")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        out = Path(__file__).with_name("out")
        out.mkdir(exist_ok=True)
        fig.tight_layout()
        fig.savefig(out / "relax_tradeoff.png", dpi=110)
    except Exception as exc:  # the table is the record; the plot is a convenience
        print(f"plot skipped: {exc}")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
