"""Checkerboards: the frame to project, and finding a board (and its orientation) in a photo.

A board has ``nx x ny`` inner corners and ``(nx + 1) x (ny + 1)`` squares; square
``(row q, col p)`` is black iff ``p + q`` is even, so the top-left square is black.
With ``nx + ny`` odd (one even, one odd: 9 x 6 by default) the two ends of the board
differ in colour, which fixes its orientation up to a mirror image; the mirror image
is fixed by the expected handedness of the view (``mirrored``).

Coordinates of a board's own frame: x right along a corner row, y down, origin at the
outer top-left corner; inner corner ``(a, b)`` (row a, column b) sits at
``((b + 1) s, (a + 1) s)``.  Camera pixels follow the raster convention of
:mod:`maskgen.render._raster` (pixel ``(r, c)`` covers ``[c, c+1) x [r, r+1)``):
OpenCV's corner positions (pixel centres at integers) are shifted by +1/2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from maskgen.errors import GeometryError
from maskgen.projector.geometry import apply_homography, fit_exact
from maskgen.projector.pixels import ProjectorGrid


class PatternNotFoundError(GeometryError):
    """No checkerboard of the expected size was found in a photo."""


@dataclass(frozen=True)
class Checkerboard:
    """A board of ``nx x ny`` inner corners, squares of side ``square``, top-left at (x0, y0).

    Units are those of the frame it lives in (projector-plane px, or mm for a printed
    target).
    """

    nx: int = 9
    ny: int = 6
    square: float = 1.0
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        for name in ("nx", "ny"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 3 <= v <= 100:
                raise GeometryError(f"corners: {name}={v!r} must be an integer in [3, 100]")
        if (self.nx + self.ny) % 2 == 0:
            raise GeometryError(f"corners {self.nx}x{self.ny}: use one even and one odd count "
                                "(e.g. 9x6) so the board's orientation can be told")
        if not (math.isfinite(self.square) and self.square > 0):
            raise GeometryError(f"square={self.square!r} must be > 0")

    @property
    def size(self) -> tuple[float, float]:
        return (self.nx + 1) * self.square, (self.ny + 1) * self.square

    def corners(self) -> np.ndarray:
        """Inner corners ``(ny * nx, 2) float64``, row by row (OpenCV's order)."""
        a, b = np.mgrid[0:self.ny, 0:self.nx]
        return np.column_stack([self.x0 + (b.ravel() + 1) * self.square,
                                self.y0 + (a.ravel() + 1) * self.square])

    def squares(self) -> tuple[np.ndarray, np.ndarray]:
        """Square centres ``(S, 2)`` and whether each is black ``(S,) bool``."""
        q, p = np.mgrid[0:self.ny + 1, 0:self.nx + 1]
        centres = np.column_stack([self.x0 + (p.ravel() + 0.5) * self.square,
                                   self.y0 + (q.ravel() + 0.5) * self.square])
        return centres, ((p + q).ravel() % 2 == 0)

    def is_black(self, xy: np.ndarray) -> np.ndarray:
        """Whether frame points ``(..., 2)`` fall on black squares (outside: False, white)."""
        xy = np.asarray(xy, dtype=float)
        p = np.floor((xy[..., 0] - self.x0) / self.square)
        q = np.floor((xy[..., 1] - self.y0) / self.square)
        inside = (p >= 0) & (p <= self.nx) & (q >= 0) & (q <= self.ny)
        return inside & ((p + q) % 2 == 0)

    def describe(self) -> dict:
        return {"nx": self.nx, "ny": self.ny, "square": self.square, "x0": self.x0, "y0": self.y0}


#: Where :func:`projector_board` can place a board in the field.
POSITIONS = ("centre", "top-left", "top-right", "bottom-left", "bottom-right")
#: At a corner position the default board (with its margin) spans this fraction of the
#: field each way, so boards in the four corners overlap in the middle.
CORNER_BOARD_FRACTION = 2.0 / 3.0


def projector_board(grid: ProjectorGrid, nx: int = 9, ny: int = 6,
                    square_px: float | None = None, *, position: str = "centre",
                    offset_px: tuple[int, int] = (0, 0)) -> Checkerboard:
    """A board in the projector field, in plane px, with at least one square of lit margin.

    Parameters
    ----------
    grid : ProjectorGrid
    nx, ny : int
        Inner corners per row and rows.
    square_px : float or None
        Square side, column pitches.  Default: the largest whole number that leaves one
        square of margin on every side (centred), or that makes the board and its
        margin span :data:`CORNER_BOARD_FRACTION` of the field (corner positions).
    position : str
        One of :data:`POSITIONS`: centred, or against a corner of the field with one
        square of margin.  Several photos of boards in the corners cover the field, so
        the registration interpolates where one centred board extrapolates.
    offset_px : (int, int)
        A further shift, whole plane px (X right, Y down).

    Raises
    ------
    GeometryError
        Unknown position, or a board (with its margin) that leaves the field.
    """
    if position not in POSITIONS:
        raise GeometryError(f"position={position!r} must be one of {', '.join(POSITIONS)}")
    dx, dy = offset_px
    if any(isinstance(v, bool) or not float(v).is_integer() for v in (dx, dy)):
        raise GeometryError(f"offset {dx},{dy} must be whole projector px (the squares' edges stay "
                            "between mirror centres)")
    Checkerboard(nx, ny)  # the corner counts first: their message names them
    fx0, fy0, fx1, fy1 = grid.field_box
    w, h = fx1 - fx0, fy1 - fy0
    if square_px is None:
        share = 1.0 if position == "centre" else CORNER_BOARD_FRACTION
        square_px = float(math.floor(min(share * w / (nx + 3), share * h / (ny + 3))))
    if not (math.isfinite(square_px) and square_px >= 4):
        raise GeometryError(f"square={square_px!r} px must be a number >= 4 px (a {nx}x{ny} board "
                            f"needs a field of at least {4 * (nx + 3)} x {4 * (ny + 3)} px)")
    board = Checkerboard(nx, ny, float(square_px))
    bw, bh = board.size
    s = float(square_px)
    if bw + 2 * s > w + 1e-9 or bh + 2 * s > h + 1e-9:
        raise GeometryError(f"a {nx}x{ny} board of {s:g} px squares (plus one square of margin) "
                            f"does not fit the {w:g} x {h:g} px field; the square must be at most "
                            f"{math.floor(min(w / (nx + 3), h / (ny + 3)))} px")
    # Edges must fall between mirror centres: diamond rows alternate centres on whole
    # and half columns (and rows sit on whole and half Y), so a quarter offset puts every
    # edge where the mirrors' mean boundary is -- no bias in the detected corners.
    quarter = 0.25 if grid.diamond else 0.0
    if position == "centre":
        x0 = math.floor(fx0 + (w - bw) / 2) + quarter
        y0 = math.floor(fy0 + (h - bh) / 2) + quarter
    else:
        vertical, horizontal = position.split("-")
        x0 = (math.ceil(fx0 + s - quarter) if horizontal == "left"
              else math.floor(fx1 - s - bw - quarter)) + quarter
        y0 = (math.ceil(fy0 + s - quarter) if vertical == "top"
              else math.floor(fy1 - s - bh - quarter)) + quarter
    # half a pixel of slack: snapping to the mirror grid may eat into the margin
    lo_x, hi_x = math.ceil(fx0 + s - x0 - 0.5), math.floor(fx1 - s - bw - x0 + 0.5)
    lo_y, hi_y = math.ceil(fy0 + s - y0 - 0.5), math.floor(fy1 - s - bh - y0 + 0.5)
    if not (lo_x <= dx <= hi_x and lo_y <= dy <= hi_y):
        raise GeometryError(f"offset {int(dx)},{int(dy)} px moves the board (and its one-square "
                            f"margin) off the field: at {position} the offset must be in "
                            f"[{lo_x}, {hi_x}] x [{lo_y}, {hi_y}] px")
    return Checkerboard(nx, ny, s, float(x0 + dx), float(y0 + dy))


def board_frame(grid: ProjectorGrid, board: Checkerboard) -> np.ndarray:
    """The native frame to project: ``(H, W) uint8``, 255 lit (white), 0 black squares.

    Each mirror takes the colour at its centre.
    """
    out = np.empty(grid.shape, dtype=np.uint8)
    for r0, r1 in grid.row_bands(256):
        out[r0:r1] = np.where(board.is_black(grid.mirror_centres(r0, r1)), 0, 255)
    return out


def _grey(photo: np.ndarray) -> np.ndarray:
    img = np.asarray(photo)
    if img.ndim == 3:
        img = cv2.cvtColor(img[..., :3].astype(np.uint8), cv2.COLOR_RGB2GRAY)
    if img.dtype != np.uint8:
        lo, hi = float(np.min(img)), float(np.max(img))
        img = np.zeros(img.shape, np.uint8) if hi <= lo else \
            np.clip((img - lo) / (hi - lo) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


def detect_corners(photo: np.ndarray, nx: int, ny: int, source: str = "photo") -> np.ndarray:
    """Inner corners of an ``nx x ny`` board in a photo, ``(ny * nx, 2)`` camera px.

    ``findChessboardCornersSB`` finds the board (the classic detector if it fails);
    ``cornerSubPix`` then refines every corner with a window of a quarter of the
    square side (the sector-based detector alone is off by ~0.4 px, and by several
    px on blurred photos; see bench/frames_tradeoff.py).  A corner that disagrees with
    its neighbours is first moved to where they put it (:func:`_reseed_outliers`).
    Order: OpenCV's (row by row, from whichever end it picked; see
    :func:`orient_corners`).

    Raises
    ------
    PatternNotFoundError
        If neither detector finds the board.
    """
    img = _grey(photo)
    flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE
    found, corners = cv2.findChessboardCornersSB(img, (nx, ny), flags=flags)
    if not found:
        found, corners = cv2.findChessboardCorners(
            img, (nx, ny), flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found or corners is None:
        raise PatternNotFoundError(f"{source}: no {nx}x{ny} checkerboard (inner corners) found in "
                                   f"the {img.shape[1]} x {img.shape[0]} px image; check the corner "
                                   "count, focus and exposure")
    grid = corners.reshape(ny, nx, 2).astype(np.float64)
    side = _median_side(grid)
    half = int(np.clip(round(0.25 * side), 2, 15))
    corners = _reseed_outliers(grid, side).reshape(-1, 1, 2).astype(np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    corners = cv2.cornerSubPix(img, corners, (half, half), (-1, -1), criteria)
    return corners.reshape(-1, 2).astype(np.float64) + 0.5


def _median_side(grid: np.ndarray) -> float:
    """Median distance between neighbouring corners of a ``(ny, nx, 2)`` grid, px."""
    return float(np.median(np.concatenate([
        np.linalg.norm(np.diff(grid, axis=1), axis=-1).ravel(),
        np.linalg.norm(np.diff(grid, axis=0), axis=-1).ravel()])))


def corner_information(photo: np.ndarray, corners: np.ndarray, nx: int, ny: int) -> np.ndarray:
    """Relative precision of each detected corner, ``(N, 2, 2)`` (mean trace 2).

    The structure tensor ``sum grad I grad I^T`` over the refinement window: for a
    gradient-based corner estimate in white noise the covariance is
    ``sigma^2 (sum grad I grad I^T)^-1`` (Foerstner), so a corner with less contrast
    (vignetting, a dim projector edge) or foreshortened edges weighs less.  Only the
    relative values are used; the scale comes from the fit's residuals.
    """
    img = _grey(photo).astype(np.float32)
    half = int(np.clip(round(0.25 * _median_side(np.asarray(corners, float).reshape(ny, nx, 2))), 2, 15))
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3) / 8
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3) / 8
    k = (2 * half + 1, 2 * half + 1)
    sums = [cv2.boxFilter(g, cv2.CV_32F, k, normalize=False) for g in (gx * gx, gx * gy, gy * gy)]
    xy = np.asarray(corners, float).reshape(-1, 2)
    c = np.clip(np.floor(xy[:, 0]).astype(int), 0, img.shape[1] - 1)
    r = np.clip(np.floor(xy[:, 1]).astype(int), 0, img.shape[0] - 1)
    xx, xy_, yy = (m[r, c].astype(np.float64) for m in sums)
    info = np.stack([np.stack([xx, xy_], -1), np.stack([xy_, yy], -1)], -2)
    scale = float(np.mean(xx + yy)) / 2
    if not scale > 0:
        return np.broadcast_to(np.eye(2), (len(xy), 2, 2)).copy()
    return info / scale


#: A detected corner farther than this fraction of the square side from where its
#: neighbours put it is re-seeded there before the sub-pixel refinement.
RESEED_FRACTION = 0.05


def _reseed_outliers(grid: np.ndarray, side: float) -> np.ndarray:
    """Move corners that disagree with their neighbours to the neighbours' prediction.

    The sector-based detector now and then returns one corner ~0.2 square sides off;
    ``cornerSubPix`` cannot recover from there (its window then sees a straight edge).
    A cheap screen (median of the midpoints and linear extrapolations of the neighbours
    along rows and columns) picks suspects; each suspect is predicted by a least-median
    homography of the lattice to its neighbours within two rows and columns (lens
    distortion is smooth at that scale) and moved there if it is still off.
    """
    ny, nx = grid.shape[:2]
    pad = np.full((ny + 4, nx + 4, 2), np.nan)
    pad[2:-2, 2:-2] = grid

    def at(di, dj):
        return pad[2 + di:2 + di + ny, 2 + dj:2 + dj + nx]

    candidates = [0.5 * (at(0, -1) + at(0, 1)), 0.5 * (at(-1, 0) + at(1, 0)),
                  2 * at(0, -1) - at(0, -2), 2 * at(0, 1) - at(0, 2),
                  2 * at(-1, 0) - at(-2, 0), 2 * at(1, 0) - at(2, 0)]
    screen = np.nanmedian(np.stack(candidates), axis=0)
    suspect = np.linalg.norm(screen - grid, axis=-1) > RESEED_FRACTION * side
    out = grid.copy()
    a, b = np.mgrid[0:ny, 0:nx]
    for i, j in np.argwhere(suspect):
        near = (np.abs(a - i) <= 2) & (np.abs(b - j) <= 2)
        near[i, j] = False
        src = np.column_stack([b[near], a[near]]).astype(np.float64)
        m, _ = cv2.findHomography(src, grid[near], cv2.LMEDS)
        if m is None:
            continue
        pred = apply_homography(m, np.array([j, i], dtype=np.float64))
        if np.linalg.norm(pred - grid[i, j]) > RESEED_FRACTION * side:
            out[i, j] = pred
    return out


def _bilinear(img: np.ndarray, xy: np.ndarray) -> np.ndarray:
    mx = (xy[:, 0] - 0.5).astype(np.float32).reshape(1, -1)
    my = (xy[:, 1] - 0.5).astype(np.float32).reshape(1, -1)
    return cv2.remap(img.astype(np.float32), mx, my, cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).ravel()


def orient_corners(corners: np.ndarray, board: Checkerboard, photo: np.ndarray, *,
                   mirrored: bool = False, source: str = "photo") -> tuple[np.ndarray, np.ndarray]:
    """Reorder detected corners to match ``board.corners()``.

    Of the four orderings a detector may return (as is, rotated by 180 degrees, either
    axis reversed), keep the two with the expected handedness (the board frame and
    the camera both have y down; ``mirrored`` expects a mirror image) and pick the one
    whose predicted black squares are darker in the photo.

    Returns
    -------
    corners : (N, 2) float64
        Camera px, in ``board.corners()`` order.
    board_to_camera : (3, 3) float64
        Least-squares homography from the board frame to camera px.

    Raises
    ------
    GeometryError
        If the squares' colours do not tell the orientation apart.
    """
    grid = np.asarray(corners, float).reshape(board.ny, board.nx, 2)
    ideal = board.corners()
    centres, black = board.squares()
    img = _grey(photo).astype(np.float32)
    cx, cy = ideal.mean(axis=0)
    best, best_score = None, -np.inf
    for cand in (grid, grid[::-1, ::-1], grid[::-1, :], grid[:, ::-1]):
        pts = cand.reshape(-1, 2)
        m = fit_exact(ideal, pts)
        probe = apply_homography(m, np.array([[cx, cy], [cx + 1, cy], [cx, cy + 1]]))
        d1, d2 = probe[1] - probe[0], probe[2] - probe[0]
        proper = d1[0] * d2[1] - d1[1] * d2[0] > 0
        if proper == mirrored:
            continue
        values = _bilinear(img, apply_homography(m, centres))
        score = float(values[~black].mean() - values[black].mean())
        if score > best_score:
            best, best_score = (pts, m), score
    spread = float(img.std()) or 1.0
    if best is None or best_score < 0.1 * spread:
        raise GeometryError(f"{source}: the checkerboard's orientation cannot be told from its "
                            "square colours (is the view mirrored? try --mirrored)")
    return best
