"""Compatibility checker: is every lit/dark interface at the compatible angle?

For each interface segment (a lit boundary edge not on the sheet edge) it reports the
angle to the director, the angle error to the nearest of +-theta (paper eq. 1), and
the relative length mismatch ``|dl_A/dl - 1|`` that the lit side would impose
(docs/physics.md §2.3).  Works on any layout: a library pattern, or geometry read
back from a file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from maskgen.errors import MaskgenError
from maskgen.layout import Layout, as_multipolygon, interface_segments
from maskgen.material import Material
from maskgen.measurable import check_measurable, unmeasurable

#: Defaults: 0.1 deg of angle, 0.1 % of length, segments under 1 um ignored (below
#: any mask's resolution, and where file coordinates' rounding dominates the angle).
ANGLE_TOL_DEG = 0.1
MISMATCH_TOL = 1e-3
MIN_LENGTH_MM = 1e-3
#: How far (mm) a vertex read back from a mask file may lie off the line it was on:
#: DXF and GDSII store coordinates on a 1 nm grid, and GDSII writers cut polygons of
#: more than 199 points, putting a new vertex on a chord (its cut coordinate on the
#: grid, the other rounded, <= 0.5 nm) between two rounded ends (<= 0.71 nm each).
#: A sheet-edge chord cut that way is still sheet edge, and a split interface chord
#: is still one chord (docs/director.md §4).
FILE_ROUNDING_MM = 2e-6


@dataclass(frozen=True)
class CheckResult:
    """Outcome of :func:`check_geometry`.

    Arrays are per interface segment (N,): ``segments (N, 2, 2)`` mm,
    ``length_mm``, ``angle_deg`` (to the director, in (-90, 90]),
    ``angle_error_deg`` (to the nearest compatible angle), ``mismatch``
    (``|dl_A/dl - 1|``), ``offender`` (bool).  Segments shorter than
    ``min_length_mm`` are counted in ``ignored_short`` and not judged.
    """

    success: bool
    message: str
    theta_deg: float
    segments: np.ndarray
    length_mm: np.ndarray
    angle_deg: np.ndarray
    angle_error_deg: np.ndarray
    mismatch: np.ndarray
    offender: np.ndarray
    ignored_short: int
    angle_tol_deg: float
    mismatch_tol: float

    @property
    def n_segments(self) -> int:
        return int(len(self.length_mm))

    @property
    def n_offenders(self) -> int:
        return int(self.offender.sum())

    @property
    def max_angle_error_deg(self) -> float:
        return float(self.angle_error_deg.max()) if self.n_segments else 0.0

    @property
    def max_mismatch(self) -> float:
        return float(self.mismatch.max()) if self.n_segments else 0.0

    def offenders(self) -> list[dict]:
        """Offending segments, worst mismatch first, as plain dicts."""
        idx = np.flatnonzero(self.offender)
        idx = idx[np.argsort(-self.mismatch[idx])]
        return [
            {
                "start_mm": self.segments[k, 0].tolist(),
                "end_mm": self.segments[k, 1].tolist(),
                "length_mm": float(self.length_mm[k]),
                "angle_deg": float(self.angle_deg[k]),
                "angle_error_deg": float(self.angle_error_deg[k]),
                "mismatch": float(self.mismatch[k]),
            }
            for k in idx
        ]

    def summary(self) -> dict:
        return {
            "success": self.success,
            "message": self.message,
            "theta_deg": self.theta_deg,
            "segments": self.n_segments,
            "offenders": self.n_offenders,
            "ignored_short": self.ignored_short,
            "max_angle_error_deg": self.max_angle_error_deg,
            "max_mismatch": self.max_mismatch,
            "angle_tol_deg": self.angle_tol_deg,
            "mismatch_tol": self.mismatch_tol,
        }


def _angle_error(angle: np.ndarray, theta: float) -> np.ndarray:
    """Distance (rad) from line angles to the nearest of +-theta, lines taken mod pi."""
    def wrap(a):
        return np.abs((a + np.pi / 2) % np.pi - np.pi / 2)

    return np.minimum(wrap(angle - theta), wrap(angle + theta))


def _rings(geom: BaseGeometry) -> list[np.ndarray]:
    return [np.asarray(r.coords, dtype=float) for p in as_multipolygon(geom).geoms
            for r in (p.exterior, *p.interiors)]


def check_geometry(lit: BaseGeometry, sheet: Polygon, material: Material, *,
                   director_rad: float = 0.0, director=None, angle_tol_deg: float = ANGLE_TOL_DEG,
                   mismatch_tol: float = MISMATCH_TOL,
                   min_length_mm: float = MIN_LENGTH_MM, source: str = "geometry") -> CheckResult:
    """Judge every interface of ``lit`` within ``sheet`` against ``material``.

    A segment offends when its angle error exceeds ``angle_tol_deg`` (deg) or its
    mismatch exceeds ``mismatch_tol`` (dimensionless).  Every edge of every lit polygon
    is measured, or none is: geometry with a coordinate that is not finite or lies
    beyond the bound of :func:`maskgen.measurable.check_measurable`, or any measure
    that comes out non-finite, raises instead of being judged on what is left.
    ``director`` (a :class:`maskgen.director.DirectorField`) replaces the uniform
    ``director_rad`` by the local director at each segment's midpoint
    (docs/director.md §4).

    Raises
    ------
    UnmeasurableError
        ``"could not measure: <source>: ..."``; a check never passes such geometry.
    """
    for name, value, lo, hi in (("angle_tol_deg", angle_tol_deg, 0.0, 90.0),
                                ("mismatch_tol", mismatch_tol, 0.0, 1.0),
                                ("min_length_mm", min_length_mm, 0.0, 1e3)):
        if not (math.isfinite(value) and lo <= value <= hi):
            raise MaskgenError(f"{name}={value!r} must be in [{lo:g}, {hi:g}]")
    if not isinstance(sheet, Polygon) or sheet.is_empty:
        raise unmeasurable(source, "the sheet is not a non-empty polygon")
    check_measurable(_rings(lit), [np.asarray(sheet.exterior.coords, float)], source)
    size = max(sheet.bounds[2] - sheet.bounds[0], sheet.bounds[3] - sheet.bounds[1])
    try:
        with np.errstate(over="raise", invalid="raise", divide="ignore"):
            tol = FILE_ROUNDING_MM + 1e-9 * size
            segs = interface_segments(lit, sheet, tol)
            if director is not None:  # chords of curves that a file's fracturing split
                from maskgen.director.chords import merge_split_chords

                segs = merge_split_chords(segs, tol)
            vec = segs[:, 1] - segs[:, 0]
            length = np.hypot(vec[:, 0], vec[:, 1])
    except (FloatingPointError, shapely.errors.GEOSException) as exc:
        raise unmeasurable(source, f"the interface geometry overflows ({exc})") from None
    short = length < min_length_mm
    segs, vec, length = segs[~short], vec[~short], length[~short]
    phi = director_rad if director is None else director.angle_rad(segs.mean(axis=1))
    c, s = np.cos(phi), np.sin(phi)
    local = np.column_stack([c * vec[:, 0] + s * vec[:, 1], -s * vec[:, 0] + c * vec[:, 1]])
    angle = np.arctan2(local[:, 1], local[:, 0])
    # a line, not a ray: fold (-180, 180] deg into (-90, 90]
    angle = np.where(angle > np.pi / 2, angle - np.pi, np.where(angle <= -np.pi / 2, angle + np.pi, angle))
    theta = material.theta_rad
    err = np.degrees(_angle_error(angle, theta))
    mismatch = material.length_mismatch(local) if len(local) else np.zeros(0)
    finite = np.isfinite(length) & np.isfinite(err) & np.isfinite(mismatch)
    if not finite.all():
        raise unmeasurable(source, f"{int((~finite).sum())} of {len(length)} interface "
                                   "segments give a length, angle or mismatch that is not finite")
    offender = (err > angle_tol_deg) | (mismatch > mismatch_tol)
    n_off = int(offender.sum())
    if len(length) == 0:
        msg = "no lit/dark interface inside the sheet"
    elif n_off:
        msg = (f"{n_off} of {len(length)} interface segments incompatible "
               f"(worst: {err.max():.4g} deg off, mismatch {mismatch.max():.3g})")
    else:
        msg = (f"all {len(length)} interface segments compatible "
               f"(max {err.max():.3g} deg off, mismatch {mismatch.max():.3g})")
    return CheckResult(
        success=n_off == 0,
        message=msg,
        theta_deg=math.degrees(theta),
        segments=segs,
        length_mm=length,
        angle_deg=np.degrees(angle),
        angle_error_deg=err,
        mismatch=mismatch,
        offender=offender,
        ignored_short=int(short.sum()),
        angle_tol_deg=angle_tol_deg,
        mismatch_tol=mismatch_tol,
    )


def check_layout(layout: Layout, **tolerances) -> CheckResult:
    """:func:`check_geometry` on a layout, with the material it was snapped for."""
    return check_geometry(layout.lit, layout.sheet, layout.material,
                          director_rad=layout.director_rad, director=layout.director,
                          **tolerances)
