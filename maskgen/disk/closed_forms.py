"""Closed forms of ``R(rho)`` (eq. 6) for the standard targets: independent test routes.

Mostly ``nu = 1/2`` (paper eqs 8-14, corrected in docs/physics.md §4.4); where the
integral of ``psi**nu`` is elementary for other ``nu`` it is given too.  With
``lambda_par = psi/R`` (eq. 7) they fix the whole design.  Every function is
vectorised over ``rho`` (mm) and returns ``R`` (mm).

Elliptic integrals of parameter ``m = 2 > 1`` (scipy's ``ellipeinc`` only takes
``m <= 1``) go through the reciprocal-modulus transformation, and the imaginary
argument of the reconstructed eq. 13 through Jacobi's imaginary transformation
(DLMF 19.7.7), which makes it real.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import ellipeinc, ellipkinc, gamma

from maskgen.errors import DesignError

#: Taylor coefficients: int_0^x sqrt(sin u) du = x**1.5 * sum_k C_k x**(2k)  (exact rationals).
_SQRT_SIN_SERIES = np.array([
    2 / 3, -1 / 42, 1 / 7920, -1 / 181440, -67 / 275788800, -1 / 65286144,
    -64397 / 62768369664000, -113249 / 1556655567667200,
    -3679787 / 682919861944320000, -810304169 / 1961892179393642496000,
])
#: Below this x the series (error < 1e-17 relative) replaces the cancelling closed form.
_SERIES_BELOW = 0.5
#: E(pi/4 | 2) = Gamma(3/4)**2 / sqrt(2 pi): the constant of eq. 9.
E_QUARTER_PI_M2 = gamma(0.75) ** 2 / math.sqrt(2 * math.pi)


def ellipeinc_m_gt_1(phi, m: float) -> np.ndarray:
    """Incomplete elliptic integral of the 2nd kind ``E(phi | m)`` for ``m > 1``.

    ``E(phi|m) = int_0^phi sqrt(1 - m sin(u)**2) du`` is real for
    ``|sin phi| <= 1/sqrt(m)``; reciprocal-modulus transformation::

        E(phi|m) = sqrt(m) E(beta|1/m) - (m - 1)/sqrt(m) F(beta|1/m),  sin beta = sqrt(m) sin phi
    """
    phi = np.asarray(phi, float)
    root = math.sqrt(m)
    sin_beta = root * np.sin(phi)
    if np.any(np.abs(sin_beta) > 1 + 1e-15):
        worst = float(np.max(np.abs(np.sin(phi))))
        raise DesignError(f"E(phi|m={m}) is complex for |sin phi| > 1/sqrt(m) = {1 / root:.6g}; "
                          f"got |sin phi| up to {worst:.6g}")
    beta = np.arcsin(np.clip(sin_beta, -1.0, 1.0))
    return root * ellipeinc(beta, 1 / m) - (m - 1) / root * ellipkinc(beta, 1 / m)


def sqrt_sin_integral(x) -> np.ndarray:
    """``S(x) = int_0^x sqrt(sin u) du`` for ``0 <= x <= pi``.

    ``S(x) = 2 [E(pi/4|2) - E((pi - 2x)/4 | 2)]`` (the substitution ``u = pi/2 - 2 phi``
    of eq. 9); below x = 0.5 the series ``(2/3)x^(3/2) - x^(7/2)/42 + x^(11/2)/7920 ...``
    since the difference of elliptic integrals loses digits like ``x**-1.5``.
    """
    x = np.asarray(x, float)
    if x.size and not (np.all(np.isfinite(x)) and x.min() >= 0 and x.max() <= math.pi * (1 + 1e-12)):
        raise DesignError(f"x in [{x.min():.6g}, {x.max():.6g}] must lie in [0, pi]: "
                          "int_0^x sqrt(sin u) du is real only there")
    x = np.clip(x, 0.0, math.pi)  # the tolerance above is rounding of rho / A
    closed = 2.0 * (E_QUARTER_PI_M2 - ellipeinc_m_gt_1((math.pi - 2.0 * x) / 4.0, 2.0))
    xs = np.minimum(x, _SERIES_BELOW)
    series = xs ** 1.5 * np.polynomial.polynomial.polyval(xs * xs, _SQRT_SIN_SERIES)
    return np.where(x < _SERIES_BELOW, series, closed)


def sqrt_cosh_integral(y) -> np.ndarray:
    """``C(y) = int_0^y sqrt(cosh v) dv`` (real form of ``-2i E(iy/2 | 2)``).

    Jacobi's imaginary transformation with ``m' = 1 - m = -1``, ``tan t = sinh(y/2)``::

        C(y) = 2 [F(t|-1) - E(t|-1) + sinh(y/2) sqrt(1 + tanh(y/2)**2)]
    """
    y = np.asarray(y, float)
    half = y / 2.0
    t = np.arctan(np.sinh(half))
    return 2.0 * (ellipkinc(t, -1.0) - ellipeinc(t, -1.0)
                  + np.sinh(half) * np.sqrt(1.0 + np.tanh(half) ** 2))


def sphere_R(rho, curvature_radius: float) -> np.ndarray:
    """Spherical cap ``psi = A sin(rho/A)``, ``nu = 1/2``, c = 0 (paper eq. 9).

    ``R = 3^(2/3) A (Gamma(3/4)^2/sqrt(2 pi) - E((pi - 2 rho/A)/4 | 2))^(2/3)``,
    i.e. ``R^(3/2) = (3/2) A^(3/2) S(rho/A)``; valid up to the far pole ``rho = pi A``.
    """
    a = float(curvature_radius)
    if not (math.isfinite(a) and a > 0):
        raise DesignError(f"curvature_radius={curvature_radius!r} must be a finite number > 0 mm")
    rho = np.asarray(rho, float)
    if rho.size and not (np.all(np.isfinite(rho)) and rho.min() >= 0
                         and rho.max() <= math.pi * a * (1 + 1e-12)):
        raise DesignError(f"rho in [{rho.min():.6g}, {rho.max():.6g}] mm must lie in [0, pi A] = "
                          f"[0, {math.pi * a:.6g}] mm (the cap ends at the far pole)")
    return (1.5 * sqrt_sin_integral(rho / a)) ** (2 / 3) * a


def _t_minus_sin(t) -> np.ndarray:
    """``t - sin t`` without cancellation for small ``t`` (series below 0.5)."""
    t = np.asarray(t, float)
    ts = np.minimum(t, 0.5)
    k = np.arange(1, 9)
    coeff = (-1.0) ** (k + 1) / np.array([math.factorial(2 * j + 1) for j in k])
    series = ts ** 3 * np.polynomial.polynomial.polyval(ts * ts, coeff)
    return np.where(t < 0.5, series, t - np.sin(t))


def sphere_R_integer_nu(rho, curvature_radius: float, nu: int) -> np.ndarray:
    """Spherical cap for ``nu`` in {0, 1, 2} (elementary integrals of ``sin**nu``).

    ``nu = 0``: ``R = rho``; ``nu = 1``: ``R = 2A sin(rho/2A)`` (Lambert's equal-area
    map); ``nu = 2``: ``R^3 = 3A^3 (x/2 - sin(2x)/4)``, ``x = rho/A``.
    """
    a = float(curvature_radius)
    x = np.asarray(rho, float) / a
    if nu == 0:
        return x * a
    if nu == 1:
        return 2 * a * np.sin(x / 2)
    if nu == 2:
        return a * np.cbrt(0.75 * _t_minus_sin(2 * x))
    raise DesignError(f"nu={nu!r} must be 0, 1 or 2 (other nu: sphere_R for 1/2, or the quadrature)")


def cone_R(rho, sin_alpha: float, nu: float = 0.5) -> np.ndarray:
    """Uniform cone ``psi = rho sin(alpha)``: ``R = rho sin(alpha)**(nu/(1+nu))``.

    So ``lambda_par = sin(alpha)**(1/(1+nu))`` everywhere: ``sin(alpha) = lambda_par**(1+nu)``
    (docs/physics.md §4.4; paper, before eq. 9).
    """
    return np.asarray(rho, float) * sin_alpha ** (nu / (1 + nu))


def truncated_cone_R(rho, inner_radius: float, sin_alpha: float, nu: float = 0.5) -> np.ndarray:
    """Truncated cone ``psi = R_i + rho sin(alpha)``, inner rim fixed, any ``nu``.

    ``R^(1+nu) = R_i^(1+nu) + (psi^(1+nu) - R_i^(1+nu)) / sin(alpha)``, evaluated as
    ``R_i^(1+nu) [1 + expm1((1+nu) log1p(rho sin(alpha)/R_i)) / sin(alpha)]`` so that
    ``sin(alpha) -> 0`` (the cylinder) does not cancel (the ``csc(alpha)`` hazard).
    """
    ri, s = float(inner_radius), float(sin_alpha)
    rho = np.asarray(rho, float)
    p = 1 + nu
    growth = np.expm1(p * np.log1p(rho * s / ri)) / s if s > 0 else p * rho / ri
    return ri * (1 + growth) ** (1 / p)


def truncated_cone_R_printed(rho, inner_radius: float, sin_alpha: float) -> np.ndarray:
    """The paper's printed truncated-cone formula (``nu = 1/2``, correct, docs/physics.md §4.4).

    ``R = ((rho + csc(alpha) R_i) sqrt(psi) - (csc(alpha) - 1) R_i^(3/2))^(2/3)``; it
    cancels as ``alpha -> 0``: prefer :func:`truncated_cone_R`.
    """
    ri = float(inner_radius)
    csc = 1 / float(sin_alpha)
    rho = np.asarray(rho, float)
    psi = ri + rho * sin_alpha
    return ((rho + csc * ri) * np.sqrt(psi) - (csc - 1) * ri ** 1.5) ** (2 / 3)


def cylinder_R(rho, inner_radius: float, nu: float = 0.5) -> np.ndarray:
    """Cylinder ``psi = R_i``, inner rim fixed (paper eqs 11-12 corrected).

    ``R = (R_i^(3/2) + (3/2) sqrt(R_i) rho)^(2/3)`` for ``nu = 1/2``, generally
    ``R^(1+nu) = R_i^(1+nu) + (1+nu) R_i^nu rho``; ``lambda_par = R_i/R``.
    """
    ri = float(inner_radius)
    p = 1 + nu
    return ri * (1 + p * np.asarray(rho, float) / ri) ** (1 / p)


def negative_k_R(rho, inner_radius: float, curvature_radius: float) -> np.ndarray:
    """Constant negative K, ``psi = R_i cosh(rho/A)``, inner rim fixed, ``nu = 1/2``.

    Reconstructed eq. 13, ``R = R_i^(1/3) [R_i - 3iA E(i rho/(2A) | 2)]^(2/3)``, whose
    bracket is real: ``R_i + (3/2) A C(rho/A)`` with :func:`sqrt_cosh_integral`.  Eq. 14
    reads ``lambda_par = R_i cosh(rho/A)/R``.
    """
    ri, a = float(inner_radius), float(curvature_radius)
    bracket = ri + 1.5 * a * sqrt_cosh_integral(np.asarray(rho, float) / a)
    return ri ** (1 / 3) * bracket ** (2 / 3)


def negative_k_R_nu2(rho, inner_radius: float, curvature_radius: float) -> np.ndarray:
    """Constant negative K with ``nu = 2``: ``R^3 = R_i^3 + 3 R_i^2 A (y/2 + sinh(2y)/4)``."""
    ri, a = float(inner_radius), float(curvature_radius)
    y = np.asarray(rho, float) / a
    return np.cbrt(ri ** 3 + 3 * ri ** 2 * a * (y / 2 + np.sinh(2 * y) / 4))
