"""Flat-field correction: even out the projector's field from a photo of a full-on frame.

The photo (camera px, same pose as the geometric calibration) is mapped into the
projector's native grid: each mirror centre (plane px) -> sample mm -> camera px
(through the lens's distortion when the calibration has one), bilinear.  Lightly smoothed (Gaussian, ``smooth_px`` column pitches) to remove camera
noise and normalised to its maximum, it is the relative field ``f`` (dimensionless).

Over the *usable area* (the mirrors a design lights) the field is clipped to its
minimum ``f_min``: each mirror is attenuated by ``a = f_min / f <= 1``, applied as a
factor on its commanded intensity, so every usable mirror delivers the same fraction
of full scale.  The price is the usable maximum intensity::

    I_usable = I_full * f_min / f_ref

with ``I_full`` the projector response's full-scale intensity, measured (by the
projector calibration's power meter) at the reference point, the centre of the field,
where the field is ``f_ref``.  A camera photo is linear in intensity only if the
camera is (raw, no gamma): take it that way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from maskgen.errors import RenderError
from maskgen.projector.camera import CameraView, as_camera_view
from maskgen.projector.geometry import Homography
from maskgen.projector.pixels import GridWindow, ProjectorGrid

#: A usable mirror darker than this fraction of the brightest is refused: the sheet
#: probably extends beyond the lit field.
MIN_FIELD_FRACTION = 0.05
#: Widest smoothing, projector px (Gaussian sigma): wider flattens the vignetting the
#: flat field exists to correct, and the blur's cost grows with the kernel (6 sigma).
MAX_SMOOTH_PX = 100.0


@dataclass(frozen=True, eq=False)
class FlatField:
    """Relative full-on field per native mirror.

    Attributes
    ----------
    field : (H, W) float64
        Smoothed, normalised to a maximum of 1 (0 where the photo does not reach).
    raw : (H, W) float64
        The unsmoothed samples, same normalisation.
    source : str
    smooth_px : float
        Gaussian sigma of the smoothing, column pitches.
    reference_value, maximum : float or None
        Set on a window's part of a field (:meth:`crop`): the whole field's ``f_ref``
        and maximum, which the window may not contain.
    origin_px : (int, int)
        ``(row, col)`` of the part's first mirror in the full grid (for messages).
    """

    field: np.ndarray
    raw: np.ndarray
    source: str = "flat field"
    smooth_px: float = 2.0
    reference_value: float | None = None
    maximum: float | None = None
    origin_px: tuple[int, int] = (0, 0)

    def reference(self, grid: ProjectorGrid) -> float:
        """``f_ref``: the field at the centre of the projector field."""
        if self.reference_value is not None:
            return self.reference_value
        return float(grid.sample(self.field, np.array(grid.field_centre)))

    def crop(self, window: GridWindow) -> "FlatField":
        """The part of this (full-grid) field under ``window``, keeping ``f_ref`` and the maximum."""
        return FlatField(window.crop(self.field), window.crop(self.raw), self.source, self.smooth_px,
                         self.reference(window.full), float(self.field.max()),
                         (window.row0, window.col0))


def flat_from_native(image: np.ndarray, grid: ProjectorGrid, *, smooth_px: float = 2.0,
                     source: str = "flat field") -> FlatField:
    """A flat field from an image already in the native grid ``(H, W)``."""
    raw = np.asarray(image, dtype=float)
    if raw.ndim == 3:
        raw = raw[..., :3].mean(axis=2)
    if raw.shape != grid.shape:
        raise RenderError(f"{source}: a {raw.shape[1]} x {raw.shape[0]} px image is not the "
                          f"device's {grid.width_px} x {grid.height_px} grid")
    return _normalised(raw, grid, smooth_px, source)


def flat_from_photo(photo: np.ndarray, grid: ProjectorGrid, homography: Homography,
                    mm_to_camera: "CameraView | np.ndarray", *, smooth_px: float = 2.0,
                    source: str = "flat-field photo") -> FlatField:
    """A flat field from a camera photo of a full-on frame.

    Parameters
    ----------
    photo : (h, w) or (h, w, 3) array
        Linear camera image of the projector showing every mirror on.
    grid : ProjectorGrid
    homography : Homography
        Sample mm -> projector plane px.
    mm_to_camera : CameraView or (3, 3) float64
        Sample mm -> camera px (the geometric calibration's camera, with its lens; a
        plain matrix for a distortion-free camera).
    smooth_px : float
        Gaussian sigma, column pitches (>= 0).
    """
    view = as_camera_view(mm_to_camera)
    img = np.asarray(photo, dtype=np.float32)
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    raw = np.empty(grid.shape)
    for r0, r1 in grid.row_bands(256):
        cam = view.to_camera(homography.to_mm(grid.mirror_centres(r0, r1)))
        mx = (cam[..., 0] - 0.5).astype(np.float32)
        my = (cam[..., 1] - 0.5).astype(np.float32)
        raw[r0:r1] = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                               borderValue=0.0)
    return _normalised(raw, grid, smooth_px, source)


def _normalised(raw: np.ndarray, grid: ProjectorGrid, smooth_px: float, source: str) -> FlatField:
    if isinstance(smooth_px, bool) or not isinstance(smooth_px, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(smooth_px) and 0 <= smooth_px <= MAX_SMOOTH_PX):
        raise RenderError(f"flat smoothing={smooth_px!r} must be a number in [0, {MAX_SMOOTH_PX:g}] px")
    raw = np.clip(np.nan_to_num(raw, nan=0.0), 0.0, None)
    smooth = grid.blur(raw, smooth_px)
    top = float(smooth.max())
    if top <= 0:
        raise RenderError(f"{source}: the flat-field image is dark everywhere on the projector field")
    return FlatField(smooth / top, raw / top, source, float(smooth_px))


@dataclass(frozen=True, eq=False)
class FlatCorrection:
    """The attenuation that clips the field to its minimum over the usable area.

    Attributes
    ----------
    attenuation : (H, W) float64
        ``f_min / f`` (<= 1) where ``f > 0``, else 0 (without a flat field, a read-only
        broadcast of 1.0).
    field_min, field_max, field_reference : float
        ``f_min`` (over the usable area), ``f_max`` (over the field) and ``f_ref``.
    usable_fraction : float
        ``f_min / f_ref``: the usable maximum as a fraction of full scale.
    photo_noise : float
        RMS of ``raw / field - 1`` over the usable area (what the smoothing removed).
    usable_px : int
        Mirrors in the usable area.
    """

    attenuation: np.ndarray
    field_min: float
    field_max: float
    field_reference: float
    usable_fraction: float
    photo_noise: float
    usable_px: int
    source: str

    def describe(self, full_scale_mw_cm2: float | None = None) -> dict:
        out = {"source": self.source, "field_min": self.field_min, "field_max": self.field_max,
               "field_reference": self.field_reference, "reference_point": "field centre",
               "usable_fraction_of_full_scale": self.usable_fraction,
               "photo_noise_rms": self.photo_noise, "usable_px": self.usable_px}
        if full_scale_mw_cm2 is not None:
            out["usable_max_mw_cm2"] = full_scale_mw_cm2 * self.usable_fraction
        return out


def flat_correction(flat: FlatField | None, grid: ProjectorGrid, usable: np.ndarray, *,
                    min_fraction: float = MIN_FIELD_FRACTION) -> FlatCorrection:
    """Clip the field to its minimum over ``usable (H, W) bool``; identity without a flat field.

    Raises
    ------
    RenderError
        If some usable mirror is darker than ``min_fraction`` of the brightest.
    """
    usable = np.asarray(usable, dtype=bool)
    if flat is None:  # a read-only view of one 1.0: no (H, W) array
        return FlatCorrection(np.broadcast_to(np.float64(1.0), grid.shape), 1.0, 1.0, 1.0, 1.0, 0.0,
                              int(usable.sum()), "none (uniform field assumed)")
    f = flat.field
    f_ref = flat.reference(grid)
    if not usable.any():
        f_min = f_ref
    else:
        f_min = float(f[usable].min())
        if f_min < min_fraction:
            r, c = np.argwhere(usable & (f == f_min))[0] + np.asarray(flat.origin_px)
            raise RenderError(f"{flat.source}: the design covers mirror (row {r}, col {c}) where the "
                              f"field is {f_min:.3g} of its maximum (< {min_fraction:g}); move the "
                              "design into the lit field or retake the flat-field photo")
    if f_ref <= 0:
        raise RenderError(f"{flat.source}: the field centre is dark; the flat-field photo does not "
                          "cover the projector field")
    with np.errstate(divide="ignore", invalid="ignore"):
        att = np.where(f > 0, np.minimum(f_min / f, 1.0), 0.0)
        ratio = np.where(usable & (f > 0), flat.raw / f - 1.0, 0.0)
    noise = float(np.sqrt(np.mean(ratio[usable] ** 2))) if usable.any() else 0.0
    f_max = flat.maximum if flat.maximum is not None else float(f.max())
    return FlatCorrection(att, f_min, f_max, f_ref, f_min / f_ref, noise,
                          int(usable.sum()), flat.source)
