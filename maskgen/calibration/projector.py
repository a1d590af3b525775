"""Projector response: grey level -> intensity (mW/cm²), fitted and inverted exactly.

Two models are fitted to power-meter readings:

* ``table`` (default): monotone PCHIP through the binned readings (isotonic
  regression first), exact through the measurements;
* ``gamma``: ::

      I(g) = i_max * ((g - g0) / (g_max - g0))**gamma + offset     (g > g0)
      I(g) = offset                                                 (g <= g0)

  with ``g_max`` the full-scale grey of the measurement (255 for 8 bit).

Grey levels in the public methods are at a chosen bit depth (``bits`` = 8 or 16;
level ``2**bits - 1`` is full scale), converted from the measurement's own depth.
With no projector calibration, :class:`LinearResponse` is used: grey proportional
to intensity, full scale at a given intensity (the top of the material's range).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from maskgen.calibration import _fitting as fit
from maskgen.calibration.csvdata import ProjectorData
from maskgen.calibration.gamma import GAMMA_PARAMETERS, GammaFit, fit_gamma
from maskgen.calibration.metadata import CalibrationMetadata
from maskgen.calibration.response import MeasuredIn, check_bits, full_scale, quantise
from maskgen.calibration.response import measured_in as check_measured_in
from maskgen.errors import CalibrationError

MIN_GREYS = len(GAMMA_PARAMETERS) + 1


class ProjectorModel(str, Enum):
    """Which fitted projector curve a calibration evaluates and inverts."""

    TABLE = "table"
    GAMMA = "gamma"


@dataclass(frozen=True, eq=False)
class ProjectorTable:
    """Monotone PCHIP through the (isotonic) binned readings.

    Attributes
    ----------
    knots_grey : (B,) float64
        Grey levels, increasing, measurement scale.
    knots_intensity_mw_cm2 : (B,) float64
        Isotonic binned intensities, non-decreasing, mW/cm².
    quality : FitQuality
    """

    knots_grey: np.ndarray
    knots_intensity_mw_cm2: np.ndarray
    quality: fit.FitQuality
    _interp: object = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x = fit.frozen_array(self.knots_grey)
        y = fit.frozen_array(self.knots_intensity_mw_cm2)
        if x.ndim != 1 or x.shape != y.shape or x.size < 2 or np.any(np.diff(x) <= 0):
            raise CalibrationError(
                "projector table needs >= 2 increasing grey levels with one intensity each")
        if np.any(np.diff(y) < 0):
            raise CalibrationError("projector table intensities must be non-decreasing")
        object.__setattr__(self, "knots_grey", x)
        object.__setattr__(self, "knots_intensity_mw_cm2", y)
        object.__setattr__(self, "_interp", fit.pchip(x, y))

    def intensity(self, grey) -> np.ndarray:
        return self._interp(np.asarray(grey, float))

    def grey(self, intensity_mw_cm2) -> np.ndarray:
        return fit.invert_pchip(self._interp, self.knots_grey, self.knots_intensity_mw_cm2,
                                intensity_mw_cm2, increasing=True)


@dataclass(frozen=True, eq=False)
class ProjectorCalibration:
    """A fitted projector response, evaluated and inverted inside its measured grey range.

    Build one with :func:`fit_projector`.

    Attributes
    ----------
    data : ProjectorData
    bins : Bins
        Readings averaged per grey level (``x`` grey, ``mean`` mW/cm²).
    table : ProjectorTable
    gamma : GammaFit
    model : ProjectorModel
    bits : int
        Bit depth of the grey levels in ``data`` (8 or 16).
    metadata : CalibrationMetadata
    monotone_sigma : float
    measured_in : MeasuredIn
        Whether the readings were taken through the video input (``video``, the
        default) or in a DMD pattern mode (``patterns``); decides how
        ``maskgen frames`` may use the curve (see :mod:`maskgen.projector.dose`).
    warnings : tuple of str
        Non-monotone readings accepted with ``allow_non_monotone`` (stored, repeated by
        every design).
    """

    data: ProjectorData
    bins: fit.Bins
    table: ProjectorTable
    gamma: GammaFit
    model: ProjectorModel = ProjectorModel.TABLE
    bits: int = 8
    metadata: CalibrationMetadata = CalibrationMetadata()
    monotone_sigma: float = 3.0
    measured_in: MeasuredIn = MeasuredIn.VIDEO
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", _model(self.model))
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))
        object.__setattr__(self, "measured_in", check_measured_in(self.measured_in))
        object.__setattr__(self, "bits", check_bits(self.bits))
        if not np.array_equal(self.table.knots_grey, self.bins.x):
            raise CalibrationError("projector table knots must sit at the bin grey levels")
        if self.model is ProjectorModel.GAMMA and not self.gamma.success:
            raise CalibrationError(f"the gamma model cannot be used: {self.gamma.message}")

    def with_model(self, model: ProjectorModel | str) -> "ProjectorCalibration":
        """A copy evaluating ``model`` (``"table"`` or ``"gamma"``)."""
        return replace(self, model=_model(model))

    def _scale(self, bits: int) -> float:
        """Factor from grey at ``bits`` to the measurement's grey scale."""
        return full_scale(self.bits) / full_scale(bits)

    def grey_range(self, bits: int = 8) -> tuple[float, float]:
        """Measured grey range at bit depth ``bits``."""
        s = self._scale(bits)
        return float(self.bins.x[0] / s), float(self.bins.x[-1] / s)

    @property
    def quality(self) -> fit.FitQuality:
        return self.table.quality if self.model is ProjectorModel.TABLE else self.gamma.quality

    def summary(self) -> str:
        """A few lines for a terminal: grey and intensity ranges, both fits, noise."""
        g_lo, g_hi = self.grey_range(self.bits)
        i_lo, i_hi = self.intensity_range_mw_cm2
        g, b = self.gamma, self.bins
        gamma = (f"gamma={g.gamma:.4g}+-{g.stderr[1]:.2g} i_max={g.i_max_mw_cm2:.5g} mW/cm2 "
                 f"g0={g.g0:.3g} offset={g.offset_mw_cm2:.3g} mW/cm2 "
                 f"R2={g.quality.r_squared:.6f}"
                + ("" if g.status == 0 else f" ({g.message})") if g.success else g.message)
        return "\n".join([
            f"projector {self.data.source}: {self.data.grey.size} readings, {self.bits}-bit grey "
            f"[{g_lo:g}, {g_hi:g}] -> [{i_lo:.6g}, {i_hi:.6g}] mW/cm2, model {self.model.value}, "
            f"measured in {self.measured_in.value} mode",
            f"  noise {b.noise_std:.3g} mW/cm2 ({b.noise_source})",
            f"  table: R2={self.table.quality.r_squared:.6f}",
            f"  gamma: {gamma}",
            *(f"  warning: {w}" for w in self.warnings),
        ])

    def _curve(self, grey_measured: np.ndarray) -> np.ndarray:
        if self.model is ProjectorModel.TABLE:
            return self.table.intensity(grey_measured)
        return self.gamma.intensity(grey_measured)

    @property
    def intensity_range_mw_cm2(self) -> tuple[float, float]:
        """Deliverable intensities ``(I(g_lo), I(g_hi))`` over the measured grey range, mW/cm²."""
        return float(self._curve(self.bins.x[0])), float(self._curve(self.bins.x[-1]))

    def intensity(self, grey, bits: int = 8):
        """Intensity (mW/cm²) at grey levels of bit depth ``bits`` (float or integer).

        Raises
        ------
        CalibrationError
            If a grey level lies outside the measured range.
        """
        arr, scalar = fit.as_float_array(grey, "grey")
        arr = fit.check_in_range(arr, *self.grey_range(bits), "grey", "",
                                 f"the measured {bits}-bit range")
        return fit.shaped(self._curve(arr * self._scale(bits)), scalar)

    def grey(self, intensity_mw_cm2, bits: int = 8):
        """Exact inverse: the (non-integer) grey level at bit depth ``bits`` giving an intensity.

        On a flat stretch (black level) the smallest grey level is returned.

        Raises
        ------
        CalibrationError
            If an intensity lies outside :attr:`intensity_range_mw_cm2`.
        """
        arr, scalar = fit.as_float_array(intensity_mw_cm2, "intensity_mw_cm2")
        arr = fit.check_in_range(arr, *self.intensity_range_mw_cm2, "intensity_mw_cm2", " mW/cm2",
                                 "the range this projector delivers")
        g_lo, g_hi = self.bins.x[0], self.bins.x[-1]
        if self.model is ProjectorModel.TABLE:
            g = self.table.grey(arr)
        else:
            m = self.gamma
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.clip((arr - m.offset_mw_cm2) / m.i_max_mw_cm2, 0.0, None) ** (1.0 / m.gamma)
            # the closed form, polished below
            guess = np.where(arr > m.offset_mw_cm2, m.g0 + (m.g_max - m.g0) * u, g_lo)
            g = fit.solve_increasing(m.intensity, m.slope, arr, g_lo, g_hi, guess)
        return fit.shaped(g / self._scale(bits), scalar)

    def grey_level(self, intensity_mw_cm2, bits: int = 8):
        """Nearest integer grey level (int64) at bit depth ``bits`` within the measured range."""
        g = np.asarray(self.grey(intensity_mw_cm2, bits))
        return quantise(g, *self.grey_range(bits))


