"""What every target surface of revolution ``psi(rho)`` shares (docs/physics.md §4.1).

A target gives the distance from the axis ``psi`` (mm) as a function of the meridian
arclength ``rho`` (mm) from the pole (closed disk, ``psi(0) = 0``) or from the inner
rim (annulus, ``psi(0) > 0``)::

          axis
           |   psi(rho)
           |<--------->*  point at arclength rho along the meridian
           |          /
           |   rho   /
           *--------'      pole / inner rim: rho = 0

The surface is ``r(rho, theta) = (psi cos theta, psi sin theta, z(rho))`` with
``z = int_0^rho sqrt(1 - psi'**2)``; ``K = -psi''/psi`` (paper eq. 2).
"""
from __future__ import annotations

import math
from dataclasses import fields
from typing import ClassVar

import numpy as np

from maskgen.material import NU_LCE


class TargetBase:
    """Default behaviour; concrete targets are frozen dataclasses deriving from this."""

    kind: ClassVar[str] = ""

    def psi(self, rho):
        """Distance from the axis at arclength ``rho`` (mm -> mm), vectorised."""
        raise NotImplementedError

    def dpsi(self, rho):
        """``dpsi/drho`` (dimensionless), vectorised."""
        raise NotImplementedError

    def dz(self, rho):
        """``dz/drho = sqrt(1 - psi'**2)``, evaluated as ``sqrt((1 - psi')(1 + psi'))``.

        Targets override this with a form that keeps its digits where ``psi' -> 1``.
        """
        slope = np.asarray(self.dpsi(rho), dtype=float)
        return np.sqrt(np.clip((1.0 - slope) * (1.0 + slope), 0.0, None))

    @property
    def rho_limit(self) -> float:
        """Largest arclength on which ``psi`` is defined (mm); ``inf`` if unbounded."""
        return math.inf

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Arclengths (mm) where ``psi`` is not smooth (spline knots): panels start there."""
        return ()

    @property
    def psi0(self) -> float:
        """``psi(0)`` (mm): 0 for a closed disk, the actuated inner-rim radius of an annulus."""
        return float(self.psi(np.zeros(1))[0])

    @property
    def is_annulus(self) -> bool:
        return self.psi0 > 0.0

    def rho_max(self, radius: float, *, nu: float = NU_LCE, **rim) -> float:
        """Meridian length (mm) of the surface made from a sheet of reference ``radius`` (mm).

        The root of ``R(rho_max) = radius`` (eq. 6); ``rim`` takes the annulus options of
        :func:`maskgen.disk.reference.meridian_length` (``hole``, ``inner_lambda``,
        ``rim_radius``).
        """
        # Imported here: targets sit below the inverse design, which needs nothing from
        # this module but the duck-typed interface.
        from maskgen.disk.reference import meridian_length

        return meridian_length(self, radius, nu=nu, **rim)

    def describe(self) -> dict:
        """Plain parameters for reports (lengths in mm)."""
        out: dict = {"kind": self.kind}
        for f in fields(self):  # type: ignore[arg-type]
            if f.repr:
                value = getattr(self, f.name)
                out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out
