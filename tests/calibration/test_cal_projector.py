"""Projector response: gamma recovery, exact inverse, quantisation, linear fallback."""
import numpy as np
import pytest

from maskgen.calibration import LinearResponse, ProjectorData, ProjectorModel, fit_projector
from maskgen.calibration.gamma import gamma_intensity
from maskgen.errors import CalibrationError

from tests.calibration.conftest import TRUE_GAMMA, make_projector


def test_gamma_fit_recovers_known_gamma(projector):
    g = projector.gamma
    assert g.success and g.status == 0, g.message
    assert abs(g.gamma - TRUE_GAMMA[1]) < 3 * g.stderr[1]
    assert abs(g.gamma - TRUE_GAMMA[1]) < 0.05
    assert abs(g.i_max_mw_cm2 - TRUE_GAMMA[0]) < 3 * g.stderr[0]
    assert g.quality.r_squared > 0.9999
    assert projector.bits == 8 and g.g_max == 255


@pytest.mark.parametrize("true_gamma", [1.0, 1.8, 2.6])
def test_gamma_fit_recovers_other_gammas(true_gamma):
    grey = np.arange(0.0, 256.0, 8.0)
    rng = np.random.default_rng(7)
    clean = gamma_intensity(grey, 80.0, true_gamma, 0.0, 0.02, 255.0)
    data = ProjectorData(grey, np.abs(clean * (1 + rng.normal(0, 0.003, grey.size))))
    g = fit_projector(data, model="gamma").gamma
    assert abs(g.gamma - true_gamma) < max(3 * g.stderr[1], 1e-6)


@pytest.mark.parametrize("model", ["table", "gamma"])
def test_inverse_is_exact(projector, model):
    p = projector.with_model(model)
    intensity = np.linspace(*p.intensity_range_mw_cm2, 5001)
    for bits in (8, 16):
        grey = p.grey(intensity, bits)
        np.testing.assert_allclose(p.intensity(grey, bits), intensity, rtol=0, atol=1e-12)


def test_grey_levels_are_integers_at_either_bit_depth(projector):
    levels8 = projector.grey_level([projector.intensity_range_mw_cm2[1], 50.0], bits=8)
    levels16 = projector.grey_level(50.0, bits=16)
    assert levels8.dtype == np.int64 and levels8[0] == 255
    exact16 = projector.grey(50.0, bits=16)
    assert abs(levels16 - exact16) <= 0.5
    assert abs(projector.grey(50.0, bits=16) / 65535 - projector.grey(50.0, bits=8) / 255) < 1e-12


def test_16_bit_measurements_are_detected():
    d = make_projector()
    p = fit_projector(ProjectorData(d.grey * 257, d.intensity_mw_cm2))
    assert p.bits == 16
    assert p.gamma.gamma == pytest.approx(fit_projector(d).gamma.gamma, rel=1e-6)


def test_linear_response():
    r = LinearResponse(120.0)
    assert r.intensity(255) == 120.0 and r.intensity(0, bits=16) == 0.0
    assert r.grey(60.0) == 127.5
    assert int(r.grey_level(60.0, bits=16)) == round(0.5 * 65535)
    with pytest.raises(CalibrationError, match=r"intensity_mw_cm2=130 mW/cm2 is outside the linear response range \[0, 120\]"):
        r.grey(130.0)
    with pytest.raises(CalibrationError, match=r"full_scale_mw_cm2=0 must be a finite number > 0"):
        LinearResponse(0)


@pytest.mark.parametrize("bits", [0, 12, True, "8"])
def test_bad_bit_depths_are_refused(projector, bits):
    with pytest.raises(CalibrationError, match=r"bits=.* must be 8 or 16"):
        projector.grey(10.0, bits=bits)


def test_projector_refusals(projector):
    lo, hi = projector.intensity_range_mw_cm2
    with pytest.raises(CalibrationError, match=r"intensity_mw_cm2=150 mW/cm2 is outside the range this projector delivers"):
        projector.grey(150.0)
    with pytest.raises(CalibrationError, match=r"grey=300 is outside the measured 8-bit range \[0, 255\]"):
        projector.intensity(300)
    d = make_projector()
    with pytest.raises(CalibrationError, match=r"4 distinct grey levels; the gamma fit has 4 parameters and needs at least 5"):
        fit_projector(ProjectorData(d.grey[[0, 5, 10, 20]], d.intensity_mw_cm2[[0, 5, 10, 20]]))
    bumped = d.intensity_mw_cm2.copy()
    bumped[20] = bumped[19] - 5.0
    with pytest.raises(CalibrationError, match=r"intensity_mw_cm2 must increase as grey increases .* falls from"):
        fit_projector(ProjectorData(d.grey, bumped))
    with pytest.raises(CalibrationError, match=r"every intensity_mw_cm2 is 0"):
        fit_projector(ProjectorData(d.grey, np.zeros_like(d.grey)))
    with pytest.raises(CalibrationError, match=r"^model='lut' must be one of 'table', 'gamma'$"):
        fit_projector(d, model="lut")


def test_black_level_plateau_inverts_to_the_darkest_grey():
    grey = np.arange(0.0, 256.0, 16.0)
    intensity = np.where(grey < 40, 0.1, 0.1 + 90 * ((grey - 40) / 215) ** 2)
    p = fit_projector(ProjectorData(grey, intensity), model=ProjectorModel.GAMMA)
    assert p.gamma.g0 == pytest.approx(40, abs=1)
    assert p.grey(p.intensity_range_mw_cm2[0]) == 0.0
    t = p.with_model("table")
    assert t.grey(0.1) == 0.0
