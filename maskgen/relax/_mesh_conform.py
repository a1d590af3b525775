"""Conforming Delaunay triangulation and smoothing of the mesher.

Constraint edges are recovered the conforming way: a subsegment whose closed diametral
disk holds no other vertex is an edge of every Delaunay triangulation (a Gabriel edge).
Free (interior) vertices inside such a disk are deleted; constraint vertices inside it
make the subsegment split, at its midpoint or -- next to a PSLG vertex -- at a power of
two distance from that vertex ("concentric shells", Ruppert 1995; Shewchuk 2002), which
stops ping-pong splitting between segments meeting at a small angle.
"""
from __future__ import annotations

import numpy as np
import shapely
from scipy.spatial import Delaunay, cKDTree
from shapely.geometry import Polygon

from maskgen.errors import GeometryError

#: Diametral disks are inflated by this relative amount so cocircular points count.
_INFLATE = 1e-9


def _ghosts(points: np.ndarray) -> np.ndarray:
    """Four far points so the sheet's own boundary never lies on the convex hull."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    c, r = (lo + hi) / 2, 3 * max(float(np.max(hi - lo)), 1e-300)
    return c + r * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def delaunay_faces(points: np.ndarray, domain: Polygon) -> np.ndarray:
    """Delaunay faces ``(F, 3) int64`` of ``points (N, 2)`` whose centroid is in ``domain``."""
    tri = Delaunay(np.concatenate([points, _ghosts(points)]))
    faces = tri.simplices.astype(np.int64)
    faces = faces[np.all(faces < len(points), axis=1)]
    centroids = points[faces].mean(axis=1)
    return faces[shapely.contains_xy(domain, centroids[:, 0], centroids[:, 1])]


def _split_points(fixed: np.ndarray, subsegments: np.ndarray, is_input: np.ndarray) -> np.ndarray:
    """Split position of each subsegment ``(S, 2)``: midpoint, or a concentric shell."""
    a, b = fixed[subsegments[:, 0]], fixed[subsegments[:, 1]]
    length = np.linalg.norm(b - a, axis=1)
    from_a = is_input[subsegments[:, 0]] & ~is_input[subsegments[:, 1]]
    from_b = is_input[subsegments[:, 1]] & ~is_input[subsegments[:, 0]]
    shell = 2.0 ** np.round(np.log2(0.5 * length))
    t = np.full(len(a), 0.5)
    t[from_a] = shell[from_a] / length[from_a]
    t[from_b] = 1 - shell[from_b] / length[from_b]
    return a + t[:, None] * (b - a)


def _split(fixed, subsegments, is_input, which):
    """Split the subsegments selected by the boolean mask ``which``."""
    k = np.flatnonzero(which)
    new = _split_points(fixed, subsegments[k], is_input)
    idx = len(fixed) + np.arange(len(k))
    pieces = np.concatenate([np.column_stack([subsegments[k, 0], idx]),
                             np.column_stack([idx, subsegments[k, 1]])])
    return (np.concatenate([fixed, new]), np.concatenate([subsegments[~which], pieces]),
            np.concatenate([is_input, np.zeros(len(k), bool)]))


def _encroachers(points: np.ndarray, a: np.ndarray, b: np.ndarray):
    """``(segment, point)`` index pairs: points inside the closed diametral disk."""
    mid, radius = (a + b) / 2, np.linalg.norm(b - a, axis=1) / 2 * (1 + _INFLATE)
    hits = cKDTree(points).query_ball_point(mid, radius)
    counts = np.fromiter((len(h) for h in hits), np.int64, len(hits))
    if counts.sum() == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    seg = np.repeat(np.arange(len(hits)), counts)
    return seg, np.concatenate([np.asarray(h, np.int64) for h in hits if len(h)])


def conform(fixed: np.ndarray, subsegments: np.ndarray, is_input: np.ndarray,
            free: np.ndarray, domain: Polygon, max_rounds: int = 200):
    """Make every subsegment a Delaunay edge, then triangulate.

    Parameters
    ----------
    fixed : (B, 2) float64
        Boundary and constraint vertices, mm (never moved).
    subsegments : (S, 2) int64
        Constraint pieces, indices into ``fixed``.
    is_input : (B,) bool
        PSLG vertices (centres of concentric-shell splitting).
    free : (N, 2) float64
        Interior vertices, mm; encroaching ones are dropped.
    domain : Polygon
        The sheet (faces whose centroid is outside are removed).

    Returns
    -------
    fixed, subsegments, is_input, free : as above, after splitting and deletion.
    faces : (F, 3) int64
        Faces over ``concatenate([fixed, free])``.
    """
    for _ in range(max_rounds):
        a, b = fixed[subsegments[:, 0]], fixed[subsegments[:, 1]]
        points = np.concatenate([fixed, free])
        seg, pt = _encroachers(points, a, b)
        other = (pt != subsegments[seg, 0]) & (pt != subsegments[seg, 1])
        seg, pt = seg[other], pt[other]
        is_free = pt >= len(fixed)
        if is_free.any():
            free = np.delete(free, np.unique(pt[is_free]) - len(fixed), axis=0)
        split = np.zeros(len(subsegments), bool)
        split[seg[~is_free]] = True
        if split.any():
            fixed, subsegments, is_input = _split(fixed, subsegments, is_input, split)
            continue
        if is_free.any():
            continue
        points = np.concatenate([fixed, free])
        faces = delaunay_faces(points, domain)
        n = np.int64(len(points))
        edges = _edges(faces, n)
        wanted = np.sort(subsegments, axis=1)
        missing = ~np.isin(wanted[:, 0] * n + wanted[:, 1], edges[:, 0] * n + edges[:, 1])
        if not missing.any():
            return fixed, subsegments, is_input, free, faces
        fixed, subsegments, is_input = _split(fixed, subsegments, is_input, missing)
    raise GeometryError(
        f"constraint edges could not be recovered after {max_rounds} splitting rounds "
        "(constraint lines meeting at a vanishing angle, or nearly touching?)"
    )


def _edges(faces: np.ndarray, n: int) -> np.ndarray:
    """Unique undirected edges ``(E, 2) int64`` of ``faces``, ``n`` the vertex count."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    code = np.unique(e[:, 0] * np.int64(n) + e[:, 1])
    return np.column_stack([code // n, code % n])


def _guard(fixed: np.ndarray, subsegments: np.ndarray, domain: Polygon):
    """A test ``allowed(xy (N, 2)) -> (N,) bool`` for free-vertex positions.

    A position is allowed inside the domain and outside every constraint subsegment's
    diametral disk (checked against the 6 nearest subsegment midpoints), so moving or
    inserting free vertices keeps every constraint a Gabriel edge.
    """
    a, b = fixed[subsegments[:, 0]], fixed[subsegments[:, 1]]
    tree = cKDTree((a + b) / 2)
    radius = np.linalg.norm(b - a, axis=1) / 2 * (1 + 1e-6)
    k = min(6, len(subsegments))

    def allowed(xy: np.ndarray) -> np.ndarray:
        if len(xy) == 0:
            return np.zeros(0, bool)
        d, idx = tree.query(xy, k=k)
        d, idx = d.reshape(len(xy), -1), idx.reshape(len(xy), -1)
        return ~np.any(d < radius[idx], axis=1) & shapely.contains_xy(domain, xy[:, 0], xy[:, 1])

    return allowed


def smooth(fixed: np.ndarray, subsegments: np.ndarray, free: np.ndarray,
           domain: Polygon, size_of, iterations: int) -> np.ndarray:
    """ODT smoothing of the free vertices, re-triangulating (Delaunay) every iteration.

    Each free vertex moves to the density-weighted mean of the circumcentres of its
    faces (optimal Delaunay triangulation, Chen & Xu 2004), density ``1 / h^2`` so the
    grading is kept; faces touching a fixed vertex use their centroid, as their
    circumcentre may lie outside the domain.  A move that would leave the domain or
    enter a constraint subsegment's diametral disk is refused, so constraint edges stay
    Gabriel edges.

    Returns the moved ``free (N, 2) float64``.
    """
    if iterations <= 0 or len(free) == 0:
        return free
    allowed = _guard(fixed, subsegments, domain)
    n_fixed = len(fixed)
    for _ in range(iterations):
        points = np.concatenate([fixed, free])
        n = len(points)
        faces = delaunay_faces(points, domain)
        p = points[faces]
        centroid = p.mean(axis=1)
        centre = np.where(np.any(faces < n_fixed, axis=1)[:, None], centroid, _circumcentres(p))
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        w = area / size_of(points)[faces].mean(axis=1) ** 2
        idx = faces.ravel()
        wsum = np.bincount(idx, np.repeat(w, 3), n)[n_fixed:]
        moved = np.column_stack([np.bincount(idx, np.repeat(w * centre[:, c], 3), n)[n_fixed:]
                                 for c in range(2)])
        moved = np.where(wsum[:, None] > 0, moved / np.maximum(wsum, 1e-300)[:, None], free)
        free = np.where(allowed(moved)[:, None], moved, free)
    return free


def improve(fixed: np.ndarray, subsegments: np.ndarray, free: np.ndarray,
            domain: Polygon, size_of, rounds: int = 3, threshold_deg: float = 28.0,
            smooth_iterations: int = 3) -> np.ndarray:
    """Repair skinny faces: insert circumcentres, drop free vertices that crowd.

    A face with an angle below ``threshold_deg`` gets a vertex at its circumcentre
    (Chew/Ruppert style), unless that point leaves the domain, encroaches a
    constraint subsegment, or lies within ``0.5 h`` of a vertex; when its shortest
    edge joins two free vertices closer than ``0.5 h``, one of them is dropped
    instead.  Each round ends with a few ODT smoothing iterations.

    Returns the new ``free (N', 2) float64``.
    """
    allowed = _guard(fixed, subsegments, domain)
    n_fixed = len(fixed)
    for _ in range(rounds):
        points = np.concatenate([fixed, free])
        faces = delaunay_faces(points, domain)
        angles = triangle_angles_deg(points, faces)
        bad = np.flatnonzero(angles.min(axis=1) < threshold_deg)
        if len(bad) == 0:
            break
        p = points[faces[bad]]
        # needles: the shortest edge (opposite the smallest angle) joins two free vertices
        corner = np.argmin(angles[bad], axis=1)
        i = faces[bad, (corner + 1) % 3]
        j = faces[bad, (corner + 2) % 3]
        short = np.linalg.norm(points[i] - points[j], axis=1)
        h_edge = size_of(0.5 * (points[i] + points[j]))
        needle = (i >= n_fixed) & (j >= n_fixed) & (short < 0.5 * h_edge)
        drop = np.unique(np.maximum(i, j)[needle]) - n_fixed
        centre = _circumcentres(p[~needle])
        h = size_of(centre)
        ok = allowed(centre)
        if len(centre):
            ok &= cKDTree(points).query(centre)[0] >= 0.5 * h
        centre, h = centre[ok], h[ok]
        if len(centre) > 1:  # candidates crowding each other: keep the first of a pair
            pairs = cKDTree(centre).query_pairs(0.5 * float(h.max()), output_type="ndarray")
            close = np.linalg.norm(centre[pairs[:, 0]] - centre[pairs[:, 1]], axis=1) \
                < 0.5 * np.minimum(h[pairs[:, 0]], h[pairs[:, 1]])
            keep = np.ones(len(centre), bool)
            keep[pairs[close, 1]] = False
            centre = centre[keep]
        if len(drop) == 0 and len(centre) == 0:
            break
        free = np.concatenate([np.delete(free, drop, axis=0), centre])
        free = smooth(fixed, subsegments, free, domain, size_of, smooth_iterations)
    return free


def _circumcentres(p: np.ndarray) -> np.ndarray:
    """Circumcentres ``(F, 2)`` of triangles ``p (F, 3, 2)``."""
    a = p[:, 1] - p[:, 0]
    b = p[:, 2] - p[:, 0]
    d = 2 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    aa, bb = np.einsum("ij,ij->i", a, a), np.einsum("ij,ij->i", b, b)
    ux = (b[:, 1] * aa - a[:, 1] * bb) / d
    uy = (a[:, 0] * bb - b[:, 0] * aa) / d
    return p[:, 0] + np.column_stack([ux, uy])


def triangle_angles_deg(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Interior angles ``(F, 3) float64`` in degrees; column k is at vertex ``faces[:, k]``."""
    p = points[faces]
    out = np.empty(faces.shape)
    for k in range(3):  # three corners, vectorised over faces
        u = p[:, (k + 1) % 3] - p[:, k]
        v = p[:, (k + 2) % 3] - p[:, k]
        cross = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        out[:, k] = np.degrees(np.arctan2(cross, np.einsum("ij,ij->i", u, v)))
    return out
