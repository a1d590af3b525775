"""Compatible curves on a director field: the interfaces a lit/dark pattern may use.

A lit/dark interface keeps its length only where its tangent makes the compatible
angle theta with the *local* director (docs/physics.md §2; docs/director.md §2).  Two
families of such curves pass through every point that is not a defect::

    dx/ds = R(sigma theta) n(x),      sigma = +1 or -1,  s the reference arclength,

with ``R`` the rotation and ``n`` the director.  ``n`` is a line field, so the
orientation of ``n`` is chosen at every step to continue the tangent of the step
before (within one step the field turns by far less than 90 deg).  The integrator
is scipy's adaptive Dormand-Prince 8(5,3) (``DOP853``), stepped by hand so the
orientation can follow and the walk can stop at a boundary (found by root-finding
on the step's dense output) or before the core of a defect.

On the azimuthal field the families are the logarithmic spirals
``r = r0 exp(-+ phi tan theta)`` at angle theta to the circles; :func:`log_spiral`
is that closed form in arclength, the tracer's test oracle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from maskgen.director.field import DirectorField
from maskgen.errors import GeometryError
from maskgen.material import Material

#: Default relative accuracy of the integration (of the field's length scale).
RTOL = 1e-12
#: Most accepted steps of one walk (a walk that needs more reports ``stopped="steps"``).
MAX_STEPS = 200_000


@dataclass(frozen=True)
class TracedCurve:
    """One traced compatible curve.

    ``s (M,)`` arclength at the accepted steps (mm, from 0), ``points (M, 2)`` mm,
    ``family`` +1 / -1 (the sign of theta to the director), ``stopped`` why the walk
    ended (``"length"``, ``"boundary"``, ``"defect"``, ``"steps"``), ``nit`` steps.
    ``evaluate(s)`` gives points anywhere along it from the integrator's dense output.
    """

    s: np.ndarray
    points: np.ndarray
    family: int
    stopped: str
    nit: int
    _pieces: tuple = ()

    @property
    def length_mm(self) -> float:
        return float(self.s[-1])

    @property
    def end(self) -> np.ndarray:
        return self.points[-1]

    def evaluate(self, s: np.ndarray) -> np.ndarray:
        """Points ``(K, 2)`` mm at arclengths ``s (K,)`` within ``[0, length]``."""
        s = np.atleast_1d(np.asarray(s, float))
        if len(self._pieces) == 0:
            return np.broadcast_to(self.points[0], (len(s), 2)).copy()
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self._pieces) - 1)
        out = np.empty((len(s), 2))
        for piece in np.unique(k):
            sel = k == piece
            out[sel] = self._pieces[piece](s[sel]).T
        return out

    def polyline(self, chord: Callable[[np.ndarray], np.ndarray] | float, *,
                 cuts: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
        """Points ``(K, 2)`` along the curve, consecutive ones at most ``chord`` mm
        apart in arclength (a number, or a function of position: e.g. a fraction of
        the distance to a defect); the first and last points are the curve's ends.

        ``cuts``, ``xy (K, 2) -> (K,)`` signed values, adds the points of the curve
        where it changes sign (found on the dense output): a boundary then cuts the
        polyline at a vertex that lies on the curve, not through a chord.
        """
        L = self.length_mm
        if L == 0:
            return self.points[:1].copy()
        if callable(chord):
            s = [0.0]
            while s[-1] < L:
                h = float(chord(self.evaluate([s[-1]]))[0])
                if not h > 0:
                    raise GeometryError(f"chord length {h!r} must be > 0 mm")
                s.append(min(L, s[-1] + h))
            grid = np.array(s)
        else:
            n = max(1, math.ceil(L / float(chord) - 1e-12))
            grid = L * np.arange(n + 1) / n
        pts = self.evaluate(grid)
        pts[0], pts[-1] = self.points[0], self.points[-1]
        if cuts is not None and len(grid) > 1:
            value = np.asarray(cuts(pts), float)
            change = np.flatnonzero(np.sign(value[:-1]) * np.sign(value[1:]) < 0)
            if len(change):
                from scipy.optimize import brentq  # on use: `maskgen relax` imports this module

                roots = [brentq(lambda u: float(cuts(self.evaluate([u]))[0]), grid[k], grid[k + 1],
                                xtol=1e-14 * max(1.0, L)) for k in change]
                grid = np.sort(np.concatenate([grid, roots]))
                keep = np.concatenate([[True], np.diff(grid) > 0])
                grid = grid[keep]
                pts = self.evaluate(grid)
                pts[0], pts[-1] = self.points[0], self.points[-1]
        return pts


def tangent(field: DirectorField, material: Material, xy: np.ndarray, family: int,
            reference: np.ndarray | None = None) -> np.ndarray:
    """Unit tangents ``(N, 2)`` of the ``family`` (+1/-1) compatible curves at ``xy``,
    oriented to make an acute angle with ``reference`` (``(2,)`` or ``(N, 2)``)."""
    n = field.vectors(np.asarray(xy, float).reshape(-1, 2))
    th = family * material.theta_rad
    c, s = math.cos(th), math.sin(th)
    t = np.column_stack([c * n[:, 0] - s * n[:, 1], s * n[:, 0] + c * n[:, 1]])
    if reference is not None:
        flip = np.einsum("ij,ij->i", t, np.broadcast_to(reference, t.shape)) < 0
        t[flip] *= -1
    return t


def _field_scale(field: DirectorField, xy: np.ndarray, fallback: float) -> float:
    """Length over which the director turns by about a radian near ``xy``, mm."""
    if field.kind == "uniform":
        return fallback
    return float(max(field.turn_length_mm(xy)[0], 1e-300))


def trace(field: DirectorField, material: Material, start, *, family: int = 1,
          heading=None, length: float, inside: Callable[[np.ndarray], float] | None = None,
          defect_core_mm: float = 0.0, rtol: float = RTOL) -> TracedCurve:
    """Trace the ``family`` compatible curve from ``start`` for ``length`` mm.

    Parameters
    ----------
    field : DirectorField
    material : Material
        Sets theta (``material.theta_rad``).
    start : (2,) mm
    family : {+1, -1}
        Tangent at ``+theta`` or ``-theta`` to the local director.
    heading : (2,), optional
        Which way along the curve to walk: the tangent makes an acute angle with it
        (default: along ``R(family theta) n(start)`` as the field orients ``n``).
    length : float
        Arclength to trace, mm (> 0).
    inside : callable, optional
        ``xy (2,) -> signed value``, > 0 inside the region to stay in; the walk
        stops where it reaches 0 (found to rounding on the step's dense output).
    defect_core_mm : float
        Stop this close to a defect (the director turns too fast to follow there).
    rtol : float
        Relative accuracy of each step (absolute: rtol times the field's length
        scale at the start).

    Returns
    -------
    TracedCurve
    """
    if family not in (1, -1):
        raise GeometryError(f"family={family!r} must be +1 or -1")
    if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
        raise GeometryError(f"length={length!r} must be a length in mm > 0")
    x0 = np.asarray(start, float).reshape(2)
    if not np.all(np.isfinite(x0)):
        raise GeometryError(f"start={start!r} must be two finite numbers (mm)")
    if field.defects and field.distance_to_defect(x0)[0] <= defect_core_mm:
        raise GeometryError(f"start ({x0[0]:g}, {x0[1]:g}) mm lies within {defect_core_mm:g} mm of a "
                            "director defect, where no compatible direction is defined")
    ref = tangent(field, material, x0, family)[0] if heading is None else np.asarray(heading, float)
    state = {"ref": tangent(field, material, x0, family, ref)[0]}

    th = family * material.theta_rad
    c, s = math.cos(th), math.sin(th)

    def rhs(_s, x):  # tangent() for one point, in plain floats
        nx, ny = field.vector_at(float(x[0]), float(x[1]))
        tx, ty = c * nx - s * ny, s * nx + c * ny
        ref = state["ref"]
        if tx * ref[0] + ty * ref[1] < 0:
            tx, ty = -tx, -ty
        return np.array([tx, ty])

    scale = _field_scale(field, x0, length)
    atol = rtol * max(scale, 1e-12)
    # scipy.integrate and scipy.optimize on use (~0.5 s CPU): every `maskgen relax`
    # imports this module through the pattern registry
    from scipy.integrate import DOP853
    from scipy.optimize import brentq

    # steps no longer than a tenth of the field's scale: the orientation test then
    # never has to decide between two nearly opposite tangents
    solver = DOP853(rhs, 0.0, x0, float(length), rtol=rtol, atol=atol,
                    max_step=0.1 * scale if field.kind != "uniform" else np.inf)
    s_list, x_list, pieces = [0.0], [x0.copy()], []
    stopped = "length"
    nit = 0
    while solver.status == "running":
        if nit >= MAX_STEPS:
            stopped = "steps"
            break
        solver.step()
        nit += 1
        if solver.status == "failed":
            raise GeometryError(f"tracing from ({x0[0]:g}, {x0[1]:g}) mm failed: {solver.status}")
        dense = solver.dense_output()
        s_new, x_new = solver.t, solver.y.copy()
        cut = None
        if inside is not None and inside(x_new) <= 0:
            cut = brentq(lambda u: inside(dense(u)), solver.t_old, s_new, xtol=1e-15 * max(1.0, s_new),
                         rtol=4 * np.finfo(float).eps) if inside(dense(solver.t_old)) > 0 else solver.t_old
            stopped = "boundary"
        elif field.defects and defect_core_mm > 0 and \
                field.distance_to_defect(x_new)[0] <= defect_core_mm:
            cut = brentq(lambda u: field.distance_to_defect(dense(u))[0] - defect_core_mm,
                         solver.t_old, s_new, xtol=1e-15 * max(1.0, s_new))
            stopped = "defect"
        if cut is not None:
            if cut > s_list[-1]:
                s_list.append(float(cut))
                x_list.append(dense(cut))
                pieces.append(dense)
            break
        s_list.append(float(s_new))
        x_list.append(x_new)
        pieces.append(dense)
        state["ref"] = tangent(field, material, x_new, family, state["ref"])[0]
        if field.kind != "uniform":
            solver.max_step = 0.1 * _field_scale(field, x_new, length)
    return TracedCurve(np.array(s_list), np.array(x_list), family, stopped, nit, tuple(pieces))


def lit_length_mismatch(field: DirectorField, material: Material, curve: TracedCurve,
                        *, chords: int = 16) -> np.ndarray:
    """``|L_lit / L - 1|`` of every step of ``curve`` (``(M - 1,)``), measured from its
    geometry.

    Each step is cut into ``chords``, ``2 chords`` and ``4 chords`` chords of its dense
    output; the reference length is the sum of chord lengths and the lit length the
    sum of ``sqrt(c^T a_bar(m) c)`` with ``a_bar`` the lit metric (docs/physics.md §1)
    at the chord's midpoint ``m``; both are extrapolated (Romberg: the errors run in
    even powers of the chord) to the curve's lengths.  No tangent of the tracer is
    used: this measures the traced geometry against the metric, an independent route.
    """
    lam2 = np.array([material.lam_par ** 2, material.lam_perp ** 2])
    out = np.zeros(max(len(curve.s) - 1, 0))
    if len(out) == 0:
        return out
    levels = []
    for m in (chords, 2 * chords, 4 * chords):
        u = np.linspace(0.0, 1.0, m + 1)
        s = (curve.s[:-1, None] + np.diff(curve.s)[:, None] * u[None, :])     # (M-1, m+1)
        pts = curve.evaluate(s.ravel()).reshape(len(out), m + 1, 2)
        c = np.diff(pts, axis=1)                                               # (M-1, m, 2)
        mid = 0.5 * (pts[:, 1:] + pts[:, :-1])
        n = field.vectors(mid)
        along = np.einsum("kmi,kmi->km", c, n)
        across = c[..., 0] * n[..., 1] - c[..., 1] * n[..., 0]
        ref = np.hypot(c[..., 0], c[..., 1]).sum(axis=1)
        lit = np.sqrt(lam2[0] * along ** 2 + lam2[1] * across ** 2).sum(axis=1)
        levels.append((ref, lit))
    (r1, l1), (r2, l2), (r4, l4) = levels

    def romberg(a, b, c):
        ab = (4 * b - a) / 3
        bc = (4 * c - b) / 3
        return (16 * bc - ab) / 15

    ref, lit = romberg(r1, r2, r4), romberg(l1, l2, l4)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.abs(lit - ref) / ref
    return np.where(ref > 0, out, 0.0)


def log_spiral(field: DirectorField, material: Material, start, s: np.ndarray,
               family: int = 1, outward: bool | None = None) -> np.ndarray:
    """The closed form of the compatible curves of an azimuthal field, ``(K, 2)`` mm.

    About the centre c, with ``r0, phi0`` the polar coordinates of ``start``: the
    curve at angle theta to the circles has ``dr/ds = -+ sin theta`` and
    ``r dphi/ds = cos theta``, so (docs/director.md §2)::

        r(s) = r0 + sigma_r s sin(theta),    phi(s) = phi0 + sigma_phi ln(r/r0) / (sigma_r tan theta)

    i.e. ``r = r0 exp(sigma_r sigma_phi (phi - phi0) tan theta)``.  ``family`` +1 with
    the counter-clockwise ``e_phi`` orientation turns inwards (sigma_r = -1,
    sigma_phi = +1); ``outward`` reverses the walk.
    """
    if field.kind != "azimuthal":
        raise GeometryError("the log-spiral closed form is for the azimuthal field")
    cx, cy = field.center_mm
    x0 = np.asarray(start, float)
    r0 = math.hypot(x0[0] - cx, x0[1] - cy)
    phi0 = math.atan2(x0[1] - cy, x0[0] - cx)
    th = material.theta_rad
    sign_r = -family
    sign_phi = 1
    if outward is not None and outward != (sign_r > 0):
        sign_r, sign_phi = -sign_r, -sign_phi
    s = np.asarray(s, float)
    r = r0 + sign_r * s * math.sin(th)
    phi = phi0 + sign_phi * np.log(r / r0) / (sign_r * math.tan(th))
    return np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi)])
