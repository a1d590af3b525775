"""Registration preview: the warped frames drawn over the calibration photo.

Every camera pixel is mapped camera px -> sample mm -> projector plane px (undoing the
lens's distortion when the calibration has one), and the frame's delivered intensity
(as a fraction of its usable maximum) is sampled there and blended over the photo in a
colour per step.  The sheet outlines (mm -> camera px) and the edge of the projector
field are drawn on top, densified so that lens distortion bends them as it bends the
photo, so a user sees where each design will land before exposing.
"""
from __future__ import annotations

import io
import json
from typing import Sequence

import cv2
import numpy as np
from PIL import Image, PngImagePlugin

from maskgen.projector.camera import CameraView, as_camera_view
from maskgen.projector.designs import ExposureDesign
from maskgen.projector.frames import Frame
from maskgen.projector.geometry import Homography
from maskgen.projector.pixels import ProjectorGrid
from maskgen.render._polygons import polygon_rings

#: Overlay colours (RGB), one per step, cycled.
COLOURS = ((255, 40, 200), (0, 200, 255), (255, 170, 0), (120, 255, 60), (170, 120, 255))


def _rgb(photo: np.ndarray) -> np.ndarray:
    """``(h, w, 3) float64`` in 0..255 from a grey or colour photo of any depth."""
    img = np.asarray(photo)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    img = img[..., :3]
    if img.dtype == np.uint8:
        return img.astype(np.float64)
    top = float(img.max()) or 1.0
    return img.astype(np.float64) * (255.0 / top)


def _densified(ring: np.ndarray, pieces: int = 16) -> np.ndarray:
    """``(N, 2)`` ring with every edge split into ``pieces`` (lines bend through a lens)."""
    ring = np.asarray(ring, dtype=float)
    t = (np.arange(pieces) / pieces)[None, :, None]
    nxt = np.roll(ring, -1, axis=0)
    return (ring[:, None] + t * (nxt - ring)[:, None]).reshape(-1, 2)


def preview_png(photo: np.ndarray, items: Sequence[tuple[ExposureDesign, Frame]],
                grid: ProjectorGrid, homography: Homography,
                mm_to_camera: "CameraView | np.ndarray",
                *, alpha: float = 0.6, meta: dict | None = None) -> bytes:
    """PNG bytes of the overlay.

    Parameters
    ----------
    photo : (h, w) or (h, w, 3) array
        The camera photo (e.g. of the projected checkerboard).
    items : sequence of (ExposureDesign, Frame)
        Placed designs and their rendered frames.
    grid, homography : the projector and sample mm -> plane px.
    mm_to_camera : CameraView or (3, 3) float64
        Sample mm -> camera px (with the lens, as the geometric calibration keeps it).
    alpha : float
        Opacity of a fully lit mirror's overlay.
    """
    view = as_camera_view(mm_to_camera)
    base = _rgb(photo)
    h, w = base.shape[:2]
    rows, cols = np.mgrid[0:h, 0:w].astype(float)
    cam = np.stack([cols + 0.5, rows + 0.5], axis=-1)
    plane = homography.to_px(view.to_mm(cam))
    out = base.copy()
    for k, (design, frame) in enumerate(items):
        colour = np.array(COLOURS[k % len(COLOURS)], dtype=float)
        level = grid.sample(frame.delivered_mw_cm2 / frame.usable_max_mw_cm2, plane)
        a = (alpha * np.clip(level, 0.0, 1.0))[..., None]
        out = out * (1 - a) + colour * a
    out = np.clip(np.rint(out), 0, 255).astype(np.uint8)
    # field edge and sheet outlines, mapped vertex by vertex (lines stay lines)
    x0, y0, x1, y1 = grid.field_box
    box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
    edge = np.linspace(0, 1, 33)[:, None]
    dense = np.concatenate([box[i] + edge * (box[i + 1] - box[i]) for i in range(4)])
    field_cam = view.to_camera(homography.to_mm(dense))
    cv2.polylines(out, [np.rint(field_cam - 0.5).astype(np.int32)], True, (255, 255, 0), 1, cv2.LINE_AA)
    for k, (design, _) in enumerate(items):
        colour = tuple(int(c) for c in COLOURS[k % len(COLOURS)])
        for _, _, ring in polygon_rings(design.sheet):
            pts = view.to_camera(_densified(ring) if view.distorted else ring) - 0.5
            cv2.polylines(out, [np.rint(pts).astype(np.int32)], True, colour, 1, cv2.LINE_AA)
    info = PngImagePlugin.PngInfo()
    info.add_itxt("maskgen", json.dumps({"preview": [d.name for d, _ in items], **(meta or {})}))
    buf = io.BytesIO()
    Image.fromarray(out, "RGB").save(buf, format="PNG", pnginfo=info)
    return buf.getvalue()
