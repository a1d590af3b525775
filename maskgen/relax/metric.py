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

A smoothly varying metric is given to each face through the target lengths of its
three edges (``Quadrature.EDGES``, the default for disks): every edge's length is its
length in the target metric, integrated along the reference edge, so the two faces of
an edge agree on it and the piecewise-flat target is compatible wherever the smooth
one is (a Regge metric, docs/physics.md §5.2).  Sampling the metric once per face
(``CENTROID``, ``THREE_POINT``) gives neighbouring faces lengths of a shared edge that
differ at first order in the element size; the relaxed shape then carries that
first-order stretching error (measured: 4.1 % of the radius off the designed sphere
cap at 256 vertices, against 0.4 % with edge lengths).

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
#: 3-point Gauss-Legendre rule on [0, 1] (exact for quintics): positions and weights.
_GAUSS_S = 0.5 + 0.5 * np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GAUSS_W = np.array([5.0, 8.0, 5.0]) / 18.0


class Quadrature(str, Enum):
    """How a smoothly varying target metric is given to each face.

    ``EDGES``: from the target lengths of the face's three edges (compatible across
    edges, second-order accurate); ``CENTROID`` / ``THREE_POINT``: ``lam_par``
    sampled at the centroid, or averaged over the 3-point rule.
    """

    CENTROID = "centroid"
    THREE_POINT = "3-point"
    EDGES = "edges"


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


