"""Exact isometries of the on/off cone metrics (docs/physics.md §3.3).

These are the cheapest models of a cone, anti-cone or cone-array scene: piecewise
linear maps of the flat sheet whose metric equals the target metric exactly
(``diag(lam_par**2, lam_perp**2)`` where lit, identity where dark).  The relaxer can
start from them; tests check their metric against the layout by finite differences.

Pyramid (cone cell centred at c, lit wedges containing y)::

    (x, y) -> (lam x, y, -max(s |x - cx|, s |y - cy| / gamma)),   s = sqrt(1 - lam**2)

Saddle (anti-cone, lit wedges containing x)::

    lit:  z = -(s / gamma) (y - cy) sign(x - cx)      dark: z = -s (x - cx) sign(y - cy)

Smooth cones (:func:`smooth_isometry`, the relaxer's start for a cone or anti-cone):
the same metric is also exactly the cone ``X = rho c(alpha)`` over a closed curve on
the unit sphere, a circle for a deficit and a two-lobed e-cone for a surplus, whose
folds are spread over hundreds of tiny creases instead of four (maskgen/relax/seeds.py).
"""
from __future__ import annotations

import math

import numpy as np

from maskgen.errors import PatternError
from maskgen.layout import Layout


def _cells(layout: Layout, xy: np.ndarray):
    p = layout.params
    nx, ny = p.get("nx", 1), p.get("ny", 1)
    w, h = p["width_mm"], p["height_mm"]
    x0, y0 = -w / 2, -h / 2
    hx, hy = w / nx / 2, h / ny / 2
    i = np.clip(np.floor((xy[:, 0] - x0) / (2 * hx)), 0, nx - 1)
    j = np.clip(np.floor((xy[:, 1] - y0) / (2 * hy)), 0, ny - 1)
    return xy[:, 0] - (x0 + (2 * i + 1) * hx), xy[:, 1] - (y0 + (2 * j + 1) * hy)


def _shape(layout: Layout, xy: np.ndarray, saddle: bool) -> np.ndarray:
    xy = np.asarray(xy, float).reshape(-1, 2)
    m = layout.material
    s, gamma, lam = m.pyramid_slope, m.gamma, m.lam_par
    u, v = _cells(layout, xy)
    if saddle:
        lit = np.abs(v) <= gamma * np.abs(u)
        z = np.where(lit, -(s / gamma) * v * np.sign(u), -s * u * np.sign(v))
    else:
        z = -np.maximum(s * np.abs(u), s * np.abs(v) / gamma)
    return np.column_stack([lam * xy[:, 0], xy[:, 1], z])


def pyramid_shape(layout: Layout, xy: np.ndarray) -> np.ndarray:
    """The pyramid of each cone cell (cone, array): ``xy (N, 2)`` mm -> ``(N, 3)`` mm."""
    return _shape(layout, xy, saddle=False)


def saddle_shape(layout: Layout, xy: np.ndarray) -> np.ndarray:
    """The four-facet saddle of each anti-cone cell: ``xy (N, 2)`` mm -> ``(N, 3)`` mm."""
    return _shape(layout, xy, saddle=True)


def isometric_shape(layout: Layout, xy: np.ndarray) -> np.ndarray:
    """Map reference points ``xy (N, 2)`` mm to the exact isometry, ``(N, 3)`` mm.

    The isometry is the one the layout's pattern registers
    (:attr:`maskgen.patterns.registry.Pattern.isometry`: the pyramid for ``cone`` and
    ``array``, the saddle for ``anticone``); x is contracted by ``lam_par`` about the
    sheet centre, y kept, z from the folds above.
    """
    from maskgen.patterns.registry import find_pattern, patterns

    pattern = find_pattern(layout.name)
    if pattern is None or pattern.isometry is None:
        known = ", ".join(p.name for p in patterns() if p.isometry is not None)
        raise PatternError(f"no closed-form isometry for pattern {layout.name!r} "
                           f"(available: {known})")
    return pattern.isometry(layout, xy)


