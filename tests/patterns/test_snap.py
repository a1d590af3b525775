import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maskgen.check import check_layout
from maskgen.errors import GeometryError, PatternError
from maskgen.patterns import snap, snap_polyline


def ellipse(a=5.0, b=3.0, n=200):
    t = np.linspace(0, 2 * np.pi, n)
    return np.column_stack([a * np.cos(t), b * np.sin(t)])


@pytest.mark.parametrize("lam", [0.5, 0.8, 0.9, 0.99, 1 - 1e-9])
@pytest.mark.parametrize("nu", [0.25, 0.5, 2.0])
def test_closed_curve_snapped_compatible(lam, nu):
    lay = snap(ellipse(), lam_par=lam, nu=nu, tooth=0.8)
    seg = lay.interfaces()
    vec = seg[:, 1] - seg[:, 0]
    long = np.hypot(*vec.T) > 1e-6
    assert lay.material.length_mismatch(vec[long]).max() < 1e-9
    assert lay.lit.is_valid
    assert lay.lit.area + lay.dark.area == pytest.approx(lay.sheet.area, rel=1e-12)
    assert check_layout(lay).success


def test_deviation_shrinks_with_tooth():
    devs = [snap_polyline(ellipse(), lam_par=0.8, tooth=t).max_deviation_mm for t in (2.0, 1.0, 0.5, 0.25)]
    assert all(b < a for a, b in zip(devs, devs[1:]))
    # first-order: halving the tooth roughly halves the deviation
    rate = np.polyfit(np.log([2.0, 1.0, 0.5, 0.25]), np.log(devs), 1)[0]
    assert 0.8 < rate < 1.2


def test_deviation_is_hausdorff_and_area_close():
    res = snap_polyline(ellipse(), lam_par=0.8, tooth=0.5)
    import shapely
    from shapely.geometry import LineString, Polygon

    assert res.max_deviation_mm == pytest.approx(
        shapely.hausdorff_distance(LineString(res.points), LineString(ellipse())))
    assert Polygon(res.points).area == pytest.approx(Polygon(ellipse()).area, rel=0.05)


def test_open_curve_splits_sheet_left_lit():
    lay = snap([[-10, -3], [10, 4]], lam_par=0.8, tooth=1.0, sheet_bounds=(-10, -10, 10, 10))
    assert lay.lit.area == pytest.approx(200 - 10, rel=0.05)  # left of the line, above it
    assert lay.lit.contains(__import__("shapely").Point(0, 8))
    right = snap([[-10, -3], [10, 4]], lam_par=0.8, tooth=1.0, sheet_bounds=(-10, -10, 10, 10),
                 lit_side="right")
    assert right.lit.area + lay.lit.area == pytest.approx(400, rel=1e-9)
    assert check_layout(lay).success


def test_compatible_line_is_kept_exactly():
    from maskgen.material import Material

    th = Material(0.8).theta_rad
    line = [[0, 0], [10 * np.cos(th), 10 * np.sin(th)]]
    res = snap_polyline(line, lam_par=0.8, tooth=1.0)
    assert res.max_deviation_mm < 1e-9


@pytest.mark.parametrize("pts,exc", [([[0, 0]], GeometryError), ([[0, 0], [0, 0]], GeometryError),
                                     ([[0, 0], [np.nan, 1]], GeometryError)])
def test_bad_curves(pts, exc):
    with pytest.raises(exc):
        snap_polyline(pts, lam_par=0.8, tooth=1.0)


def test_open_curve_ending_inside_refused():
    with pytest.raises(GeometryError, match="inside the sheet"):
        snap([[0, 0], [5, 5]], lam_par=0.8, tooth=1.0, sheet_bounds=(-10, -10, 10, 10))


def test_bad_tooth():
    with pytest.raises(PatternError, match="tooth"):
        snap(ellipse(), lam_par=0.8, tooth=0)


@settings(max_examples=40, deadline=None)
@given(lam=st.floats(0.4, 0.999), nu=st.floats(0.2, 2.5), tooth=st.floats(0.2, 1.5),
       a=st.floats(3, 10), b=st.floats(3, 10))
def test_snap_property(lam, nu, tooth, a, b):
    res = snap_polyline(ellipse(a, b), lam_par=lam, nu=nu, tooth=tooth)
    vec = np.diff(res.points, axis=0)
    from maskgen.material import Material

    long = np.hypot(*vec.T) > 1e-6
    assert Material(lam, nu).length_mismatch(vec[long]).max() < 1e-9
    # a tooth across a chord of length s stands at most (s/2) max(gamma, 1/gamma) off it
    gamma = Material(lam, nu).gamma
    assert res.max_deviation_mm <= 0.5 * tooth * max(gamma, 1 / gamma) * 1.05 + 1e-9


@pytest.mark.parametrize("noise", [0.0, 1e-12, 1e-9, 1e-7, 1e-5])
def test_resnapping_a_snapped_curve_with_file_rounding_noise(noise):
    """A zig-zag read back from a file (coordinates rounded) snaps to itself."""
    first = snap_polyline(ellipse(), lam_par=0.8, tooth=0.7)
    pts = first.points + np.random.default_rng(3).normal(0, noise, first.points.shape)
    pts[-1] = pts[0]
    again = snap(pts, lam_par=0.8, tooth=0.7)
    assert again.predictions["max_deviation_mm"] < 10 * noise + 1e-12
    assert check_layout(again).success


def test_no_legs_below_min_leg_of_a_tooth():
    res = snap_polyline(ellipse(), lam_par=0.8, tooth=1.0)
    seg = np.hypot(*np.diff(res.points, axis=0).T)
    assert seg.min() > 0.02  # mm: every leg printable (>= min_leg of its chord, less rounding)
