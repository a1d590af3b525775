"""Snap any interface curve to the nearest compatible zig-zag (docs/physics.md §3.6).

Stations are placed along the user's polyline (its sharp corners kept, the rest cut
into pieces no longer than ``tooth`` mm).  Between consecutive stations P -> T the
chord is written as ``a d_i + b d_j`` with ``d_i, d_j`` the two compatible directions
(+-theta, pi +- theta) bracketing it and ``a, b >= 0``; the zig-zag runs P -> P + a d_i
-> T.  A second pass shifts the stations by half the local tooth height across the
curve, so the zig-zag straddles the curve instead of lying on one side of it; the
pass with the smaller deviation wins.  Every segment is exactly along a compatible
direction; the price is the deviation from the curve, reported as the Hausdorff
distance (mm).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box
from shapely.ops import split

from maskgen.errors import GeometryError, PatternError
from maskgen.layout import Layout, as_multipolygon, find_tips
from maskgen.material import Material
from maskgen.params import Param
from maskgen.patterns._checks import positive_length
from maskgen.patterns.registry import Pattern, material_params, register, sheet_params


@dataclass(frozen=True)
class SnapResult:
    """A compatible zig-zag and how far it strays from the curve it replaces.

    ``points (K, 2) float64`` mm; ``max_deviation_mm`` the Hausdorff distance between
    zig-zag and curve; ``closed`` whether the zig-zag is a ring (first == last).
    """

    points: np.ndarray
    max_deviation_mm: float
    closed: bool
    stations: int
    #: vertices of the curve the stations were placed on (after :func:`_simplified`)
    curve_points: int = 0
    #: how far that curve may stray from the one given, mm
    simplify_tolerance_mm: float = 0.0


#: Most zig-zag teeth along a snapped curve (the bi-strip's cap).
MAX_TEETH = 10_000
#: The curve is simplified to this fraction of the tooth before stations are placed: the
#: zig-zag depends on it only at the tooth's scale (teeth with a leg under ``min_leg``
#: = 5 % of the chord are not even built), while every vertex kept costs a pass of the
#: walk and of the deviation's measure (a 1e5-point curve took 48 s of CPU).
SIMPLIFY_FRACTION = 0.01


def _simplified(curve: np.ndarray, tolerance: float, closed: bool) -> np.ndarray:
    """``curve (N, 2)`` with the vertices it can spare within ``tolerance`` mm removed
    (Douglas-Peucker, topology kept: a simple curve stays simple; the ends stay)."""
    if len(curve) <= 3:
        return curve
    line = shapely.simplify(LineString(curve), tolerance, preserve_topology=True)
    out = np.asarray(line.coords, dtype=float)
    if len(out) < (4 if closed else 2) or not line.is_valid:
        return curve
    return out


def _stations(curve: np.ndarray, tooth: float, corner_deg: float, closed: bool) -> np.ndarray:
    """Points on the curve, at most ``tooth`` apart, keeping corners sharper than corner_deg."""
    seg = np.diff(curve, axis=0)
    seglen = np.hypot(seg[:, 0], seg[:, 1])
    keep = seglen > 0
    curve = np.vstack([curve[:1], curve[1:][keep]])
    seg, seglen = seg[keep], seglen[keep]
    if len(seg) == 0:
        raise GeometryError("the interface curve has zero length")
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turn = np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi)
    corner = np.concatenate([[True], turn > math.radians(corner_deg), [True]])
    s = np.concatenate([[0.0], np.cumsum(seglen)])
    knots = s[corner]
    out = []
    for a, b in zip(knots[:-1], knots[1:]):
        n = max(1, math.ceil((b - a) / tooth - 1e-9))
        out.append(a + (b - a) * np.arange(n) / n)
    out.append([s[-1]])
    si = np.concatenate(out)
    x = np.interp(si, s, curve[:, 0])
    y = np.interp(si, s, curve[:, 1])
    pts = np.column_stack([x, y])
    pts[0], pts[-1] = curve[0], curve[-1]
    return pts


def _zigzag(stations: np.ndarray, dirs: np.ndarray, min_leg: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Zig-zag through stations; returns (points, signed apex height per tooth).

    A tooth whose smaller leg is under ``min_leg`` of its chord (the curve already runs
    along a compatible direction, or a re-snapped zig-zag carries rounding noise) is
    not built: the walk goes straight along the dominant direction to the point
    nearest the station, so no microscopic tooth can make the interface cross itself.
    """
    dir_ang = np.mod(np.arctan2(dirs[:, 1], dirs[:, 0]), 2 * np.pi)  # ccw, dir_ang[0] = theta
    span = np.mod(np.roll(dir_ang, -1) - dir_ang, 2 * np.pi)
    pts = [stations[0]]
    heights = np.zeros(len(stations) - 1)
    p = stations[0]
    last = len(stations) - 2
    for k in range(len(stations) - 1):
        t = stations[k + 1]
        chord = t - p
        chord_len = math.hypot(chord[0], chord[1])
        if chord_len == 0:
            continue
        ang = math.atan2(chord[1], chord[0]) % (2 * math.pi)
        i = int(np.argmax(np.mod(ang - dir_ang, 2 * np.pi) < span))
        d1, d2 = dirs[i], dirs[(i + 1) % 4]
        det = d1[0] * d2[1] - d1[1] * d2[0]
        a = (chord[0] * d2[1] - chord[1] * d2[0]) / det
        b = (d1[0] * chord[1] - d1[1] * chord[0]) / det
        mid = p + a * d1
        heights[k] = (chord[0] * (mid[1] - p[1]) - chord[1] * (mid[0] - p[0])) / chord_len
        tiny = min_leg * chord_len
        if min(a, b) >= tiny or k == last:
            if a > 1e-12 * chord_len and b > 1e-12 * chord_len:
                pts.append(mid)
            pts.append(t)
            p = t
        else:
            d = d1 if a >= b else d2
            p = p + float(chord @ d) * d
            pts.append(p)
    return np.vstack(pts), heights


