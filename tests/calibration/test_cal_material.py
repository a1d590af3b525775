"""Material curve: recovery of a known curve, exact inverse, refusals."""
import numpy as np
import pytest

from maskgen.calibration import MaterialData, MaterialModel, fit_material
from maskgen.calibration.hill import hill_lambda, hill_slope
from maskgen.errors import CalibrationError

from tests.calibration.conftest import NOISE, TRUE_HILL, make_material


def test_hill_fit_recovers_known_parameters_within_three_sigma(material):
    h = material.hill
    assert h.success and h.status == 0, h.message
    z = (h.params - np.array(TRUE_HILL)) / h.stderr
    assert np.all(np.abs(z) < 3), z
    assert np.all(h.stderr > 0) and np.all(np.isfinite(h.stderr))
    assert h.quality.r_squared > 0.99
    assert h.quality.dof == material.data.lambda_par.size - 3


def test_stated_uncertainties_are_honest_over_many_seeds():
    z = np.array([(h.params - TRUE_HILL) / h.stderr
                  for h in (fit_material(make_material(seed)).hill for seed in range(100, 200))])
    within_1 = np.mean(np.abs(z) < 1, axis=0)
    within_2 = np.mean(np.abs(z) < 2, axis=0)
    assert np.all((within_1 > 0.55) & (within_1 < 0.82)), within_1
    assert np.all(within_2 > 0.88), within_2


def test_both_curves_lie_within_noise_of_the_truth(material):
    grid = np.linspace(*material.domain_mw_cm2, 1201)
    truth = hill_lambda(grid, *TRUE_HILL)
    assert np.max(np.abs(material.hill.lambda_par(grid) - truth)) < NOISE
    assert np.max(np.abs(material.pchip.lambda_par(grid) - truth)) < 2 * NOISE
    # the binned means are within 3 standard errors of the truth
    b = material.bins
    assert np.all(np.abs(b.mean - hill_lambda(b.x, *TRUE_HILL)) < 3 * b.sem)


def test_bins_average_replicates_with_standard_errors(material):
    b = material.bins
    np.testing.assert_array_equal(b.x, np.arange(0.0, 121.0, 10.0))
    np.testing.assert_array_equal(b.count, 3)
    assert b.noise_source == "replicates"
    assert 0.5 * NOISE < b.noise_std < 1.5 * NOISE
    np.testing.assert_allclose(b.sem, np.fmax(b.std, b.noise_std) / np.sqrt(3))
    assert np.all(np.diff(material.pchip.knots_lambda_par) <= 0)


