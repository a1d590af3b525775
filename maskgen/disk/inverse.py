"""Inverse design: the stimulus ``lambda_par(R)`` that makes a target surface (eqs 6-7).

For a target ``psi(rho)`` and ``nu >= 0`` (docs/physics.md §4.3)::

    R(rho) = [ (1 + nu) ( int_0^rho psi**nu drho' + c ) ]**(1/(1 + nu))     (eq. 6)
    lambda_par(rho) = psi(rho) / R(rho)                                      (eq. 7)

then ``R(rho)`` (increasing: ``dR/drho = lambda_par**nu``) is inverted to give
``lambda_par`` on the reference sheet.  ``c`` is fixed by the inner rim, with ``R_h``
the reference (unactuated) radius of the hole, ``c = R_h**(1+nu)/(1+nu)``:

==========================  =====================================  ====================
given                       solved                                 R_h
==========================  =====================================  ====================
closed disk (psi(0) = 0)    --                                     0 (c = 0)
annulus, default            inner rim fixed: lambda_par = 1 there  psi(0)
``hole=R_h``                lambda_par(inner) = psi(0)/R_h         R_h
``inner_lambda=l``          the hole's reference radius            psi(0)/l
``rim_radius=r``            hole, rho_max: psi(rho_max) = r and    from R(rho_max) =
  (outer rim's actuated       R(rho_max) = radius                    radius
  radius)
==========================  =====================================  ====================

The sheet's outer reference radius ``radius`` fixes the meridian length ``rho_max``,
the root of ``R(rho_max) = radius``.  The quadrature (``_quadrature``) treats the pole
(``psi**nu ~ rho**nu``, a Gauss--Jacobi panel) and end-point singularities (adaptive
bisection); ``R`` at any point adds a Gauss rule on the partial panel, and ``rho(R)``
is a safeguarded Newton solve on that exact ``R(rho)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from maskgen.disk import _checks
from maskgen.disk._quadrature import DEFAULT_ORDER, DEFAULT_RTOL, integrate
from maskgen.disk.feasibility import LAMBDA_TOL, check_design
from maskgen.disk.forward import forward_shape
from maskgen.disk.reference import ReferenceMap, meridian_length, sheet_map
from maskgen.disk.targets import Target
from maskgen.errors import DesignError
from maskgen.material import NU_LCE

__all__ = ["DEFAULT_LAM_MIN", "Design", "ReferenceMap", "design", "meridian_length"]

#: Smallest lambda_par a design may ask for unless told otherwise (thermal actuation
#: reaches ~0.6, photo-actuation ~0.9; docs/physics.md §1).
DEFAULT_LAM_MIN = 0.3
#: Dense samples of rho used for the feasibility checks, besides the grid and panel edges.
CHECK_SAMPLES = 2049


@dataclass(frozen=True, eq=False)
class Design:
    """A grey-scale azimuthal disk design: ``lambda_par`` on the reference sheet.

    Arrays are ``(N,) float64`` on the grid ``R_mm`` (reference radius, mm), read-only:
    ``rho_mm`` (meridian arclength), ``lambda_par`` (stretch along the concentric
    director, clipped when ``clipped``), ``psi_mm`` and ``z_mm`` (the *target* surface's
    distance from the axis and height above the pole / inner rim).

    Scalars: ``radius`` (sheet, mm), ``hole`` (reference radius of the hole, 0 for a
    closed disk), ``c`` (mm**(1+nu), eq. 6), ``rho_max`` (mm), ``rim_radius`` =
    ``psi(rho_max)`` and ``height`` = ``z(rho_max)`` (mm), ``polar_angle_rad`` (caps
    only, ``rho_max/A``; else None), ``lambda_required_min/max`` (before clipping),
    ``inner_lambda``, ``lam_min``, ``clipped``, ``warnings`` (tuple of str) and
    ``quadrature`` (order, rtol, panel counts, error estimates).
    """

    target: Target
    radius: float
    nu: float
    hole: float
    c: float
    rho_max: float
    R_mm: np.ndarray
    rho_mm: np.ndarray
    lambda_par: np.ndarray
    psi_mm: np.ndarray
    z_mm: np.ndarray
    rim_radius: float
    height: float
    polar_angle_rad: float | None
    lambda_required_min: float
    lambda_required_max: float
    inner_lambda: float
    lam_min: float
    clipped: bool
    warnings: tuple[str, ...]
    quadrature: Mapping[str, float]
    reference_map: ReferenceMap = field(repr=False)

    @property
    def kind(self) -> str:
        return self.target.kind

    def _inside(self, R) -> np.ndarray:
        R = np.asarray(R, float)
        slack = 1e-12 * self.radius
        if R.size and (np.nanmin(R) < self.hole - slack or np.nanmax(R) > self.radius + slack
                       or np.isnan(R).any()):
            raise DesignError(f"R must lie in [{self.hole:.6g}, {self.radius:.6g}] mm (the sheet), "
                              f"got [{np.nanmin(R):.6g}, {np.nanmax(R):.6g}] mm")
        return np.clip(R, self.hole, self.radius)

    def rho_at(self, R) -> np.ndarray:
        """Meridian arclength (mm) of the reference circle of radius ``R`` (mm)."""
        return self.reference_map.rho(self._inside(R))

    def lambda_at(self, R) -> np.ndarray:
        """``lambda_par`` at reference radii ``R`` (mm) in ``[hole, radius]``.

        Clipped into ``[lam_min, 1]`` if the design is.  Exact to rounding: ``rho(R)`` by
        Newton on eq. 6, then eq. 7.
        """
        R = self._inside(R)
        lam = self.reference_map.lam(self.reference_map.rho(R), R)
        return np.clip(lam, self.lam_min, 1.0) if self.clipped else lam

    def dlambda_at(self, R) -> np.ndarray:
        """``d lambda_par / dR`` (1/mm): ``(psi'(rho) lambda**-nu - lambda) / R``.

        From ``dpsi/dR = psi' drho/dR`` and ``drho/dR = lambda**-nu`` (eq. 4).  At a closed
        pole (R = 0) a one-sided difference; 0 where a clipped design is clipped.
        """
        R = self._inside(R)
        rmap = self.reference_map
        rho = rmap.rho(R)
        lam = rmap.lam(rho, R)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = (np.asarray(self.target.dpsi(rho), float) * lam ** -self.nu - lam) / R
        pole = R == 0
        if pole.any():
            h = 1e-6 * self.radius
            out = np.where(pole, (self.lambda_at(np.array([h]))[0] - lam[pole][0]) / h, out)
        if self.clipped:
            out = np.where((lam < self.lam_min) | (lam > 1.0), 0.0, out)
        return out

    def predicted_shape(self, **options):
        """The shape this design actually makes (forward problem on ``lambda_at``).

        Equals the target unless the design was clipped.  ``options`` go to
        :func:`maskgen.disk.forward.forward_shape`.
        """
        options.setdefault("R_mm", self.R_mm)
        knots = np.asarray(self.target.breakpoints, float)
        options.setdefault("breakpoints", self.reference_map.R(knots[knots < self.rho_max]))
        return forward_shape(self.lambda_at, self.radius, nu=self.nu, hole=self.hole,
                             dlam_par=self.dlambda_at, **options)

    def describe(self) -> dict:
        """Plain numbers for the design report (lengths mm, angles deg and rad)."""
        polar = self.polar_angle_rad
        return {
            "target": self.target.describe(), "nu": self.nu, "radius_mm": self.radius,
            "hole_mm": self.hole, "c": self.c, "rho_max_mm": self.rho_max,
            "rim_radius_mm": self.rim_radius, "height_mm": self.height,
            "polar_angle_rad": polar,
            "polar_angle_deg": None if polar is None else math.degrees(polar),
            "lambda_required_min": self.lambda_required_min,
            "lambda_required_max": self.lambda_required_max, "inner_lambda": self.inner_lambda,
            "lam_min": self.lam_min, "clipped": self.clipped, "warnings": list(self.warnings),
            "quadrature": dict(self.quadrature),
        }

    def profile(self) -> dict:
        """Equal-length lists ``R_mm, rho_mm, lambda_par, psi_mm, z_mm`` for reports."""
        return {name: getattr(self, name).tolist()
                for name in ("R_mm", "rho_mm", "lambda_par", "psi_mm", "z_mm")}


def design(target, radius: float, *, nu: float = NU_LCE, hole: float | None = None,
           inner_lambda: float | None = None, rim_radius: float | None = None,
           lam_min: float = DEFAULT_LAM_MIN, clip: bool = False, n: int = 1001,
           R_mm=None, order: int = DEFAULT_ORDER, rtol: float = DEFAULT_RTOL) -> Design:
    """Inverse design of the stimulus ``lambda_par(R)`` for a target surface (eqs 6-7).

    Parameters
    ----------
    target : Target
        The surface ``psi(rho)`` (:mod:`maskgen.disk.targets`).
    radius : float
        Outer radius of the reference (flat, unactuated) sheet, mm.
    nu : float
        ``lambda_perp = lambda_par**-nu``, ``nu >= 0`` (1/2 for an LCE).
    hole, inner_lambda, rim_radius : float, optional
        Annulus only, at most one (module docstring): the hole's reference radius (mm),
        the stretch at the inner rim, or the outer rim's actuated radius (mm).  Default:
        the inner rim is fixed, ``lambda_par = 1`` there.
    lam_min : float
        Smallest ``lambda_par`` the material/calibration delivers, in (0, 1].
    clip : bool
        Clip ``lambda_par`` into ``[lam_min, 1]`` with a warning instead of raising.
    n : int
        Grid points, uniform in R from the hole to ``radius`` (ignored with ``R_mm``).
    R_mm : array_like, optional
        Grid of reference radii (mm) in ``[hole, radius]``.
    order, rtol : int, float
        Gauss nodes per panel and relative tolerance per panel (speed/accuracy knobs).

    Raises
    ------
    DesignError
        ``|psi'| > 1`` (no embedding), ``lambda_par > 1 + 1e-12`` (an expansion),
        ``lambda_par < lam_min`` (without ``clip``), a sheet larger than the target, or
        bad parameters; messages name the radii concerned (mm) and the values.
    """
    radius = _checks.length("radius", radius)
    nu = _checks.poisson(nu)
    lam_min = _checks.fraction("lam_min", lam_min)
    order = _checks.count("order", order, lower=2, upper=200)
    rtol = _checks.tolerance("rtol", rtol)
    rmap, rho_max = sheet_map(target, radius, nu, hole, inner_lambda, rim_radius, order, rtol)
    hole_radius = rmap.hole
    if R_mm is None:
        grid = np.linspace(hole_radius, radius, _checks.count("n", n))
    else:
        grid = np.array(R_mm, dtype=float).ravel()
        slack = 1e-12 * radius
        if grid.size == 0 or not np.isfinite(grid).all() or grid.min() < hole_radius - slack \
                or grid.max() > radius + slack:
            raise DesignError(f"R_mm must be finite values in [{hole_radius:.6g}, {radius:.6g}] mm")
        grid = np.clip(grid, hole_radius, radius)
    rho = np.clip(rmap.rho(grid), 0.0, rho_max)
    rho[grid == radius] = rho_max
    rho[grid == hole_radius] = 0.0
    lam = rmap.lam(rho, grid)

    sample = np.unique(np.concatenate([rho, rmap.integral.edges,
                                       np.linspace(0.0, rho_max, CHECK_SAMPLES)]))
    sample = sample[sample <= rho_max]
    sample_R = rmap.R(sample)
    sample_lam = rmap.lam(sample, sample_R)
    warnings = list(check_design(target, sample, sample_R, sample_lam, lam_min, clip))
    if isinstance(getattr(target, "lam_par", None), float) and getattr(target, "nu", nu) != nu:
        warnings.append(f"the cone was given as lam_par={target.lam_par:g} for nu={target.nu:g}; "
                        f"with nu={nu:g} the same cone needs lambda_par={float(lam[0]):.6g}")

    height_integral = integrate(target.dz, 0.0, rho_max, breakpoints=target.breakpoints,
                                order=order, rtol=rtol, local=False)
    for name, integral in (("R(rho)", rmap.integral), ("z(rho)", height_integral)):
        if not integral.converged:
            warnings.append(f"quadrature of {name} stopped short of rtol={rtol:g} (rounding "
                            f"noise or budget; error estimate {integral.error_estimate:.3g})")
    clipped = clip and bool(((sample_lam < lam_min) | (sample_lam > 1.0 + LAMBDA_TOL)).any())
    arrays = {"R_mm": grid, "rho_mm": rho,
              "lambda_par": np.clip(lam, lam_min, 1.0) if clipped else lam,
              "psi_mm": np.asarray(target.psi(rho), float), "z_mm": height_integral(rho)}
    for value in arrays.values():
        value.setflags(write=False)
    polar = target.polar_angle_rad(rho_max) if hasattr(target, "polar_angle_rad") else None
    return Design(
        target=target, radius=radius, nu=nu, hole=hole_radius, c=rmap.c, rho_max=rho_max,
        **arrays, rim_radius=float(target.psi(np.array([rho_max]))[0]),
        height=float(height_integral.values[-1]), polar_angle_rad=polar,
        lambda_required_min=float(np.min(sample_lam)),
        lambda_required_max=float(np.max(sample_lam)),
        inner_lambda=float(sample_lam[0]), lam_min=lam_min, clipped=clipped,
        warnings=tuple(warnings),
        quadrature=MappingProxyType({
                    "order": order, "rtol": rtol, "panels_R": int(rmap.integral.edges.size - 1),
                    "panels_z": int(height_integral.edges.size - 1),
                    "error_estimate_R": rmap.integral.error_estimate,
                    "error_estimate_z": height_integral.error_estimate}),
        reference_map=rmap)
