"""Design -> projector frame: warp in linear intensity, flat field, response, quantisation.

The stages, in this order, each logged (``Frame.log``) for the manifest:

1. **warp** -- the design's polygons are mapped vertex by vertex through the
   homography into the projector plane (exact: a homography keeps lines straight) and
   rasterised by exact area coverage of each mirror's own footprint (square or
   diamond, :mod:`maskgen.projector.pixels`).  A grey-scale design's intensity (mW/cm^2,
   linear) is averaged over ``supersample**2`` points spread over each mirror, mapped
   back through the inverse homography -- never interpolated in gamma-encoded grey.
   A design whose sheet leaves the field is refused.
2. **flat_field** -- the field is clipped to its minimum over the lit mirrors
   (:mod:`maskgen.projector.flatfield`); intensities are expressed as fractions of
   the usable maximum, then attenuated mirror by mirror.
3. **response** -- the level model of the mode the frame is shown in
   (:mod:`maskgen.projector.dose`) turns the commanded intensity into a fraction of
   full scale: the measured response for video frames, linear in mirror on-time
   between the black level and full on for DMD pattern modes.
4. **quantise** -- to the frame's bit depth: rounding, ordered (Bayer 8 x 8) dithering
   at any depth, or Floyd-Steinberg error diffusion to 1 bit.
5. device packing happens later (:mod:`maskgen.projector.bitplanes`).

Tolerance (tested): for undithered 8-bit frames the delivered intensity, warped back
to the sample plane, reproduces the design within 1 % of the usable maximum at
points at least 2 px from an edge (half a grey level through a gamma-2.2 response is
<= 0.45 %; the rest is bilinear resampling of a smooth profile).  The on/off lit area
(coverage x mirror area in mm^2, from the quantised frame) is preserved within 1 %.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
import shapely
from PIL import Image

from maskgen.errors import RenderError
from maskgen.projector.designs import ExposureDesign
from maskgen.projector.dose import FrameMode, LevelModel, level_model
from maskgen.projector.flatfield import FlatCorrection, FlatField, flat_correction
from maskgen.projector.geometry import Homography
from maskgen.projector.pixels import ProjectorGrid
from maskgen.render._polygons import polygon_rings

#: Intensities this far (relative) above the usable maximum are rounding, not a request.
INTENSITY_SLACK = 1e-6
#: Points closer than this to an edge (projector px) are left out of the round trip.
EDGE_MARGIN_PX = 2.0


class Quantiser(str, Enum):
    """How fractions of full scale become integer levels."""

    ROUND = "none"           # nearest level
    ORDERED = "ordered"      # Bayer 8 x 8 threshold on the fractional part (any depth)
    DIFFUSION = "diffusion"  # Floyd-Steinberg, 1 bit only


@dataclass(frozen=True)
class FrameOptions:
    """Per-frame rendering options.

    bits : grey bits of the frame, 1..8; dither : :class:`Quantiser`;
    supersample : points per mirror side for grey-scale designs (1..8).
    """

    bits: int = 8
    dither: Quantiser = Quantiser.ROUND
    supersample: int = 3

    def __post_init__(self) -> None:
        if isinstance(self.bits, bool) or self.bits not in range(1, 9):
            raise RenderError(f"bits={self.bits!r} must be an integer in [1, 8]")
        try:
            object.__setattr__(self, "dither", Quantiser(self.dither))
        except ValueError:
            raise RenderError(f"dither={self.dither!r} must be one of "
                              f"{', '.join(q.value for q in Quantiser)}") from None
        if self.dither is Quantiser.DIFFUSION and self.bits != 1:
            raise RenderError(f"dither='diffusion' makes 1-bit frames; bits={self.bits} needs "
                              "'ordered' or 'none'")
        if isinstance(self.supersample, bool) or self.supersample not in range(1, 9):
            raise RenderError(f"supersample={self.supersample!r} must be an integer in [1, 8]")

    @property
    def full_level(self) -> int:
        return (1 << self.bits) - 1


@dataclass(frozen=True, eq=False)
class Frame:
    """A rendered frame and what it delivers.

    Attributes
    ----------
    levels : (H, W) uint8
        Integer levels ``0 .. 2**bits - 1`` in the native grid.
    bits : int
    coverage : (H, W) float64
        Area fraction of each mirror inside the lit region (grey: the sheet).
    target_mw_cm2 : (H, W) float64
        Requested intensity averaged over each mirror, mW/cm^2.
    delivered_mw_cm2 : (H, W) float64
        What the levels deliver on the sample, time-averaged over the requested
        exposure, mW/cm^2.
    lit_mw_cm2 : float or None
        On/off designs: the lit intensity used, mW/cm^2.
    usable_max_mw_cm2 : float
    log : tuple of dict
        The pipeline stages in order.
    checks : dict
        ``lit_area`` / ``power`` and ``roundtrip`` results.
    """

    levels: np.ndarray
    bits: int
    coverage: np.ndarray
    target_mw_cm2: np.ndarray
    delivered_mw_cm2: np.ndarray
    lit_mw_cm2: float | None
    usable_max_mw_cm2: float
    log: tuple
    checks: dict


def _plane_rings(geom, homography: Homography) -> tuple[list[np.ndarray], list[float]]:
    rings, weights = [], []
    for _, exterior, ring in polygon_rings(geom):
        rings.append(homography.to_px(ring))
        weights.append(1.0 if exterior else -1.0)
    return rings, weights


def check_fits(design: ExposureDesign, grid: ProjectorGrid, homography: Homography) -> dict:
    """Refuse a design whose sheet is not inside the projector field.

    Returns the sheet's bounding box in plane px.

    Raises
    ------
    RenderError
        Naming how far (px and mm) the sheet leaves the field.
    """
    pts = np.asarray(design.sheet.exterior.coords, dtype=float)
    if np.any(homography.denominator(pts) <= 0):
        raise RenderError(f"{design.name}: the sheet crosses the homography's horizon; it cannot "
                          "be projected")
    px = homography.to_px(pts)
    x0, y0, x1, y1 = grid.field_box
    over = max(x0 - px[:, 0].min(), px[:, 0].max() - x1, y0 - px[:, 1].min(), px[:, 1].max() - y1)
    if over > 1e-9:
        scale = float(np.median(homography.mm_per_px(px)))
        w, h = x1 - x0, y1 - y0
        raise RenderError(
            f"{design.name}: the sheet ({np.ptp(px[:, 0]):.0f} x {np.ptp(px[:, 1]):.0f} px) leaves the "
            f"{w:g} x {h:g} px projector field by {over:.1f} px ({over * scale:.3g} mm); "
            f"shrink or move it (offset_mm) or change the optics")
    return {"sheet_box_px": [float(px[:, 0].min()), float(px[:, 1].min()),
                             float(px[:, 0].max()), float(px[:, 1].max())]}


def _grey_means(design: ExposureDesign, grid: ProjectorGrid, homography: Homography,
                where: np.ndarray, k: int) -> np.ndarray:
    """Mean intensity over ``k x k`` points of each mirror in ``where`` (others 0)."""
    out = np.zeros(grid.shape)
    for r0, r1 in grid.row_bands(max(1, (1 << 20) // (grid.width_px * k * k) + 1)):
        sel = where[r0:r1]
        if not sel.any():
            continue
        pts = grid.subsamples(k, r0, r1)[sel]  # (M, k*k, 2) plane px
        values = design.intensity_mw_cm2(homography.to_mm(pts))
        block = out[r0:r1]
        block[sel] = values.mean(axis=-1)
    return out


def _bayer(n: int = 8) -> np.ndarray:
    m = np.array([[0, 2], [3, 1]])
    while m.shape[0] < n:
        m = np.block([[4 * m, 4 * m + 2], [4 * m + 3, 4 * m + 1]])
    return (m + 0.5) / m.size


def quantise(fraction: np.ndarray, options: FrameOptions) -> np.ndarray:
    """Fractions of full scale ``(H, W)`` in [0, 1] -> integer levels ``uint8``."""
    full = options.full_level
    f = np.clip(fraction, 0.0, 1.0)
    if options.dither is Quantiser.ROUND:
        return np.rint(f * full).astype(np.uint8)
    if options.dither is Quantiser.ORDERED:
        h, w = f.shape
        th = np.tile(_bayer(8), (h // 8 + 1, w // 8 + 1))[:h, :w]
        return np.clip(np.floor(f * full + th), 0, full).astype(np.uint8)
    img = Image.fromarray(np.clip(np.rint(f * 255), 0, 255).astype(np.uint8), "L")
    return np.asarray(img.convert("1", dither=Image.Dither.FLOYDSTEINBERG), dtype=np.uint8)


@dataclass(frozen=True, eq=False)
class Warped:
    """Stage 1 of a frame: the design in projector mirrors, before any intensity scaling.

    ``coverage (H, W)``: area fraction of each mirror in the lit region (grey: the
    sheet); ``mean_mw_cm2 (H, W)``: grey designs' intensity averaged over each mirror
    (``None`` for on/off); ``log``: the warp stage's record.
    """

    design: ExposureDesign
    coverage: np.ndarray
    mean_mw_cm2: np.ndarray | None
    log: dict

    @property
    def footprint(self) -> np.ndarray:
        return self.coverage > 0


def warp(design: ExposureDesign, grid: ProjectorGrid, homography: Homography,
         supersample: int = 3) -> Warped:
    """Stage 1: refuse a design outside the field, rasterise it exactly (see module doc)."""
    fits = check_fits(design, grid, homography)
    rings, weights = _plane_rings(design.sheet if design.grey else design.lit, homography)
    coverage = grid.coverage(rings, weights)
    k = supersample
    mean = _grey_means(design, grid, homography, coverage > 0, k) if design.grey else None
    log = {"stage": "warp", "homography_mm_to_px": homography.as_list(),
           "method": "polygon vertices mapped through the homography; exact area coverage "
                     "of each mirror footprint" + (f"; linear intensity averaged over {k}x{k} "
                                                   "points per mirror" if design.grey else ""),
           "pixel_layout": grid.layout.value, "lit_mirrors": int(np.count_nonzero(coverage)), **fits}
    return Warped(design, coverage, mean, log)


def usable_maximum(warped: Warped, grid: ProjectorGrid, response,
                   flat: FlatField | None) -> tuple[float, FlatCorrection]:
    """``(I_usable mW/cm^2, correction)``: full scale times the field's minimum over the design."""
    correction = flat_correction(flat, grid, warped.footprint)
    full = float(response.intensity_range_mw_cm2[1])
    return full * correction.usable_fraction, correction


