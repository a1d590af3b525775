"""Hausdorff distance between polylines in O((N + M) log(N + M)).

``shapely.hausdorff_distance`` (GEOS's discrete Hausdorff distance: the largest
distance from a vertex of either line to the other line) compares every vertex with
every segment: a 1e5-point curve against its 5,000-vertex zig-zag took 48 s of CPU.
The same quantity is found here with a spatial index over each line's segments.
"""
from __future__ import annotations

import numpy as np
import shapely


def _segments(points: np.ndarray) -> np.ndarray:
    """``(N - 1,)`` shapely segments of a polyline ``points (N, 2) float64`` (zero-length
    segments dropped unless the line is a single point)."""
    starts, ends = points[:-1], points[1:]
    keep = np.any(starts != ends, axis=1)
    if not keep.any():
        return shapely.points(points[:1])
    pairs = np.stack([starts[keep], ends[keep]], axis=1)  # (S, 2, 2)
    return shapely.linestrings(pairs)


#: Vertices or segments made into shapely geometries at once (~200 B each): a 1e6-point
#: curve is measured in pieces, not as a million geometries side by side.
CHUNK = 65_536


def _farthest(from_points: np.ndarray, to_points: np.ndarray) -> float:
    """Largest distance from a vertex of ``from_points`` to the polyline ``to_points``."""
    nearest = np.full(len(from_points), np.inf)
    for i in range(0, max(len(to_points) - 1, 1), CHUNK):
        tree = shapely.STRtree(_segments(to_points[i:i + CHUNK + 1]))  # pieces share a vertex
        for j in range(0, len(from_points), CHUNK):
            index, distance = tree.query_nearest(shapely.points(from_points[j:j + CHUNK]),
                                                 return_distance=True, all_matches=False)
            np.minimum.at(nearest, j + index[0], distance)
    return float(nearest.max()) if len(nearest) else 0.0


def hausdorff_mm(a: np.ndarray, b: np.ndarray) -> float:
    """Discrete Hausdorff distance between polylines ``a (N, 2)`` and ``b (M, 2)`` (mm):
    the largest distance from a vertex of one to the other line, as
    ``shapely.hausdorff_distance(LineString(a), LineString(b))`` returns."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return max(_farthest(a, b), _farthest(b, a))
