"""The registration from photos: corners, lens, joint fit, outliers and uncertainty.

:func:`register` is what ``maskgen projector calibrate`` runs (docs/registration.md):

1. Detect the corners of every photo; the printed target's shots must share one pose.
2. The lens: ``cv2.calibrateCamera`` on the printed-target poses
   (:func:`maskgen.projector.camera.fit_lens`), the model chosen by how many distinct
   poses there are.
3. Repeated shots of one board (or of the target) are averaged corner by corner:
   averaging removes their noise but not a detection bias they share, and fitting the
   averages lets the residuals see that bias.
4. :func:`maskgen.projector.bundle.fit_joint` over all views; RANSAC over every point
   pair (photos mapped to mm + the user's CSV) flags outliers; the joint fit is redone
   without them.
5. :func:`frame_uncertainty`: the covariance carried to the field's corners and centre.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np
from scipy.spatial import cKDTree

from maskgen.errors import GeometryError
from maskgen.projector import bundle
from maskgen.projector.camera import (FULL_MODEL_POSES, MODEL_TERMS, CameraView, fit_lens,
                                      nominal_lens, pose_spread_px)
from maskgen.projector.checkerboard import (Checkerboard, corner_information, detect_corners,
                                            orient_corners)
from maskgen.projector.geometry import Homography, HomographyFit, fit_exact, summarise_fit
from maskgen.projector.registration import (GeometryCalibration, calibrate_geometry,
                                            scale_camera_homography, stack_pairs, target_corners)

#: Lens models the registration can fit (``auto`` picks by the target poses).
LENS_MODELS = ("auto", "none", "radial", "full")
#: Shots of the printed target whose corners differ by more than this RMS (camera px)
#: were not taken in one pose.
SAME_POSE_PX = 1.0
#: A kind of photo whose corners fit the camera model worse than this RMS (camera px)
#: fails the registration.
MAX_CAMERA_RMS_PX = 1.0
FRAME_POINTS = ("top-left", "top-right", "bottom-right", "bottom-left", "centre")


@dataclass(frozen=True, eq=False)
class Photo:
    """A camera image ``(h, w)`` or ``(h, w, 3)`` and the name it is reported by."""

    source: str
    image: np.ndarray

    @property
    def size_px(self) -> tuple[int, int]:
        return int(self.image.shape[1]), int(self.image.shape[0])


@dataclass(frozen=True, eq=False)
class Registration:
    """Result of :func:`register`.

    Attributes
    ----------
    calibration : GeometryCalibration
        What is written to the JSON.
    fit : HomographyFit
        Residuals of the final homography on every point pair (RANSAC inliers flagged).
    joint : bundle.JointFit
        The joint least squares (lens terms, homographies, covariance).
    uncertainty : dict or None
        As :func:`frame_uncertainty`.
    success, status, message : as scipy's; not converging is a result, not an exception.
    """

    calibration: GeometryCalibration
    fit: HomographyFit
    joint: bundle.JointFit
    uncertainty: dict | None
    success: bool
    status: int
    message: str


@dataclass(frozen=True, eq=False)
class _Shot:
    source: str
    key: tuple          # shots with one key show the same points (averaged)
    plane: np.ndarray   # (N, 2) board / sample coordinates
    corners: np.ndarray  # (N, 2) raw camera px
    information: np.ndarray  # (N, 2, 2)


def _shot(photo: Photo, board: Checkerboard, key: tuple, *, orient: bool, mirrored: bool = False,
          sample_mm: bool = False) -> _Shot:
    if sample_mm:
        plane, corners = target_corners(photo.image, board, photo.source)
    else:
        corners = detect_corners(photo.image, board.nx, board.ny, photo.source)
        if orient:
            corners, _ = orient_corners(corners, board, photo.image, mirrored=mirrored,
                                        source=photo.source)
        plane = board.corners()
    return _Shot(photo.source, key, plane, corners,
                 corner_information(photo.image, corners, board.nx, board.ny))


def _averaged(kind: str, group, shots: list[_Shot], keep: list[np.ndarray] | None = None
              ) -> tuple[list[bundle.Observation], dict]:
    """One observation per key: the inlier shots' mean corners, their summed information.

    Returns the observations and the shot-to-shot scatter (camera px per coordinate,
    one shot) where a key has repeats.
    """
    keep = keep or [np.ones(len(s.plane), bool) for s in shots]
    out, scatter, dof = [], 0.0, 0
    for key in dict.fromkeys(s.key for s in shots):
        idx = [i for i, s in enumerate(shots) if s.key == key]
        mask = np.stack([keep[i] for i in idx]).astype(float)          # (S, N)
        count = mask.sum(axis=0)
        ok = count > 0
        if ok.sum() < 4:
            continue
        stack = np.stack([shots[i].corners for i in idx])            # (S, N, 2)
        mean = np.einsum("sn,snk->nk", mask, stack)[ok] / count[ok, None]
        info = np.einsum("sn,snij->nij", mask, np.stack([shots[i].information for i in idx]))[ok]
        if len(idx) > 1:
            dev = (stack[:, ok] - mean) * mask[:, ok, None]
            scatter += float(np.sum(dev**2))
            dof += int(2 * (count[ok] - 1).sum())
        g = group(len(out)) if callable(group) else group
        names = " + ".join(shots[i].source for i in idx)
        out.append(bundle.Observation(kind, names, g, shots[idx[0]].plane[ok], mean, info))
    return out, ({"repeat_scatter_px": float(np.sqrt(scatter / dof))} if dof else {})


def _ransac_inliers(mm: np.ndarray, px: np.ndarray, ransac_px: float) -> np.ndarray:
    """RANSAC inliers of mm -> px pairs (repeated shots repeat projector points, which
    :func:`~maskgen.projector.geometry.fit_homography`'s checks for user pairs refuse)."""
    if not (np.isfinite(ransac_px) and ransac_px > 0):
        raise GeometryError(f"ransac_px={ransac_px!r} must be a number > 0 px")
    if not (np.all(np.isfinite(mm)) and np.all(np.isfinite(px))):
        raise GeometryError("point pairs: coordinates must be finite numbers")
    matrix, mask = cv2.findHomography(mm, px, cv2.RANSAC, ransac_px, maxIters=4000, confidence=0.999)
    if matrix is None or mask is None:
        raise GeometryError("no homography fits the point pairs (degenerate configuration)")
    return mask.ravel().astype(bool)


def _same_pose(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two detections show the same corners (any labelling) within SAME_POSE_PX."""
    d, _ = cKDTree(b).query(a)
    return float(np.sqrt(np.mean(d**2))) < SAME_POSE_PX


def resolve_lens(lens: str, poses: int) -> str:
    """The lens model for ``lens`` (one of :data:`LENS_MODELS`) given the target poses."""
    if lens not in LENS_MODELS:
        raise GeometryError(f"lens={lens!r} must be one of {', '.join(LENS_MODELS)}")
    if lens != "auto":
        return lens
    return "full" if poses >= FULL_MODEL_POSES else "radial"


def _check_inputs(boards, targets, lens_targets, target_board, camera_mm_per_px, pairs):
    if not boards and not pairs:
        raise GeometryError("no point pairs: give photos of the projected checkerboard "
                            "and/or a CSV of point pairs")
    if (targets or lens_targets) and not boards:
        raise GeometryError("printed-target photos place the camera; they need photos of the "
                            "projected checkerboard too")
    if boards and (not targets) == (camera_mm_per_px is None):
        raise GeometryError("board photos need exactly one of a printed target and a camera "
                            "scale, to place the camera in the sample plane")
    if (targets or lens_targets) and target_board is None:
        raise GeometryError("printed-target photos need the target's corners and square size")
    photos = [p for p, _ in boards] + list(targets) + list(lens_targets)
    if len({p.size_px for p in photos}) > 1:
        listing = ", ".join(f"{p.source} {p.size_px[0]} x {p.size_px[1]}" for p in photos)
        raise GeometryError(f"the photos differ in size ({listing}); all must come from one camera")


def register(device: dict, field_box: tuple[float, float, float, float], *,
             boards: Sequence[tuple[Photo, Checkerboard]] = (), targets: Sequence[Photo] = (),
             lens_targets: Sequence[Photo] = (), target_board: Checkerboard | None = None,
             camera_mm_per_px: float | None = None,
             pairs: Sequence[tuple[str, np.ndarray, np.ndarray]] = (), lens: str = "auto",
             ransac_px: float = 2.0, mirrored: bool = False, photo_refs: Sequence[str] = ()
             ) -> Registration:
    """Register the projector from photos and/or point pairs, with the lens and an uncertainty.

    Parameters
    ----------
    device : dict
        Identification of the device (stored as is).
    field_box : (X0, Y0, X1, Y1)
        The projector field, plane px: the uncertainty is stated at its corners and centre.
    boards : sequence of (Photo, Checkerboard)
        Photos of projected boards, each with the board it shows (projector px); photos
        of the same board are repeat shots and are averaged.
    targets : sequence of Photo
        The printed target lying where the sheet goes, not moved between shots.
    lens_targets : sequence of Photo
        The same printed target in other poses (tilted, moved): for the lens only.
    target_board : Checkerboard or None
        The printed board (``square`` in mm), needed with ``targets``/``lens_targets``.
    camera_mm_per_px : float or None
        A known camera scale instead of ``targets``.
    pairs : sequence of (source, mm (N, 2), px (N, 2))
        User point pairs.
    lens : {"auto", "none", "radial", "full"}
        Lens model (:func:`maskgen.projector.camera.fit_lens`); ``auto``: ``full`` with
        three or more distinct target poses, else ``radial``.
    ransac_px : float
        RANSAC inlier threshold over all point pairs, projector px.
    mirrored : bool
        The camera sees the projected boards mirrored.
    photo_refs : sequence of str
        How to name the board photos in the JSON (paths relative to it).

    Raises
    ------
    GeometryError
        Missing or inconsistent inputs, boards not found, a target moved between
        shots, a lens model the poses cannot support.
    """
    _check_inputs(boards, targets, lens_targets, target_board, camera_mm_per_px, pairs)
    if not boards:
        return _register_pairs(device, field_box, pairs, ransac_px)
    size = boards[0][0].size_px

    shots_t = [_shot(p, target_board, ("target",), orient=True, sample_mm=True) for p in targets]
    for s in shots_t[1:]:
        spread = pose_spread_px(s.corners, shots_t[0].corners)
        if spread > SAME_POSE_PX:
            raise GeometryError(f"{s.source}: the printed target moved by {spread:.2f} camera px RMS "
                                f"since {shots_t[0].source} (at most {SAME_POSE_PX:g}); shots of it "
                                "lying where the sheet goes must share one pose (give other poses "
                                "as lens targets)")
    shots_l = [_shot(p, target_board, ("lens", k), orient=False) for k, p in enumerate(lens_targets)]
    shots_b = [_shot(p, b, ("board",) + tuple(b.describe().values()), orient=True, mirrored=mirrored)
               for p, b in boards]
    poses = [shots_t[0].corners] if shots_t else []
    for s in shots_l:
        if not any(_same_pose(s.corners, q) for q in poses):
            poses.append(s.corners)

    obs_t, scatter_t = _averaged("target", bundle.CAMERA, shots_t)
    obs_l, _ = _averaged("lens", lambda k: f"lens {k}", shots_l)
    obs_b, scatter_b = _averaged("board", bundle.PROJECTOR, shots_b)

    model = resolve_lens(lens, len(poses))
    terms = MODEL_TERMS[model]
    metric = [(o.plane, o.observed) for o in obs_t + obs_l]
    if model == "none":
        lens0, lens_info = None, {"model": "none", "note": "no distortion modelled (pinhole camera)"}
    elif metric:
        lens0, lens_info = fit_lens(metric, size, model=model, poses=len(poses))
    elif model == "full":
        raise GeometryError(f"the full lens model needs at least {FULL_MODEL_POSES} poses of a "
                            "printed target; with a camera scale use --lens radial or none")
    else:
        lens0 = nominal_lens(size)
        k = lens0.camera_matrix
        lens_info = {"method": "projected boards only", "model": model, "poses": 0,
                     "fitted": list(terms),
                     "fixed": {"f": float(k[0, 0]), "cx": float(k[0, 2]), "cy": float(k[1, 2])},
                     "note": "no printed target: distortion from the projected boards, about the "
                             "image centre with a nominal focal length"}
    lens_info = {**lens_info, "refined_by_joint_fit": list(terms)}

    undistort = (lambda c: c) if lens0 is None else lens0.undistort
    initial, fixed = {}, {}
    if obs_t:
        initial[bundle.CAMERA] = fit_exact(obs_t[0].plane, undistort(obs_t[0].observed))
        placement = {"method": "printed target", "sources": [s.source for s in shots_t],
                     "shots": len(shots_t), "board_mm": target_board.describe(), **scatter_t}
    else:
        fixed[bundle.CAMERA], placement = scale_camera_homography(camera_mm_per_px, *size)
    for o in obs_l:
        initial[o.group] = fit_exact(o.plane, undistort(o.observed))
    initial[bundle.PROJECTOR] = fit_exact(np.concatenate([o.plane for o in obs_b]),
                                          undistort(np.concatenate([o.observed for o in obs_b])))
    joint = bundle.fit_joint(obs_t + obs_l + obs_b, lens=lens0, terms=terms, initial=initial,
                             fixed=fixed)

    # every point pair (each board shot mapped to mm, and the user's), RANSAC over all
    def photo_pairs(view):
        return [(f"photo {s.source}", view.to_mm(s.corners), s.plane) for s in shots_b]

    view = CameraView(joint.homographies[bundle.CAMERA], joint.lens, size)
    all_pairs = photo_pairs(view) + list(pairs)
    mm, px, sources = stack_pairs(all_pairs)
    inliers = _ransac_inliers(mm, px, ransac_px)
    if pairs or not inliers.all():
        keep = np.split(inliers, np.cumsum([len(m) for _, m, _ in all_pairs])[:-1])
        obs_b, scatter_b = _averaged("board", bundle.PROJECTOR, shots_b, keep[:len(shots_b)])
        if not obs_b:
            raise GeometryError("RANSAC rejected the board photos' corners; check --mirrored and "
                                "which board each photo shows")
        user = [bundle.Observation("pairs", n, bundle.DIRECT, m[k], x[k])
                for (n, m, x), k in zip(pairs, keep[len(shots_b):]) if k.any()]
        joint = bundle.fit_joint(obs_t + obs_l + obs_b + user, lens=lens0, terms=terms,
                                 initial={g: joint.homographies[g] for g in initial}, fixed=fixed)
        view = CameraView(joint.homographies[bundle.CAMERA], joint.lens, size)
        mm, _, _ = stack_pairs(photo_pairs(view) + list(pairs))
    homography = Homography(joint.mm_to_px())
    fit = summarise_fit(homography, mm, px, inliers, ransac_px)
    uncertainty = frame_uncertainty(joint, homography, field_box)

    if obs_t:
        res = np.concatenate([r for r, o in zip(joint.residuals, obs_t)])
        placement = {**placement, "rms_px": joint.rms["target"], "max_px": float(res.max())}
    camera_model = {**placement, "lens": lens_info, "boards": {"shots": len(shots_b),
                    "positions": len({s.key for s in shots_b}), **scatter_b},
                    "joint_fit": joint.describe()}
    points = {"mm": mm.tolist(), "px": px.tolist(), "inlier": inliers.tolist(), "source": sources,
              "residual_px": fit.residual_px.tolist()}
    refs = tuple(photo_refs) or tuple(s.source for s in shots_b)
    calibration = GeometryCalibration(homography, device, fit.describe(), points, view, size,
                                      camera_model, refs[0], refs, uncertainty)
    status, message = fit.status, fit.message
    rms_camera = {k: v for k, v in joint.rms.items() if k != "pairs"}
    worst = max(rms_camera, key=rms_camera.get)
    if not joint.success:
        status, message = 3, joint.message
    elif rms_camera[worst] > MAX_CAMERA_RMS_PX:
        status, message = 4, (f"the {worst} photos' corners fit the camera model to "
                              f"{rms_camera[worst]:.3g} camera px RMS (at most {MAX_CAMERA_RMS_PX:g}); "
                              "check the lens model (--lens) and that nothing moved between shots")
    return Registration(calibration, fit, joint, uncertainty, status == 0, status, message)


def _register_pairs(device, field_box, pairs, ransac_px) -> Registration:
    """User point pairs only: RANSAC, then the least squares on the inliers."""
    calibration, fit = calibrate_geometry(device, list(pairs), ransac_px=ransac_px)
    mm = np.asarray(calibration.points["mm"], float)
    px = np.asarray(calibration.points["px"], float)
    keep = fit.inliers
    joint = bundle.fit_joint([bundle.Observation("pairs", "point pairs", bundle.DIRECT, mm[keep],
                                                 px[keep])],
                             lens=None, initial={bundle.DIRECT: fit.homography.matrix})
    homography = Homography(joint.mm_to_px())
    fit = summarise_fit(homography, mm, px, keep, ransac_px)
    uncertainty = frame_uncertainty(joint, homography, field_box)
    calibration = GeometryCalibration(homography, device, fit.describe(),
                                      {**calibration.points, "residual_px": fit.residual_px.tolist()},
                                      uncertainty=uncertainty)
    if not joint.success:
        return Registration(calibration, fit, joint, uncertainty, False, 3, joint.message)
    return Registration(calibration, fit, joint, uncertainty, fit.success, fit.status, fit.message)


def frame_uncertainty(joint: bundle.JointFit, homography: Homography,
                      field_box: tuple[float, float, float, float]) -> dict | None:
    """Predicted error of ``homography`` at the field's four corners and centre.

    ``sigma`` is the RMS position error ``sqrt(trace C)`` of the 2 x 2 covariance ``C``
    (linearised from the joint fit, noise per photo kind from its residuals); ``2 sigma``
    bounds the error with 95-98 % probability for a Gaussian error (95 % if all of it
    lies along one direction, 98 % if it is isotropic).  Micrometres use the
    homography's local scale (mm per px) at each point.  None when the points leave no
    residual degree of freedom (e.g. exactly four point pairs).
    """
    if joint.covariance is None:
        return None
    x0, y0, x1, y1 = field_box
    pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [(x0 + x1) / 2, (y0 + y1) / 2]])
    cov = bundle.position_covariance(joint, pts)
    sigma = np.sqrt(np.maximum(np.trace(cov, axis1=1, axis2=2), 0.0))
    scale_um = 1000.0 * homography.mm_per_px(pts)
    rows = [{"point": name, "X_px": float(p[0]), "Y_px": float(p[1]), "sigma_px": float(s),
             "two_sigma_px": float(2 * s), "sigma_um": float(s * k), "two_sigma_um": float(2 * s * k),
             "um_per_px": float(k)} for name, p, s, k in zip(FRAME_POINTS, pts, sigma, scale_um)]
    return {"method": "linearised covariance of the joint least squares, (J^T W J)^-1, carried to "
                      "the field points; noise per photo kind from its residuals, each corner "
                      "weighted by its image structure tensor",
            "sigma": "RMS position error sqrt(trace of the 2x2 covariance)",
            "noise_sigma": {k: float(v) for k, v in joint.sigma.items()},
            "noise_units": "camera px (a corner of average contrast); pairs: projector px",
            "points": rows, "worst_two_sigma_px": float(2 * sigma.max()),
            "worst_two_sigma_um": float(2 * (sigma * scale_um).max())}