def _model(model) -> ProjectorModel:
    try:
        return ProjectorModel(model)
    except ValueError:
        raise CalibrationError(f"model={model!r} must be one of 'table', 'gamma'") from None


def fit_projector(data: ProjectorData, *, model: ProjectorModel | str = ProjectorModel.TABLE,
                  bits: int | None = None, monotone_sigma: float = 3.0,
                  wavelength_nm: float | None = None,
                  date: str | None = None,
                  measured_in: MeasuredIn | str = MeasuredIn.VIDEO,
                  allow_non_monotone: bool = False) -> ProjectorCalibration:
    """Fit the projector response grey -> intensity to power-meter readings.

    Parameters
    ----------
    data : ProjectorData
        Readings (from :func:`~maskgen.calibration.csvdata.read_projector_csv`).
    model : {"table", "gamma"}
        Curve used for evaluation and inversion; both are fitted and reported.
    bits : {8, 16}, optional
        Bit depth of the measured grey levels; default 8 if every grey is <= 255, else 16.
    monotone_sigma : float
        Largest reversal accepted as noise, in combined standard errors.
    wavelength_nm : float, optional
        Wavelength of the meter reading, nm.
    date : str, optional
        ISO date of the measurement.
    measured_in : {"video", "patterns"}
        How the levels were shown while the meter read them: grey frames through the
        video input, or a DMD pattern mode.
    allow_non_monotone : bool
        Accept readings that do not rise monotonically within their noise (made
        monotone, the reason kept in ``warnings``).

    Returns
    -------
    ProjectorCalibration

    Raises
    ------
    CalibrationError
        Fewer than 5 distinct grey levels (4 gamma parameters + 1), greys beyond full
        scale, all-dark readings, intensities that fall with grey beyond noise, a response
        that does not rise at all, or a full-on intensity below 1e-6 mW/cm^2.
    """
    model = _model(model)
    mode = check_measured_in(measured_in)
    metadata = CalibrationMetadata(wavelength_nm=wavelength_nm, date=date)
    grey, intensity = data.grey, data.intensity_mw_cm2
    if bits is None:
        bits = 8 if grey.max() <= 255 else 16
    g_max = full_scale(bits)
    if grey.max() > g_max:
        raise CalibrationError(
            f"{data.source}: grey={grey.max():g} is beyond the {bits}-bit full scale {g_max}")
    if not (math.isfinite(monotone_sigma) and monotone_sigma > 0):
        raise CalibrationError(f"monotone_sigma={monotone_sigma!r} must be a finite number > 0")
    if intensity.max() <= 0:
        raise CalibrationError(f"{data.source}: every intensity_mw_cm2 is 0; "
                               "the projector was never measured lit")
    x, mean, std, count = fit.bin_replicates(grey, intensity, 1e-6 * g_max)
    if x.size < MIN_GREYS:
        raise CalibrationError(
            f"{data.source}: {x.size} distinct grey levels; the gamma fit has "
            f"{len(GAMMA_PARAMETERS)} parameters and needs at least {MIN_GREYS}")
    gamma = fit_gamma(grey, intensity, float(g_max))
    noise, source = fit.estimate_noise(std, count, x, mean, data.source)
    sem = fit.standard_errors(std, count, noise)
    # a response that does not rise at all is refused as such (no flag accepts it), before
    # the finer question of reversals within noise
    knots = fit.isotonic(mean, fit.isotonic_weights(sem, mean), increasing=True)
    if not knots[-1] - knots[0] > 1e-9 * knots[-1]:
        raise CalibrationError(
            f"{data.source}: intensity_mw_cm2 does not rise with grey (monotone fit "
            f"{knots[0]:.6g} mW/cm2 at grey {x[0]:g}, {knots[-1]:.6g} at {x[-1]:g}); a response "
            "must increase from its black level to full on")
    problem = fit.monotone_problem(x, mean, sem, noise, source, increasing=True,
                                   n_sigma=monotone_sigma,
                                   quantity=f"{data.source}: intensity_mw_cm2", x_label="grey",
                                   unit=" mW/cm2")
    warnings = fit.accept_non_monotone(problem, allow_non_monotone)
    if knots[-1] < 1e-6:
        raise CalibrationError(f"{data.source}: the full-on intensity {knots[-1]:.6g} mW/cm2 is below "
                               "1e-06 mW/cm2 (1 nW/cm2): readings in W/cm2 or a dark meter?")
    at_points = fit.pchip(x, knots)(np.clip(grey, x[0], x[-1]))
    table = ProjectorTable(x, knots, fit.FitQuality.from_fit(intensity, at_points, x.size))
    bins = fit.Bins(x, mean, std, sem, count, noise, source)
    return ProjectorCalibration(data, bins, table, gamma, model, bits, metadata,
                                float(monotone_sigma), mode, warnings)
