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

The stages run on the window of mirrors around the design's sheet
(:class:`~maskgen.projector.pixels.GridWindow`, :data:`WINDOW_MARGIN_PX` of dark mirrors
around it), not on the whole field: a design usually lights a small part of it.  The
frame is embedded in the full grid at the end (:func:`in_window`).

Tolerance (tested): for undithered 8-bit frames the delivered intensity, warped back
to the sample plane, reproduces the design within 1 % of the usable maximum at
points at least 2 px from an edge (half a grey level through a gamma-2.2 response is
<= 0.45 %; the rest is bilinear resampling of a smooth profile).  The on/off lit area
(coverage x mirror area in mm^2, from the quantised frame) is preserved within 1 %.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable

import numpy as np
import shapely
from PIL import Image

from maskgen.errors import RenderError
from maskgen.projector.designs import ExposureDesign
from maskgen.projector.dose import FrameMode, LevelModel, level_model
from maskgen.projector.flatfield import FlatCorrection, FlatField, flat_correction
from maskgen.projector.geometry import Homography
from maskgen.projector.pixels import GridWindow, ProjectorGrid
from maskgen.render._polygons import polygon_rings

#: Intensities this far (relative) above the usable maximum are rounding, not a request.
INTENSITY_SLACK = 1e-6
#: Points closer than this to an edge (projector px) are left out of the round trip.
EDGE_MARGIN_PX = 2.0
#: Dark mirrors kept around a design's window, plane px: beyond the round trip's
#: low-pass (3 sigma of 2 px) and the dose check's edge margins.
WINDOW_MARGIN_PX = 16.0
#: Sample points a grey-scale design is evaluated at per chunk: bounds the memory of the
#: supersampling (a few float64 temporaries of this many points) whatever the frame size.
POINTS_PER_CHUNK = 1 << 18

