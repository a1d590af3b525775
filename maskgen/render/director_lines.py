"""The director drawn as a faint line field on previews (never on a mask: it would be
exposed).  Short ticks along the local director on a square grid over the sheet,
none within half a grid step of a defect (docs/director.md §6)."""
from __future__ import annotations

import numpy as np
import shapely

#: Ticks across the sheet's larger side.
TICKS_ACROSS = 24
#: Style of the ticks: a faint blue hairline over the mask picture.
COLOUR, OPACITY = "#1f6fd0", 0.45


def line_field_segments(field, sheet, ticks_across: int = TICKS_ACROSS) -> np.ndarray:
    """``(K, 2, 2) float64`` mm: ticks of 0.6 grid steps along the director at grid points
    inside ``sheet`` (a shapely polygon)."""
    x0, y0, x1, y1 = sheet.bounds
    step = max(x1 - x0, y1 - y0) / ticks_across
    xs = np.arange(x0 + step / 2, x1, step)
    ys = np.arange(y0 + step / 2, y1, step)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    inside = shapely.contains_xy(sheet, pts[:, 0], pts[:, 1])
    pts = pts[inside & (field.distance_to_defect(pts) > 0.5 * step)]
    n = field.vectors(pts) * (0.3 * step)
    return np.stack([pts - n, pts + n], axis=1)


def svg_with_line_field(svg: str, layout, options) -> str:
    """``svg`` (maskgen's SVG of ``layout``) with a faint ``director-field`` group of
    ticks on top, in the page coordinates the SVG writer used."""
    from maskgen.render._frame import Page

    if layout.director is None:
        return svg
    page = Page.around(layout.sheet.bounds, options.margin_mm)
    transform = page.transform(options.mirror)
    segs = line_field_segments(layout.director, layout.sheet)
    width = 0.004 * max(page.width_mm, page.height_mm)
    paths = []
    for a, b in segs:
        (ax, ay), (bx, by) = transform.to_page(np.array([a, b]))
        paths.append(f"M{ax:.4f} {ay:.4f}L{bx:.4f} {by:.4f}")
    group = (f'<g id="director-field" fill="none" stroke="{COLOUR}" stroke-opacity="{OPACITY}" '
             f'stroke-width="{width:.4g}" stroke-linecap="round"><path d="{" ".join(paths)}"/></g>')
    end = svg.rstrip().rfind("</svg>")
    return svg[:end] + group + svg[end:]
