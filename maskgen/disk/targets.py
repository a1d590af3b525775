"""Target surfaces of revolution ``psi(rho)`` for the azimuthal disk (docs/physics.md §4.4).

Each target is a frozen dataclass with parameters in mm and the vectorised functions
``psi(rho)`` (mm), ``dpsi(rho)`` and ``dz(rho) = sqrt(1 - psi'**2)``; ``rho_limit`` is
where the target ends (inf when it does not) and ``rho_max(radius, nu=...)`` the
meridian length made from a sheet of reference radius ``radius`` (eq. 6).

==================  ===============================  =========================
target              psi(rho)                         domain
==================  ===============================  =========================
UniformCone         rho sin(alpha)                   closed disk
SphereCap           A sin(rho/A)        (K = 1/A^2)  closed disk, rho <= pi A
TruncatedCone       R_i + rho sin(alpha)             annulus
Cylinder            R_i                              annulus
NegativeK           R_i cosh(rho/A)     (K = -1/A^2) annulus, embeds for
                                                     rho <= A asinh(A/R_i)
Profile             monotone cubic through CSV data  closed disk or annulus
==================  ===============================  =========================
"""
from __future__ import annotations

import math
from pathlib import Path
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from maskgen.disk import _checks
from maskgen.disk._base import TargetBase
from maskgen.disk.profile import Profile
from maskgen.disk.registry import DiskTarget, profile_target, register_target
from maskgen.errors import DesignError
from maskgen.material import NU_LCE
from maskgen.params import Name, named_error

__all__ = ["Target", "UniformCone", "SphereCap", "TruncatedCone", "Cylinder", "NegativeK",
           "Profile"]


@runtime_checkable
class Target(Protocol):
    """What the inverse design needs of a target (duck-typed)."""

    kind: str

    def psi(self, rho): ...

    def dpsi(self, rho): ...

    def dz(self, rho): ...

    @property
    def rho_limit(self) -> float: ...

    @property
    def breakpoints(self) -> tuple[float, ...]: ...


def _cos_from_sin(s: float) -> float:
    return math.sqrt((1.0 - s) * (1.0 + s))


@dataclass(frozen=True)
class UniformCone(TargetBase):
    """Cone ``psi = rho sin(alpha)`` on a closed disk (docs/physics.md §4.4, Fig. 5a).

    Give exactly one of ``lam_par`` and ``sin_alpha``.  A uniform stimulus ``lam_par``
    makes the cone ``sin(alpha) = lam_par / lam_perp = lam_par**(1 + nu)``.

    Parameters
    ----------
    lam_par : float, optional
        Uniform stretch along the director, in (0, 1] (dimensionless).
    sin_alpha : float, optional
        Sine of the cone's semi-angle, in (0, 1]; 1 is the flat disk.
    nu : float
        Exponent of ``lam_perp = lam_par**-nu``, used only to convert ``lam_par``.
    """

    kind = "cone"
    lam_par: float | None = None
    sin_alpha: float | None = None
    nu: float = NU_LCE

    def __post_init__(self) -> None:
        nu = _checks.poisson(self.nu)
        if (self.lam_par is None) == (self.sin_alpha is None):
            raise DesignError("UniformCone needs exactly one of lam_par and sin_alpha, "
                              f"got lam_par={self.lam_par!r}, sin_alpha={self.sin_alpha!r}")
        if self.lam_par is not None:
            lam = _checks.fraction("lam_par", self.lam_par)
            object.__setattr__(self, "lam_par", lam)
            object.__setattr__(self, "sin_alpha", lam ** (1.0 + nu))
        else:
            object.__setattr__(self, "sin_alpha", _checks.fraction("sin_alpha", self.sin_alpha))
        object.__setattr__(self, "nu", nu)

    @property
    def alpha_deg(self) -> float:
        """Semi-angle of the cone, degrees (90 is flat)."""
        return math.degrees(math.asin(self.sin_alpha))

    def psi(self, rho):
        return np.asarray(rho, float) * self.sin_alpha

    def dpsi(self, rho):
        return np.full_like(np.asarray(rho, float), self.sin_alpha)

    def dz(self, rho):
        return np.full_like(np.asarray(rho, float), _cos_from_sin(self.sin_alpha))


