"""Size function and the graded interior point cloud of the mesher.

The target edge length grows linearly (slope ``grading``) away from refinement
features and is capped by ``size``::

    h(x) = min(size, r_size + grading * max(d_points(x) - r_radius, 0),
                     l_size + grading * d_lines(x))

so it is ``grading``-Lipschitz: neighbouring elements differ in size by at most a
factor ``1 + grading``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

SQRT3_2 = math.sqrt(3.0) / 2


@dataclass(frozen=True, eq=False)
class SizeFunction:
    """Target edge length h(x), mm.

    Attributes
    ----------
    size : float
        Far-field target edge length, mm.
    grading : float
        Growth rate of h with distance from a feature (dimensionless, > 0).
    points : (K, 2) float64
        Refinement points (tips, small features), mm.
    point_size, point_radius : (K,) float64
        h at each point, mm, kept constant out to ``point_radius`` mm.
    lines : (M, 2, 2) float64
        Refinement segments (interfaces), mm.
    line_size : float
        h on the segments, mm.
    """

    size: float
    grading: float
    points: np.ndarray
    point_size: np.ndarray
    point_radius: np.ndarray
    lines: np.ndarray
    line_size: float

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, float).reshape(-1, 2)
        shape = (len(pts),)
        object.__setattr__(self, "point_size", np.broadcast_to(self.point_size, shape).astype(float))
        object.__setattr__(self, "point_radius", np.broadcast_to(self.point_radius, shape).astype(float))
        object.__setattr__(self, "_point_tree", cKDTree(pts) if len(pts) else None)
        lines = np.asarray(self.lines, float).reshape(-1, 2, 2)
        tree = None
        if len(lines) and self.line_size < self.size:
            # sample the lines every line_size/2: the distance error is then < line_size/4
            step = self.line_size / 2
            n = np.maximum(1, np.ceil(np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1) / step))
            n = n.astype(np.int64)
            seg = np.repeat(np.arange(len(lines)), n + 1)
            first = np.concatenate([[0], np.cumsum(n + 1)])[:-1]
            t = (np.arange(len(seg)) - first[seg]) / n[seg]
            tree = cKDTree(lines[seg, 0] + t[:, None] * (lines[seg, 1] - lines[seg, 0]))
        object.__setattr__(self, "_line_tree", tree)

    @property
    def minimum(self) -> float:
        """Smallest h anywhere, mm."""
        h = self.size
        if self._point_tree is not None:
            h = min(h, float(self.point_size.min()))
        if self._line_tree is not None:
            h = min(h, self.line_size)
        return h

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """h at ``xy (N, 2)`` mm, ``(N,) float64`` mm."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        h = np.full(len(xy), self.size)
        if self._point_tree is not None:
            # the few nearest points decide (sizes differ, so the nearest alone may not);
            # points farther than `reach` cannot lower h below size
            k = min(8, len(self.point_size))
            reach = float(np.max(self.point_radius + (self.size - self.point_size) / self.grading))
            d, i = self._point_tree.query(xy, k=k, distance_upper_bound=reach, workers=-1)
            d, i = d.reshape(len(xy), k), i.reshape(len(xy), k)
            found = np.isfinite(d)
            i = np.where(found, i, 0)
            grown = self.point_size[i] + self.grading * np.maximum(d - self.point_radius[i], 0)
            h = np.minimum(h, np.where(found, grown, np.inf).min(axis=1))
        if self._line_tree is not None:
            reach = (self.size - self.line_size) / self.grading
            d, _ = self._line_tree.query(xy, distance_upper_bound=reach, workers=-1)
            h = np.minimum(h, self.line_size + self.grading * d)
        return h


def estimate_vertices(sheet: Polygon, size_of: SizeFunction, boundary_length: float,
                      samples: int = 160) -> float:
    """Expected vertex count: ``integral of 2 / (sqrt(3) h^2) dA`` plus the boundary.

    The integral is sampled on a ``samples`` x ``samples`` grid over the sheet's bounding
    box, so spots refined below the grid step are underestimated (they add only
    ~ (2 pi / grading^2) ln(size / point_size) vertices each).
    """
    x0, y0, x1, y1 = sheet.bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, samples), np.linspace(y0, y1, samples))
    inside = shapely.contains_xy(sheet, gx.ravel(), gy.ravel())
    if not inside.any():
        return sheet.area / (SQRT3_2 * size_of.size ** 2)
    xy = np.column_stack([gx.ravel()[inside], gy.ravel()[inside]])
    density = np.mean(1.0 / (SQRT3_2 * size_of(xy) ** 2))
    return float(sheet.area * density + boundary_length / size_of.size)