#: ``progress(stage, done, total)``: long stages report how far they are, ``done`` of
#: ``total`` units (mirrors, or 0/1 and 1/1 around a stage); it may raise to abort.
Progress = Callable[[str, int, int], None]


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
                where: np.ndarray, k: int, progress: Progress | None = None) -> np.ndarray:
    """Mean intensity over ``k x k`` points of each mirror in ``where`` (others 0), ``(H, W)``.

    The points are the mirror's lattice sub-cell centres
    (:meth:`~maskgen.projector.pixels.ProjectorGrid.subsample_offsets`).  Lattice ->
    plane is affine, so lattice -> sample mm is one projective map; its numerators and
    denominator are a per-mirror part plus a per-point part, added by broadcasting (no
    ``(H, W, k*k, 2)`` plane array).  Mirrors go in row bands of about
    :data:`POINTS_PER_CHUNK` points.
    """
    out = np.zeros(grid.shape)
    m = homography.inverse_matrix @ grid.lattice_matrix  # lattice (u, v, 1) -> mm (homogeneous)
    offsets = grid.subsample_offsets(k)
    per_point = offsets @ m[:, :2].T  # (k*k, 3)
    counts = np.cumsum(np.count_nonzero(where, axis=1))
    total = int(counts[-1]) if counts.size else 0
    per_band = max(1, POINTS_PER_CHUNK // (k * k))
    cuts = np.searchsorted(counts, np.arange(per_band, total, per_band), side="right")
    bounds = np.unique(np.concatenate([[0], cuts, [grid.height_px]]))
    done = 0
    for r0, r1 in zip(bounds[:-1], bounds[1:]):
        rows, cols = np.nonzero(where[r0:r1])
        if rows.size == 0:
            continue
        rows += r0
        lj, li = grid.lattice_cells(rows, cols)
        xy = np.empty((rows.size, k * k, 2))
        w = (m[2, 0] * li + m[2, 1] * lj + m[2, 2])[:, None] + per_point[:, 2]  # (M, k*k)
        for axis in (0, 1):
            num = (m[axis, 0] * li + m[axis, 1] * lj + m[axis, 2])[:, None] + per_point[:, axis]
            np.divide(num, w, out=xy[..., axis])
        out[rows, cols] = design.intensity_mw_cm2(xy).mean(axis=-1)
        done += rows.size
        if progress is not None:
            progress("grey means", done, total)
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
        f *= full
        return np.rint(f, out=f).astype(np.uint8)
    if options.dither is Quantiser.ORDERED:
        h, w = f.shape
        th = np.tile(_bayer(8), (h // 8 + 1, w // 8 + 1))[:h, :w]
        return np.clip(np.floor(f * full + th), 0, full).astype(np.uint8)
    img = Image.fromarray(np.clip(np.rint(f * 255), 0, 255).astype(np.uint8), "L")
    return np.asarray(img.convert("1", dither=Image.Dither.FLOYDSTEINBERG), dtype=np.uint8)


@dataclass(frozen=True, eq=False)
class Warped:
    """Stage 1 of a frame: the design in projector mirrors, before any intensity scaling.

    The arrays cover ``window`` only (the mirrors around the design, in the window's
    own grid, :class:`~maskgen.projector.pixels.GridWindow`): ``coverage (h, w)``:
    area fraction of each mirror in the lit region (grey: the sheet);
    ``mean_mw_cm2 (h, w)``: grey designs' intensity averaged over each mirror
    (``None`` for on/off); ``log``: the warp stage's record; ``homography``: the
    device's, sample mm -> full-grid plane px.
    """

    design: ExposureDesign
    coverage: np.ndarray
    mean_mw_cm2: np.ndarray | None
    log: dict
    window: GridWindow
    homography: Homography

    @property
    def footprint(self) -> np.ndarray:
        return self.coverage > 0

    @functools.cached_property
    def local_homography(self) -> Homography:
        """Sample mm -> the window's plane px."""
        return _window_homography(self.window, self.homography)

    def local(self, grid: ProjectorGrid, flat: FlatField | None
              ) -> tuple[ProjectorGrid, Homography, FlatField | None]:
        """The window's grid, homography and flat field, from the device's (or the window's)."""
        win = self.window
        if grid.layout is not win.full.layout or grid.shape not in (win.shape, win.full.shape):
            raise RenderError(f"a {grid.width_px} x {grid.height_px} px grid is neither the "
                              f"device's nor this design's window")
        if grid.shape == win.shape:
            return grid, self.local_homography, flat
        if flat is not None and flat.field.shape == win.full.shape:
            flat = flat.crop(win)
        return win.grid, self.local_homography, flat

    def widened(self, window: GridWindow) -> "Warped":
        """The same warp on a larger window of the same grid (dark where it was not)."""
        if window.is_whole and self.window.is_whole:
            return self
        mean = None if self.mean_mw_cm2 is None else window.take(self.mean_mw_cm2, self.window)
        return Warped(self.design, window.take(self.coverage, self.window), mean, self.log, window,
                      self.homography)


def _window_homography(window: GridWindow, homography: Homography) -> Homography:
    if window.is_whole:
        return homography
    return Homography(window.plane_shift @ homography.matrix)


def warp(design: ExposureDesign, grid: ProjectorGrid, homography: Homography,
         supersample: int = 3, *, progress: Progress | None = None) -> Warped:
    """Stage 1: refuse a design outside the field, rasterise it exactly (see module doc).

    Only the window of mirrors around the sheet (plus :data:`WINDOW_MARGIN_PX`) is
    computed: the rings' vertices are mapped to the full grid's plane and shifted to
    the window's (an exact subtraction of whole or half pixels).
    """
    fits = check_fits(design, grid, homography)
    window = grid.window(fits["sheet_box_px"], WINDOW_MARGIN_PX)
    offset = np.array(window.plane_offset)
    rings, weights = _plane_rings(design.sheet if design.grey else design.lit, homography)
    local = window.grid
    coverage = local.coverage([r - offset for r in rings], weights)
    k = supersample
    mean = None
    if design.grey:
        mean = _grey_means(design, local, _window_homography(window, homography), coverage > 0, k,
                           progress)
    log = {"stage": "warp", "homography_mm_to_px": homography.as_list(),
           "method": "polygon vertices mapped through the homography; exact area coverage "
                     "of each mirror footprint" + (f"; linear intensity averaged over {k}x{k} "
                                                   "points per mirror" if design.grey else ""),
           "pixel_layout": grid.layout.value, "lit_mirrors": int(np.count_nonzero(coverage)),
           **fits, "window_px": {"rows": [window.row0, window.row1],
                                 "cols": [window.col0, window.col1]}}
    return Warped(design, coverage, mean, log, window, homography)


def usable_maximum(warped: Warped, grid: ProjectorGrid, response,
                   flat: FlatField | None) -> tuple[float, FlatCorrection]:
    """``(I_usable mW/cm^2, correction)``: full scale times the field's minimum over the design.

    ``grid`` and ``flat`` are the device's or already the window's (:meth:`Warped.local`).
    """
    grid, _, flat = warped.local(grid, flat)
    correction = flat_correction(flat, grid, warped.footprint)
    full = float(response.intensity_range_mw_cm2[1])
    return full * correction.usable_fraction, correction


def _embedded(frame: "Frame", window: GridWindow) -> "Frame | None":
    """``frame`` (on ``window``) in the full grid, or ``None`` if some array is not uniform
    on the window's rim (then outside the window cannot be assumed to match it)."""
    if window.is_whole:
        return frame
    arrays = [f.name for f in dataclasses.fields(frame)
              if isinstance(getattr(frame, f.name), np.ndarray)
              and getattr(frame, f.name).shape[:2] == window.shape]
    fills = {name: window.rim_value(getattr(frame, name)) for name in arrays}
    if any(fill is None for fill in fills.values()):
        return None
    changes = {}
    for name in arrays:
        changes[name] = window.embed(getattr(frame, name), fills[name])
        # the window frame is discarded after this: let each window array go as soon as its
        # full-grid copy exists, so the two sets are never resident together
        object.__setattr__(frame, name, None)
    return dataclasses.replace(frame, **changes)


def in_window(warped: Warped, grid: ProjectorGrid, homography: Homography,
              flat: FlatField | None, options: FrameOptions,
              render: Callable[[Warped, ProjectorGrid, Homography, FlatField | None], "Frame"], *,
              progress: Progress | None = None) -> "Frame":
    """Stages 2-4 on the design's window of mirrors; the frame embedded in ``grid``.

    ``render(warped, grid, homography, flat) -> Frame`` runs the stages (:func:`finish`
    with its options bound) and is given the window's grid, homography and flat field.
    Outside the window every mirror is dark: each frame array is embedded with the
    value it holds all along the window's rim.  If some array is not uniform there (a
    stage gave dark mirrors different values, e.g. a black level times a flat field),
    the frame is rendered again on the whole grid, so the result never depends on the
    window.  Floyd-Steinberg diffusion carries error right and down, so its window
    runs from the design's first row to the bottom of the grid, full width; ordered
    dithering keeps its phase because windows start on multiples of 8.
    """
    if options.dither is Quantiser.DIFFUSION:
        full = warped.window.full
        warped = warped.widened(GridWindow(full, warped.window.row0, full.height_px, 0, full.width_px))
    if progress is not None:
        progress("levels and checks", 0, 1)
    local_grid, local_h, local_flat = warped.local(grid, flat)
    local = render(warped, local_grid, local_h, local_flat)
    frame = _embedded(local, warped.window)
    del local
    if frame is None:
        whole = warped.widened(grid.whole())
        frame = render(whole, grid, homography, flat)
    if progress is not None:
        progress("levels and checks", 1, 1)
    return frame


def render_frame(design: ExposureDesign, grid: ProjectorGrid, homography: Homography, response,
                 flat: FlatField | None = None, options: FrameOptions = FrameOptions(), *,
                 dose_scale: float = 1.0, levels: LevelModel | None = None,
                 progress: Progress | None = None) -> Frame:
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
    progress : callable, optional
        ``progress(stage, done, total)`` (:data:`Progress`).

    Raises
    ------
    RenderError
        Design outside the field, or asking for more than the usable maximum intensity.
    """
    warped = warp(design, grid, homography, options.supersample, progress=progress)

    def stages(w, g, h, f):
        return finish(w, g, h, response, f, options, dose_scale=dose_scale, levels=levels)
    return in_window(warped, grid, homography, flat, options, stages, progress=progress)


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
    u = target * (dose_scale / usable)
    clipped_top = int(np.count_nonzero(u > 1.0 + INTENSITY_SLACK))
    command = np.clip(u, 0.0, 1.0, out=u)  # fraction of full scale; u is done with
    command *= correction.attenuation
    log.append({"stage": "flat_field", **correction.describe(full), "dose_scale": dose_scale,
                "clipped_to_usable_max_px": clipped_top})
    # -- response: the level model of the frame mode (maskgen.projector.dose) ---------------
    model = levels if levels is not None else level_model(response, FrameMode.VIDEO, options.bits)
    # (arrays of the window's size are reused in place: a 4K frame's window is ~20 MB each)
    intensity_cmd = command
    intensity_cmd *= full
    lit_px = intensity_cmd > 0
    below = int(np.count_nonzero(lit_px & (intensity_cmd < model.black_mw_cm2)))
    lit_values = intensity_cmd[lit_px]
    fraction = intensity_cmd   # the same buffer, now holding fractions of full level
    fraction[...] = 0.0
    if lit_values.size:
        fraction[lit_px] = model.fraction(lit_values)
    del intensity_cmd, command, u, lit_values
    log.append({"stage": "response", **model.describe(),
                "intensity_range_mw_cm2": [lo_i, full], "reference_point": "field centre",
                "below_black_level_px": below})
    # -- quantise ---------------------------------------------------------------------
    level_array = quantise(fraction, options)
    full_level = options.full_level
    max_error = None
    if options.dither is Quantiser.ROUND:
        fraction *= full_level
        fraction -= level_array
        np.abs(fraction, out=fraction)
        max_error = float(np.max(fraction, initial=0.0))
    log.append({"stage": "quantise", "bits": options.bits, "dither": options.dither.value,
                "max_level_error": max_error})
    on = level_array > 0
    delivered = fraction       # the buffer again: the fractions are done with
    delivered[...] = 0.0
    del fraction
    if on.any():
        delivered[on] = model.intensity(level_array[on] * (1.0 / full_level))
    if flat is not None:
        delivered *= flat.field
        delivered /= correction.field_reference
    delivered /= dose_scale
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


def _area_weighted_sums(grid: ProjectorGrid, homography: Homography, *arrays: np.ndarray) -> list[float]:
    """``sum(a * mirror area)`` for each ``(H, W)`` array, in row bands (mm^2 x a's unit)."""
    sums = [0.0] * len(arrays)
    for r0, r1 in grid.row_bands(256):
        area = homography.mm2_per_px2(grid.mirror_centres(r0, r1)) * grid.mirror_area
        for i, a in enumerate(arrays):
            sums[i] += float(np.sum(a[r0:r1] * area))
    return sums


def area_check(frame: Frame, design: ExposureDesign, grid: ProjectorGrid,
               homography: Homography) -> dict:
    """On/off: lit area of the frame vs the design; grey: integrated power, mW."""
    if design.grey:
        want, got = (v / 100.0 for v in  # mW/cm^2 x mm^2 -> mW
                     _area_weighted_sums(grid, homography, frame.target_mw_cm2, frame.delivered_mw_cm2))
        return {"power": {"design_mw": want, "frame_mw": got,
                          "relative_error": got / want - 1.0 if want else 0.0}}
    want = float(design.lit.area)
    coverage_area, delivered = _area_weighted_sums(grid, homography, frame.coverage,
                                                   frame.delivered_mw_cm2)
    got = delivered / frame.lit_mw_cm2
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
    shapely.prepare(edges)  # indexed distances: the edges have thousands of segments
    far[inside] = ~shapely.dwithin(edges, shapely.points(pts[inside]), margin_mm[inside])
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
