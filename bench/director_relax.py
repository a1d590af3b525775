"""Relaxed spiral-sector disks against their predictions (docs/director.md §5).

For the compatible spiral arms and the incompatible radial-sector variant, at two
thicknesses: the stored stretching energy (the compatible design must store far less,
and lose it faster as t halves: the bi-strip test of docs/physics.md §5), and
Gauss-Bonnet about the centre -- the angle defects of the relaxed surface within a
circle of radius rho, averaged over rho in [core, 0.8 R] (a disk with a soft edge) --
against ``2 pi F (1 - lam_par/lam_perp)``.  Then a boundary snapped on an azimuthal
director (a cut at x = 6 mm across a sheet off the defect, lit on its right; the
bi-strip of docs/physics.md §3.5 on a curved director) against the straight cut: the
stretch again, and Gauss-Bonnet in a disk about each junction (0.4 x the closest
junction spacing) against its +-Omega/2.

    python bench/director_relax.py              # prints the tables (CPU and wall seconds)
    python bench/director_relax.py --junctions  # per-junction Gauss-Bonnet, fine mesh
    python bench/director_relax.py --template   # templates/spiral.toml: the relax report's junction disks
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from shapely.geometry import box

from maskgen.director import parse_director
from maskgen.layout import Layout
from maskgen.patterns.snap import snap
from maskgen.patterns.spiral import spiral
from maskgen.relax.measure import angle_defects, total_curvature_near
from maskgen.scenes import layout_scene, run_preview


def centre_curvature(pv, sc, r_from: float, r_to: float, n: int = 25) -> float:
    """Mean over rho in [r_from, r_to] of the defects within rho of the centre, rad."""
    d, _ = angle_defects(pv.result.x, sc.mesh.faces)
    return float(np.mean([total_curvature_near(pv.result.x, sc.mesh, (0.0, 0.0), rho, d)
                          for rho in np.linspace(r_from, r_to, n)]))


def run(edges: str, thickness: float, *, arms=3, radius=5.0, element=0.5, lam_par=0.8):
    cpu, wall = time.process_time(), time.time()
    lay = spiral(lam_par=lam_par, arms=arms, radius=radius, edges=edges)
    sc = layout_scene(lay, thickness=thickness, element_size=element)
    pv = run_preview(sc, max_iter=400)
    core = lay.params["core_mm"]
    gb = centre_curvature(pv, sc, core, 0.8 * radius)
    return {"edges": edges, "t_mm": thickness, "success": pv.result.success, "nit": pv.result.nit,
            "vertices": sc.mesh.n_vertices, "stretch": pv.stretch_energy,
            "gb_deg": math.degrees(gb),
            "pred_deg": math.degrees(lay.predictions["centre_curvature_closed_form_rad"]),
            "cpu_s": time.process_time() - cpu, "wall_s": time.time() - wall}


def run_cut(kind: str, thickness: float, *, element=0.4, tooth=2.0, lam_par=0.8):
    """The snapped (compatible) or straight cut at x = 6 mm on the azimuthal director."""
    cpu, wall = time.process_time(), time.time()
    bounds = (2.0, -4.0, 10.0, 4.0)
    snapped = snap(np.array([[6.0, -4.5], [6.0, 4.5]]), lam_par=lam_par, tooth=tooth,
                   director="azimuthal", sheet_bounds=bounds, lit_side="right")
    lay = snapped if kind == "snapped" else Layout(
        name="cut", sheet=box(*bounds), lit=box(6.0, -4.0, 10.0, 4.0), material=snapped.material,
        director=parse_director("azimuthal"), compatible=False)
    sc = layout_scene(lay, thickness=thickness, element_size=element)
    pv = run_preview(sc, max_iter=400)
    out = {"kind": kind, "t_mm": thickness, "success": pv.result.success, "nit": pv.result.nit,
           "vertices": sc.mesh.n_vertices, "stretch": pv.stretch_energy, "junction_err_deg": math.nan}
    if kind == "snapped":
        tips = np.array([[t.x_mm, t.y_mm] for t in lay.tips])
        gap = np.hypot(*(tips[:, None] - tips[None]).transpose(2, 0, 1))
        np.fill_diagonal(gap, np.inf)
        d, _ = angle_defects(pv.result.x, sc.mesh.faces)
        measured = np.array([total_curvature_near(pv.result.x, sc.mesh, p, 0.4 * gap.min(), d)
                             for p in tips])
        predicted = np.array([t.angle_rad for t in lay.tips])
        out["junction_err_deg"] = float(np.degrees(np.abs(measured - predicted)).max())
        out["junctions"] = len(tips)
        out["deviation_mm"] = lay.predictions["max_deviation_mm"]
    out["cpu_s"], out["wall_s"] = time.process_time() - cpu, time.time() - wall
    return out


def run_junctions(thickness: float, *, element=0.25, arms=2, radius=5.0, lam_par=0.8):
    """Gauss-Bonnet in a disk about each spiral junction (kink, tip; 0.4 x their spacing)
    against the prediction there: the junction's deficit plus the edges' share inside
    the disk (:func:`maskgen.director.curvature.curvature_within`)."""
    from maskgen.director.curvature import curvature_within

    cpu, wall = time.process_time(), time.time()
    lay = spiral(lam_par=lam_par, arms=arms, radius=radius)
    sc = layout_scene(lay, thickness=thickness, element_size=element)
    pv = run_preview(sc, max_iter=400)
    d, _ = angle_defects(pv.result.x, sc.mesh.faces)
    kink, tip = lay.tips[0], lay.tips[1]
    rho = 0.4 * math.hypot(kink.x_mm - tip.x_mm, kink.y_mm - tip.y_mm)
    rows = []
    for t in lay.tips:
        at = (t.x_mm, t.y_mm)
        rows.append((math.degrees(t.angle_rad), math.degrees(curvature_within(lay, at, rho)),
                     math.degrees(total_curvature_near(pv.result.x, sc.mesh, at, rho, d))))
    return {"t_mm": thickness, "element_mm": element, "success": pv.result.success,
            "nit": pv.result.nit, "vertices": sc.mesh.n_vertices, "rho_mm": rho, "rows": rows,
            "cpu_s": time.process_time() - cpu, "wall_s": time.time() - wall}


def run_template(quality: str, thickness: float | None = None, start=None):
    """templates/spiral.toml relaxed as ``maskgen relax`` does (``thickness`` None: its
    default 0.02 L), its junction disks from :func:`maskgen.scenes.measure`; ``start``
    (positions on the same mesh) replaces the scene's start."""
    import dataclasses

    from maskgen.api import build_pattern
    from maskgen.scenes import build_scene, measure, relax_settings, run_preview
    from maskgen.template_values import load_template
    from maskgen.templates import resolve_template

    cpu, wall = time.process_time(), time.time()
    pattern, values, _ = load_template(resolve_template("templates/spiral.toml"))
    source = build_pattern(pattern, **values)
    settings = relax_settings(source, quality=quality, thickness=thickness)
    sc = build_scene(source, settings)
    if start is not None:
        sc = dataclasses.replace(sc, start=start)
    pv = run_preview(sc, tol=settings.tolerance, max_iter=400)
    m = measure(pv)
    return {"quality": quality, "t_mm": sc.thickness_mm, "vertices": sc.mesh.n_vertices,
            "nit": pv.result.nit, "energy": pv.stretch_energy + pv.bend_energy,
            "rho_mm": m["tip_radius_mm"], "outer_mm": m["junction_disk_outer_mm"],
            "rows": [(t["point_deficit_deg"], t["predicted_deg"], t["measured_deg"]) for t in m["tips"]],
            "x": pv.x, "cpu_s": time.process_time() - cpu, "wall_s": time.time() - wall}


