"""Compatible curves: log spirals against the closed form, lit-metric length mismatch."""
import math

import numpy as np
import pytest

from maskgen.director import lit_length_mismatch, log_spiral, parse_director, trace
from maskgen.errors import GeometryError
from maskgen.material import Material


@pytest.mark.parametrize("lam_par, nu", [(0.8, 0.5), (0.95, 0.5), (0.6, 2.0)])
@pytest.mark.parametrize("family", [1, -1])
def test_azimuthal_families_are_the_log_spirals(lam_par, nu, family):
    field = parse_director("azimuthal", center_mm=(0.5, -0.25))
    material = Material(lam_par, nu)
    start = (4.0, 1.0)
    curve = trace(field, material, start, family=family, length=3.0)
    assert curve.stopped == "length"
    s = np.linspace(0.0, curve.length_mm, 401)
    exact = log_spiral(field, material, start, s, family=family)
    assert np.abs(curve.evaluate(s) - exact).max() <= 1e-9
    # the closed form itself: r = r0 exp(-+ phi tan theta) about the centre
    r = np.hypot(exact[:, 0] - 0.5, exact[:, 1] + 0.25)
    phi = np.unwrap(np.arctan2(exact[:, 1] + 0.25, exact[:, 0] - 0.5))
    np.testing.assert_allclose(r, r[0] * np.exp(-family * (phi - phi[0]) * math.tan(material.theta_rad)),
                               rtol=1e-12)


def test_walking_the_other_way_follows_the_same_spiral_outwards():
    field, material = parse_director("azimuthal"), Material(0.8)
    curve = trace(field, material, (2.0, 0.0), family=1, heading=(1.0, 0.0), length=2.0)
    s = np.linspace(0, 2.0, 50)
    exact = log_spiral(field, material, (2.0, 0.0), s, family=1, outward=True)
    assert np.abs(curve.evaluate(s) - exact).max() <= 1e-9
    assert np.hypot(*curve.end) > 2.0


@pytest.mark.parametrize("spec", ["azimuthal", "radial", "spiral:30", "uniform:20"])
def test_every_traced_step_keeps_its_length_in_the_lit_metric(spec):
    field, material = parse_director(spec), Material(0.8)
    for family in (1, -1):
        curve = trace(field, material, (3.0, 1.0), family=family, length=4.0, defect_core_mm=0.2)
        mismatch = lit_length_mismatch(field, material, curve)
        assert len(mismatch) == curve.nit and mismatch.max() <= 1e-9


def test_the_mismatch_measure_sees_an_incompatible_curve():
    # traced for lambda 0.9 but lit at 0.8: theta differs by ~2 deg
    field = parse_director("azimuthal")
    curve = trace(field, Material(0.9), (3.0, 0.0), family=1, length=1.0)
    assert lit_length_mismatch(field, Material(0.8), curve).max() > 1e-3


def test_stops_at_a_boundary_and_before_a_defect():
    field, material = parse_director("azimuthal"), Material(0.8)
    out = trace(field, material, (1.0, 0.0), family=-1, length=10.0,
                inside=lambda x: 3.0 - math.hypot(x[0], x[1]))
    assert out.stopped == "boundary" and abs(math.hypot(*out.end) - 3.0) < 1e-12
    assert math.isclose(out.length_mm, 2.0 / math.sin(material.theta_rad), rel_tol=1e-12)
    inward = trace(field, material, (1.0, 0.0), family=1, length=10.0, defect_core_mm=0.01)
    assert inward.stopped == "defect" and abs(math.hypot(*inward.end) - 0.01) < 1e-12
    with pytest.raises(GeometryError, match="defect"):
        trace(field, material, (0.0, 0.0), length=1.0, defect_core_mm=0.01)
    with pytest.raises(GeometryError, match="family"):
        trace(field, material, (1.0, 0.0), family=2, length=1.0)


def test_grid_field_traces_compatible_curves(tmp_path):
    # the azimuthal field sampled on a grid: its curves stay close to the log spiral and
    # are compatible with the interpolated field they follow
    xs = np.linspace(1.0, 5.0, 41)
    path = tmp_path / "az.csv"
    with open(path, "w") as f:
        for y in xs:
            for x in xs:
                f.write(f"{x},{y},{math.degrees(math.atan2(y, x)) + 90}\n")
    grid, exact_field = parse_director(str(path)), parse_director("azimuthal")
    material = Material(0.8)
    curve = trace(grid, material, (3.0, 2.0), family=1, length=1.5)
    assert lit_length_mismatch(grid, material, curve).max() <= 1e-9
    outward = bool(np.hypot(*curve.end) > np.hypot(3.0, 2.0))  # a grid's n has no sign
    exact = log_spiral(exact_field, material, (3.0, 2.0), curve.s, family=1, outward=outward)
    assert np.abs(curve.points - exact).max() < 1e-3


def test_polyline_chords():
    field, material = parse_director("azimuthal"), Material(0.8)
    curve = trace(field, material, (3.0, 0.0), family=-1, length=2.0)
    pts = curve.polyline(lambda p: 0.05 * np.hypot(p[:, 0], p[:, 1]))
    steps = np.hypot(*np.diff(pts, axis=0).T)
    assert steps.max() <= 0.05 * 3.0 * 1.6 + 1e-12
    np.testing.assert_array_equal(pts[-1], curve.end)
