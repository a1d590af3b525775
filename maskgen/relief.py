"""Mask-shop relief: point contacts and acute corners opened to a printable minimum.

A shop's design-rule check (DRC) asks every chrome polygon to be at least a minimum
width wide and every clear gap between chrome at least that wide; compatible layouts
break both at their tips (docs/formats.md, "What a shop's DRC will flag").
:func:`relieve` returns the layout a shop can write for a minimum feature ``d``:

* **point contacts** (a cone cell's centre, where two wedges of each colour touch):
  split compatibly, the obtuse wedges moved ``d/2`` apart along their bisectors
  (:mod:`maskgen.patterns.contacts`); every interface stays at +-theta and the tip of
  Omega becomes two tips of Omega/2, ``d`` apart;
* **acute corners** (interior angle < 90 deg) of the chrome, anywhere, and of the clear
  region inside the sheet (outside the sheet is clear in both tones, so a lit corner
  on the sheet edge of a ``lit-clear`` mask is no gap): filleted with a circular arc of
  radius ``d/2``, tangent to both edges, so a disk of diameter ``d`` reaches into the
  tip.  An arc is not at +-theta, so over its few micrometres the interface is not
  compatible; the check reports it.

What the relief does to the physics is measured with the same machinery as the
layout's own tips (:func:`maskgen.layout.find_tips`): every tip's Omega before and the
sum of the tips of the relieved geometry within its relief zone after, and the
curvature that fillets on the sheet edge bring in.  The deficits (docs/physics.md
§3.2) obey a discrete Gauss-Bonnet theorem: the stretch is linear on each face, so a
face's k angles still add up to (k - 2) pi, and summed over the faces inside a closed
loop the vertex deficits add up to what the loop's own angles fix.  A relief that the
loop encloses therefore keeps the tip's Omega to rounding; a fillet on the sheet edge
moves part of the edge's turning into the sheet, and that part is reported.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import MultiPolygon, Polygon

from maskgen.check import check_geometry
from maskgen.errors import PatternError
from maskgen.layout import Layout, Tip, as_multipolygon, find_tips
from maskgen.patterns.contacts import split_contacts

#: Largest minimum feature, um: beyond this a "relief" reshapes the design itself.
MAX_MIN_FEATURE_UM = 1000.0
#: An arc is drawn with a vertex at least every this many degrees of turning.
ARC_STEP_DEG = 5.0
ACUTE_RAD = math.pi / 2 - 1e-9


@dataclass(frozen=True)
class Corner:
    """One filleted corner: where, its angle, which region, the arc radius (mm) and the
    curvature (sum of tip angles, rad) the relieved geometry has within it."""

    x_mm: float
    y_mm: float
    angle_deg: float
    region: str
    radius_mm: float
    reach_mm: float
    omega_rad: float = 0.0

    def as_dict(self) -> dict:
        return {"x_mm": self.x_mm, "y_mm": self.y_mm, "angle_deg": self.angle_deg,
                "region": self.region, "radius_mm": self.radius_mm,
                "omega_rad": self.omega_rad, "omega_deg": math.degrees(self.omega_rad)}


@dataclass(frozen=True)
class TipChange:
    """A tip of the unrelieved layout: Omega before, and after (the tips of the relieved
    geometry within ``zone_mm`` of it, summed; ``after`` of them)."""

    x_mm: float
    y_mm: float
    omega_before_rad: float
    omega_after_rad: float
    after: int
    zone_mm: float

    @property
    def change_rad(self) -> float:
        return self.omega_after_rad - self.omega_before_rad

    def as_dict(self) -> dict:
        return {"x_mm": self.x_mm, "y_mm": self.y_mm,
                "omega_before_deg": math.degrees(self.omega_before_rad),
                "omega_after_deg": math.degrees(self.omega_after_rad),
                "change_deg": math.degrees(self.change_rad), "tips_after": self.after,
                "zone_mm": self.zone_mm}


@dataclass(frozen=True)
class Relief:
    """Result of :func:`relieve`: the relieved layout and what changed.

    ``gaps_left``: ``(x_mm, y_mm, gap_mm)`` where two polygons of one colour still come
    closer than the minimum feature (point contacts that are not cone-cell centres are
    found, not split); a shop's DRC will flag them.
    """

    layout: Layout
    min_feature_um: float
    tone: str
    contacts_split: int
    tips: tuple[TipChange, ...]
    corners: tuple[Corner, ...]
    incompatible_length_mm: float
    max_mismatch: float
    lit_area_change_mm2: float
    gaps_left: tuple[tuple[float, float, float], ...] = ()

    @property
    def max_tip_change_rad(self) -> float:
        return max((abs(t.change_rad) for t in self.tips), default=0.0)

    @property
    def introduced_rad(self) -> float:
        """Largest curvature one sheet-edge fillet brings into the sheet (the sum of the
        tip angles along its arc, the sign kept), rad; 0 without such fillets."""
        edge = [c.omega_rad for c in self.corners if not c.region.endswith("tip")]
        return float(max(edge, key=abs)) if edge else 0.0

    def summary(self) -> str:
        """One line for people."""
        return (f"min feature {self.min_feature_um:g} um: {self.contacts_split} point contact(s) "
                f"split, {len(self.corners)} acute corner(s) filleted; largest tip Omega "
                f"change {math.degrees(self.max_tip_change_rad):.3g} deg, at most "
                f"{math.degrees(self.introduced_rad):.3g} deg brought in by one sheet-edge "
                f"fillet, interface off +-theta {1e3 * self.incompatible_length_mm:.3g} um"
                + (f"; {len(self.gaps_left)} gap(s) under the minimum left (at "
                   f"{self.gaps_left[0][0]:.4g}, {self.gaps_left[0][1]:.4g} mm)"
                   if self.gaps_left else ""))

    def as_dict(self) -> dict:
        return {"min_feature_um": self.min_feature_um, "tone": self.tone,
                "contacts_split": self.contacts_split,
                "max_tip_change_deg": math.degrees(self.max_tip_change_rad),
                "introduced_deg": math.degrees(self.introduced_rad),
                "incompatible_length_um": 1e3 * self.incompatible_length_mm,
                "max_mismatch": self.max_mismatch,
                "lit_area_change_mm2": self.lit_area_change_mm2,
                "gaps_left": [{"x_mm": x, "y_mm": y, "gap_mm": g} for x, y, g in self.gaps_left],
                "tips": [t.as_dict() for t in self.tips],
                "corners": [c.as_dict() for c in self.corners]}


def _fillet_ring(xy: np.ndarray, radius: float, skip, region: str,
                 corners: list[Corner]) -> np.ndarray:
    """Ring ``(K, 2)`` (closed, interior on the left) with acute convex corners filleted."""
    pts = xy[:-1]
    n = len(pts)
    if n < 3:
        return xy
    prev, nxt = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
    e1, e2 = pts - prev, nxt - pts
    l1, l2 = np.hypot(*e1.T), np.hypot(*e2.T)
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    dot = (e1 * e2).sum(axis=1)
    angle = math.pi - np.arctan2(cross, dot)  # interior angle, < pi where convex
    acute = np.flatnonzero((angle < ACUTE_RAD) & (cross > 0) & (l1 > 0) & (l2 > 0))
    if len(acute) == 0:
        return xy
    out, last = [], 0
    for k in acute:
        if skip(pts[k]):
            continue
        phi = float(angle[k])
        u1, u2 = e1[k] / l1[k], e2[k] / l2[k]
        r = min(radius, 0.5 * min(l1[k], l2[k]) * math.tan(phi / 2))  # room on both edges
        t = r / math.tan(phi / 2)
        bisector = u2 - u1
        centre = pts[k] + bisector / np.hypot(*bisector) * r / math.sin(phi / 2)
        start = pts[k] - t * u1 - centre
        sweep = math.pi - phi
        steps = max(2, math.ceil(math.degrees(sweep) / ARC_STEP_DEG))
        a0 = math.atan2(start[1], start[0])
        a = a0 + sweep * np.arange(steps + 1) / steps
        arc = centre + r * np.column_stack([np.cos(a), np.sin(a)])
        out += [pts[last:k], arc]
        last = k + 1
        corners.append(Corner(float(pts[k][0]), float(pts[k][1]), math.degrees(phi), region,
                              r, t))
    if last == 0:
        return xy
    out.append(pts[last:])
    ring = np.vstack(out)
    return np.vstack([ring, ring[:1]])


def _fillet(region: MultiPolygon, radius: float, skip, name: str,
            corners: list[Corner]) -> MultiPolygon:
    polys = []
    for poly in as_multipolygon(region).geoms:
        poly = shapely.orient_polygons(poly)
        shell = _fillet_ring(np.asarray(poly.exterior.coords), radius, skip, name, corners)
        holes = [_fillet_ring(np.asarray(h.coords), radius, skip, name, corners)
                 for h in poly.interiors]
        polys.append(Polygon(shell, holes))
    return as_multipolygon(shapely.make_valid(MultiPolygon(polys)) if polys else MultiPolygon())


def _zones(centres: np.ndarray, reach: np.ndarray, tips: tuple[Tip, ...]):
    """Each tip to the nearest zone that reaches it: per-zone sums and counts of tip
    angles, and each tip's zone index (-1: none)."""
    sums, counts = np.zeros(len(centres)), np.zeros(len(centres), dtype=int)
    found = []
    for tip in tips:
        k = -1
        if len(centres):
            dist = np.hypot(centres[:, 0] - tip.x_mm, centres[:, 1] - tip.y_mm)
            k = int(np.argmin(dist - reach))
            if dist[k] > reach[k]:
                k = -1
        if k >= 0:
            sums[k] += tip.angle_rad
            counts[k] += 1
        found.append(k)
    return sums, counts, found


