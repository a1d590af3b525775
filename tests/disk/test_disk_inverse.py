"""Inverse design (eqs 6-7): the general route against every closed form, extremes, errors."""
import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maskgen.disk import closed_forms as cf
from maskgen.disk import design, meridian_length
from maskgen.disk.targets import Cylinder, NegativeK, SphereCap, TruncatedCone, UniformCone
from maskgen.errors import DesignError

ACCURACY = 1e-11  # required: 1e-8; measured: a few 1e-16
RANGE = re.compile(r"R in \[[-\d.e+]+, [-\d.e+]+\] mm")


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    keep = b != 0
    return float(np.max(np.abs(a[keep] / b[keep] - 1)))


CASES = [
    # (target, radius, nu, closed form R(rho))
    (UniformCone(sin_alpha=0.6), 10.0, 0.0, lambda r: cf.cone_R(r, 0.6, 0.0)),
    (UniformCone(sin_alpha=0.6), 10.0, 0.5, lambda r: cf.cone_R(r, 0.6, 0.5)),
    (UniformCone(sin_alpha=0.6), 10.0, 2.0, lambda r: cf.cone_R(r, 0.6, 2.0)),
    (SphereCap(7.0), 10.0, 0.5, lambda r: cf.sphere_R(r, 7.0)),
    (SphereCap(3.0), 5.0, 0.0, lambda r: cf.sphere_R_integer_nu(r, 3.0, 0)),
    (SphereCap(3.0), 5.0, 1.0, lambda r: cf.sphere_R_integer_nu(r, 3.0, 1)),
    (SphereCap(3.0), 5.0, 2.0, lambda r: cf.sphere_R_integer_nu(r, 3.0, 2)),
    (TruncatedCone(2.0, 0.5), 8.0, 0.5, lambda r: cf.truncated_cone_R_printed(r, 2.0, 0.5)),
    (TruncatedCone(2.0, 0.5), 8.0, 0.0, lambda r: cf.truncated_cone_R(r, 2.0, 0.5, 0.0)),
    (TruncatedCone(2.0, 0.5), 8.0, 2.0, lambda r: cf.truncated_cone_R(r, 2.0, 0.5, 2.0)),
    (TruncatedCone(2.0, 1e-9), 5.0, 0.5, lambda r: cf.truncated_cone_R(r, 2.0, 1e-9)),
    (Cylinder(2.0), 5.0, 0.5, lambda r: cf.cylinder_R(r, 2.0)),
    (Cylinder(2.0), 5.0, 0.0, lambda r: cf.cylinder_R(r, 2.0, 0.0)),
    (Cylinder(2.0), 5.0, 2.0, lambda r: cf.cylinder_R(r, 2.0, 2.0)),
    (NegativeK(2.0, 3.0), 4.5, 0.5, lambda r: cf.negative_k_R(r, 2.0, 3.0)),
    (NegativeK(1.0, 2.0), 2.5, 2.0, lambda r: cf.negative_k_R_nu2(r, 1.0, 2.0)),
]


@pytest.mark.parametrize("target, radius, nu, closed", CASES,
                         ids=[f"{c[0].kind}-nu{c[2]}" for c in CASES])
def test_general_route_matches_closed_form(target, radius, nu, closed):
    d = design(target, radius, nu=nu, lam_min=0.05, n=401)
    assert rel(closed(d.rho_mm), d.R_mm) < ACCURACY
    assert float(closed(d.rho_max)) == pytest.approx(radius, rel=ACCURACY)
    off_pole = d.R_mm > 0
    expected_lam = target.psi(d.rho_mm[off_pole]) / closed(d.rho_mm[off_pole])
    assert rel(d.lambda_par[off_pole], expected_lam) < ACCURACY
    assert d.nu == nu and d.warnings == ()


