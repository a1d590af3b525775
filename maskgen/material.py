"""Material model: stretches, the compatible interface angle and tip angles.

A stimulated sheet stretches by ``lam_par`` along its director and by
``lam_perp = lam_par**(-nu)`` across it (docs/physics.md §1).  A lit/dark interface
keeps its length only at ``theta = +-arctan(gamma)`` to the director, with
``gamma = sqrt((1 - lam_par**2) / (lam_perp**2 - 1))`` (paper eq. 1, docs/physics.md
§2).

Everything here is evaluated through ``L = ln(lam_par)`` with ``expm1`` so nothing
cancels as ``lam_par -> 1``::

    1 - lam_par**2  = -expm1(2 L)
    lam_perp**2 - 1 =  expm1(-2 nu L)

and angles come from ``atan2`` so ``nu = 0`` (``gamma = inf``, ``theta = 90 deg``)
needs no special case.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maskgen.errors import MaterialError

#: Poisson-like ratios named in docs/physics.md §1.
NU_LCE = 0.5
NU_PHOTO_GLASS = 2.0
NU_BARROMORPH = 0.0

#: Allowed ``nu``: 0 (barromorph) to 10, five times a photo-glass's ~2; larger values
#: describe no material and make ``lam_perp`` overflow (``nu = 1600`` did).
NU_RANGE = (0.0, 10.0)
#: Allowed stretches ``lam_par`` and ``lam_perp``: a length ratio beyond 1e4 either way
#: is no material (LCEs stay within about [0.3, 4]); the bound keeps every derived
#: length (pyramid heights, ...) finite and meaningful.
STRETCH_RANGE = (1e-4, 1e4)


@dataclass(frozen=True)
class Material:
    """Stretches of a stimulated patch.

    Parameters
    ----------
    lam_par : float
        Stretch along the director (dimensionless, > 0).  ``< 1`` contracts;
        ``> 1`` (an expansion) is allowed where a compatible angle exists.
    nu : float
        Exponent of the perpendicular stretch, ``lam_perp = lam_par**(-nu)``
        (dimensionless; 1/2 for a volume-conserving LCE, ~2 for photo-glasses,
        0 for barromorphs).

    Raises
    ------
    MaterialError
        If a value is not a finite number, ``lam_par`` or ``lam_perp`` is outside
        :data:`STRETCH_RANGE`, or ``nu`` is outside :data:`NU_RANGE` (``nu < 0`` puts
        both stretches on the same side of 1: no compatible interface).
    """

    lam_par: float
    nu: float = NU_LCE

    def __post_init__(self) -> None:
        lam, nu = self.lam_par, self.nu
        s_lo, s_hi = STRETCH_RANGE
        nu_lo, nu_hi = NU_RANGE
        for name, value in (("lambda_par", lam), ("nu", nu)):
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value)):
                raise MaterialError(f"{name}={value!r} is not a finite number")
        if not s_lo <= lam <= s_hi:
            raise MaterialError(f"lambda_par={lam!r} must be in [{s_lo:g}, {s_hi:g}] "
                                "(> 0; a stretch beyond 1e4 either way is no material)")
        if nu < nu_lo:
            raise MaterialError(
                f"nu={nu!r} must be in [{nu_lo:g}, {nu_hi:g}] (nu < 0 puts both stretches "
                "on the same side of 1: no compatible interface exists)")
        if nu > nu_hi:
            raise MaterialError(
                f"nu={nu!r} must be in [{nu_lo:g}, {nu_hi:g}], the physical range (0 "
                "barromorph, 0.5 LCE, ~2 photo-glass)")
        lam_perp = math.exp(-nu * math.log(lam))
        if not s_lo <= lam_perp <= s_hi:
            raise MaterialError(
                f"lambda_par={lam!r} with nu={nu!r} gives lambda_perp={lam_perp:.3g}, outside "
                f"the physical range [{s_lo:g}, {s_hi:g}] of a stretch; use a smaller nu or "
                "a lambda_par nearer 1")
        object.__setattr__(self, "lam_par", float(lam))
        object.__setattr__(self, "nu", float(nu))

    # -- stretches -------------------------------------------------------------
    @property
    def log_lam_par(self) -> float:
        """``L = ln(lam_par)``; ``lam_par - 1`` is exact in floating point near 1."""
        return math.log1p(self.lam_par - 1.0)

    @property
    def lam_perp(self) -> float:
        """Perpendicular stretch ``lam_par**(-nu)`` (docs/physics.md §1)."""
        return math.exp(-self.nu * self.log_lam_par)

    @property
    def one_minus_lam_par_sq(self) -> float:
        """``1 - lam_par**2`` without cancellation."""
        return -math.expm1(2.0 * self.log_lam_par)

    @property
    def lam_perp_sq_minus_one(self) -> float:
        """``lam_perp**2 - 1`` without cancellation."""
        return math.expm1(-2.0 * self.nu * self.log_lam_par)

    # -- compatible angle (paper eq. 1) -----------------------------------------
    def _angle_legs(self) -> tuple[float, float]:
        """(sin-like, cos-like) legs whose atan2 is theta; both >= 0."""
        a, b = self.one_minus_lam_par_sq, self.lam_perp_sq_minus_one
        if a == 0.0 and b == 0.0:
            # lam_par == 1: the limit gamma -> 1/sqrt(nu) (docs/physics.md §2.1)
            return 1.0, math.sqrt(self.nu)
        if a * b < 0.0:
            # Both stretches on the same side of 1.  Unreachable for nu >= 0 (validated
            # above) but kept so the rule of eq. 1 lives in one place.
            raise MaterialError(
                f"lambda_par={self.lam_par!r} with nu={self.nu!r} gives lambda_perp="
                f"{self.lam_perp:.6g}: both stretches on the same side of 1, "
                "no compatible interface angle exists"
            )
        return math.sqrt(abs(a)), math.sqrt(abs(b))

    @property
    def gamma(self) -> float:
        """``tan(theta) = sqrt((1 - lam_par**2)/(lam_perp**2 - 1))``; ``inf`` for nu = 0."""
        s, c = self._angle_legs()
        return math.inf if c == 0.0 else s / c

    @property
    def theta_rad(self) -> float:
        """Compatible angle to the director, in (0, pi/2], rad (paper eq. 1)."""
        s, c = self._angle_legs()
        return math.atan2(s, c)

    @property
    def theta_deg(self) -> float:
        return math.degrees(self.theta_rad)

    def compatible_directions(self) -> np.ndarray:
        """Unit vectors at +theta, pi - theta, pi + theta, -theta to the director.

        Returns ``(4, 2) float64`` in the director frame, ordered counter-clockwise.
        """
        th = self.theta_rad
        c, s = math.cos(th), math.sin(th)
        return np.array([[c, s], [-c, s], [-c, -s], [c, -s]])

    # -- length of an interface ---------------------------------------------------
    def length_ratio_sq_minus_one(self, vectors: np.ndarray) -> np.ndarray:
        """``(dl_A/dl)**2 - 1`` for interface vectors in the director frame.

        ``dl_A**2 = lam_par**2 dx**2 + lam_perp**2 dy**2`` (paper, before eq. 1).

        Parameters
        ----------
        vectors : (N, 2) float64
            Segment vectors (mm) in the director frame (x along the director).
        """
        v = np.asarray(vectors, dtype=float).reshape(-1, 2)
        n2 = np.einsum("ij,ij->i", v, v)
        with np.errstate(invalid="ignore", divide="ignore"):
            c2 = v[:, 0] ** 2 / n2
            s2 = v[:, 1] ** 2 / n2
        return math.expm1(2 * self.log_lam_par) * c2 + self.lam_perp_sq_minus_one * s2

    def length_mismatch(self, vectors: np.ndarray) -> np.ndarray:
        """Relative length mismatch ``|dl_A/dl - 1|`` of interface vectors.

        Evaluated as ``|x| / (sqrt(1 + x) + 1)`` with ``x = (dl_A/dl)**2 - 1`` so a
        compatible segment gives a value at rounding level, not 1e-8.
        """
        x = self.length_ratio_sq_minus_one(vectors)
        return np.abs(x) / (np.sqrt(1.0 + x) + 1.0)

    # -- tips (docs/physics.md §3) --------------------------------------------------
    def sector_angle_change(self, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
        """Change of the angle of lit sectors from direction u1 counter-clockwise to u2.

        Maps both edges through ``diag(lam_par, lam_perp)`` (director frame) and
        returns ``angle(A u1, A u2) - angle(u1, u2)`` in rad, each angle in [0, 2 pi).
        This is the independent, geometric route to the tip deficits below.

        Parameters
        ----------
        u1, u2 : (N, 2) float64
            Edge directions (any length) in the director frame.
        """
        u1 = np.asarray(u1, float).reshape(-1, 2)
        u2 = np.asarray(u2, float).reshape(-1, 2)
        scale = np.array([self.lam_par, self.lam_perp])

        def ccw(a, b):
            ang = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b))
            return np.mod(ang, 2 * np.pi)

        return ccw(u1 * scale, u2 * scale) - ccw(u1, u2)

    @property
    def cone_deficit_rad(self) -> float:
        """Total angular deficit of the four-wedge cone, rad (docs/physics.md §3.1).

        ``Omega = 4 (arctan(gamma lam_perp/lam_par) - arctan(gamma))`` -- the paper's
        printed cone formula inverts the stretch ratio and halves the total.  Written
        as one ``atan2`` of ``tan(a - b)``'s legs so it does not cancel near
        ``lam_par = 1`` and is finite at ``gamma = inf`` (nu = 0 gives 0).
        """
        th = self.theta_rad
        L = self.log_lam_par
        ratio_minus_one = math.expm1(-(1.0 + self.nu) * L)  # lam_perp/lam_par - 1
        ratio = 1.0 + ratio_minus_one
        s, c = math.sin(th), math.cos(th)
        return 4.0 * math.atan2(s * c * ratio_minus_one, c * c + s * s * ratio)

    @property
    def pyramid_slope(self) -> float:
        """``s = sqrt(1 - lam_par**2)``: the fold slope of the isometric pyramid."""
        return math.sqrt(abs(self.one_minus_lam_par_sq))

    def describe(self) -> dict:
        """Plain numbers for reports (angles in degrees and radians)."""
        return {
            "lambda_par": self.lam_par,
            "nu": self.nu,
            "lambda_perp": self.lam_perp,
            "gamma": self.gamma,
            "theta_rad": self.theta_rad,
            "theta_deg": self.theta_deg,
            "omega_rad": self.cone_deficit_rad,
            "omega_deg": math.degrees(self.cone_deficit_rad),
        }