def main() -> None:
    if "--template" in sys.argv:
        print("quality  t_mm  start  vertices  nit  energy  rho-outer mm  junction: point / "
              "predicted in disk / measured (deg), kink and tip of arm 1  cpu s  wall s")
        for q in ("draft", "normal"):
            r = run_template(q)
            rows = "; ".join(f"{a:.1f} / {b:.2f} / {c:.2f}" for a, b, c in r["rows"][:2])
            print(f"{q:7s}  {r['t_mm']:.2f}  scene  {r['vertices']:8d}  {r['nit']:3d}  {r['energy']:.4g}  "
                  f"{r['rho_mm']:.3f}-{r['outer_mm']:.3f}  {rows}  {r['cpu_s']:.1f}  {r['wall_s']:.1f}",
                  flush=True)
        thin = run_template("draft", thickness=0.05)
        for r, label in ((thin, "scene"), (run_template("draft", 0.2, start=thin["x"]), "t=0.05")):
            rows = "; ".join(f"{a:.1f} / {b:.2f} / {c:.2f}" for a, b, c in r["rows"][:2])
            print(f"draft    {r['t_mm']:.2f}  {label}  {r['vertices']:8d}  {r['nit']:3d}  {r['energy']:.4g}  "
                  f"{r['rho_mm']:.3f}-{r['outer_mm']:.3f}  {rows}  {r['cpu_s']:.1f}  {r['wall_s']:.1f}",
                  flush=True)
        return
    if "--junctions" in sys.argv:
        print("t_mm  element  vertices  rho_mm  junction: point deficit / predicted in disk / measured (deg)  cpu s  wall s")
        for t in (0.05, 0.025):
            r = run_junctions(t)
            rows = "; ".join(f"{a:.2f} / {b:.2f} / {c:.2f}" for a, b, c in r["rows"])
            print(f"{r['t_mm']:.3f}  {r['element_mm']:.2f}  {r['vertices']:8d}  {r['rho_mm']:.3f}  {rows}  "
                  f"{r['cpu_s']:.1f}  {r['wall_s']:.1f}", flush=True)
        return
    print("edges   t_mm  ok  nit  vertices  stretch     GB(centre) deg  predicted deg  cpu s  wall s")
    for edges in ("spiral", "radial"):
        for t in (0.1, 0.05):
            r = run(edges, t)
            print(f"{r['edges']:7s} {r['t_mm']:.2f}  {str(r['success'])[0]}  {r['nit']:4d}  {r['vertices']:8d}  "
                  f"{r['stretch']:.4e}  {r['gb_deg']:14.2f}  {r['pred_deg']:13.2f}  {r['cpu_s']:5.1f}  "
                  f"{r['wall_s']:6.1f}", flush=True)
    print("\ncut      t_mm  ok  nit  vertices  stretch     max |GB - pred| at junctions deg  cpu s  wall s")
    for kind in ("snapped", "straight"):
        for t in (0.08, 0.04):
            r = run_cut(kind, t)
            print(f"{r['kind']:8s} {r['t_mm']:.2f}  {str(r['success'])[0]}  {r['nit']:4d}  {r['vertices']:8d}  "
                  f"{r['stretch']:.4e}  {r['junction_err_deg']:32.2f}  {r['cpu_s']:5.1f}  {r['wall_s']:6.1f}",
                  flush=True)


if __name__ == "__main__":
    sys.exit(main())
