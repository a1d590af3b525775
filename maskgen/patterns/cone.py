"""Cone, anti-cone and tessellated cone arrays (docs/physics.md §3.1, §3.4).

One cell of half-widths (hx, hy) centred at c is cut by four rays from c at
+-theta and pi +- theta to the director (x).  ``gamma = tan(theta)``::

        gamma*hx >= hy  (rays leave through top/bottom)     gamma*hx < hy (through the sides)
        +-----\\-----/-----+                                  +-----------------+
        |      \\ lit/     |                                  |       lit       |
        | dark  \\  /  dark |                                  |-.             .-|
        |        c        |                                  |   '-.  c  .-'   |
        |       /  \\       |                                  |  dark  ' dark   |
        +------/----\\------+                                  ...

Cone: the two wedges containing the y axis are lit (they close up: deficit Omega).
Anti-cone: the two containing the x axis are lit (they open up: surplus Omega).
In an array the rays of neighbouring cells meet on the shared border, so the
+-theta lines run on across cells with a kink there (an anti-cone tip of Omega/2).
Shared border points are computed once from the cell grid so neighbouring cells use
bit-identical vertices.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box
from shapely.ops import unary_union

from maskgen import resources
from maskgen.errors import PatternError
from maskgen.isometry import pyramid_shape, saddle_shape
from maskgen.layout import Layout, as_multipolygon, find_tips
from maskgen.material import Material
from maskgen.params import Param
from maskgen.patterns._checks import positive_count, positive_length
from maskgen.patterns.registry import Pattern, material_params, register, sheet_params


def _sheet_dims(size: float, width: float | None, height: float | None) -> tuple[float, float]:
    width = positive_length("size" if width is None else "width", size if width is None else width)
    height = positive_length("size" if height is None else "height", size if height is None else height)
    return width, height


def _material(lam_par: float, nu: float) -> Material:
    material = Material(lam_par, nu)
    if math.isinf(material.gamma) or material.gamma > 1e9:  # wedges 1e-9 of a cell wide
        raise PatternError(
            f"nu={nu!r} gives theta=90 deg: cone wedges have zero width; "
            "cone patterns need nu > 0"
        )
    if material.gamma == 0.0:
        raise PatternError(f"lambda_par={lam_par!r} gives theta=0: cone wedges have zero width")
    return material


def _cell_polygons(xs: np.ndarray, ys: np.ndarray, gamma: float, polarity: str) -> list[Polygon]:
    """Lit polygons of every cell of the grid with borders ``xs`` (nx+1,), ``ys`` (ny+1,)."""
    hx = (xs[1] - xs[0]) / 2
    hy = (ys[1] - ys[0]) / 2
    cxs = (xs[:-1] + xs[1:]) / 2
    cys = (ys[:-1] + ys[1:]) / 2
    through_top = gamma * hx >= hy
    dx = hy / gamma          # ray offset on a horizontal border (through_top)
    dy = gamma * hx          # ray offset on a vertical border (otherwise)
    polys = []
    for i, cx in enumerate(cxs):
        x0, x1 = xs[i], xs[i + 1]
        for j, cy in enumerate(cys):
            y0, y1 = ys[j], ys[j + 1]
            c = (cx, cy)
            if through_top:
                tr, tl, br, bl = (cx + dx, y1), (cx - dx, y1), (cx + dx, y0), (cx - dx, y0)
                vertical = [[c, tr, tl], [c, bl, br]]
                horizontal = [[c, br, (x1, y0), (x1, y1), tr], [c, tl, (x0, y1), (x0, y0), bl]]
            else:
                rt, rb, lt, lb = (x1, cy + dy), (x1, cy - dy), (x0, cy + dy), (x0, cy - dy)
                vertical = [[c, rt, (x1, y1), (x0, y1), lt], [c, lb, (x0, y0), (x1, y0), rb]]
                horizontal = [[c, rb, rt], [c, lt, lb]]
            for ring in vertical if polarity == "cone" else horizontal:
                ring = [p for k, p in enumerate(ring) if k == 0 or p != ring[k - 1]]
                if len(ring) < 3:  # a wedge that rounding collapsed to a line
                    continue
                poly = Polygon(ring)
                if poly.area > 0:
                    polys.append(poly)
    return polys


def union_cells(polys: list[Polygon]) -> MultiPolygon:
    """Union of cell polygons that tile without overlap and share exact edges.

    GEOS's coverage union only drops the shared edges (a 200 x 200 array: 2 s against
    17 s for the general union); if the result is not valid the general union is taken.
    """
    lit = as_multipolygon(shapely.coverage_union_all(polys)) if polys else MultiPolygon()
    return lit if lit.is_valid else as_multipolygon(unary_union(polys))


def _grid(width: float, height: float, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    xs = -width / 2 + width * np.arange(nx + 1) / nx
    ys = -height / 2 + height * np.arange(ny + 1) / ny
    xs[-1], ys[-1] = width / 2, height / 2
    return xs, ys


def _build(name: str, polarity: str, *, lam_par: float, nu: float, width: float,
           height: float, nx: int, ny: int, params: dict) -> Layout:
    material = _material(lam_par, nu)
    xs, ys = _grid(width, height, nx, ny)
    sheet = box(-width / 2, -height / 2, width / 2, height / 2)
    lit = union_cells(_cell_polygons(xs, ys, material.gamma, polarity))
    hx, hy = width / nx / 2, height / ny / 2
    s = material.pyramid_slope
    gamma = material.gamma
    omega = material.cone_deficit_rad
    predictions = {
        "omega_rad": omega,
        "omega_deg": math.degrees(omega),
        "cell_width_mm": 2 * hx,
        "cell_height_mm": 2 * hy,
    }
    if polarity == "cone":
        # isometric pyramid (x, y) -> (lam x, y, -max(s|x|, s|y|/gamma)) per cell
        predictions["pyramid_height_mm"] = s * max(hx, hy / gamma)
        predictions["passive_edge_drop_mm"] = s * hx
        predictions["isometry"] = "pyramid" if nx * ny == 1 else "tessellated pyramids"
    else:
        predictions["saddle_half_height_mm"] = s * min(hx, hy / gamma)
        predictions["isometry"] = "four-facet saddle"
    tips = find_tips(lit, sheet, material)
    return Layout(
        name=name,
        sheet=sheet,
        lit=lit,
        material=material,
        params=params,
        predictions=predictions,
        tips=tips,
    )


def cone(*, lam_par: float = 0.9, nu: float = 0.5, size: float = 20.0,
         width: float | None = None, height: float | None = None) -> Layout:
    """Four-wedge cone: wedges containing the y axis lit (a deficit Omega).

    Parameters
    ----------
    lam_par, nu : float
        Material the rays are snapped for (see :class:`Material`).
    size : float
        Side of a square sheet, mm; ``width``/``height`` (mm) override it for a
        rectangle.

    Examples
    --------
    >>> lay = cone(lam_par=0.8, size=20)
    >>> round(lay.predictions["omega_deg"], 3)
    35.994
    """
    width, height = _sheet_dims(size, width, height)
    params = {"lambda_par": lam_par, "nu": nu, "width_mm": width, "height_mm": height}
    return _build("cone", "cone", lam_par=lam_par, nu=nu, width=width, height=height,
                  nx=1, ny=1, params=params)


def anticone(*, lam_par: float = 0.9, nu: float = 0.5, size: float = 20.0,
             width: float | None = None, height: float | None = None) -> Layout:
    """Anti-cone: the dual of :func:`cone`, wedges containing the x axis lit (surplus Omega)."""
    width, height = _sheet_dims(size, width, height)
    params = {"lambda_par": lam_par, "nu": nu, "width_mm": width, "height_mm": height}
    return _build("anticone", "anticone", lam_par=lam_par, nu=nu, width=width,
                  height=height, nx=1, ny=1, params=params)


def array(*, lam_par: float = 0.9, nu: float = 0.5, size: float = 40.0,
          width: float | None = None, height: float | None = None,
          nx: int = 2, ny: int = 2) -> Layout:
    """``nx`` x ``ny`` tessellation of cone cells over the sheet (docs/physics.md §3.4).

    Cone tips (deficit Omega) sit at cell centres, anti-cone tips (surplus Omega/2)
    where the +-theta lines kink on interior cell borders.  ``size``/``width``/
    ``height`` are the whole sheet, mm; each cell is ``width/nx`` x ``height/ny``.
    """
    width, height = _sheet_dims(size, width, height)
    nx = positive_count("nx", nx, upper=200)
    ny = positive_count("ny", ny, upper=200)
    resources.require(f"an array of {nx} x {ny} cells", nx * ny * resources.LAYOUT_BYTES_PER_CELL,
                      "use fewer --nx/--ny cells")
    params = {"lambda_par": lam_par, "nu": nu, "width_mm": width, "height_mm": height,
              "nx": nx, "ny": ny}
    return _build("array", "cone", lam_par=lam_par, nu=nu, width=width, height=height,
                  nx=nx, ny=ny, params=params)


def expected_array_tips(layout: Layout) -> list[tuple[float, float, float]]:
    """Closed-form tip list of a cone array: (x_mm, y_mm, deficit_rad).

    Cone tips of Omega at cell centres; surplus Omega/2 at each ray end on an interior
    cell border (a border point shared by four cells -- the diagonal case -- carries
    Omega).  Used to test :func:`maskgen.layout.find_tips`.
    """
    p = layout.params
    nx, ny = p.get("nx", 1), p.get("ny", 1)
    xs, ys = _grid(p["width_mm"], p["height_mm"], nx, ny)
    gamma = layout.material.gamma
    omega = layout.material.cone_deficit_rad
    hx, hy = (xs[1] - xs[0]) / 2, (ys[1] - ys[0]) / 2
    cxs, cys = (xs[:-1] + xs[1:]) / 2, (ys[:-1] + ys[1:]) / 2
    tips: dict[tuple[float, float], float] = {}
    for cx in cxs:
        for cy in cys:
            tips[(cx, cy)] = omega
    kinks: dict[tuple[float, float], float] = {}
    if gamma * hx >= hy:
        for cx in cxs:
            for y in ys[1:-1]:
                for x in (cx - hy / gamma, cx + hy / gamma):
                    if xs[0] < x < xs[-1]:
                        kinks[(x, y)] = kinks.get((x, y), 0.0) - omega / 2
    else:
        for cy in cys:
            for x in xs[1:-1]:
                for y in (cy - gamma * hx, cy + gamma * hx):
                    if ys[0] < y < ys[-1]:
                        kinks[(x, y)] = kinks.get((x, y), 0.0) - omega / 2
    # a corner reached from four cells was counted by two cells on the same border
    tips.update(kinks)
    return sorted(((x, y, a) for (x, y), a in tips.items()), key=lambda t: (t[1], t[0]))


def _cell_length(layout: Layout) -> float:
    """Half the smaller side of one cell, mm: the scale a cone tip's shape lives on."""
    p = layout.params
    return 0.5 * min(p["width_mm"] / p.get("nx", 1), p["height_mm"] / p.get("ny", 1))


