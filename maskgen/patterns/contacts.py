"""Point contacts of cone cells split apart, every interface kept at +-theta.

In a cone, anti-cone or array cell the four wedges meet at the cell centre, so two
wedges of each colour touch at a single point: zero width and zero space for a mask
shop.  Here the two wedges of the colour whose opening is obtuse (2 theta for the
wedges about the x axis, pi - 2 theta for those about the y axis; one of the two is
always >= 90 deg) are moved apart along their bisector by ``gap/2`` each, and the other
colour fills the neck between them::

    before (gamma >= 1)                 after: wedges about x moved by +-gap/2
        \\   lit   /                          \\    lit    /
         \\       /                            \\         /
    dark  \\     /  dark                  dark  >  neck  <  dark
          /     \\                              /  (lit)  \\
         /  lit  \\                            /   lit     \\

The moved wedges keep their rays' directions, so every interface stays compatible
(docs/physics.md §2): no local cut of a wedge tip can, since the only compatible
directions are the rays' own, and the shift has to run along the rays to where they
end (the sheet edge, or a kink on a cell border, which moves with them -- every cell
of an array moves the same way, so neighbouring cells still meet).  The cone tip of
deficit Omega becomes two tips of Omega/2 a gap apart; their sum is unchanged.
"""
from __future__ import annotations

import dataclasses
import math

from shapely.geometry import Polygon

from maskgen.errors import PatternError
from maskgen.layout import Layout, find_tips
from maskgen.patterns.cone import _grid, union_cells

#: The layouts whose point contacts this module splits (cone cells).
CELL_PATTERNS = {"cone": "cone", "anticone": "anticone", "array": "cone"}


def _cells(xs, ys, gamma: float, polarity: str, gap: float) -> list[Polygon]:
    """Lit polygons of every cell with the obtuse wedges moved ``gap/2`` apart."""
    hx, hy = (xs[1] - xs[0]) / 2, (ys[1] - ys[0]) / 2
    through_top = gamma * hx >= hy
    shift_x = gamma >= 1.0  # the wedges about x open 2 theta >= 90 deg
    s = gap / 2
    limit = (hx - hy / gamma if through_top else hx) if shift_x else (
        hy if through_top else hy - gamma * hx)
    if not s < limit:
        raise PatternError(f"min_feature={1e3 * gap:g} um is too large for these cells: the "
                           f"moved wedges must stay inside the cell (min_feature < "
                           f"{2e3 * limit:.4g} um)")
    polys = []
    for i in range(len(xs) - 1):
        x0, x1 = xs[i], xs[i + 1]
        cx = (x0 + x1) / 2
        for j in range(len(ys) - 1):
            y0, y1 = ys[j], ys[j + 1]
            cy = (y0 + y1) / 2
            if shift_x and through_top:
                dx = hy / gamma
                moved = [[(cx + s, cy), (cx + s + dx, y0), (x1, y0), (x1, y1), (cx + s + dx, y1)],
                         [(cx - s, cy), (cx - s - dx, y1), (x0, y1), (x0, y0), (cx - s - dx, y0)]]
                rest = [[(cx + s, cy), (cx + s + dx, y1), (cx - s - dx, y1), (cx - s, cy),
                         (cx - s - dx, y0), (cx + s + dx, y0)]]
            elif shift_x:
                dy = gamma * (hx - s)
                moved = [[(cx + s, cy), (x1, cy - dy), (x1, cy + dy)],
                         [(cx - s, cy), (x0, cy + dy), (x0, cy - dy)]]
                rest = [[(x0, y0), (x1, y0), (x1, cy - dy), (cx + s, cy), (x1, cy + dy), (x1, y1),
                         (x0, y1), (x0, cy + dy), (cx - s, cy), (x0, cy - dy)]]
            elif through_top:
                dx = (hy - s) / gamma
                moved = [[(cx, cy + s), (cx + dx, y1), (cx - dx, y1)],
                         [(cx, cy - s), (cx - dx, y0), (cx + dx, y0)]]
                rest = [[(x0, y0), (cx - dx, y0), (cx, cy - s), (cx + dx, y0), (x1, y0), (x1, y1),
                         (cx + dx, y1), (cx, cy + s), (cx - dx, y1), (x0, y1)]]
            else:
                dy = gamma * hx
                moved = [[(cx, cy + s), (x1, cy + s + dy), (x1, y1), (x0, y1), (x0, cy + s + dy)],
                         [(cx, cy - s), (x0, cy - s - dy), (x0, y0), (x1, y0), (x1, cy - s - dy)]]
                rest = [[(cx, cy - s), (x1, cy - s - dy), (x1, cy + s + dy), (cx, cy + s),
                         (x0, cy + s + dy), (x0, cy - s - dy)]]
            about_x_lit = polarity == "anticone"
            lit = moved if shift_x == about_x_lit else rest
            for ring in lit:
                ring = [p for k, p in enumerate(ring) if k == 0 or p != ring[k - 1]]
                poly = Polygon(ring)
                if poly.area > 0:
                    polys.append(poly)
    return polys


def split_contacts(layout: Layout, gap_mm: float) -> Layout | None:
    """``layout`` rebuilt with every cell's point contact split ``gap_mm`` apart, or None
    for a layout that is not made of cone cells.

    Reads the cell grid from the layout's provenance (``width_mm``, ``height_mm``,
    ``nx``, ``ny``), as :func:`maskgen.patterns.cone.expected_array_tips` does.
    """
    polarity = CELL_PATTERNS.get(layout.name)
    if polarity is None:
        return None
    p = layout.params
    xs, ys = _grid(p["width_mm"], p["height_mm"], p.get("nx", 1), p.get("ny", 1))
    gamma = layout.material.gamma
    if not (math.isfinite(gamma) and gamma > 0):
        return None
    lit = union_cells(_cells(xs, ys, gamma, polarity, gap_mm))
    return dataclasses.replace(layout, lit=lit,
                               tips=find_tips(lit, layout.sheet, layout.material,
                                              director_rad=layout.director_rad))
