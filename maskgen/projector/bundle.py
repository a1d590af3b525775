"""Joint least squares of the registration: lens, camera and projector homographies at once.

Every photo is a view of a plane whose points are known in some planar frame::

    target   (printed, where the sheet goes)  sample mm   --H_cam-->  ideal px --lens--> photo
    lens     (printed, any other pose k)      board mm    --H_k---->  ideal px --lens--> photo
    board    (projected checkerboard)         projector px --G----->  ideal px --lens--> photo
    pairs    (user's CSV)                     sample mm   --G^-1 H_cam (or H)--> projector px

The camera and the sample plane do not move, so one ``H_cam`` serves every target
shot and one ``G`` every projected board, wherever on the field it was shown.  The
registration the frames use is ``H = G^-1 H_cam`` (sample mm -> projector px).

:func:`fit_joint` minimises the residuals in the units each observation is made in
(camera px for photos, projector px for pairs).  Each point may carry a 2 x 2
information matrix (its relative precision: for corners, the image structure tensor);
each kind is scaled by its own noise ``sigma_k``, re-estimated from its residuals.  It
returns the parameters' covariance ``(J^T W J)^-1`` (Gauss-Newton, linearised at the
solution).  Each homography is
parametrised by the 8 entries of its Hartley-normalised matrix (h33 fixed), so the
parameters are of order one.  The lens's camera matrix is held fixed; its distortion
terms (``terms``) are fitted.  :func:`position_covariance` carries the covariance to
the error of ``H`` at given projector points.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from maskgen.errors import GeometryError
from maskgen.projector.camera import DISTORTION_NAMES, CameraLens, distort_points
from maskgen.projector.geometry import apply_homography

CAMERA = "sample mm -> camera"
PROJECTOR = "projector px -> camera"
DIRECT = "sample mm -> projector"
KINDS = ("target", "lens", "board", "pairs")
#: Relative step of the central differences for the Jacobian at the solution.
_STEP = 1e-6


@dataclass(frozen=True, eq=False)
class Observation:
    """One view: ``plane (N, 2)`` points in their frame and where they were ``observed (N, 2)``.

    ``kind`` is one of :data:`KINDS`; ``group`` names the homography that maps the plane
    to ideal camera px (:data:`CAMERA`, :data:`PROJECTOR`, or ``"lens k"``); for
    ``pairs`` the observed points are projector px.
    """

    kind: str
    source: str
    group: str
    plane: np.ndarray
    observed: np.ndarray
    information: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise GeometryError(f"observation kind {self.kind!r} must be one of {', '.join(KINDS)}")
        object.__setattr__(self, "plane", np.asarray(self.plane, float).reshape(-1, 2))
        object.__setattr__(self, "observed", np.asarray(self.observed, float).reshape(-1, 2))
        if len(self.plane) != len(self.observed):
            raise GeometryError(f"{self.source}: {len(self.plane)} plane points but "
                                f"{len(self.observed)} observed points")
        info = self.information
        if info is None:
            info = np.broadcast_to(np.eye(2), (len(self.plane), 2, 2))
        info = np.asarray(info, float).reshape(-1, 2, 2)
        # whitening: W^T W = information, so |W r|^2 = r^T information r
        object.__setattr__(self, "whitening", np.linalg.cholesky(info + 1e-12 * np.eye(2)).transpose(0, 2, 1))

    def subset(self, keep: np.ndarray) -> "Observation":
        """The observation restricted to points ``keep (N,) bool``."""
        info = None if self.information is None else np.asarray(self.information)[keep]
        return Observation(self.kind, self.source, self.group, self.plane[keep], self.observed[keep], info)


def _normaliser(points: np.ndarray) -> np.ndarray:
    """Hartley's: centroid to the origin, RMS distance sqrt(2)."""
    c = points.mean(axis=0)
    s = math.sqrt(2.0) / max(float(np.sqrt(np.mean(np.sum((points - c) ** 2, axis=1)))), 1e-12)
    return np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])


class _Param:
    """A homography as 8 additive parameters of its normalised matrix."""

    def __init__(self, h0: np.ndarray, src: np.ndarray, dst: np.ndarray) -> None:
        self.ts = _normaliser(src)
        td = _normaliser(dst)
        self.td_inv = np.linalg.inv(td)
        hn = td @ h0 @ np.linalg.inv(self.ts)
        self.h0n = hn / hn[2, 2]

    def matrix(self, p: np.ndarray) -> np.ndarray:
        delta = np.append(p, 0.0).reshape(3, 3)
        return self.td_inv @ (self.h0n + delta) @ self.ts


