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


def _band_pieces(edges: Edges, r0: int, r1: int, width_px: int):
    """Accumulation-buffer contributions of the edges to rows ``r0 <= row < r1``.

    Returns ``(index, to_cell, to_next)``: flat indices ``row * (width_px + 1) + col``
    into the band's buffer and the signed areas each piece adds to its own cell and to
    the cell right of it (see the module docstring).
    """
    rows = r1 - r0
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
    return row * (width_px + 1) + col, dyp * (1 - frac), dyp * frac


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
            index, to_cell, to_next = _band_pieces(edges, r0, r1, width_px)
            acc += np.bincount(index, weights=to_cell, minlength=acc.size)
            acc += np.bincount(index + 1, weights=to_next, minlength=acc.size + 1)[:acc.size]
        yield r0, np.cumsum(acc.reshape(rows, width_px + 1)[:, :width_px], axis=1)


@dataclass(frozen=True)
class Runs:
    """Coverage of a band of rows as runs: constant from a cell to the next one listed.

    ``row (K,) int64`` (0-based in the band), ``col (K,) int64`` and ``cover (K,)
    float64``, sorted by row then column; every row has an entry at column 0, and a
    pixel's coverage is that of the last entry at or left of it in its row.  Only the
    cells edges pass through are listed, so a band costs memory and time in proportion
    to its edge crossings, not its pixels.
    """

    first_row: int
    rows: int
    row: np.ndarray
    col: np.ndarray
    cover: np.ndarray


def _runs(r0: int, rows: int, width_px: int, index: np.ndarray, values: np.ndarray) -> Runs:
    """Sum ``values`` at flat buffer ``index`` (stride ``width_px + 1``) and run along rows."""
    stride = width_px + 1
    starts = np.arange(rows, dtype=np.int64) * stride  # column 0 of every row
    inside = (index % stride) < width_px  # the cell past the last column is not drawn
    keys = np.concatenate([starts, index[inside]])
    values = np.concatenate([np.zeros(rows), values[inside]])
    order = np.argsort(keys, kind="stable")
    keys, values = keys[order], values[order]
    first = np.flatnonzero(np.concatenate([[True], keys[1:] != keys[:-1]]))
    keys, sums = keys[first], np.add.reduceat(values, first)
    total = np.cumsum(sums)
    row = keys // stride
    row_first = np.searchsorted(keys, starts)
    before = total[row_first] - sums[row_first]  # the running sum restarts at each row
    return Runs(r0, rows, row, keys - row * stride, total - before[row])


def coverage_runs(edges: Edges, width_px: int, height_px: int,
                  band_rows: int = BAND_ROWS) -> Iterator[Runs]:
    """:func:`coverage_bands` as sparse :class:`Runs`, band by band (the same sums).

    The running sum along a row changes only in the cells an edge passes through (and
    the cell right of each), so it is taken over those cells alone.
    """
    empty = (np.zeros(0, dtype=np.int64), np.zeros(0))
    for r0 in range(0, height_px, band_rows):
        r1 = min(r0 + band_rows, height_px)
        if len(edges):
            index, to_cell, to_next = _band_pieces(edges, r0, r1, width_px)
            index, values = np.concatenate([index, index + 1]), np.concatenate([to_cell, to_next])
        else:
            index, values = empty
        yield _runs(r0, r1 - r0, width_px, index, values)


def _centre_crossings(edges: Edges, first: np.ndarray, last: np.ndarray, r0: int, r1: int,
                      width_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat buffer index and signed weight of every edge crossing of a row centre."""
    j0 = np.maximum(first, r0)
    j1 = np.minimum(last, r1 - 1)
    count = np.maximum(j1 - j0 + 1, 0)
    e = np.repeat(np.arange(len(count)), count)
    j = j0[e] + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    yc = j + 0.5
    t = (yc - edges.y0[e]) / (edges.y1[e] - edges.y0[e])
    x = edges.x0[e] + t * (edges.x1[e] - edges.x0[e])
    col = np.clip(np.floor(x - 0.5).astype(np.int64) + 1, 0, width_px)
    sign = np.sign(edges.y1[e] - edges.y0[e]) * edges.weight[e]
    return (j - r0) * (width_px + 1) + col, sign


def _centre_rows(edges: Edges) -> tuple[np.ndarray, np.ndarray]:
    lo = np.minimum(edges.y0, edges.y1)
    hi = np.maximum(edges.y0, edges.y1)
    first = np.ceil(lo - 0.5).astype(np.int64)  # rows whose centre c has lo <= c < hi
    return first, np.ceil(hi - 0.5).astype(np.int64) - 1


def centre_runs(edges: Edges, width_px: int, height_px: int,
                band_rows: int = BAND_ROWS) -> Iterator[Runs]:
    """:func:`centre_bands` as sparse :class:`Runs` (``cover`` is the winding number)."""
    first, last = _centre_rows(edges)
    for r0 in range(0, height_px, band_rows):
        r1 = min(r0 + band_rows, height_px)
        index, sign = _centre_crossings(edges, first, last, r0, r1, width_px)
        yield _runs(r0, r1 - r0, width_px, index, sign)


def centre_bands(edges: Edges, width_px: int, height_px: int,
                 band_rows: int = BAND_ROWS) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(first_row, winding (rows, width_px) float64)`` at pixel centres.

    Each edge crossing a row's centre line ``y = row + 1/2`` adds its signed weight to
    every pixel whose centre lies right of the crossing; a running sum along the row
    gives the weighted winding number at each centre.  Half-open rules (a centre on a
    vertical edge goes to the region on its left, rows ``lo <= centre < hi``) keep
    two polygons sharing an edge from both claiming a pixel.
    """
    first, last = _centre_rows(edges)
    for r0 in range(0, height_px, band_rows):
        r1 = min(r0 + band_rows, height_px)
        rows = r1 - r0
        acc = np.zeros(rows * (width_px + 1))
        index, sign = _centre_crossings(edges, first, last, r0, r1, width_px)
        if len(index):
            acc += np.bincount(index, weights=sign, minlength=acc.size)
        yield r0, np.cumsum(acc.reshape(rows, width_px + 1)[:, :width_px], axis=1)
