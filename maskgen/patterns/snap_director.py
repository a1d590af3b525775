"""Snap an interface curve to compatible curves of a patterned director
(docs/director.md §4).

As :mod:`maskgen.patterns.snap` does for a monodomain, stations are placed along the
user's curve; between stations P -> T the walk follows one family of compatible
curves for arclength ``a`` and then the other for ``b`` so that it lands on T.  The
straight decomposition of the chord on the two compatible directions at its midpoint
gives ``(a, b)``; Newton's method on the traced end point
(:func:`maskgen.director.trace.trace`; Broyden's update of the Jacobian) makes the
landing exact (to 1e-10 of the
tooth).  Each leg is a traced compatible curve, drawn as chords of at most
``chord`` times the length over which the director turns by a radian (the distance
to a centred field's defect; a grid's shortest turning length).  The joints
between legs are the pattern's tips; their deficits come from the exact leg
tangents by angle sums in the local director's frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from maskgen.director.curvature import vertex_deficit
from maskgen.director.field import DirectorField
from maskgen.director.trace import tangent, trace
from maskgen.errors import PatternError
from maskgen.material import Material

#: Polygon chord along a leg, as a fraction of the director's turning length there.
LEG_CHORD = 0.05
#: Newton iterations allowed to land a tooth on its station.
MAX_NEWTON = 30


@dataclass(frozen=True)
class FieldSnap:
    """The snapped interface: ``points (K, 2)`` mm, the joints ``joints (J, 2)`` with
    their leg tangents ``tangent_in``/``tangent_out (J, 2)`` (travel direction), and the
    number of stations."""

    points: np.ndarray
    joints: np.ndarray
    tangent_in: np.ndarray
    tangent_out: np.ndarray
    stations: int


def _directions(field: DirectorField, material: Material, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The four compatible directions (ccw, as Material orders them) at ``at`` and their
    families (+1 for +-theta's +theta line, -1 for the other)."""
    a = float(field.angle_rad(at.reshape(1, 2))[0])
    c, s = math.cos(a), math.sin(a)
    rot = np.array([[c, -s], [s, c]])
    return material.compatible_directions() @ rot.T, np.array([1, -1, 1, -1])


def _decompose(chord: np.ndarray, dirs: np.ndarray) -> tuple[int, float, float]:
    """Index i of the bracketing pair (dirs[i], dirs[i+1]) and the legs a, b >= 0."""
    ang = math.atan2(chord[1], chord[0]) % (2 * math.pi)
    dir_ang = np.mod(np.arctan2(dirs[:, 1], dirs[:, 0]), 2 * math.pi)
    span = np.mod(np.roll(dir_ang, -1) - dir_ang, 2 * math.pi)
    i = int(np.argmax(np.mod(ang - dir_ang, 2 * math.pi) < span))
    d1, d2 = dirs[i], dirs[(i + 1) % 4]
    det = d1[0] * d2[1] - d1[1] * d2[0]
    a = (chord[0] * d2[1] - chord[1] * d2[0]) / det
    b = (d1[0] * chord[1] - d1[1] * chord[0]) / det
    return i, float(a), float(b)


def _leg(field, material, start, family, heading, length, core):
    if length <= 0:
        return None
    curve = trace(field, material, start, family=family, heading=heading, length=length,
                  defect_core_mm=core, rtol=1e-11)
    if curve.stopped != "length":
        raise PatternError(f"the snapped interface runs into the director's defect near "
                           f"({curve.end[0]:.4g}, {curve.end[1]:.4g}) mm; keep the curve more "
                           f"than a tooth away from it, or use a smaller tooth")
    return curve


def _tooth(field, material, p, t, core, min_leg, last):
    """The one or two traced legs from p landing on t (or, for a degenerate tooth, one
    leg along the dominant family ending nearest t)."""
    chord = t - p
    length = math.hypot(chord[0], chord[1])
    dirs, fam = _directions(field, material, 0.5 * (p + t))
    i, a, b = _decompose(chord, dirs)
    j = (i + 1) % 4
    if min(a, b) < min_leg * length and not last:
        k, ln = (i, a) if a >= b else (j, b)
        leg = _leg(field, material, p, fam[k], dirs[k], ln, core)
        return [leg]
    d1, d2 = dirs[i], dirs[j]
    jac = previous = None
    for _ in range(MAX_NEWTON):
        first = _leg(field, material, p, fam[i], d1, a, core)
        mid = first.end if first is not None else p
        h2 = tangent(field, material, mid, fam[j], d2)[0]
        second = _leg(field, material, mid, fam[j], h2, b, core)
        end = second.end if second is not None else mid
        miss = end - t
        if math.hypot(miss[0], miss[1]) <= 1e-10 * length:
            break
        if jac is None:
            # to first order the end moves along the two families' tangents there
            jac = np.column_stack([tangent(field, material, end, fam[i], d1)[0],
                                   tangent(field, material, end, fam[j], h2)[0]])
        else:  # Broyden's update from the last step (the director turns along the legs)
            step_ab, step_miss = np.array([a, b]) - previous[0], miss - previous[1]
            denom = float(step_ab @ step_ab)
            if denom > 0:
                jac = jac + np.outer(step_miss - jac @ step_ab, step_ab) / denom
        previous = (np.array([a, b]), miss)
        da, db = np.linalg.solve(jac, -miss)
        a, b = max(a + da, 0.0), max(b + db, 0.0)
    else:
        raise PatternError(f"a zig-zag tooth from ({p[0]:.4g}, {p[1]:.4g}) to ({t[0]:.4g}, "
                           f"{t[1]:.4g}) mm did not land on its station; use a smaller tooth")
    return [leg for leg in (first, second) if leg is not None]