@dataclass(frozen=True, eq=False)
class JointFit:
    """Result of :func:`fit_joint` (scipy ``OptimizeResult``-like).

    Attributes
    ----------
    homographies : dict of str -> (3, 3) float64
        Every group's homography (fitted and fixed).
    lens : CameraLens or None
        With the fitted distortion terms.
    terms : tuple of str
        Distortion coefficients fitted.
    x : (n,) float64
        Parameters: the terms, then 8 per fitted group (``groups`` order).
    covariance : (n, n) float64 or None
        None when the residuals leave no degree of freedom to estimate the noise.
    sigma : dict of kind -> float
        Noise per observation kind (camera px; projector px for pairs).
    rms : dict of kind -> float
        RMS residual distance per kind.
    residuals : list of (N,) float64
        Residual distance of every point, per observation.
    success, status, message, nfev : as scipy's.
    """

    homographies: dict
    lens: CameraLens | None
    terms: tuple
    x: np.ndarray
    covariance: np.ndarray | None
    sigma: dict
    rms: dict
    residuals: list
    success: bool
    status: int
    message: str
    nfev: int
    _model: "_Model" = field(repr=False)

    def mm_to_px(self, x: np.ndarray | None = None) -> np.ndarray:
        """``(3, 3)`` sample mm -> projector px at parameters ``x`` (default: the solution)."""
        return self._model.mm_to_px(self.x if x is None else x)

    def describe(self) -> dict:
        return {"method": "joint least squares (scipy least_squares, Levenberg-Marquardt)",
                "distortion_terms_fitted": list(self.terms), "parameters": int(self.x.size),
                "noise_sigma": {k: float(v) for k, v in self.sigma.items()},
                "rms": {k: float(v) for k, v in self.rms.items()},
                "units": "camera px; pairs: projector px", "nfev": self.nfev,
                "success": self.success, "status": self.status, "message": self.message}


class _Model:
    def __init__(self, observations, lens, terms, initial, fixed):
        self.obs = list(observations)
        self.lens = lens
        self.term_index = [DISTORTION_NAMES.index(t) for t in terms]
        self.fixed = {k: np.asarray(v, float) for k, v in fixed.items()}
        self.groups = [g for g in dict.fromkeys(o.group for o in self.obs if o.kind != "pairs")
                       if g not in self.fixed]
        if any(o.kind == "pairs" for o in self.obs) and not self.has_camera:
            self.groups.append(DIRECT)
        self.params = {}
        for g in self.groups:
            src = np.concatenate([o.plane for o in self.obs if o.group == g])
            h0 = np.asarray(initial[g], float)
            self.params[g] = _Param(h0, src, apply_homography(h0, src))
        self.n_terms = len(self.term_index)

    @property
    def has_camera(self) -> bool:
        names = set(self.fixed) | {o.group for o in self.obs if o.kind != "pairs"}
        return CAMERA in names and PROJECTOR in names

    def unpack(self, x):
        dist = None
        if self.lens is not None:
            dist = self.lens.distortion.copy()
            dist[self.term_index] = x[:self.n_terms]
        mats = dict(self.fixed)
        for i, g in enumerate(self.groups):
            mats[g] = self.params[g].matrix(x[self.n_terms + 8 * i:self.n_terms + 8 * i + 8])
        return dist, mats

    def x0(self):
        start = [] if self.lens is None else list(self.lens.distortion[self.term_index])
        return np.array(start + [0.0] * (8 * len(self.groups)))

    def mm_to_px(self, x):
        _, mats = self.unpack(x)
        if self.has_camera:
            m = np.linalg.solve(mats[PROJECTOR], mats[CAMERA])
        else:
            m = mats[DIRECT]
        return m / m[2, 2]

    def predict(self, x):
        dist, mats = self.unpack(x)
        direct = self.mm_to_px(x) if any(o.kind == "pairs" for o in self.obs) else None
        out = []
        for o in self.obs:
            if o.kind == "pairs":
                out.append(apply_homography(direct, o.plane))
                continue
            ideal = apply_homography(mats[o.group], o.plane)
            out.append(ideal if self.lens is None else
                       distort_points(ideal, self.lens.camera_matrix, dist))
        return out

    def residuals(self, x, weights):
        """Whitened residuals: each point's ``W (pred - observed) / sigma_kind``."""
        pred = self.predict(x)
        return np.concatenate([(np.einsum("nij,nj->ni", o.whitening, p - o.observed) * w).ravel()
                               for p, o, w in zip(pred, self.obs, weights)])


