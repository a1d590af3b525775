"""The combined inverse lambda_par -> intensity -> grey level, and its quantisation error."""
import numpy as np
import pytest

from maskgen.calibration import Calibration, LinearResponse
from maskgen.errors import CalibrationError


@pytest.fixture(params=["linear", "table", "gamma"])
def chain(request, material, projector):
    if request.param == "linear":
        return Calibration(material)
    return Calibration(material, projector.with_model(request.param))


def test_without_a_projector_grey_is_linear_with_full_scale_at_the_top(material):
    c = Calibration(material)
    assert c.response == LinearResponse(120.0)
    lam_min, lam_max = c.lambda_range
    assert (lam_min, lam_max) == material.lambda_range
    levels = c.lambda_to_grey([lam_min, lam_max], bits=8)
    np.testing.assert_array_equal(levels.grey, [255, 0])
    assert levels.max_abs_lambda_error < 1e-12
    mid = c.lambda_to_grey(material.lambda_par(60.0), bits=16)
    assert mid.grey_exact[()] == pytest.approx(0.5 * 65535, abs=1e-6)


def test_deliverable_range_is_limited_by_the_projector(material, projector):
    c = Calibration(material, projector)
    lo, hi = c.intensity_domain_mw_cm2
    assert lo == projector.intensity_range_mw_cm2[0] and hi == projector.intensity_range_mw_cm2[1]
    assert c.lambda_range == (material.lambda_par(hi), material.lambda_par(lo))


def test_lambda_to_intensity_is_exact(chain):
    lam = np.linspace(*chain.lambda_range, 5001)
    np.testing.assert_allclose(chain.intensity_to_lambda(chain.lambda_to_intensity(lam)), lam,
                               rtol=0, atol=1e-10)


@pytest.mark.parametrize("bits", [8, 16])
def test_quantisation_error_is_within_half_a_grey_step(chain, bits):
    lam = np.linspace(*chain.lambda_range, 4001)
    result = chain.lambda_to_grey(lam, bits=bits)
    assert result.grey.dtype == np.int64 and result.bits == bits
    np.testing.assert_array_equal(result.lambda_error, result.lambda_delivered - lam)
    # Rounded to the nearest level, the grey moves by at most half a step, so (lambda_par
    # being monotone in grey) the error is at most the lambda_par change over half a step.
    g_lo, g_hi = chain.grey_range(bits)
    g = result.grey_exact
    interior = (g - 0.5 >= g_lo) & (g + 0.5 <= g_hi)
    assert interior.mean() > 0.99
    g = g[interior]
    half_step = np.maximum(np.abs(chain.grey_to_lambda(g + 0.5, bits) - lam[interior]),
                           np.abs(chain.grey_to_lambda(g - 0.5, bits) - lam[interior]))
    assert np.all(np.abs(result.lambda_error[interior]) <= half_step + 1e-15)
    assert np.all(np.abs(result.grey[interior] - g) <= 0.5)
    assert np.all(np.abs(result.grey - result.grey_exact) <= 1.0)
    assert result.max_abs_lambda_error == np.max(np.abs(result.lambda_error))
    # reading the grey levels back reproduces the delivered lambda_par exactly
    np.testing.assert_array_equal(chain.grey_to_lambda(result.grey, bits), result.lambda_delivered)
    image = result.as_image()
    assert image.dtype == (np.uint8 if bits == 8 else np.uint16)


def test_finer_bit_depth_reduces_the_error(chain):
    lam = np.linspace(*chain.lambda_range, 2001)
    e8 = chain.lambda_to_grey(lam, 8).max_abs_lambda_error
    e16 = chain.lambda_to_grey(lam, 16).max_abs_lambda_error
    assert e16 < e8 / 100


def test_out_of_range_lambda_is_refused(material, projector):
    c = Calibration(material, projector)
    lam_min, lam_max = c.lambda_range
    with pytest.raises(CalibrationError, match=(
            r"^lambda_par=0\.6 is outside the deliverable range \[0\.7\d+, [\d.]+\] "
            r"\(material curve over \[[\d.]+, [\d.]+\] mW/cm2 with the projector\)$")):
        c.lambda_to_grey(0.6)
    with pytest.raises(CalibrationError, match=r"lambda_par=1\.1 is outside .* linear grey response"):
        Calibration(material).lambda_to_intensity(1.1)
    with pytest.raises(CalibrationError, match=r"bits=10 must be 8 or 16"):
        c.lambda_to_grey(0.9, bits=10)
    with pytest.raises(CalibrationError, match=r"grey=256 is outside the deliverable 8-bit grey levels"):
        c.grey_to_lambda(256)


def test_parts_may_be_missing_while_a_file_is_built(material, projector):
    only_projector = Calibration(projector=projector)
    with pytest.raises(CalibrationError, match=r"no material curve; add one with 'maskgen calibrate material'"):
        only_projector.lambda_range
    completed = only_projector.with_material(material)
    assert completed.lambda_range == Calibration(material, projector).lambda_range
    with pytest.raises(CalibrationError, match=r"needs a material curve, a projector response, or both"):
        Calibration()


def test_a_projector_that_cannot_reach_the_material_domain_is_refused(projector):
    from tests.calibration.conftest import make_material
    from maskgen.calibration import fit_material

    bright = fit_material(make_material(intensities=np.arange(110.0, 200.0, 10.0)))
    with pytest.raises(CalibrationError, match=(
            r"the projector delivers \[[\d.]+, 100\.\d+\] mW/cm2, which does not overlap the "
            r"material's calibrated domain \[110, 190\] mW/cm2")):
        Calibration(bright, projector)
    with pytest.raises(CalibrationError, match=r"projector=MaterialCalibration must be a ProjectorCalibration"):
        Calibration(bright, bright)
