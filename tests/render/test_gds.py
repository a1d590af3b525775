"""GDSII: units, cell, layers, hole-free polygons, metadata, reader."""
from __future__ import annotations

import gdstk
import pytest
import shapely
from shapely.geometry import Polygon, box

from maskgen.errors import FileFormatError
from maskgen.render import RenderOptions, Tone, gds_bytes, read_gds
from maskgen.render.gds import cell_name
from tests.render.conftest import assert_same_geometry, provenance_for


def render(layout, tmp_path, **kwargs):
    path = tmp_path / "mask.gds"
    path.write_bytes(gds_bytes(layout, RenderOptions(**kwargs), provenance_for(layout)))
    return path, gdstk.read_gds(str(path))


def test_units_cell_and_layers(layouts, tmp_path):
    _, lib = render(layouts["snap_ellipse_outside"], tmp_path)
    assert lib.unit == pytest.approx(1e-6) and lib.precision == pytest.approx(1e-9)
    (cell,) = lib.top_level()
    assert cell.name == "snap"
    assert {p.layer for p in cell.polygons} == {1, 2, 3, 4, 10}
    assert {label.layer for label in cell.labels} == {63}
    assert all(len(label.text) <= 512 for label in cell.labels)


@pytest.mark.parametrize("tone", list(Tone), ids=lambda t: t.value)
def test_drawn_layer_is_the_opaque_region(layouts, tmp_path, tone):
    layout = layouts["snap_ellipse"]
    _, lib = render(layout, tmp_path, tone=tone, label=False, marks=False, scale_bar=False)
    (cell,) = lib.top_level()
    pieces = [Polygon(p.points / 1000.0) for p in cell.polygons if p.layer == 10]
    on_sheet = [p for p in pieces if p.intersects(layout.sheet)]
    assert all(p.is_valid for p in on_sheet)  # hole-free pieces, no keyhole slits
    opaque = layout.dark if tone is Tone.LIT_CLEAR else layout.lit
    assert_same_geometry(shapely.union_all(on_sheet), opaque)


def test_metadata_and_mirror(layouts, tmp_path):
    layout = layouts["anticone"]
    path, _ = render(layout, tmp_path, mirror=True, tone="lit-opaque")
    sheet, lit, meta = read_gds(path)
    assert meta["mirror"] is True and meta["tone"] == "lit-opaque" and meta["pattern"] == "anticone"
    assert_same_geometry(lit, layout.lit)
    assert_same_geometry(sheet, layout.sheet)


def test_user_gds_with_keyholed_polygon_and_no_sheet(tmp_path):
    lib = gdstk.Library(unit=1e-6, precision=1e-9)
    cell = lib.new_cell("TOP")
    frame = gdstk.boolean(gdstk.rectangle((0, 0), (4000, 3000)),
                          gdstk.rectangle((1000, 1000), (2000, 2000)), "not", layer=2)
    cell.add(*frame)  # one keyholed polygon: gdstk's own way of drawing a hole
    cell.add(gdstk.rectangle((5000, 0), (6000, 1000), layer=2))
    cell.add(gdstk.rectangle((5500, 0), (6500, 1000), layer=2))  # overlaps: GDSII adds up
    path = tmp_path / "user.gds"
    lib.write_gds(str(path))
    sheet, lit, meta = read_gds(path)
    expected = box(0, 0, 4, 3).difference(box(1, 1, 2, 2)).union(box(5, 0, 6.5, 1))
    assert_same_geometry(lit, expected, tol=1e-9)
    assert_same_geometry(sheet, box(0, 0, 6.5, 3), tol=1e-9)
    assert meta == {}


def test_bad_gds(tmp_path):
    bad = tmp_path / "bad.gds"
    bad.write_bytes(b"not a stream")
    with pytest.raises(FileFormatError):
        read_gds(bad)
    with pytest.raises(FileFormatError, match="no such GDSII file"):
        read_gds(tmp_path / "absent.gds")
    lib = gdstk.Library()
    lib.new_cell("EMPTY").add(gdstk.rectangle((0, 0), (1, 1), layer=7))
    lib.write_gds(str(bad))
    with pytest.raises(FileFormatError, match="layer 2"):
        read_gds(bad)


def test_cell_names_are_gdsii_safe():
    assert cell_name("bi strip/2") == "bi_strip_2"
    assert len(cell_name("x" * 50)) == 32