def _leg_balance(stations: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """min(a, b) / |chord| of each chord's decomposition on its bracketing directions."""
    chord = np.diff(stations, axis=0)
    ang = np.mod(np.arctan2(chord[:, 1], chord[:, 0]), 2 * np.pi)
    dir_ang = np.mod(np.arctan2(dirs[:, 1], dirs[:, 0]), 2 * np.pi)
    span = np.mod(np.roll(dir_ang, -1) - dir_ang, 2 * np.pi)
    sector = np.argmax(np.mod(ang[:, None] - dir_ang[None, :], 2 * np.pi) < span[None, :], axis=1)
    d1, d2 = dirs[sector], dirs[(sector + 1) % 4]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    a = (chord[:, 0] * d2[:, 1] - chord[:, 1] * d2[:, 0]) / det
    b = (d1[:, 0] * chord[:, 1] - d1[:, 1] * chord[:, 0]) / det
    return np.minimum(a, b) / np.maximum(np.hypot(chord[:, 0], chord[:, 1]), 1e-300)


def _merge_collinear(pts: np.ndarray) -> np.ndarray:
    """Drop vertices between two segments on the same line (parallel or doubling back).

    Consecutive zig-zag segments along one compatible line -- a tooth flattened to
    nothing, or a spike where the curve runs along +-theta -- carry no tip and would
    make the interface touch itself; merging them keeps every segment compatible.
    """
    pts = pts[np.concatenate([[True], np.any(np.diff(pts, axis=0) != 0, axis=1)])]
    while len(pts) > 2:
        d = np.diff(pts, axis=0)
        n = np.hypot(d[:, 0], d[:, 1])
        cross = (d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]) / (n[:-1] * n[1:])
        same_line = np.abs(cross) < 1e-9
        if not same_line.any():
            break
        # drop every other flagged vertex per pass so neighbours are judged afresh
        k = np.flatnonzero(same_line) + 1
        k = k[np.concatenate([[True], np.diff(k) > 1])]
        pts = np.delete(pts, k, axis=0)
        pts = pts[np.concatenate([[True], np.any(np.diff(pts, axis=0) != 0, axis=1)])]
    return pts


