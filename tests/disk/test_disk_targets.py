"""Targets psi(rho): validation, derivatives, stable dz, Profile from arrays and CSV."""
import dataclasses
import math

import mpmath
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from maskgen.disk import design, meridian_length
from maskgen.disk.targets import Cylinder, NegativeK, Profile, SphereCap, TruncatedCone, UniformCone
from maskgen.errors import DesignError, FileFormatError, MaskgenError

TARGETS = [UniformCone(sin_alpha=0.6), UniformCone(lam_par=0.8), SphereCap(4.0),
           TruncatedCone(1.5, 0.4), Cylinder(2.0), NegativeK(2.0, 3.0),
           Profile.from_arrays([0, 1, 2, 3, 4], [0, 0.9, 1.7, 2.3, 2.6])]


@pytest.mark.parametrize("target", TARGETS, ids=lambda t: t.kind)
def test_dpsi_is_the_derivative_of_psi(target):
    rho = np.linspace(0.05, 3.4, 41)
    h = 1e-5
    numeric = (target.psi(rho + h) - target.psi(rho - h)) / (2 * h)
    np.testing.assert_allclose(target.dpsi(rho), numeric, atol=1e-8)


@pytest.mark.parametrize("target", TARGETS, ids=lambda t: t.kind)
def test_dz_completes_the_unit_tangent(target):
    rho = np.linspace(0.0, 3.4, 41)
    np.testing.assert_allclose(target.dz(rho) ** 2 + target.dpsi(rho) ** 2, 1.0, atol=1e-14)


def test_negative_k_dz_vanishes_exactly_at_the_embedding_limit():
    """sqrt(1 - psi'^2) from a rounded psi' ~ 1 would leave ~1e-8 there."""
    target = NegativeK(2.0, 3.0)
    assert target.dz(target.embedding_limit) == 0.0
    assert target.dz(target.embedding_limit * 1.01) == 0.0
    rho = target.embedding_limit * (1 - 1e-6)
    with mpmath.workdps(40):
        slope = mpmath.mpf(2) / 3 * mpmath.sinh(mpmath.mpf(rho) / 3)
        exact = float(mpmath.sqrt(1 - slope ** 2))
    # the limit itself is a double: relative accuracy ~ eps * rho_e / (rho_e - rho)
    assert target.dz(rho) == pytest.approx(exact, rel=1e-8)
    assert target.dpsi(target.embedding_limit) == pytest.approx(1.0, rel=1e-15)
    assert target.embedding_limit == pytest.approx(3 * math.asinh(1.5))


def test_uniform_cone_from_lambda_uses_sin_alpha_lambda_to_1_plus_nu():
    for nu in (0.0, 0.5, 2.0):
        cone = UniformCone(lam_par=0.8, nu=nu)
        assert cone.sin_alpha == pytest.approx(0.8 ** (1 + nu), rel=1e-15)
    assert UniformCone(sin_alpha=1.0).alpha_deg == pytest.approx(90.0)


@pytest.mark.parametrize("build, message", [
    (lambda: UniformCone(), "exactly one of lam_par and sin_alpha"),
    (lambda: UniformCone(lam_par=0.8, sin_alpha=0.5), "exactly one"),
    (lambda: UniformCone(lam_par=1.2), r"lam_par=1.2 must be a finite number in \(0, 1\]"),
    (lambda: UniformCone(sin_alpha=0.5, nu=-1), "nu=-1 must be a finite number >= 0"),
    (lambda: SphereCap(-2.0), "curvature_radius=-2.0 must be a finite length in mm > 0"),
    (lambda: SphereCap(float("nan")), "curvature_radius=nan"),
    (lambda: TruncatedCone(1.0, 0.0), "use Cylinder"),
    (lambda: TruncatedCone(1.0, 1.5), r"sin_alpha=1.5 must be a finite number in \(0, 1\]"),
    (lambda: TruncatedCone(0.0, 0.5), "inner_radius=0.0 must be a finite length"),
    (lambda: Cylinder("2"), "inner_radius='2'"),
    (lambda: NegativeK(1.0, 0.0), "curvature_radius=0.0"),
])
def test_bad_parameters_are_refused_with_value_and_range(build, message):
    with pytest.raises(DesignError, match=message):
        build()


