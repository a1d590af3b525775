"""Closed forms (eqs 9-14, docs/physics.md §4.4) checked against mpmath and quadrature."""
import math

import mpmath
import numpy as np
import pytest
from scipy.integrate import quad

from maskgen.disk import closed_forms as cf
from maskgen.errors import DesignError

mpmath.mp.dps = 30


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a, float) / np.asarray(b, float) - 1)))


@pytest.mark.parametrize("phi", [-math.pi / 4, -0.5, -1e-3, 0.0, 1e-6, 0.3, 0.7, math.pi / 4])
def test_reciprocal_modulus_matches_mpmath(phi):
    expected = float(mpmath.ellipe(phi, 2))
    assert cf.ellipeinc_m_gt_1(phi, 2.0) == pytest.approx(expected, rel=1e-14, abs=1e-16)


@pytest.mark.parametrize("m", [1.5, 3.0, 10.0])
def test_reciprocal_modulus_other_parameters(m):
    phi = np.linspace(-1, 1, 9) * math.asin(1 / math.sqrt(m)) * (1 - 1e-12)
    expected = [float(mpmath.re(mpmath.ellipe(p, m))) for p in phi]
    np.testing.assert_allclose(cf.ellipeinc_m_gt_1(phi, m), expected, rtol=1e-13, atol=1e-15)


def test_reciprocal_modulus_refuses_complex_values():
    with pytest.raises(DesignError, match="complex"):
        cf.ellipeinc_m_gt_1(1.0, 2.0)


def test_out_of_domain_arguments_are_design_errors():
    with pytest.raises(DesignError, match=r"must lie in \[0, pi A\]"):
        cf.sphere_R(np.array([0.0, 10.0]), 3.0)  # past the far pole at 9.42 mm
    with pytest.raises(DesignError, match="curvature_radius"):
        cf.sphere_R(1.0, float("nan"))
    with pytest.raises(DesignError, match=r"must lie in \[0, pi\]"):
        cf.sqrt_sin_integral(-0.1)
    with pytest.raises(DesignError, match="nu=3 must be 0, 1 or 2"):
        cf.sphere_R_integer_nu(1.0, 3.0, 3)
    assert issubclass(DesignError, ValueError)


def test_eq9_constant_is_e_of_quarter_pi():
    assert cf.E_QUARTER_PI_M2 == pytest.approx(float(mpmath.ellipe(mpmath.pi / 4, 2)), rel=1e-15)


@pytest.mark.parametrize("x", [1e-8, 1e-3, 0.1, 0.49, 0.5, 0.51, 1.0, math.pi / 2, 2.5, 3.0, math.pi])
def test_sqrt_sin_integral_series_and_closed_form(x):
    expected = float(mpmath.quad(lambda u: mpmath.sqrt(mpmath.sin(u)), [0, x]))
    assert cf.sqrt_sin_integral(x) == pytest.approx(expected, rel=2e-15)


def test_sqrt_sin_series_is_continuous_with_closed_form():
    below, above = cf.sqrt_sin_integral(np.nextafter(0.5, 0)), cf.sqrt_sin_integral(0.5)
    assert below == pytest.approx(above, rel=1e-15)


@pytest.mark.parametrize("y", [1e-6, 0.01, 0.5, 2.0, 5.0, 10.0])
def test_sqrt_cosh_real_form_matches_imaginary_argument(y):
    complex_form = -2j * mpmath.ellipe(1j * y / 2, 2)
    assert abs(complex_form.imag) < 1e-25
    assert cf.sqrt_cosh_integral(y) == pytest.approx(float(complex_form.real), rel=1e-14)
    numeric = quad(lambda v: math.sqrt(math.cosh(v)), 0, y, epsabs=0, epsrel=1e-13)[0]
    assert cf.sqrt_cosh_integral(y) == pytest.approx(numeric, rel=1e-12)


def test_eq13_reconstruction_matches_mpmath():
    ri, a = 2.0, 3.0
    rho = np.array([1e-3, 0.5, 2.0, 3.5])
    expected = [float(mpmath.re(ri ** (1 / 3) * (ri - 3j * a * mpmath.ellipe(1j * r / (2 * a), 2)) ** (2 / 3)))
                for r in rho]
    assert rel(cf.negative_k_R(rho, ri, a), expected) < 1e-14


def test_sphere_eq9_matches_direct_quadrature():
    a = 7.0
    for rho in [1e-4, 0.3, 5.0, 11.0, 20.0]:
        integral = float(mpmath.quad(lambda s: mpmath.sqrt(a * mpmath.sin(s / a)), [0, rho]))
        assert cf.sphere_R(rho, a) == pytest.approx((1.5 * integral) ** (2 / 3), rel=1e-14)


@pytest.mark.parametrize("nu", [0, 1, 2])
def test_sphere_integer_nu_matches_quadrature(nu):
    a = 3.0
    for rho in [1e-5, 0.2, 4.0, 9.0]:
        integral = float(mpmath.quad(lambda s: (a * mpmath.sin(s / a)) ** nu, [0, rho]))
        expected = ((1 + nu) * integral) ** (1 / (1 + nu))
        assert cf.sphere_R_integer_nu(rho, a, nu) == pytest.approx(expected, rel=1e-14)


def test_truncated_cone_printed_formula_agrees_and_stable_form_survives_small_alpha():
    rho = np.linspace(0, 10, 11)
    assert rel(cf.truncated_cone_R_printed(rho, 2.0, 0.4), cf.truncated_cone_R(rho, 2.0, 0.4)) < 1e-14
    # alpha -> 0 is the cylinder; the printed form cancels there, the stable one does not
    assert rel(cf.truncated_cone_R(rho, 2.0, 1e-12), cf.cylinder_R(rho, 2.0)) < 1e-11
    printed = cf.truncated_cone_R_printed(rho[1:], 2.0, 1e-12)
    assert rel(printed, cf.cylinder_R(rho[1:], 2.0)) > 1e-6


def test_cylinder_corrects_printed_eq11():
    """docs/physics.md §4.4: R = (R_i^1.5 + 1.5 sqrt(R_i) rho)^(2/3); printed eq. 11 is not even R(0) = R_i."""
    ri, rho = 2.0, np.array([0.0, 1.0, 5.0])
    expected = (ri ** 1.5 + 1.5 * math.sqrt(ri) * rho) ** (2 / 3)
    assert rel(cf.cylinder_R(rho, ri), expected) < 1e-15
    psi = ri
    printed = psi * (math.sqrt(psi) * ri + rho * math.sqrt(psi)) ** (-2 / 3)
    assert not np.allclose(printed, expected)


def test_negative_k_nu2_matches_quadrature():
    ri, a = 1.0, 2.0
    for rho in [0.1, 1.0, 2.5]:
        integral = quad(lambda s: (ri * math.cosh(s / a)) ** 2, 0, rho, epsabs=0, epsrel=1e-13)[0]
        assert cf.negative_k_R_nu2(rho, ri, a) == pytest.approx((ri ** 3 + 3 * integral) ** (1 / 3), rel=1e-14)
