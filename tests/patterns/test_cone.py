import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maskgen.check import check_layout
from maskgen.errors import MaskgenError, PatternError
from maskgen.isometry import isometric_shape
from maskgen.patterns import anticone, array, cone
from maskgen.patterns.cone import expected_array_tips

LAMBDAS = [0.5, 0.8, 0.9, 0.99, 1 - 1e-9]
NUS = [0.25, 0.5, 2.0]


def mismatch(layout):
    seg = layout.interfaces()
    return layout.material.length_mismatch(seg[:, 1] - seg[:, 0])


@pytest.mark.parametrize("lam", LAMBDAS)
@pytest.mark.parametrize("nu", NUS)
@pytest.mark.parametrize("builder", [cone, anticone, lambda **k: array(nx=3, ny=2, **k)])
def test_interfaces_compatible_and_areas_add_up(builder, lam, nu):
    lay = builder(lam_par=lam, nu=nu)
    assert lay.sheet.is_valid and lay.lit.is_valid and lay.dark.is_valid
    assert len(lay.interfaces()) >= 4
    assert mismatch(lay).max() < 1e-9
    assert lay.lit.area + lay.dark.area == pytest.approx(lay.sheet.area, rel=1e-12)
    assert check_layout(lay).success


@pytest.mark.parametrize("lam", [0.5, 0.8, 0.99])
@pytest.mark.parametrize("nu", NUS)
def test_cone_tip_is_omega_and_anticone_minus_omega(lam, nu):
    c, a = cone(lam_par=lam, nu=nu), anticone(lam_par=lam, nu=nu)
    omega = c.material.cone_deficit_rad
    assert len(c.tips) == 1 and len(a.tips) == 1
    assert (c.tips[0].x_mm, c.tips[0].y_mm) == (0.0, 0.0)
    assert c.tips[0].angle_rad == pytest.approx(omega, rel=1e-9)
    assert a.tips[0].angle_rad == pytest.approx(-omega, rel=1e-9)
    assert c.tips[0].kind == "deficit" and a.tips[0].kind == "surplus"


@pytest.mark.parametrize("nu", NUS)
def test_rays_meet_the_edge_where_physics_says(nu):
    lay = cone(lam_par=0.8, nu=nu, size=20)
    g = lay.material.gamma
    l = 10.0
    expected = (l / g, l) if g > 1 else (l, g * l)
    ends = lay.interfaces().reshape(-1, 2)
    far = ends[np.hypot(*ends.T) > 1e-9]
    assert np.min(np.hypot(far[:, 0] - expected[0], far[:, 1] - expected[1])) < 1e-12


@pytest.mark.parametrize("nx,ny", [(1, 1), (2, 2), (3, 2), (4, 1)])
@pytest.mark.parametrize("nu", NUS)
def test_array_tips_match_closed_form(nx, ny, nu):
    lay = array(lam_par=0.8, nu=nu, nx=nx, ny=ny, width=30, height=20)
    expected = expected_array_tips(lay)
    got = [(t.x_mm, t.y_mm, t.angle_rad) for t in lay.tips]
    assert len(got) == len(expected)
    for (x, y, a), (ex, ey, ea) in zip(got, expected):
        assert (x, y) == pytest.approx((ex, ey), abs=1e-9)
        assert a == pytest.approx(ea, rel=1e-9)
    # Gauss-Bonnet per period: interior kinks balance the cones up to the boundary
    assert sum(t.angle_rad > 0 for t in lay.tips) == nx * ny


def test_array_lines_continue_across_cells():
    lay = array(lam_par=0.8, nu=0.5, nx=2, ny=2, size=40)
    # every interior ray end is shared by exactly two interface segments
    ends = np.round(lay.interfaces().reshape(-1, 2), 9)
    uniq, counts = np.unique(ends, axis=0, return_counts=True)
    interior = np.all(np.abs(uniq) < 20 - 1e-9, axis=1)
    assert np.all(counts[interior] >= 2)