def test_targets_are_frozen_and_describe_themselves():
    cap = SphereCap(4.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cap.curvature_radius = 5.0
    assert cap.describe() == {"kind": "sphere", "curvature_radius": 4.0}
    assert dataclasses.replace(cap, curvature_radius=5.0).curvature_radius == 5.0
    assert cap.rho_limit == pytest.approx(4 * math.pi)
    assert not cap.is_annulus and Cylinder(1.0).is_annulus


def test_rho_max_method_is_the_meridian_length():
    cap = SphereCap(4.0)
    assert cap.rho_max(3.0) == meridian_length(cap, 3.0)
    assert cap.rho_max(3.0, nu=2.0) != cap.rho_max(3.0)


# -- Profile --------------------------------------------------------------------------------
def test_profile_interpolates_and_shifts_rho():
    profile = Profile.from_arrays([1.0, 2.0, 3.0], [0.0, 0.8, 1.5])
    np.testing.assert_array_equal(profile.rho_data, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(profile.psi(profile.rho_data), [0.0, 0.8, 1.5], atol=1e-15)
    assert profile.rho_limit == 2.0 and profile.breakpoints == (1.0,)
    assert np.isnan(profile._spline(2.5))  # no extrapolation


@pytest.mark.parametrize("rho, psi, message", [
    ([0.0], [0.0], "at least 2 points, got 1"),
    ([0, 1, 2], [0, 1], "same length, got 3 and 2"),
    ([0, 1, float("nan")], [0, 0.5, 1], r"rho\[2\]=nan must be finite"),
    ([0, 1, 1], [0, 0.5, 0.9], r"rho must increase strictly: rho=1 mm follows rho=1 mm"),
    ([0, 1, 2], [0, -0.5, 0.2], r"psi=-0.5 mm at rho=1 mm must be >= 0"),
    ([0, 1, 2, 3], [0, 0.5, 1.7, 2.0], r"\|dpsi/drho\|=1.2 > 1 between rho=1 and 2 mm"),
    ([0, 1, 2], [0, 0.95, 0.0], r"turns too sharply at rho=1 mm"),
])
def test_profile_validation_names_the_offending_rho(rho, psi, message):
    with pytest.raises(DesignError, match=message):
        Profile.from_arrays(rho, psi)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=12),
       st.lists(st.floats(0.05, 2.0), min_size=12, max_size=12))
def test_profile_slope_never_exceeds_one(secants, steps):
    """PCHIP slopes limited to [3D-2, 3D+2] n [-1, 1] keep the cubic's |psi'| <= 1."""
    steps = np.array(steps[: len(secants)])
    psi = np.concatenate([[2.0], 2.0 + np.cumsum(np.array(secants) * steps)])
    assume(psi.min() >= 0)
    rho = np.concatenate([[0.0], np.cumsum(steps)])
    try:
        profile = Profile.from_arrays(rho, psi)
    except DesignError as exc:  # a kink, or a dip below the axis next to psi = 0
        assert "turns too sharply" in str(exc) or "dips to" in str(exc)
        assume(False)
    dense = np.linspace(0, rho[-1], 4001)
    assert np.abs(profile._slope(dense)).max() <= 1 + 1e-12
    np.testing.assert_allclose(profile.psi(rho), psi, atol=1e-12)


def test_profile_from_sampled_hemisphere_meridian_is_accepted():
    """A cap sampled through its pole has psi'(0) = 1: plain PCHIP would overshoot to 1 + h^2/3."""
    a = 5.0
    u = np.linspace(0, math.pi / 2, 200)
    profile = Profile.from_meridian(a * np.sin(u), a * (1 - np.cos(u)))
    dense = np.linspace(0, profile.rho_limit, 20001)
    assert np.abs(profile.dpsi(dense)).max() <= 1.0
    np.testing.assert_allclose(profile.psi(dense), a * np.sin(dense / a), atol=1e-4)


