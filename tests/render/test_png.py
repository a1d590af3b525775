"""PNG: recorded DPI, exact area coverage (lit fraction), exact 1-bit mode, mirror."""
from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest
import shapely
from PIL import Image
from shapely.geometry import Polygon, box

from maskgen.errors import RenderError
from maskgen.render import PngMode, RenderOptions, Tone, png_bytes, png_image
from maskgen.render._raster import Edges, centre_bands, coverage_bands
from tests.render.conftest import provenance_for


def read_png(layout, **kwargs):
    options = RenderOptions(**kwargs)
    image = Image.open(io.BytesIO(png_bytes(layout, options, provenance_for(layout))))
    return image, options


def lit_area_from_image(layout, image, options) -> float:
    """Lit area (mm^2) from the pixels over the sheet's box grown by 0.5 mm.

    The box holds the whole sheet and no annotation (those keep >= 0.75 mm away), so
    its opaque coverage is ``sheet - lit`` (lit-clear) or ``lit`` (lit-opaque), with
    the sheet area taken from the vector geometry.
    """
    grey = np.asarray(image.convert("L"), dtype=float) / 255.0
    p = options.pixel_mm
    x0, y0, x1, y1 = layout.sheet.bounds
    m, grow = options.margin_mm, 0.5
    c0, c1 = math.floor((m - grow) / p), math.ceil((m + x1 - x0 + grow) / p)
    r0, r1 = math.floor((m - grow) / p), math.ceil((m + y1 - y0 + grow) / p)
    opaque = (1.0 - grey[r0:r1, c0:c1]).sum() * p * p
    return layout.sheet.area - opaque if options.tone is Tone.LIT_CLEAR else opaque


@pytest.mark.parametrize("dpi", [254.0, 300.0, 2400.0])
def test_dpi_is_recorded(layouts, dpi):
    image, _ = read_png(layouts["bistrip_zigzag"], dpi=dpi, label=False)
    assert image.info["dpi"] == pytest.approx((dpi, dpi), abs=0.03)  # pHYs: whole px/m
    meta = json.loads(image.info["maskgen"])
    assert meta["raster"]["dpi"] == dpi and meta["tone"] == "lit-clear"
    assert meta["raster"]["width_px"] == image.size[0] == math.ceil(50 * dpi / 25.4 - 1e-9)


@pytest.mark.parametrize("tone", list(Tone), ids=lambda t: t.value)
@pytest.mark.parametrize("mirror", [False, True])
def test_lit_fraction_matches_vector_area(layout, tone, mirror):
    image, options = read_png(layout, tone=tone, mirror=mirror, dpi=200.0)
    assert image.mode == "L"
    error = lit_area_from_image(layout, image, options) / layout.lit.area - 1
    assert abs(error) < 5e-3  # the acceptance bound
    assert abs(error) < 2e-4  # what exact coverage gives: 8-bit rounding only


def test_bilevel_is_exact_centre_sampling(layouts):
    layout = layouts["snap_ellipse_outside"]
    image, options = read_png(layout, tone="lit-opaque", png_mode="1bit", dpi=150.0,
                              marks=False, label=False, scale_bar=False)
    assert image.mode == "1"
    black = ~np.asarray(image)
    p = options.pixel_mm
    rows, cols = np.indices(black.shape)
    x0, _, _, y1 = layout.sheet.bounds
    x = x0 - options.margin_mm + (cols + 0.5) * p
    y = y1 + options.margin_mm - (rows + 0.5) * p
    inside = shapely.contains_xy(layout.lit, x, y)
    near_arrow = y < layout.sheet.bounds[1]  # the director arrow is the only other ink
    assert np.array_equal(black[~near_arrow], inside[~near_arrow])
    # 1 bit cannot beat edge quantisation: at most half a pixel along the boundary
    error = abs(lit_area_from_image(layout, image, options) - layout.lit.area)
    assert error < 0.5 * p * layout.lit.length


def test_bilevel_lit_clear_values_are_pure(layouts):
    image, options = read_png(layouts["cone"], png_mode=PngMode.BILEVEL, dpi=200.0)
    assert image.mode == "1"
    assert set(np.unique(np.asarray(image.convert("L")))) <= {0, 255}
    layout = layouts["cone"]
    error = abs(lit_area_from_image(layout, image, options) - layout.lit.area)
    assert error < 0.5 * options.pixel_mm * (layout.lit.length + layout.sheet.length)


