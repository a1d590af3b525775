"""Geometric calibration: where each projector pixel lands on the sample, from a camera.

How the planes are related (docs/registration.md has the method and the workflow)::

      raw camera px <-lens- ideal camera px <--- H_cam ---  sample mm  --- H --->  projector px
         ^                      ^                              ^                       |
         |  photos              |  printed target (known       |  the sheet lies here  | frames
         |                      |  squares, lying in the       |  (design mm, y up)    v
         |                      |  sample plane)               |                 checkerboard
         +------- photos of the projected board: G = H_cam H^-1 (projector px -> ideal px) ---+

1. Photos of a *printed* checkerboard of known square size lying where the sheet will
   lie (``--target``, repeat shots of the same pose are averaged; its corner grid's
   centre is the sample origin, x along its corner rows away from the black corner
   square, y up) give ``H_cam``; or a known camera scale (``--camera-mm-per-px``:
   origin at the image centre) fixes it.
2. The same printed target in other poses (``--lens-target``) and all of the above give
   the lens (:func:`maskgen.projector.camera.fit_lens`, OpenCV's ``calibrateCamera``).
3. The projector shows checkerboard frames (:func:`~maskgen.projector.checkerboard.
   board_frame`), anywhere on the field; the camera, not moved, photographs each.
   Camera and sample stay put, so one ``G`` explains every board photo.
4. :func:`maskgen.projector.register.register` runs it all:
   :func:`maskgen.projector.bundle.fit_joint` fits the lens distortion, ``H_cam``, ``G``
   (and one homography per lens pose) to every detected corner at once; the
   registration is ``H = G^-1 H_cam``.  User point pairs (sample mm <-> projector px,
   a CSV) can add to or replace the photos; RANSAC flags outliers among all pairs.
5. The fit's covariance, carried to the projector field's corners and centre, is the
   stated uncertainty (projector px and um on the sample).

The camera model is kept in the calibration so flat-field photos (same camera pose)
can be mapped into projector pixels and previews drawn on the photo.
"""
from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field

import numpy as np

from maskgen.errors import FileFormatError, GeometryError
from maskgen.projector.camera import CameraLens, CameraView, as_camera_view
from maskgen.projector.checkerboard import Checkerboard, detect_corners, orient_corners
from maskgen.projector.geometry import (Homography, HomographyFit, apply_homography, fit_exact,
                                        fit_homography)

SCHEMA = "maskgen-projector-geometry"
SCHEMA_VERSION = 2  # 2 adds camera.lens, camera.photos and uncertainty; 1 still loads
CSV_COLUMNS = ("x_mm", "y_mm", "X_px", "Y_px")