def _checked_curve(points, tooth: float, closed: bool | None) -> tuple[np.ndarray, float, bool]:
    """``(curve (N, 2) mm, tooth mm, closed)``: the curve's shape, finiteness and tooth
    count checked, a closed curve ending on its first point."""
    tooth = positive_length("tooth", tooth)
    curve = np.asarray(points, dtype=float)
    if curve.ndim != 2 or curve.shape[1] != 2 or len(curve) < 2:
        raise GeometryError(f"interface must be at least 2 points (x, y); got shape {curve.shape}")
    if not np.all(np.isfinite(curve)):
        raise GeometryError("interface coordinates must be finite numbers")
    if closed is None:
        closed = bool(np.allclose(curve[0], curve[-1], rtol=0, atol=1e-12 * max(1, np.abs(curve).max())))
    if closed and not np.array_equal(curve[0], curve[-1]):
        curve = np.vstack([curve, curve[:1]])
    length = float(np.sum(np.hypot(*np.diff(curve, axis=0).T)))
    if length / tooth > MAX_TEETH:  # 100,000 teeth took 106 s of CPU
        raise PatternError(f"tooth={tooth:g} mm gives about {length / tooth:.3g} teeth along the "
                           f"{length:g} mm curve; at most {MAX_TEETH} (tooth >= "
                           f"{length / MAX_TEETH:.3g} mm)")
    return curve, tooth, closed


def snap_polyline(points: Sequence[Sequence[float]], *, lam_par: float, nu: float = 0.5,
                  tooth: float = 1.0, closed: bool | None = None,
                  corner_deg: float = 30.0, min_leg: float = 0.05) -> SnapResult:
    """Replace a polyline by the compatible zig-zag nearest to it.

    Parameters
    ----------
    points : (N, 2) array_like
        The interface, mm (director along x).
    lam_par, nu : float
        Material to snap for.
    tooth : float
        Longest station spacing along the curve, mm: smaller teeth stray less.
    closed : bool, optional
        Treat as a ring; default: closed when first and last points coincide.
    corner_deg : float
        Turning angle (deg) above which a vertex of the curve is kept as a station.
    min_leg : float
        Teeth whose shorter leg would be under this fraction of their chord are not
        built (the walk follows the dominant compatible direction instead): legs of a
        few um are below what a mask can print, make the mesher refine needlessly and,
        from rounding noise, can make the interface touch itself.  The deviation grows
        by at most ``min_leg`` of a tooth.
    """
    from maskgen.patterns._distance import hausdorff_mm

    material = Material(lam_par, nu)
    curve, tooth, closed = _checked_curve(points, tooth, closed)
    dirs = material.compatible_directions()
    tolerance = SIMPLIFY_FRACTION * tooth
    work = _simplified(curve, tolerance, closed)
    stations = _stations(work, tooth, corner_deg, closed)
    if len(stations) < 2:
        raise GeometryError("the interface curve is too short to snap")
    if closed and len(stations) > 3:
        # close the ring on its most balanced tooth, which absorbs the drift of any
        # tooth skipped on the way round (see _zigzag)
        k = int(np.argmax(_leg_balance(stations, dirs)))
        ring = stations[:-1]
        start = (k + 1) % len(ring)
        stations = np.vstack([ring[start:], ring[:start], ring[start:start + 1]])
    best = None
    for shift in (False, True):
        st = stations.copy()
        if shift:
            _, h = _zigzag(stations, dirs, min_leg)
            chord = np.diff(stations, axis=0)
            normal = np.column_stack([-chord[:, 1], chord[:, 0]])
            normal /= np.maximum(np.hypot(normal[:, 0], normal[:, 1]), 1e-300)[:, None]
            # each station moves by -h/2 along the mean normal of the chords beside it
            off = np.zeros_like(st)
            off[:-1] += -0.5 * h[:, None] * normal / 2
            off[1:] += -0.5 * h[:, None] * normal / 2
            if not closed:
                off[0] = off[-1] = 0.0  # open ends stay where the user put them
            else:
                both = off[0] + off[-1]
                off[0] = off[-1] = both
            st = st + off
        zz = _merge_collinear(_zigzag(st, dirs, min_leg)[0])
        if closed:
            zz[-1] = zz[0]
        # judged against the simplified curve (within the tolerance of the given one)
        dev = hausdorff_mm(zz, work)
        # a zig-zag that crosses itself is no interface: prefer a simple one
        score = (not LineString(zz).is_simple, dev)
        if best is None or score < best[0]:
            best = (score, zz, dev)
    _, zz, dev = best
    if closed:
        zz[-1] = zz[0]
    if len(work) < len(curve):  # the deviation reported is from the curve as given
        dev = hausdorff_mm(zz, curve)
    return SnapResult(points=zz, max_deviation_mm=dev, closed=closed, stations=len(stations),
                      curve_points=len(work), simplify_tolerance_mm=tolerance)


