"""Write -> read back for every vector format, pattern, tone and mirror (acceptance:
geometry to 1 um)."""
from __future__ import annotations

import io
import itertools

import ezdxf
import gdstk
import numpy as np
import pytest
from shapely.geometry import Polygon

from maskgen.render import OutputFormat, RenderOptions, Tone, read_dxf, read_gds, read_svg, render_bytes
from maskgen.render._frame import PageTransform, loads
from maskgen.render._polygons import mirror_x, rings_to_multipolygon, union_pieces
from maskgen.render._svgparse import metadata_text, parse_svg
from tests.render.conftest import assert_same_geometry, geometry_error, write_read

VECTOR = (OutputFormat.SVG, OutputFormat.DXF, OutputFormat.GDS)
VARIANTS = list(itertools.product(Tone, (False, True)))


@pytest.mark.parametrize("fmt", VECTOR, ids=lambda f: f.value)
@pytest.mark.parametrize("tone,mirror", VARIANTS, ids=lambda v: str(getattr(v, "value", v)))
def test_vector_roundtrip_reproduces_geometry(layout, fmt, tone, mirror, tmp_path):
    # labels off: glyph polygons make DXF slow and are tested separately below
    options = RenderOptions(tone=tone, mirror=mirror, label=False)
    sheet, lit, meta = write_read(layout, fmt, options, tmp_path)
    assert_same_geometry(lit, layout.lit)
    assert_same_geometry(sheet, layout.sheet)
    assert meta["tone"] == tone.value
    assert meta["mirror"] is mirror
    assert meta["pattern"] == layout.name


@pytest.mark.parametrize("fmt", VECTOR, ids=lambda f: f.value)
def test_roundtrip_with_all_annotations(layouts, fmt, tmp_path):
    layout = layouts["snap_ellipse_outside"]  # a lit polygon with a hole
    sheet, lit, _ = write_read(layout, fmt, RenderOptions(mirror=True), tmp_path)
    assert_same_geometry(lit, layout.lit)
    assert_same_geometry(sheet, layout.sheet)


@pytest.mark.parametrize("fmt,limit_mm", [(OutputFormat.SVG, 1e-6), (OutputFormat.DXF, 1e-12),
                                          (OutputFormat.GDS, 1e-6)], ids=lambda v: str(v))
def test_achieved_precision(layouts, fmt, limit_mm, tmp_path):
    """Far inside the 1 um contract: SVG writes 0.1 nm, GDSII rounds to 1 nm, DXF is exact."""
    layout = layouts["array_2x3"]
    _, lit, _ = write_read(layout, fmt, RenderOptions(mirror=True, label=False), tmp_path)
    _, hausdorff = geometry_error(lit, layout.lit)
    assert hausdorff < limit_mm


def _raw_lit(fmt, data, tmp_path):
    """Lit region straight from the file's coordinates, ignoring the recorded mirror."""
    if fmt is OutputFormat.SVG:
        doc = parse_svg(data)
        meta = loads(metadata_text(doc.root, "provenance"), "test")
        frame = PageTransform(meta["page_origin_mm"][0], meta["page_top_mm"], None)
        rings = [frame.from_page(s.points) for s in doc.shapes if "lit" in s.layers]
        return rings_to_multipolygon(rings, "test")
    if fmt is OutputFormat.DXF:
        doc = ezdxf.read(io.StringIO(data.decode("cp1252")))
        rings = [np.array([tuple(v)[:2] for v in e.points()])
                 for e in doc.modelspace().query("POLYLINE[layer=='LIT']")]
        return rings_to_multipolygon(rings, "test")
    path = tmp_path / "raw.gds"
    path.write_bytes(data)
    cell = gdstk.read_gds(str(path)).top_level()[0]
    return union_pieces(Polygon(p.points / 1000.0) for p in cell.polygons if p.layer == 2)


@pytest.mark.parametrize("fmt", VECTOR, ids=lambda f: f.value)
def test_mirror_is_really_applied(layouts, fmt, tmp_path):
    """The file holds the mirror image (about the sheet centre); the reader undoes it."""
    layout = layouts["bistrip_zigzag"]  # lit on the right: mirroring moves it left
    data = render_bytes(layout, fmt, RenderOptions(mirror=True, label=False), {})
    raw = _raw_lit(fmt, data, tmp_path)
    assert raw.centroid.x < 0 < layout.lit.centroid.x
    assert_same_geometry(raw, mirror_x(layout.lit, 0.0))
    reader = {OutputFormat.SVG: read_svg, OutputFormat.DXF: read_dxf, OutputFormat.GDS: read_gds}[fmt]
    _, lit, meta = reader(data)
    assert meta["mirror_axis_x_mm"] == pytest.approx(0.0)
    assert_same_geometry(lit, layout.lit)
