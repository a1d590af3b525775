"""Can the material make this design?  Checks with messages naming the radii concerned.

A design is feasible when the target embeds (``|psi'| <= 1``, docs/physics.md §4.3) and
the required stretch is a contraction the material delivers,
``lam_min <= lambda_par <= 1``.  Checks run on dense samples of the meridian (grid,
quadrature panel edges and a uniform sample) and report the sampled ranges of the
reference radius R (mm) where they fail.
"""
from __future__ import annotations

import numpy as np

from maskgen.disk._checks import runs
from maskgen.errors import DesignError

#: |psi'| above 1 + SLOPE_TOL has no embedding (rounding of exact slopes stays below).
SLOPE_TOL = 1e-12
#: lambda_par above 1 + LAMBDA_TOL is an expansion (eq. 7 rounds at the 1e-16 level).
LAMBDA_TOL = 1e-12


def check_design(target, rho: np.ndarray, R: np.ndarray, lam: np.ndarray,
                 lam_min: float, clip: bool) -> list[str]:
    """Raise :class:`DesignError` for an infeasible design, or return clip warnings.

    Parameters
    ----------
    target : Target
        The surface, for ``dpsi`` and its ``kind``.
    rho, R, lam : (N,) float64
        Sorted samples of arclength (mm), reference radius (mm) and ``lambda_par``.
    lam_min : float
        Smallest deliverable ``lambda_par``.
    clip : bool
        Turn the ``lambda_par`` range failures into warnings (a slope > 1 always raises).
    """
    kind = target.kind
    slope = np.abs(np.asarray(target.dpsi(rho), float))
    steep = slope > 1.0 + SLOPE_TOL
    if steep.any():
        first = float(R[np.argmax(steep)])
        raise DesignError(
            f"the {kind} target has |dpsi/drho| up to {slope[steep].max():.6g} > 1 (no "
            f"embedding) for R in {runs(R, steep)} mm (rho in {runs(rho, steep)} mm); use a "
            f"sheet radius below {first:.6g} mm")
    broken = ~np.isfinite(lam)
    if broken.any():
        raise DesignError(f"lambda_par is not finite for R in {runs(R, broken)} mm: the {kind} "
                          "target is not defined there")
    warnings = []
    over = lam > 1.0 + LAMBDA_TOL
    if over.any():
        message = (f"the {kind} target needs lambda_par up to {lam[over].max():.6g} > 1 (an "
                   f"expansion; the sheet only contracts) for R in {runs(R, over)} mm")
        if R[0] > 0 and over[0]:
            message += (f" (the hole's reference radius {R[0]:.6g} mm is below the inner rim's "
                        "actuated radius)")
        if not clip:
            raise DesignError(message + "; pass clip=True to clip lambda_par to 1")
        warnings.append(message + "; clipped to 1, so the shape differs from the target there")
    under = lam < lam_min
    if under.any():
        message = (f"the {kind} target needs lambda_par down to {lam[under].min():.6g} < "
                   f"lam_min={lam_min:g} for R in {runs(R, under)} mm (rho in "
                   f"{runs(rho, under)} mm)")
        if not clip:
            smaller = "" if under[0] else f"use a sheet radius below {R[np.argmax(under)]:.6g} mm, "
            raise DesignError(message + f"; lower lam_min if the material reaches it, {smaller}"
                              "or pass clip=True")
        warnings.append(message + f"; clipped to {lam_min:g}, so the shape differs from the "
                        "target there")
    return warnings