def test_replicates_within_tolerance_share_a_bin():
    d = make_material()
    jitter = np.tile([0.0, 0.01, -0.01], d.intensity_mw_cm2.size // 3)
    m = fit_material(MaterialData(np.clip(d.intensity_mw_cm2 + jitter, 0, None), d.lambda_par),
                     intensity_tol_mw_cm2=0.05)
    assert m.bins.x.size == 13 and np.all(m.bins.count == 3)


def test_noise_without_replicates_comes_from_no_fit():
    # the scatter about neighbouring bins, not a monotone (Hill) fit's residuals
    m = fit_material(make_material(seed=3, replicates=1, intensities=np.arange(0.0, 121.0, 5.0)))
    assert m.bins.noise_source == "scatter about neighbouring bins"
    assert 0.5 * NOISE < m.bins.noise_std < 1.5 * NOISE
    np.testing.assert_allclose(m.bins.sem, m.bins.noise_std)


@pytest.mark.parametrize("model", ["pchip", "hill"])
def test_inverse_is_exact_inside_the_domain(material, model):
    m = material.with_model(model)
    lam = np.linspace(*m.lambda_range, 20001)
    intensity = m.intensity(lam)
    lo, hi = m.domain_mw_cm2
    assert np.all((intensity >= lo) & (intensity <= hi))
    assert np.max(np.abs(m.lambda_par(intensity) - lam)) < 1e-10
    assert isinstance(m.intensity(0.9), float)
    assert m.intensity(m.lambda_range[1]) == pytest.approx(lo, abs=1e-9)
    assert m.intensity(m.lambda_range[0]) == pytest.approx(hi, abs=1e-6)


def test_hill_forward_inverse_round_trip_and_slope(material):
    m = material.with_model(MaterialModel.HILL)
    intensity = np.linspace(1.0, 120.0, 500)
    np.testing.assert_allclose(m.intensity(m.lambda_par(intensity)), intensity, rtol=1e-9)
    h = m.hill
    step = 1e-5
    numeric = (hill_lambda(intensity + step, *h.params)
               - hill_lambda(intensity - step, *h.params)) / (2 * step)
    np.testing.assert_allclose(hill_slope(intensity, *h.params), numeric, rtol=1e-6)


def test_wiggles_within_noise_are_accepted_and_made_monotone():
    lam = np.array([1.0, 0.99, 0.992, 0.95, 0.90, 0.86, 0.862, 0.80])
    m = fit_material(MaterialData(np.arange(8.0) * 10, lam), monotone_sigma=3)
    assert np.all(np.diff(m.pchip.knots_lambda_par) <= 0)
    grid = np.linspace(0, 70, 2001)
    assert np.all(np.diff(m.pchip.lambda_par(grid)) <= 0)
    # a plateau: the inverse returns the smallest intensity on it
    plateau = m.pchip.knots_lambda_par[1]
    assert m.lambda_par(m.intensity(plateau)) == pytest.approx(plateau, abs=1e-12)


def test_non_monotone_beyond_noise_is_refused():
    d = make_material()
    lam = d.lambda_par.copy()
    lam[d.intensity_mw_cm2 == 80] += 0.06  # a rise of ~10 standard errors
    with pytest.raises(CalibrationError, match=(
            r"^synthetic: lambda_par must decrease as intensity_mw_cm2 increases \(plateaus allowed\), "
            r"but rises from .* at intensity_mw_cm2=70 to .* at intensity_mw_cm2=80: a reversal of "
            r"[\d.]+ combined standard errors \(at most 3.69 allowed as noise: 3 sigma over "
            r"13 bins\); measure "
            r"replicates, or pass --allow-non-monotone to use it anyway")):
        fit_material(MaterialData(d.intensity_mw_cm2, lam, source="synthetic"))


def test_an_expanding_material_is_refused():
    d = make_material()
    with pytest.raises(CalibrationError, match="must decrease"):
        fit_material(MaterialData(d.intensity_mw_cm2, 2.0 - d.lambda_par - 0.05))


def test_too_few_intensities_are_refused():
    d = make_material(intensities=[0.0, 50.0, 100.0])
    with pytest.raises(CalibrationError, match=(
            r"3 distinct intensities; the Hill fit has 3 parameters and needs at least 4")):
        fit_material(d)


def test_out_of_domain_requests_are_refused_naming_value_and_range(material):
    lam_min, lam_max = material.lambda_range
    with pytest.raises(CalibrationError, match=(
            r"^lambda_par=0\.5 is outside the range this material delivers \[0\.7\d+, 1\] "
            r"over its calibrated domain \[0, 120\] mW/cm2$")):
        material.intensity(0.5)
    with pytest.raises(CalibrationError, match=r"\(2 of 3 values outside\)"):
        material.intensity([0.9, lam_min - 0.01, lam_max + 0.01])
    with pytest.raises(CalibrationError, match=(
            r"^intensity_mw_cm2=130 mW/cm2 is outside the calibrated domain \[0, 120\] mW/cm2$")):
        material.lambda_par(130.0)
    with pytest.raises(CalibrationError, match=r"lambda_par=nan must be finite"):
        material.intensity(float("nan"))


def test_metadata_and_options(material_data):
    m = fit_material(material_data, model="hill", wavelength_nm=365, temperature_c=22.5,
                     exposure_s=1200, date="2024-05-03", sample="batch 7")
    assert m.model is MaterialModel.HILL
    assert m.metadata.as_dict() == {"wavelength_nm": 365.0, "temperature_c": 22.5,
                                    "exposure_s": 1200.0, "date": "2024-05-03",
                                    "sample": "batch 7"}
    assert m.quality is m.hill.quality
    assert m.lambda_range[1] == 1.0  # the Hill model is exactly 1 at zero intensity


@pytest.mark.parametrize("kwargs, message", [
    ({"model": "spline"}, r"model='spline' must be one of 'pchip', 'hill'"),
    ({"wavelength_nm": -365}, r"wavelength_nm=-365 must be a finite number > 0"),
    ({"temperature_c": float("inf")}, r"temperature_c=inf must be a finite number >= -273.15"),
    ({"date": "3 May 2024"}, r"date='3 May 2024' must be an ISO date"),
    ({"monotone_sigma": 0}, r"monotone_sigma=0 must be a finite number > 0"),
])
def test_bad_options_are_refused(material_data, kwargs, message):
    with pytest.raises(CalibrationError, match=message):
        fit_material(material_data, **kwargs)


def test_exposure_conflicting_with_the_data_is_refused():
    d = make_material()
    d = MaterialData(d.intensity_mw_cm2, d.lambda_par, exposure_s=600.0)
    with pytest.raises(CalibrationError, match=r"exposure_s=1200 contradicts the data's exposure_s column \(600 s\)"):
        fit_material(d, exposure_s=1200)


def test_result_objects_are_frozen(material):
    with pytest.raises(AttributeError):
        material.model = MaterialModel.HILL
    with pytest.raises(ValueError):
        material.bins.mean[0] = 0.0


def test_one_agreeing_replicate_pair_does_not_set_the_noise():
    d = make_material(seed=5, replicates=1, intensities=np.arange(0.0, 121.0, 5.0))
    intensity = np.append(d.intensity_mw_cm2, 60.0)
    lam = d.lambda_par.copy()
    lam[0], lam[1] = 0.999, 1.002  # a wiggle within noise at the top plateau
    lam = np.append(lam, lam[12])  # an exact replicate at 60 mW/cm2: std 0
    m = fit_material(MaterialData(intensity, lam))
    assert m.bins.noise_source == "scatter about neighbouring bins"
    assert m.bins.noise_std > 0.5 * NOISE


def test_unlit_point_pinned_to_one(material):
    """lambda_par is measured against the unlit sheet: exactly 1 at zero intensity."""
    assert material.lambda_range[1] == 1.0
    assert material.intensity(1.0) == 0.0
