"""GDSII masks for shops, and reading them back.

One library (user unit 1 um, database unit 1 nm: coordinates are exact to 1 nm), one
cell named after the pattern, layout coordinates with y up (mirrored about the sheet
centre line when asked).  GDSII polygons have no holes, so every polygon with holes
is cut into hole-free pieces first (each such ring is split at least once).  Layers
(datatype 0):

====  =========================================================================
1     sheet outline
2     lit region (hole-free pieces; their union is the lit region)
3     marks: corner squares, alignment marks
4     labels: label glyphs, scale bar, director arrow
10    drawn: everything opaque on the mask for the chosen tone, plus 3 and 4
63    metadata: TEXT elements ``maskgen:k:<JSON chunk>`` (not a shape)
====  =========================================================================
"""
from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path
from typing import Any, Mapping

import gdstk
import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box

from maskgen import resources
from maskgen._cio import captured_fds
from maskgen.errors import FileFormatError
from maskgen.layout import Layout, as_multipolygon
from maskgen.render._mask import mask_layout
from maskgen.render._annotate import annotate
from maskgen.render._frame import Page, dumps, file_metadata, loads, unmirror_axis
from maskgen.measurable import check_measurable, unmeasurable
from maskgen.render._polygons import (mirror_points, mirror_x, single_polygon, split_holes,
                                      union_pieces)
from maskgen.render.options import RenderOptions, Tone
from maskgen.render.formats import Format, register_format

SHEET, LIT, MARKS, LABELS, DRAWN, META = 1, 2, 3, 4, 10, 63
UM_PER_MM = 1000.0
CHUNK = 400  # GDSII TEXT strings are limited to 512 bytes
_CHUNK_PREFIX = re.compile(r"^maskgen:(\d+):")


def cell_name(name: str) -> str:
    """A GDSII-safe cell name (``A-Z a-z 0-9 _ ? $``, at most 32 characters)."""
    clean = re.sub(r"[^A-Za-z0-9_?$]", "_", name) or "maskgen"
    return clean[:32]


def _polygons(rings, layer: int) -> list[gdstk.Polygon]:
    out = []
    for ring in rings:
        pts = ring[:-1] if len(ring) > 1 and np.array_equal(ring[0], ring[-1]) else ring
        out.append(gdstk.Polygon(pts * UM_PER_MM, layer=layer, datatype=0))
    return out


def _piece_rings(geom) -> list[np.ndarray]:
    return [np.asarray(p.exterior.coords) for p in split_holes(geom)]


def gds_bytes(layout: Layout, options: RenderOptions, provenance: Mapping[str, Any]) -> bytes:
    """Render ``layout`` as a GDSII stream (bytes).

    Parameters
    ----------
    layout : Layout
        Geometry in mm, y up (written in um).
    options : RenderOptions
        Tone (what goes on layer 10), mirror, margin (mm) and annotations.
    provenance : mapping
        Stored with tone, mirror and the frame as JSON chunks in layer-63 TEXT.
    """
    from maskgen import __version__

    layout, _ = mask_layout(layout, options)
    page = Page.around(layout.sheet.bounds, options.margin_mm)
    axis = page.mirror_axis_x_mm if options.mirror else None
    version = str(provenance.get("maskgen_version") or __version__)
    notes = annotate(layout, options, page, version)

    sheet = mirror_x(layout.sheet, axis)
    lit = mirror_x(layout.lit, axis)
    marks = [mirror_points(r, axis) for r in notes.mark_rings()]
    labels = [mirror_points(r, axis) for r in notes.label_rings()]
    opaque = sheet.difference(lit) if options.tone is Tone.LIT_CLEAR else lit
    lib = gdstk.Library(name="MASKGEN", unit=1e-6, precision=1e-9)
    cell = lib.new_cell(cell_name(layout.name))
    cell.add(*_polygons(_piece_rings(sheet), SHEET))
    cell.add(*_polygons(_piece_rings(lit), LIT))
    cell.add(*_polygons(marks, MARKS))
    cell.add(*_polygons(labels, LABELS))
    cell.add(*_polygons(_piece_rings(opaque) + marks + labels, DRAWN))
    text = dumps(file_metadata(provenance, options, page))
    origin = (page.x0 * UM_PER_MM, page.y0 * UM_PER_MM)
    for k in range(0, len(text), CHUNK):
        cell.add(gdstk.Label(f"maskgen:{k // CHUNK}:{text[k:k + CHUNK]}", origin, layer=META))
    with tempfile.TemporaryDirectory(prefix="maskgen-gds-") as tmp:
        path = Path(tmp) / "mask.gds"
        lib.write_gds(str(path))
        return path.read_bytes()


