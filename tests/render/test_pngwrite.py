"""The streamed PNG encoder and sparse rasteriser against PIL, zlib and the dense bands."""
from __future__ import annotations

import io
import json
import zlib

import numpy as np
import pytest
from PIL import Image

from maskgen.patterns import array, bistrip, cone
from maskgen.render import RenderOptions, png_bytes, png_image, provenance
from maskgen.render import _pngwrite
from maskgen.render._raster import (Edges, centre_bands, centre_runs, coverage_bands,
                                    coverage_runs)


def test_adler32_combine_matches_zlib_on_split_data():
    rng = np.random.default_rng(3)
    data = rng.integers(0, 256, 200_003, dtype=np.uint8).tobytes()
    for cut in (0, 1, 65_520, 65_521, 131_042, 199_999, len(data)):
        a, b = data[:cut], data[cut:]
        assert _pngwrite.adler32_combine(zlib.adler32(a), zlib.adler32(b), len(b)) == zlib.adler32(data)


def test_sparse_adler32_matches_zlib():
    rng = np.random.default_rng(5)
    for length in (1, 17, 65_521, 300_007):
        positions = np.sort(rng.choice(length, min(length, 500), replace=False))
        values = rng.integers(1, 256, len(positions)).astype(np.uint8)
        data = np.zeros(length, dtype=np.uint8)
        data[positions] = values
        assert _pngwrite.sparse_adler32(positions, values, length) == zlib.adler32(data.tobytes())


def test_parallel_zlib_stream_inflates_to_the_pieces():
    rng = np.random.default_rng(4)
    pieces = [bytes(rng.integers(0, 3, n, dtype=np.uint8)) for n in (0, 10, 70_000, 5, 300_000)]
    stream = b"".join(_pngwrite.zlib_stream(pieces, workers=2))
    assert zlib.decompress(stream) == b"".join(pieces)  # checks the Adler-32 too


def _dense(runs, width):
    out = np.zeros((runs.rows, width))
    for r, c, v in zip(runs.row, runs.col, runs.cover):
        out[r, c:] = v
    return out


@pytest.mark.parametrize("kind", ["coverage", "centre"])
def test_runs_equal_the_dense_bands(kind):
    rings = [np.array([[0.3, 0.2], [9.7, 1.1], [5.2, 8.9], [0.3, 0.2]]),
             np.array([[2.0, 2.0], [4.0, 2.0], [4.0, 4.5], [2.0, 4.5], [2.0, 2.0]]),
             np.array([[-3.0, 5.0], [20.0, 6.5], [12.0, 12.0], [-3.0, 5.0]])]
    edges = Edges.from_rings(rings, [1.0, -1.0, 1.0])
    dense_fn, runs_fn = ((coverage_bands, coverage_runs) if kind == "coverage"
                         else (centre_bands, centre_runs))
    dense = np.vstack([b for _, b in dense_fn(edges, 13, 11, band_rows=4)])
    sparse = np.vstack([_dense(r, 13) for r in runs_fn(edges, 13, 11, band_rows=4)])
    np.testing.assert_allclose(sparse, dense, rtol=0, atol=1e-12)
    assert np.abs(dense).max() > 0.5  # something was drawn


def _old_grey(layout, options):
    """The dense renderer the streamed one replaced, pixel for pixel."""
    from maskgen import __version__
    from maskgen.render.png import opaque_rings, raster_grid

    page, grid = raster_grid(layout, options)
    rings, weights = opaque_rings(layout, options, page, __version__)
    tr = page.transform(options.mirror)
    edges = Edges.from_rings([tr.to_page(r) / grid.pixel_mm for r in rings], weights)
    if options.png_mode.value == "1bit":
        return np.vstack([w < 0.5 for _, w in centre_bands(edges, grid.width_px, grid.height_px)])
    return np.vstack([np.rint(255 * (1 - np.clip(c, 0, 1))).astype(np.uint8)
                      for _, c in coverage_bands(edges, grid.width_px, grid.height_px)])


@pytest.mark.parametrize("layout,options", [
    (cone(lam_par=0.8), RenderOptions(dpi=300)),
    (array(lam_par=0.8, nx=3, ny=2), RenderOptions(dpi=250, mirror=True, tone="lit-opaque")),
    (bistrip(lam_par=0.7), RenderOptions(dpi=400, png_mode="1bit")),
])
def test_png_file_decodes_to_the_dense_rendering(layout, options):
    blob = png_bytes(layout, options, provenance(layout, command="test"))
    with Image.open(io.BytesIO(blob)) as image:
        image.load()
        pixels = np.asarray(image)
        assert image.mode == ("1" if options.png_mode.value == "1bit" else "L")
        assert image.info["dpi"][0] == pytest.approx(options.dpi, abs=0.0127)  # whole px per m
        meta = json.loads(image.info["maskgen"])
    expected = _old_grey(layout, options)
    np.testing.assert_array_equal(pixels, expected)
    np.testing.assert_array_equal(np.asarray(png_image(layout, options)), expected)
    assert meta["raster"]["width_px"] == expected.shape[1] and meta["command"] == "test"
    assert 0 < (expected == expected.flat[0]).mean() < 1  # not a blank image


def test_reused_band_buffers_keep_every_band_right():
    """Seven bands with two workers: bands 5 and 6 are written into buffers handed back."""
    layout = array(lam_par=0.8, nx=3, ny=2, size=20.0)
    options = RenderOptions(dpi=1500)
    with Image.open(io.BytesIO(png_bytes(layout, options, provenance(layout)))) as image:
        pixels = np.asarray(image)
    assert pixels.shape[0] > 6 * 256
    np.testing.assert_array_equal(pixels, np.asarray(png_image(layout, options)))
