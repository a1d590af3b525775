"""Synthetic camera-projector setups: known homographies, rendered photos (blur, noise)."""
from __future__ import annotations

import io
import math

import cv2
import numpy as np
from PIL import Image

from maskgen.projector.checkerboard import Checkerboard
from maskgen.projector.devices import parse_device
from maskgen.projector.geometry import apply_homography
from maskgen.projector.pixels import ProjectorGrid

CAMERA_SIZE = (640, 480)  # width, height px


def small_device(width=320, height=240, layout="orthogonal", packing="rgb24", bits=None,
                 mm_per_px=0.1, max_us=2_000_000, min_us=100, **extra):
    """A small profile for fast tests (same keys as templates/devices)."""
    data = {"name": f"test {layout} {width}x{height}", "width_px": width, "height_px": height,
            "pixel_layout": layout, "pitch_um": 7.6, "bit_depths": bits or [1, 2, 3, 4, 5, 6, 7, 8],
            "packing": packing, "max_exposure_us": max_us, "min_exposure_us": min_us,
            "frame_rate_hz": 120.0, "mm_per_px": mm_per_px, **extra}
    return parse_device(data, "<test>")


def perspective(scale, angle_deg, centre, tilt=(0.0, 0.0), flip_y=True):
    """A homography mm -> px: rotate, scale (px per mm), y flip, slight perspective, shift."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    fy = -1.0 if flip_y else 1.0
    m = np.array([[scale * c, -scale * s, 0.0], [fy * scale * s, fy * scale * c, 0.0],
                  [tilt[0], tilt[1], 1.0]])
    t = np.array([[1.0, 0.0, centre[0]], [0.0, 1.0, centre[1]], [0.0, 0.0, 1.0]])
    return t @ m


def render_camera(radiance, mm_to_camera, size=CAMERA_SIZE, supersample=3, blur_px=1.0,
                  noise=0.01, seed=0, bits=8):
    """A camera photo ``(h, w)`` uint8 (or uint16) of a scene, radiance(xy_mm) in [0, 1]."""
    w, h = size
    offs = (np.arange(supersample) + 0.5) / supersample
    rows, cols = np.mgrid[0:h, 0:w].astype(float)
    acc = np.zeros((h, w))
    inv = np.linalg.inv(mm_to_camera)
    for dy in offs:
        for dx in offs:
            acc += radiance(apply_homography(inv, np.stack([cols + dx, rows + dy], -1)))
    img = acc / supersample**2
    if blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_px)
    img = img + np.random.default_rng(seed).normal(0.0, noise, img.shape)
    top = (1 << bits) - 1
    return np.clip(np.rint(img * top), 0, top).astype(np.uint8 if bits == 8 else np.uint16)


def projected_radiance(grid: ProjectorGrid, frame: np.ndarray, mm_to_px, dark=0.03, bright=0.85):
    """Radiance on the sample of a native frame (0..255) shown through mm_to_px."""
    lattice = grid.to_lattice(frame.astype(float) / 255.0, fill=-1.0)

    def radiance(xy_mm):
        uv = grid.plane_to_lattice(apply_homography(mm_to_px, xy_mm))
        i, j = np.floor(uv[..., 0]).astype(int), np.floor(uv[..., 1]).astype(int)
        ok = (i >= 0) & (j >= 0) & (i < lattice.shape[1]) & (j < lattice.shape[0])
        v = np.full(i.shape, -1.0)
        v[ok] = lattice[j[ok], i[ok]]
        out = np.where(v < 0, 0.0, dark + (bright - dark) * np.clip(v, 0, 1))
        return out
    return radiance


def target_radiance(nx, ny, square_mm, paper=0.9, ink=0.08):
    """A printed checkerboard centred on the origin (black corner top-left, y up)."""
    board = Checkerboard(nx, ny, square_mm)
    cx, cy = 0.5 * (nx + 1) * square_mm, 0.5 * (ny + 1) * square_mm

    def radiance(xy_mm):
        bx = xy_mm[..., 0] + cx
        by = cy - xy_mm[..., 1]
        return np.where(board.is_black(np.stack([bx, by], -1)), ink, paper)
    return radiance


def vignette(grid: ProjectorGrid, mm_to_px, fall=0.35):
    """Radiance of a full-on frame with a smooth, off-centre vignette (peak 0.9)."""
    pw, ph = grid.plane_size
    cx, cy, r2 = 0.42 * pw, 0.55 * ph, (pw**2 + ph**2) / 4

    def radiance(xy_mm):
        p = apply_homography(mm_to_px, xy_mm)
        d2 = ((p[..., 0] - cx) ** 2 + (p[..., 1] - cy) ** 2) / r2
        inside = (p[..., 0] >= 0) & (p[..., 0] <= pw) & (p[..., 1] >= 0) & (p[..., 1] <= ph)
        return np.where(inside, 0.9 * (1 - fall * d2), 0.0)

    def truth(xy_px):
        d2 = ((xy_px[..., 0] - cx) ** 2 + (xy_px[..., 1] - cy) ** 2) / r2
        return 1 - fall * d2
    return radiance, truth


def png_bytes(array):
    out = io.BytesIO()
    Image.fromarray(array).save(out, format="PNG")
    return out.getvalue()


def setup(layout="orthogonal", width=320, height=240, noise=0.01, blur_px=1.0, seed=1):
    """A synthetic rig: device, true mm->px and mm->camera homographies."""
    dev = small_device(width, height, layout)
    grid = dev.grid
    pw, ph = grid.plane_size
    mm_to_px = perspective(9.5, 4.0, (pw / 2 + 3.2, ph / 2 - 2.1), tilt=(4e-4, -3e-4))
    mm_to_cam = perspective(17.0, -7.0, (CAMERA_SIZE[0] / 2 + 5, CAMERA_SIZE[1] / 2 - 4),
                            tilt=(-6e-4, 5e-4))
    return dev, grid, mm_to_px, mm_to_cam