def render_frame(design: ExposureDesign, grid: ProjectorGrid, homography: Homography, response,
                 flat: FlatField | None = None, options: FrameOptions = FrameOptions(), *,
                 dose_scale: float = 1.0, levels: LevelModel | None = None) -> Frame:
    """Render one design into the native grid of a projector (all stages).

    Parameters
    ----------
    design : ExposureDesign
        Placed in sample mm.
    grid : ProjectorGrid
    homography : Homography
        Sample mm -> projector plane px.
    response : ProjectorResponse
        ``intensity_range_mw_cm2``, ``grey(I, bits)``, ``intensity(g, bits)``; full
        scale measured at the field centre.
    flat : FlatField, optional
        Relative full-on field; uniform if omitted.
    options : FrameOptions
    dose_scale : float
        Requested / delivered exposure time (the schedule's rounding), multiplied into
        the commanded intensity so the dose is kept.
    levels : LevelModel, optional
        How levels become light in the mode the frame is shown in
        (:func:`maskgen.projector.dose.level_model`: linear in on-time for DMD pattern
        modes); default: ``response`` as measured (video frames).

    Raises
    ------
    RenderError
        Design outside the field, or asking for more than the usable maximum intensity.
    """
    warped = warp(design, grid, homography, options.supersample)
    return finish(warped, grid, homography, response, flat, options, dose_scale=dose_scale,
                  levels=levels)


