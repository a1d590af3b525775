"""The design report of a ``maskgen frames`` run: each step's design at true scale,
the frames it became (in projector pixels), the dose checks, provenance, warnings.

The 3D view shows the first step whose shape follows without a relaxation: a cone,
anti-cone or array rebuilt from the design's provenance (its exact isometry), or a
grey-scale disk whose requested intensity, read back through the material curve,
gives lambda_par(R) and so its forward shape (docs/physics.md section 4.2).
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np
import shapely

from maskgen.report.design import _display_pixels, _plain, _png
from maskgen.report.html import DesignReport, Figure, Picture, html_bytes
from maskgen.report.shape import ISOMETRY_PATTERNS, ShapeView, isometry_shape

#: Grid of a grey-scale design's picture, pixels along its longer side.
DESIGN_PICTURE_PX = 400


def _path(polygon, height: float, x0: float) -> str:
    parts = []
    for ring in [polygon.exterior, *polygon.interiors]:
        xy = np.asarray(ring.coords)
        parts.append("M" + " L".join(f"{x - x0:.4f},{height - y:.4f}" for x, y in xy) + " Z")
    return " ".join(parts)


def design_picture(design, margin_mm: float = 1.0) -> Picture:
    """An on/off design as an SVG (sheet grey, lit white, mm units), or a grey-scale one
    as a PNG of its intensity (white = its maximum), at the design's own size."""
    x0, y0, x1, y1 = design.sheet.bounds
    x0, y0, x1, y1 = x0 - margin_mm, y0 - margin_mm, x1 + margin_mm, y1 + margin_mm
    w, h = x1 - x0, y1 - y0
    if design.intensity_mw_cm2 is None:
        lit = "".join(f'<path d="{_path(p, y1, x0)}" fill="#fff" fill-rule="evenodd"/>'
                      for p in design.lit.geoms)
        svg = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:g}mm" height="{h:g}mm" '
               f'viewBox="0 0 {w:g} {h:g}"><rect width="{w:g}" height="{h:g}" fill="#fff"/>'
               f'<path d="{_path(design.sheet, y1, x0)}" fill="#333" fill-rule="evenodd"/>{lit}</svg>')
        return Picture(f"{design.name}: lit regions white on the grey sheet, {w:.3g} × {h:.3g} mm",
                       w, h, svg=svg)
    n = DESIGN_PICTURE_PX
    px = max(w, h) / n
    xs = x0 + (np.arange(math.ceil(w / px)) + 0.5) * px
    ys = y1 - (np.arange(math.ceil(h / px)) + 0.5) * px
    grid = np.stack(np.meshgrid(xs, ys), axis=-1)
    inside = shapely.contains_xy(design.sheet, grid[..., 0], grid[..., 1])
    value = np.zeros(inside.shape)
    value[inside] = np.asarray(design.intensity_mw_cm2(grid[inside]), float)
    image = np.clip(np.rint(255 * value / design.intensity_max_mw_cm2), 0, 255).astype(np.uint8)
    return Picture(f"{design.name}: requested intensity, white = {design.intensity_max_mw_cm2:.4g} mW/cm², "
                   f"{w:.3g} × {h:.3g} mm", w, h, png=_png(image))


def frame_picture(step, index: int) -> Picture:
    """The delivered intensity of a step's frame in projector pixels (not sample mm)."""
    delivered = np.asarray(step.frame.delivered_mw_cm2, float)
    top = float(delivered.max()) or 1.0
    image, factor = _display_pixels(np.clip(np.rint(255 * delivered / top), 0, 255).astype(np.uint8))
    h, w = delivered.shape
    return Picture(f"step {index + 1} ({step.name}): delivered intensity over the {w} × {h} mirror "
                   f"grid, white = {top:.4g}" + (f" (shown {factor} × {factor} averaged)" if factor > 1 else ""),
                   image.shape[1] * 0.15, image.shape[0] * 0.15, png=_png(image), true_scale=False)


def layout_from_metadata(metadata: Mapping[str, Any]):
    """The cone, anti-cone or array a design was built from, rebuilt from its provenance
    (``None`` for anything else)."""
    from maskgen import patterns

    name, p = metadata.get("pattern"), metadata.get("params") or {}
    if name not in ISOMETRY_PATTERNS:
        return None
    kw = {"lam_par": p["lambda_par"], "nu": p["nu"], "width": p["width_mm"], "height": p["height_mm"]}
    if name == "array":
        kw.update(nx=p["nx"], ny=p["ny"])
    return getattr(patterns, name)(**kw)


