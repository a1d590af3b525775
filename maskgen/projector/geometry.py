"""Homographies between the sample plane (mm) and the projector plane (px), and their fit.

The sample plane is where the sheet lies: millimetres, x right, y up, as the design's
layout coordinates.  The projector plane is :mod:`maskgen.projector.pixels`' uniform
plane (X right, Y down, one unit = one column pitch).  A homography ``H`` maps
homogeneous sample points to plane points::

    [X w, Y w, w]^T = H [x, y, 1]^T

Straight lines stay straight, so a polygon in mm maps to a polygon in px by mapping
its vertices -- which is what lets frames be rasterised exactly.  The fit
(:func:`fit_homography`) is OpenCV's ``findHomography`` with RANSAC, refined on the
inliers, after refusing point sets that cannot determine one (fewer than 4 points,
repeated points, all points on one line).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from maskgen.errors import GeometryError

#: Points whose spread across their main line is below this fraction of their extent
#: are collinear: the homography across the line is then undetermined.
COLLINEAR_RATIO = 1e-3
#: A homography whose condition number exceeds this maps mm to px at no real rig's scale
#: (and its inverse loses every digit): refused.
MAX_CONDITION = 1e12


def apply_homography(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map ``(..., 2)`` points through a ``(3, 3)`` homography (float64)."""
    p = np.asarray(points, dtype=float)
    m = np.asarray(matrix, dtype=float)
    x, y = p[..., 0], p[..., 1]
    w = m[2, 0] * x + m[2, 1] * y + m[2, 2]
    return np.stack([(m[0, 0] * x + m[0, 1] * y + m[0, 2]) / w,
                     (m[1, 0] * x + m[1, 1] * y + m[1, 2]) / w], axis=-1)


@dataclass(frozen=True, eq=False)
class Homography:
    """Sample-plane mm -> projector-plane px, and back.

    Parameters
    ----------
    matrix : (3, 3) float64
        Normalised so ``matrix[2, 2] == 1``; must be invertible and finite.
    """

    matrix: np.ndarray

    def __post_init__(self) -> None:
        m = np.array(self.matrix, dtype=float)
        if m.shape != (3, 3) or not np.all(np.isfinite(m)):
            raise GeometryError("a homography must be a finite 3 x 3 matrix")
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            det = abs(np.linalg.det(m / m[2, 2])) if abs(m[2, 2]) >= 1e-300 else 0.0
            cond = np.linalg.cond(m / m[2, 2]) if math.isfinite(det) and det >= 1e-15 else math.inf
        if det < 1e-15:
            raise GeometryError("the homography is singular (the points are degenerate)")
        if not cond <= MAX_CONDITION:
            raise GeometryError(f"the homography is ill-conditioned (condition number {cond:.3g} > "
                                f"{MAX_CONDITION:g}): its scale or offset is far outside any rig")
        m = m / m[2, 2]
        m.setflags(write=False)
        inv = np.linalg.inv(m)
        inv.setflags(write=False)
        object.__setattr__(self, "matrix", m)
        object.__setattr__(self, "_inverse", inv / inv[2, 2])

    @property
    def inverse_matrix(self) -> np.ndarray:
        """``(3, 3)``: projector-plane px -> sample mm."""
        return self._inverse

    def to_px(self, xy_mm: np.ndarray) -> np.ndarray:
        """``(..., 2)`` sample mm -> plane px."""
        return apply_homography(self.matrix, xy_mm)

    def to_mm(self, xy_px: np.ndarray) -> np.ndarray:
        """``(..., 2)`` plane px -> sample mm."""
        return apply_homography(self._inverse, xy_px)

    def denominator(self, xy_mm: np.ndarray) -> np.ndarray:
        """``w`` of each sample point; a region maps without wrapping iff ``w > 0`` on it."""
        p = np.asarray(xy_mm, dtype=float)
        m = self.matrix
        return m[2, 0] * p[..., 0] + m[2, 1] * p[..., 1] + m[2, 2]

    def mm_per_px(self, xy_px: np.ndarray) -> np.ndarray:
        """Local scale ``sqrt(|det J|)`` of plane px -> mm at plane points, mm per px."""
        return np.sqrt(self.mm2_per_px2(xy_px))

    def mm2_per_px2(self, xy_px: np.ndarray) -> np.ndarray:
        """Area of a unit plane square at each point, mm^2 (``|det|`` of the Jacobian)."""
        m = self._inverse
        p = np.asarray(xy_px, dtype=float)
        w = m[2, 0] * p[..., 0] + m[2, 1] * p[..., 1] + m[2, 2]
        # det of d(x,y)/d(X,Y) for a homography is det(M) / w**3
        return np.abs(np.linalg.det(m) / w**3)

    def as_list(self) -> list[list[float]]:
        return [[float(v) for v in row] for row in self.matrix]


