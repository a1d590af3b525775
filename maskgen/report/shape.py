"""Predicted shapes as triangle meshes for the report's 3D view.

Three sources, cheapest first:

- the exact isometry of a cone, anti-cone or cone array (docs/physics.md section 3.3) on a
  mesh built for it: each cell is fanned from its tip to its corners and to the points
  where the four interfaces meet the cell edge, so every triangle lies in one planar
  piece of the pyramid or saddle and the map is exact on it (any array size in
  milliseconds, where the relaxer's conforming mesher needs ~1 ms per vertex);
- a disk's forward shape (docs/physics.md section 4.2), a surface of revolution, on a polar
  grid;
- whatever the relaxer returned (its own mesh).

Gauss curvature is per vertex, the angle defect over the barycentric area
(:func:`maskgen.relax.measure.gauss_curvature`); the boundary, where it is undefined,
takes the mean of its interior neighbours so that the colouring has no holes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maskgen.errors import RenderError
from maskgen.layout import Layout
from maskgen.relax.measure import angle_defects

#: Triangles the report's mesh of an isometry aims at (a 20 x 20 array included).
TARGET_FACES = 20_000
ISOMETRY_PATTERNS = ("cone", "anticone", "array")


@dataclass(frozen=True, eq=False)
class ShapeView:
    """A predicted shape to draw.

    ``x (N, 3) float64`` mm, ``faces (F, 3) int64`` (counter-clockwise in the
    reference), ``gauss (N,) float64`` 1/mm^2 (finite everywhere: the boundary filled
    from its neighbours), ``total_curvature_deg`` the sum of interior angle defects,
    ``source`` says which model gave it ("exact isometry (pyramid)", "shell
    relaxation ...").
    """

    x: np.ndarray
    faces: np.ndarray
    gauss: np.ndarray
    source: str
    total_curvature_deg: float

    def __post_init__(self) -> None:
        x = np.asarray(self.x, float)
        faces = np.asarray(self.faces, np.int64)
        if x.ndim != 2 or x.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
            raise RenderError(f"a shape needs x (N, 3) and faces (F, 3); got {x.shape}, {faces.shape}")
        if faces.size and (faces.min() < 0 or faces.max() >= len(x)):
            raise RenderError("faces index vertices outside x")
        if not np.all(np.isfinite(x)):
            raise RenderError("shape vertices must be finite")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "gauss", np.asarray(self.gauss, float))


def vertex_gauss(x: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, float]:
    """Per-vertex Gauss curvature (1/mm^2) with the boundary filled, and the total
    curvature (deg, sum of the interior angle defects: Gauss-Bonnet)."""
    defect, area = angle_defects(x, faces)
    total = float(np.degrees(np.nansum(defect)))
    k = defect / np.maximum(area, 1e-300)
    n = len(x)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.concatenate([e, e[:, ::-1]])
    for _ in range(3):  # a boundary vertex of a corner may have only boundary neighbours
        known = np.isfinite(k)
        if known.all():
            break
        src = known[e[:, 1]]
        s = np.bincount(e[src, 0], weights=k[e[src, 1]], minlength=n)
        c = np.bincount(e[src, 0], minlength=n)
        fill = ~known & (c > 0)
        k[fill] = s[fill] / c[fill]
    return np.nan_to_num(k, nan=0.0), total


def from_mesh(x: np.ndarray, faces: np.ndarray, source: str) -> ShapeView:
    """A shape from any mesh (the relaxer's answer)."""
    k, total = vertex_gauss(np.asarray(x, float), np.asarray(faces))
    return ShapeView(x, faces, k, source, total)


def _subdivided(corners: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Split each triangle ``corners (T, 3, 2)`` into ``n**2``: points ``(T*P, 2)`` and
    faces ``(T*n*n, 3)`` indexing them (duplicates merged by the caller)."""
    ij = [(i, j) for i in range(n + 1) for j in range(n + 1 - i)]
    index = {p: k for k, p in enumerate(ij)}
    bary = np.array([[1 - (i + j) / n, i / n, j / n] for i, j in ij])
    local = []
    for i in range(n):
        for j in range(n - i):
            local.append((index[i, j], index[i + 1, j], index[i, j + 1]))
            if i + j < n - 1:
                local.append((index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]))
    local = np.array(local)
    points = np.einsum("pk,tkd->tpd", bary, corners).reshape(-1, 2)
    faces = (local[None] + len(ij) * np.arange(len(corners))[:, None, None]).reshape(-1, 3)
    return points, faces


def _merge(points: np.ndarray, faces: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    key = np.round(points / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return points[first], inverse.reshape(-1)[faces]


def isometry_mesh(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Reference points ``(N, 2)`` mm and faces ``(F, 3)`` on which the cone, anti-cone
    or array isometry is exactly piecewise linear (see the module docstring)."""
    if layout.name not in ISOMETRY_PATTERNS:
        raise RenderError(f"no closed-form isometry for pattern {layout.name!r}")
    p = layout.params
    nx, ny = int(p.get("nx", 1)), int(p.get("ny", 1))
    w, h = float(p["width_mm"]), float(p["height_mm"])
    hx, hy = w / nx / 2, h / ny / 2
    gamma = layout.material.gamma
    # where the interfaces v = +-gamma u leave the cell: on its sides or its top and bottom
    ux, uy = min(hx, hy / gamma), min(hy, gamma * hx)
    ring = np.array([[hx, -hy], [hx, -uy], [hx, uy], [hx, hy], [ux, hy], [-ux, hy], [-hx, hy],
                     [-hx, uy], [-hx, -uy], [-hx, -hy], [-ux, -hy], [ux, -hy]])
    gap = np.linalg.norm(ring - np.roll(ring, 1, axis=0), axis=1)
    ring = ring[gap > 1e-12 * max(hx, hy)]
    fan = np.stack([np.zeros_like(ring), ring, np.roll(ring, -1, axis=0)], axis=1)  # (T, 3, 2)
    u, v = fan[:, 1] - fan[:, 0], fan[:, 2] - fan[:, 0]
    fan = fan[np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]) > 1e-12 * hx * hy]
    cells = nx * ny
    n = max(1, min(6, int(math.sqrt(TARGET_FACES / (len(fan) * cells)))))
    ci, cj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    centres = np.column_stack([-w / 2 + (2 * ci.ravel() + 1) * hx, -h / 2 + (2 * cj.ravel() + 1) * hy])
    corners = (fan[None] + centres[:, None, None, :]).reshape(-1, 3, 2)
    points, faces = _subdivided(corners, n)
    return _merge(points, faces, 1e-9 * max(w, h))


def isometry_shape(layout: Layout) -> ShapeView:
    """The exact isometry (pyramid or saddle per cell) of a cone-type layout."""
    from maskgen.isometry import isometric_shape

    points, faces = isometry_mesh(layout)
    x = isometric_shape(layout, points)
    name = "saddle" if layout.name == "anticone" else "pyramid"
    k, total = vertex_gauss(x, faces)
    return ShapeView(x, faces, k, f"exact isometry ({name}), the thin-sheet limit", total)


def revolution_shape(R_mm: np.ndarray, psi_mm: np.ndarray, z_mm: np.ndarray, *,
                     rings: int = 32, sectors: int = 72, source: str = "forward isometry") -> ShapeView:
    """A surface of revolution from its profile on the reference grid ``R_mm``: distance
    from the axis ``psi_mm`` and height ``z_mm`` (NaN where it does not embed: cut off).
    The axis is z; the pole (R = 0) is one vertex."""
    R = np.asarray(R_mm, float)
    ok = np.isfinite(psi_mm) & np.isfinite(z_mm)
    if ok.sum() < 2:
        raise RenderError("the profile has fewer than two embeddable points")
    R, psi, z = R[ok], np.asarray(psi_mm, float)[ok], np.asarray(z_mm, float)[ok]
    radii = np.linspace(R[0], R[-1], rings + 1)
    pole = radii[0] <= 1e-12 * radii[-1]
    phi = np.linspace(0, 2 * np.pi, sectors, endpoint=False)
    ring_r = radii[1:] if pole else radii
    P = np.interp(ring_r, R, psi)
    Z = np.interp(ring_r, R, z)
    x = np.column_stack([(P[:, None] * np.cos(phi)).ravel(), (P[:, None] * np.sin(phi)).ravel(),
                         np.repeat(-Z, sectors)])
    k = np.arange(sectors)
    faces = []
    for r in range(len(ring_r) - 1):
        a, b = r * sectors + k, r * sectors + (k + 1) % sectors
        c, d = a + sectors, b + sectors
        faces += [np.column_stack([a, b, d]), np.column_stack([a, d, c])]
    if pole:
        x = np.vstack([[0.0, 0.0, -np.interp(0.0, R, z)], x])
        faces = [f + 1 for f in faces] + [np.column_stack([np.zeros(sectors, int), k + 1, (k + 1) % sectors + 1])]
    faces = np.concatenate(faces)
    kv, total = vertex_gauss(x, faces)
    return ShapeView(x, faces, kv, source, total)


def gauss_limit(gauss: np.ndarray) -> float:
    """Colour-scale limit for Gauss curvature, 1/mm^2: 1.25 times the 98th percentile of
    |K| (headroom, so that a uniform curvature is not drawn in the darkest colour and its
    shading stays visible), or 5 % of the largest |K| where curvature is concentrated at
    a few vertices (an isometry's tips); 1 for a flat sheet."""
    k = np.abs(np.asarray(gauss, float))
    k = k[np.isfinite(k)]
    if not k.size or k.max() == 0:
        return 1.0
    top = float(k.max())
    p98 = float(np.percentile(k, 98))
    return 1.25 * p98 if p98 >= 1e-3 * top else 0.05 * top