@dataclass(frozen=True)
class SphereCap(TargetBase):
    """Spherical cap ``psi = A sin(rho/A)``, ``K = 1/A**2`` (paper eq. 9).

    Defined up to the far pole ``rho = pi A``; past ``rho = pi A / 2`` the cap is more
    than a hemisphere and ``psi`` decreases again.

    Parameters
    ----------
    curvature_radius : float
        Sphere radius ``A`` (mm), > 0.
    """

    kind = "sphere"
    curvature_radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "curvature_radius",
                           _checks.length("curvature_radius", self.curvature_radius))

    def psi(self, rho):
        a = self.curvature_radius
        return a * np.sin(np.asarray(rho, float) / a)

    def dpsi(self, rho):
        return np.cos(np.asarray(rho, float) / self.curvature_radius)

    def dz(self, rho):
        return np.clip(np.sin(np.asarray(rho, float) / self.curvature_radius), 0.0, None)

    @property
    def rho_limit(self) -> float:
        return math.pi * self.curvature_radius

    def polar_angle_rad(self, rho: float) -> float:
        """Polar angle (rad) of the circle at ``rho`` seen from the centre: ``rho/A``.

        ``pi/2`` is a hemisphere, ``pi`` the whole sphere.
        """
        return float(rho) / self.curvature_radius


@dataclass(frozen=True)
class TruncatedCone(TargetBase):
    """Truncated cone ``psi = R_i + rho sin(alpha)`` on an annulus (paper, after eq. 10).

    Parameters
    ----------
    inner_radius : float
        Actuated radius ``R_i`` of the inner rim (mm), > 0.
    sin_alpha : float
        Sine of the semi-angle, in (0, 1]; 1 is the flat annulus.  ``sin_alpha -> 0``
        is the :class:`Cylinder`.
    """

    kind = "truncated-cone"
    inner_radius: float
    sin_alpha: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "inner_radius", _checks.length("inner_radius", self.inner_radius))
        if isinstance(self.sin_alpha, (int, float)) and self.sin_alpha == 0:
            raise DesignError("sin_alpha=0 must be in (0, 1]; use Cylinder for the alpha -> 0 "
                              "limit")
        object.__setattr__(self, "sin_alpha", _checks.fraction("sin_alpha", self.sin_alpha))

    def psi(self, rho):
        return self.inner_radius + np.asarray(rho, float) * self.sin_alpha

    def dpsi(self, rho):
        return np.full_like(np.asarray(rho, float), self.sin_alpha)

    def dz(self, rho):
        return np.full_like(np.asarray(rho, float), _cos_from_sin(self.sin_alpha))


@dataclass(frozen=True)
class Cylinder(TargetBase):
    """Cylinder ``psi = R_i`` on an annulus (paper eqs 11-12, corrected in docs/physics.md §4.4).

    Parameters
    ----------
    inner_radius : float
        Radius ``R_i`` of the cylinder (mm), > 0.
    """

    kind = "cylinder"
    inner_radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "inner_radius", _checks.length("inner_radius", self.inner_radius))

    def psi(self, rho):
        return np.full_like(np.asarray(rho, float), self.inner_radius)

    def dpsi(self, rho):
        return np.zeros_like(np.asarray(rho, float))

    def dz(self, rho):
        return np.ones_like(np.asarray(rho, float))


