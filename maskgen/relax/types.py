"""Value objects shared by the relaxer's stages: mesher -> metric -> energy -> solver.

The relaxer knows meshes and metrics, not masks or devices: dependencies point one way.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from maskgen.errors import GeometryError


@dataclass(frozen=True)
class Mesh:
    """A triangulated flat reference sheet.

    Attributes
    ----------
    points : (N, 2) float64
        Reference (flat) vertex positions, mm.
    faces : (F, 3) int64
        Vertex indices, counter-clockwise in the reference plane.
    region : (F,) int64
        Per-face label: 1 lit, 0 dark (on/off designs); 0 everywhere otherwise.
    min_angle_deg : float
        Smallest triangle angle, deg (the mesher's reported quality).
    coarse : Mesh or None
        The mesh this one subdivides (:func:`maskgen.relax.mesh.subdivide`): its
        vertices are this mesh's first ``coarse.n_vertices``, so a solution on it can
        be compared with one on this mesh vertex by vertex (the error estimate).
    """

    points: np.ndarray
    faces: np.ndarray
    region: np.ndarray = field(default=None)  # type: ignore[assignment]
    min_angle_deg: float = float("nan")
    coarse: "Mesh | None" = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.ascontiguousarray(self.points, dtype=np.float64)
        faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
            raise GeometryError(f"mesh points must be (N >= 3, 2); got {pts.shape}")
        if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) < 1:
            raise GeometryError(f"mesh faces must be (F >= 1, 3); got {faces.shape}")
        if faces.min() < 0 or faces.max() >= len(pts):
            raise GeometryError("mesh faces index missing vertices")
        region = (np.zeros(len(faces), np.int64) if self.region is None
                  else np.ascontiguousarray(self.region, dtype=np.int64))
        if region.shape != (len(faces),):
            raise GeometryError(f"region must be (F,) = ({len(faces)},); got {region.shape}")
        if self.coarse is not None and not (
                isinstance(self.coarse, Mesh) and self.coarse.n_vertices <= len(pts)
                and np.array_equal(self.coarse.points, pts[:self.coarse.n_vertices])):
            raise GeometryError("coarse mesh must be a Mesh whose vertices are this mesh's first ones")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "region", region)

    @property
    def n_vertices(self) -> int:
        return len(self.points)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    def face_areas(self) -> np.ndarray:
        """Signed reference areas (F,), mm^2 (positive for counter-clockwise faces)."""
        p = self.points[self.faces]
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])

    def centroids(self) -> np.ndarray:
        """Face centroids (F, 2), mm."""
        return self.points[self.faces].mean(axis=1)


@dataclass(frozen=True)
class MetricField:
    """Target (activated) metric and thickness per face.

    Attributes
    ----------
    abar : (F, 2, 2) float64
        Cartesian target metric ``a_bar`` of each face in reference coordinates
        (docs/physics.md §1: ``Q diag(lam_par^2, lam_perp^2) Q^T`` lit, identity dark).
    thickness : (F,) float64
        Sheet thickness per face, mm.
    """

    abar: np.ndarray
    thickness: np.ndarray

    def __post_init__(self) -> None:
        abar = np.ascontiguousarray(self.abar, dtype=np.float64)
        t = np.ascontiguousarray(self.thickness, dtype=np.float64)
        if abar.ndim != 3 or abar.shape[1:] != (2, 2):
            raise GeometryError(f"abar must be (F, 2, 2); got {abar.shape}")
        if t.shape != (len(abar),):
            raise GeometryError(f"thickness must be (F,) = ({len(abar)},); got {t.shape}")
        if not (np.all(np.isfinite(abar)) and np.all(np.isfinite(t)) and np.all(t > 0)):
            raise GeometryError("metric and thickness must be finite, thickness > 0")
        det = abar[:, 0, 0] * abar[:, 1, 1] - abar[:, 0, 1] * abar[:, 1, 0]
        if np.any(det <= 0) or np.any(abar[:, 0, 0] <= 0):
            raise GeometryError("target metric must be positive definite on every face")
        object.__setattr__(self, "abar", abar)
        object.__setattr__(self, "thickness", t)