def _cone_sectors(layout: Layout, saddle: bool):
    """Rays (K,) rad and sector maps (K, 2, 2) of a single cone/anti-cone cell."""
    m = layout.material
    theta = math.atan(m.gamma)
    rays = np.array([-theta, theta, np.pi - theta, np.pi + theta])
    lit = np.diag([m.lam_par, m.lam_perp])
    # sector 0 contains +x: lit for the anti-cone (saddle), dark for the cone
    maps = np.array([lit, np.eye(2), lit, np.eye(2)] if saddle else [np.eye(2), lit, np.eye(2), lit])
    return rays, maps


def smooth_cone_shape(layout: Layout, xy: np.ndarray, *, phase: float | None = None,
                      core: float | None = None, n: int | None = None, curve=None) -> np.ndarray:
    """The least-bending smooth cone isometry of a one-cell cone or anti-cone (N, 3) mm.

    ``X = rho c(alpha)`` about the cell centre (:mod:`maskgen.relax.seeds`): a right
    circular cone where the sectors close up (deficit), the two-lobed e-cone where they
    open up (surplus).  The e-cone's curve minimises the bending of a cone on this
    sheet, ``integral kappa_g^2 log(rho_max(alpha) / core) d alpha`` (``rho_max`` the
    developed distance to the sheet edge, ``core`` mm the blunted tip, default 2 % of
    the cell's half-side; its lobes at ``phase`` rad from +x if given).  Exact: every
    piece (a sector of the pattern inside one facet of the curve's geodesic polygon)
    maps rigidly after the contraction.  The tip is up (z < 0 elsewhere) for the cone,
    as for the pyramid.  ``curve`` (:func:`maskgen.relax.seeds.cone_curve`'s) replaces
    the least-bending one.
    """
    from maskgen.relax.seeds import CURVE_VERTICES, cone_curve, cone_map, developed_polar

    p = layout.params
    if p.get("nx", 1) * p.get("ny", 1) != 1 or layout.name not in ("cone", "anticone"):
        raise PatternError(f"smooth_cone_shape takes a one-cell cone or anticone, not {layout.name!r}")
    xy = np.asarray(xy, float).reshape(-1, 2)
    u, v = _cells(layout, xy)
    rays, maps = _cone_sectors(layout, saddle=layout.name == "anticone")
    rho, alpha, total = developed_polar(np.column_stack([u, v]), rays, maps)
    # developed angle of the +x axis: half of sector 0's (it is symmetric about x)
    a0 = math.atan2(maps[0][1, 1] * math.sin(-rays[0]), maps[0][0, 0] * math.cos(rays[0]))
    ring = np.asarray(layout.sheet.exterior.coords)
    t = np.linspace(0, 1, 4001)[:-1]
    edge = np.concatenate([ring[k] + np.outer(t, ring[k + 1] - ring[k]) for k in range(len(ring) - 1)])
    centre = xy[0] - np.array([u[0], v[0]]) if len(xy) else np.zeros(2)
    e_rho, e_alpha, _ = developed_polar(edge - centre, rays, maps)
    order = np.argsort(e_alpha)
    core = 0.02 * 0.5 * min(p["width_mm"], p["height_mm"]) if core is None else float(core)

    def weight(s):
        r = np.interp(np.mod(s + a0, total), e_alpha[order], e_rho[order], period=total)
        return np.log(np.maximum(r / core, 1.0))

    if curve is None:
        curve = cone_curve(total, n=n or CURVE_VERTICES, phase=phase, weight=weight)
    x = cone_map(rho, alpha - a0, curve)
    c = xy - np.column_stack([u, v])           # cell centres
    return x + np.column_stack([c, np.zeros(len(c))]) * [layout.material.lam_par, 1.0, 0.0]


def smooth_isometry(layout: Layout, xy: np.ndarray, *, core: float | None = None):
    """``(X (N, 3) mm, name)``: the smooth exact isometry a thin sheet of this layout
    relaxes towards, the relaxer's start (:func:`smooth_cone_shape`: a right circular
    cone for a cone, the two-lobed e-cone for an anti-cone; ``core`` mm, the blunted
    tip's size, weights the e-cone's bending)."""
    from maskgen.relax.seeds import developed_polar

    x = smooth_cone_shape(layout, xy, core=core)
    _, _, total = developed_polar(np.zeros((1, 2)), *_cone_sectors(layout, layout.name == "anticone"))
    return x, ("circular cone isometry" if total <= 2 * np.pi else "e-cone isometry")
