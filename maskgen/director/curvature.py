"""Gauss curvature a lit/dark design concentrates on a patterned director
(docs/director.md §3): at pattern vertices (angle sums), along curved interfaces
(the jump of geodesic curvature) and at the centre of a centred field (closed form).
"""
from __future__ import annotations

import math

import numpy as np

from maskgen.director.field import DirectorField
from maskgen.material import Material


def vertex_deficit(field: DirectorField, material: Material, point, lit_from, lit_to) -> float:
    """Angular deficit (rad; < 0 a surplus) at a pattern vertex, by angle sums.

    The lit sector runs counter-clockwise from direction ``lit_from`` to ``lit_to``
    (the tangents of its two interfaces leaving the vertex, mm); its angle in the lit
    metric ``diag(lam_par^2, lam_perp^2)`` of the local director, minus its flat
    angle, is what the sector gains; the deficit is minus that gain (the dark side
    keeps its angle).  docs/physics.md §3.2 for the monodomain; here the frame is
    the director at ``point``.
    """
    a = float(field.angle_rad(np.asarray(point, float).reshape(1, 2))[0])
    c, s = math.cos(a), math.sin(a)
    rot = np.array([[c, s], [-s, c]])
    u1 = rot @ np.asarray(lit_from, float)
    u2 = rot @ np.asarray(lit_to, float)
    return float(-material.sector_angle_change(u1[None], u2[None])[0])


def spiral_edge_curvature(material: Material, r_from: float, r_to: float, *,
                          lit_outside: bool) -> float:
    """Total Gauss curvature (rad) along a compatible log-spiral interface of an
    azimuthal disk between radii ``r_from`` and ``r_to`` (mm).

    A log spiral at angle theta to the circles has geodesic curvature
    ``cos(theta)/r`` in the flat (dark) metric and ``(lam_par/lam_perp) cos(theta)/r``
    in the lit one (the cone metric, unrolled: docs/director.md §3.2), both towards
    the centre; the interface carries the jump of geodesic curvature per unit length,
    ``kappa_B - kappa_A`` towards side B.  With ``ds = dr / sin(theta)``::

        K_edge = +- (1 - lam_par/lam_perp) cot(theta) ln(r_to / r_from)

    positive when the lit side is away from the centre (``lit_outside``).
    """
    ratio = material.lam_par / material.lam_perp
    th = material.theta_rad
    total = (1.0 - ratio) * math.cos(th) / math.sin(th) * abs(math.log(r_to / r_from))
    return total if lit_outside else -total


def azimuthal_sector_curvature(material: Material, lit_fraction: float) -> float:
    """Total Gauss curvature (rad) inside a circle of an azimuthal disk whose lit
    part is ``lit_fraction`` of every circle, the lit/dark interfaces compatible log
    spirals: ``2 pi F (1 - lam_par/lam_perp)`` (docs/director.md §3.3; Gauss-Bonnet
    on the circle, the turning at its crossings cancelling in pairs)."""
    return 2 * math.pi * lit_fraction * (1.0 - material.lam_par / material.lam_perp)


def lit_disk_deficit(field: DirectorField, material: Material) -> float:
    """Cone deficit (rad) of a fully lit disk on a centred field at angle A to the
    radial direction (azimuthal A = 90 deg, radial 0, spiral:A).

    In polar coordinates the lit metric is ``A dr^2 + 2 B r dr dphi + C r^2 dphi^2``
    with constant ``A, B, C``; completing the square makes it a cone of total angle
    ``2 pi C / (lam_par lam_perp)``, ``C = lam_par^2 sin^2 A + lam_perp^2 cos^2 A``
    (docs/director.md §3.4; Mostajeran, Warner, Ware & White 2016 treat these
    spiral cones).  Deficit ``2 pi (1 - C / (lam_par lam_perp))``; a circle of the
    sheet is compatible exactly when ``C = 1``.
    """
    alpha = field.spiral_angle_rad
    lp, lq = material.lam_par, material.lam_perp
    c = lp ** 2 * math.sin(alpha) ** 2 + lq ** 2 * math.cos(alpha) ** 2
    return 2 * math.pi * (1.0 - c / (lp * lq))


