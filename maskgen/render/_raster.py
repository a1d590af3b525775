"""Exact polygon rasterisation by signed edge areas, vectorised, in bands of rows.

Coordinates are pixel units: x right, y down, pixel ``(row, col)`` is the unit square
``[col, col + 1) x [row, row + 1)``.  Each ring edge is cut where it crosses a pixel
row or column line; a piece inside pixel ``(r, c)`` that falls by ``dy`` at mean
abscissa ``xm`` adds the trapezoid ``dy * (c + 1 - xm)`` to that pixel and ``dy`` to
every pixel right of it in the row (the accumulation buffer plus a running sum along
the row, as font rasterisers do).  The sum over a closed ring is its winding number
integrated over each pixel: exact area coverage, to rounding.

The centre-sampling variant counts signed crossings of each row's centre line instead,
which gives the winding number at every pixel centre: an exact 1-bit image.

Memory is bounded by the band: only the pieces and the ``(band_rows, width + 1)``
buffer of one band of rows exist at a time.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np

BAND_ROWS = 256


@dataclass(frozen=True)
class Edges:
    """Directed edges ``(E,) float64`` each, pixel units, with signed weights.

    A weight +1 fills a ring's inside with coverage 1, -1 removes it; ring orientation
    is normalised away, so rings may come in either direction.
    """

    x0: np.ndarray
    y0: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    weight: np.ndarray

    @classmethod
    def from_rings(cls, rings: Sequence[np.ndarray], weights: Sequence[float]) -> "Edges":
        """Edges of closed rings ``(K, 2)`` (pixel units; last point == first)."""
        pairs = [(np.asarray(r, dtype=float), w) for r, w in zip(rings, weights) if len(r) >= 3]
        rings = [r for r, _ in pairs]
        weights = [w for _, w in pairs]
        if not rings:
            empty = np.zeros(0)
            return cls(empty, empty, empty, empty, empty)
        pts = np.concatenate(rings)
        sizes = np.array([len(r) for r in rings])
        ends = np.cumsum(sizes)
        is_edge = np.ones(len(pts) - 1, dtype=bool)
        is_edge[ends[:-1] - 1] = False  # no edge from one ring's last point to the next ring
        ring_of_edge = np.repeat(np.arange(len(rings)), sizes)[:-1][is_edge]
        a, b = pts[:-1][is_edge], pts[1:][is_edge]
        cross = a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]
        area2 = np.bincount(ring_of_edge, weights=cross, minlength=len(rings))
        # in x-right/y-down pixels a ring whose left side runs downward has negative area
        ring_weight = np.asarray(weights, dtype=float) * -np.sign(area2)
        w = ring_weight[ring_of_edge]
        keep = (a[:, 1] != b[:, 1]) & (w != 0)  # horizontal edges add nothing
        return cls(a[keep, 0], a[keep, 1], b[keep, 0], b[keep, 1], w[keep])

    def __len__(self) -> int:
        return len(self.x0)


def _split(xa, ya, xb, yb):
    """Cut segments at every integer x and y they cross.

    Returns the pieces' ends ``xa, ya, xb, yb`` and the index of each piece's segment.
    """
    n = len(xa)
    t_parts, id_parts = [np.zeros(n), np.ones(n)], [np.arange(n), np.arange(n)]
    for a, b in ((xa, xb), (ya, yb)):
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        first = np.floor(lo) + 1
        count = np.maximum(np.ceil(hi) - first, 0).astype(np.int64)
        if count.sum() == 0:
            continue
        seg = np.repeat(np.arange(n), count)
        offset = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (first[seg] + offset - a[seg]) / (b[seg] - a[seg])
        t_parts.append(t)
        id_parts.append(seg)
    t = np.concatenate(t_parts)
    ids = np.concatenate(id_parts)
    order = np.lexsort((t, ids))
    t, ids = t[order], ids[order]
    same = (ids[:-1] == ids[1:]) & (t[1:] > t[:-1])
    t0, t1, s = t[:-1][same], t[1:][same], ids[:-1][same]
    dx, dy = xb[s] - xa[s], yb[s] - ya[s]
    return xa[s] + t0 * dx, ya[s] + t0 * dy, xa[s] + t1 * dx, ya[s] + t1 * dy, s


def _band_edges(edges: Edges, r0: int, r1: int):
    """The parts of the edges with r0 <= y <= r1, as arrays plus weights."""
    lo = np.minimum(edges.y0, edges.y1)
    hi = np.maximum(edges.y0, edges.y1)
    sel = (hi > r0) & (lo < r1)
    x0, y0, x1, y1, w = (v[sel] for v in (edges.x0, edges.y0, edges.x1, edges.y1, edges.weight))
    dy = y1 - y0
    ta, tb = (r0 - y0) / dy, (r1 - y0) / dy
    tlo = np.clip(np.minimum(ta, tb), 0, 1)
    thi = np.clip(np.maximum(ta, tb), 0, 1)
    dx = x1 - x0
    ya = np.clip(y0 + tlo * dy, r0, r1)
    yb = np.clip(y0 + thi * dy, r0, r1)
    return x0 + tlo * dx, ya, x0 + thi * dx, yb, w


def coverage_bands(edges: Edges, width_px: int, height_px: int,
                   band_rows: int = BAND_ROWS) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(first_row, coverage (rows, width_px) float64)`` band by band.

    ``coverage`` is the weighted winding number integrated over each pixel (1 for a
    pixel wholly inside one ring of weight +1); callers clip it to [0, 1].
    """
    for r0 in range(0, height_px, band_rows):
        r1 = min(r0 + band_rows, height_px)
        rows = r1 - r0
        acc = np.zeros(rows * (width_px + 1))
        if len(edges):
            xa, ya, xb, yb, w = _band_edges(edges, r0, r1)
            px0, py0, px1, py1, parent = _split(xa, ya, xb, yb)
            xm, ym = 0.5 * (px0 + px1), 0.5 * (py0 + py1)
            dyp = (py1 - py0) * w[parent]
            row = np.floor(ym).astype(np.int64) - r0
            col = np.floor(xm).astype(np.int64)
            frac = xm - col
            left = col < 0
            col[left], frac[left] = 0, 0.0
            ok = (row >= 0) & (row < rows) & (col < width_px) & (dyp != 0)
            row, col, frac, dyp = row[ok], col[ok], frac[ok], dyp[ok]
            index = row * (width_px + 1) + col
            acc += np.bincount(index, weights=dyp * (1 - frac), minlength=acc.size)
            acc += np.bincount(index + 1, weights=dyp * frac, minlength=acc.size + 1)[:acc.size]
        yield r0, np.cumsum(acc.reshape(rows, width_px + 1)[:, :width_px], axis=1)


