"""Forward problem (eqs 3-4): cones from uniform stimuli, inverse -> forward round trips."""
import dataclasses
import math

import numpy as np
import pytest

from maskgen.disk import Profile, design, forward_shape
from maskgen.disk.targets import Cylinder, NegativeK, SphereCap, TruncatedCone, UniformCone
from maskgen.errors import DesignError

ROUND_TRIP = 1e-8  # required; measured ~1e-15


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    keep = b != 0
    return float(np.max(np.abs(a[keep] / b[keep] - 1)))


@pytest.mark.parametrize("nu", [0.0, 0.5, 2.0])
@pytest.mark.parametrize("form", ["number", "callable", "arrays"])
def test_uniform_lambda_makes_the_cone_sin_alpha_lambda_to_1_plus_nu(nu, form):
    lam = 0.8
    stimulus = {"number": lam, "callable": lambda R: np.full_like(R, lam),
                "arrays": (np.linspace(0, 5, 11), np.full(11, lam))}[form]
    shape = forward_shape(stimulus, 5.0, nu=nu)
    sin_alpha = lam ** (1 + nu)
    np.testing.assert_allclose(shape.dpsi_drho, sin_alpha, rtol=1e-12)
    np.testing.assert_allclose(shape.psi_mm, sin_alpha * shape.rho_mm, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(shape.rho_mm, lam ** -nu * shape.R_mm, rtol=1e-14)
    cos_alpha = math.sqrt(1 - sin_alpha ** 2)
    np.testing.assert_allclose(shape.z_mm, cos_alpha * shape.rho_mm, rtol=1e-12, atol=1e-14)
    assert shape.embeddable.all() and shape.embeddable_everywhere
    assert shape.height == pytest.approx(cos_alpha * lam ** -nu * 5.0, rel=1e-12)


ROUND_TRIPS = [
    (SphereCap(7.0), 10.0, 0.5), (SphereCap(3.0), 5.0, 0.0), (SphereCap(3.0), 5.0, 2.0),
    (SphereCap(5.0), 11.0, 0.5),  # past a hemisphere
    (SphereCap(1e4), 10.0, 0.5),  # nearly flat
    (UniformCone(sin_alpha=0.5), 6.0, 0.5),
    (TruncatedCone(2.0, 0.4), 7.0, 0.5), (TruncatedCone(2.0, 0.4), 7.0, 2.0),
    (Cylinder(2.0), 5.0, 0.5), (Cylinder(2.0), 5.0, 0.0),
    (NegativeK(2.0, 3.0), 5.0392296, 0.5),  # just inside the embedding limit
    (NegativeK(1.0, 2.0), 2.5, 2.0),
    (Profile.from_arrays(np.linspace(0, 6, 25), 3 * np.sin(np.linspace(0, 6, 25) / 3)), 5.0, 0.5),
]


@pytest.mark.parametrize("target, radius, nu", ROUND_TRIPS,
                         ids=[f"{t.kind}-{r}-nu{n}" for t, r, n in ROUND_TRIPS])
def test_inverse_then_forward_reproduces_the_target(target, radius, nu):
    d = design(target, radius, nu=nu, lam_min=0.05, n=201)
    shape = d.predicted_shape()
    assert shape.embeddable_everywhere, shape.message
    assert rel(shape.psi_mm, target.psi(shape.rho_mm)) < ROUND_TRIP
    assert rel(shape.rho_mm, d.rho_mm) < ROUND_TRIP
    np.testing.assert_allclose(shape.z_mm, d.z_mm, rtol=ROUND_TRIP, atol=ROUND_TRIP * d.height)
    assert shape.rim_radius == pytest.approx(d.rim_radius, rel=ROUND_TRIP)
    assert shape.height == pytest.approx(d.height, rel=ROUND_TRIP, abs=1e-14)


def test_round_trip_with_finite_differences_and_with_arrays():
    target = SphereCap(7.0)
    d = design(target, 10.0, n=401)
    by_difference = forward_shape(d.lambda_at, 10.0, n=101)
    assert rel(by_difference.psi_mm, target.psi(by_difference.rho_mm)) < ROUND_TRIP
    np.testing.assert_allclose(by_difference.z_mm, 7.0 * (1 - np.cos(by_difference.rho_mm / 7.0)),
                               rtol=1e-9, atol=1e-12)
    by_arrays = forward_shape((d.R_mm, d.lambda_par), n=101)
    assert by_arrays.radius == 10.0 and by_arrays.hole == 0.0
    assert rel(by_arrays.psi_mm, target.psi(by_arrays.rho_mm)) < ROUND_TRIP


def test_annulus_forward_starts_at_the_hole():
    d = design(Cylinder(2.0), 5.0)
    shape = forward_shape((d.R_mm, d.lambda_par))
    assert shape.hole == 2.0 and shape.rho_mm[0] == 0.0 and shape.psi_mm[0] == pytest.approx(2.0)
    np.testing.assert_allclose(shape.psi_mm, 2.0, rtol=1e-8)
    np.testing.assert_allclose(shape.z_mm, shape.rho_mm, rtol=1e-7, atol=1e-9)


def test_non_embeddable_stimulus_is_flagged_with_the_radii():
    shape = forward_shape(lambda R: 0.5 + 0.08 * R, 5.0, dlam_par=lambda R: np.full_like(R, 0.08))
    slope_at_rim = (0.5 + 0.16 * 5.0) * (0.5 + 0.08 * 5.0) ** 0.5
    assert shape.dpsi_drho[-1] == pytest.approx(slope_at_rim, rel=1e-12)
    assert not shape.embeddable_everywhere and not shape.embeddable[-1] and shape.embeddable[0]
    assert np.isnan(shape.z_mm[-1]) and np.isfinite(shape.z_mm[0]) and math.isnan(shape.height)
    assert "no embedding" in shape.message and "for R in [" in shape.message and "5] mm" in shape.message
    # |dpsi/drho| = 1 where (0.5 + 0.16 R) sqrt(0.5 + 0.08 R) = 1
    first = shape.R_mm[~shape.embeddable][0]
    assert (0.5 + 0.16 * first) * math.sqrt(0.5 + 0.08 * first) == pytest.approx(1.0, abs=0.02)
    with pytest.raises(DesignError, match="no embedding"):
        shape.require_embeddable()


@pytest.mark.parametrize("call, message", [
    (lambda: forward_shape(lambda R: 0.9 - 0.2 * R, 5.0), r"finite and > 0; it is not for R in \[4.5"),
    (lambda: forward_shape(-1.0, 5.0), "lambda_par=-1.0 must be a finite number > 0"),
    (lambda: forward_shape(0.8, None), "radius=None must be a finite length"),
    (lambda: forward_shape(0.8, 5.0, hole=6.0), "hole=6 mm must be smaller than radius=5 mm"),
    (lambda: forward_shape(([0, 1, 1], [0.9, 0.9, 0.9])), "strictly increasing R_mm"),
    (lambda: forward_shape(([0, 1, 2], [0.9, 0.9, 0.9]), 3.0), r"must lie inside the data's R range \[0, 2\] mm"),
    (lambda: forward_shape("abc", 5.0), "a number, a callable of R"),
    (lambda: forward_shape(0.8, 5.0, nu=-1), "nu=-1 must be a finite number >= 0"),
])
def test_forward_errors(call, message):
    with pytest.raises(DesignError, match=message):
        call()


def test_shape_is_frozen_and_describes_itself():
    shape = forward_shape(0.9, 4.0, n=5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        shape.radius = 1.0
    with pytest.raises(ValueError):
        shape.z_mm[0] = 1.0
    info = shape.describe()
    assert info["embeddable"] and info["rim_radius_mm"] == pytest.approx(3.6)
    assert shape.require_embeddable() is shape
