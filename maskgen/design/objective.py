"""Target height maps and the distance of a relaxed sheet to one, after a rigid alignment.

A target is a surface ``z = h(x, y)`` in the frame of the activated sheet, mm
(:class:`HeightTarget`).  The distance of relaxed positions ``x (N, 3)`` to it is the
area-weighted mean square of the vertical gaps after the best rigid motion::

    J(x) = min over R, c of  1/2 sum_v w_v r_v^2,    r_v = z'_v - h(x'_v, y'_v),
    x'_v = R (x_v - xbar) + c e_z,   xbar = sum_u w_u x_u,
    w_v = lumped reference area / total  (sum w = 1)

so ``sqrt(2 J)`` is the RMS gap, mm: the sheet's centroid stays over the target's origin
and the alignment is a rotation and a vertical shift, solved by Gauss-Newton to
stationarity; by the envelope theorem
``dJ/dx_v = R^T (w_v r_v n_v - w_v sum_u w_u r_u n_u)``, ``n_v = (-h_x, -h_y, 1)``
(docs/design.md §1).  The
vertical gap is the distance along z, not to the nearest point: for the gentle
slopes of a texture (|grad h| <= 0.5) they differ by at most 1 - cos(atan 0.5) = 11 %.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from maskgen.errors import DesignError

HeightFunction = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True, eq=False)
class HeightTarget:
    """A target surface ``z = h(x, y)``, mm.

    Attributes
    ----------
    name : str
        ``bump``, ``ridge``, ``saddle``, ``dimples``, ``sphere``, ``cone`` or a file name.
    params : dict
        What made it (for the report), lengths in mm.
    height : float
        Height scale, mm (the peak-to-valley of the target over the sheet): the
        report's relative errors are per this.
    evaluate : callable
        ``xy (P, 2) mm -> (h, dh/dx, dh/dy)``, each ``(P,)``.
    """

    name: str
    params: dict
    height: float
    evaluate: HeightFunction = field(repr=False)

    def __call__(self, xy: np.ndarray):
        return self.evaluate(np.asarray(xy, dtype=np.float64))


def _gaussians(centres: np.ndarray, sigma: float, amplitude: float) -> HeightFunction:
    def f(xy):
        d = xy[:, None, :] - centres[None]
        g = amplitude * np.exp(-np.sum(d * d, -1) / (2 * sigma ** 2))
        return g.sum(1), -(g * d[..., 0]).sum(1) / sigma ** 2, -(g * d[..., 1]).sum(1) / sigma ** 2
    return f


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise DesignError(f"{name}={value!r} must be a finite length in mm > 0")
    return value


def bump(*, height: float, width: float) -> HeightTarget:
    """Gaussian bump ``h = H exp(-r^2 / (2 s^2))``, ``s = width / 4`` (width = +-2 s), mm."""
    height, width = _positive("height", height), _positive("width", width)
    return HeightTarget("bump", {"height": height, "width": width}, height,
                        _gaussians(np.zeros((1, 2)), width / 4, height))


def dimples(*, nx: int, ny: int, pitch: float, depth: float) -> HeightTarget:
    """``nx x ny`` Gaussian dimples of ``depth`` mm on a grid of ``pitch`` mm, centred.

    Each dimple has ``s = pitch / 6`` (its +-2 s width is 2/3 of the pitch).
    """
    if not (isinstance(nx, int) and isinstance(ny, int) and 1 <= nx <= 50 and 1 <= ny <= 50):
        raise DesignError(f"dimples {nx}x{ny}: both counts must be integers in 1..50")
    pitch, depth = _positive("pitch", pitch), _positive("depth", depth)
    cx = (np.arange(nx) - (nx - 1) / 2) * pitch
    cy = (np.arange(ny) - (ny - 1) / 2) * pitch
    centres = np.column_stack([np.repeat(cx, ny), np.tile(cy, nx)])
    return HeightTarget("dimples", {"nx": nx, "ny": ny, "pitch": pitch, "depth": depth}, depth,
                        _gaussians(centres, pitch / 6, -depth))


def ridge(*, height: float, width: float) -> HeightTarget:
    """Gaussian ridge along x, ``h = H exp(-y^2 / (2 s^2))``, ``s = width / 4``, mm."""
    height, width = _positive("height", height), _positive("width", width)
    s = width / 4

    def f(xy):
        g = height * np.exp(-xy[:, 1] ** 2 / (2 * s * s))
        return g, np.zeros(len(xy)), -g * xy[:, 1] / (s * s)
    return HeightTarget("ridge", {"height": height, "width": width}, height, f)


def saddle(*, curvature_radius: float, extent: float) -> HeightTarget:
    """``h = (x^2 - y^2) / (2 A)``; ``extent`` (the sheet half-width, mm) sets the height scale."""
    a, extent = _positive("curvature_radius", curvature_radius), _positive("extent", extent)
    return HeightTarget("saddle", {"curvature_radius": a}, extent ** 2 / a,
                        lambda xy: ((xy[:, 0] ** 2 - xy[:, 1] ** 2) / (2 * a), xy[:, 0] / a,
                                    -xy[:, 1] / a))


def sphere(*, curvature_radius: float, extent: float) -> HeightTarget:
    """Spherical cap ``h = A - sqrt(A^2 - r^2)`` (defined for r < A; clamped beyond)."""
    a, extent = _positive("curvature_radius", curvature_radius), _positive("extent", extent)

    def f(xy):
        r2 = np.minimum(np.sum(xy * xy, 1), (0.999 * a) ** 2)
        root = np.sqrt(a * a - r2)
        return a - root, xy[:, 0] / root, xy[:, 1] / root
    rim = min(extent, 0.999 * a)
    return HeightTarget("sphere", {"curvature_radius": a}, a - math.sqrt(a * a - rim * rim), f)


def cone(*, half_angle_deg: float, extent: float) -> HeightTarget:
    """Cone ``h = r cot(alpha)``, ``alpha`` the angle between generator and axis."""
    alpha = math.radians(float(half_angle_deg))
    if not (0 < alpha < math.pi / 2):
        raise DesignError(f"half_angle_deg={half_angle_deg!r} must be in (0, 90)")
    extent = _positive("extent", extent)
    cot = 1 / math.tan(alpha)

    def f(xy):
        r = np.sqrt(np.sum(xy * xy, 1) + 1e-300)
        return cot * r, cot * xy[:, 0] / r, cot * xy[:, 1] / r
    return HeightTarget("cone", {"half_angle_deg": float(half_angle_deg)}, cot * extent, f)


def grid_target(name: str, x_mm: np.ndarray, y_mm: np.ndarray, z_mm: np.ndarray) -> HeightTarget:
    """A height map on a regular grid (``z (ny, nx)`` mm at ``x (nx,)``, ``y (ny,)``),
    bicubic (scipy's RectBivariateSpline), centred on the sheet by its own centre."""
    from scipy.interpolate import RectBivariateSpline

    x_mm, y_mm, z_mm = (np.asarray(v, dtype=np.float64) for v in (x_mm, y_mm, z_mm))
    if z_mm.shape != (len(y_mm), len(x_mm)) or len(x_mm) < 4 or len(y_mm) < 4:
        raise DesignError(f"height map must be at least 4 x 4 with z (ny, nx); got {z_mm.shape}")
    if not np.all(np.isfinite(z_mm)):
        raise DesignError("height map has non-finite heights")
    if np.any(np.diff(x_mm) <= 0) or np.any(np.diff(y_mm) <= 0):
        raise DesignError("height map coordinates must increase along each axis")
    cx, cy = 0.5 * (x_mm[0] + x_mm[-1]), 0.5 * (y_mm[0] + y_mm[-1])
    spline = RectBivariateSpline(y_mm - cy, x_mm - cx, z_mm, kx=3, ky=3)
    lo = np.array([x_mm[0] - cx, y_mm[0] - cy])
    hi = -lo

    def f(xy):
        p = np.clip(xy, lo, hi)
        return (spline.ev(p[:, 1], p[:, 0]), spline.ev(p[:, 1], p[:, 0], dy=1),
                spline.ev(p[:, 1], p[:, 0], dx=1))
    span = float(z_mm.max() - z_mm.min())
    if not span > 0:
        raise DesignError("height map is flat: nothing to design")
    return HeightTarget(name, {"nx": len(x_mm), "ny": len(y_mm)}, span, f)


def _rotation(w: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(w))
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if theta < 1e-12:
        return np.eye(3) + k
    return np.eye(3) + math.sin(theta) / theta * k + (1 - math.cos(theta)) / theta ** 2 * k @ k


@dataclass(frozen=True, eq=False)
class Distance:
    """The aligned distance of one shape: ``value`` (J, mm^2), ``grad (N, 3)`` mm,
    ``residual (N,)`` vertical gaps mm, ``rotation (3, 3)``, ``translation (3,)`` mm,
    ``aligned (N, 3)`` mm, the alignment's stationarity ``stationarity`` (mm^2) and its
    vertical shift ``shift`` mm (the warm start of the next alignment: ``(rotation, shift)``)."""

    value: float
    grad: np.ndarray
    residual: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    aligned: np.ndarray
    stationarity: float
    shift: float = 0.0

    @property
    def rms(self) -> float:
        return math.sqrt(2 * self.value)

    @property
    def max(self) -> float:
        return float(np.max(np.abs(self.residual)))


def vertex_weights(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Lumped reference areas per vertex ``(N,)``, normalised to sum 1."""
    p = points[faces]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    w = np.bincount(faces.ravel(), np.repeat(area / 3, 3), len(points))
    return w / w.sum()


def _initial_alignment(d: np.ndarray, weights: np.ndarray) -> list[np.ndarray]:
    """Rotations that make the sheet's mean plane horizontal (weighted PCA of the
    centred positions ``d``), facing up and facing down: two starts."""
    _, _, vt = np.linalg.svd(d * np.sqrt(weights)[:, None], full_matrices=False)
    if np.linalg.det(vt) < 0:
        vt[2] *= -1
    return [vt, np.diag([1.0, -1.0, -1.0]) @ vt]


def _mean_gap(y: np.ndarray, target: HeightTarget, weights: np.ndarray) -> float:
    return float(weights @ (target(y[:, :2])[0] - y[:, 2]))


def aligned_distance(x: np.ndarray, target: HeightTarget, weights: np.ndarray, *,
                     start: tuple[np.ndarray, float] | None = None,
                     max_steps: int = 500) -> Distance:
    """``J`` and ``dJ/dx`` of positions ``x (N, 3)`` mm (module docstring).

    The sheet's weighted centroid is held over the target's origin (in plane): the
    alignment is a rotation and a vertical shift ``c_z``.  Without that a developable
    target (a cone) could be matched by a flat sheet slid far down its side.
    ``start = (rotation, c_z)`` warm-starts it; by default it starts from the sheet as
    it lies and from its mean plane made horizontal both ways up, keeping the closest
    (the alignment has local minima).
    """
    x = np.asarray(x, dtype=np.float64)
    d = x - weights @ x
    if start is None:
        found = []
        for rot in (np.eye(3), *_initial_alignment(d, weights)):
            cz = _mean_gap(d @ rot.T, target, weights)
            found.append(aligned_distance(x, target, weights, start=(rot, cz), max_steps=max_steps))
        return min(found, key=lambda dist: dist.value)
    rot, cz = np.array(start[0], float), float(start[1])
    ez = np.array([0.0, 0.0, 1.0])
    mu = 1e-8

    def state(rot, cz):
        y = d @ rot.T + cz * ez
        h, hx, hy = target(y[:, :2])
        r = y[:, 2] - h
        n = np.column_stack([-hx, -hy, np.ones(len(y))])
        jac = np.column_stack([np.cross(y - cz * ez, n), np.ones(len(y))])       # (N, 4)
        return y, r, n, jac

    for _ in range(max_steps):
        y, r, n, jac = state(rot, cz)
        grad4 = jac.T @ (weights * r)
        value = 0.5 * float(weights @ (r * r))
        if np.linalg.norm(grad4) <= 1e-13 * math.sqrt(max(value, 1e-300)) * (1 + np.abs(y).max()):
            break
        normal = jac.T @ (weights[:, None] * jac)
        damp = mu * (np.trace(normal) / 4 + 1e-300)
        delta = -np.linalg.solve(normal + damp * np.eye(4), grad4)
        trial_rot, trial_cz = _rotation(delta[:3]) @ rot, cz + delta[3]
        _, rt, _, _ = state(trial_rot, trial_cz)
        if 0.5 * float(weights @ (rt * rt)) <= value:
            u, _, vt = np.linalg.svd(trial_rot)
            rot, cz, mu = u @ vt, trial_cz, max(mu / 10, 1e-12)
        else:
            mu *= 10
            if mu > 1e8:
                break
    y, r, n, jac = state(rot, cz)
    wrn = (weights * r)[:, None] * n
    # x'_v = R (x_v - sum_u w_u x_u) + c_z e_z: the centring moves every vertex.
    grad = (wrn - weights[:, None] * wrn.sum(axis=0)) @ rot
    translation = cz * ez - rot @ (weights @ x)
    return Distance(value=0.5 * float(weights @ (r * r)), grad=grad, residual=r, rotation=rot,
                    translation=translation, aligned=y,
                    stationarity=float(np.linalg.norm(jac.T @ (weights * r))), shift=cz)
