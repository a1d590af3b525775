"""A synthetic camera with a real lens for registration tests and bench/registration_rig.py.

A pinhole camera (focal length, off-centre principal point, tilted a few degrees) looks
down at the sample plane through a lens with OpenCV distortion; photos are rendered
with supersampling, camera vignetting, Gaussian blur and Gaussian noise, then
quantised.  The projector maps sample mm -> projector px by a known homography, so the
truth is known exactly at every projector point.

Rendering is split: :func:`render_clean` (the expensive part, done once per scene) and
:func:`expose` (noise and quantisation, cheap, once per seed).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from maskgen.projector.camera import CameraLens, CameraView
from maskgen.projector.checkerboard import Checkerboard
from maskgen.projector.geometry import apply_homography


def rotation(ax_deg: float = 0.0, ay_deg: float = 0.0, az_deg: float = 0.0) -> np.ndarray:
    """``Rz @ Ry @ Rx`` from angles in degrees."""
    a, b, c = (math.radians(v) for v in (ax_deg, ay_deg, az_deg))
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class PinholeCamera:
    """A camera above the sample plane (z = 0, x right, y up), looking down at the origin.

    ``size`` (w, h) px; ``f_px`` focal length; ``principal`` offset of the principal
    point from the image centre, px; ``tilt_deg`` rotations about the camera's x, y, z
    axes; ``height_mm`` distance to the origin along the optical axis (sets the scale,
    f / height px per mm);
    ``distortion`` k1, k2, p1, p2, k3.
    """

    size: tuple = (2448, 2048)
    f_px: float = 4000.0
    principal: tuple = (14.0, -9.0)
    tilt_deg: tuple = (5.0, -3.5, 2.0)
    height_mm: float = 100.0
    distortion: tuple = (-0.08, 0.03, 0.0, 0.0, 0.0)

    @property
    def lens(self) -> CameraLens:
        w, h = self.size
        k = np.array([[self.f_px, 0, (w - 1) / 2 + self.principal[0]],
                      [0, self.f_px, (h - 1) / 2 + self.principal[1]], [0, 0, 1.0]])
        return CameraLens(k, np.array(self.distortion, float))

    def plane_homography(self, board_rotation=np.eye(3), board_origin=(0.0, 0.0, 0.0)) -> np.ndarray:
        """``(3, 3)`` plane -> ideal camera px (maskgen px) for a plane placed at
        ``X = board_rotation [x, y, 0] + board_origin`` (mm; identity: the sample plane)."""
        r_cam = rotation(*self.tilt_deg) @ np.diag([1.0, -1.0, -1.0])  # looking down, image y = -y
        centre = -r_cam.T @ np.array([0.0, 0.0, self.height_mm])  # optical axis through the origin
        rb = np.asarray(board_rotation, float)
        ext = np.column_stack([r_cam @ rb[:, 0], r_cam @ rb[:, 1],
                               r_cam @ (np.asarray(board_origin, float) - centre)])
        m = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1.0]]) @ self.lens.camera_matrix @ ext
        return m / m[2, 2]

    def view(self, with_distortion: bool = True, **pose) -> CameraView:
        lens = self.lens if with_distortion else CameraLens(self.lens.camera_matrix, np.zeros(5))
        return CameraView(self.plane_homography(**pose), lens, self.size)


def render_clean(radiance, view: CameraView, *, supersample: int = 6, blur_px: float = 1.5,
                 vignetting: float = 0.3, band: int = 128) -> np.ndarray:
    """Noise-free photo ``(h, w) float64`` of a scene ``radiance(xy (..., 2)) -> [0, 1]``.

    Each raw pixel is undistorted at its centre; its ``supersample^2`` sub-points use the
    local Jacobian of the undistortion (distortion is smooth at the pixel scale).  Fewer
    than ~6 x 6 sub-points leave a per-corner aliasing bias of several 0.01 px.  The
    camera's vignetting multiplies by ``1 - vignetting (r / r_corner)^2``.
    """
    w, h = view.size_px
    inv = np.linalg.inv(view.homography)
    offs = (np.arange(supersample) + 0.5) / supersample - 0.5
    rows, cols = np.mgrid[0:h, 0:w].astype(float)
    ideal = view.undistort(np.stack([cols + 0.5, rows + 0.5], -1))
    jy, jx = np.gradient(ideal, axis=(0, 1))
    cx, cy = w / 2, h / 2
    vig = 1.0 - vignetting * ((cols + 0.5 - cx) ** 2 + (rows + 0.5 - cy) ** 2) / (cx * cx + cy * cy)
    img = np.empty((h, w))
    for r0 in range(0, h, band):
        sl = slice(r0, min(h, r0 + band))
        acc = np.zeros(rows[sl].shape)
        for dy in offs:
            for dx in offs:
                acc += radiance(apply_homography(inv, ideal[sl] + jx[sl] * dx + jy[sl] * dy))
        img[sl] = acc / supersample**2 * vig[sl]
    if blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_px)
    return img


def expose(clean: np.ndarray, *, noise: float = 0.03, seed: int = 0, bits: int = 8) -> np.ndarray:
    """Add Gaussian noise (fraction of full scale) and quantise to ``bits``."""
    img = clean + np.random.default_rng(seed).normal(0.0, noise, clean.shape)
    top = (1 << bits) - 1
    return np.clip(np.rint(img * top), 0, top).astype(np.uint8 if bits == 8 else np.uint16)


def frame_points(grid) -> tuple[list[str], np.ndarray]:
    """The projector field's four corners and centre, plane px."""
    x0, y0, x1, y1 = grid.field_box
    names = ["top-left", "top-right", "bottom-right", "bottom-left", "centre"]
    return names, np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1],
                            [(x0 + x1) / 2, (y0 + y1) / 2]])


