"""Planar straight-line graph (PSLG) of a sheet: outline, holes and constraint lines.

Every line the mesh must follow is gathered as segments, clipped to the sheet and
*noded*: crossings and T-junctions become shared vertices, so two regions meeting along
a line see the very same vertices.  Each PSLG edge is then resampled by the size
function; the division points of one edge are computed once, so neighbouring regions
share them bit for bit.
"""
from __future__ import annotations

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from shapely.geometry import LineString, MultiLineString, Polygon
from shapely.geometry.base import BaseGeometry

from maskgen.errors import GeometryError
from maskgen.layout import as_multipolygon, interface_segments, ring_segments


def _line_segments(geom: BaseGeometry) -> np.ndarray:
    """Consecutive vertex pairs of every line part of ``geom``, ``(M, 2, 2) float64``."""
    parts = shapely.get_parts(geom)
    out = []
    for part in parts:
        if isinstance(part, (LineString,)) and not part.is_empty:
            xy = np.asarray(part.coords)[:, :2]
            out.append(np.stack([xy[:-1], xy[1:]], axis=1))
        elif isinstance(part, (MultiLineString, shapely.GeometryCollection)):
            out.append(_line_segments(part))
    return np.concatenate(out) if out else np.zeros((0, 2, 2))


def _as_lines(item: object, index: int) -> BaseGeometry:
    """One constraint (a shapely line, ``(M, 2, 2)`` segments or a ``(K, 2)`` polyline)."""
    if isinstance(item, BaseGeometry):
        if item.geom_type not in ("LineString", "LinearRing", "MultiLineString"):
            raise GeometryError(f"constraints[{index}] is a {item.geom_type}; expected lines")
        return item
    arr = np.asarray(item, dtype=float)
    if arr.ndim == 3 and arr.shape[1:] == (2, 2):
        return MultiLineString([s for s in arr]) if len(arr) else MultiLineString()
    if arr.ndim == 2 and arr.shape[1] == 2 and len(arr) >= 2:
        return LineString(arr)
    raise GeometryError(
        f"constraints[{index}] has shape {arr.shape}; expected (M, 2, 2) segments, "
        "a (K >= 2, 2) polyline or a shapely LineString"
    )


