"""Polygon plumbing shared by the writers and readers: hole splitting, ring nesting."""
from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box
from shapely.geometry.base import BaseGeometry

from maskgen.errors import FileFormatError
from maskgen.layout import as_multipolygon


def polygon_rings(geom: BaseGeometry) -> list[tuple[int, bool, np.ndarray]]:
    """Every ring of a (multi)polygon as ``(polygon index, is_exterior, (K, 2) float64)``.

    Rings are closed (first point repeated last), exteriors counter-clockwise and holes
    clockwise in the geometry's own frame.
    """
    out = []
    for k, poly in enumerate(as_multipolygon(geom).geoms):
        poly = shapely.orient_polygons(poly)
        out.append((k, True, np.asarray(poly.exterior.coords, dtype=float)))
        out.extend((k, False, np.asarray(r.coords, dtype=float)) for r in poly.interiors)
    return out


def split_holes(geom: BaseGeometry) -> list[Polygon]:
    """Cut polygons with holes into hole-free pieces whose union is ``geom``.

    A polygon with holes is cut by the vertical line through an interior point of its
    first hole; that line crosses the hole, so neither half keeps it, and the halves
    are cut again until no piece has a hole.  Every ring that had a hole is therefore
    split at least once (what DXF R12 and GDSII shops ask for).
    """
    todo = list(as_multipolygon(geom).geoms)
    done: list[Polygon] = []
    while todo:
        poly = todo.pop()
        if not poly.interiors:
            done.append(poly)
            continue
        cut_x = Polygon(poly.interiors[0]).representative_point().x
        x0, y0, x1, y1 = poly.bounds
        pad = 1.0 + (x1 - x0) + (y1 - y0)
        for half in (box(x0 - pad, y0 - pad, cut_x, y1 + pad), box(cut_x, y0 - pad, x1 + pad, y1 + pad)):
            todo.extend(p for p in as_multipolygon(poly.intersection(half)).geoms if p.area > 0)
    return done


def rings_to_multipolygon(rings: Sequence[np.ndarray], source: str) -> MultiPolygon:
    """Region bounded by closed, mutually non-crossing rings, by nesting parity.

    A ring inside an even number of others bounds material, inside an odd number a
    hole: ``region = (E0 - H1) | (E2 - H3) | ...`` with ``Ed`` the union of the rings at
    depth ``d``.  This reads both maskgen's files and user drawings whose holes are
    just rings drawn inside outlines.

    Parameters
    ----------
    rings : sequence of (K, 2) float64
        Ring vertices, mm; closing point optional.
    source : str
        File name for error messages.
    """
    polys = []
    for ring in rings:
        ring = np.asarray(ring, dtype=float)
        if len(ring) < 3:
            continue
        poly = Polygon(ring)
        if not poly.is_valid:
            poly = shapely.make_valid(poly)
            poly = shapely.union_all([g for g in as_multipolygon(poly).geoms])
        if poly.area > 0:
            polys.extend(as_multipolygon(poly).geoms)
    if not polys:
        return MultiPolygon()
    shells = [Polygon(p.exterior) for p in polys]
    tree = shapely.STRtree(shells)
    inner, outer = tree.query(shells, predicate="within")
    keep = inner != outer
    depth = np.bincount(inner[keep], minlength=len(shells))
    result = None
    for d in range(0, int(depth.max()) + 1, 2):
        material = shapely.union_all([s for s, k in zip(shells, depth) if k == d])
        holes = shapely.union_all([s for s, k in zip(shells, depth) if k == d + 1])
        part = material.difference(holes) if not holes.is_empty else material
        result = part if result is None else result.union(part)
    region = as_multipolygon(result)
    if not region.is_valid:
        raise FileFormatError(f"{source}: rings do not bound a valid region "
                              f"({shapely.is_valid_reason(region)})")
    return region


def union_pieces(pieces: Iterable[Polygon]) -> MultiPolygon:
    """Union of hole-free pieces (as written by :func:`split_holes`) back into polygons."""
    pieces = [p for p in pieces if p.area > 0]
    return as_multipolygon(shapely.union_all(pieces)) if pieces else MultiPolygon()


def single_polygon(region: MultiPolygon, source: str, what: str = "sheet") -> Polygon:
    """The one polygon of ``region`` or a :class:`FileFormatError`."""
    if len(region.geoms) != 1:
        raise FileFormatError(f"{source}: the {what} must be one polygon; found "
                              f"{len(region.geoms)}")
    return region.geoms[0]


def mirror_points(xy: np.ndarray, axis_x_mm: float | None) -> np.ndarray:
    """Reflect ``(N, 2)`` points (mm) about the line ``x = axis_x_mm`` (``None``: as is)."""
    if axis_x_mm is None:
        return xy
    xy = np.asarray(xy, dtype=float)
    return np.column_stack([2 * axis_x_mm - xy[:, 0], xy[:, 1]])


def mirror_x(geom: BaseGeometry, axis_x_mm: float | None) -> BaseGeometry:
    """Reflect ``geom`` about the vertical line ``x = axis_x_mm`` (identity for ``None``)."""
    if axis_x_mm is None:
        return geom
    return shapely.transform(geom, lambda xy: mirror_points(xy, axis_x_mm))
