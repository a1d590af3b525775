"""The on/off layout: the one object patterns produce and renderers, the checker
and (later) the relaxer consume.

Geometry is shapely, in millimetres in the sample plane, y up.  The director is
uniform (a monodomain) at ``director_rad`` to the x axis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from maskgen.errors import GeometryError
from maskgen.material import Material


def as_multipolygon(geom: BaseGeometry) -> MultiPolygon:
    """Polygonal part of ``geom`` as a MultiPolygon (points and lines dropped)."""
    if geom.is_empty:
        return MultiPolygon()
    if isinstance(geom, Polygon):
        return MultiPolygon([geom])
    if isinstance(geom, MultiPolygon):
        return geom
    polys = [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon) and not g.is_empty]
    out = []
    for g in getattr(geom, "geoms", []):
        if isinstance(g, MultiPolygon):
            out.extend(g.geoms)
    return MultiPolygon(polys + out)


@dataclass(frozen=True)
class Tip:
    """A pattern vertex where the activated metric concentrates Gauss curvature.

    ``angle_rad`` is the angular deficit (> 0: a cone, positive K) or, when
    negative, minus the surplus (an anti-cone, negative K), in rad.
    """

    x_mm: float
    y_mm: float
    angle_rad: float

    @property
    def sign(self) -> int:
        return 1 if self.angle_rad > 0 else -1

    @property
    def kind(self) -> str:
        return "deficit" if self.angle_rad > 0 else "surplus"

    def as_dict(self) -> dict:
        return {
            "x_mm": self.x_mm,
            "y_mm": self.y_mm,
            "angle_rad": self.angle_rad,
            "angle_deg": math.degrees(self.angle_rad),
            "sign": self.sign,
            "kind": self.kind,
        }


@dataclass(frozen=True)
class Layout:
    """Lit regions of a sheet with a uniform director.

    Parameters
    ----------
    name : str
        Pattern name (``cone``, ``anticone``, ``array``, ``bistrip``, ``snap``, ...).
    sheet : Polygon
        Reference sheet outline, mm.
    lit : MultiPolygon
        Regions to illuminate, mm; a subset of ``sheet``.
    material : Material
        The ``lambda_par``, ``nu`` the interfaces were snapped for.
    director_rad : float
        Director angle to the x axis, rad (0: along x).
    params : mapping
        The builder's own parameters, for provenance.
    predictions : mapping
        Predicted quantities (Omega, isometry heights, ...), plain numbers.
    tips : tuple of Tip
        Interior pattern vertices carrying curvature.
    compatible : bool
        False for layouts deliberately built with incompatible interfaces (the
        straight bi-strip join), so reports can say so.
    director : maskgen.director.DirectorField, optional
        A patterned director (azimuthal, spiral, a printed grid; docs/director.md);
        ``None``: the uniform ``director_rad``.
    """

    name: str
    sheet: Polygon
    lit: MultiPolygon
    material: Material
    director_rad: float = 0.0
    params: Mapping[str, Any] = field(default_factory=dict)
    predictions: Mapping[str, Any] = field(default_factory=dict)
    tips: tuple[Tip, ...] = ()
    compatible: bool = True
    notes: tuple[str, ...] = ()
    director: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.sheet, Polygon) or self.sheet.is_empty:
            raise GeometryError("sheet must be a non-empty polygon")
        if not self.sheet.is_valid:
            raise GeometryError(f"sheet polygon is invalid: {shapely.is_valid_reason(self.sheet)}")
        lit = as_multipolygon(self.lit)
        if not lit.is_valid:
            raise GeometryError(f"lit region is invalid: {shapely.is_valid_reason(lit)}")
        outside = lit.difference(self.sheet).area
        if outside > 1e-9 * self.sheet.area:
            raise GeometryError(f"lit region extends {outside:.3g} mm^2 outside the sheet")
        object.__setattr__(self, "lit", lit)

    # -- derived geometry --------------------------------------------------------
    @property
    def dark(self) -> MultiPolygon:
        return as_multipolygon(self.sheet.difference(self.lit))

    @property
    def size_mm(self) -> float:
        x0, y0, x1, y1 = self.sheet.bounds
        return max(x1 - x0, y1 - y0)

    @property
    def tolerance_mm(self) -> float:
        """Geometric tolerance for 'on the sheet edge' tests: 1e-9 of the sheet size."""
        return 1e-9 * self.size_mm

    def interfaces(self) -> np.ndarray:
        """Lit/dark interface segments: lit boundary edges not on the sheet edge.

        Returns ``(N, 2, 2) float64``: segment k runs from ``[k, 0]`` to ``[k, 1]`` (mm).
        """
        return interface_segments(self.lit, self.sheet, self.tolerance_mm)

    def metadata(self) -> dict:
        """Provenance: what a lab needs to reproduce this layout."""
        return {
            "pattern": self.name,
            "params": dict(self.params),
            "material": self.material.describe(),
            "director_deg": math.degrees(self.director_rad),
            "compatible_by_design": self.compatible,
            "notes": list(self.notes),
            **({"director": self.director.describe()} if self.director is not None else {}),
        }


def ring_segments(geom: BaseGeometry) -> np.ndarray:
    """All edges of every ring of a (multi)polygon, ``(N, 2, 2) float64`` (mm)."""
    parts = shapely.get_parts(as_multipolygon(geom))
    # every polygon's exterior then its holes, in order, without a loop over polygons
    xy, ring = shapely.get_coordinates(shapely.get_rings(parts), return_index=True)
    if len(xy) < 2:
        return np.zeros((0, 2, 2))
    same_ring = ring[:-1] == ring[1:]
    segs = np.stack([xy[:-1][same_ring], xy[1:][same_ring]], axis=1)
    keep = np.any(segs[:, 0] != segs[:, 1], axis=1)  # drop repeated points
    return segs[keep]


def interface_segments(lit: BaseGeometry, sheet: Polygon, tol: float) -> np.ndarray:
    """Edges of ``lit`` whose two ends and midpoint do not all lie on the sheet edge."""
    segs = ring_segments(lit)
    if len(segs) == 0:
        return segs
    edge = sheet.boundary
    probes = np.concatenate([segs[:, 0], segs[:, 1], segs.mean(axis=1)])
    d = shapely.distance(shapely.points(probes), edge).reshape(3, -1)
    on_edge = np.all(d <= tol, axis=0)
    return segs[~on_edge]


def find_tips(lit: BaseGeometry, sheet: Polygon, material: Material,
              director_rad: float = 0.0, min_angle_rad: float = 1e-9) -> tuple[Tip, ...]:
    """Interior interface vertices with a non-zero angular deficit.

    For each vertex, the lit sectors between its incident interface edges are mapped
    through the activated metric ``diag(lam_par, lam_perp)`` (director frame); the
    deficit is minus the total change of their angles (docs/physics.md §3.2).  This is
    geometry, independent of the closed-form Omega it is tested against.
    """
    size = max(sheet.bounds[2] - sheet.bounds[0], sheet.bounds[3] - sheet.bounds[1])
    tol = 1e-9 * size
    # rings oriented (exteriors counter-clockwise, holes clockwise): lit lies left of
    # every directed interface segment, which says which sectors are lit
    segs = interface_segments(shapely.orient_polygons(lit), sheet, tol)
    if len(segs) == 0:
        return ()
    ends = segs.reshape(-1, 2)
    # group coincident vertices (same float values) -- library patterns share them exactly
    key = np.round(ends / (tol * 10)).astype(np.int64)
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    interior = shapely.distance(shapely.points(ends), sheet.boundary) > tol
    c, s = math.cos(director_rad), math.sin(director_rad)
    rot = np.array([[c, s], [-s, c]])
    # every vertex at once: its incident edges' directions sorted by angle and the
    # sectors between neighbours; a sector is lit when the edge it starts from leaves
    # the vertex (lit on its left) and the edge it ends at arrives (lit on its right)
    first = np.full(len(uniq), len(ends))
    np.minimum.at(first, inverse, np.arange(len(ends)))  # the vertex's first end: its point
    keep = interior[first][inverse]
    end = np.flatnonzero(keep)
    if len(end) == 0:
        return ()
    vertex = inverse[end]
    dirs = ends[end ^ 1] - ends[first[vertex]]  # the other end of each incident segment
    ang = np.mod(np.arctan2(dirs[:, 1], dirs[:, 0]), 2 * np.pi)
    order = np.lexsort((ang, vertex))
    vertex, ang, leaves = vertex[order], ang[order], end[order] % 2 == 0
    new_vertex = np.concatenate([[True], vertex[1:] != vertex[:-1]])
    distinct = new_vertex | np.concatenate([[True], np.diff(ang) > 1e-12])
    merged = np.zeros(len(uniq), dtype=bool)  # two edges in one direction: sides unclear
    merged[vertex[~distinct]] = True
    vertex, ang, new_vertex = vertex[distinct], ang[distinct], new_vertex[distinct]
    leaves = leaves[distinct]
    start = np.flatnonzero(new_vertex)
    count = np.diff(np.append(start, len(ang)))
    group_start = np.repeat(start, count)
    following = np.arange(len(ang)) + 1
    wrap = np.append(start[1:], len(ang))  # one past each vertex's last sector
    following[wrap - 1] = start  # the last sector closes on the first direction
    nxt = ang[following]
    is_lit = leaves & ~leaves[following]
    unclear = merged[vertex] | (leaves == leaves[following])
    if unclear.any():  # probe inside those sectors instead
        span = np.mod(nxt - ang, 2 * np.pi)
        span[span == 0] = 2 * np.pi
        mid = (ang + span / 2)[unclear]
        probe = ends[first[vertex[unclear]]] + 1e-6 * size * np.column_stack(
            [np.cos(mid), np.sin(mid)])
        shapely.prepare(lit)
        is_lit[unclear] = shapely.contains_xy(lit, probe[:, 0], probe[:, 1])
    is_lit &= count[np.searchsorted(start, group_start)] >= 2
    u1 = np.column_stack([np.cos(ang), np.sin(ang)])[is_lit] @ rot.T
    u2 = np.column_stack([np.cos(nxt), np.sin(nxt)])[is_lit] @ rot.T
    change = material.sector_angle_change(u1, u2)
    # a lit sector of exactly 2 pi never occurs at an interface vertex
    deficit = -np.bincount(np.searchsorted(start, group_start[is_lit]), weights=change,
                           minlength=len(start))
    at = ends[first[vertex[start]]]
    found = (np.abs(deficit) > min_angle_rad) & (count >= 2)
    tips = [Tip(float(x), float(y), float(d)) for (x, y), d in zip(at[found], deficit[found])]
    tips.sort(key=lambda t: (t.y_mm, t.x_mm))
    return tuple(tips)
