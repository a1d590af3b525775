"""DXF R12: header units, only closed zero-width polylines, layers, hole splitting, readers."""
from __future__ import annotations

import io

import ezdxf
import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon, box

from maskgen.errors import FileFormatError
from maskgen.render import RenderOptions, Tone, dxf_bytes, read_dxf, read_dxf_paths
from tests.render.conftest import assert_same_geometry, provenance_for


def render(layout, **kwargs):
    data = dxf_bytes(layout, RenderOptions(**kwargs), provenance_for(layout))
    return data, ezdxf.read(io.StringIO(data.decode("cp1252")))


def rings_on(doc, layer: str) -> list[Polygon]:
    return [Polygon([tuple(v)[:2] for v in e.points()])
            for e in doc.modelspace().query(f"POLYLINE[layer=='{layer}']")]


def test_r12_header_in_mm(layouts):
    _, doc = render(layouts["cone"], label=False)
    assert doc.dxfversion == "AC1009"
    assert doc.header["$INSUNITS"] == 4 and doc.header["$MEASUREMENT"] == 1


def test_only_closed_zero_width_polylines(layouts):
    _, doc = render(layouts["snap_ellipse_outside"], scale_bar=True, label=True)
    kinds = {e.dxftype() for e in doc.modelspace()}
    assert kinds == {"POLYLINE", "POINT", "INSERT"}
    assert {e.dxf.layer for e in doc.modelspace().query("INSERT")} == {"LABELS", "DRAWN"}
    glyphs = [e for b in doc.blocks if b.name.startswith("MASKGEN_GLYPH_") for e in b]
    for e in [*doc.modelspace().query("POLYLINE"), *glyphs]:
        assert e.dxftype() == "POLYLINE" and e.is_closed and e.is_2d_polyline
        assert e.dxf.get("default_start_width", 0) == 0 and e.dxf.get("default_end_width", 0) == 0
    assert glyphs and {e.dxf.layer for e in glyphs} == {"0"}  # drawn on the INSERT's layer
    (point,) = doc.modelspace().query("POINT")
    assert point.dxf.layer == "META"
    assert {layer.dxf.name for layer in doc.layers} >= {"SHEET", "LIT", "MARKS", "LABELS", "DRAWN", "META"}
    assert doc.layers.get("META").is_off()


@pytest.mark.parametrize("tone", list(Tone), ids=lambda t: t.value)
def test_drawn_is_the_opaque_region_in_hole_free_pieces(layouts, tone):
    layout = layouts["snap_ellipse"]  # lit-clear: sheet minus an ellipse, a ring with a hole
    _, doc = render(layout, tone=tone, label=False, scale_bar=False, marks=False)
    pieces = [p for p in rings_on(doc, "DRAWN") if p.intersects(layout.sheet)]
    assert all(p.is_valid for p in pieces)
    opaque = layout.dark if tone is Tone.LIT_CLEAR else layout.lit
    assert_same_geometry(shapely.union_all(pieces), opaque)
    assert sum(p.area for p in pieces) == pytest.approx(opaque.area, rel=1e-12)  # no overlaps
    if tone is Tone.LIT_CLEAR:
        assert len(pieces) >= 2  # the ring around the ellipse was split


def _exploded(doc, layer: str) -> list[np.ndarray]:
    """Rings on ``layer`` with every INSERT expanded (what a shop's CAM sees)."""
    rings = []
    for e in doc.modelspace().query(f"*[layer=='{layer}']"):
        parts = e.virtual_entities() if e.dxftype() == "INSERT" else [e]
        rings += [np.array([tuple(v)[:2] for v in p.points()]) for p in parts]
    return rings


def assert_same_rings(got, expected, atol=1e-9):
    """The same rings, vertex for vertex, in any order (matched by centroid and size)."""
    assert len(got) == len(expected)

    def where(r):
        c = shapely.Polygon(r).centroid
        return [c.x, c.y]
    centres = np.array([where(r) for r in got])
    sizes = np.array([len(r) for r in got])
    for ring in expected:
        distance = np.abs(centres - where(ring)).sum(axis=1) + 1e9 * (sizes != len(ring))
        np.testing.assert_allclose(got[int(np.argmin(distance))], ring, rtol=0, atol=atol)


@pytest.mark.parametrize("mirror", [False, True])
def test_each_glyph_once_on_labels_and_drawn(layouts, mirror):
    from maskgen.render._annotate import annotate
    from maskgen.render._frame import Page
    from maskgen.render._polygons import mirror_points

    layout = layouts["array_2x3"]
    data, doc = render(layout, mirror=mirror)
    options = RenderOptions(mirror=mirror)
    page = Page.around(layout.sheet.bounds, options.margin_mm)
    notes = annotate(layout, options, page, provenance_for(layout)["maskgen_version"])
    axis = page.mirror_axis_x_mm if mirror else None
    expected = [mirror_points(r[:-1], axis) for r in notes.label_rings()]
    chars = {c for t in notes.texts for c in t.ascii if not c.isspace()}
    blocks = [b for b in doc.blocks if b.name.startswith("MASKGEN_GLYPH_")]
    assert len(blocks) == len(chars)  # one block per distinct character
    assert data.count(b"\nVERTEX\n") < sum(len(r) for r in expected)  # glyph vertices stored once
    assert_same_rings(_exploded(doc, "LABELS"), expected)  # arrow, bar, glyphs expanded

    def refs(layer):
        return sorted((e.dxf.name, tuple(e.dxf.insert), e.dxf.xscale, e.dxf.yscale)
                      for e in doc.modelspace().query(f"INSERT[layer=='{layer}']"))
    assert refs("DRAWN") == refs("LABELS") and len(refs("DRAWN")) > len(chars)