def write(tmp_path, text, name="profile.csv", encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


def test_csv_rho_psi_with_header(tmp_path):
    path = write(tmp_path, "rho_mm,psi_mm\n0,0\n1,0.8\n2,1.5\n")
    profile = Profile.from_csv(path)
    np.testing.assert_allclose(profile.psi_data, [0, 0.8, 1.5])
    assert profile.source == str(path)


def test_csv_meridian_semicolons_decimal_commas_comments_and_bom(tmp_path):
    a = 4.0
    u = np.linspace(0, 1.0, 30)
    rows = "\n".join(f"{a * math.sin(t):.15f};{a * (1 - math.cos(t)):.15f}".replace(".", ",") for t in u)
    path = write(tmp_path, "\ufeff# a cap\nR [mm]; Z [mm]\n" + rows + "\n\n", encoding="utf-8")
    profile = Profile.from_csv(path)
    assert profile.rho_limit == pytest.approx(a * 1.0, rel=1e-3)
    np.testing.assert_allclose(profile.psi_data, a * np.sin(u), atol=1e-12)


def test_csv_tabs_spaces_and_headerless(tmp_path):
    tabbed = Profile.from_csv(write(tmp_path, "rho\tpsi\n0\t0\n1\t0,5\n", "t.csv"))
    np.testing.assert_allclose(tabbed.psi_data, [0, 0.5])
    spaced = Profile.from_csv(write(tmp_path, "0 0\n1 0.5\n2 0.9\n", "s.csv"))
    np.testing.assert_allclose(spaced.psi_data, [0, 0.5, 0.9])
    meridian = Profile.from_csv(write(tmp_path, "0,0\n0.6,0.8\n", "m.csv"), columns="r,z")
    np.testing.assert_allclose(meridian.rho_data, [0, 1.0])


@pytest.mark.parametrize("text, message", [
    ("", "no data rows"),
    ("# only a comment\n", "no data rows"),
    ("rho,psi\n", "a header but no data rows"),
    ("rho,psi\n0,0\n1,0.5,3\n", r"line 3: expected 2 fields, got 3"),
    ("rho,psi\n0,0\n1,abc\n", r"line 3: 'abc' is not a number"),
    ("rho,psi\n0,0\n1,nan\n", r"line 3: 'nan' is not a number"),
    ("rho,psi\n0,0\n1,__import__('os')\n", "is not a number"),
    ("x,y\n0,0\n1,0.5\n", "header 'x,y' must name columns rho,psi or r,z"),
    ("0;0\n1;0,5;7\n", r"line 2: expected 2 fields, got 3"),
])
def test_malformed_csv_is_refused_with_line_numbers(tmp_path, text, message):
    with pytest.raises(FileFormatError, match=message):
        Profile.from_csv(write(tmp_path, text))


def test_csv_with_bad_geometry_and_missing_file(tmp_path):
    with pytest.raises(DesignError, match=r"\|dpsi/drho\|=2 > 1 between rho=0 and 1 mm"):
        Profile.from_csv(write(tmp_path, "rho,psi\n0,0\n1,2\n"))
    with pytest.raises(MaskgenError, match="cannot read profile"):
        Profile.from_csv(tmp_path / "missing.csv")
    with pytest.raises(FileFormatError, match="columns='psi,rho'"):
        Profile.from_csv(write(tmp_path, "0,0\n1,0.5\n"), columns="psi,rho")


def test_annulus_profile_designs_with_the_inner_rim_fixed(tmp_path):
    profile = Profile.from_arrays([0, 1, 2, 3], [1.0, 1.3, 1.6, 1.9])
    d = design(profile, 3.0)
    assert d.hole == 1.0 and d.lambda_par[0] == pytest.approx(1.0, rel=1e-15)
    truncated = design(TruncatedCone(1.0, 0.3), 3.0)
    np.testing.assert_allclose(d.lambda_par, truncated.lambda_par, rtol=1e-12)


def test_closed_profile_pole_and_uniform_cone():
    rho = np.linspace(0, 5, 30)
    d = design(Profile.from_arrays(rho, 0.6 * rho), 3.0)
    np.testing.assert_allclose(d.lambda_par, 0.6 ** (2 / 3), rtol=1e-14)  # psi'(0)^(1/(1+nu))


def test_sampled_sphere_profile_converges_at_second_order():
    """The meridian's polyline arclength is O(h^2) short of the arc: so is lambda_par."""
    a, radius = 7.0, 9.0
    exact = design(SphereCap(a), radius, n=201, lam_min=0.1)
    counts = np.array([50, 100, 200, 400])
    errors = []
    for count in counts:
        u = np.linspace(0, 0.8 * math.pi, count)
        profile = Profile.from_meridian(a * np.sin(u), a * (1 - np.cos(u)))
        errors.append(np.abs(design(profile, radius, n=201, lam_min=0.1).lambda_par - exact.lambda_par).max())
    rate = np.polyfit(np.log(counts), np.log(errors), 1)[0]
    assert -2.3 < rate < -1.7
