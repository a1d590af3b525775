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
