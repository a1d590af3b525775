"""PNG masks at true scale: DPI in the file, exact area anti-aliasing or exact 1-bit.

The raster covers the sheet plus margin (:class:`RasterGrid`, pixel 25.4/dpi mm, row
0 at the top).  Grey levels: 255 is clear (transmits), 0 opaque.  Inside the sheet,
lit pixels are clear for ``lit-clear`` and opaque for ``lit-opaque``; outside the
sheet the mask is clear for both tones, apart from the marks, labels and director
arrow, which are opaque.  The sheet outline itself is not drawn (it would change the
exposure at the edge); the corner squares mark the extent.
"""
from __future__ import annotations

import io
from typing import Any, Callable, Iterator, Mapping

import numpy as np
from PIL import Image

from maskgen.layout import Layout
from maskgen.render._mask import mask_layout
from maskgen.render._annotate import annotate
from maskgen.render._frame import METADATA_KEY, Page, dumps, file_metadata, loads
from maskgen.render._polygons import polygon_rings
from maskgen.render import _pngwrite
from maskgen.render._raster import BAND_ROWS, Edges, centre_runs, coverage_runs
from maskgen.render.options import PngMode, RasterGrid, RenderOptions, Tone
from maskgen.render.formats import Format, register_format


def raster_grid(layout: Layout, options: RenderOptions) -> tuple[Page, RasterGrid]:
    """The page around ``layout`` and the pixel grid covering it (raises if too large)."""
    page = Page.around(layout.sheet.bounds, options.margin_mm)
    return page, RasterGrid.for_page(page.width_mm, page.height_mm, options.dpi)


def opaque_rings(layout: Layout, options: RenderOptions, page: Page,
                 version: str) -> tuple[list[np.ndarray], list[float]]:
    """Closed rings (layout mm) and weights whose weighted winding is the opaque region.

    ``lit-clear``: sheet (+1) minus lit (-1) plus annotations (+1); ``lit-opaque``: lit
    (+1) plus annotations.  Holes carry the opposite weight of their polygon.
    """
    rings, weights = [], []

    def add(geom, weight):
        for _, exterior, ring in polygon_rings(geom):
            rings.append(ring)
            weights.append(weight if exterior else -weight)

    lit_weight = 1.0
    if options.tone is Tone.LIT_CLEAR:
        add(layout.sheet, 1.0)
        lit_weight = -1.0
    add(layout.lit, lit_weight)
    notes = annotate(layout, options, page, version)
    extra = notes.mark_rings() + notes.label_rings()
    return rings + extra, weights + [1.0] * len(extra)


#: ``progress(stage, done, total)``, as in :data:`maskgen.projector.frames.Progress`
Progress = Callable[[str, int, int], None]


