"""The camera: a lens (OpenCV pinhole + distortion) and its view of the sample plane.

A photo's pixel is *raw* (where the lens put the light).  Undistorting it gives the
*ideal* pixel a distortion-free pinhole with the same camera matrix would have seen;
the sample plane, a printed target and the projector plane all map to ideal pixels
by homographies, which is what makes the registration a set of plane-to-plane fits::

    sample mm --H_cam--> ideal camera px --distort--> raw camera px (the photo)

Distortion is OpenCV's model (Brown-Conrady, coefficients ``k1, k2, p1, p2, k3``)::

    x = (u - cx) / fx,  y = (v - cy) / fy,  r^2 = x^2 + y^2
    x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
    y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
    u_d = fx x_d + cx,  v_d = fy y_d + cy

The camera matrix is stored in OpenCV's pixel convention (pixel centres at integers);
maskgen's camera px (pixel ``(r, c)`` covers ``[c, c+1) x [r, r+1)``) are OpenCV's
+ 1/2, and every method here takes and returns maskgen px.

:func:`fit_lens` runs ``cv2.calibrateCamera`` on photos of a printed target.  What it
can determine depends on the poses (see docs/registration.md): three or more distinct
poses give the full model; one or two give only radial terms about a principal point
fixed at the image centre, with square pixels and, for one pose, a nominal focal
length (a flat, near-frontal view cannot tell focal length from distance).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from maskgen.errors import GeometryError
from maskgen.projector.geometry import apply_homography

#: Names of OpenCV's five distortion coefficients, in its order.
DISTORTION_NAMES = ("k1", "k2", "p1", "p2", "k3")
#: Distortion coefficients each lens model fits.
MODEL_TERMS = {"none": (), "radial": ("k1", "k2"), "full": ("k1", "k2", "p1", "p2")}
#: Distinct target poses the full model needs (OpenCV's planar calibration).
FULL_MODEL_POSES = 3
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 60, 1e-14)


@dataclass(frozen=True, eq=False)
class CameraLens:
    """A pinhole camera matrix and OpenCV distortion coefficients.

    Parameters
    ----------
    camera_matrix : (3, 3) float64
        ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, px, OpenCV convention.
    distortion : (5,) float64
        ``k1, k2, p1, p2, k3`` (dimensionless).
    """

    camera_matrix: np.ndarray
    distortion: np.ndarray

    def __post_init__(self) -> None:
        k = np.array(self.camera_matrix, dtype=float)
        d = np.zeros(5)
        given = np.asarray(self.distortion, dtype=float).ravel()
        if k.shape != (3, 3) or not np.all(np.isfinite(k)) or given.size > 5 or \
                not np.all(np.isfinite(given)):
            raise GeometryError("a camera lens needs a finite 3 x 3 camera matrix and at most five "
                                "finite distortion coefficients k1, k2, p1, p2, k3")
        if not (k[0, 0] > 0 and k[1, 1] > 0):
            raise GeometryError(f"camera focal lengths fx={k[0, 0]!r}, fy={k[1, 1]!r} must be > 0 px")
        d[:given.size] = given
        for a in (k, d):
            a.setflags(write=False)
        object.__setattr__(self, "camera_matrix", k)
        object.__setattr__(self, "distortion", d)

    @property
    def distorted(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return bool(np.any(self.distortion != 0))

    def distort(self, ideal_px: np.ndarray) -> np.ndarray:
        """``(..., 2)`` ideal camera px -> raw camera px (closed form)."""
        return distort_points(ideal_px, self.camera_matrix, self.distortion)

    def undistort(self, raw_px: np.ndarray) -> np.ndarray:
        """``(..., 2)`` raw camera px -> ideal camera px (``cv2.undistortPoints``, iterated to 1e-14)."""
        p = np.asarray(raw_px, dtype=float)
        if not self.distorted:
            return p.copy()
        flat = p.reshape(-1, 1, 2) - 0.5
        out = np.empty_like(flat)
        step = 1 << 20
        for i in range(0, len(flat), step):
            out[i:i + step] = cv2.undistortPoints(flat[i:i + step], self.camera_matrix,
                                                  self.distortion, R=None, P=self.camera_matrix,
                                                  criteria=_UNDISTORT_CRITERIA)
        return out.reshape(p.shape) + 0.5

    def describe(self) -> dict:
        return {"camera_matrix": [[float(v) for v in r] for r in self.camera_matrix],
                "distortion": dict(zip(DISTORTION_NAMES, (float(v) for v in self.distortion))),
                "convention": "OpenCV: pixel centres at integers (maskgen camera px = OpenCV + 1/2)"}

    @classmethod
    def from_dict(cls, data: dict) -> "CameraLens":
        dist = data["distortion"]
        if isinstance(dist, dict):
            dist = [dist.get(n, 0.0) for n in DISTORTION_NAMES]
        return cls(np.array(data["camera_matrix"], dtype=float), np.array(dist, dtype=float))


def distort_points(ideal_px: np.ndarray, camera_matrix: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """OpenCV's forward distortion (module docstring) of ``(..., 2)`` maskgen px."""
    p = np.asarray(ideal_px, dtype=float)
    k = camera_matrix
    k1, k2, p1, p2, k3 = (float(v) for v in np.asarray(distortion, float).ravel()[:5])
    x = (p[..., 0] - 0.5 - k[0, 2]) / k[0, 0]
    y = (p[..., 1] - 0.5 - k[1, 2]) / k[1, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([k[0, 0] * xd + k[0, 2] + 0.5, k[1, 1] * yd + k[1, 2] + 0.5], axis=-1)


@dataclass(frozen=True, eq=False)
class CameraView:
    """Where the camera sees the sample plane: a homography to ideal px, then the lens.

    Parameters
    ----------
    homography : (3, 3) float64
        Sample mm -> ideal camera px (maskgen convention).
    lens : CameraLens or None
        None for a distortion-free camera (raw px = ideal px).
    size_px : (int, int) or None
        Image width and height, px.

    ``numpy.asarray(view)`` is the homography, so code written for a plain 3 x 3 camera
    matrix keeps working (exactly, for a lens without distortion).
    """

    homography: np.ndarray
    lens: CameraLens | None = None
    size_px: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        m = np.array(self.homography, dtype=float)
        if m.shape != (3, 3) or not np.all(np.isfinite(m)) or abs(np.linalg.det(m)) < 1e-300:
            raise GeometryError("the camera homography must be a finite, invertible 3 x 3 matrix")
        m = m / m[2, 2]
        m.setflags(write=False)
        object.__setattr__(self, "homography", m)
        object.__setattr__(self, "_inverse", np.linalg.inv(m))

    def __array__(self, dtype=None, copy=None):
        return np.array(self.homography, dtype=dtype)

    @property
    def distorted(self) -> bool:
        return self.lens is not None and self.lens.distorted

    def to_camera(self, xy_mm: np.ndarray) -> np.ndarray:
        """``(..., 2)`` sample mm -> raw camera px."""
        ideal = apply_homography(self.homography, xy_mm)
        return self.lens.distort(ideal) if self.distorted else ideal

    def to_mm(self, uv_px: np.ndarray) -> np.ndarray:
        """``(..., 2)`` raw camera px -> sample mm."""
        ideal = self.lens.undistort(uv_px) if self.distorted else np.asarray(uv_px, dtype=float)
        return apply_homography(self._inverse, ideal)

    def undistort(self, uv_px: np.ndarray) -> np.ndarray:
        """``(..., 2)`` raw -> ideal camera px (identity without distortion)."""
        return self.lens.undistort(uv_px) if self.distorted else np.asarray(uv_px, dtype=float)


def as_camera_view(camera: "CameraView | np.ndarray") -> CameraView:
    """A :class:`CameraView` from a view or a plain ``(3, 3)`` mm -> camera px matrix."""
    return camera if isinstance(camera, CameraView) else CameraView(np.asarray(camera, dtype=float))


def nominal_lens(size_px: tuple[int, int]) -> CameraLens:
    """No distortion, principal point at the image centre, focal length = the longer side."""
    w, h = size_px
    f = float(max(w, h))
    return CameraLens(np.array([[f, 0.0, (w - 1) / 2], [0.0, f, (h - 1) / 2], [0.0, 0.0, 1.0]]),
                      np.zeros(5))


def fit_lens(views: list[tuple[np.ndarray, np.ndarray]], size_px: tuple[int, int], *,
             model: str, poses: int) -> tuple[CameraLens, dict]:
    """Camera matrix and distortion from photos of a printed target (``cv2.calibrateCamera``).

    Parameters
    ----------
    views : list of (board (N, 2) mm, raw (N, 2) camera px)
        Corners of the target in its own metric frame and where the photo shows them.
    size_px : (int, int)
        Image width and height.
    model : {"radial", "full"}
        ``full`` fits fx, fy, cx, cy, k1, k2, p1, p2 (needs ``poses >= 3``); ``radial``
        fits k1, k2 with the principal point at the image centre and fx = fy, and the
        focal length only when two or more poses constrain it.
    poses : int
        Distinct poses among the views (repeated shots of one pose count once).

    Returns
    -------
    (CameraLens, dict)
        The dict says what was fitted and fixed, OpenCV's RMS (px) and the fitted
        parameters' standard deviations.
    """
    if model not in ("radial", "full"):
        raise GeometryError(f"lens model {model!r} must be 'radial' or 'full' for a calibration")
    if model == "full" and poses < FULL_MODEL_POSES:
        raise GeometryError(f"the full lens model needs at least {FULL_MODEL_POSES} distinct poses of "
                            f"the printed target, got {poses}; add --lens-target photos or use "
                            "--lens radial")
    obj = [np.column_stack([b, np.zeros(len(b))]).astype(np.float32).reshape(-1, 1, 3) for b, _ in views]
    img = [(np.asarray(r, float) - 0.5).astype(np.float32).reshape(-1, 1, 2) for _, r in views]
    start = nominal_lens(size_px).camera_matrix.copy()
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    if model == "full":
        flags, fixed = cv2.CALIB_FIX_K3, {"k3": 0.0}
        fitted = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"]
    else:
        flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_PRINCIPAL_POINT |
                 cv2.CALIB_FIX_ASPECT_RATIO | cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3)
        fixed = {"cx": float(start[0, 2]), "cy": float(start[1, 2]), "fy/fx": 1.0, "p1": 0.0,
                 "p2": 0.0, "k3": 0.0}
        fitted = ["f", "k1", "k2"]
        if poses < 2:
            flags |= cv2.CALIB_FIX_FOCAL_LENGTH
    note = None

    def run(flags):
        try:
            return cv2.calibrateCameraExtended(obj, img, tuple(size_px), start.copy(), np.zeros(5),
                                               flags=flags, criteria=criteria)
        except cv2.error as exc:
            raise GeometryError(f"the lens calibration failed (cv2.calibrateCamera: "
                                f"{str(exc).strip().splitlines()[-1]})") from None

    rms, k, d, _, _, std, _, _ = run(flags)
    std = std.ravel()
    if model == "radial" and not flags & cv2.CALIB_FIX_FOCAL_LENGTH:
        if not (std[0] < 0.05 * k[0, 0] and 0.2 < k[0, 0] / start[0, 0] < 20):
            note = (f"focal length not determined by the poses ({k[0, 0]:.0f} +- {std[0]:.0f} px): "
                    "fixed at the nominal value")
            flags |= cv2.CALIB_FIX_FOCAL_LENGTH
            rms, k, d, _, _, std, _, _ = run(flags)
            std = std.ravel()
    if flags & cv2.CALIB_FIX_FOCAL_LENGTH:
        fitted = ["k1", "k2"]
        fixed = {"f": float(start[0, 0]), **fixed}
        note = note or ("one target pose: focal length fixed at the nominal value (the longer image "
                        "side); it scales the coefficients, not the undistortion")
    if not np.all(np.isfinite(k)) or not np.all(np.isfinite(d)):
        raise GeometryError("the lens calibration did not converge (non-finite parameters)")
    names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]
    stds = {n: float(s) for n, s in zip(names, std) if n in fitted or (n == "fx" and "f" in fitted)}
    lens = CameraLens(k, d.ravel()[:5])
    info = {"method": "cv2.calibrateCamera", "model": model, "poses": int(poses), "views": len(views),
            "fitted": fitted, "fixed": fixed, "rms_px": float(rms), "std": stds}
    if note:
        info["note"] = note
    return lens, info


def pose_spread_px(corners_a: np.ndarray, corners_b: np.ndarray) -> float:
    """RMS distance between two detections of the same corners, camera px (same pose: ~noise)."""
    return float(math.sqrt(np.mean(np.sum((np.asarray(corners_a) - np.asarray(corners_b)) ** 2, axis=1))))
