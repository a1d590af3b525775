"""A start for any mesh: a coarser mesh's relaxed shape, carried over by interpolation.

Where no smooth isometry is known (bi-strips, snapped curves, arrays) a relaxation
from the flat sheet or a folded isometry spends tens of Newton iterations finding the
global shape -- how the strip curls, which way each tip buckles -- and only the last
few resolving it.  Those first iterations cost the same per vertex on any mesh, so
they are done on a mesh twice as coarse (a quarter of the vertices, each iteration
about a quarter of the price) and the result, linear on each coarse triangle, is
interpolated at the fine mesh's reference points.  Both meshes conform to the same
interfaces, so a fine vertex lies in a coarse face of its own region and the start is
continuous across every interface.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from maskgen.errors import GeometryError
from maskgen.relax.types import Mesh

#: Coarse faces tried per point (nearest centroids), enough for graded meshes.
CANDIDATES = 12


def barycentric(mesh: Mesh, points: np.ndarray):
    """``(face (M,) int64, weights (M, 3) float64)`` locating ``points (M, 2)`` in ``mesh``.

    Each point gets the face among its :data:`CANDIDATES` nearest (by centroid) whose
    smallest barycentric weight is largest: the face containing it, or, for a point
    just outside the mesh (a rim polygon coarser than the fine one), the nearest face,
    whose weights then extrapolate linearly.
    """
    points = np.asarray(points, float).reshape(-1, 2)
    tri = mesh.points[mesh.faces]                                  # (F, 3, 2)
    k = min(CANDIDATES, mesh.n_faces)
    _, cand = cKDTree(mesh.centroids()).query(points, k=k)
    cand = np.asarray(cand).reshape(len(points), k)
    a, b, c = (tri[cand, i] for i in range(3))                     # (M, k, 2)
    v0, v1, vp = b - a, c - a, points[:, None, :] - a
    det = v0[..., 0] * v1[..., 1] - v0[..., 1] * v1[..., 0]
    w1 = (vp[..., 0] * v1[..., 1] - vp[..., 1] * v1[..., 0]) / det
    w2 = (v0[..., 0] * vp[..., 1] - v0[..., 1] * vp[..., 0]) / det
    w = np.stack([1 - w1 - w2, w1, w2], axis=-1)                   # (M, k, 3)
    best = np.argmax(w.min(axis=-1), axis=1)
    rows = np.arange(len(points))
    return cand[rows, best], w[rows, best]


def interpolate(mesh: Mesh, x: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The piecewise-linear deformation ``x (N, 3)`` of ``mesh`` at ``points (M, 2)``: (M, 3)."""
    x = np.asarray(x, float)
    if x.shape != (mesh.n_vertices, 3):
        raise GeometryError(f"x must be ({mesh.n_vertices}, 3); got {x.shape}")
    face, w = barycentric(mesh, points)
    return np.einsum("mk,mkj->mj", w, x[mesh.faces[face]])