def _lattice_level(bounds, spacing: float, keep_block) -> np.ndarray:
    """Hexagonal lattice points of ``spacing`` mm in the blocks ``keep_block`` accepts.

    The lattice is global (anchored at the bounding box corner), so blocks never
    duplicate points.  Blocks are 16 x 16 lattice sites.
    """
    x0, y0, x1, y1 = bounds
    dy = spacing * SQRT3_2
    m = 16
    nbx = int(math.ceil((x1 - x0) / (m * spacing))) + 1
    nby = int(math.ceil((y1 - y0) / (m * dy))) + 1
    bi, bj = np.meshgrid(np.arange(nbx), np.arange(nby), indexing="ij")
    bi, bj = bi.ravel(), bj.ravel()
    centres = np.column_stack([x0 + (bi + 0.5) * m * spacing, y0 + (bj + 0.5) * m * dy])
    half_diagonal = 0.5 * m * math.hypot(spacing, dy)
    ok = keep_block(centres, half_diagonal)
    bi, bj = bi[ok], bj[ok]
    li, lj = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    i = (bi[:, None] * m + li.ravel()[None, :]).ravel()
    j = (bj[:, None] * m + lj.ravel()[None, :]).ravel()
    return np.column_stack([x0 + (i + 0.5 * (j % 2)) * spacing, y0 + j * dy])


def interior_points(sheet: Polygon, size_of: SizeFunction, fixed: np.ndarray,
                    seed: int, ratio: float = 1.2) -> np.ndarray:
    """Graded interior points: patches of hexagonal lattices, one per size band.

    Size band k holds the points where ``h`` lies in ``[size r^-(k+1), size r^-k)``
    (``r = ratio``), on a lattice of the band's geometric-mean spacing; the far field
    (``h = size``) uses spacing ``size`` exactly.  Bands are merged from the finest,
    dropping points closer than 0.6 h to points already kept, and points closer than
    0.75 h to a ``fixed`` (boundary or constraint) vertex.

    Parameters
    ----------
    sheet : Polygon
    size_of : SizeFunction
    fixed : (B, 2) float64
        Boundary and constraint vertices, mm.
    seed : int
        Seeds a jitter of 1e-3 h that breaks exact cocircularity of the lattice.

    Returns
    -------
    (N, 2) float64, mm.
    """
    size, grading = size_of.size, size_of.grading
    bounds = sheet.bounds
    h_min = size_of.minimum
    n_bands = max(0, int(math.ceil(math.log(size / h_min) / math.log(ratio) - 1e-9)))
    bands = [(np.inf, size * (1 - 1e-9), size)]             # (upper, lower, spacing) mm
    for k in range(n_bands):
        upper = size * ratio ** -k if k else size * (1 - 1e-9)
        lower = size * ratio ** -(k + 1)
        spacing = math.sqrt(min(upper, size * ratio ** -k) * max(lower, h_min))
        bands.append((upper, 0.0 if k == n_bands - 1 else lower, spacing))
    kept = np.zeros((0, 2))
    kept_h = np.zeros(0)
    for upper, lower, spacing in reversed(bands):  # finest first
        def keep_block(c, r, upper=upper, lower=lower):
            hc = size_of(c)
            return (hc - grading * r < upper) & (hc + grading * r >= lower)

        pts = _lattice_level(bounds, spacing, keep_block)
        if not len(pts):
            continue
        h = size_of(pts)
        sel = (h < upper) & (h >= lower)
        sel &= shapely.contains_xy(sheet, pts[:, 0], pts[:, 1])
        pts, h = pts[sel], h[sel]
        if len(kept) and len(pts):
            d, _ = cKDTree(kept).query(pts)
            pts, h = pts[d >= 0.6 * h], h[d >= 0.6 * h]
        kept = np.concatenate([kept, pts])
        kept_h = np.concatenate([kept_h, h])
    if len(kept) and len(fixed):
        d, _ = cKDTree(fixed).query(kept)
        sel = d >= 0.75 * kept_h
        kept, kept_h = kept[sel], kept_h[sel]
    rng = np.random.default_rng(seed)
    return kept + 1e-3 * kept_h[:, None] * rng.uniform(-1, 1, kept.shape)