def finish(warped: Warped, grid: ProjectorGrid, homography: Homography, response,
           flat: FlatField | None, options: FrameOptions, *, dose_scale: float = 1.0,
           levels: LevelModel | None = None) -> Frame:
    """Stages 2-4 (flat field, response, quantisation) and the checks.

    ``levels`` is the level model of the mode the frame is shown in
    (:func:`maskgen.projector.dose.level_model`); without it the response is applied as
    measured, as for video frames.
    """
    design, coverage = warped.design, warped.coverage
    usable, correction = usable_maximum(warped, grid, response, flat)
    lo_i, full = map(float, response.intensity_range_mw_cm2)
    if design.grey:
        lit = None
        peak = float(design.intensity_max_mw_cm2)
        target = coverage * warped.mean_mw_cm2
    else:
        lit = float(design.lit_mw_cm2) if design.lit_mw_cm2 is not None else usable
        peak = lit
        target = coverage * lit
    if peak > usable * (1 + INTENSITY_SLACK):
        raise RenderError(f"{design.name}: asks for {peak:.6g} mW/cm2 but the usable maximum is "
                          f"{usable:.6g} mW/cm2 (full scale {full:.6g} x flat-field minimum "
                          f"{correction.usable_fraction:.4g}); lower the intensity or dose rate")
    if not (math.isfinite(dose_scale) and 0.5 < dose_scale < 2.0):
        raise RenderError(f"dose_scale={dose_scale!r} must be close to 1")
    log = [warped.log]
    u = target * dose_scale / usable
    clipped_top = int(np.count_nonzero(u > 1.0 + INTENSITY_SLACK))
    command = np.clip(u, 0.0, 1.0) * correction.attenuation  # fraction of full scale
    log.append({"stage": "flat_field", **correction.describe(full), "dose_scale": dose_scale,
                "clipped_to_usable_max_px": clipped_top})
    # -- response: the level model of the frame mode (maskgen.projector.dose) ---------------
    model = levels if levels is not None else level_model(response, FrameMode.VIDEO, options.bits)
    intensity_cmd = command * full
    lit_px = intensity_cmd > 0
    below = lit_px & (intensity_cmd < model.black_mw_cm2)
    fraction = np.zeros(grid.shape)
    if lit_px.any():
        fraction[lit_px] = model.fraction(intensity_cmd[lit_px])
    log.append({"stage": "response", **model.describe(),
                "intensity_range_mw_cm2": [lo_i, full], "reference_point": "field centre",
                "below_black_level_px": int(below.sum())})
    # -- quantise ---------------------------------------------------------------------
    level_array = quantise(fraction, options)
    full_level = options.full_level
    log.append({"stage": "quantise", "bits": options.bits, "dither": options.dither.value,
                "max_level_error": float(np.max(np.abs(level_array - fraction * full_level), initial=0.0))
                if options.dither is Quantiser.ROUND else None})
    on = level_array > 0
    delivered = np.zeros(grid.shape)
    if on.any():
        delivered[on] = model.intensity(level_array[on].astype(float) / full_level)
    relative = flat.field / correction.field_reference if flat is not None else 1.0
    delivered = delivered * relative / dose_scale
    frame = Frame(level_array, options.bits, coverage, target, delivered, lit, usable, tuple(log), {})
    checks = area_check(frame, design, grid, homography)
    checks["roundtrip"] = roundtrip_check(frame, design, grid, homography, options)
    return Frame(level_array, options.bits, coverage, target, delivered, lit, usable, tuple(log),
                 checks)


