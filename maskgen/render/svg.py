"""SVG masks at true scale, and reading SVG masks and interface curves back.

The root has ``width="{W}mm" height="{H}mm"`` and ``viewBox="0 0 W H"``: one user unit
is one millimetre.  Four Inkscape layers (``<g>`` with ``id`` and ``inkscape:label``):

- ``sheet``: the sheet outline; filled opaque for ``lit-clear``, a 0.02 mm hairline
  for ``lit-opaque``;
- ``lit``: one ``<path>`` per lit polygon (holes as subpaths, ``fill-rule="evenodd"``),
  white (clear) for ``lit-clear``, black (opaque) for ``lit-opaque``;
- ``marks``: corner squares and box-in-box alignment marks, in the margin;
- ``labels``: parameter label, scale bar, and always the director arrow.

Black is opaque, white (or nothing) clear.  ``<metadata>`` holds the provenance JSON
in a ``<maskgen:provenance>`` element, with the tone, the mirror and the frame, so
:func:`read_svg` can undo the y flip and the mirror.
"""
from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import svgwrite
from shapely.geometry import MultiPolygon, Polygon, box
from svgwrite.extensions import Inkscape

from maskgen import resources
from maskgen.errors import FileFormatError
from maskgen.layout import Layout
from maskgen.render._mask import mask_layout
from maskgen.render._annotate import annotate
from maskgen.render._frame import (Page, PageTransform, dumps, file_metadata, loads,
                                   unmirror_axis)
from maskgen.measurable import check_measurable, unmeasurable
from maskgen.render._polygons import polygon_rings, rings_to_multipolygon, single_polygon
from maskgen.render._svgparse import metadata_text, parse_svg
from maskgen.render.options import RenderOptions, Tone
from maskgen.render.formats import Format, register_format

LAYERS = ("sheet", "lit", "marks", "labels")
NAMESPACE = "urn:maskgen:metadata:1"
OPAQUE, CLEAR = "#000000", "#ffffff"
HAIRLINE_MM = 0.02
FONT = "DejaVu Sans, Arial, Helvetica, sans-serif"
_TRAILING = re.compile(r"(\.\d*?)0+(?=[ ,]|$)")
_BARE_POINT = re.compile(r"\.(?=[ ,]|$)")
_MINUS_ZERO = re.compile(r"(?<![\d.])-0(?=[ ,]|$)")


def _trim(text: str) -> str:
    return _MINUS_ZERO.sub("0", _BARE_POINT.sub("", _TRAILING.sub(r"\1", text)))


def num(value: float) -> str:
    """One number (mm) to 7 decimals (0.1 nm), trailing zeros dropped."""
    return _trim("%.7f" % float(value))