def test_predictions():
    lay = cone(lam_par=0.8, nu=0.5, size=20)
    assert lay.predictions["omega_deg"] == pytest.approx(35.994359900640056)
    assert lay.predictions["pyramid_height_mm"] == pytest.approx(10 * math.sqrt(1 - 0.64))
    lay2 = cone(lam_par=0.8, nu=2.0, size=20)  # gamma < 1: total height l sqrt(lam_perp^2 - 1)
    assert lay2.predictions["pyramid_height_mm"] == pytest.approx(10 * math.sqrt(lay2.material.lam_perp**2 - 1))


@pytest.mark.parametrize("name", ["cone", "anticone", "array"])
@pytest.mark.parametrize("nu", [0.5, 2.0])
def test_isometry_metric_matches_target(name, nu):
    """Geometry vs metric: the fold map's Jacobian gives diag(lam^2, lam_perp^2) where lit."""
    builder = {"cone": cone, "anticone": anticone, "array": lambda **k: array(nx=2, ny=3, **k)}[name]
    lay = builder(lam_par=0.8, nu=nu)
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = lay.sheet.bounds
    pts = rng.uniform([x0, y0], [x1, y1], size=(400, 2))
    h = 1e-6
    fx = (isometric_shape(lay, pts + [h, 0]) - isometric_shape(lay, pts - [h, 0])) / (2 * h)
    fy = (isometric_shape(lay, pts + [0, h]) - isometric_shape(lay, pts - [0, h])) / (2 * h)
    import shapely

    lit = shapely.contains_xy(lay.lit, pts[:, 0], pts[:, 1])
    near = shapely.distance(shapely.points(pts), lay.lit.boundary) < 1e-4
    m = lay.material
    ok = ~near
    g11 = np.einsum("ij,ij->i", fx, fx)
    g22 = np.einsum("ij,ij->i", fy, fy)
    g12 = np.einsum("ij,ij->i", fx, fy)
    np.testing.assert_allclose(g11[ok & lit], m.lam_par**2, atol=1e-6)
    np.testing.assert_allclose(g22[ok & lit], m.lam_perp**2, atol=1e-6)
    np.testing.assert_allclose(g11[ok & ~lit], 1.0, atol=1e-6)
    np.testing.assert_allclose(g22[ok & ~lit], 1.0, atol=1e-6)
    np.testing.assert_allclose(g12[ok], 0.0, atol=1e-6)


def test_nu_zero_cone_refused():
    with pytest.raises(PatternError, match="nu=0"):
        cone(lam_par=0.8, nu=0.0)


@pytest.mark.parametrize("kw", [{"size": -1}, {"size": 0}, {"size": float("nan")}, {"width": 1e9}])
def test_bad_sizes(kw):
    with pytest.raises(MaskgenError, match="mm"):
        cone(lam_par=0.8, **kw)


@pytest.mark.parametrize("kw,match", [({"nx": 0}, "nx"), ({"ny": 1.5}, "ny"), ({"nx": True}, "nx")])
def test_bad_counts(kw, match):
    with pytest.raises(PatternError, match=match):
        array(lam_par=0.8, **kw)


@settings(max_examples=60, deadline=None)
@given(lam=st.floats(0.3, 1 - 1e-9), nu=st.floats(0.1, 3.0), w=st.floats(1, 200),
       h=st.floats(1, 200), nx=st.integers(1, 4), ny=st.integers(1, 4))
def test_array_property(lam, nu, w, h, nx, ny):
    lay = array(lam_par=lam, nu=nu, width=w, height=h, nx=nx, ny=ny)
    assert lay.lit.is_valid
    assert mismatch(lay).max() < 1e-9
    assert lay.lit.area + lay.dark.area == pytest.approx(lay.sheet.area, rel=1e-9)
    assert sum(t.angle_rad > 0 for t in lay.tips) == nx * ny
