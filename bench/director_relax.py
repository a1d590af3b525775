"""Relaxed spiral-sector disks against their predictions (docs/director.md §5).

For the compatible spiral arms and the incompatible radial-sector variant, at two
thicknesses: the stored stretching energy (the compatible design must store far less,
and lose it faster as t halves: the bi-strip test of docs/physics.md §5), and
Gauss-Bonnet about the centre -- the angle defects of the relaxed surface within a
circle of radius rho, averaged over rho in [core, 0.8 R] (a disk with a soft edge) --
against ``2 pi F (1 - lam_par/lam_perp)``.  Also the snapped azimuthal boundary.

    python bench/director_relax.py            # prints a table (CPU and wall seconds)
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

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


def main() -> None:
    print("edges   t_mm  ok  nit  vertices  stretch     GB(centre) deg  predicted deg  cpu s  wall s")
    for edges in ("spiral", "radial"):
        for t in (0.1, 0.05):
            r = run(edges, t)
            print(f"{r['edges']:7s} {r['t_mm']:.2f}  {str(r['success'])[0]}  {r['nit']:4d}  {r['vertices']:8d}  "
                  f"{r['stretch']:.4e}  {r['gb_deg']:14.2f}  {r['pred_deg']:13.2f}  {r['cpu_s']:5.1f}  "
                  f"{r['wall_s']:6.1f}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
