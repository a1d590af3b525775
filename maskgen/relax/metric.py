"""Target metric per face: what each triangle of the reference sheet wants to become.

A flat patch whose director makes angle ``phi`` with the x axis and which stretches by
``lam_par`` along it and ``lam_perp = lam_par**(-nu)`` across it wants the metric
(docs/physics.md §1)::

    a_bar = Q(phi) diag(lam_par^2, lam_perp^2) Q(phi)^T,    Q(phi) = [[cos, -sin],
                                                                      [sin,  cos]]

- on/off designs (docs/physics.md §3): lit faces take the layout's material and
  uniform director, dark faces keep ``a_bar = I``;
- grey-scale azimuthal disks (docs/physics.md §4, paper eqs 2-8): the director runs
  along circles about the origin, ``phi = atan2(y, x) + pi/2``, and ``lam_par`` is a
  function of the reference radius R.

Thickness is a scalar or one value per face, mm.
"""
from __future__ import annotations

import math
from enum import Enum
from typing import Callable

import numpy as np
import shapely

from maskgen.errors import GeometryError
from maskgen.layout import Layout
from maskgen.relax.types import Mesh, MetricField

#: Barycentric coordinates of the 3-point rule (Strang & Fix), exact for quadratics.
_THREE_POINT = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


class Quadrature(str, Enum):
    """Where ``lam_par(R)`` is sampled on each face."""

    CENTROID = "centroid"
    THREE_POINT = "3-point"


def director_metric(phi: np.ndarray, lam_par: np.ndarray, lam_perp: np.ndarray) -> np.ndarray:
    """``Q(phi) diag(lam_par^2, lam_perp^2) Q(phi)^T`` for each face.

    Parameters
    ----------
    phi : (F,) float64
        Director angle to the x axis, rad.
    lam_par, lam_perp : (F,) float64
        Stretches along and across the director (dimensionless, > 0).

    Returns
    -------
    (F, 2, 2) float64
    """
    c, s = np.cos(phi), np.sin(phi)
    along, across = np.square(lam_par), np.square(lam_perp)
    out = np.empty(np.broadcast(phi, lam_par, lam_perp).shape + (2, 2))
    out[..., 0, 0] = along * c * c + across * s * s
    out[..., 1, 1] = along * s * s + across * c * c
    out[..., 0, 1] = out[..., 1, 0] = (along - across) * c * s
    return out


def face_thickness(thickness: float | np.ndarray, n_faces: int) -> np.ndarray:
    """Thickness per face ``(F,) float64`` mm from a scalar or an ``(F,)`` array.

    Raises
    ------
    GeometryError
        If a value is not finite and > 0, or the array has the wrong shape.
    """
    t = np.asarray(thickness, dtype=float)
    if t.ndim == 0:
        if not (math.isfinite(float(t)) and float(t) > 0):
            raise GeometryError(f"thickness={float(t)!r} must be a finite length in mm > 0")
        return np.full(n_faces, float(t))
    if t.shape != (n_faces,):
        raise GeometryError(f"thickness must be a scalar or (F,) = ({n_faces},) mm; got {t.shape}")
    bad = ~(np.isfinite(t) & (t > 0))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise GeometryError(
            f"thickness[{k}]={float(t[k])!r} must be a finite length in mm > 0 "
            f"({int(bad.sum())} bad face value(s))")
    return t.copy()


def _check_mesh(mesh: object) -> Mesh:
    if not isinstance(mesh, Mesh):
        raise GeometryError(f"mesh must be a maskgen.relax.types.Mesh; got {type(mesh).__name__}")
    return mesh


def onoff_metric(mesh: Mesh, layout: Layout, thickness: float | np.ndarray) -> MetricField:
    """Target metric of an on/off layout (docs/physics.md §1 and §3).

    A face is lit when its centroid lies in ``layout.lit``; lit faces get
    ``Q diag(lam_par^2, lam_perp^2) Q^T`` with the layout's material and
    ``director_rad``, dark faces the identity.

    Parameters
    ----------
    mesh : Mesh
        Reference mesh, ideally from :func:`maskgen.relax.mesh.mesh_layout` (no face
        straddles an interface).  If its ``region`` carries lit labels they must agree
        with the layout.
    layout : Layout
        The design.
    thickness : float or (F,) array_like
        Sheet thickness, mm (> 0, finite).

    Returns
    -------
    MetricField
        ``abar (F, 2, 2) float64``, ``thickness (F,) float64`` mm.

    Raises
    ------
    GeometryError
        Bad thickness, or a mesh whose lit labels disagree with the layout (a mesh made
        for another design).
    """
    mesh = _check_mesh(mesh)
    if not isinstance(layout, Layout):
        raise GeometryError(f"layout must be a maskgen Layout; got {type(layout).__name__}")
    t = face_thickness(thickness, mesh.n_faces)
    centroids = mesh.centroids()
    lit = shapely.contains_xy(layout.lit, centroids[:, 0], centroids[:, 1])
    if np.any(mesh.region != 0):
        disagree = int(np.sum(lit != (mesh.region == 1)))
        if disagree:
            raise GeometryError(
                f"mesh region labels disagree with the layout's lit region on {disagree} of "
                f"{mesh.n_faces} faces: was the mesh made for another layout?")
    material = layout.material
    abar = np.broadcast_to(np.eye(2), (mesh.n_faces, 2, 2)).copy()
    abar[lit] = director_metric(np.float64(layout.director_rad), np.float64(material.lam_par),
                                np.float64(material.lam_perp))
    return MetricField(abar=abar, thickness=t)