def _jacobian(fun, x: np.ndarray) -> np.ndarray:
    cols = []
    for i in range(x.size):
        h = _STEP * max(1.0, abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += h
        down[i] -= h
        cols.append((fun(up) - fun(down)) / (2 * h))
    return np.column_stack(cols)


def fit_joint(observations: list[Observation], *, lens: CameraLens | None, terms: tuple = (),
              initial: dict, fixed: dict | None = None, passes: int = 2) -> JointFit:
    """Fit the lens terms and every free homography to all views at once.

    Parameters
    ----------
    observations : list of Observation
    lens : CameraLens or None
        Camera matrix (held fixed) and starting distortion; None: no lens model.
    terms : tuple of str
        Distortion coefficients to fit (names from ``k1, k2, p1, p2, k3``).
    initial : dict of group -> (3, 3)
        Starting homographies (plane -> ideal camera px; :data:`DIRECT` for pairs
        without a camera).
    fixed : dict of group -> (3, 3)
        Homographies held fixed (a known camera scale).
    passes : int
        Fits; after each, every kind's noise is re-estimated and the residuals reweighted.

    Returns
    -------
    JointFit
        ``covariance`` is None when the points leave no residual degree of freedom.

    Raises
    ------
    GeometryError
        Unknown terms, or a group without a starting homography.
    """
    unknown = [t for t in terms if t not in DISTORTION_NAMES]
    if unknown or (terms and lens is None):
        raise GeometryError(f"distortion terms {', '.join(terms)} need a lens and names from "
                            f"{', '.join(DISTORTION_NAMES)}")
    model = _Model(observations, lens, tuple(terms), initial, fixed or {})
    kinds = [o.kind for o in model.obs]
    sizes = {k: 2 * sum(len(o.plane) for o in model.obs if o.kind == k) for k in dict.fromkeys(kinds)}
    m = sum(sizes.values())
    x = model.x0()
    n = x.size
    sigma = {k: 1.0 for k in sizes}
    result = None
    for _ in range(max(1, passes)):
        weights = [1.0 / sigma[k] for k in kinds]
        result = least_squares(lambda p: model.residuals(p, weights), x, method="lm" if m >= n else "trf",
                               x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * (n + 1))
        x = result.x
        sigma = _noise(model, x, sizes, n)
    pred = model.predict(x)
    dist_each = [np.linalg.norm(p - o.observed, axis=1) for p, o in zip(pred, model.obs)]
    rms = {k: float(np.sqrt(np.mean(np.concatenate([d for d, kk in zip(dist_each, kinds) if kk == k]) ** 2)))
           for k in sizes}
    covariance = None
    if m > n:
        weights = [1.0 / max(sigma[k], 1e-9) for k in kinds]
        jac = _jacobian(lambda p: model.residuals(p, weights), x)
        normal = jac.T @ jac
        try:
            covariance = np.linalg.inv(normal)
        except np.linalg.LinAlgError:
            covariance = np.linalg.pinv(normal)
    dist, mats = model.unpack(x)
    fitted_lens = None if lens is None else CameraLens(lens.camera_matrix, dist)
    success = bool(result.success and np.all(np.isfinite(x)))
    message = (f"{m // 2} points, {n} parameters, {result.nfev} evaluations" if success
               else f"the joint fit did not converge ({result.message})")
    return JointFit(mats, fitted_lens, tuple(terms), x, covariance, sigma, rms, dist_each, success,
                    0 if success else 1, message, int(result.nfev), model)


def _noise(model: _Model, x: np.ndarray, sizes: dict, n: int) -> dict:
    """Per-kind noise: RMS whitened residual per coordinate, each kind charged its share of
    the dof (with unit information, the RMS residual per coordinate)."""
    pred = model.predict(x)
    m = sum(sizes.values())
    out = {}
    for k, mk in sizes.items():
        r = np.concatenate([np.einsum("nij,nj->ni", o.whitening, p - o.observed).ravel()
                            for p, o in zip(pred, model.obs) if o.kind == k])
        dof = mk * (1.0 - n / m) if m > n else 0.0
        out[k] = float(np.sqrt(np.sum(r**2) / dof)) if dof > 0 else float(np.sqrt(np.mean(r**2)))
        out[k] = max(out[k], 1e-9)
    return out


def position_covariance(fit: JointFit, points_px: np.ndarray) -> np.ndarray:
    """Covariance ``(P, 2, 2)`` (projector px^2) of where ``H`` puts the sample points that
    the solution maps to ``points_px (P, 2)``.

    Raises
    ------
    GeometryError
        If the fit has no covariance (no residual degrees of freedom).
    """
    if fit.covariance is None:
        raise GeometryError("too few points to estimate the registration's uncertainty (the fit "
                            "leaves no residual degree of freedom)")
    pts = np.asarray(points_px, float).reshape(-1, 2)
    xy_mm = apply_homography(np.linalg.inv(fit.mm_to_px()), pts)
    jac = _jacobian(lambda p: apply_homography(fit.mm_to_px(p), xy_mm).ravel(), fit.x)
    cov = jac @ fit.covariance @ jac.T
    idx = np.arange(len(pts))
    return np.stack([np.stack([cov[2 * idx, 2 * idx], cov[2 * idx, 2 * idx + 1]], -1),
                     np.stack([cov[2 * idx + 1, 2 * idx], cov[2 * idx + 1, 2 * idx + 1]], -1)], -2)