def apex_heights(stations: np.ndarray, field: DirectorField, material: Material) -> np.ndarray:
    """Signed height (mm) of each tooth's apex off its chord, from the straight
    decomposition at the chord's midpoint (what the straddle shift of
    :func:`maskgen.patterns.snap.snap` needs)."""
    out = np.zeros(len(stations) - 1)
    for k, (p, t) in enumerate(zip(stations[:-1], stations[1:])):
        chord = t - p
        length = math.hypot(chord[0], chord[1])
        if length == 0:
            continue
        dirs, _ = _directions(field, material, 0.5 * (p + t))
        i, a, _ = _decompose(chord, dirs)
        apex = a * dirs[i]
        out[k] = (chord[0] * apex[1] - chord[1] * apex[0]) / length
    return out


def snap_on_field(curve: np.ndarray, stations: np.ndarray, *, field: DirectorField,
                  material: Material, min_leg: float = 0.05, closed: bool = False,
                  chord: float = LEG_CHORD, sheet=None) -> FieldSnap:
    """Compatible zig-zag through ``stations (S, 2)`` mm on ``field``; where a leg
    crosses the edge of ``sheet`` (a polygon, optional) a vertex is put exactly on
    the leg there, so clipping to the sheet cuts no chord."""
    if not (0 < chord <= 0.5):
        raise PatternError(f"chord={chord!r} must be in (0, 0.5]")
    span = float(np.max(np.ptp(stations, axis=0)))
    tooth = float(np.max(np.hypot(*np.diff(stations, axis=0).T)))
    core = 1e-3 * tooth
    line = shapely.LineString(curve)
    for defect in field.defects:
        near = float(line.distance(shapely.Point(defect.x_mm, defect.y_mm)))
        if near <= 0.5 * tooth:
            raise PatternError(f"the curve passes {near:.3g} mm from the director's defect at "
                               f"({defect.x_mm:g}, {defect.y_mm:g}) mm, under "
                               f"half a tooth ({0.5 * tooth:g} mm): no compatible zig-zag is "
                               "defined there; move the curve or use a smaller tooth")

    cuts = None
    if sheet is not None:
        edge = sheet.boundary

        def cuts(xy):
            xy = np.asarray(xy, float).reshape(-1, 2)
            d = shapely.distance(shapely.points(xy), edge)
            return np.where(shapely.contains_xy(sheet, xy[:, 0], xy[:, 1]), d, -d)

    def step(xy):
        return np.maximum(chord * np.minimum(field.turn_length_mm(xy), 10 * span), 1e-6 * span)

    pts = [stations[0]]
    joints, t_in, t_out = [], [], []
    p = stations[0].copy()
    last = len(stations) - 2
    prev_end_tangent = first_start_tangent = None
    for k in range(len(stations) - 1):
        t = stations[k + 1]
        if math.hypot(*(t - p)) == 0:
            continue
        for leg in _tooth(field, material, p, t, core, min_leg, k == last):
            poly = leg.polyline(step, cuts=cuts)
            start_t = tangent(field, material, leg.points[0], leg.family, poly[1] - poly[0])[0]
            if prev_end_tangent is None:
                first_start_tangent = start_t
            else:
                joints.append(leg.points[0])
                t_in.append(prev_end_tangent)
                t_out.append(start_t)
            pts.extend(poly[1:])
            prev_end_tangent = tangent(field, material, leg.end, leg.family, poly[-1] - poly[-2])[0]
        p = pts[-1].copy()
    out = np.array(pts)
    if closed and prev_end_tangent is not None:
        out[-1] = out[0]
        joints.append(out[0])  # the ring closes: the last leg runs into the first
        t_in.append(prev_end_tangent)
        t_out.append(first_start_tangent)
    return FieldSnap(out, np.array(joints).reshape(-1, 2), np.array(t_in).reshape(-1, 2),
                     np.array(t_out).reshape(-1, 2), len(stations))


def joint_tips(snap: FieldSnap, field: DirectorField, material: Material, lit_left: bool,
               keep) -> list[tuple[float, float, float]]:
    """``(x, y, deficit_rad)`` at every joint that ``keep(xy)`` accepts (inside the sheet)
    and that is a real corner (the legs change family)."""
    out = []
    for v, tin, tout in zip(snap.joints, snap.tangent_in, snap.tangent_out):
        if abs(tin[0] * tout[1] - tin[1] * tout[0]) < 1e-9 or not keep(v):
            continue
        if lit_left:  # lit sector ccw from the outgoing leg to the reversed incoming one
            d = vertex_deficit(field, material, v, tout, -tin)
        else:
            d = vertex_deficit(field, material, v, -tin, tout)
        if abs(d) > 1e-9:
            out.append((float(v[0]), float(v[1]), d))
    return out
