"""Director fields: analytic kinds, CSV grids, 16-bit images, line-field interpolation."""
import math

import numpy as np
import pytest
from PIL import Image

from maskgen.director import DirectorField, parse_director
from maskgen.director.field import parse_center
from maskgen.director.files import read_grid_csv
from maskgen.errors import FileFormatError, GeometryError, MaskgenError


def test_analytic_kinds_point_where_their_formula_says():
    xy = np.array([[2.0, 0.0], [0.0, 3.0], [-1.0, -1.0]])
    az = parse_director("azimuthal").vectors(xy)
    np.testing.assert_allclose(az, [[0, 1], [-1, 0], [1 / math.sqrt(2), -1 / math.sqrt(2)]], atol=1e-15)
    rad = parse_director("radial").vectors(xy)
    np.testing.assert_allclose(rad, xy / np.hypot(*xy.T)[:, None], atol=1e-15)
    sp = parse_director("spiral:30").vectors(xy[:1])
    np.testing.assert_allclose(sp, [[math.cos(math.radians(30)), math.sin(math.radians(30))]])
    assert parse_director("x").angle_rad(xy).tolist() == [0.0, 0.0, 0.0]


def test_centre_is_a_reported_defect_and_never_nan():
    f = parse_director("azimuthal", center_mm=(1.0, -2.0))
    assert [d.as_dict() for d in f.defects] == [{"x_mm": 1.0, "y_mm": -2.0, "charge": 1.0}]
    at = f.angle_rad(np.array([[1.0, -2.0]]))
    assert np.isfinite(at).all()
    assert parse_director("x").defects == ()


def test_angles_are_a_line_field():
    a = parse_director("azimuthal").angle_rad(np.array([[1.0, 0.0], [-1.0, 0.0], [0, -1.0]]))
    assert np.all((a > -math.pi / 2) & (a <= math.pi / 2))
    np.testing.assert_allclose(a, [math.pi / 2, math.pi / 2, 0.0], atol=1e-15)


def _write_grid(path, fn):
    xs, ys = np.linspace(-2, 2, 5), np.linspace(-1, 1, 3)
    with open(path, "w") as f:
        f.write("x_mm,y_mm,angle_deg\n")
        for y in ys[::-1]:
            for x in xs:
                f.write(f"{x},{y},{fn(x, y)}\n")


def test_csv_grid_interpolates_mod_180(tmp_path):
    # 179 deg and 1 deg are 2 deg apart as lines: their midpoint is 0 deg, not 90
    path = tmp_path / "d.csv"
    _write_grid(path, lambda x, y: 179.0 if x < 0 else 1.0)
    f = parse_director(str(path))
    mid = f.angle_rad(np.array([[-0.5, 0.0], [-1.5, 0.3]]))
    assert abs(mid[0]) < 1e-12
    assert math.isclose(mid[1], math.radians(-1.0), rel_tol=1e-12)
    assert f.defects == ()
    assert f.describe()["grid_nodes"] == [5, 3]


def test_grid_reproduces_a_smooth_field_and_finds_a_half_defect(tmp_path):
    path = tmp_path / "half.csv"
    # a -1/2 ... +1/2 defect: angle = phi/2 about (0.5, 0.5), winding by pi round it
    _write_grid(path, lambda x, y: math.degrees(0.5 * math.atan2(y - 0.5, x - 0.5)))
    f = parse_director(str(path))
    charges = [d.charge for d in f.defects]
    assert charges == [0.5]
    d = f.defects[0]
    assert (d.x_mm, d.y_mm) == (0.5, 0.5)
    assert np.isfinite(f.angle_rad(np.array([[0.5, 0.5]]))).all()


def test_grid_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,a\n0,0,1\n1,0,2\n0,1,3\n")
    with pytest.raises(FileFormatError, match="do not fill"):
        read_grid_csv(bad)
    bad.write_text("0,0,1\n1,0,nan\n0,1,3\n1,1,3\n")
    with pytest.raises(FileFormatError, match="not a finite number"):
        read_grid_csv(bad)
    with pytest.raises(MaskgenError, match="no such file"):
        parse_director(str(tmp_path / "missing.csv"))
    with pytest.raises(GeometryError, match="spiral:ANGLE"):
        parse_director("helical")
    with pytest.raises(GeometryError, match=r"\[-180, 180\]"):
        parse_director("spiral:nan")
    with pytest.raises(GeometryError, match="X,Y"):
        parse_center("1;2;3")


def test_16_bit_image_with_dpi(tmp_path):
    h, w = 4, 6
    values = np.tile(np.arange(w, dtype=np.uint16) * 6000, (h, 1))
    values[0, :] = 65535 // 2  # the top row: 90 deg
    path = tmp_path / "dir.png"
    Image.fromarray(values).save(path)
    with pytest.raises(GeometryError, match="--director-dpi"):
        parse_director(str(path))
    f = parse_director(str(path), dpi=25.4, center_mm=(10.0, 0.0))  # 1 mm pixels
    g = f.grid
    np.testing.assert_allclose(g.xs, 10 + np.arange(w) - 2.5)
    np.testing.assert_allclose(g.ys, np.arange(h) - 1.5)
    # row 0 of the image is the top: the largest y
    assert math.isclose(g.angle_rad[-1, 0], math.radians(180 * (65535 // 2) / 65535))
    assert math.isclose(g.angle_rad[0, 1], math.radians(180 * 6000 / 65535))


def test_uniform_angle_round_trip():
    f = parse_director("uniform:30")
    assert f.spec() == "uniform:30"
    assert parse_director(f.spec()) == f
    assert isinstance(f, DirectorField)


def test_an_8_bit_image_is_refused(tmp_path):
    path = tmp_path / "eight.png"
    Image.fromarray(np.zeros((3, 3), dtype=np.uint8)).save(path)
    with pytest.raises(FileFormatError, match="16-bit"):
        parse_director(str(path), dpi=100)
