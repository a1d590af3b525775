"""SVG writer structure (units, layers, metadata, tone, arrow) and the SVG readers."""
from __future__ import annotations

import dataclasses
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

from maskgen.errors import FileFormatError
from maskgen.render import RenderOptions, Tone, read_svg, read_svg_paths, svg_bytes
from tests.render.conftest import assert_same_geometry, provenance_for

SVG_NS = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"


def render(layout, **kwargs) -> ET.Element:
    return ET.fromstring(svg_bytes(layout, RenderOptions(**kwargs), provenance_for(layout)))


def layer(root: ET.Element, name: str) -> ET.Element:
    (found,) = [g for g in root.iter(f"{SVG_NS}g") if g.get("id") == name]
    return found


def test_size_in_mm_matches_viewbox(layouts):
    layout = layouts["array_2x3"]
    root = render(layout, margin_mm=4.0)
    width, height = root.get("width"), root.get("height")
    assert width.endswith("mm") and height.endswith("mm")
    vx, vy, vw, vh = map(float, root.get("viewBox").split())
    assert (vx, vy) == (0.0, 0.0)
    assert float(width[:-2]) == vw == pytest.approx(30.0 + 8.0)
    assert float(height[:-2]) == vh == pytest.approx(24.0 + 8.0)


def test_four_inkscape_layers_in_order(layouts):
    root = render(layouts["cone"])
    groups = [g for g in root if g.tag == f"{SVG_NS}g"]
    assert [g.get("id") for g in groups] == ["sheet", "lit", "marks", "labels"]
    for g in groups:
        assert g.get(f"{INK}label") == g.get("id")
        assert g.get(f"{INK}groupmode") == "layer"


def test_metadata_json_holds_version_tone_and_frame(layouts):
    from maskgen import __version__

    layout = layouts["bistrip_straight"]
    root = render(layout, tone="lit-opaque", mirror=True)
    (record,) = [e for e in root.iter() if e.tag.endswith("provenance")]
    meta = json.loads(record.text)
    assert meta["maskgen_version"] == __version__
    assert meta["tone"] == "lit-opaque" and meta["tone_statement"] == "lit = opaque"
    assert meta["mirror"] is True and "emulsion down" in meta["mirror_statement"]
    assert meta["pattern"] == "bistrip" and meta["params"]["join"] == "straight"
    assert meta["compatible_by_design"] is False
    assert meta["page_top_mm"] == pytest.approx(5.0 + 5.0)
    assert "created_utc" in meta and meta["command"] == "pytest"


@pytest.mark.parametrize("tone,lit_fill,sheet_fill", [(Tone.LIT_CLEAR, "#ffffff", "#000000"),
                                                      (Tone.LIT_OPAQUE, "#000000", "none")])
def test_tone_sets_fills_and_label(layouts, tone, lit_fill, sheet_fill):
    root = render(layouts["cone"], tone=tone)
    lit_paths = layer(root, "lit").findall(f"{SVG_NS}path")
    assert len(lit_paths) == 2
    assert {p.get("fill") for p in lit_paths} == {lit_fill}
    assert {p.get("fill-rule") for p in lit_paths} == {"evenodd"}
    assert layer(root, "sheet").find(f"{SVG_NS}path").get("fill") == sheet_fill
    text = " ".join(t.text for t in layer(root, "labels").iter(f"{SVG_NS}text"))
    assert tone.statement in text and "λ∥ = 0.9" in text and "θ = ±52.5942°" in text
    assert "not mirrored" in text and "maskgen" in text


def test_holes_are_subpaths(layouts):
    root = render(layouts["snap_ellipse_outside"])
    (path,) = layer(root, "lit").findall(f"{SVG_NS}path")
    assert path.get("d").count("M") == 2 and path.get("d").count("Z") == 2


def test_director_arrow_survives_switching_everything_off(layouts):
    layout = dataclasses.replace(layouts["cone"], director_rad=math.pi / 2)
    root = render(layout, label=False, marks=False, scale_bar=False)
    assert list(layer(root, "marks")) == []
    labels = list(layer(root, "labels"))
    assert [e.get("id") for e in labels] == ["director-arrow"]
    sheet, lit, _ = read_svg(ET.tostring(root))
    arrow = read_svg_paths(ET.tostring(root), layer="labels")[0]
    extent = arrow.max(axis=0) - arrow.min(axis=0)
    assert extent[1] > 3 * extent[0]  # along y, as the director
    assert not shapely.Polygon(arrow).intersects(sheet)  # in the margin


def test_marks_and_labels_stay_outside_the_sheet(layouts):
    layout = layouts["bistrip_zigzag"]
    data = svg_bytes(layout, RenderOptions(), {})
    for name in ("marks", "labels"):
        for ring in read_svg_paths(data, layer=name):
            assert not shapely.Polygon(ring).intersects(layout.sheet)


def test_mirrored_text_is_mirrored(layouts):
    root = render(layouts["cone"], mirror=True)
    texts = list(layer(root, "labels").iter(f"{SVG_NS}text"))
    assert texts and all(t.get("transform", "").startswith("matrix(-1 0 0 1") for t in texts)


# -- read_svg_paths: hand-written drawings ----------------------------------------------

def distance_to(points: np.ndarray, polyline: np.ndarray) -> float:
    """Largest distance from ``points`` to ``polyline``, mm."""
    return float(shapely.distance(shapely.points(points), LineString(polyline)).max())