def snap(points: Sequence[Sequence[float]], *, lam_par: float = 0.9, nu: float = 0.5,
         tooth: float = 1.0, closed: bool | None = None,
         sheet_bounds: tuple[float, float, float, float] | None = None,
         lit_side: Literal["inside", "outside", "left", "right"] | None = None,
         corner_deg: float = 30.0, min_leg: float = 0.05, director=None,
         center: tuple[float, float] = (0.0, 0.0)) -> Layout:
    """A layout whose interface is the compatible zig-zag nearest to a user curve.

    A closed curve lights its inside (``lit_side="outside"`` the rest of the sheet);
    an open one must run from sheet edge to sheet edge and lights the side to its
    ``left`` (walking from first to last point) or ``right``.

    Parameters
    ----------
    sheet_bounds : (x0, y0, x1, y1), optional
        Sheet rectangle, mm.  Default: the curve's bounding box, grown by 10 % of its
        size (and one tooth) on each side for a closed curve.
    director : str or DirectorField, optional
        A patterned director (``azimuthal``, ``spiral:30``, a grid file; see
        :func:`maskgen.director.parse_director`): the zig-zag's legs are then traced
        compatible curves of the local director (:mod:`maskgen.patterns.snap_director`).
        Default: along x.
    center : (x, y)
        Centre of a centred director, mm.
    """
    field = None
    if director is not None:
        from maskgen.director.field import parse_center, parse_director

        field = parse_director(director, center_mm=parse_center(center))
        if field.kind == "uniform" and field.angle_deg == 0:
            field = None
    if field is None:
        result = snap_polyline(points, lam_par=lam_par, nu=nu, tooth=tooth, closed=closed,
                               corner_deg=corner_deg, min_leg=min_leg)
    else:
        given = None
        if sheet_bounds is not None and len(tuple(sheet_bounds)) == 4:
            b = tuple(map(float, sheet_bounds))
            if b[2] > b[0] and b[3] > b[1] and all(map(math.isfinite, b)):
                given = box(*b)  # legs crossing its edge get a vertex there
        result = _snap_on_field(points, field, lam_par=lam_par, nu=nu, tooth=tooth,
                                closed=closed, corner_deg=corner_deg, min_leg=min_leg,
                                sheet=given)
    material = Material(lam_par, nu)
    curve = np.asarray(points, dtype=float)
    if sheet_bounds is None:
        x0, y0 = curve.min(axis=0)
        x1, y1 = curve.max(axis=0)
        if result.closed:
            margin = 0.1 * max(x1 - x0, y1 - y0) + tooth
            x0, y0, x1, y1 = x0 - margin, y0 - margin, x1 + margin, y1 + margin
    else:
        x0, y0, x1, y1 = map(float, sheet_bounds)
        if not (x1 > x0 and y1 > y0) or not all(map(math.isfinite, (x0, y0, x1, y1))):
            raise PatternError(f"sheet_bounds={sheet_bounds!r} must be (x0, y0, x1, y1) with x1 > x0, y1 > y0")
    sheet = box(x0, y0, x1, y1)
    zz = result.points
    if result.closed:
        side = lit_side or "inside"
        if side not in ("inside", "outside"):
            raise PatternError(f"lit_side={side!r} must be 'inside' or 'outside' for a closed curve")
        ring = Polygon(zz)
        if not ring.is_valid:
            raise GeometryError(
                f"tooth={tooth:g} mm makes the zig-zag cross itself "
                f"({shapely.is_valid_reason(ring)}); use a smaller tooth"
            )
        inside = ring.intersection(sheet)
        lit = inside if side == "inside" else sheet.difference(ring)
    else:
        side = lit_side or "left"
        if side not in ("left", "right"):
            raise PatternError(f"lit_side={side!r} must be 'left' or 'right' for an open curve")
        line = LineString(zz)
        if not line.is_simple:
            raise GeometryError(f"tooth={tooth:g} mm makes the zig-zag cross itself; use a smaller tooth")
        tol = 1e-9 * max(x1 - x0, y1 - y0)
        for end in (zz[0], zz[-1]):
            if sheet.buffer(-tol).contains(shapely.Point(end)):
                raise GeometryError(
                    f"open interface ends at ({end[0]:g}, {end[1]:g}) mm inside the sheet; "
                    "it must start and end on the sheet edge or outside it"
                )
        pieces = split(sheet, line)
        if len(pieces.geoms) < 2:
            raise GeometryError("the interface does not cut the sheet in two")
        # the side of each piece: sign of the cross product at a point near the curve
        lit_parts = []
        for piece in pieces.geoms:
            probe = piece.representative_point()
            dist = line.project(probe)
            p0 = np.asarray(line.interpolate(max(dist - 1e-6, 0)).coords[0])
            p1 = np.asarray(line.interpolate(dist + 1e-6).coords[0])
            t = p1 - p0
            q = np.asarray(probe.coords[0]) - p0
            left = t[0] * q[1] - t[1] * q[0] > 0
            if left == (side == "left"):
                lit_parts.append(piece)
        lit = shapely.union_all(lit_parts)
    lit = as_multipolygon(lit)
    params = {"lambda_par": lam_par, "nu": nu, "tooth_mm": tooth, "closed": result.closed,
              "lit_side": side, "sheet_bounds_mm": [x0, y0, x1, y1], "corner_deg": corner_deg,
              "min_leg": min_leg,
              "input_points": len(curve)}
    predictions = {
        "max_deviation_mm": result.max_deviation_mm,
        "zigzag_vertices": int(len(zz)),
        "omega_rad": material.cone_deficit_rad,
        "omega_deg": math.degrees(material.cone_deficit_rad),
    }
    if field is None:
        notes = ()
        if result.curve_points < len(curve):
            notes = (f"curve simplified from {len(curve)} to {result.curve_points} points within "
                     f"{result.simplify_tolerance_mm:.3g} mm ({SIMPLIFY_FRACTION:.0%} of the tooth) "
                     "before snapping; the deviation is from the curve as given",)
        params["simplify_tolerance_mm"] = result.simplify_tolerance_mm
        predictions["curve_points_snapped"] = result.curve_points
        return Layout(name="snap", sheet=sheet, lit=lit, material=material, params=params,
                      predictions=predictions, tips=find_tips(lit, sheet, material), notes=notes)
    from maskgen.layout import Tip
    from maskgen.patterns.snap_director import joint_tips

    ring_ccw = bool(result.closed and Polygon(zz).exterior.is_ccw)
    lit_left = (ring_ccw == (side == "inside")) if result.closed else side == "left"
    tol = 1e-9 * max(x1 - x0, y1 - y0)
    inner = sheet.buffer(-tol)
    tips = tuple(Tip(x, y, d) for x, y, d in joint_tips(
        result.field_snap, field, material, lit_left, lambda v: inner.contains(shapely.Point(v))))
    params.update({"director": field.spec(), "center_mm": list(field.center_mm), "chord": result.chord})
    del predictions["omega_rad"], predictions["omega_deg"]  # the monodomain's tip: not here
    return Layout(name="snap", sheet=sheet, lit=lit, material=material, params=params,
                  predictions=predictions, tips=tips, director=field)