def mirror_areas_mm2(grid: ProjectorGrid, homography: Homography) -> np.ndarray:
    """Area of each mirror on the sample, ``(H, W)`` mm^2."""
    out = np.empty(grid.shape)
    for r0, r1 in grid.row_bands(256):
        out[r0:r1] = homography.mm2_per_px2(grid.mirror_centres(r0, r1)) * grid.mirror_area
    return out


def area_check(frame: Frame, design: ExposureDesign, grid: ProjectorGrid,
               homography: Homography) -> dict:
    """On/off: lit area of the frame vs the design; grey: integrated power, mW."""
    area = mirror_areas_mm2(grid, homography)
    if design.grey:
        want = float(np.sum(frame.target_mw_cm2 * area)) / 100.0  # mW/cm^2 x mm^2 -> mW
        got = float(np.sum(frame.delivered_mw_cm2 * area)) / 100.0
        return {"power": {"design_mw": want, "frame_mw": got,
                          "relative_error": got / want - 1.0 if want else 0.0}}
    want = float(design.lit.area)
    coverage_area = float(np.sum(frame.coverage * area))
    got = float(np.sum(frame.delivered_mw_cm2 / frame.lit_mw_cm2 * area))
    return {"lit_area": {"design_mm2": want, "coverage_mm2": coverage_area, "frame_mm2": got,
                         "relative_error": got / want - 1.0 if want else 0.0}}


def roundtrip_check(frame: Frame, design: ExposureDesign, grid: ProjectorGrid,
                    homography: Homography, options: FrameOptions, n: int = 161) -> dict:
    """Warp the delivered intensity back to a sample-plane grid and compare with the design.

    Points within :data:`EDGE_MARGIN_PX` projector px of an edge (8 px for dithered
    frames, which are low-passed with sigma 2 px first) are left out.  Returns the
    largest and RMS difference, mW/cm^2 and relative to the usable maximum.
    """
    x0, y0, x1, y1 = design.sheet.bounds
    xs, ys = np.linspace(x0, x1, n), np.linspace(y0, y1, n)
    pts = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    px = homography.to_px(pts)
    dithered = options.dither is not Quantiser.ROUND
    margin_px = 4 * 2.0 if dithered else EDGE_MARGIN_PX
    margin_mm = margin_px * homography.mm_per_px(px)
    edges = design.sheet.boundary if design.grey else design.lit.boundary.union(design.sheet.boundary)
    inside = shapely.contains_xy(design.sheet, pts[:, 0], pts[:, 1])
    far = np.zeros(len(pts), dtype=bool)
    far[inside] = shapely.distance(shapely.points(pts[inside]), edges) > margin_mm[inside]
    if not far.any():
        return {"points": 0, "max_error_mw_cm2": None, "rms_error_mw_cm2": None,
                "max_relative_error": None, "edge_margin_px": margin_px}
    delivered = grid.blur(frame.delivered_mw_cm2, 2.0) if dithered else frame.delivered_mw_cm2
    got = grid.sample(delivered, px[far])
    want = design.target(pts[far], frame.lit_mw_cm2 or 0.0)
    err = got - want
    scale = frame.usable_max_mw_cm2
    return {"points": int(far.sum()), "max_error_mw_cm2": float(np.abs(err).max()),
            "rms_error_mw_cm2": float(np.sqrt(np.mean(err**2))),
            "max_relative_error": float(np.abs(err).max() / scale), "edge_margin_px": margin_px,
            "low_pass_sigma_px": 2.0 if dithered else 0.0}