def test_extents_in_the_header_bound_everything_drawn(layouts):
    layout = layouts["cone"]
    _, doc = render(layout, mirror=True)
    points = np.vstack([r for layer in ("SHEET", "LIT", "MARKS", "LABELS", "DRAWN")
                        for r in _exploded(doc, layer)])
    np.testing.assert_allclose(doc.header["$EXTMIN"][:2], points.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(doc.header["$EXTMAX"][:2], points.max(axis=0), atol=1e-9)
    assert not doc.audit().has_errors


def test_lit_rings_carry_tags(layouts):
    _, doc = render(layouts["snap_ellipse_outside"], label=False)
    tags = [[t.value for t in e.get_xdata("MASKGEN")]
            for e in doc.modelspace().query("POLYLINE[layer=='LIT']")]
    assert tags == [["ring=exterior", "polygon=0"], ["ring=hole", "polygon=0"]]


def test_metadata_roundtrip(layouts):
    data, _ = render(layouts["array_2x3"], tone="lit-opaque", mirror=True)
    _, _, meta = read_dxf(data)
    assert meta["tone"] == "lit-opaque" and meta["mirror"] is True
    assert meta["params"]["nx"] == 2 and meta["params"]["ny"] == 3
    assert meta["command"] == "pytest"


def user_dxf(tmp_path, units: int = 1):
    """A drawing in inches as a user might make it: LWPOLYLINEs on layer 'lit'."""
    doc = ezdxf.new("R2000")
    doc.header["$INSUNITS"] = units
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (2, 0), (2, 1), (0, 1)], close=True, dxfattribs={"layer": "lit"})
    msp.add_circle((1, 0.5), 0.25, dxfattribs={"layer": "lit"})
    msp.add_line((0, 0), (3, 3), dxfattribs={"layer": "notes"})
    msp.add_lwpolyline([(0, 0), (1, 0, 0, 0, 1.0), (1, 1)], dxfattribs={"layer": "curve"})  # bulge
    msp.add_spline(fit_points=[(0, 0), (1, 2), (2, 0), (3, 1)], dxfattribs={"layer": "curve"})
    msp.add_arc((0, 0), 1.0, 0, 90, dxfattribs={"layer": "curve"})
    path = tmp_path / "user.dxf"
    doc.saveas(path)
    return path


def test_user_dxf_lit_layer_holes_and_units(tmp_path):
    sheet, lit, meta = read_dxf(user_dxf(tmp_path), tolerance_mm=1e-5)
    assert meta == {}
    inch = 25.4
    expected = box(0, 0, 2 * inch, inch).difference(Point(inch, 0.5 * inch).buffer(0.25 * inch, 1024))
    assert_same_geometry(lit, expected, tol=1e-4)
    assert_same_geometry(sheet, box(0, 0, 2 * inch, inch), tol=1e-9)


def test_read_dxf_paths_flattens_every_curve(tmp_path):
    paths = read_dxf_paths(user_dxf(tmp_path), tolerance_mm=1e-3, layer="curve")
    assert len(paths) == 3
    bulged, spline, arc = paths
    inch = 25.4
    # a bulge of 1 is a half circle of radius 0.5 in from (1, 0) to (1, 1)
    radius = np.hypot(bulged[1:, 0] - inch, bulged[1:, 1] - 0.5 * inch)
    np.testing.assert_allclose(radius, 0.5 * inch, atol=1e-9)
    assert bulged[1:, 0].max() == pytest.approx(1.5 * inch, abs=1e-3)
    np.testing.assert_allclose(spline[[0, -1]], [[0, 0], [3 * inch, inch]], atol=1e-9)
    np.testing.assert_allclose(np.hypot(arc[:, 0], arc[:, 1]), inch, atol=1e-9)
    np.testing.assert_allclose(arc[[0, -1]], [[inch, 0], [0, inch]], atol=1e-9)
    assert len(read_dxf_paths(user_dxf(tmp_path))) == 6


def test_paths_of_a_mirrored_maskgen_file_are_unmirrored(layouts):
    layout = layouts["bistrip_zigzag"]
    data, _ = render(layout, mirror=True, label=False)
    (outline,) = read_dxf_paths(data, layer="LIT")
    assert_same_geometry(Polygon(outline), layout.lit.geoms[0])


def test_bad_dxf(tmp_path):
    with pytest.raises(FileFormatError, match="not a readable DXF"):
        read_dxf(b"hello")
    doc = ezdxf.new("R12")
    doc.modelspace().add_line((0, 0), (1, 1))
    stream = io.StringIO()
    doc.write(stream)
    with pytest.raises(FileFormatError, match="layer named LIT"):
        read_dxf(stream.getvalue().encode())
    with pytest.raises(FileFormatError, match="not a readable DXF"):
        read_dxf(tmp_path / "absent.dxf")


def test_handles_are_unique_and_below_the_seed(layouts):
    import re

    data, doc = render(layouts["array_2x3"], mirror=True)
    text = data.decode("cp1252")
    seed = int(doc.header["$HANDSEED"], 16)
    handles = [int(h, 16) for h in re.findall(r"\n  5\n([0-9A-F]+)\n", text)]
    handles.remove(seed)  # the header variable itself
    assert len(handles) == len(set(handles)) > 100 and max(handles) < seed
    assert {e.dxf.layer for e in doc.modelspace().query("POLYLINE")} == {
        "SHEET", "LIT", "MARKS", "LABELS", "DRAWN"}
