"""Material curve: intensity (mW/cm²) -> lambda_par, fitted and inverted exactly.

Contraction grows with intensity (docs/physics.md §6), so lambda_par falls
monotonically from ~1.  Two models are fitted to the same data:

* ``pchip`` (default): PCHIP through the binned means of the replicates, after
  isotonic regression removes wiggles within noise; monotone by construction and
  free of shape assumptions.
* ``hill``: the bounded parametric fit ::

      lambda_par(I) = 1 - delta * I**n / (i50**n + I**n)

  with ``0 < delta < 1`` (the saturated contraction), ``i50 > 0`` (mW/cm², half
  contraction) and ``n > 0`` (steepness), with 1-sigma uncertainties from the
  covariance of :func:`scipy.optimize.curve_fit`.

Data that reverse the trend by more than ``monotone_sigma`` combined standard errors
are refused.  Both models are evaluated and inverted only inside the calibrated domain
``[I_min, I_max]``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from maskgen.calibration import _fitting as fit
from maskgen.calibration.csvdata import MaterialData
from maskgen.calibration.hill import HILL_PARAMETERS, HillFit, fit_hill, hill_lambda, hill_slope
from maskgen.calibration.metadata import CalibrationMetadata
from maskgen.errors import CalibrationError

#: The Hill fit has 3 parameters; one more point is needed to estimate their uncertainty.
MIN_INTENSITIES = len(HILL_PARAMETERS) + 1


class MaterialModel(str, Enum):
    """Which fitted curve a calibration evaluates and inverts."""

    PCHIP = "pchip"
    HILL = "hill"


@dataclass(frozen=True, eq=False)
class PchipCurve:
    """Monotone PCHIP through the (isotonic) binned means.

    Attributes
    ----------
    knots_mw_cm2 : (B,) float64
        Bin intensities, increasing, mW/cm².
    knots_lambda_par : (B,) float64
        Isotonic binned means, non-increasing, dimensionless.
    quality : FitQuality
        Residuals, RMS and R² against the raw points.
    """

    knots_mw_cm2: np.ndarray
    knots_lambda_par: np.ndarray
    quality: fit.FitQuality
    _interp: object = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x = fit.frozen_array(self.knots_mw_cm2)
        y = fit.frozen_array(self.knots_lambda_par)
        if x.ndim != 1 or x.shape != y.shape or x.size < 2 or np.any(np.diff(x) <= 0):
            raise CalibrationError(
                "PCHIP knots need >= 2 increasing intensities with one lambda_par each")
        if np.any(np.diff(y) > 0):
            raise CalibrationError("PCHIP knot lambda_par values must be non-increasing")
        object.__setattr__(self, "knots_mw_cm2", x)
        object.__setattr__(self, "knots_lambda_par", y)
        object.__setattr__(self, "_interp", fit.pchip(x, y))

    def lambda_par(self, intensity_mw_cm2) -> np.ndarray:
        """The curve at intensities inside the knot range (mW/cm²), ``nan`` outside."""
        return self._interp(np.asarray(intensity_mw_cm2, float))

    def slope(self, intensity_mw_cm2) -> np.ndarray:
        """``d lambda_par / dI`` in 1/(mW/cm²)."""
        return self._interp.derivative()(np.asarray(intensity_mw_cm2, float))

    def intensity(self, lambda_par) -> np.ndarray:
        """Exact inverse inside the knot value range (smallest intensity on a plateau)."""
        return fit.invert_pchip(self._interp, self.knots_mw_cm2, self.knots_lambda_par,
                                lambda_par, increasing=False)


@dataclass(frozen=True, eq=False)
class MaterialCalibration:
    """A fitted material curve, evaluated and inverted inside its calibrated domain.

    Build one with :func:`fit_material`; change the model with :meth:`with_model`.

    Attributes
    ----------
    data : MaterialData
        The raw points.
    bins : Bins
        Replicates averaged per intensity (``x`` in mW/cm², ``mean`` = lambda_par).
    pchip : PchipCurve
    hill : HillFit
    model : MaterialModel
        The curve that :meth:`lambda_par` and :meth:`intensity` use.
    metadata : CalibrationMetadata
    intensity_tol_mw_cm2 : float
        Intensities closer than this were treated as replicates, mW/cm².
    monotone_sigma : float
        Reversals up to this many combined standard errors were accepted as noise.
    warnings : tuple of str
        What a user of this curve must be told: non-monotone data accepted with
        ``allow_non_monotone`` (stored in the calibration file, repeated by every design).
    """

    data: MaterialData
    bins: fit.Bins
    pchip: PchipCurve
    hill: HillFit
    model: MaterialModel = MaterialModel.PCHIP
    metadata: CalibrationMetadata = CalibrationMetadata()
    intensity_tol_mw_cm2: float = 0.0
    monotone_sigma: float = 3.0
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", _model(self.model))
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))
        if not np.array_equal(self.pchip.knots_mw_cm2, self.bins.x):
            raise CalibrationError("PCHIP knots must sit at the bin intensities")
        if self.model is MaterialModel.HILL and not self.hill.success:
            raise CalibrationError(f"the Hill model cannot be used: {self.hill.message}")

    def with_model(self, model: MaterialModel | str) -> "MaterialCalibration":
        """A copy evaluating ``model`` (``"pchip"`` or ``"hill"``)."""
        return replace(self, model=_model(model))

    @property
    def domain_mw_cm2(self) -> tuple[float, float]:
        """Calibrated intensity range ``(I_min, I_max)``, mW/cm²."""
        return float(self.bins.x[0]), float(self.bins.x[-1])

    @property
    def lambda_range(self) -> tuple[float, float]:
        """Deliverable ``(lambda_min, lambda_max)``: the model at ``I_max`` and ``I_min``."""
        lo, hi = self.domain_mw_cm2
        return float(self._curve(np.array(hi))), float(self._curve(np.array(lo)))

    @property
    def quality(self) -> fit.FitQuality:
        """Fit quality of the chosen model."""
        return self.pchip.quality if self.model is MaterialModel.PCHIP else self.hill.quality

    def summary(self) -> str:
        """A few lines for a terminal: domain, lambda range, both fits, noise."""
        lo, hi = self.domain_mw_cm2
        lam_min, lam_max = self.lambda_range
        h, b = self.hill, self.bins
        hill = (f"delta={h.delta:.5g}+-{h.stderr[0]:.2g} i50={h.i50_mw_cm2:.5g}+-{h.stderr[1]:.2g} "
                f"mW/cm2 n={h.n:.4g}+-{h.stderr[2]:.2g} R2={h.quality.r_squared:.5f} "
                f"rms={h.quality.rms:.3g}"
                + ("" if h.status == 0 else f" ({h.message})") if h.success else h.message)
        return "\n".join([
            f"material {self.data.source}: {self.data.lambda_par.size} points in {b.x.size} "
            f"intensities, domain [{lo:.6g}, {hi:.6g}] mW/cm2, model {self.model.value}",
            f"  lambda_par range [{lam_min:.6g}, {lam_max:.6g}]; noise {b.noise_std:.3g} "
            f"({b.noise_source})",
            f"  pchip: R2={self.pchip.quality.r_squared:.5f} rms={self.pchip.quality.rms:.3g}",
            f"  hill:  {hill}",
            *(f"  warning: {w}" for w in self.warnings),
        ])

    def _curve(self, intensity: np.ndarray) -> np.ndarray:
        if self.model is MaterialModel.PCHIP:
            return self.pchip.lambda_par(intensity)
        return self.hill.lambda_par(intensity)

    def lambda_par(self, intensity_mw_cm2):
        """lambda_par (dimensionless) at intensities in the calibrated domain (mW/cm²).

        Raises
        ------
        CalibrationError
            If an intensity lies outside :attr:`domain_mw_cm2`.
        """
        arr, scalar = fit.as_float_array(intensity_mw_cm2, "intensity_mw_cm2")
        arr = fit.check_in_range(arr, *self.domain_mw_cm2, "intensity_mw_cm2", " mW/cm2",
                                 "the calibrated domain")
        return fit.shaped(self._curve(arr), scalar)

    def slope(self, intensity_mw_cm2):
        """``d lambda_par / dI`` of the chosen model, 1/(mW/cm²), inside the domain."""
        arr, scalar = fit.as_float_array(intensity_mw_cm2, "intensity_mw_cm2")
        arr = fit.check_in_range(arr, *self.domain_mw_cm2, "intensity_mw_cm2", " mW/cm2",
                                 "the calibrated domain")
        if self.model is MaterialModel.PCHIP:
            return fit.shaped(self.pchip.slope(arr), scalar)
        return fit.shaped(hill_slope(arr, *self.hill.params), scalar)

    def intensity(self, lambda_par):
        """Exact inverse: intensity (mW/cm²) giving ``lambda_par`` (to ~1e-15 in lambda_par).

        Where the curve is flat (a plateau of the isotonic means) the smallest such
        intensity is returned.

        Raises
        ------
        CalibrationError
            If ``lambda_par`` lies outside :attr:`lambda_range`.
        """
        arr, scalar = fit.as_float_array(lambda_par, "lambda_par")
        lam_min, lam_max = self.lambda_range
        lo, hi = self.domain_mw_cm2
        context = f" over its calibrated domain [{lo:.6g}, {hi:.6g}] mW/cm2"
        arr = fit.check_in_range(arr, lam_min, lam_max, "lambda_par", "",
                                 "the range this material delivers", context)
        if self.model is MaterialModel.PCHIP:
            return fit.shaped(self.pchip.intensity(arr), scalar)
        h = self.hill
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.clip((1.0 - arr) / h.delta, 0.0, 1.0)
            guess = h.i50_mw_cm2 * np.exp(np.log(s / (1.0 - s)) / h.n)  # closed form
        guess = np.nan_to_num(guess, nan=lo, posinf=hi, neginf=lo)
        out = fit.solve_increasing(lambda x: -hill_lambda(x, h.delta, h.i50_mw_cm2, h.n),
                                   lambda x: -hill_slope(x, h.delta, h.i50_mw_cm2, h.n),
                                   -arr, lo, hi, guess)
        return fit.shaped(out, scalar)


def _model(model) -> MaterialModel:
    try:
        return MaterialModel(model)
    except ValueError:
        raise CalibrationError(f"model={model!r} must be one of 'pchip', 'hill'") from None


def fit_material(data: MaterialData, *, model: MaterialModel | str = MaterialModel.PCHIP,
                 intensity_tol_mw_cm2: float | None = None, monotone_sigma: float = 3.0,
                 wavelength_nm: float | None = None, temperature_c: float | None = None,
                 exposure_s: float | None = None, date: str | None = None,
                 sample: str | None = None, anchor_unlit: bool = True,
                 allow_non_monotone: bool = False) -> MaterialCalibration:
    """Fit the material curve intensity -> lambda_par to lab data.

    Parameters
    ----------
    data : MaterialData
        Raw points (from :func:`~maskgen.calibration.csvdata.read_material_csv`).
    model : {"pchip", "hill"}
        Curve used for evaluation and inversion; both are fitted and reported.
    intensity_tol_mw_cm2 : float, optional
        Points whose intensities differ by at most this (mW/cm²) are replicates;
        default 1e-3 of the largest intensity.
    monotone_sigma : float
        Largest reversal of the trend accepted as noise, in combined standard errors
        of the two bin means (default 3).
    wavelength_nm, temperature_c, exposure_s, date, sample
        Measurement conditions (nm, °C, s, ISO date, text).  ``exposure_s`` and
        ``sample`` default to the data's own columns.
    allow_non_monotone : bool
        Accept data that are not monotone within their noise: the curve is still made
        monotone (isotonic regression) and the reason is kept in ``warnings``, which the
        calibration file stores and every design using it repeats.
    anchor_unlit : bool
        When the data include intensity 0, pin the PCHIP curve to lambda_par = 1 there:
        lambda_par is measured against the unlit sheet, so 1 is exact at zero stimulus
        and the scatter of the unlit replicates is measurement noise (without the pin a
        design needing lambda_par = 1, e.g. an unactuated rim, would be refused).

    Returns
    -------
    MaterialCalibration

    Raises
    ------
    CalibrationError
        Fewer than 4 distinct intensities (3 Hill parameters + 1), data that are
        non-monotone beyond noise, conflicting exposure times, or a Hill model asked
        for that could not be fitted.
    """
    model = _model(model)
    if exposure_s is not None and data.exposure_s is not None and exposure_s != data.exposure_s:
        raise CalibrationError(
            f"exposure_s={exposure_s!r} contradicts the data's exposure_s column "
            f"({data.exposure_s:g} s)")
    if sample is None and data.sample is not None:
        sample = ", ".join(dict.fromkeys(s for s in data.sample if s)) or None
    if exposure_s is None:
        exposure_s = data.exposure_s
    metadata = CalibrationMetadata(wavelength_nm, temperature_c, exposure_s, date, sample)
    intensity, lam = data.intensity_mw_cm2, data.lambda_par
    top = float(intensity.max())
    tol = 1e-3 * top if intensity_tol_mw_cm2 is None else float(intensity_tol_mw_cm2)
    if not (math.isfinite(tol) and tol >= 0):
        raise CalibrationError(
            f"intensity_tol_mw_cm2={intensity_tol_mw_cm2!r} must be a finite number >= 0")
    if not (math.isfinite(monotone_sigma) and monotone_sigma > 0):
        raise CalibrationError(f"monotone_sigma={monotone_sigma!r} must be a finite number > 0")
    x, mean, std, count = fit.bin_replicates(intensity, lam, tol)
    if x.size < MIN_INTENSITIES:
        raise CalibrationError(
            f"{data.source}: {x.size} distinct intensities; the Hill fit has "
            f"{len(HILL_PARAMETERS)} parameters and needs at least {MIN_INTENSITIES}")
    hill = fit_hill(intensity, lam, bins=(x, mean, count))
    noise, source = fit.estimate_noise(std, count, x, mean, data.source)
    sem = fit.standard_errors(std, count, noise)
    problem = fit.monotone_problem(x, mean, sem, noise, source, increasing=False,
                                   n_sigma=monotone_sigma, quantity=f"{data.source}: lambda_par",
                                   x_label="intensity_mw_cm2")
    warnings = fit.accept_non_monotone(problem, allow_non_monotone)
    knots = fit.isotonic(mean, fit.isotonic_weights(sem, mean), increasing=False)
    if anchor_unlit and x[0] <= tol:
        knots = np.minimum(knots, 1.0)
        knots[0] = 1.0
    # Points within the replicate tolerance of an end bin may sit just outside it.
    at_points = fit.pchip(x, knots)(np.clip(intensity, x[0], x[-1]))
    curve = PchipCurve(x, knots, fit.FitQuality.from_fit(lam, at_points, x.size))
    bins = fit.Bins(x, mean, std, sem, count, noise, source)
    return MaterialCalibration(data, bins, curve, hill, model, metadata, tol, float(monotone_sigma),
                               warnings)