def relieve(layout: Layout, min_feature_um: float, *, tone: str = "lit-clear") -> Relief:
    """Open every point contact and acute corner of ``layout`` to ``min_feature_um``.

    Parameters
    ----------
    layout : Layout
        The design as built (mm).
    min_feature_um : float
        The shop's minimum width and space, um, in (0, 1000].
    tone : {"lit-clear", "lit-opaque"}
        Which colour is chrome: its acute corners are filleted everywhere, those of the
        clear colour only inside the sheet.

    Returns
    -------
    Relief
        ``layout`` (relieved, ``params["min_feature_um"]`` recorded, a note added) and
        the per-tip Omega before/after, the filleted corners and the interface length
        the check finds off +-theta.

    Examples
    --------
    >>> from maskgen.patterns import cone
    >>> relief = relieve(cone(lam_par=0.8), 10)
    >>> relief.contacts_split, len(relief.layout.tips), abs(relief.max_tip_change_rad) < 1e-12
    (1, 2, True)
    """
    tone = getattr(tone, "value", tone)
    if tone not in ("lit-clear", "lit-opaque"):
        raise PatternError(f"tone={tone!r} must be 'lit-clear' or 'lit-opaque'")
    if isinstance(min_feature_um, bool) or not isinstance(min_feature_um, (int, float)) or not (
            math.isfinite(min_feature_um) and 0 < min_feature_um <= MAX_MIN_FEATURE_UM):
        raise PatternError(f"min_feature={min_feature_um!r} um must be in (0, "
                           f"{MAX_MIN_FEATURE_UM:g}] um")
    d = float(min_feature_um) * 1e-3
    radius = d / 2
    split = split_contacts(layout, d)
    contacts = 0 if split is None else layout.params.get("nx", 1) * layout.params.get("ny", 1)
    base = split if split is not None else layout
    sheet = base.sheet
    edge = sheet.boundary
    tol = 1e-9 * base.size_mm

    def on_edge(p) -> bool:
        return shapely.distance(shapely.Point(p), edge) <= tol

    corners: list[Corner] = []
    lit = base.lit
    chrome_is_lit = tone == "lit-opaque"
    for is_chrome in (True, False):
        region_is_lit = is_chrome == chrome_is_lit
        region = lit if region_is_lit else as_multipolygon(sheet.difference(lit))
        skip = (lambda p: False) if is_chrome else on_edge
        relieved = _fillet(region, radius, skip, "lit" if region_is_lit else "dark", corners)
        lit = relieved if region_is_lit else as_multipolygon(sheet.difference(relieved))
    lit = as_multipolygon(lit.intersection(sheet))
    tips_after = find_tips(lit, sheet, base.material, director_rad=base.director_rad)

    # zones: every original tip (the split moves its halves d/2 away), widened to take
    # in the fillets at it, and every other fillet on its own
    n_tips = len(layout.tips)
    centres = [(t.x_mm, t.y_mm) for t in layout.tips]
    reach = [d] * n_tips
    members: list[list[int]] = [[] for _ in range(n_tips)]
    for k, c in enumerate(corners):
        dist = [math.hypot(x - c.x_mm, y - c.y_mm) for x, y in centres[:n_tips]]
        i = int(np.argmin(dist)) if dist else -1
        if i >= 0 and dist[i] <= d:
            reach[i] = max(reach[i], dist[i] + 1.5 * c.reach_mm + tol)
            members[i].append(k)
        else:
            centres.append((c.x_mm, c.y_mm))
            reach.append(1.5 * c.reach_mm + tol)
            members.append([k])
    sums, counts, found = _zones(np.array(centres).reshape(-1, 2), np.array(reach), tips_after)
    changes = tuple(TipChange(t.x_mm, t.y_mm, t.angle_rad, float(sums[i]), int(counts[i]),
                              float(reach[i])) for i, t in enumerate(layout.tips))
    for z in range(n_tips, len(centres)):
        (k,) = members[z]
        corners[k] = dataclasses.replace(corners[k], omega_rad=float(sums[z]))
    for z in range(n_tips):
        for k in members[z]:
            corners[k] = dataclasses.replace(corners[k], region=corners[k].region + " tip")
    # the layout's tips: as found, but a zone with a fillet's arc in it as one tip
    merged = [t for t, z in zip(tips_after, found) if z < 0 or not members[z]]
    for z, ks in enumerate(members):
        inside = [t for t, zt in zip(tips_after, found) if zt == z]
        if ks and inside and abs(sums[z]) > 1e-9:
            w = np.array([abs(t.angle_rad) for t in inside])
            xy = np.array([[t.x_mm, t.y_mm] for t in inside])
            x, y = (w[:, None] * xy).sum(axis=0) / w.sum()
            merged.append(Tip(float(x), float(y), float(sums[z])))
    merged.sort(key=lambda t: (t.y_mm, t.x_mm))

    check = check_geometry(lit, sheet, base.material, director_rad=base.director_rad,
                           min_length_mm=0.0)
    off = check.offender
    note = (f"min feature {min_feature_um:g} um: {contacts} point contact(s) split along "
            f"+-theta, {len(corners)} acute corner(s) filleted (radius {1e3 * radius:g} um, "
            "interface off +-theta there)")
    relieved_layout = dataclasses.replace(
        base, lit=lit, tips=tuple(merged),
        params={**dict(base.params), "min_feature_um": float(min_feature_um)},
        notes=(*base.notes, note))
    gaps = _gaps(lit, d) + _gaps(as_multipolygon(sheet.difference(lit)), d)
    return Relief(relieved_layout, float(min_feature_um), tone, contacts, changes,
                  tuple(corners), float(check.length_mm[off].sum()),
                  float(check.mismatch[off].max()) if off.any() else 0.0,
                  float(lit.area - layout.lit.area), tuple(gaps))


def _gaps(region: MultiPolygon, d: float) -> list[tuple[float, float, float]]:
    """Where two polygons of ``region`` come closer than ``d``: midpoint and gap, mm."""
    polys = list(region.geoms)
    if len(polys) < 2:
        return []
    left, right = shapely.STRtree(polys).query(polys, predicate="dwithin", distance=d * (1 - 1e-9))
    out = []
    for i, j in zip(left, right):
        if i < j:
            a, b = shapely.ops.nearest_points(polys[i], polys[j])
            out.append(((a.x + b.x) / 2, (a.y + b.y) / 2, float(a.distance(b))))
    return sorted(out)