def _evaluate(lam_par_of_R: Callable, radius: np.ndarray) -> np.ndarray:
    """``lam_par_of_R`` at ``radius (N,)`` mm: one vectorised call, else one per value."""
    try:
        lam = np.asarray(lam_par_of_R(radius), dtype=float)
    except (TypeError, ValueError):
        lam = None
    if lam is None or lam.shape != radius.shape:
        lam = np.array([float(lam_par_of_R(float(r))) for r in radius])  # scalar-only callables
    bad = ~(np.isfinite(lam) & (lam > 0))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise GeometryError(
            f"lam_par_of_R({radius[k]:g} mm) = {float(lam[k])!r}: lambda_par must be finite "
            f"and > 0 ({int(bad.sum())} bad value(s))")
    return lam


def azimuthal_metric(mesh: Mesh, lam_par_of_R: Callable[[np.ndarray], np.ndarray],
                     nu: float, thickness: float | np.ndarray, *,
                     quadrature: Quadrature | str = Quadrature.CENTROID) -> MetricField:
    """Target metric of a grey-scale azimuthal design (docs/physics.md §4).

    ``a_bar = Q(phi) diag(lam^2, lam^(-2 nu)) Q(phi)^T`` with ``phi`` the polar angle of
    the face centroid plus pi/2 (director along the circle), and ``lam`` the stretch
    at the face's reference radius::

        quadrature="centroid":  lam = lam_par(|centroid|)
        quadrature="3-point":   lam = mean of lam_par(|x_q|) over the 3-point rule
                                (points at barycentric (2/3, 1/6, 1/6) and permutations)

    The 3-point rule follows a steep ``lam_par(R)`` better at 3x the calls.

    Parameters
    ----------
    mesh : Mesh
        Reference mesh of the disk, centred at the origin, mm.
    lam_par_of_R : callable
        ``lam_par(R)`` for reference radius R in mm (dimensionless, > 0); called with a
        ``(N,) float64`` array, or value by value if it only takes scalars.
    nu : float
        Exponent of the perpendicular stretch, ``lam_perp = lam_par**(-nu)`` (>= 0).
    thickness : float or (F,) array_like
        Sheet thickness, mm (> 0, finite).
    quadrature : {"centroid", "3-point"}

    Returns
    -------
    MetricField

    Raises
    ------
    GeometryError
        Bad ``nu``, thickness, quadrature, or a non-finite / non-positive ``lam_par``.
    """
    mesh = _check_mesh(mesh)
    if not callable(lam_par_of_R):
        raise GeometryError("lam_par_of_R must be a callable R_mm -> lambda_par")
    if isinstance(nu, bool) or not isinstance(nu, (int, float, np.floating)) \
            or not math.isfinite(nu) or nu < 0:
        raise GeometryError(f"nu={nu!r} must be a finite number >= 0")
    try:
        rule = Quadrature(quadrature)
    except ValueError:
        raise GeometryError(f"quadrature={quadrature!r} must be 'centroid' or '3-point'") from None
    t = face_thickness(thickness, mesh.n_faces)
    corners = mesh.points[mesh.faces]                       # (F, 3, 2)
    centroids = corners.mean(axis=1)
    if rule is Quadrature.CENTROID:
        lam = _evaluate(lam_par_of_R, np.linalg.norm(centroids, axis=1))
    else:
        q = np.einsum("qk,fkd->fqd", _THREE_POINT, corners)  # (F, 3, 2)
        lam = _evaluate(lam_par_of_R, np.linalg.norm(q, axis=2).ravel()).reshape(-1, 3).mean(axis=1)
    phi = np.arctan2(centroids[:, 1], centroids[:, 0]) + math.pi / 2
    lam_perp = np.exp(-float(nu) * np.log(lam))
    return MetricField(abar=director_metric(phi, lam, lam_perp), thickness=t)