@dataclass(frozen=True)
class _FieldResult:
    points: np.ndarray
    max_deviation_mm: float
    closed: bool
    stations: int
    field_snap: object
    chord: float


def _snap_on_field(points, field, *, lam_par, nu, tooth, closed, corner_deg, min_leg,
                   sheet=None) -> _FieldResult:
    """:func:`snap_polyline`'s job on a patterned director: the stations as placed and
    shifted to straddle the curve, the simple zig-zag with the smaller deviation wins."""
    from maskgen.patterns.snap_director import LEG_CHORD, snap_on_field

    material = Material(lam_par, nu)
    curve, tooth, closed = _checked_curve(points, tooth, closed)
    if not field.covers(tuple(curve.min(axis=0)) + tuple(curve.max(axis=0))):
        raise PatternError(f"director={field.source!r}: the grid does not cover the curve")
    from maskgen.patterns.snap_director import apex_heights

    stations = _stations(curve, tooth, corner_deg, closed)
    from maskgen.patterns._distance import hausdorff_mm

    best = None
    for shift in (False, True):
        st = stations
        if shift:  # straddle the curve: stations move by half the local tooth height
            h = apex_heights(stations, field, material)
            chord = np.diff(stations, axis=0)
            normal = np.column_stack([-chord[:, 1], chord[:, 0]])
            normal /= np.maximum(np.hypot(normal[:, 0], normal[:, 1]), 1e-300)[:, None]
            off = np.zeros_like(stations)
            off[:-1] += -0.25 * h[:, None] * normal
            off[1:] += -0.25 * h[:, None] * normal
            if not closed:
                off[0] = off[-1] = 0.0
            else:
                off[0] = off[-1] = off[0] + off[-1]
            st = stations + off
        try:
            snapped = snap_on_field(curve, st, field=field, material=material, min_leg=min_leg,
                                    closed=closed, chord=LEG_CHORD, sheet=sheet)
        except PatternError:
            if shift:  # the shifted stations are an improvement, not a requirement
                continue
            raise
        zz = snapped.points
        line = LineString(zz)
        score = (not line.is_simple, hausdorff_mm(zz, curve))  # the same value, by a spatial index
        if best is None or score < best[0]:
            best = (score, snapped)
    (_, dev), snapped = best
    return _FieldResult(snapped.points, dev, closed, len(stations), snapped, LEG_CHORD)