def true_error_px(mm_to_px_fit: np.ndarray, mm_to_px_true: np.ndarray, points_px: np.ndarray) -> np.ndarray:
    """``|H_fit(H_true^-1(P)) - P|`` at projector points ``P (N, 2)``, px."""
    mm = apply_homography(np.linalg.inv(mm_to_px_true), points_px)
    return np.linalg.norm(apply_homography(mm_to_px_fit, mm) - points_px, axis=1)



#: Board positions of the small rig's photos.
SMALL_POSITIONS = ("top-left", "bottom-right", "centre")


@functools.lru_cache(maxsize=None)
def small_rig(distortion: tuple = (-0.08, 0.03, 0.0, 0.0, 0.0)) -> dict:
    """A fast rig for tests (800 x 600 camera, 320 x 240 orthogonal projector, 3 x 3
    supersampling), rendered once per process: clean photos of the printed target
    (9x6, 3.5 mm squares) and of boards at :data:`SMALL_POSITIONS`."""
    from tests.projector.conftest import perspective, projected_radiance, small_device, target_radiance
    from maskgen.projector.checkerboard import board_frame, projector_board

    dev = small_device(320, 240, "orthogonal")
    grid = dev.grid
    pw, ph = grid.plane_size
    mm_to_px = perspective(10.0, 2.0, (pw / 2 + 3.0, ph / 2 - 2.0), tilt=(4e-4, -3e-4))
    camera = PinholeCamera(size=(800, 600), f_px=1300.0, principal=(6.0, -4.0),
                           tilt_deg=(4.0, -3.0, 1.5), height_mm=65.0, distortion=distortion)
    view = camera.view()
    target = Checkerboard(9, 6, 3.5)
    clean = {"target": render_clean(target_radiance(9, 6, 3.5), view, supersample=3)}
    boards = {}
    for pos in SMALL_POSITIONS:
        boards[pos] = projector_board(grid, position=pos)
        clean[pos] = render_clean(projected_radiance(grid, board_frame(grid, boards[pos]), mm_to_px),
                                  view, supersample=3)
    return {"device": dev, "grid": grid, "mm_to_px": mm_to_px, "camera": camera, "view": view,
            "target": target, "boards": boards, "clean": clean}