def test_paths_transform_cubic_and_mm_units():
    svg = b"""<svg xmlns="http://www.w3.org/2000/svg" width="50mm" height="40mm" viewBox="0 0 50 40">
      <g transform="translate(10 5)"><path d="M 0 0 C 0 10 20 10 20 0" transform="scale(0.5)"/></g>
    </svg>"""
    (curve,) = read_svg_paths(svg, tolerance_mm=1e-4)
    np.testing.assert_allclose(curve[0], [10.0, 35.0], atol=1e-12)
    np.testing.assert_allclose(curve[-1], [20.0, 35.0], atol=1e-12)
    t = np.linspace(0, 1, 5001)[:, None]  # dense: its own chord error is 3e-7 mm
    ctrl = np.array([[0, 0], [0, 10], [20, 10], [20, 0]]) * 0.5 + [10, 5]
    exact = ((1 - t) ** 3 * ctrl[0] + 3 * (1 - t) ** 2 * t * ctrl[1] + 3 * (1 - t) * t ** 2 * ctrl[2]
             + t ** 3 * ctrl[3]) * [1, -1] + [0, 40]
    assert distance_to(exact, curve) < 1e-4
    assert distance_to(curve, exact) < 1e-4
    assert curve[:, 1].min() == pytest.approx(40 - 8.75, abs=1e-4)


@pytest.mark.parametrize("root,scale_mm,height_mm", [
    ('width="1in" height="0.5in" viewBox="0 0 96 48"', 25.4 / 96, 12.7),
    ('width="2in" height="1in" viewBox="0 0 192 96"', 25.4 / 96, 25.4),
    ('width="96" height="48"', 25.4 / 96, 12.7),
    ('width="96px" height="48px"', 25.4 / 96, 12.7),
    ('width="10cm" height="5cm" viewBox="0 0 96 48"', 100 / 96, 50.0),
    ('width="72pt" height="36pt" viewBox="0 0 96 48"', 25.4 / 96, 12.7),
])
def test_root_units(root, scale_mm, height_mm):
    svg = f"""<svg xmlns="http://www.w3.org/2000/svg" {root}>
      <line x1="0" y1="0" x2="96" y2="24"/></svg>""".encode()
    (line,) = read_svg_paths(svg)
    expected = [[0, height_mm], [96 * scale_mm, height_mm - 24 * scale_mm]]
    np.testing.assert_allclose(line, expected, rtol=1e-12, atol=1e-12)


def test_matrix_transform_relative_commands_and_close():
    svg = b"""<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm" viewBox="0 0 10 10">
      <g transform="matrix(0 1 -1 0 10 0)"><path d="m 1 1 h 3 v 2 H 1 z"/></g></svg>"""
    (ring,) = read_svg_paths(svg)
    # (x, y) -> (10 - y, x) in user units, then y up: (10 - y, 10 - x)
    np.testing.assert_allclose(ring, [[9, 9], [9, 6], [7, 6], [7, 9], [9, 9]], atol=1e-12)


def test_arcs_with_compact_flags_and_quadratics():
    svg = b"""<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">
      <path d="M 40 50 a10 10 0 1020 0 A 10,10 0 1,0 40,50 Z"/>
      <path d="M0 0 Q 10 20 20 0 T 40 0"/></svg>"""
    circle, quad = read_svg_paths(svg, tolerance_mm=1e-3)
    radii = np.hypot(circle[:, 0] - 50, circle[:, 1] - 50)
    assert radii.max() == pytest.approx(10, abs=1e-9) and radii.min() > 10 - 1e-3
    assert np.array_equal(circle[0], circle[-1])
    # T reflects the control point through (20, 0): the second hump bulges the other way
    assert quad[:, 1].max() == pytest.approx(110, abs=1e-3)
    assert quad[:, 1].min() == pytest.approx(90, abs=1e-3)
    np.testing.assert_allclose(quad[-1], [40, 100])


def test_user_drawn_mask_reads_by_layer_label():
    svg = b"""<svg xmlns="http://www.w3.org/2000/svg"
        xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
        width="40mm" height="30mm" viewBox="0 0 40 30">
      <g inkscape:groupmode="layer" inkscape:label="Sheet" id="layer1">
        <rect x="5" y="5" width="30" height="20"/></g>
      <g inkscape:groupmode="layer" inkscape:label="Lit" id="layer2">
        <rect x="10" y="10" width="20" height="10"/>
        <circle cx="20" cy="15" r="2"/></g>
      <g id="notes"><path d="M 0 0 L 1 1"/></g></svg>"""
    sheet, lit, meta = read_svg(svg, tolerance_mm=1e-5)
    assert meta == {}
    assert_same_geometry(sheet, box(5, 5, 35, 25), tol=1e-9)
    assert_same_geometry(lit, box(10, 10, 30, 20).difference(Point(20, 15).buffer(2, 256)), tol=1e-4)
    assert len(lit.geoms) == 1 and len(lit.geoms[0].interiors) == 1


@pytest.mark.parametrize("data,fragment", [
    (b"<svg xmlns='http://www.w3.org/2000/svg'><g id='sheet'><rect width='1' height='1'/></g></svg>",
     "'lit'"),
    (b"<svg><g id='lit'>", "not well-formed"),
    (b"<html/>", "not <svg>"),
    (b"<svg><g id='lit'><path d='M 0 0 L x 1'/></g></svg>", "expected a number"),
    (b"<svg><g id='lit'><path d='M 0 0 a 1 1 0 2 0 1 1'/></g></svg>", "arc flag"),
])
def test_bad_svg_raises_file_format_error(data, fragment):
    with pytest.raises(FileFormatError) as info:
        read_svg(data)
    assert fragment in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match="cannot read"):
        read_svg(tmp_path / "absent.svg")