def test_closed_pole_limit_and_accuracy_at_tiny_radii():
    target = SphereCap(7.0)
    grid = 10.0 * np.array([0.0, 1e-12, 1e-9, 1e-6, 1e-3, 1.0])
    d = design(target, 10.0, R_mm=grid)
    assert d.lambda_par[0] == 1.0  # psi'(0)^(1/(1+nu)) = 1: the pole of a cap is unactuated
    assert d.rho_mm[0] == 0.0
    assert rel(cf.sphere_R(d.rho_mm[1:], 7.0), grid[1:]) < 1e-13
    cone = design(UniformCone(sin_alpha=0.3), 10.0, nu=2.0, R_mm=grid, lam_min=0.1)
    np.testing.assert_allclose(cone.lambda_par, 0.3 ** (1 / 3), rtol=1e-14)


def test_lambda_at_between_grid_points_and_its_derivative():
    d = design(SphereCap(7.0), 10.0, n=11)
    R = np.linspace(0.0, 10.0, 37)
    rho = d.rho_at(R)
    assert rel(cf.sphere_R(rho[1:], 7.0), R[1:]) < 1e-13
    lam = d.lambda_at(R)
    assert lam[0] == 1.0
    np.testing.assert_allclose(lam[1:], SphereCap(7.0).psi(rho[1:]) / R[1:], rtol=1e-13)
    inner = R[2:-2]
    h = 1e-4
    numeric = (d.lambda_at(inner + h) - d.lambda_at(inner - h)) / (2 * h)
    np.testing.assert_allclose(d.dlambda_at(inner), numeric, rtol=1e-6, atol=1e-9)
    with pytest.raises(DesignError, match=r"R must lie in \[0, 10\] mm"):
        d.lambda_at(10.5)


def test_nearly_flat_cap_lambda_tends_to_one():
    a = 1000 * 10.0
    d = design(SphereCap(a), 10.0)
    assert rel(cf.sphere_R(d.rho_mm, a), d.R_mm) < ACCURACY
    assert 0 < 1 - d.lambda_required_min < 2e-7 and d.lambda_required_max == 1.0
    assert d.height == pytest.approx(a * (1 - math.cos(d.rho_max / a)), rel=1e-12)
    flat = design(UniformCone(lam_par=1.0), 10.0)
    np.testing.assert_allclose(flat.lambda_par, 1.0, rtol=1e-15)
    assert flat.height == 0.0 and flat.rim_radius == pytest.approx(10.0, rel=1e-15)


@pytest.mark.parametrize("polar_over_pi", [0.3, 0.5, 0.7, 0.9])
def test_caps_up_to_and_past_a_hemisphere(polar_over_pi):
    a = 5.0
    radius = float(cf.sphere_R(polar_over_pi * math.pi * a, a))
    d = design(SphereCap(a), radius, lam_min=0.05)
    assert d.polar_angle_rad == pytest.approx(polar_over_pi * math.pi, rel=1e-13)
    assert rel(cf.sphere_R(d.rho_mm, a), d.R_mm) < ACCURACY
    assert d.height == pytest.approx(a * (1 - math.cos(polar_over_pi * math.pi)), rel=1e-13)
    assert d.rim_radius == pytest.approx(a * math.sin(polar_over_pi * math.pi), rel=1e-12)
    np.testing.assert_allclose(d.z_mm, a * (1 - np.cos(d.rho_mm / a)), rtol=1e-12, atol=1e-14)


def test_far_pole_hits_lam_min_with_the_radii_named():
    a = 5.0
    radius = float(cf.sphere_R(0.9 * math.pi * a, a))
    with pytest.raises(DesignError) as info:
        design(SphereCap(a), radius)
    message = str(info.value)
    assert "down to 0.136" in message and "lam_min=0.3" in message and RANGE.search(message)
    start = float(re.search(r"R in \[([\d.]+),", message).group(1))
    lam_there = design(SphereCap(a), radius, lam_min=0.01).lambda_at(start)
    assert lam_there == pytest.approx(0.3, abs=2e-3)  # the named range starts where lambda = lam_min
    whole = float(cf.sphere_R(math.pi * a, a))
    with pytest.raises(DesignError, match=r"larger than the 11.7325 mm reference disk .* radius <= 11.7325 mm"):
        design(SphereCap(a), whole * 1.01)