@pytest.mark.parametrize("tone,lit_value,dark_value", [(Tone.LIT_CLEAR, 255, 0), (Tone.LIT_OPAQUE, 0, 255)])
def test_tone_and_clear_outside(layouts, tone, lit_value, dark_value):
    layout = layouts["cone"]  # 20 mm, lit wedges around the y axis
    options = RenderOptions(tone=tone, dpi=254.0)
    grey = np.asarray(png_image(layout, options))
    to_px = lambda x, y: (round((15 - y) / 0.1), round((x + 15) / 0.1))  # noqa: E731
    assert grey[to_px(0, 7)] == lit_value and grey[to_px(0, -7)] == lit_value
    assert grey[to_px(7, 0)] == dark_value and grey[to_px(-7, 0)] == dark_value
    assert grey[0, 0] == 255 and grey[to_px(12.5, 5)] == 255  # margin is clear


def test_mirror_flips_the_whole_image(layouts):
    layout = layouts["array_2x3"]
    # no label: it says whether the mask is mirrored, so it is the one thing that differs
    plain = np.asarray(png_image(layout, RenderOptions(dpi=254.0, label=False)), dtype=int)
    mirrored = np.asarray(png_image(layout, RenderOptions(dpi=254.0, label=False, mirror=True)),
                          dtype=int)
    assert plain.shape == (340, 400)  # 34 x 40 mm page at 0.1 mm: mirror maps pixels to pixels
    assert np.abs(mirrored - plain[:, ::-1]).max() <= 1


def test_pixel_limit(layouts):
    with pytest.raises(RenderError, match=r"Mpx limit; use --dpi \d+ or lower"):
        png_bytes(layouts["cone"], RenderOptions(dpi=50_000.0), {})


# -- the rasteriser itself ------------------------------------------------------------

def random_polygon(seed: int) -> Polygon:
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 23))
    radii = rng.uniform(2.0, 5.5, 23)
    outer = np.column_stack([6.3 + radii * np.cos(angles), 5.1 + radii * np.sin(angles)])
    hole = Polygon([(5.2, 4.3), (7.7, 4.9), (6.1, 6.6)])
    return Polygon(outer).difference(hole)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_coverage_is_exact_area_per_pixel(seed):
    poly = random_polygon(seed)
    rings = [np.asarray(poly.exterior.coords)] + [np.asarray(r.coords) for r in poly.interiors]
    weights = [1.0] + [-1.0] * len(poly.interiors)
    edges = Edges.from_rings(rings, weights)
    cover = np.vstack([band for _, band in coverage_bands(edges, 13, 11, band_rows=4)])
    rows, cols = np.indices(cover.shape)
    cells = shapely.box(cols.ravel(), rows.ravel(), cols.ravel() + 1, rows.ravel() + 1)
    exact = shapely.area(shapely.intersection(cells, poly)).reshape(cover.shape)
    np.testing.assert_allclose(cover, exact, atol=1e-12)
    centres = np.vstack([band for _, band in centre_bands(edges, 13, 11, band_rows=4)])
    inside = shapely.contains_xy(poly, cols + 0.5, rows + 0.5)
    assert np.array_equal(centres > 0.5, inside)


def test_coverage_handles_geometry_left_of_the_grid():
    edges = Edges.from_rings([np.asarray(box(-3.5, 1.25, 2.5, 2.75).exterior.coords)], [1.0])
    cover = next(coverage_bands(edges, 4, 4))[1]
    np.testing.assert_allclose(cover[1], [0.75, 0.75, 0.375, 0])
    np.testing.assert_allclose(cover[2], [0.75, 0.75, 0.375, 0])


def test_read_png_metadata(layouts):
    from maskgen.render.png import read_png_metadata

    data = png_bytes(layouts["cone"], RenderOptions(dpi=100.0, mirror=True), provenance_for(layouts["cone"]))
    meta = read_png_metadata(data)
    assert meta["mirror"] is True and meta["raster"]["pixel_mm"] == pytest.approx(0.254)
    assert meta["pattern"] == "cone"