def _library(source: str | os.PathLike | bytes) -> tuple[gdstk.Library, str]:
    if isinstance(source, (bytes, bytearray)):
        with tempfile.TemporaryDirectory(prefix="maskgen-gds-") as tmp:
            path = Path(tmp) / "input.gds"
            path.write_bytes(bytes(source))
            lib, _ = _library(path)
            return lib, "GDS data"
    name = os.fspath(source)
    if not Path(name).is_file():
        raise FileFormatError(f"{name}: no such GDSII file")
    resources.require_file_read(name, resources.READ_BYTES_PER_FILE_BYTE[".gds"], "reading")
    with captured_fds(2) as said:
        try:
            return gdstk.read_gds(name), name
        except (RuntimeError, OSError, ValueError) as exc:
            error = exc
        except MemoryError:
            # the file's memory was estimated above: gdstk says "Insufficient memory" when a
            # corrupt record asks for a buffer no real file of this size needs
            error = None
    detail = ("a corrupt record: gdstk ran out of buffer on a file of "
              f"{resources.format_bytes(os.path.getsize(name))}" if error is None else
              " ".join(said()).replace("[GDSTK] ", "").strip() or str(error))
    raise FileFormatError(f"{name}: not a readable GDSII file ({detail})") from None


def read_gds(source: str | os.PathLike | bytes) -> tuple[Polygon, MultiPolygon, dict]:
    """Sheet, lit region (layout mm, y up) and metadata of a GDSII mask.

    Uses the top cell with the most polygons (references are flattened): the union
    of layer 2 is the lit region, of layer 1 the sheet (default: the lit bounding
    box).  As in GDSII, overlapping polygons add up; holes come from cut or keyholed
    polygons.

    Raises
    ------
    FileFormatError
        Unreadable file, no cell, or nothing on layer 2.
    """
    lib, name = _library(source)
    cells = lib.top_level() or lib.cells
    if not cells:
        raise FileFormatError(f"{name}: the GDSII library has no cells")
    cell = max(cells, key=lambda c: len(c.get_polygons()))
    others = [c.name for c in cells
              if c is not cell and any(p.layer == LIT for p in c.get_polygons())]
    if others:
        raise unmeasurable(name, f"top cells {cell.name}, {', '.join(others)} all hold lit "
                                 f"(layer {LIT}) polygons; a mask file has one top cell")
    mm = lib.unit * 1e3  # file user unit in mm
    parts: list[tuple[int, str]] = []
    for label in cell.get_labels():
        match = _CHUNK_PREFIX.match(label.text) if label.layer == META else None
        if match:
            parts.append((int(match.group(1)), label.text[match.end():]))
    meta = loads("".join(t for _, t in sorted(parts)), name) if parts else {}
    axis = unmirror_axis(meta, name)
    rings: dict[int, list[np.ndarray]] = {}
    for poly in cell.get_polygons():
        pts = np.asarray(poly.points, dtype=float) * mm
        if len(pts) >= 3:
            rings.setdefault(poly.layer, []).append(pts)
    if not rings.get(LIT):
        raise FileFormatError(f"{name}: no polygons on layer {LIT} (lit)")
    check_measurable(rings[LIT], rings.get(SHEET, []), name)
    by_layer = {layer: [Polygon(r) for r in rs] for layer, rs in rings.items()}
    lit = _region(by_layer[LIT])
    sheet = (single_polygon(_region(by_layer[SHEET]), name) if by_layer.get(SHEET)
             else box(*lit.bounds))
    return mirror_x(sheet, axis), mirror_x(lit, axis), meta


def _region(polys: list[Polygon]) -> MultiPolygon:
    """GDSII semantics: the union of all polygons; keyholed (self-touching) ones from
    other tools are repaired into polygons with holes first."""
    fixed = [p if p.is_valid else shapely.make_valid(p) for p in polys]
    return union_pieces(g for f in fixed for g in as_multipolygon(f).geoms)


register_format(Format("gds", (".gds", ".gds2", ".gdsii"), gds_bytes, read=read_gds,
                       description="GDSII, database unit 1 nm, layers per region"))