def centre_bands(edges: Edges, width_px: int, height_px: int,
                 band_rows: int = BAND_ROWS) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(first_row, winding (rows, width_px) float64)`` at pixel centres.

    Each edge crossing a row's centre line ``y = row + 1/2`` adds its signed weight to
    every pixel whose centre lies right of the crossing; a running sum along the row
    gives the weighted winding number at each centre.  Half-open rules (a centre on a
    vertical edge goes to the region on its left, rows ``lo <= centre < hi``) keep
    two polygons sharing an edge from both claiming a pixel.
    """
    lo = np.minimum(edges.y0, edges.y1)
    hi = np.maximum(edges.y0, edges.y1)
    first = np.ceil(lo - 0.5).astype(np.int64)  # rows whose centre c has lo <= c < hi
    last = np.ceil(hi - 0.5).astype(np.int64) - 1
    for r0 in range(0, height_px, band_rows):
        r1 = min(r0 + band_rows, height_px)
        rows = r1 - r0
        acc = np.zeros(rows * (width_px + 1))
        j0 = np.maximum(first, r0)
        j1 = np.minimum(last, r1 - 1)
        count = np.maximum(j1 - j0 + 1, 0)
        if count.sum():
            e = np.repeat(np.arange(len(count)), count)
            j = j0[e] + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
            yc = j + 0.5
            t = (yc - edges.y0[e]) / (edges.y1[e] - edges.y0[e])
            x = edges.x0[e] + t * (edges.x1[e] - edges.x0[e])
            col = np.clip(np.floor(x - 0.5).astype(np.int64) + 1, 0, width_px)
            sign = np.sign(edges.y1[e] - edges.y0[e]) * edges.weight[e]
            acc += np.bincount((j - r0) * (width_px + 1) + col, weights=sign, minlength=acc.size)
        yield r0, np.cumsum(acc.reshape(rows, width_px + 1)[:, :width_px], axis=1)