def _prepare(v: dict, given: frozenset) -> dict:
    """The curve from ``points`` or ``input``; the sheet from ``sheet`` or size/width/height
    (centred on the curve's bounding box)."""
    from maskgen.patterns.curves import curve_from

    curve = curve_from(v["points"], v["input"], v["path_index"])
    bounds = v["sheet"]
    if isinstance(bounds, str):
        try:
            bounds = tuple(float(b) for b in bounds.split(","))
        except ValueError:
            raise PatternError(f"sheet={v['sheet']!r} must be 'x0,y0,x1,y1' in mm") from None
    if bounds is not None and len(bounds) != 4:
        raise PatternError(f"sheet={v['sheet']!r} must be 'x0,y0,x1,y1' in mm")
    if bounds is None and any(v[k] is not None for k in ("size", "width", "height")):
        w = v["width"] if v["width"] is not None else v["size"]
        h = v["height"] if v["height"] is not None else v["size"]
        if w is None or h is None:
            raise PatternError("snap: give --size, or both --width and --height (mm)")
        cx, cy = (curve.min(axis=0) + curve.max(axis=0)) / 2
        bounds = (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
    return {"points": curve, "lam_par": v["lambda_par"], "nu": v["nu"], "tooth": v["tooth"],
            "closed": v["closed"], "sheet_bounds": bounds, "lit_side": v["lit_side"],
            "corner_deg": v["corner_deg"], "director": v["director"],
            "center": (0.0, 0.0) if v["center"] is None else v["center"]}


register(Pattern(
    "snap", snap,
    (*material_params(),
     Param("points", object, None, metavar="'x,y x,y ...'",
           help="The curve as 'x,y x,y ...' in mm (or, in Python and templates, [x, y] pairs)."),
     Param("input", str, None, metavar="FILE",
           help="Curve file: .svg (path/polyline/line), .dxf (polylines, lines), .csv (x,y mm)."),
     Param("path_index", int, 0, low=0, high=100_000, help="Which path of --input to use."),
     Param("tooth", float, 1.0, unit="mm", low=0, low_open=True, high=10_000.0, builder_checks=True,
           help="Longest zig-zag tooth along the curve, mm: smaller strays less (at most "
                "10000 teeth along the curve)."),
     Param("closed", bool, None, flag="--closed/--open",
           help="Treat the curve as a ring. [default: auto]"),
     Param("lit_side", str, None, choices=("inside", "outside", "left", "right"), builder_checks=True,
           help="Lit side: inside/outside a closed curve, left/right of an open one."),
     Param("sheet", object, None, metavar="'x0,y0,x1,y1'",
           help="Sheet rectangle 'x0,y0,x1,y1', mm."),
     *sheet_params(None),
     Param("corner_deg", float, 30.0, unit="deg", low=0, high=180,
           help="Curve vertices turning more than this (deg) are kept as zig-zag stations."),
     Param("director", str, None, metavar="x|azimuthal|radial|spiral:ANGLE|FILE.csv",
           help="Director field the zig-zag is compatible with: its legs follow the local "
                "compatible curves (docs/director.md). [default: x]"),
     Param("center", object, None, metavar="X,Y",
           help="Centre of an azimuthal, radial or spiral director, mm. [default: 0,0]")),
    summary="Snap a user interface curve to the nearest compatible zig-zag. A closed curve "
            "lights its inside; an open one must cross the sheet and lights its left side. "
            "The maximum deviation from the curve (mm) is reported.",
    example="maskgen snap --lambda 0.8 --input curve.svg --tooth 0.5 --out output/snap.svg",
    prepare=_prepare,
    sample={"lambda_par": 0.8, "points": [[0.0, 0.0], [4.0, 0.0], [2.0, 3.0], [0.0, 0.0]],
            "tooth": 2.0}))