def _filtered_bands(layout: Layout, options: RenderOptions, version: str | None,
                    buffers: _pngwrite.Buffers | None = None) -> tuple[RasterGrid, int, Iterator]:
    """The grid and the image as PNG-filtered bands of rows (filter byte first).

    Grey: ``(rows, Adler-32)``, rows Sub-filtered
    (:func:`maskgen.render._pngwrite.sub_filtered`; with ``buffers``, the rows' memory
    is reused once handed back); 1-bit: packed bits, filter 0.
    Only the cells edges cross are computed; no band holds more than
    :data:`~maskgen.render._raster.BAND_ROWS` rows.
    """
    if version is None:
        from maskgen import __version__ as version
    layout, _ = mask_layout(layout, options)
    page, grid = raster_grid(layout, options)
    rings, weights = opaque_rings(layout, options, page, version)
    transform = page.transform(options.mirror)
    px = [transform.to_page(r) / grid.pixel_mm for r in rings]
    edges = Edges.from_rings(px, weights)
    n_bands = -(-grid.height_px // BAND_ROWS)
    if options.png_mode is PngMode.BILEVEL:
        bands = (_pngwrite.bilevel_packed(runs, grid.width_px)
                 for runs in centre_runs(edges, grid.width_px, grid.height_px))
    else:
        bands = (_pngwrite.sub_filtered(runs, grid.width_px, buffers)
                 for runs in coverage_runs(edges, grid.width_px, grid.height_px))
    return grid, n_bands, bands


def png_image(layout: Layout, options: RenderOptions, *, version: str | None = None) -> Image.Image:
    """Render ``layout`` to a PIL image (mode ``"L"`` for grey, ``"1"`` for 1-bit).

    Parameters
    ----------
    layout : Layout
        Geometry in mm.
    options : RenderOptions
        Tone, mirror, ``dpi`` (pixel pitch 25.4/dpi mm), ``png_mode``, annotations.
    version : str, optional
        maskgen version for the label (default: the installed one).

    Returns
    -------
    PIL.Image.Image
        ``GREY``: 8-bit, each pixel ``round(255 (1 - a))`` with ``a`` the exact area
        fraction of the pixel that is opaque.  ``BILEVEL``: a pixel is black iff its
        centre lies inside the opaque region (no dithering).

    Raises
    ------
    RenderError
        If the image would exceed the pixel limit (the message suggests a lower dpi).
    """
    grid, _, bands = _filtered_bands(layout, options, version)
    if options.png_mode is PngMode.BILEVEL:
        packed = np.vstack([band[:, 1:] for band in bands])
        clear = np.unpackbits(packed, axis=1, count=grid.width_px).astype(bool)
        return Image.fromarray(clear)  # bool -> mode "1", True = white = clear
    grey = np.empty((grid.height_px, grid.width_px), dtype=np.uint8)
    r0 = 0
    for band, _ in bands:
        grey[r0:r0 + len(band)] = _pngwrite.unfilter_sub(band)
        r0 += len(band)
    return Image.fromarray(grey)  # uint8 -> mode "L"


def png_bytes(layout: Layout, options: RenderOptions, provenance: Mapping[str, Any], *,
              progress: Progress | None = None) -> bytes:
    """PNG file bytes: the image, its DPI (pHYs) and metadata JSON in a text chunk.

    The ``"maskgen"`` iTXt chunk holds the provenance plus tone, mirror, the frame and
    the exact dpi (pHYs stores whole pixels per metre, so a reader sees e.g. 2399.995
    for 2400).  Rows are rendered and deflated band by band on every core
    (:mod:`maskgen.render._pngwrite`); ``progress("png", bands done, bands)`` is called
    as each band is written.
    """
    version = str(provenance.get("maskgen_version", "")) or None
    grid, n_bands, bands = _filtered_bands(layout, options, version, _pngwrite.Buffers())
    page = Page.around(layout.sheet.bounds, options.margin_mm)
    meta = file_metadata(provenance, options, page)
    meta["raster"] = {"width_px": grid.width_px, "height_px": grid.height_px,
                      "pixel_mm": grid.pixel_mm, "dpi": options.dpi,
                      "mode": options.png_mode.value,
                      "origin": "pixel (0, 0) top-left at page_origin_mm x, page_top_mm y"}
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress("png", done[0], n_bands)

    bit_depth = 1 if options.png_mode is PngMode.BILEVEL else 8
    return _pngwrite.encode(grid.width_px, grid.height_px, bit_depth,
                            bands, dpi=options.dpi,
                            text={METADATA_KEY: dumps(meta)}, on_piece=tick)


def read_png_metadata(source: str | bytes) -> dict:
    """The metadata JSON stored by :func:`png_bytes` (``{}`` if absent)."""
    with Image.open(io.BytesIO(source) if isinstance(source, bytes) else source) as image:
        text = image.info.get(METADATA_KEY)
    return loads(text, "PNG") if text else {}


register_format(Format("png", (".png",), png_bytes, read_metadata=read_png_metadata,
                       description="PNG raster at true scale (DPI in the file), grey or 1-bit",
                       not_read="PNG masks are raster images", progress=True))
