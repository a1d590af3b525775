"""Long input curves: simplified to 1 % of the tooth before snapping (near-linear time),
the deviation still measured from the curve as given."""
import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from maskgen.patterns import snap, snap_polyline
from maskgen.patterns._distance import hausdorff_mm
from maskgen.patterns.snap import SIMPLIFY_FRACTION


def ellipse(n, a=6.0, b=4.0):
    t = np.linspace(0, 2 * np.pi, n)
    pts = np.column_stack([a * np.cos(t), b * np.sin(t)])
    pts[-1] = pts[0]
    return pts


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_indexed_hausdorff_distance_is_shapelys(seed):
    rng = np.random.default_rng(seed)
    a = np.cumsum(rng.normal(size=(300, 2)), axis=0)
    b = np.cumsum(rng.normal(size=(40, 2)), axis=0) + rng.normal(size=2)
    b[5] = b[4]  # a repeated vertex: a zero-length segment
    expected = shapely.hausdorff_distance(LineString(a), LineString(b))
    assert hausdorff_mm(a, b) == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert hausdorff_mm(b, a) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_a_long_curve_measured_in_pieces_gives_the_same_distance(monkeypatch):
    import maskgen.patterns._distance as distance

    rng = np.random.default_rng(3)
    a = np.cumsum(rng.normal(size=(300, 2)), axis=0)
    b = np.cumsum(rng.normal(size=(40, 2)), axis=0)
    whole = hausdorff_mm(a, b)
    monkeypatch.setattr(distance, "CHUNK", 7)  # pieces of 7 segments and 7 vertices
    assert hausdorff_mm(a, b) == whole == shapely.hausdorff_distance(LineString(a), LineString(b))


def sine(n):
    t = np.linspace(0, 1, n)
    return np.column_stack([20 * t - 10, 3 * np.sin(6 * t)])


def test_a_dense_curve_snaps_as_its_sparse_sampling_does():
    tooth = 0.5
    tolerance = SIMPLIFY_FRACTION * tooth
    dense = snap_polyline(sine(20_001), lam_par=0.8, tooth=tooth)
    sparse = snap_polyline(sine(2_001), lam_par=0.8, tooth=tooth)
    assert dense.curve_points < 2_000 and dense.simplify_tolerance_mm == tolerance
    # the zig-zag depends on the curve only to within the simplification's tolerance
    assert dense.points.shape == sparse.points.shape
    assert np.abs(dense.points - sparse.points).max() < 2 * tolerance
    # a ring may start on another of its equally balanced teeth: compared as curves
    ring = snap_polyline(ellipse(20_001), lam_par=0.8, tooth=tooth)
    assert hausdorff_mm(ring.points, snap_polyline(ellipse(2_001), lam_par=0.8, tooth=tooth).points) \
        < 2 * tolerance
    # the deviation is from the curve as given (GEOS's own measure of it)
    given = shapely.hausdorff_distance(LineString(ring.points), LineString(ellipse(20_001)))
    assert ring.max_deviation_mm == pytest.approx(given, rel=1e-12)


def test_the_layout_says_the_curve_was_simplified():
    layout = snap(ellipse(5_001), lam_par=0.8, tooth=0.5)
    assert layout.params["simplify_tolerance_mm"] == pytest.approx(0.005)
    assert layout.predictions["curve_points_snapped"] < 5_001
    assert any("simplified from 5001 to" in note for note in layout.notes)
    few = snap(ellipse(41), lam_par=0.8, tooth=2.0)  # nothing to spare: no note
    assert few.notes == () and few.predictions["curve_points_snapped"] == 41
