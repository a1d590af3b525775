"""What a frame shows: a design's geometry in sample mm and the intensity it asks for.

An :class:`ExposureDesign` is either *on/off* (a :class:`~maskgen.layout.Layout`'s
lit region, lit at one intensity) or *grey-scale* (an intensity map over the sheet,
e.g. a disk's ``I(R)`` through the material calibration).  Either can be placed on
the sheet (rotated about the design origin, then shifted), so several designs can
share one sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import MultiPolygon, Polygon

from maskgen.errors import DesignError
from maskgen.layout import Layout, as_multipolygon

#: Vertices per full circle of a disk's outline (area error ~ 2 pi^2 / (3 n^2) ~ 1e-6).
CIRCLE_VERTICES = 2048
#: Largest disk radius, mm (the largest pattern size).
MAX_RADIUS_MM = 10_000.0


@dataclass(frozen=True, eq=False)
class ExposureDesign:
    """A design placed in the sample plane.

    Parameters
    ----------
    name : str
    sheet : Polygon
        Sheet outline, sample mm.
    lit : MultiPolygon
        Region that receives light, mm (the sheet itself for grey-scale designs).
    intensity_mw_cm2 : callable or None
        Grey-scale: ``f(xy (..., 2) mm) -> mW/cm^2``, vectorised, evaluated inside the
        sheet.  ``None`` for an on/off design (lit at :attr:`lit_mw_cm2`).
    intensity_max_mw_cm2 : float or None
        Largest intensity a grey-scale design asks for, mW/cm^2.
    lit_mw_cm2 : float or None
        Intensity of an on/off design's lit region, mW/cm^2 (``None``: the usable
        maximum, decided at rendering).
    metadata : mapping
        Provenance (pattern, parameters, source file).
    """

    name: str
    sheet: Polygon
    lit: MultiPolygon
    intensity_mw_cm2: Callable[[np.ndarray], np.ndarray] | None = None
    intensity_max_mw_cm2: float | None = None
    lit_mw_cm2: float | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)
    placement: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.intensity_mw_cm2 is not None and not (
                self.intensity_max_mw_cm2 is not None and math.isfinite(self.intensity_max_mw_cm2)
                and self.intensity_max_mw_cm2 > 0):
            raise DesignError(f"{self.name}: a grey-scale design needs intensity_max_mw_cm2 > 0")
        if self.lit_mw_cm2 is not None and not (math.isfinite(self.lit_mw_cm2) and self.lit_mw_cm2 > 0):
            raise DesignError(f"{self.name}: lit intensity={self.lit_mw_cm2!r} must be > 0 mW/cm2")
        object.__setattr__(self, "lit", as_multipolygon(self.lit))

    @property
    def grey(self) -> bool:
        return self.intensity_mw_cm2 is not None

    @property
    def kind(self) -> str:
        return "grey" if self.grey else "on-off"

    def with_lit_intensity(self, lit_mw_cm2: float | None) -> "ExposureDesign":
        return replace(self, lit_mw_cm2=lit_mw_cm2)

    def placed(self, offset_mm: tuple[float, float] = (0.0, 0.0),
               rotation_deg: float = 0.0) -> "ExposureDesign":
        """The design rotated by ``rotation_deg`` (deg, counter-clockwise, about the
        design origin) and then shifted by ``offset_mm`` (mm)."""
        dx, dy = map(float, offset_mm)
        a = float(rotation_deg)
        if not all(math.isfinite(v) for v in (dx, dy, a)):
            raise DesignError(f"{self.name}: offset_mm={offset_mm!r} and rotation_deg={rotation_deg!r} "
                              "must be finite numbers")

        def move(g):
            return affinity.translate(affinity.rotate(g, a, origin=(0, 0)), dx, dy)

        fn = self.intensity_mw_cm2
        if fn is not None:
            c, s = math.cos(math.radians(a)), math.sin(math.radians(a))

            def fn_placed(xy, _fn=fn):
                xy = np.asarray(xy, dtype=float)
                x, y = xy[..., 0] - dx, xy[..., 1] - dy
                return _fn(np.stack([c * x + s * y, -s * x + c * y], axis=-1))
            fn = fn_placed
        px, py, pa = self.placement
        return replace(self, sheet=move(self.sheet), lit=as_multipolygon(move(self.lit)),
                       intensity_mw_cm2=fn, placement=(px + dx, py + dy, pa + a))

    def target(self, xy_mm: np.ndarray, lit_mw_cm2: float) -> np.ndarray:
        """Requested intensity at sample points ``(..., 2)`` mm (0 outside), mW/cm^2."""
        xy = np.asarray(xy_mm, dtype=float)
        if self.grey:
            inside = shapely.contains_xy(self.sheet, xy[..., 0], xy[..., 1])
            return np.where(inside, self.intensity_mw_cm2(xy), 0.0)
        inside = shapely.contains_xy(self.lit, xy[..., 0], xy[..., 1])
        return np.where(inside, lit_mw_cm2, 0.0)

    def describe(self) -> dict:
        dx, dy, a = self.placement
        return {"name": self.name, "kind": self.kind, "offset_mm": [dx, dy], "rotation_deg": a,
                "sheet_area_mm2": float(self.sheet.area), "lit_area_mm2": float(self.lit.area),
                "sheet_bounds_mm": list(self.sheet.bounds),
                "intensity_max_mw_cm2": self.intensity_max_mw_cm2, "lit_mw_cm2": self.lit_mw_cm2,
                "metadata": dict(self.metadata)}


def from_layout(layout: Layout, *, name: str | None = None, lit_mw_cm2: float | None = None,
                metadata: Mapping[str, Any] | None = None) -> ExposureDesign:
    """An on/off design from a layout (its lit region, lit at one intensity)."""
    meta = dict(layout.metadata()) if metadata is None else dict(metadata)
    return ExposureDesign(name or layout.name, layout.sheet, layout.lit, None, None, lit_mw_cm2, meta)


def from_outline(sheet: Polygon, lit: MultiPolygon, *, name: str,
                 metadata: Mapping[str, Any] | None = None) -> ExposureDesign:
    """An on/off design from bare geometry (e.g. read back from an SVG/DXF/GDS mask)."""
    if sheet.is_empty:
        raise DesignError(f"{name}: the sheet outline is empty")
    return ExposureDesign(name, sheet, as_multipolygon(lit), None, None, None, dict(metadata or {}))


def disk_outline(radius: float, hole: float = 0.0, vertices: int = CIRCLE_VERTICES) -> Polygon:
    """A disk (or annulus) outline centred on the origin, mm."""
    t = np.linspace(0.0, 2 * np.pi, vertices, endpoint=False)
    ring = np.column_stack([np.cos(t), np.sin(t)])
    holes = [ring[::-1] * hole] if hole > 0 else []
    return Polygon(ring * radius, holes)


def from_radial_profile(R_mm: np.ndarray, intensity_mw_cm2: np.ndarray, *, radius: float,
                        hole: float = 0.0, name: str = "disk",
                        metadata: Mapping[str, Any] | None = None) -> ExposureDesign:
    """A grey-scale disk: intensity ``I(R)`` (mW/cm^2) on radii ``R_mm`` (increasing, mm).

    Between samples the profile is linearly interpolated; radii are clamped into
    ``[hole, radius]`` so mirrors straddling the rim take the rim's value (their
    coverage of the sheet scales them).
    """
    R = np.asarray(R_mm, dtype=float)
    I = np.asarray(intensity_mw_cm2, dtype=float)
    if R.ndim != 1 or R.shape != I.shape or R.size < 2 or not np.all(np.isfinite(R)) \
            or np.any(np.diff(R) <= 0):
        raise DesignError(f"{name}: radial profile needs >= 2 finite, increasing radii with one "
                          "intensity each")
    if not (np.all(np.isfinite(I)) and np.all(I >= 0)):
        raise DesignError(f"{name}: radial intensities must be finite and >= 0 mW/cm2")
    if not (math.isfinite(radius) and 0 < radius <= MAX_RADIUS_MM):
        raise DesignError(f"{name}: radius={radius!r} must be a number in (0, {MAX_RADIUS_MM:g}] mm")
    if not (0 <= hole < radius):
        raise DesignError(f"{name}: hole={hole!r} must be in [0, radius={radius!r}) mm")

    def intensity(xy):
        xy = np.asarray(xy, dtype=float)
        r = np.clip(np.hypot(xy[..., 0], xy[..., 1]), max(hole, R[0]), min(radius, R[-1]))
        return np.interp(r, R, I)

    sheet = disk_outline(radius, hole)
    return ExposureDesign(name, sheet, MultiPolygon([sheet]), intensity, float(I.max()), None,
                          dict(metadata or {}))
