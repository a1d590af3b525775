"""The combined inverse lambda_par -> intensity -> grey level (docs/physics.md §6).

::

    lambda_par --material.intensity--> I (mW/cm²) --response.grey--> g --round--> level
        ^                                                                     |
        +-------- material.lambda_par <-- response.intensity <----------------+
                        (delivered lambda_par; minus requested = quantisation error)

The deliverable range is the material curve over the intensities both the material
calibration and the projector cover.  Without a projector calibration the response is
:class:`~maskgen.calibration.response.LinearResponse` with full scale at the top of the
material's calibrated range (issue 3, item 5).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from maskgen.calibration import _fitting as fit
from maskgen.calibration.material import MaterialCalibration
from maskgen.calibration.projector import ProjectorCalibration
from maskgen.calibration.response import LinearResponse, ProjectorResponse, check_bits, quantise
from maskgen.errors import CalibrationError


@dataclass(frozen=True, eq=False)
class GreyLevels:
    """Grey levels for requested lambda_par values, with what they actually deliver.

    Attributes
    ----------
    grey : ndarray of int64, shape of the request
        Integer grey levels at ``bits``.
    bits : int
        8 or 16.
    grey_exact : ndarray of float64
        The unrounded grey level of the exact inverse.
    intensity_mw_cm2 : ndarray of float64
        Exact intensity for the requested lambda_par, mW/cm².
    lambda_requested, lambda_delivered : ndarray of float64
        Requested lambda_par and the one the rounded grey level gives.
    lambda_error : ndarray of float64
        ``lambda_delivered - lambda_requested`` (quantisation error).
    """

    grey: np.ndarray
    bits: int
    grey_exact: np.ndarray
    intensity_mw_cm2: np.ndarray
    lambda_requested: np.ndarray
    lambda_delivered: np.ndarray
    lambda_error: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "grey", fit.frozen_array(self.grey, np.int64))
        for name in ("grey_exact", "intensity_mw_cm2", "lambda_requested", "lambda_delivered",
                     "lambda_error"):
            object.__setattr__(self, name, fit.frozen_array(getattr(self, name)))

    @property
    def max_abs_lambda_error(self) -> float:
        """Largest ``|lambda_error|`` (0 for an empty request)."""
        return float(np.max(np.abs(self.lambda_error), initial=0.0))

    def as_image(self) -> np.ndarray:
        """``grey`` as ``uint8`` or ``uint16`` for a PNG writer."""
        return self.grey.astype(np.uint8 if self.bits == 8 else np.uint16)


@dataclass(frozen=True, eq=False)
class Calibration:
    """Material curve plus optional projector response: one calibration file.

    Either part may be missing while a file is being built (``maskgen calibrate
    projector`` before ``material``); the chain methods need the material part.

    Parameters
    ----------
    material : MaterialCalibration or None
    projector : ProjectorCalibration or None
    """

    material: MaterialCalibration | None = None
    projector: ProjectorCalibration | None = None

    def __post_init__(self) -> None:
        if self.material is None and self.projector is None:
            raise CalibrationError(
                "a calibration needs a material curve, a projector response, or both")
        for name, kind in (("material", MaterialCalibration), ("projector", ProjectorCalibration)):
            part = getattr(self, name)
            if part is not None and not isinstance(part, kind):
                raise CalibrationError(f"{name}={type(part).__name__} must be a {kind.__name__}")
        if self.material is not None and self.projector is not None:
            self.intensity_domain_mw_cm2  # refuse disjoint ranges now, not at first use

    @property
    def warnings(self) -> tuple[str, ...]:
        """What every design made with this calibration must repeat (e.g. a non-monotone
        curve accepted with ``allow_non_monotone``), material part first."""
        return tuple(w for part in (self.material, self.projector) if part is not None
                     for w in part.warnings)

    def with_material(self, material: MaterialCalibration) -> "Calibration":
        return replace(self, material=material)

    def _material(self) -> MaterialCalibration:
        if self.material is None:
            raise CalibrationError("this calibration has no material curve; add one with "
                                   "'maskgen calibrate material'")
        return self.material

    @property
    def response(self) -> ProjectorResponse:
        """The projector calibration, or a linear response with full scale at I_max."""
        if self.projector is not None:
            return self.projector
        return LinearResponse(self._material().domain_mw_cm2[1])

    @property
    def intensity_domain_mw_cm2(self) -> tuple[float, float]:
        """Intensities both the material curve and the light source cover, mW/cm²."""
        m_lo, m_hi = self._material().domain_mw_cm2
        p_lo, p_hi = self.response.intensity_range_mw_cm2
        lo, hi = max(m_lo, p_lo), min(m_hi, p_hi)
        if lo >= hi:
            raise CalibrationError(
                f"the projector delivers [{p_lo:.6g}, {p_hi:.6g}] mW/cm2, which does not overlap "
                f"the material's calibrated domain [{m_lo:.6g}, {m_hi:.6g}] mW/cm2")
        return lo, hi

    @property
    def lambda_range(self) -> tuple[float, float]:
        """Deliverable ``(lambda_min, lambda_max)``: the material curve over the common domain."""
        lo, hi = self.intensity_domain_mw_cm2
        m = self._material()
        return float(m.lambda_par(hi)), float(m.lambda_par(lo))

    def _check_lambda(self, lambda_par) -> tuple[np.ndarray, bool]:
        arr, scalar = fit.as_float_array(lambda_par, "lambda_par")
        lo, hi = self.intensity_domain_mw_cm2
        source = "projector" if self.projector is not None else "linear grey response"
        context = f" (material curve over [{lo:.6g}, {hi:.6g}] mW/cm2 with the {source})"
        arr = fit.check_in_range(arr, *self.lambda_range, "lambda_par", "",
                                 "the deliverable range", context)
        return arr, scalar

    def lambda_to_intensity(self, lambda_par):
        """Exact intensity (mW/cm²) for lambda_par (dimensionless) in :attr:`lambda_range`.

        Raises
        ------
        CalibrationError
            For lambda_par outside the deliverable range, naming the value and range.
        """
        arr, scalar = self._check_lambda(lambda_par)
        lo, hi = self.intensity_domain_mw_cm2
        return fit.shaped(np.clip(self._material().intensity(arr), lo, hi), scalar)

    def intensity_to_lambda(self, intensity_mw_cm2):
        """lambda_par delivered by intensities (mW/cm²) in :attr:`intensity_domain_mw_cm2`."""
        arr, scalar = fit.as_float_array(intensity_mw_cm2, "intensity_mw_cm2")
        arr = fit.check_in_range(arr, *self.intensity_domain_mw_cm2, "intensity_mw_cm2", " mW/cm2",
                                 "the deliverable intensities")
        return fit.shaped(self._material().lambda_par(arr), scalar)

    def grey_range(self, bits: int = 8) -> tuple[float, float]:
        """Grey levels (float, at ``bits``) spanning the deliverable intensities."""
        lo, hi = self.intensity_domain_mw_cm2
        response = self.response
        return float(response.grey(lo, bits)), float(response.grey(hi, bits))

    def lambda_to_grey(self, lambda_par, bits: int = 8) -> GreyLevels:
        """Grey levels for lambda_par values, with the quantisation error in lambda_par.

        Each exact grey level is rounded to the nearest integer; at the two ends of the
        range it is kept inside the deliverable grey range, so there the error can
        reach a full step instead of half of one.

        Parameters
        ----------
        lambda_par : float or array_like
            Requested stretches (dimensionless) in :attr:`lambda_range`.
        bits : {8, 16}
            Bit depth of the grey levels.

        Returns
        -------
        GreyLevels

        Raises
        ------
        CalibrationError
            For lambda_par outside the deliverable range or a bit depth other than 8 or 16.
        """
        bits = check_bits(bits)
        requested, _ = self._check_lambda(lambda_par)
        intensity = self.lambda_to_intensity(requested)
        grey_exact = np.asarray(self.response.grey(intensity, bits), dtype=float)
        levels = quantise(grey_exact, *self.grey_range(bits))
        delivered = self.grey_to_lambda(levels, bits)
        return GreyLevels(levels, bits, grey_exact, np.asarray(intensity, float), requested,
                          np.asarray(delivered, float), np.asarray(delivered, float) - requested)

    def grey_to_lambda(self, grey, bits: int = 8):
        """lambda_par delivered by grey levels (integer or float, at ``bits``).

        Levels must lie in :meth:`grey_range` (within 1e-9 of a level, so the integer
        ends :meth:`lambda_to_grey` produces are accepted); their intensities are
        clamped to the deliverable domain, which only moves them by float noise.
        """
        bits = check_bits(bits)
        arr, scalar = fit.as_float_array(grey, "grey")
        g_lo, g_hi = self.grey_range(bits)
        arr = fit.check_in_range(arr, g_lo - 1e-9, g_hi + 1e-9, "grey", "",
                                 f"the deliverable {bits}-bit grey levels")
        intensity = np.clip(self.response.intensity(arr, bits), *self.intensity_domain_mw_cm2)
        return fit.shaped(self._material().lambda_par(intensity), scalar)