@dataclass(frozen=True, eq=False)
class HomographyFit:
    """Result of :func:`fit_homography` (scipy ``OptimizeResult``-like).

    Attributes
    ----------
    homography : Homography
    inliers : (N,) bool
        RANSAC inliers.
    residual_px : (N,) float64
        ``|H(mm) - px|`` per point, projector-plane px.
    residual_um : (N,) float64
        ``|H^-1(px) - mm|`` per point, sample-plane um.
    rms_px, max_px, rms_um, max_um : float
        Over the inliers.
    success : bool
        Enough inliers and an RMS error within the RANSAC threshold.
    status : int
        0 success, 1 too few inliers, 2 RMS above the threshold.
    message : str
    """

    homography: Homography
    inliers: np.ndarray
    residual_px: np.ndarray
    residual_um: np.ndarray
    rms_px: float
    max_px: float
    rms_um: float
    max_um: float
    ransac_px: float
    success: bool
    status: int
    message: str

    @property
    def n_points(self) -> int:
        return int(self.inliers.size)

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())

    def describe(self) -> dict:
        return {"points": self.n_points, "inliers": self.n_inliers, "rms_px": self.rms_px,
                "max_px": self.max_px, "rms_um": self.rms_um, "max_um": self.max_um,
                "ransac_threshold_px": self.ransac_px, "success": self.success,
                "status": self.status, "message": self.message}


def check_points(mm: np.ndarray, px: np.ndarray, what: str = "point pairs") -> tuple[np.ndarray, np.ndarray]:
    """Validate point pairs ``(N, 2)`` mm and ``(N, 2)`` px for a homography fit.

    Raises
    ------
    GeometryError
        Fewer than 4 pairs, non-finite values, repeated points, or points (on either
        side) all on one line.
    """
    mm = np.asarray(mm, dtype=float)
    px = np.asarray(px, dtype=float)
    if mm.ndim != 2 or mm.shape[1:] != (2,) or px.shape != mm.shape:
        raise GeometryError(f"{what}: need matching (N, 2) arrays of mm and px points, got "
                            f"{mm.shape} and {px.shape}")
    if not (np.all(np.isfinite(mm)) and np.all(np.isfinite(px))):
        raise GeometryError(f"{what}: coordinates must be finite numbers")
    n = len(mm)
    if n < 4:
        raise GeometryError(f"{what}: {n} pair(s) given; a homography needs at least 4 "
                            "points, no three on a line")
    for side, pts, unit in (("sample", mm, "mm"), ("projector", px, "px")):
        uniq = np.unique(pts, axis=0)
        if len(uniq) < n:
            raise GeometryError(f"{what}: {n - len(uniq)} repeated {side} point(s); each pair "
                                "must name a distinct point")
        centred = pts - pts.mean(axis=0)
        s = np.linalg.svd(centred, compute_uv=False)
        if s[0] == 0 or s[1] < COLLINEAR_RATIO * s[0]:
            raise GeometryError(f"{what}: the {side} points are collinear (spread across their "
                                f"line {s[1] / math.sqrt(n):.3g} {unit} vs "
                                f"{s[0] / math.sqrt(n):.3g} {unit} along it); spread them over "
                                "the field")
        if n == 4:
            for i in range(4):
                tri = np.delete(pts, i, axis=0)
                d1, d2 = tri[1] - tri[0], tri[2] - tri[0]
                area = abs(d1[0] * d2[1] - d1[1] * d2[0]) / 2
                if area < COLLINEAR_RATIO * s[0] ** 2 / n:
                    raise GeometryError(f"{what}: three of the four {side} points are on one "
                                        "line; a homography needs four points in general position")
    return mm, px