def target_corners(photo: np.ndarray, board: Checkerboard, source: str = "target photo"
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Corners of a printed target lying in the sample plane: ``(mm (N, 2), camera px (N, 2))``.

    ``board`` is the printed board (``square`` in mm); its inner-corner grid centre is
    the sample origin, x along its corner rows away from the black corner square, y up.
    """
    corners = detect_corners(photo, board.nx, board.ny, source)
    ordered, _ = orient_corners(corners, board, photo, source=source)
    cx, cy = 0.5 * (board.nx + 1) * board.square, 0.5 * (board.ny + 1) * board.square
    mm = board.corners() - [cx, cy]
    mm[:, 1] *= -1
    return mm, ordered


def target_camera_homography(photo: np.ndarray, nx: int, ny: int, square_mm: float, *,
                             source: str = "target photo") -> tuple[np.ndarray, dict]:
    """Sample mm -> camera px from one photo of a printed target, no lens model.

    Returns
    -------
    matrix : (3, 3) float64
    info : dict
        ``method``, the board, and the corner residual ``rms_px`` (camera px).
    """
    board = Checkerboard(nx, ny, float(square_mm))
    mm, ordered = target_corners(photo, board, source)
    matrix = fit_exact(mm, ordered)
    matrix /= matrix[2, 2]
    res = np.linalg.norm(apply_homography(matrix, mm) - ordered, axis=1)
    return matrix, {"method": "printed target", "source": source, "board_mm": board.describe(),
                    "rms_px": float(np.sqrt(np.mean(res**2))), "max_px": float(res.max())}


def scale_camera_homography(mm_per_px: float, width_px: int, height_px: int) -> tuple[np.ndarray, dict]:
    """Sample mm -> camera px for a camera looking straight down at a known scale.

    Origin at the image centre, x right, y up: ``u = W/2 + x/s``, ``v = H/2 - y/s``.
    """
    if not (np.isfinite(mm_per_px) and mm_per_px > 0):
        raise GeometryError(f"camera_mm_per_px={mm_per_px!r} must be a number > 0 mm")
    k = 1.0 / mm_per_px
    matrix = np.array([[k, 0.0, width_px / 2], [0.0, -k, height_px / 2], [0.0, 0.0, 1.0]])
    return matrix, {"method": "camera scale", "mm_per_px": float(mm_per_px)}


def board_point_pairs(photo: np.ndarray, board: Checkerboard, mm_to_camera: "np.ndarray | CameraView", *,
                      mirrored: bool = False, source: str = "photo") -> tuple[np.ndarray, np.ndarray]:
    """Point pairs ``(mm (N, 2), plane px (N, 2))`` from a photo of the projected board.

    ``mm_to_camera`` is a :class:`CameraView` (lens-aware) or a plain 3 x 3 matrix.
    """
    corners = detect_corners(photo, board.nx, board.ny, source)
    ordered, _ = orient_corners(corners, board, photo, mirrored=mirrored, source=source)
    return as_camera_view(mm_to_camera).to_mm(ordered), board.corners()


def parse_point_pairs(text: str, source: str = "points.csv") -> tuple[np.ndarray, np.ndarray]:
    """Point pairs from CSV text with a header ``x_mm,y_mm,X_px,Y_px``.

    ``x_mm, y_mm``: sample plane, mm (y up).  ``X_px, Y_px``: projector plane, px
    (orthogonal devices: column and row, pixel ``(r, c)`` covering ``[c, c+1) x [r,
    r+1)``; diamond devices: column pitches, mirror ``(r, c)`` centred at
    ``(c + 1/2 + (r mod 2)/2, r/2 + 1/2)``).  Lines starting with ``#`` are skipped.

    Raises
    ------
    FileFormatError
        For a missing column or a value that is not a number (naming the line).
    """
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise FileFormatError(f"{source}: no point pairs (expected a header {','.join(CSV_COLUMNS)})")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    header = [h.strip() for h in next(reader)]
    lower = [h.lower() for h in header]
    missing = [c for c in CSV_COLUMNS if c.lower() not in lower]
    if missing:
        raise FileFormatError(f"{source}: missing column(s) {', '.join(missing)}; the header must "
                              f"name {','.join(CSV_COLUMNS)}")
    idx = [lower.index(c.lower()) for c in CSV_COLUMNS]
    rows = []
    for n, row in enumerate(reader, 2):
        try:
            rows.append([float(row[i]) for i in idx])
        except (ValueError, IndexError):
            raise FileFormatError(f"{source}: data line {n}: {','.join(row)!r} is not four "
                                  "numbers") from None
    arr = np.array(rows, dtype=float).reshape(-1, 4)
    return arr[:, :2], arr[:, 2:]


@dataclass(frozen=True, eq=False)
class GeometryCalibration:
    """A fitted sample-plane <-> projector registration, as stored in the calibration JSON.

    Attributes
    ----------
    homography : Homography
        Sample mm -> projector plane px.
    device : dict
        Name, native size and pixel layout the fit was made for.
    fit : dict
        :meth:`HomographyFit.describe` (reprojection errors in px and um).
    points : dict
        ``mm``, ``px`` (lists of pairs), ``inlier`` and ``source`` per point.
    camera : CameraView or None
        Sample mm -> camera px with the lens, when a camera was used
        (``numpy.asarray(camera)`` is the homography to ideal camera px).
    camera_size_px : (int, int) or None
        Camera image width and height, px.
    camera_model : dict or None
        How ``camera`` was found (printed target or scale), the lens fit and residuals.
    photo : str or None
        The first photo of the projected board (for previews), relative to the JSON.
    photos : tuple of str
        Every photo of the projected board, likewise.
    uncertainty : dict or None
        Predicted error of ``homography`` at the field's corners and centre
        (:func:`frame_uncertainty`).
    """

    homography: Homography
    device: dict
    fit: dict
    points: dict
    camera: CameraView | None = None
    camera_size_px: tuple[int, int] | None = None
    camera_model: dict | None = None
    photo: str | None = None
    photos: tuple = ()
    uncertainty: dict | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.camera is not None:
            object.__setattr__(self, "camera", as_camera_view(self.camera))

    def to_json_dict(self) -> dict:
        from maskgen import __version__

        cam = self.camera
        return {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "maskgen_version": __version__,
                "frames": {"sample": "mm, x right, y up",
                           "projector": "projector plane px: X right, Y down, one unit = one "
                                        "column pitch (maskgen.projector.pixels)",
                           "camera": "px, pixel (r, c) covers [c, c+1) x [r, r+1); "
                                     "homography_mm_to_camera ends in ideal (undistorted) px, "
                                     "camera.lens maps them to the photo's raw px"},
                "device": self.device, "homography_mm_to_px": self.homography.as_list(),
                "homography_px_to_mm": [[float(v) for v in r] for r in self.homography.inverse_matrix],
                "reprojection": self.fit, "uncertainty": self.uncertainty, "points": self.points,
                "camera": None if cam is None else {
                    "homography_mm_to_camera": [[float(v) for v in r] for r in cam.homography],
                    "size_px": list(self.camera_size_px) if self.camera_size_px else None,
                    "model": self.camera_model,
                    "lens": None if cam.lens is None else
                    {"model": ((self.camera_model or {}).get("lens") or {}).get("model", "given"),
                     **cam.lens.describe()},
                    "photo": self.photo, "photos": list(self.photos)},
                **self.extra}

    def dumps(self) -> bytes:
        return (json.dumps(self.to_json_dict(), indent=1, allow_nan=False) + "\n").encode()


def loads_geometry(raw: bytes, source: str) -> GeometryCalibration:
    """Read a calibration JSON written by :meth:`GeometryCalibration.dumps` (schema 1 or 2).

    Raises
    ------
    FileFormatError
        If it is not JSON or not a maskgen projector geometry file.
    """
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{source}: not valid JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise FileFormatError(f"{source}: not a projector geometry calibration (schema "
                              f"{SCHEMA!r}; write one with 'maskgen projector calibrate')")
    if data.get("schema_version", 1) not in (1, 2):
        raise FileFormatError(f"{source}: schema_version={data.get('schema_version')!r}; this "
                              "maskgen reads 1 and 2")
    try:
        homography = Homography(np.array(data["homography_mm_to_px"], dtype=float))
        cam = data.get("camera")
        camera = size = model = photo = None
        photos: tuple = ()
        if cam is not None:
            size = None if cam.get("size_px") is None else tuple(int(v) for v in cam["size_px"])
            lens = cam.get("lens")
            lens = CameraLens.from_dict(lens) if lens and lens.get("camera_matrix") else None
            camera = CameraView(np.array(cam["homography_mm_to_camera"], dtype=float), lens, size)
            model, photo = cam.get("model"), cam.get("photo")
            photos = tuple(cam.get("photos") or ([photo] if photo else []))
        return GeometryCalibration(homography, data["device"], data["reprojection"], data["points"],
                                   camera, size, model, photo, photos, data.get("uncertainty"))
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise FileFormatError(f"{source}: malformed projector geometry calibration ({exc})") from None


def calibrate_geometry(device: dict, pairs: list[tuple[str, np.ndarray, np.ndarray]], *,
                       ransac_px: float = 2.0, camera: "np.ndarray | CameraView | None" = None,
                       camera_size_px: tuple[int, int] | None = None,
                       camera_model: dict | None = None, photo: str | None = None
                       ) -> tuple[GeometryCalibration, HomographyFit]:
    """Fit the registration to point pairs from any sources (RANSAC, no uncertainty).

    Parameters
    ----------
    device : dict
        Identification of the device (name, width_px, height_px, pixel_layout).
    pairs : list of (source, mm (N, 2), px (N, 2))
        Point pairs with the name of where they came from.
    ransac_px : float
        RANSAC inlier threshold, projector px.

    Returns
    -------
    (GeometryCalibration, HomographyFit)
    """
    mm, px, sources = stack_pairs(pairs)
    fit = fit_homography(mm, px, ransac_px=ransac_px,
                         what=" + ".join(dict.fromkeys(name for name, _, _ in pairs)))
    points = {"mm": mm.tolist(), "px": px.tolist(), "inlier": fit.inliers.tolist(),
              "source": sources, "residual_px": fit.residual_px.tolist()}
    return GeometryCalibration(fit.homography, device, fit.describe(), points, camera,
                               camera_size_px, camera_model, photo, (photo,) if photo else ()), fit


def stack_pairs(pairs) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """``(mm (N, 2), px (N, 2), source per point)`` from ``(source, mm, px)`` triples."""
    if not pairs:
        raise GeometryError("no point pairs: give a photo of the projected checkerboard "
                            "and/or a CSV of point pairs")
    mm = np.concatenate([np.asarray(p[1], float).reshape(-1, 2) for p in pairs])
    px = np.concatenate([np.asarray(p[2], float).reshape(-1, 2) for p in pairs])
    sources = [name for name, m, _ in pairs for _ in range(len(np.asarray(m).reshape(-1, 2)))]
    return mm, px, sources