@dataclass(frozen=True)
class NegativeK(TargetBase):
    """Constant negative curvature ``psi = R_i cosh(rho/A)``, ``K = -1/A**2`` (eqs 13-14).

    ``psi' = (R_i/A) sinh(rho/A)`` reaches 1 at the embedding limit
    ``rho_e = A asinh(A/R_i)``; beyond it no surface of revolution exists (the inverse
    design refuses it, naming the radii).

    Parameters
    ----------
    inner_radius : float
        Actuated radius ``R_i`` of the inner rim, the waist of the surface (mm), > 0.
    curvature_radius : float
        ``A`` (mm), > 0.
    """

    kind = "negative-k"
    inner_radius: float
    curvature_radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "inner_radius", _checks.length("inner_radius", self.inner_radius))
        object.__setattr__(self, "curvature_radius",
                           _checks.length("curvature_radius", self.curvature_radius))

    @property
    def embedding_limit(self) -> float:
        """``rho_e = A asinh(A/R_i)`` (mm), where ``psi' = 1``."""
        a = self.curvature_radius
        return a * math.asinh(a / self.inner_radius)

    def psi(self, rho):
        return self.inner_radius * np.cosh(np.asarray(rho, float) / self.curvature_radius)

    def dpsi(self, rho):
        return self.inner_radius / self.curvature_radius * np.sinh(
            np.asarray(rho, float) / self.curvature_radius)

    def dz(self, rho):
        # 1 - (R_i/A)^2 sinh^2(u) = (R_i/A)^2 sinh(u_e + u) sinh(u_e - u): no cancellation
        # as psi' -> 1 (u = rho/A, u_e = rho_e/A).
        a = self.curvature_radius
        u = np.asarray(rho, float) / a
        u_e = self.embedding_limit / a
        prod = np.sinh(u_e + u) * np.sinh(u_e - u)
        return self.inner_radius / a * np.sqrt(np.clip(prod, 0.0, None))


def _cone(v: dict) -> UniformCone:
    if (v["lambda_par"] is None) == (v["sin_alpha"] is None):
        raise named_error(DesignError, "disk cone needs exactly one of {} and {}",
                          Name("lambda_par"), Name("sin_alpha"))
    return UniformCone(lam_par=v["lambda_par"], sin_alpha=v["sin_alpha"], nu=v["nu"])


# the order here is the order commands and messages list the targets in
_WAVY = str(Path(__file__).resolve().parents[1] / "data" / "templates" / "data" / "wavy_profile.csv")
register_target(DiskTarget("cone", _cone, uses=("lambda_par", "sin_alpha"),
                           summary="cone (--lambda or --sin-alpha)",
                           sample={"lambda_par": 0.8, "radius": 5.0}))
register_target(DiskTarget("sphere", lambda v: SphereCap(curvature_radius=v["curvature_radius"]),
                           uses=("curvature_radius",), needs=("curvature_radius",),
                           summary="sphere (--curvature-radius)",
                           sample={"curvature_radius": 7.0, "radius": 5.0}))
register_target(DiskTarget("cylinder", lambda v: Cylinder(inner_radius=v["hole"]), annulus=True,
                           summary="cylinder (annulus: --hole)",
                           sample={"hole": 2.0, "radius": 3.0}))
register_target(DiskTarget("truncated-cone",
                           lambda v: TruncatedCone(inner_radius=v["hole"], sin_alpha=v["sin_alpha"]),
                           uses=("sin_alpha",), needs=("sin_alpha",), annulus=True,
                           summary="truncated-cone (annulus: --hole, --sin-alpha)",
                           sample={"hole": 2.0, "sin_alpha": 0.9, "radius": 4.0}))
register_target(DiskTarget("negative-k",
                           lambda v: NegativeK(inner_radius=v["hole"],
                                               curvature_radius=v["curvature_radius"]),
                           uses=("curvature_radius",), needs=("curvature_radius",), annulus=True,
                           summary="negative-k (annulus: --hole, --curvature-radius)",
                           sample={"hole": 2.0, "curvature_radius": 5.0, "radius": 3.0}))
register_target(DiskTarget("profile", profile_target, uses=("profile", "columns"),
                           summary="profile (a CSV, rho,psi or r,z in mm)",
                           sample={"profile": _WAVY}))
