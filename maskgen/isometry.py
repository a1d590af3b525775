"""Exact isometries of the on/off cone metrics (docs/physics.md §3.3).

These are the cheapest models of a cone, anti-cone or cone-array scene: piecewise
linear maps of the flat sheet whose metric equals the target metric exactly
(``diag(lam_par**2, lam_perp**2)`` where lit, identity where dark).  The relaxer can
start from them; tests check their metric against the layout by finite differences.

Pyramid (cone cell centred at c, lit wedges containing y)::

    (x, y) -> (lam x, y, -max(s |x - cx|, s |y - cy| / gamma)),   s = sqrt(1 - lam**2)

Saddle (anti-cone, lit wedges containing x)::

    lit:  z = -(s / gamma) (y - cy) sign(x - cx)      dark: z = -s (x - cx) sign(y - cy)
"""
from __future__ import annotations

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
