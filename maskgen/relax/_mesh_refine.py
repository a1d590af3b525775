"""Uniform refinement of a mesh: every triangle split into four at its edge midpoints.

::

         2                    2
        / \\                  / \\
       /   \\     ->       m20---m12
      /     \\             / \\   / \\
     0-------1           0---m01---1

The refined mesh keeps the coarse vertices first, in their order, so a solution on
the coarse mesh compares with one on the fine mesh vertex by vertex (the
Richardson-type error estimate of :mod:`maskgen.relax.estimate`).  Angles are
unchanged (the four children are similar to their parent), interfaces stay chains of
edges, and midpoints of rim chords can be put back on the true circle.
"""
from __future__ import annotations

import numpy as np

from maskgen.relax._mesh_conform import triangle_angles_deg
from maskgen.relax.types import Mesh


def _edges(faces: np.ndarray, n: int):
    """Unique edges ``(a, b)`` in the order :func:`subdivide` numbers their midpoints,
    each face edge's index into them (F * 3,) and each edge's face count."""
    tail = faces.ravel()
    head = faces[:, [1, 2, 0]].ravel()                  # face edges 01, 12, 20
    key = np.minimum(tail, head) * n + np.maximum(tail, head)
    _, first, inverse, count = np.unique(key, return_index=True, return_inverse=True,
                                         return_counts=True)
    return tail[first], head[first], inverse, count


def prolong(mesh: Mesh, x: np.ndarray) -> np.ndarray:
    """``x (N, ...)`` on ``mesh`` carried to ``subdivide(mesh)``: midpoints get the mean of
    their edge's ends (the coarse vertices keep theirs, first)."""
    a, b, _, _ = _edges(mesh.faces, mesh.n_vertices)
    x = np.asarray(x, float)
    return np.concatenate([x, 0.5 * (x[a] + x[b])])


def subdivide(mesh: Mesh, *, circles: tuple[float, ...] = ()) -> Mesh:
    """Split every face of ``mesh`` into four (see the module docstring).

    Parameters
    ----------
    mesh : Mesh
        Mesh to refine; faces counter-clockwise.
    circles : tuple of float
        Radii (mm) of circles about the origin that the sheet's boundary follows (a
        disk's rim, an annulus's hole): the midpoint of a boundary edge whose two ends
        lie on one of them is moved radially onto it, so the rim stays on the circle.

    Returns
    -------
    Mesh
        ``4 F`` faces, ``N + E`` vertices (the coarse ones first); ``region`` inherited,
        ``coarse`` the input mesh.
    """
    faces, n = mesh.faces, mesh.n_vertices
    a, b, inverse, count = _edges(faces, n)
    mid = 0.5 * (mesh.points[a] + mesh.points[b])
    if circles:
        radius = np.hypot(*mesh.points.T)
        boundary = count == 1
        for c in circles:
            on = boundary & (np.abs(radius[a] - c) <= 1e-9 * c) & (np.abs(radius[b] - c) <= 1e-9 * c)
            r = np.hypot(*mid[on].T)
            mid[on] *= (c / r)[:, None]
    m = n + inverse.reshape(-1, 3)                      # (F, 3): m01, m12, m20
    v0, v1, v2 = faces.T
    m01, m12, m20 = m.T
    children = np.concatenate([np.column_stack([v0, m01, m20]), np.column_stack([v1, m12, m01]),
                               np.column_stack([v2, m20, m12]), np.column_stack([m01, m12, m20])])
    points = np.concatenate([mesh.points, mid])
    return Mesh(points=points, faces=children, region=np.tile(mesh.region, 4),
                min_angle_deg=float(triangle_angles_deg(points, children).min()), coarse=mesh)