def disk_shape(design, material) -> ShapeView | None:
    """The forward shape of a placed grey-scale disk design: its requested intensity along
    a radius, through the material curve, to lambda_par(R) (``None`` without a material
    curve or the design's radius and nu in its provenance)."""
    from maskgen.disk.forward import forward_shape
    from maskgen.report.shape import revolution_shape

    meta = design.metadata.get("design") if isinstance(design.metadata, Mapping) else None
    if material is None or design.intensity_mw_cm2 is None or not isinstance(meta, Mapping) \
            or "radius_mm" not in meta:
        return None
    radius, hole, nu = float(meta["radius_mm"]), float(meta.get("hole_mm") or 0.0), float(meta.get("nu", 0.5))
    centre = design.sheet.centroid  # a disk or annulus: its centre, however it was placed
    R = np.linspace(hole, radius, 801)
    intensity = design.intensity_mw_cm2(np.column_stack([centre.x + R, np.full_like(R, centre.y)]))
    lam = np.clip(np.asarray(material.lambda_par(intensity), float), 1e-6, 1.0)
    shape = forward_shape((R, lam), radius, nu=nu, hole=hole or None)
    return revolution_shape(shape.R_mm, shape.psi_mm, shape.z_mm,
                            source="forward isometry of the requested intensity through the material curve")


def frames_report(prepared: Sequence, provenance: Mapping[str, Any], doses: Sequence[Mapping],
                  warnings: Sequence[str] = (), material=None) -> DesignReport:
    """Report of a frames run from its prepared steps and their dose checks;
    ``material`` (a MaterialCalibration) gives grey-scale disks their shape."""
    pictures = [design_picture(s.design) for s in prepared]
    pictures += [frame_picture(s, k) for k, s in enumerate(prepared)]
    shape: ShapeView | None = None
    notes = []
    for s in prepared:
        layout = layout_from_metadata(s.design.metadata)
        shape = isometry_shape(layout) if layout is not None else disk_shape(s.design, material)
        if shape is not None:
            notes.append(f"3D view: step {s.name}, rebuilt from its provenance.")
            break
    if shape is None:
        notes.append("No 3D view: no step is a cone, anti-cone, array or a calibrated grey-scale "
                     "disk (use maskgen relax on the design for its shape).")
    figures = []
    for k, (s, dose) in enumerate(zip(prepared, doses)):
        stats = dose.get("delivered_over_design") or {}
        if "median_abs" in stats:
            figures.append(Figure(f"step {k + 1}: |delivered/design - 1|, median", stats["median_abs"],
                                  None, "(limit 0.02)"))
            figures.append(Figure(f"step {k + 1}: |delivered/design - 1|, p95", stats["p95_abs"],
                                  None, "(limit 0.05)"))
        checks = s.frame.checks
        area = checks.get("lit_area") or checks.get("power") or {}
        if "relative_error" in area:
            figures.append(Figure(f"step {k + 1}: {'lit area' if 'lit_area' in checks else 'power'} "
                                  "relative error", area["relative_error"], None, ""))
    warns = list(warnings)
    for k, (s, dose) in enumerate(zip(prepared, doses)):
        warns += [f"step {k + 1}: {w}" for w in s.warnings]
        if not dose.get("passed", True):
            warns.append(f"step {k + 1} ({s.name}): the delivered dose misses the design")
    summary = [f"{len(prepared)} step(s): " + ", ".join(f"{s.name} ({s.design.kind})" for s in prepared)]
    steps = [{"name": s.name, "design": _plain(dict(s.design.metadata)), "dose": _plain(dict(d))}
             for s, d in zip(prepared, doses)]
    return DesignReport(title=f"maskgen frames {provenance.get('sequence') or ''}".strip(), kind="frames",
                        summary=summary, pictures=pictures, shape=shape, figures=figures,
                        warnings=warns, parameters={"steps": steps}, provenance=_plain(provenance),
                        notes=notes)


def frames_html(prepared: Sequence, provenance: Mapping[str, Any], doses: Sequence[Mapping],
                warnings: Sequence[str] = (), material=None) -> bytes:
    return html_bytes(frames_report(prepared, provenance, doses, warnings, material))
