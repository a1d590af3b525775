"""Size function and the graded interior point cloud of the mesher.

The target edge length grows linearly (slope ``grading``) away from refinement
features and is capped by ``size``::

    h(x) = min(size,
               min_k [s_k + grading * max(|x - p_k| - r_k, 0)],   points p_k (tips,
                                                                  small features)
               l_size + grading * d_lines(x))                     interfaces

so it is ``grading``-Lipschitz: neighbouring elements differ in size by at most a
factor ``1 + grading``.  The minimum over points is taken over the 8 nearest points
(exact when the sizes are equal; the nearest points dominate otherwise), and the line
distance is to samples every ``l_size / 2`` (error < ``l_size / 4``) -- h only has
to be right to a few tens of per cent.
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
        for name in ("point_size", "point_radius"):
            object.__setattr__(self, name, np.broadcast_to(getattr(self, name), shape).astype(float))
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
            d, i = self._point_tree.query(xy, k=k, distance_upper_bound=reach)
            d, i = d.reshape(len(xy), k), i.reshape(len(xy), k)
            found = np.isfinite(d)
            i = np.where(found, i, 0)
            grown = self.point_size[i] + self.grading * np.maximum(d - self.point_radius[i], 0)
            h = np.minimum(h, np.where(found, grown, np.inf).min(axis=1))
        if self._line_tree is not None:
            reach = (self.size - self.line_size) / self.grading
            d, _ = self._line_tree.query(xy, distance_upper_bound=reach)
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


#: Lattice sites per block side: the unit of the search for where a band is needed.
_BLOCK = 16


def _candidate_blocks(bounds, bx: float, by: float, parents: np.ndarray | None) -> np.ndarray:
    """Block indices ``(B, 2) int64`` of a grid of ``bx`` x ``by`` mm blocks.

    All blocks of the bounding box when ``parents`` is None, else those overlapping one
    of the ``parents (P, 4)`` rectangles ``(x_lo, y_lo, x_hi, y_hi)`` mm.
    """
    x0, y0, x1, y1 = bounds
    if parents is None:
        bi, bj = np.meshgrid(np.arange(int(math.ceil((x1 - x0) / bx)) + 1),
                             np.arange(int(math.ceil((y1 - y0) / by)) + 1), indexing="ij")
        return np.column_stack([bi.ravel(), bj.ravel()])
    i0 = np.floor((parents[:, 0] - x0) / bx).astype(np.int64)
    i1 = np.floor((parents[:, 2] - x0) / bx).astype(np.int64)
    j0 = np.floor((parents[:, 1] - y0) / by).astype(np.int64)
    j1 = np.floor((parents[:, 3] - y0) / by).astype(np.int64)
    ni, nj = i1 - i0 + 1, j1 - j0 + 1
    count = ni * nj
    owner = np.repeat(np.arange(len(parents)), count)
    local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    blocks = np.column_stack([i0[owner] + local % ni[owner], j0[owner] + local // ni[owner]])
    return np.unique(np.maximum(blocks, 0), axis=0)


def interior_points(sheet: Polygon, size_of: SizeFunction, fixed: np.ndarray,
                    seed: int, ratio: float = 1.2) -> np.ndarray:
    """Graded interior points: patches of hexagonal lattices, one per size band.

    Size band k holds the points where ``h`` lies in ``[size r^-(k+1), size r^-k)``
    (``r = ratio``), on a lattice of the band's geometric-mean spacing; the far field
    (``h = size``) uses spacing ``size`` exactly.  Each lattice is global (anchored at
    the bounding box corner) and generated only in blocks of 16 x 16 sites where the
    band can occur (h is grading-Lipschitz); a finer band is searched only inside the
    blocks where the coarser one found h could be smaller, so refining a spot costs
    ~log(size / h) bands, not the whole sheet at the finest spacing.  Bands are merged
    from the finest, dropping points closer than 0.6 h to points already kept, and
    points closer than 0.75 h to a ``fixed`` (boundary or constraint) vertex.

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
    x0, y0 = bounds[0], bounds[1]
    h_min = size_of.minimum
    n_bands = max(0, int(math.ceil(math.log(size / h_min) / math.log(ratio) - 1e-9)))
    bands = [(np.inf, size * (1 - 1e-9), size)]             # (upper, lower, spacing) mm
    for k in range(n_bands):
        upper = size * ratio ** -k if k else size * (1 - 1e-9)
        lower = size * ratio ** -(k + 1)
        spacing = math.sqrt(min(upper, size * ratio ** -k) * max(lower, h_min))
        bands.append((upper, 0.0 if k == n_bands - 1 else lower, spacing))
    found = []
    parents = None
    for upper, lower, spacing in bands:  # coarsest first: each band seeds the next search
        dy = spacing * SQRT3_2
        bx, by = _BLOCK * spacing, _BLOCK * dy
        blocks = _candidate_blocks(bounds, bx, by, parents)
        centres = np.column_stack([x0 + (blocks[:, 0] + 0.5) * bx, y0 + (blocks[:, 1] + 0.5) * by])
        reach = grading * 0.5 * math.hypot(bx, by)
        hc = size_of(centres)
        below = hc - reach < upper * ratio   # h may fall into this band or a finer one
        here = (hc - reach < upper) & (hc + reach >= lower)
        lo = np.column_stack([x0 + blocks[below, 0] * bx, y0 + blocks[below, 1] * by])
        parents = np.concatenate([lo, lo + [bx, by]], axis=1)
        b = blocks[here]
        li, lj = np.meshgrid(np.arange(_BLOCK), np.arange(_BLOCK), indexing="ij")
        i = (b[:, :1] * _BLOCK + li.ravel()[None, :]).ravel()
        j = (b[:, 1:] * _BLOCK + lj.ravel()[None, :]).ravel()
        pts = np.column_stack([x0 + (i + 0.5 * (j % 2)) * spacing, y0 + j * dy])
        h = size_of(pts)
        sel = (h < upper) & (h >= lower) & shapely.contains_xy(sheet, pts[:, 0], pts[:, 1])
        found.append((pts[sel], h[sel]))
        if not below.any():
            break
    kept = np.zeros((0, 2))
    kept_h = np.zeros(0)
    for pts, h in reversed(found):  # finest first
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