def test_clip_records_warnings_and_clips():
    a = 5.0
    radius = float(cf.sphere_R(0.9 * math.pi * a, a))
    d = design(SphereCap(a), radius, clip=True)
    assert d.clipped and len(d.warnings) == 1 and "clipped to 0.3" in d.warnings[0]
    assert RANGE.search(d.warnings[0])
    assert d.lambda_par.min() == 0.3 and d.lambda_required_min < 0.3
    assert d.lambda_at(radius) == 0.3
    shape = d.predicted_shape()
    assert shape.rim_radius == pytest.approx(0.3 * radius)
    assert abs(shape.rim_radius - d.rim_radius) > 0.1  # clipped: not the target any more


def test_negative_k_up_to_and_beyond_the_embedding_limit():
    target = NegativeK(2.0, 3.0)
    limit_radius = float(cf.negative_k_R(target.embedding_limit, 2.0, 3.0))
    d = design(target, limit_radius, lam_min=0.1)
    assert d.rho_max == pytest.approx(target.embedding_limit, rel=1e-13)
    assert rel(cf.negative_k_R(d.rho_mm, 2.0, 3.0), d.R_mm) < ACCURACY
    assert np.isfinite(d.z_mm).all() and d.quadrature["error_estimate_z"] < 1e-12
    with pytest.raises(DesignError) as info:
        design(target, 8.0)
    message = str(info.value)
    assert "|dpsi/drho| up to" in message and "no embedding" in message
    assert "R in [5.04" in message and "8] mm" in message
    assert "use a sheet radius below 5.04" in message


def test_annulus_hole_options_fix_c():
    target = TruncatedCone(2.0, 0.5)
    fixed = design(target, 8.0)
    assert fixed.hole == 2.0 and fixed.c == pytest.approx(2 / 3 * 2 ** 1.5)
    assert fixed.lambda_par[0] == 1.0 and fixed.lambda_par[-1] < fixed.lambda_par[0]

    given_hole = design(target, 8.0, hole=2.5)
    nu = 0.5
    psi = target.psi(given_hole.rho_mm)
    expected = (2.5 ** 1.5 + (psi ** 1.5 - 2 ** 1.5) / 0.5) ** (2 / 3)  # eq. 6 with c = (2/3) 2.5^1.5
    assert rel(expected, given_hole.R_mm) < ACCURACY
    assert given_hole.c == pytest.approx(2.5 ** (1 + nu) / (1 + nu))
    assert given_hole.inner_lambda == pytest.approx(0.8, rel=1e-15)

    by_lambda = design(target, 8.0, inner_lambda=0.8)
    assert by_lambda.hole == pytest.approx(2.5) and rel(by_lambda.lambda_par, given_hole.lambda_par) < 1e-14

    by_rim = design(target, 8.0, rim_radius=given_hole.rim_radius)
    assert by_rim.hole == pytest.approx(2.5, rel=1e-12)
    assert by_rim.rho_max == pytest.approx(given_hole.rho_max, rel=1e-12)


@pytest.mark.parametrize("options, message", [
    (dict(hole=1.5), r"up to 1.33333 > 1 \(an expansion.*R in \[1.5, 2.44\d*\] mm"),
    (dict(hole=9.0), "hole's reference radius 9 mm must be smaller than the sheet radius=8 mm"),
    (dict(inner_lambda=1.5), r"inner_lambda=1.5 must be a finite number in \(0, 1\]"),
    (dict(rim_radius=100.0), "rim_radius=100 mm needs rho_max=196 mm, which takes a sheet radius >= 158"),
    (dict(rim_radius=1.0), "rim_radius=1.0 mm is not reached by the truncated-cone target"),
    (dict(hole=2.0, inner_lambda=0.5), "give at most one of hole, inner_lambda, rim_radius"),
])
def test_annulus_errors_name_the_radii(options, message):
    with pytest.raises(DesignError, match=message):
        design(TruncatedCone(2.0, 0.5), 8.0, **options)


