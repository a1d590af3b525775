"""Renderers and readers: a :class:`~maskgen.layout.Layout` to SVG, PNG, DXF R12,
GDSII and a JSON report, all at true size in mm; and mask files back to geometry.

Writers return bytes (the CLI hands them to :func:`maskgen.fileio.atomic_write`);
readers return ``(sheet, lit, metadata)`` in layout mm with y up, undoing the y flip
(done in one place, :class:`maskgen.render._frame.PageTransform`) and the mirror
recorded in the file.

>>> from maskgen.patterns import cone
>>> layout = cone(lam_par=0.9)
>>> data = render_bytes(layout, OutputFormat.SVG, RenderOptions(), provenance(layout))
>>> data[:5]
b'<?xml'
"""
from __future__ import annotations

import os
from datetime import datetime, timezone
from typing import Any, Mapping

import numpy as np
from shapely.geometry import MultiPolygon, Polygon

from maskgen.errors import FileFormatError
from maskgen.layout import Layout
from maskgen.render.dxf import dxf_bytes, read_dxf, read_dxf_paths
from maskgen.render.gds import gds_bytes, read_gds
from maskgen.render.options import OutputFormat, PngMode, RenderOptions, Tone
from maskgen.render.png import png_bytes, png_image
from maskgen.render.report import report_bytes, report_dict
from maskgen.render.svg import read_svg, read_svg_paths, svg_bytes

__all__ = [
    "OutputFormat", "PngMode", "RenderOptions", "Tone", "dxf_bytes", "gds_bytes",
    "png_bytes", "png_image", "provenance", "read_dxf", "read_dxf_paths", "read_gds",
    "read_interface_paths", "read_layout", "read_svg", "read_svg_paths", "render_bytes",
    "report_bytes", "report_dict", "svg_bytes",
]


def _html_bytes(layout: Layout, options: RenderOptions, provenance: Mapping[str, Any]) -> bytes:
    from maskgen.report.design import layout_html  # imported on use: the report loads the relaxer

    return layout_html(layout, options, provenance)


_WRITERS = {OutputFormat.SVG: svg_bytes, OutputFormat.PNG: png_bytes,
            OutputFormat.DXF: dxf_bytes, OutputFormat.GDS: gds_bytes, OutputFormat.HTML: _html_bytes}


def provenance(layout: Layout, **extra: Any) -> dict:
    """What to record in every output: the layout's metadata, version, UTC time, extras.

    Returns ``layout.metadata()`` plus ``maskgen_version``, ``created_utc`` (ISO 8601,
    seconds) and ``extra`` (e.g. the command line), later keys winning.
    """
    from maskgen import __version__

    record = dict(layout.metadata())
    record["maskgen_version"] = __version__
    record["created_utc"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    record.update(extra)
    return record


def render_bytes(layout: Layout, fmt: OutputFormat, options: RenderOptions,
                 provenance: Mapping[str, Any]) -> bytes:
    """Render ``layout`` in format ``fmt`` (an :class:`OutputFormat` or its text)."""
    return _WRITERS[OutputFormat(fmt)](layout, options, provenance)


def read_layout(path: str | os.PathLike) -> tuple[Polygon, MultiPolygon, dict]:
    """``(sheet, lit, metadata)`` from an SVG, DXF or GDSII mask, by extension.

    Raises
    ------
    RenderError
        For an extension that is not a mask format.
    FileFormatError
        For PNG (raster masks are not read back as geometry) or an unreadable file.
    """
    fmt = OutputFormat.from_path(path)
    if fmt is OutputFormat.SVG:
        return read_svg(path)
    if fmt is OutputFormat.DXF:
        return read_dxf(path)
    if fmt is OutputFormat.GDS:
        return read_gds(path)
    if fmt is OutputFormat.HTML:
        raise FileFormatError(f"{os.fspath(path)}: an HTML design report is not read back as "
                              "geometry; read an SVG, DXF or GDS file")
    raise FileFormatError(f"{os.fspath(path)}: PNG masks are raster images; read an SVG, "
                          "DXF or GDS file for geometry")


def read_interface_paths(path: str | os.PathLike, *, tolerance_mm: float = 1e-3
                         ) -> list[np.ndarray]:
    """Polylines ``(K, 2) float64`` mm (y up) from an SVG or DXF drawing, for ``snap``."""
    fmt = OutputFormat.from_path(path)
    if fmt is OutputFormat.SVG:
        return read_svg_paths(path, tolerance_mm=tolerance_mm)
    if fmt is OutputFormat.DXF:
        return read_dxf_paths(path, tolerance_mm=tolerance_mm)
    raise FileFormatError(f"{os.fspath(path)}: interface curves are read from .svg or .dxf "
                          f"files, not .{fmt.value}")
