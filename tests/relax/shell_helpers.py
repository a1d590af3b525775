"""Small meshes, metrics and shape measures for the energy and solver tests.

Built directly, independent of the relaxer's own mesher and metric field.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

from maskgen.relax.types import Mesh, MetricField


def _ccw(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    p = points[faces]
    cross = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
             - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    faces = faces.copy()
    faces[cross < 0] = faces[cross < 0][:, [0, 2, 1]]
    return faces


def square_mesh(n: int, width: float = 1.0, height: float | None = None,
                jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Structured (n+1)^2-vertex grid on [0, width] x [0, height], one diagonal per cell."""
    height = width if height is None else height
    ny = max(1, int(round(n * height / width)))
    x, y = np.meshgrid(np.linspace(0, width, n + 1), np.linspace(0, height, ny + 1), indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel()])
    if jitter:
        rng = np.random.default_rng(seed)
        h = width / n
        inner = ((points[:, 0] > 0) & (points[:, 0] < width)
                 & (points[:, 1] > 0) & (points[:, 1] < height))
        points[inner] += jitter * h * rng.uniform(-1, 1, (inner.sum(), 2))
    idx = np.arange((n + 1) * (ny + 1)).reshape(n + 1, ny + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([a, c, d], -1).reshape(-1, 3)])
    return Mesh(points=points, faces=_ccw(points, faces))


def disk_mesh(rings: int, radius: float = 1.0) -> Mesh:
    """Delaunay disk of concentric rings (about pi * rings^2 vertices)."""
    pts = [np.zeros((1, 2))]
    for k in range(1, rings + 1):
        m = int(round(2 * np.pi * k))
        phi = 2 * np.pi * (np.arange(m) + 0.5 * (k % 2)) / m
        pts.append(k / rings * radius * np.column_stack([np.cos(phi), np.sin(phi)]))
    points = np.concatenate(pts)
    faces = Delaunay(points).simplices.astype(np.int64)
    return Mesh(points=points, faces=_ccw(points, faces))


def azimuthal_metric(mesh: Mesh, lam_par: float, thickness: float, nu: float = 0.5) -> MetricField:
    """Director along circles about the origin, uniform ``lam_par``."""
    c = mesh.centroids()
    phi = np.arctan2(c[:, 1], c[:, 0]) + np.pi / 2
    q = np.stack([np.stack([np.cos(phi), -np.sin(phi)], -1),
                  np.stack([np.sin(phi), np.cos(phi)], -1)], axis=1)   # (F, 2, 2)
    d = np.array([lam_par ** 2, lam_par ** (-2 * nu)])
    abar = np.einsum("fik,k,fjk->fij", q, d, q)
    return MetricField(abar=abar, thickness=np.full(mesh.n_faces, thickness))


def identity_metric(mesh: Mesh, thickness: float) -> MetricField:
    return MetricField(abar=np.broadcast_to(np.eye(2), (mesh.n_faces, 2, 2)).copy(),
                       thickness=np.full(mesh.n_faces, thickness))


def cone_isometry(mesh: Mesh, lam_par: float, nu: float = 0.5) -> np.ndarray:
    """Exact isometry of the uniform azimuthal metric: a cone, sin(alpha) = lam^(1+nu)."""
    r = np.hypot(*mesh.points.T)
    phi = np.arctan2(mesh.points[:, 1], mesh.points[:, 0])
    cos_alpha = np.sqrt(1 - lam_par ** (2 * (1 + nu)))
    return np.column_stack([lam_par * r * np.cos(phi), lam_par * r * np.sin(phi),
                            -lam_par ** (-nu) * r * cos_alpha])


def cone_semi_angle_deg(mesh: Mesh, x: np.ndarray, lo: float = 0.3, hi: float = 0.8) -> float:
    """Fitted semi-angle of a cone, deg, from face normals on lo < R/R_out < hi.

    On a cone every normal makes the same angle with the axis, ``|n . axis| =
    sin(alpha)``: the axis is the direction in which the normals vary least.
    """
    c = mesh.centroids()
    r = np.hypot(*c.T) / np.hypot(*mesh.points.T).max()
    p = x[mesh.faces][(r > lo) & (r < hi)]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    w = np.linalg.norm(n, axis=1)
    n /= w[:, None]
    mean = (w[:, None] * n).sum(0) / w.sum()
    cov = ((n - mean).T * w) @ (n - mean) / w.sum()
    axis = np.linalg.eigh(cov)[1][:, 0]
    return float(np.degrees(np.arcsin(abs(np.sum(w * (n @ axis)) / w.sum()))))