def gather_segments(sheet: Polygon, constraints, lit: BaseGeometry | None,
                    tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Sheet rings, and the constraint lines inside the sheet.

    Parameters
    ----------
    sheet : Polygon
    constraints : sequence
        Shapely lines, ``(M, 2, 2)`` segment arrays or ``(K, 2)`` polylines (mm);
        clipped to the sheet.
    lit : MultiPolygon, optional
        Lit region; its lit/dark interfaces (edges not on the sheet edge) are added.
    tol : float
        "On the sheet edge" tolerance, mm.

    Returns
    -------
    rings : (R, 2, 2) float64
        Outline and hole edges, mm.
    lines : (M, 2, 2) float64
        Constraint and interface segments, mm, not yet noded.
    """
    lines = []
    for k, item in enumerate(constraints):
        geom = _as_lines(item, k)
        if not np.all(np.isfinite(shapely.get_coordinates(geom))):
            raise GeometryError(f"constraints[{k}] has non-finite coordinates")
        lines.append(_line_segments(geom.intersection(sheet)))
    if lit is not None:
        lit = as_multipolygon(lit)
        if not lit.is_valid:
            raise GeometryError(f"lit region is invalid: {shapely.is_valid_reason(lit)}")
        lines.append(interface_segments(as_multipolygon(lit.intersection(sheet)), sheet, tol))
    lines = np.concatenate(lines) if lines else np.zeros((0, 2, 2))
    lines = lines[np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1) > tol]
    return ring_segments(sheet), lines


def _merge_close(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Cluster points closer than ``tol``; first member represents its cluster.

    Returns ``(unique (V, 2), inverse (N,) int64)``.
    """
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    first = np.full(label.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    order = np.argsort(first)            # clusters in order of their first member
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return points[first[order]], rank[label]


def _crossings(segs: np.ndarray, tol: float) -> np.ndarray:
    """Points where two segments cross in both their interiors, ``(C, 2)``."""
    lines = shapely.linestrings(segs)
    i, j = shapely.STRtree(lines).query(lines, predicate="intersects")
    keep = i < j
    i, j = i[keep], j[keep]
    p, r = segs[i, 0], segs[i, 1] - segs[i, 0]
    q, s = segs[j, 0], segs[j, 1] - segs[j, 0]
    denom = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    qp = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / denom
        u = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / denom
    len_r = np.linalg.norm(r, axis=1)
    len_s = np.linalg.norm(s, axis=1)
    proper = ((np.abs(denom) > 1e-12 * len_r * len_s)
              & (t * len_r > tol) & ((1 - t) * len_r > tol)
              & (u * len_s > tol) & ((1 - u) * len_s > tol))
    return p[proper] + t[proper, None] * r[proper]


def node_segments(segs: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Node a segment soup: shared vertices at crossings and T-junctions.

    Parameters
    ----------
    segs : (M, 2, 2) float64
        Segments, mm.
    tol : float
        Points closer than this (mm) are one vertex; a vertex this close to a segment
        splits it.

    Returns
    -------
    vertices : (V, 2) float64
        Input end points come first and keep their exact coordinates.
    edges : (E, 2) int64
        Noded, de-duplicated edges (sorted vertex pairs).
    """
    points = np.concatenate([segs.reshape(-1, 2), _crossings(segs, tol)])
    vertices, inverse = _merge_close(points, tol)
    ends = inverse[: 2 * len(segs)].reshape(-1, 2)
    ends = ends[ends[:, 0] != ends[:, 1]]
    # vertices lying on (within tol of) a segment's interior split that segment
    a, b = vertices[ends[:, 0]], vertices[ends[:, 1]]
    tree = shapely.STRtree(shapely.points(vertices))
    seg_idx, vert_idx = tree.query(shapely.linestrings(np.stack([a, b], axis=1)),
                                   predicate="dwithin", distance=tol)
    interior = (vert_idx != ends[seg_idx, 0]) & (vert_idx != ends[seg_idx, 1])
    seg_idx, vert_idx = seg_idx[interior], vert_idx[interior]
    d = b - a
    t = np.einsum("ij,ij->i", vertices[vert_idx] - a[seg_idx], d[seg_idx])
    t /= np.einsum("ij,ij->i", d[seg_idx], d[seg_idx])
    order = np.lexsort((t, seg_idx))
    seg_idx, vert_idx = seg_idx[order], vert_idx[order]
    split = np.zeros(len(ends), bool)
    split[seg_idx] = True
    edges = [ends[~split]]
    starts = np.searchsorted(seg_idx, np.flatnonzero(split))
    stops = np.searchsorted(seg_idx, np.flatnonzero(split), side="right")
    for k, lo, hi in zip(np.flatnonzero(split), starts, stops):  # loop over split segments
        chain = np.concatenate([[ends[k, 0]], vert_idx[lo:hi], [ends[k, 1]]])
        edges.append(np.stack([chain[:-1], chain[1:]], axis=1))
    edges = np.sort(np.concatenate(edges), axis=1)
    edges = np.unique(edges[edges[:, 0] != edges[:, 1]], axis=0)
    return vertices, edges


def resample_edges(vertices: np.ndarray, edges: np.ndarray, size_of,
                   h_floor: float) -> tuple[np.ndarray, np.ndarray]:
    """Divide every PSLG edge into pieces of the local target size.

    The number of pieces is ``round(integral of ds / h)`` and the division points sit
    at equal steps of that integral, so pieces grade with the size function.

    Parameters
    ----------
    vertices : (V, 2) float64
    edges : (E, 2) int64
    size_of : SizeFunction
        ``(N, 2) -> (N,)`` target edge length, mm, with its ``grading``.
    h_floor : float
        Smallest value the size function takes, mm (sets the sampling step).

    Returns
    -------
    points : (V + P, 2) float64
        The PSLG vertices followed by the division points.
    subsegments : (S, 2) int64
        The pieces, as vertex pairs.
    """
    a, b = vertices[edges[:, 0]], vertices[edges[:, 1]]
    length = np.linalg.norm(b - a, axis=1)
    # h is grading-Lipschitz: 17 coarse samples bound its minimum along each edge,
    # which sets that edge's sampling step (h / 4)
    coarse = np.linspace(0.0, 1.0, 17)
    h_coarse = size_of((a[:, None] + coarse[None, :, None] * (b - a)[:, None]).reshape(-1, 2))
    h_low = h_coarse.reshape(len(edges), -1).min(axis=1) - size_of.grading * length / 32
    h_low = np.maximum(h_low, h_floor)
    samples = np.clip(np.ceil(4 * length / h_low).astype(np.int64), 8, 20_000)
    offsets = np.concatenate([[0], np.cumsum(samples + 1)])
    seg_of = np.repeat(np.arange(len(edges)), samples + 1)
    t = (np.arange(offsets[-1]) - offsets[seg_of]) / samples[seg_of]
    h = size_of(a[seg_of] + t[:, None] * (b - a)[seg_of])
    new_points, subsegments = [], []
    next_index = len(vertices)
    for k in range(len(edges)):  # loop over PSLG edges, not mesh elements
        tk = t[offsets[k]:offsets[k + 1]]
        inv_h = 1.0 / h[offsets[k]:offsets[k + 1]]
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (inv_h[1:] + inv_h[:-1]) * np.diff(tk))])
        pieces = max(1, int(round(cum[-1] * length[k])))
        if pieces == 1:
            subsegments.append(edges[k:k + 1])
            continue
        tt = np.interp(np.arange(1, pieces) / pieces * cum[-1], cum, tk)
        new_points.append(a[k] + tt[:, None] * (b[k] - a[k]))
        chain = np.concatenate([[edges[k, 0]], next_index + np.arange(pieces - 1), [edges[k, 1]]])
        next_index += pieces - 1
        subsegments.append(np.stack([chain[:-1], chain[1:]], axis=1))
    points = np.concatenate([vertices, *new_points]) if new_points else vertices.copy()
    return points, np.concatenate(subsegments)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance ``(N,)`` from points ``p (N, 2)`` to segments ``a -> b (N, 2)``, mm."""
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def feature_sizes(vertices: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Local feature size at each PSLG vertex, ``(V,) float64`` mm.

    The distance from the vertex to the nearest PSLG geometry it does not touch:
    the other end of its shortest edge, the nearest other vertex, or the nearest
    non-incident edge.  Meshing a short edge or a narrow gap needs elements this small.
    """
    n = len(vertices)
    lfs = np.full(n, np.inf)
    length = np.linalg.norm(vertices[edges[:, 1]] - vertices[edges[:, 0]], axis=1)
    np.minimum.at(lfs, edges[:, 0], length)
    np.minimum.at(lfs, edges[:, 1], length)
    if n >= 2:
        d, _ = cKDTree(vertices).query(vertices, k=2)
        lfs = np.minimum(lfs, d[:, 1])
    lines = shapely.linestrings(vertices[edges])
    v_idx, e_idx = shapely.STRtree(lines).query(shapely.points(vertices), predicate="dwithin",
                                                distance=float(np.nanmax(lfs[np.isfinite(lfs)],
                                                                         initial=0.0)))
    apart = (edges[e_idx, 0] != v_idx) & (edges[e_idx, 1] != v_idx)
    v_idx, e_idx = v_idx[apart], e_idx[apart]
    d = _point_segment_distance(vertices[v_idx], vertices[edges[e_idx, 0]],
                                vertices[edges[e_idx, 1]])
    np.minimum.at(lfs, v_idx, d)
    return lfs


def _gap_to_other_edges(samples: np.ndarray, owner: np.ndarray, vertices: np.ndarray,
                        edges: np.ndarray, reach: float) -> np.ndarray:
    """Distance from each sample (on edge ``owner``) to the nearest edge not touching it."""
    lines = shapely.linestrings(vertices[edges])
    s_idx, e_idx = shapely.STRtree(lines).query(shapely.points(samples), predicate="dwithin",
                                                distance=reach)
    mine = edges[owner[s_idx]]
    apart = ((edges[e_idx, 0] != mine[:, 0]) & (edges[e_idx, 0] != mine[:, 1])
             & (edges[e_idx, 1] != mine[:, 0]) & (edges[e_idx, 1] != mine[:, 1]))
    s_idx, e_idx = s_idx[apart], e_idx[apart]
    gap = np.full(len(samples), np.inf)
    np.minimum.at(gap, s_idx, _point_segment_distance(samples[s_idx], vertices[edges[e_idx, 0]],
                                                      vertices[edges[e_idx, 1]]))
    return gap


def _edge_samples(vertices: np.ndarray, edges: np.ndarray, spacing: np.ndarray):
    """Interior sample points of each edge at about ``spacing (E,)`` mm: (points, owner)."""
    a, b = vertices[edges[:, 0]], vertices[edges[:, 1]]
    n = np.clip(np.ceil(np.linalg.norm(b - a, axis=1) / spacing), 1, 100_000).astype(np.int64)
    owner = np.repeat(np.arange(len(edges)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n) + 0.5) / n[owner]
    return a[owner] + t[:, None] * (b - a)[owner], owner


def narrow_gaps(vertices: np.ndarray, edges: np.ndarray, size: float,
                resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along PSLG edges that face another edge closer than ``size``.

    Each edge is sampled every ``size / 2``; where the gap to the nearest edge not
    sharing a vertex with it (a thin slot, a zig-zag near the sheet edge) is below
    ``size``, the edge is sampled again every gap length.  Neighbouring edges are left
    out on purpose: their angle is handled at the vertex (:func:`feature_sizes`) and by
    concentric-shell splitting, and counting them would refine every kink of a
    polygonal circle.

    Returns
    -------
    points : (K, 2) float64
        Sample points with a gap below ``size``, mm.
    gap : (K,) float64
        The gap at each, mm (>= ``resolution``).
    """
    if len(edges) < 2:
        return np.zeros((0, 2)), np.zeros(0)
    samples, owner = _edge_samples(vertices, edges, np.full(len(edges), size / 2))
    gap = _gap_to_other_edges(samples, owner, vertices, edges, size)
    narrow_edge = np.full(len(edges), np.inf)
    np.minimum.at(narrow_edge, owner, gap)
    dense = np.flatnonzero(narrow_edge < size)
    if len(dense) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    samples, owner = _edge_samples(vertices, edges[dense],
                                   np.maximum(narrow_edge[dense], resolution))
    gap = _gap_to_other_edges(samples, dense[owner], vertices, edges, size)
    keep = gap < size
    return samples[keep], np.maximum(gap[keep], resolution)