def azimuthal_edge_curvature(layout) -> tuple[np.ndarray, np.ndarray]:
    """Gauss curvature (rad) each interface segment of ``layout`` carries, for a layout
    on an azimuthal director with compatible interfaces: ``(midpoints (N, 2) mm,
    K (N,) rad)``.

    Every compatible curve of the azimuthal field is a log spiral, with geodesic
    curvature ``cos(theta)/r`` (dark) and ``(lam_par/lam_perp) cos(theta)/r`` (lit)
    towards the centre (:func:`spiral_edge_curvature`); a chord of length ``l`` at
    radius ``r`` carries ``+-(1 - lam_par/lam_perp) cos(theta) l / r``, + where the lit
    side faces away from the centre (lit lies left of each edge of the oriented rings).
    """
    import shapely

    from maskgen.layout import interface_segments

    field = layout.director
    if field is None or field.kind != "azimuthal":
        raise ValueError("azimuthal_edge_curvature needs a layout on an azimuthal director")
    segs = interface_segments(shapely.orient_polygons(layout.lit), layout.sheet, layout.tolerance_mm)
    mid = segs.mean(axis=1) - np.asarray(field.center_mm)
    d = segs[:, 1] - segs[:, 0]
    length = np.hypot(d[:, 0], d[:, 1])
    r = np.hypot(mid[:, 0], mid[:, 1])
    left = np.column_stack([-d[:, 1], d[:, 0]])
    outside = np.einsum("ij,ij->i", left, mid) > 0
    m = layout.material
    k = (1.0 - m.lam_par / m.lam_perp) * math.cos(m.theta_rad) * length / r
    return segs.mean(axis=1), np.where(outside, k, -k)


def curvature_within(layout, centre, radius_mm: float) -> float:
    """Predicted Gauss curvature (rad) inside the disk ``|x - centre| <= radius_mm``:
    the tips' deficits plus the edges' share (:func:`azimuthal_edge_curvature`, by
    chord midpoint) -- what Gauss-Bonnet on the relaxed surface should find there."""
    c = np.asarray(centre, float)
    mid, k = azimuthal_edge_curvature(layout)
    inside = np.hypot(*(mid - c).T) <= radius_mm
    tips = sum(t.angle_rad for t in layout.tips
               if math.hypot(t.x_mm - c[0], t.y_mm - c[1]) <= radius_mm)
    return float(tips + k[inside].sum())


def ramp_weights(distance, inner_mm: float, outer_mm: float) -> np.ndarray:
    """Weight 1 within ``inner_mm``, 0 beyond ``outer_mm``, linear between: the mean
    over radii ``rho`` uniform in ``[inner, outer]`` of the disk ``d <= rho``'s
    indicator (``inner == outer``: that disk)."""
    d = np.asarray(distance, float)
    if outer_mm <= inner_mm:
        return (d <= inner_mm).astype(float)
    return np.clip((outer_mm - d) / (outer_mm - inner_mm), 0.0, 1.0)


def junction_predictions(layout, centres, inner_mm: float, outer_mm: float) -> np.ndarray:
    """Predicted Gauss curvature (rad) about each of ``centres (M, 2)`` mm, averaged over
    the disks of radius ``inner_mm .. outer_mm`` (:func:`ramp_weights`): the tips'
    deficits and the edges' share (:func:`azimuthal_edge_curvature`, by chord
    midpoint) -- :func:`curvature_within` averaged over those radii, the interface
    segments found once for all centres.  Gauss-Bonnet on the relaxed surface
    (the angle defects weighted the same way) should find it there."""
    c = np.asarray(centres, float).reshape(-1, 2)
    mid, k = azimuthal_edge_curvature(layout)
    tips = np.array([[t.x_mm, t.y_mm] for t in layout.tips]).reshape(-1, 2)
    tip_k = np.array([t.angle_rad for t in layout.tips])
    out = np.empty(len(c))
    for i, p in enumerate(c):
        out[i] = (ramp_weights(np.hypot(*(tips - p).T), inner_mm, outer_mm) @ tip_k
                  + ramp_weights(np.hypot(*(mid - p).T), inner_mm, outer_mm) @ k)
    return out