def fit_homography(mm: np.ndarray, px: np.ndarray, *, ransac_px: float = 2.0,
                   what: str = "point pairs") -> HomographyFit:
    """Fit sample mm -> projector px with RANSAC, refined on the inliers.

    Parameters
    ----------
    mm : (N, 2) float64
        Sample-plane points, mm.
    px : (N, 2) float64
        The same points in the projector plane, px.
    ransac_px : float
        RANSAC inlier threshold, px (> 0).
    what : str
        Name of the data in error messages.

    Returns
    -------
    HomographyFit
        ``success`` is False (not an exception) when the data fit badly.

    Raises
    ------
    GeometryError
        For degenerate points (see :func:`check_points`) or no homography found.
    """
    if not (math.isfinite(ransac_px) and ransac_px > 0):
        raise GeometryError(f"ransac_px={ransac_px!r} must be a number > 0 px")
    mm, px = check_points(mm, px, what)
    method = cv2.RANSAC if len(mm) > 4 else 0
    matrix, mask = cv2.findHomography(mm.astype(np.float64), px.astype(np.float64), method,
                                      ransac_px, maxIters=4000, confidence=0.999)
    if matrix is None:
        raise GeometryError(f"{what}: no homography fits these points (degenerate configuration)")
    inliers = mask.ravel().astype(bool) if mask is not None else np.ones(len(mm), bool)
    return summarise_fit(Homography(matrix), mm, px, inliers, ransac_px)


def summarise_fit(homography: Homography, mm: np.ndarray, px: np.ndarray, inliers: np.ndarray,
                  ransac_px: float) -> HomographyFit:
    """Residuals, RMS and status of ``homography`` on point pairs with given ``inliers (N,) bool``."""
    mm = np.asarray(mm, dtype=float)
    px = np.asarray(px, dtype=float)
    inliers = np.asarray(inliers, dtype=bool)
    res_px = np.linalg.norm(homography.to_px(mm) - px, axis=1)
    res_um = 1000.0 * np.linalg.norm(homography.to_mm(px) - mm, axis=1)
    sel = inliers if inliers.any() else np.ones_like(inliers)
    rms_px = float(np.sqrt(np.mean(res_px[sel] ** 2)))
    rms_um = float(np.sqrt(np.mean(res_um[sel] ** 2)))
    n_in = int(inliers.sum())
    if n_in < 4 or n_in < 0.5 * len(mm):
        status, message = 1, (f"only {n_in} of {len(mm)} points agree within {ransac_px:g} px; "
                              "check the point pairs")
    elif rms_px > ransac_px:
        status, message = 2, f"RMS reprojection error {rms_px:.3g} px exceeds {ransac_px:g} px"
    else:
        status, message = 0, f"{n_in} of {len(mm)} points fit, RMS {rms_px:.3g} px"
    return HomographyFit(homography, inliers, res_px, res_um, rms_px, float(res_px[sel].max()),
                         rms_um, float(res_um[sel].max()), float(ransac_px), status == 0, status,
                         message)


def fit_exact(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares ``(3, 3)`` homography src -> dst over all points (no RANSAC)."""
    matrix, _ = cv2.findHomography(np.asarray(src, np.float64), np.asarray(dst, np.float64), 0)
    if matrix is None:
        raise GeometryError("no homography fits the detected corners (degenerate view)")
    return matrix
