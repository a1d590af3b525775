import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maskgen.errors import MaterialError, MaskgenError
from maskgen.material import Material

mpmath.mp.dps = 60


def theta_mp(lam, nu):
    lam = mpmath.mpf(lam)
    lp = lam ** (-mpmath.mpf(nu))
    return mpmath.atan(mpmath.sqrt((1 - lam**2) / (lp**2 - 1)))


@pytest.mark.parametrize("lam", [0.5, 0.8, 0.9, 0.99, 1 - 1e-9, 1 - 1e-12, 1.2, 1.5])
@pytest.mark.parametrize("nu", [0.25, 0.5, 1.0, 2.0])
def test_theta_matches_high_precision(lam, nu):
    assert abs(Material(lam, nu).theta_rad - float(theta_mp(lam, nu))) < 1e-12


def test_magic_angle_limit_and_nu_zero():
    assert Material(1.0, 0.5).theta_deg == pytest.approx(math.degrees(math.atan(math.sqrt(2))), abs=1e-12)
    assert Material(1 - 1e-12, 0.5).theta_deg == pytest.approx(54.7356103172, abs=1e-8)
    for lam in (0.5, 0.9, 1.0, 1.3):
        assert Material(lam, 0.0).theta_deg == 90.0
        assert math.isinf(Material(lam, 0.0).gamma)


@pytest.mark.parametrize("lam", [0.3, 0.8, 0.95])
def test_sanity_identities(lam):
    # docs/physics.md §2.1: nu = 1/2 gives gamma^2 = lam (1 + lam); nu = 1 gives gamma = lam
    assert Material(lam, 0.5).gamma ** 2 == pytest.approx(lam * (1 + lam), rel=1e-14)
    assert Material(lam, 1.0).gamma == pytest.approx(lam, rel=1e-14)


@pytest.mark.parametrize("bad", [0.0, -0.5, float("nan"), float("inf"), "0.9"])
def test_bad_lambda_raises(bad):
    with pytest.raises(MaterialError, match="lambda_par"):
        Material(bad, 0.5)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_bad_nu_raises(bad):
    with pytest.raises(MaterialError, match="nu"):
        Material(0.9, bad)


def test_error_hierarchy():
    assert issubclass(MaterialError, MaskgenError) and issubclass(MaterialError, ValueError)


def test_omega_closed_form_and_small_strain():
    assert math.degrees(Material(0.8, 0.5).cone_deficit_rad) == pytest.approx(35.994359900640056, abs=1e-10)
    for nu in (0.25, 0.5, 2.0):
        eps = 1e-7
        assert Material(1 - eps, nu).cone_deficit_rad == pytest.approx(4 * math.sqrt(nu) * eps, rel=1e-5)
    assert abs(Material(0.8, 0.0).cone_deficit_rad) < 1e-15


@settings(max_examples=200, deadline=None)
@given(lam=st.floats(0.05, 0.999999), nu=st.floats(0.05, 3.0))
def test_omega_equals_geometric_sector_route(lam, nu):
    """Omega (closed form) == -sum of lit-wedge angle changes under diag(lam, lam_perp)."""
    m = Material(lam, nu)
    th = m.theta_rad
    up = np.array([[math.cos(th), math.sin(th)]])
    up_left = np.array([[-math.cos(th), math.sin(th)]])
    down_left = np.array([[-math.cos(th), -math.sin(th)]])
    down = np.array([[math.cos(th), -math.sin(th)]])
    change = m.sector_angle_change(up, up_left) + m.sector_angle_change(down_left, down)
    assert -float(change[0]) == pytest.approx(m.cone_deficit_rad, rel=1e-9, abs=1e-13)
    # the naive formula of docs/physics.md §2.1 agrees too
    naive = 4 * (math.atan(m.gamma * m.lam_perp / lam) - math.atan(m.gamma))
    assert m.cone_deficit_rad == pytest.approx(naive, rel=1e-8, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(lam=st.floats(0.05, 1.0 - 1e-12), nu=st.floats(0.0, 3.0))
def test_compatible_directions_keep_length(lam, nu):
    m = Material(lam, nu)
    assert np.all(m.length_mismatch(m.compatible_directions()) < 1e-12)


def test_length_mismatch_of_known_directions():
    m = Material(0.8, 0.5)
    assert m.length_mismatch(np.array([[1.0, 0.0]]))[0] == pytest.approx(0.2)
    assert m.length_mismatch(np.array([[0.0, 3.0]]))[0] == pytest.approx(m.lam_perp - 1)


@pytest.mark.parametrize("nu", [10.5, 1000.0, 1600.0])
def test_nu_beyond_the_physical_range_is_refused(nu):
    # nu = 1600 overflowed lambda_perp (OverflowError); nu = 1000 gave an 8e97 mm pyramid
    with pytest.raises(MaterialError, match=rf"nu={nu!r} must be in \[0, 10\], the physical range"):
        Material(0.8, nu)


def test_nan_nu_is_not_reported_as_negative():
    with pytest.raises(MaterialError) as info:
        Material(0.9, float("nan"))
    assert str(info.value) == "nu=nan is not a finite number"


def test_lambda_perp_outside_the_stretch_range_is_refused():
    assert Material(0.4, 10.0).lam_perp < 1e4  # the edge of the range is allowed
    with pytest.raises(MaterialError, match="lambda_perp=5.08e\\+04, outside the physical range"):
        Material(0.3, 9.0)
    with pytest.raises(MaterialError, match=r"lambda_par=100000.0 must be in \[0.0001, 10000\]"):
        Material(1e5, 0.5)