def pairs(points: np.ndarray) -> str:
    """``(K, 2)`` points (mm) as ``"x,y x,y ..."`` to 7 decimals."""
    flat = np.asarray(points, dtype=float).ravel()
    return _trim(("%.7f,%.7f " * (len(flat) // 2) % tuple(flat)).rstrip())


def path_data(rings: list[np.ndarray]) -> str:
    """SVG path data for closed rings in page mm: ``M x,y L ... Z`` per ring."""
    parts = []
    for ring in rings:
        ring = ring[:-1] if len(ring) > 1 and np.array_equal(ring[0], ring[-1]) else ring
        parts.append(f"M {pairs(ring[:1])} L {pairs(ring[1:])} Z")
    return " ".join(parts)


def _geometry_paths(dwg, geom, transform: PageTransform, **style) -> list:
    by_polygon: dict[int, list[np.ndarray]] = {}
    for k, _, ring in polygon_rings(geom):
        by_polygon.setdefault(k, []).append(transform.to_page(ring))
    return [dwg.path(d=path_data(rings), fill_rule="evenodd", **style)
            for rings in by_polygon.values()]


def svg_bytes(layout: Layout, options: RenderOptions, provenance: Mapping[str, Any]) -> bytes:
    """Render ``layout`` as an SVG file (UTF-8 bytes).

    Parameters
    ----------
    layout : Layout
        Geometry in mm, y up.
    options : RenderOptions
        Tone, mirror, margin (mm) and which annotations to draw.
    provenance : mapping
        Parameters, version, time...; stored as JSON in ``<metadata>`` together with
        tone, mirror and the frame (see :func:`maskgen.render.provenance`).
    """
    from maskgen import __version__

    layout, _ = mask_layout(layout, options)
    page = Page.around(layout.sheet.bounds, options.margin_mm)
    transform = page.transform(options.mirror)
    version = str(provenance.get("maskgen_version") or __version__)
    notes = annotate(layout, options, page, version)
    w, h = num(page.width_mm), num(page.height_mm)
    dwg = svgwrite.Drawing(size=(f"{w}mm", f"{h}mm"), viewBox=f"0 0 {w} {h}",
                           profile="full", debug=False)
    ink = Inkscape(dwg)
    layer = {name: ink.layer(label=name, id=name) for name in LAYERS}
    clear_tone = options.tone is Tone.LIT_CLEAR
    sheet_style = ({"fill": OPAQUE, "stroke": "none"} if clear_tone else
                   {"fill": "none", "stroke": OPAQUE, "stroke_width": HAIRLINE_MM})
    for p in _geometry_paths(dwg, layout.sheet, transform, **sheet_style):
        layer["sheet"].add(p)
    for p in _geometry_paths(dwg, layout.lit, transform, fill=CLEAR if clear_tone else OPAQUE,
                             stroke="none"):
        layer["lit"].add(p)
    for p in _geometry_paths(dwg, notes.marks, transform, fill=OPAQUE, stroke="none"):
        layer["marks"].add(p)
    for geom, ident in ((notes.arrow, "director-arrow"), (notes.scale_bar, "scale-bar")):
        for p in _geometry_paths(dwg, geom, transform, fill=OPAQUE, stroke="none", id=ident):
            layer["labels"].add(p)
    for item in notes.texts:
        x, y = transform.to_page([[item.x_mm, item.baseline_mm]])[0]
        text = dwg.text(item.text, insert=(num(x), num(y)), font_size=num(0.95 * item.size_mm),
                        font_family=FONT, fill=OPAQUE)
        if options.mirror:  # mirrored drawing, mirrored text: reflect about the anchor
            text["transform"] = f"matrix(-1 0 0 1 {num(2 * x)} 0)"
        layer["labels"].add(text)
    for name in LAYERS:
        dwg.add(layer[name])

    root = dwg.get_xml()
    meta = file_metadata(provenance, options, page)
    title = ET.Element("title")
    title.text = f"maskgen {layout.name} mask, {options.tone.statement}"
    holder = ET.Element("metadata", {"id": "maskgen-metadata"})
    record = ET.SubElement(holder, "maskgen:provenance", {"xmlns:maskgen": NAMESPACE})
    record.text = dumps(meta)
    root.insert(0, holder)
    root.insert(0, title)
    body = ET.tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="utf-8"?>\n' + body + "\n").encode("utf-8")


def _load(source: str | os.PathLike | bytes) -> tuple[bytes, str]:
    if isinstance(source, (bytes, bytearray)):
        return bytes(source), "SVG data"
    resources.require_file_read(source, resources.READ_BYTES_PER_FILE_BYTE[".svg"], "reading")
    try:
        return Path(source).read_bytes(), os.fspath(source)
    except OSError as exc:
        raise FileFormatError(f"{os.fspath(source)}: cannot read ({exc.strerror})") from None


def _frame(doc, source: str) -> tuple[PageTransform, dict]:
    text = metadata_text(doc.root, "provenance")
    meta = loads(text, source) if text else {}
    if "page_origin_mm" in meta and "page_top_mm" in meta:
        try:
            x0, top = float(meta["page_origin_mm"][0]), float(meta["page_top_mm"])
        except (TypeError, ValueError, IndexError):
            raise FileFormatError(f"{source}: page_origin_mm/page_top_mm in the metadata "
                                  "are not numbers") from None
        return PageTransform(x0, top, unmirror_axis(meta, source)), meta
    # a drawing not made by maskgen: origin at the bottom-left of the page, y up
    return PageTransform(0.0, doc.height_mm or 0.0, None), meta


def read_svg(source: str | os.PathLike | bytes, *, tolerance_mm: float = 1e-4
             ) -> tuple[Polygon, MultiPolygon, dict]:
    """Sheet, lit region (layout mm, y up) and metadata of an SVG mask.

    Layers are found by ``id`` or ``inkscape:label`` (``sheet``, ``lit``, any case).
    Closed shapes in ``lit`` bound the lit region by nesting parity (a ring inside
    another is a hole); the sheet is the ``sheet`` layer's outline or, without one,
    the lit region's bounding box.  Maskgen's own files are mapped back with their
    recorded frame and mirror; other drawings get the origin at the page's
    bottom-left corner.

    Parameters
    ----------
    source : path or bytes
        The SVG file.
    tolerance_mm : float
        Chord tolerance for flattening curves, mm.

    Raises
    ------
    FileFormatError
        Unparseable XML, no ``lit`` layer, or rings that do not bound a region.
    """
    data, name = _load(source)
    doc = parse_svg(data, tolerance_mm, name)
    transform, meta = _frame(doc, name)
    unread = [what for what, layers in doc.unread if "lit" in layers]
    if unread:
        raise unmeasurable(name, f"the lit layer holds {len(unread)} element(s) maskgen does "
                                 f"not read as geometry ({', '.join(sorted(set(unread)))}); "
                                 "draw lit regions as closed paths")
    found = set().union(*(s.layers for s in doc.shapes)) if doc.shapes else set()
    if "lit" not in found:
        raise FileFormatError(f"{name}: no shapes in a layer with id or inkscape:label 'lit'")
    unpainted = [s.paint for s in doc.shapes if "lit" in s.layers and s.paint != "fill"]
    if "stroke" in unpainted:
        raise unmeasurable(name, f"the lit layer holds {unpainted.count('stroke')} stroke-only "
                                 "shape(s) (fill none): an outline lights a band stroke-width wide, "
                                 "not the region it encloses; give lit shapes a fill, or turn the "
                                 "stroke into a filled outline (Inkscape: Path > Stroke to Path)")
    if unpainted:
        raise unmeasurable(name, f"the lit layer holds {len(unpainted)} shape(s) with neither fill "
                                 "nor stroke, which light nothing; give lit shapes a fill or "
                                 "delete them")
    n_open = sum(1 for s in doc.shapes if "lit" in s.layers and not s.closed)
    if n_open:
        raise unmeasurable(name, f"the lit layer holds {n_open} open path(s) or line(s); "
                                 "lit regions are closed shapes (end each path with Z)")
    rings = [transform.from_page(s.points) for s in doc.shapes if "lit" in s.layers and s.closed]
    sheet_rings = [transform.from_page(s.points) for s in doc.shapes
                   if "sheet" in s.layers and s.closed]
    check_measurable(rings, sheet_rings, name)
    lit = rings_to_multipolygon(rings, name)
    if sheet_rings:
        sheet = single_polygon(rings_to_multipolygon(sheet_rings, name), name)
    elif not lit.is_empty:
        sheet = box(*lit.bounds)
    else:
        raise FileFormatError(f"{name}: neither a 'sheet' layer nor any lit shape")
    return sheet, lit, meta


def read_svg_paths(source: str | os.PathLike | bytes, *, tolerance_mm: float = 1e-3,
                   layer: str | None = None) -> list[np.ndarray]:
    """Every subpath of an SVG as a polyline in mm, y up: interface curves for ``snap``.

    Parameters
    ----------
    source : path or bytes
        The SVG file; units from the root ``width``/``height`` and ``viewBox`` (px at
        96/in when unitless), element and ancestor ``transform`` honoured.
    tolerance_mm : float
        Largest distance between a curve (Bezier, arc, circle) and its polyline, mm.
    layer : str, optional
        Only shapes inside a group with this ``id`` or ``inkscape:label``.

    Returns
    -------
    list of (K, 2) float64
        One array per subpath of each ``path``, ``polyline``, ``polygon``, ``line``,
        ``rect``, ``circle`` and ``ellipse``, in document order; closed subpaths repeat
        their first point last.  The origin is the page's bottom-left corner, or the
        layout origin for files maskgen wrote.
    """
    data, name = _load(source)
    doc = parse_svg(data, tolerance_mm, name)
    transform, _ = _frame(doc, name)
    wanted = None if layer is None else layer.strip().lower()
    return [transform.from_page(s.points) for s in doc.shapes
            if wanted is None or wanted in s.layers]


register_format(Format("svg", (".svg",), svg_bytes, read=read_svg, read_curves=read_svg_paths,
                       description="SVG at true size (mm), layers sheet/lit/annotations"))
