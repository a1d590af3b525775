"""Shape measurements on a relaxed (or isometric) mesh, for reports and tests.

All from the deformed vertex positions ``x (N, 3)`` mm and the flat reference mesh:
Gauss curvature as angle defect per area (discrete Gauss-Bonnet), total curvature
around tips, cone semi-angle from the normals, sphere fits and surface-of-revolution
profiles about a fitted axis.
"""
from __future__ import annotations

import math

import numpy as np

from maskgen.relax.types import Mesh


def face_normals(x: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals ``(F, 3)`` and areas ``(F,)`` (mm^2) of the deformed faces."""
    p = x[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    a = np.linalg.norm(n, axis=1)
    return n / np.maximum(a, 1e-300)[:, None], 0.5 * a


def boundary_vertices(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Boolean ``(N,)``: vertices on an edge used by one face only."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(e, axis=0, return_counts=True)
    out = np.zeros(n_vertices, bool)
    out[uniq[counts == 1].ravel()] = True
    return out


def angle_defects(x: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex angle defect ``2 pi - sum of corner angles`` (rad; boundary: NaN) and
    the barycentric vertex area (one third of the incident deformed face areas, mm^2)."""
    n = len(x)
    p = x[faces]
    ang = np.empty((len(faces), 3))
    for k in range(3):
        u = p[:, (k + 1) % 3] - p[:, k]
        v = p[:, (k + 2) % 3] - p[:, k]
        ang[:, k] = np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum("ij,ij->i", u, v))
    total = np.bincount(faces.ravel(), weights=ang.ravel(), minlength=n)
    _, area = face_normals(x, faces)
    varea = np.bincount(faces.ravel(), weights=np.repeat(area / 3, 3), minlength=n)
    defect = 2 * np.pi - total
    defect[boundary_vertices(faces, n)] = np.nan
    return defect, varea


def gauss_curvature(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per-vertex Gauss curvature, angle defect per vertex area (1/mm^2; boundary NaN)."""
    defect, area = angle_defects(x, faces)
    return defect / np.maximum(area, 1e-300)


def total_curvature_near(x: np.ndarray, mesh: Mesh, centre_mm, radius_mm: float,
                         defect: np.ndarray | None = None) -> float:
    """Sum of angle defects (rad) of interior vertices within ``radius_mm`` of a
    reference point: by Gauss-Bonnet, the tip's deficit (> 0) or minus its surplus.
    ``defect`` (from :func:`angle_defects`) may be passed to measure many tips at once."""
    if defect is None:
        defect, _ = angle_defects(x, mesh.faces)
    d = np.hypot(*(mesh.points - np.asarray(centre_mm, float)).T)
    sel = (d <= radius_mm) & np.isfinite(defect)
    return float(defect[sel].sum())


def cone_semi_angle(x: np.ndarray, faces: np.ndarray, select_faces: np.ndarray) -> tuple[float, np.ndarray]:
    """Semi-angle (rad) and axis of a cone from the normals of the selected faces.

    A cone's normals make the constant angle ``pi/2 - alpha`` with its axis, so they lie
    on a circle of the unit sphere whose plane is normal to the axis: the axis is the
    least-variance direction of the normals and ``sin(alpha) = |mean(n) . axis|``.
    """
    n, area = face_normals(x, faces)
    n, w = n[select_faces], area[select_faces]
    mean = (w[:, None] * n).sum(0) / w.sum()
    cov = ((n - mean) * w[:, None]).T @ (n - mean) / w.sum()
    _, vecs = np.linalg.eigh(cov)
    axis = vecs[:, 0]
    return float(math.asin(min(1.0, abs(mean @ axis)))), axis


def fit_sphere(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares sphere through ``points (N, 3)``: centre, radius, rms residual (mm)."""
    a = np.column_stack([2 * points, np.ones(len(points))])
    b = (points**2).sum(1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    centre = sol[:3]
    radius = math.sqrt(sol[3] + centre @ centre)
    res = np.linalg.norm(points - centre, axis=1) - radius
    return centre, radius, float(np.sqrt(np.mean(res**2)))


def revolution_axis(x: np.ndarray, reference: np.ndarray, n_rings: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Axis (point, unit direction) of a surface of revolution from its reference rings.

    Vertices are binned by reference radius; each ring's deformed points lie on a
    circle whose plane is normal to the axis and whose centre is on it.
    """
    R = np.hypot(reference[:, 0], reference[:, 1])
    edges = np.linspace(R.min(), R.max(), n_rings + 1)
    normals, centres = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (R >= lo) & (R < hi) & (R > 1e-9 * R.max())
        if sel.sum() < 6:
            continue
        p = x[sel]
        c = p.mean(0)
        _, _, vt = np.linalg.svd(p - c, full_matrices=False)
        nrm = vt[2]
        if normals and nrm @ normals[0] < 0:
            nrm = -nrm
        normals.append(nrm)
        centres.append(c)
    axis = np.mean(normals, axis=0)
    axis /= np.linalg.norm(axis)
    point = np.mean(centres, axis=0)
    return point, axis


def revolution_profile(x: np.ndarray, point: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from the axis (psi) and height along it (z) of each vertex, mm."""
    d = x - point
    z = d @ axis
    psi = np.linalg.norm(d - np.outer(z, axis), axis=1)
    return psi, z


def meridian_distance(x: np.ndarray, psi_curve: np.ndarray, z_curve: np.ndarray) -> np.ndarray:
    """Distance ``(N,)`` mm of points ``x (N, 3)`` from a surface of revolution about the z axis.

    The surface is the meridian polyline ``(psi_curve, z_curve) (M,)`` mm (distance from
    the axis, height) revolved about the z axis; a point's distance from it is the
    distance of ``(|x_xy|, x_z)`` from the polyline in the meridian half-plane, exact
    for the polyline (the nearest vertex found by a k-d tree, then its two segments).
    """
    from scipy.spatial import cKDTree

    curve = np.column_stack([psi_curve, z_curve]).astype(float)
    curve = curve[np.all(np.isfinite(curve), axis=1)]
    q = np.column_stack([np.hypot(x[:, 0], x[:, 1]), x[:, 2]])
    _, k = cKDTree(curve).query(q)
    best = np.linalg.norm(q - curve[k], axis=1)
    for step in (-1, 1):
        j = np.clip(k + step, 0, len(curve) - 1)
        a, b = curve[np.minimum(k, j)], curve[np.maximum(k, j)]
        ab = b - a
        s = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                                  1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(q - a - s[:, None] * ab, axis=1))
    return best