def edge_lengths_metric(points: np.ndarray, faces: np.ndarray,
                        metric_at: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Per-face Cartesian metric ``(F, 2, 2)`` from the target lengths of its edges.

    Each edge ``p -> q`` of the reference mesh gets the length of the straight
    reference segment in the target metric ``g``,
    ``l = integral_0^1 sqrt(e^T g(p + s e) e) ds`` with ``e = q - p`` (3-point
    Gauss-Legendre), computed once per edge so that both of its faces see the very
    same value; the face's metric is the one flat metric with those three lengths::

        abar_e = [[l01^2, (l01^2 + l02^2 - l12^2) / 2],      abar = E^-T abar_e E^-1,
                  [  .  ,  l02^2                     ]]       E = [p1 - p0, p2 - p0]

    Parameters
    ----------
    points : (N, 2) float64
        Reference vertices, mm.
    faces : (F, 3) int64
        Counter-clockwise faces.
    metric_at : callable
        ``xy (..., 2) mm -> (..., 2, 2)``, the target metric at reference points.

    Returns
    -------
    (F, 2, 2) float64
        NaN on a face whose three lengths violate the triangle inequality (a metric
        varying too fast for the element size).
    """
    n = len(points)
    a = faces.ravel()
    b = faces[:, [1, 2, 0]].ravel()                      # face edges 01, 12, 20
    key = np.minimum(a, b) * n + np.maximum(a, b)
    unique, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    p, q = points[a[first]], points[b[first]]
    e = q - p
    xy = p[:, None, :] + _GAUSS_S[None, :, None] * e[:, None, :]       # (E, 3, 2)
    g = metric_at(xy)                                                  # (E, 3, 2, 2)
    length = np.sqrt(np.einsum("ea,eqab,eb->eq", e, g, e)) @ _GAUSS_W
    return _flat_metric_of_lengths(points, faces, (length ** 2)[inverse].reshape(-1, 3))


def _flat_metric_of_lengths(points: np.ndarray, faces: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """Cartesian ``(F, 2, 2)`` flat metric with squared edge lengths ``l2 (F, 3)``
    (edges 01, 12, 20), ``abar = E^-T abar_e E^-1`` (see :func:`edge_lengths_metric`)."""
    l01, l12, l20 = l2[:, 0], l2[:, 1], l2[:, 2]
    abar_e = np.empty((len(faces), 2, 2))
    abar_e[:, 0, 0], abar_e[:, 1, 1] = l01, l20
    abar_e[:, 0, 1] = abar_e[:, 1, 0] = 0.5 * (l01 + l20 - l12)
    corners = points[faces]
    basis = np.stack([corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]], axis=-1)
    inv = np.linalg.inv(basis)
    abar = np.einsum("fba,fbc,fcd->fad", inv, abar_e, inv)
    det = abar_e[:, 0, 0] * abar_e[:, 1, 1] - abar_e[:, 0, 1] ** 2
    abar[~(det > 0)] = np.nan
    return abar


def chord_corrected_metric(mesh: Mesh, metric: MetricField,
                           surface: Callable[[np.ndarray], np.ndarray]) -> MetricField:
    """The target metric with each edge's length along the surface replaced by its chord.

    :func:`edge_lengths_metric` gives an edge the length of the surface curve over the
    straight reference segment; the flat triangle's edge is the straight chord between
    its ends, shorter by ``kappa^2 l^3 / 24`` where that curve bends with curvature
    ``kappa`` (normal and geodesic).  That O(h^2) excess, larger where elements are
    larger, makes a graded mesh stretch unevenly.  It is removed using a surface close
    to the answer (docs/physics.md §5.2)::

        l_chord = l - excess,   excess = 4/3 (|X(m) - X(p)| + |X(q) - X(m)| - |X(q) - X(p)|)

    ``m`` the segment's midpoint: the two-chord polygon recovers 3/4 of a smooth
    curve's excess over its chord.  Only the curvature of ``X`` enters, so an error in
    it changes the lengths at O(h^2) times that error, never at first order.

    Parameters
    ----------
    mesh : Mesh
        Reference mesh, mm.
    metric : MetricField
        Per-face target metric (edge lengths ``l^2 = e^T abar e`` per face).
    surface : callable
        ``xy (..., 2) mm -> (..., 3) mm``, a surface close to the answer (for a disk, its
        forward isometry).

    Returns
    -------
    MetricField
        Same thickness; a face whose corrected lengths fail the triangle inequality keeps
        its metric.
    """
    mesh = _check_mesh(mesh)
    faces, corners = mesh.faces, mesh.points[mesh.faces]
    l2 = np.empty((mesh.n_faces, 3))
    for k, (a, b) in enumerate(((0, 1), (1, 2), (2, 0))):
        p, q = corners[:, a], corners[:, b]
        xp, xm, xq = (np.asarray(surface(v), float) for v in (p, 0.5 * (p + q), q))
        if xp.shape != (mesh.n_faces, 3) or not np.all(np.isfinite(xp)):
            raise GeometryError("surface(xy) must map (F, 2) mm to finite (F, 3) mm")
        excess = (np.linalg.norm(xm - xp, axis=1) + np.linalg.norm(xq - xm, axis=1)
                  - np.linalg.norm(xq - xp, axis=1)) * (4 / 3)
        length = np.sqrt(np.einsum("fa,fab,fb->f", q - p, metric.abar, q - p))
        l2[:, k] = np.maximum(length - excess, 0.0) ** 2
    abar = _flat_metric_of_lengths(mesh.points, faces, l2)
    ok = np.isfinite(abar[:, 0, 0])
    out = metric.abar.copy()
    out[ok] = abar[ok]
    return MetricField(abar=out, thickness=metric.thickness)


def _boundary_vertices(faces: np.ndarray, n: int) -> np.ndarray:
    """Boolean ``(N,)``: vertices on an edge of one face only."""
    a, b = faces.ravel(), faces[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * n + np.maximum(a, b)
    unique, count = np.unique(key, return_counts=True)
    on = np.zeros(n, bool)
    on[unique[count == 1] // n] = on[unique[count == 1] % n] = True
    return on


def _check_mesh(mesh: object) -> Mesh:
    if not isinstance(mesh, Mesh):
        raise GeometryError(f"mesh must be a maskgen.relax.types.Mesh; got {type(mesh).__name__}")
    return mesh


def _lit_faces(mesh: Mesh, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Face centroids ``(F, 2)`` and which faces are lit ``(F,) bool`` (centroid inside
    ``layout.lit``), checked against the mesh's own region labels where it has them."""
    centroids = mesh.centroids()
    lit = shapely.contains_xy(layout.lit, centroids[:, 0], centroids[:, 1])
    if np.any(mesh.region != 0):
        disagree = int(np.sum(lit != (mesh.region == 1)))
        if disagree:
            raise GeometryError(
                f"mesh region labels disagree with the layout's lit region on {disagree} of "
                f"{mesh.n_faces} faces: was the mesh made for another layout?")
    return centroids, lit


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
    centroids, lit = _lit_faces(mesh, layout)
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
                     quadrature: Quadrature | str = Quadrature.EDGES) -> MetricField:
    """Target metric of a grey-scale azimuthal design (docs/physics.md §4).

    ``a_bar(x) = Q(phi) diag(lam^2, lam^(-2 nu)) Q(phi)^T`` with ``phi`` the polar angle
    of ``x`` plus pi/2 (director along the circle) and ``lam = lam_par(|x|)``, given to
    each face as::

        quadrature="edges":     the flat metric with the target lengths of the face's
                                three edges (see :func:`edge_lengths_metric`);
                                neighbouring faces agree on every edge
        quadrature="centroid":  a_bar at the centroid
        quadrature="3-point":   a_bar at the centroid with lam the mean of
                                lam_par(|x_q|) over the 3-point rule (barycentric
                                (2/3, 1/6, 1/6) and permutations)

    ``edges`` is second-order accurate and compatible (the relaxed shape converges
    at second order); the per-face samples leave a first-order mismatch between
    neighbouring faces and are kept for comparison.  A face on which the edge lengths
    fail the triangle inequality (only where ``lam_par`` varies by tens of percent
    across one element) falls back to its centroid sample.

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
    quadrature : {"edges", "centroid", "3-point"}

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
        raise GeometryError(f"quadrature={quadrature!r} must be 'edges', 'centroid' or "
                            "'3-point'") from None
    t = face_thickness(thickness, mesh.n_faces)
    corners = mesh.points[mesh.faces]                       # (F, 3, 2)
    centroids = corners.mean(axis=1)

    # Chords of a hole's rim dip inside the hole: radii are kept within the rims'.
    radii = np.hypot(mesh.points[:, 0], mesh.points[:, 1])
    rims = radii[_boundary_vertices(mesh.faces, mesh.n_vertices)]
    r_max = float(radii.max())
    r_min = float(rims.min()) if rims.min() < (1 - 1e-6) * rims.max() else 0.0

    def metric_at(xy: np.ndarray, lam: np.ndarray | None = None) -> np.ndarray:
        if lam is None:
            r = np.clip(np.hypot(xy[..., 0], xy[..., 1]).ravel(), r_min, r_max)
            lam = _evaluate(lam_par_of_R, r).reshape(xy.shape[:-1])
        phi = np.arctan2(xy[..., 1], xy[..., 0]) + math.pi / 2
        return director_metric(phi, lam, np.exp(-float(nu) * np.log(lam)))

    if rule is Quadrature.THREE_POINT:
        q = np.einsum("qk,fkd->fqd", _THREE_POINT, corners)  # (F, 3, 2)
        r = np.clip(np.linalg.norm(q, axis=2).ravel(), r_min, r_max)
        lam = _evaluate(lam_par_of_R, r).reshape(-1, 3).mean(axis=1)
        return MetricField(abar=metric_at(centroids, lam), thickness=t)
    abar = metric_at(centroids)
    if rule is Quadrature.EDGES:
        edges = edge_lengths_metric(mesh.points, mesh.faces, metric_at)
        ok = np.isfinite(edges[:, 0, 0])
        abar[ok] = edges[ok]
    return MetricField(abar=abar, thickness=t)


def director_onoff_metric(mesh: Mesh, layout: Layout, thickness: float | np.ndarray,
                          director=None) -> MetricField:
    """Target metric of an on/off layout on a patterned director (docs/director.md §5).

    Lit faces (centroid in ``layout.lit``) want ``Q(phi(x)) diag(lam_par^2,
    lam_perp^2) Q(phi(x))^T`` with ``phi(x)`` the local director angle, given through
    the target lengths of their three edges (:func:`edge_lengths_metric`: the metric
    integrated along each edge, second-order accurate); dark faces keep ``I``.  An
    interface edge is shared by a lit face, which sees its lit length, and a dark
    one, which sees its reference length: they agree exactly where the interface is
    compatible, so an incompatible join stores stretching and a compatible one does
    not.  A face whose three lengths fail the triangle inequality (a director turning
    by tens of degrees across one element, next to a defect) takes its centroid
    sample instead.

    Parameters
    ----------
    mesh : Mesh
    layout : Layout
    thickness : float or (F,) array_like
        mm.
    director : maskgen.director.DirectorField, optional
        Default ``layout.director``; without either, the layout's uniform director.

    Returns
    -------
    MetricField
    """
    mesh = _check_mesh(mesh)
    if not isinstance(layout, Layout):
        raise GeometryError(f"layout must be a maskgen Layout; got {type(layout).__name__}")
    field = layout.director if director is None else director
    if field is None:
        return onoff_metric(mesh, layout, thickness)
    t = face_thickness(thickness, mesh.n_faces)
    centroids, lit = _lit_faces(mesh, layout)
    material = layout.material

    def metric_at(xy: np.ndarray) -> np.ndarray:
        return director_metric(field.angle_rad(xy), np.float64(material.lam_par),
                               np.float64(material.lam_perp))

    abar = np.broadcast_to(np.eye(2), (mesh.n_faces, 2, 2)).copy()
    if lit.any():
        sampled = metric_at(centroids[lit])
        edges = edge_lengths_metric(mesh.points, mesh.faces[lit], metric_at)
        ok = np.isfinite(edges[:, 0, 0])
        sampled[ok] = edges[ok]
        abar[lit] = sampled
    return MetricField(abar=abar, thickness=t)