def test_closed_disk_refuses_a_hole():
    with pytest.raises(DesignError, match=r"hole=1 applies to annuli, but the sphere target is a closed disk"):
        design(SphereCap(5.0), 3.0, hole=1)
    assert design(SphereCap(5.0), 3.0, hole=0).hole == 0.0


def test_cylinder_against_lam_min_names_the_radii():
    with pytest.raises(DesignError) as info:
        design(Cylinder(2.0), 10.0)
    message = str(info.value)
    assert "down to 0.2 < lam_min=0.3" in message and "R in [6.66" in message and "10] mm" in message


@pytest.mark.parametrize("kwargs, message", [
    (dict(radius=-1.0), "radius=-1.0 must be a finite length in mm > 0"),
    (dict(radius=5.0, nu=-0.5), "nu=-0.5 must be a finite number >= 0"),
    (dict(radius=5.0, lam_min=0.0), r"lam_min=0.0 must be a finite number in \(0, 1\]"),
    (dict(radius=5.0, n=1), r"n=1 must be an integer in \[2, "),
    (dict(radius=5.0, R_mm=[0.0, 6.0]), r"R_mm must be finite values in \[0, 5\] mm"),
])
def test_bad_design_parameters(kwargs, message):
    with pytest.raises(DesignError, match=message):
        design(SphereCap(7.0), **kwargs)


def test_design_is_frozen_and_reports_plain_data():
    d = design(SphereCap(7.0), 10.0, n=51)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.radius = 3.0
    with pytest.raises(ValueError):
        d.lambda_par[0] = 0.5
    report = d.describe()
    assert report["target"] == {"kind": "sphere", "curvature_radius": 7.0}
    assert report["polar_angle_deg"] == pytest.approx(math.degrees(d.rho_max / 7.0))
    assert report["lambda_required_min"] == pytest.approx(d.lambda_par.min(), rel=1e-3)
    profile = d.profile()
    assert set(profile) == {"R_mm", "rho_mm", "lambda_par", "psi_mm", "z_mm"}
    assert {len(v) for v in profile.values()} == {51}
    assert d.kind == "sphere" and d.polar_angle_rad is not None
    assert design(Cylinder(2.0), 4.0).polar_angle_rad is None


def test_cone_given_by_lambda_warns_when_designed_for_another_nu():
    d = design(UniformCone(lam_par=0.8), 5.0, nu=2.0)
    assert "the same cone needs lambda_par=" in d.warnings[0]
    sin_alpha = 0.8 ** 1.5  # the cone of lam_par = 0.8 at nu = 1/2
    np.testing.assert_allclose(d.lambda_par, sin_alpha ** (1 / 3), rtol=1e-14)


def test_meridian_length_is_the_root_of_eq6():
    rho_max = meridian_length(SphereCap(7.0), 10.0)
    assert float(cf.sphere_R(rho_max, 7.0)) == pytest.approx(10.0, rel=1e-14)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(a=st.floats(0.5, 50.0), fraction=st.floats(0.02, 0.75))
def test_sphere_property(a, fraction):
    radius = float(cf.sphere_R(fraction * math.pi * a, a))
    d = design(SphereCap(a), radius, n=64, lam_min=0.01)
    assert rel(cf.sphere_R(d.rho_mm, a), d.R_mm) < ACCURACY
    assert np.all(np.diff(d.rho_mm) > 0) and d.lambda_par.max() <= 1.0


@settings(max_examples=30, deadline=None, derandomize=True)
@given(ri=st.floats(0.1, 10.0), s=st.floats(1e-6, 1.0), stretch=st.floats(1.05, 5.0),
       nu=st.floats(0.0, 3.0))
def test_truncated_cone_property_any_nu(ri, s, stretch, nu):
    d = design(TruncatedCone(ri, s), ri * stretch, nu=nu, n=64, lam_min=1e-3)
    assert rel(cf.truncated_cone_R(d.rho_mm, ri, s, nu), d.R_mm) < ACCURACY