_COUNT = dict(kind=int, low=1, high=200)
register(Pattern(
    "cone", cone, (*material_params(), *sheet_params(20.0)),
    summary="Cone: four rays at +-theta from the centre; the wedges containing the y axis "
            "are lit and close up into a cone tip (angular deficit Omega).",
    example="maskgen cone --lambda 0.9 --size 20 --out output/cone.svg --out output/cone.png",
    isometry=pyramid_shape, seed_name="pyramid", smooth_start=True, scene_length=_cell_length,
    apex=True, sample={"lambda_par": 0.8, "size": 10.0}))
register(Pattern(
    "anticone", anticone, (*material_params(), *sheet_params(20.0)),
    summary="Anti-cone: the dual of the cone; the wedges containing the x axis are lit and "
            "open up into a saddle-like tip (angular surplus Omega).",
    example="maskgen anticone --lambda 0.8 --size 20 --out output/anticone.dxf",
    isometry=saddle_shape, seed_name="saddle", smooth_start=True, scene_length=_cell_length,
    sample={"lambda_par": 0.8, "size": 10.0}))
register(Pattern(
    "array", array, (*material_params(), *sheet_params(40.0),
                     Param("nx", default=2, help="Cells along x.", **_COUNT),
                     Param("ny", default=2, help="Cells along y.", **_COUNT)),
    summary="Array: nx x ny cone cells tiling the sheet; the +-theta lines run on across "
            "cells, giving cone tips at cell centres and anti-cone tips where the lines kink.",
    example="maskgen array --lambda 0.8 --size 40 --nx 3 --ny 2 --out output/array.svg",
    isometry=pyramid_shape, seed_name="pyramid", scene_length=_cell_length,
    sample={"lambda_par": 0.8, "size": 20.0, "nx": 2, "ny": 1}))
