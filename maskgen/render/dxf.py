"""DXF R12 masks for shops, and reading DXF masks and interface curves back.

Model space, mm (``$INSUNITS = 4``, ``$MEASUREMENT = 1``, added to the R12 header by
hand since ezdxf writes them for R2000+ only), layout coordinates with y up (mirrored
about the sheet centre line when asked).  Only closed, zero-width 2D POLYLINEs; no
hatching, no TEXT (labels are glyph polygons).  Layers:

- ``SHEET``: the sheet outline;
- ``LIT``: every ring of every lit polygon, tagged with XDATA ``MASKGEN``
  (``ring=exterior|hole``, ``polygon=k``) so it reads back exactly;
- ``MARKS``, ``LABELS``: corner squares, alignment marks; label glyphs, scale bar,
  director arrow;
- ``DRAWN``: everything opaque on the mask for the chosen tone (sheet minus lit for
  ``lit-clear``, lit for ``lit-opaque``, plus marks and labels), cut into hole-free
  pieces: R12 has no holes, so each ring with a hole is split at least once;
- ``META`` (switched off): a POINT whose XDATA holds the metadata JSON.
"""
from __future__ import annotations

import io
import logging
import os
from contextlib import contextmanager
from typing import Any, Mapping

import numpy as np
from shapely.geometry import MultiPolygon, Polygon, box

from maskgen import resources
from maskgen.errors import FileFormatError
from maskgen.layout import Layout
from maskgen.render._mask import mask_layout
from maskgen.render._annotate import annotate, glyph_rings
from maskgen.render._frame import Page, dumps, file_metadata, loads, unmirror_axis
from maskgen.measurable import check_measurable, unmeasurable
from maskgen.render._polygons import (mirror_points, mirror_x, polygon_rings,
                                      rings_to_multipolygon, single_polygon, split_holes)
from maskgen.render.options import RenderOptions, Tone
from maskgen.render.formats import Format, register_format

APPID = "MASKGEN"
LAYER_COLOURS = {"SHEET": 8, "LIT": 3, "MARKS": 5, "LABELS": 4, "DRAWN": 7, "META": 9}
CHUNK = 240  # R12 strings hold at most 255 bytes
#: $INSUNITS code -> mm (0 = unitless, read as mm)
INSUNITS_MM = {0: 1.0, 1: 25.4, 2: 304.8, 4: 1.0, 5: 10.0, 6: 1000.0, 8: 25.4e-6,
               9: 25.4e-3, 10: 914.4, 13: 1e-3, 14: 1e-6}
CURVES = ("LINE", "POLYLINE", "LWPOLYLINE", "SPLINE", "ARC", "CIRCLE", "ELLIPSE")


class _QuietR12Units(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return "not exported for DXF R12" not in record.getMessage()


@contextmanager
def _quiet_ezdxf():
    """ezdxf.new("R12") logs that it cannot export $INSUNITS; we add it ourselves."""
    logger, quiet = logging.getLogger("ezdxf"), _QuietR12Units()
    logger.addFilter(quiet)
    try:
        yield
    finally:
        logger.removeFilter(quiet)


def _add_rings(msp, rings, layer: str, tags=None) -> None:
    for k, ring in enumerate(rings):
        pts = ring[:-1] if len(ring) > 1 and np.array_equal(ring[0], ring[-1]) else ring
        entity = msp.add_polyline2d([tuple(p) for p in pts.tolist()], close=True,
                                    dxfattribs={"layer": layer})
        if tags is not None:
            entity.set_xdata(APPID, [(1000, t) for t in tags[k]])


def _polylines(doc, rings, layer: str, tags=None) -> str:
    """Closed 2D POLYLINEs of ``rings`` as R12 text, the tags ezdxf writes for
    ``add_polyline2d`` (handles from the document's own generator, so ``$HANDSEED``
    stays above them), written directly: ezdxf's entity objects cost ~70 us a vertex.
    """
    handle = doc.entitydb.handles.next
    out = []
    for k, ring in enumerate(rings):
        pts = ring[:-1] if len(ring) > 1 and np.array_equal(ring[0], ring[-1]) else ring
        xdata = "" if tags is None else f"1001\n{APPID}\n" + "".join(f"1000\n{t}\n" for t in tags[k])
        out.append(f"  0\nPOLYLINE\n  5\n{handle()}\n  8\n{layer}\n 66\n1\n 10\n0.0\n 20\n0.0\n"
                   f" 30\n0.0\n 70\n1\n{xdata}")
        out += [f"  0\nVERTEX\n  5\n{handle()}\n  8\n{layer}\n 10\n{x!r}\n 20\n{y!r}\n 30\n0.0\n"
                f" 70\n0\n" for x, y in pts[:, :2].tolist()]
        out.append(f"  0\nSEQEND\n  5\n{handle()}\n  8\n{layer}\n")
    return "".join(out)


def glyph_block_name(char: str) -> str:
    """Name of the block holding one character's glyph (R12 names: A-Z 0-9 _ $ -)."""
    return f"MASKGEN_GLYPH_{ord(char):02X}"


def _add_glyphs(doc, placed: list[tuple[str, float, float, float]],
                axis: float | None) -> list[np.ndarray]:
    """Each distinct character once, as a BLOCK; every occurrence INSERTed on LABELS and
    on DRAWN.  ``placed``: ``(char, x_mm, y_mm, size_mm)`` before mirroring.

    The block's polylines are on layer ``0``, which DXF readers draw on the layer of the
    INSERT, so the one glyph shows on both layers.  A mirrored file holds mirrored
    glyphs, so every INSERT has plain positive scales (no negative scale for a CAM
    program to get wrong).  Returns the corners of every placed glyph's box (for the
    drawing extents).
    """
    msp = doc.modelspace()
    flip = 1.0 if axis is None else -1.0
    shapes = {c: [r * (flip, 1.0) for r in glyph_rings(c)] for c, *_ in placed}
    for char, rings in sorted(shapes.items()):
        _add_rings(doc.blocks.new(glyph_block_name(char)), rings, "0")
    corners = []
    for char, x, y, size in placed:
        (px, py), = mirror_points(np.array([[x, y]]), axis)
        rings = np.vstack(shapes[char])
        corners.append(np.array([px, py]) + size * np.vstack([rings.min(axis=0), rings.max(axis=0)]))
        for layer in ("LABELS", "DRAWN"):
            msp.add_blockref(glyph_block_name(char), (px, py),
                             dxfattribs={"layer": layer, "xscale": size, "yscale": size})
    return corners


def dxf_bytes(layout: Layout, options: RenderOptions, provenance: Mapping[str, Any]) -> bytes:
    """Render ``layout`` as DXF R12 (bytes, cp1252 text).

    Parameters
    ----------
    layout : Layout
        Geometry in mm, y up.
    options : RenderOptions
        Tone (what goes on ``DRAWN``), mirror, margin (mm) and annotations.
    provenance : mapping
        Stored with tone, mirror and frame as JSON in the ``META`` layer's XDATA.
    """
    from maskgen import __version__

    layout, _ = mask_layout(layout, options)
    page = Page.around(layout.sheet.bounds, options.margin_mm)
    axis = page.mirror_axis_x_mm if options.mirror else None
    version = str(provenance.get("maskgen_version") or __version__)
    notes = annotate(layout, options, page, version)
    import ezdxf  # on use (~0.3 s): importing maskgen.render must not pay for it

    with _quiet_ezdxf():
        doc = ezdxf.new("R12")
    doc.appids.add(APPID)
    for name, colour in LAYER_COLOURS.items():
        layer = doc.layers.add(name, color=colour)
        if name == "META":
            layer.off()
    msp = doc.modelspace()

    sheet = mirror_x(layout.sheet, axis)
    lit = mirror_x(layout.lit, axis)
    lit_rings = polygon_rings(lit)
    marks = [mirror_points(r, axis) for r in notes.mark_rings()]
    shapes = [mirror_points(r, axis) for r in notes.shape_rings()]
    opaque = sheet.difference(lit) if options.tone is Tone.LIT_CLEAR else lit
    pieces = [np.asarray(p.exterior.coords) for p in split_holes(opaque)]
    polylines = "".join([
        _polylines(doc, [r for _, _, r in polygon_rings(sheet)], "SHEET"),
        _polylines(doc, [r for _, _, r in lit_rings], "LIT",
                   [(f"ring={'exterior' if ext else 'hole'}", f"polygon={k}")
                    for k, ext, _ in lit_rings]),
        _polylines(doc, marks, "MARKS"), _polylines(doc, shapes, "LABELS"),
        _polylines(doc, pieces + marks + shapes, "DRAWN")])
    glyph_extents = _add_glyphs(doc, [(ch, x, y, t.size_mm) for t in notes.texts
                                      for ch, x, y in t.glyphs()], axis)
    everything = [r for _, _, r in polygon_rings(sheet)] + [r for _, _, r in lit_rings] + marks + shapes
    extent = np.vstack([np.vstack(everything)[:, :2], *glyph_extents])
    # ezdxf copies the model space's extents into $EXTMIN/$EXTMAX as it writes
    msp.dxf.extmin = (*extent.min(axis=0).tolist(), 0.0)
    msp.dxf.extmax = (*extent.max(axis=0).tolist(), 0.0)

    text = dumps(file_metadata(provenance, options, page))
    chunks = [text[i:i + CHUNK] for i in range(0, len(text), CHUNK)]
    per_point = 60  # 60 x 240 bytes stays below R12's 16 kB of XDATA per entity
    for start in range(0, len(chunks), per_point):
        point = msp.add_point((page.x0, page.y0), dxfattribs={"layer": "META"})
        point.set_xdata(APPID, [(1000, f"meta={start // per_point}")]
                        + [(1000, c) for c in chunks[start:start + per_point]])
    out = io.StringIO()
    doc.write(out)
    body = out.getvalue().replace(
        "  2\nHEADER\n", "  2\nHEADER\n  9\n$INSUNITS\n 70\n4\n  9\n$MEASUREMENT\n 70\n1\n", 1)
    entities = body.index("  2\nENTITIES\n")
    end = body.index("  0\nENDSEC\n", entities)
    body = body[:end] + polylines + body[end:]
    return body.encode(doc.output_encoding)


def _open(source: str | os.PathLike | bytes):
    import ezdxf
    from ezdxf.lldxf.const import DXFError

    try:
        if isinstance(source, (bytes, bytearray)):
            text = bytes(source).decode("cp1252", errors="replace")
            return ezdxf.read(io.StringIO(text)), "DXF data"
        resources.require_file_read(source, resources.READ_BYTES_PER_FILE_BYTE[".dxf"], "reading")
        return ezdxf.readfile(os.fspath(source)), os.fspath(source)
    except (OSError, DXFError, UnicodeDecodeError) as exc:
        name = "DXF data" if isinstance(source, (bytes, bytearray)) else os.fspath(source)
        raise FileFormatError(f"{name}: not a readable DXF file ({exc})") from None


def _metadata(doc, name: str) -> dict:
    parts = []
    for point in doc.modelspace().query("POINT"):
        if not point.has_xdata(APPID):
            continue
        tags = [t.value for t in point.get_xdata(APPID)]
        if tags and str(tags[0]).startswith("meta="):
            parts.append((int(str(tags[0])[5:]), "".join(map(str, tags[1:]))))
    return loads("".join(t for _, t in sorted(parts)), name) if parts else {}


def _scale(doc, meta: dict) -> float:
    """mm per drawing unit: maskgen files are mm; others by $INSUNITS (default mm)."""
    if meta:
        return 1.0
    return INSUNITS_MM.get(int(doc.header.get("$INSUNITS", 0) or 0), 1.0)


def _vertices(entity) -> tuple[np.ndarray, np.ndarray]:
    """Polyline vertices ``(K, 2)`` and bulges ``(K,)`` (LWPOLYLINE or 2D POLYLINE)."""
    if entity.dxftype() == "LWPOLYLINE":
        xyb = np.array(list(entity.get_points("xyb")), dtype=float).reshape(-1, 3)
        return xyb[:, :2], xyb[:, 2]
    verts = list(entity.vertices)
    xy = np.array([tuple(v.dxf.location)[:2] for v in verts], dtype=float).reshape(-1, 2)
    return xy, np.array([v.dxf.get("bulge", 0.0) for v in verts], dtype=float)


def _flatten(entity, tol: float) -> tuple[np.ndarray, bool] | None:
    """Entity -> (points (K, 2) drawing units, closed); arcs within ``tol`` of the curve."""
    kind = entity.dxftype()
    closed = False
    if kind == "LINE":
        pts = np.array([tuple(entity.dxf.start)[:2], tuple(entity.dxf.end)[:2]])
    elif kind in ("ARC", "CIRCLE"):
        pts = np.array([(v.x, v.y) for v in entity.flattening(sagitta=tol)])
        closed = kind == "CIRCLE"
    elif kind in ("ELLIPSE", "SPLINE"):
        pts = np.array([(v.x, v.y) for v in entity.flattening(distance=tol)])
        closed = bool(getattr(entity, "closed", False))
    elif kind in ("LWPOLYLINE", "POLYLINE"):
        if kind == "POLYLINE" and not entity.is_2d_polyline:
            return None
        pts, bulges = _vertices(entity)
        closed = bool(entity.is_closed)
        if np.any(bulges[: len(pts) if closed else len(pts) - 1] != 0):
            pieces = [np.array([(v.x, v.y) for v in part.flattening(sagitta=tol)])
                      if part.dxftype() == "ARC" else
                      np.array([tuple(part.dxf.start)[:2], tuple(part.dxf.end)[:2]])
                      for part in entity.virtual_entities()]
            chain = [pieces[0]]
            for piece in pieces[1:]:  # arcs may run either way; join end to start
                if np.hypot(*(piece[-1] - chain[-1][-1])) < np.hypot(*(piece[0] - chain[-1][-1])):
                    piece = piece[::-1]
                chain.append(piece[1:])
            pts = np.vstack(chain)
    else:
        return None
    if len(pts) < 2:
        return None
    size = max(1.0, float(np.abs(pts).max()))
    closed = closed or (len(pts) > 2 and np.allclose(pts[0], pts[-1], rtol=0, atol=1e-12 * size))
    if closed and not np.array_equal(pts[0], pts[-1]):
        pts = np.vstack([pts, pts[:1]])
    return pts, closed


def _tagged_lit(entities, scale: float, name: str) -> MultiPolygon | None:
    """Rebuild lit polygons from maskgen's XDATA tags; None if any ring is untagged."""
    groups: dict[int, dict] = {}
    for e in entities:
        if not e.has_xdata(APPID):
            return None
        tags = dict(str(t.value).split("=", 1) for t in e.get_xdata(APPID) if "=" in str(t.value))
        pts = np.array([tuple(v)[:2] for v in e.points()], dtype=float) * scale
        group = groups.setdefault(int(tags.get("polygon", -1)), {"shell": None, "holes": []})
        if tags.get("ring") == "exterior":
            group["shell"] = pts
        else:
            group["holes"].append(pts)
    polys = [Polygon(g["shell"], g["holes"]) for g in groups.values() if g["shell"] is not None]
    if len(polys) != len(groups):
        raise FileFormatError(f"{name}: a tagged LIT polygon has no exterior ring")
    return MultiPolygon(polys)


def read_dxf(source: str | os.PathLike | bytes, *, tolerance_mm: float = 1e-4
             ) -> tuple[Polygon, MultiPolygon, dict]:
    """Sheet, lit region (layout mm, y up) and metadata of a DXF mask.

    Lit: closed polylines (POLYLINE, LWPOLYLINE, also circles, closed splines and
    ellipses) on a layer named ``LIT`` in any case, holes by nesting parity (rings
    tagged by maskgen are rebuilt from their tags).  Sheet: the closed outline on
    ``SHEET``, else the lit region's bounding box.  maskgen files are un-mirrored with
    their recorded axis; other files are scaled to mm by ``$INSUNITS``.

    Raises
    ------
    FileFormatError
        Unreadable file, no closed shape on a ``LIT`` layer, or rings that do not bound
        a region.
    """
    doc, name = _open(source)
    meta = _metadata(doc, name)
    scale = _scale(doc, meta)
    axis = unmirror_axis(meta, name)
    msp = doc.modelspace()
    on_layer = {}
    unread: list[str] = []
    for e in msp:
        layer = e.dxf.layer.upper()
        if e.dxftype() in CURVES:
            on_layer.setdefault(layer, []).append(e)
        elif layer == "LIT":
            unread.append(e.dxftype())
        elif e.dxftype() == "INSERT" and _block_has_lit(doc, e):
            unread.append("INSERT of a block holding LIT entities")
    flat_lit = [(e, _flatten(e, tolerance_mm / scale)) for e in on_layer.get("LIT", [])]
    unread += [e.dxftype() + ("" if f is None else " (open)") for e, f in flat_lit
               if f is None or not f[1]]
    if unread:
        raise unmeasurable(name, f"the LIT layer holds {len(unread)} entit(y/ies) maskgen does "
                                 f"not read as closed geometry ({', '.join(sorted(set(unread)))}); "
                                 "draw lit regions as closed polylines")
    rings = [f[0] * scale for _, f in flat_lit]
    sheet_rings = [f[0] * scale for e in on_layer.get("SHEET", [])
                   if (f := _flatten(e, tolerance_mm / scale)) and f[1]]
    check_measurable(rings, sheet_rings, name)
    lit_entities = [e for e in on_layer.get("LIT", []) if e.dxftype() == "POLYLINE" and e.is_closed]
    lit = _tagged_lit(lit_entities, scale, name) if meta and lit_entities else None
    if lit is None:
        if not rings:
            raise FileFormatError(f"{name}: no closed polyline on a layer named LIT")
        lit = rings_to_multipolygon(rings, name)
    sheet = (single_polygon(rings_to_multipolygon(sheet_rings, name), name) if sheet_rings
             else box(*lit.bounds))
    return mirror_x(sheet, axis), mirror_x(lit, axis), meta


def _block_has_lit(doc, insert) -> bool:
    """Whether the block an INSERT places holds entities on LIT (any nesting depth)."""
    seen = set()

    def holds(block_name: str) -> bool:
        if block_name in seen:
            return False
        seen.add(block_name)
        block = doc.blocks.get(block_name)
        if block is None:
            return False
        return any(e.dxf.layer.upper() == "LIT" or
                   (e.dxftype() == "INSERT" and holds(e.dxf.name)) for e in block)

    return holds(insert.dxf.name)


def read_dxf_paths(source: str | os.PathLike | bytes, *, tolerance_mm: float = 1e-3,
                   layer: str | None = None) -> list[np.ndarray]:
    """Curves of a DXF as polylines in mm (y up): interface input for ``snap``.

    Parameters
    ----------
    source : path or bytes
        The DXF file; LINE, POLYLINE (with bulges), LWPOLYLINE, SPLINE, ARC, CIRCLE and
        ELLIPSE entities in model space are read, scaled to mm by ``$INSUNITS``.
    tolerance_mm : float
        Largest distance between a curve and its polyline, mm.
    layer : str, optional
        Only entities on this layer (any case); the ``META`` layer is always skipped.

    Returns
    -------
    list of (K, 2) float64
        One array per entity, closed ones repeating their first point last.
    """
    doc, name = _open(source)
    meta = _metadata(doc, name)
    scale = _scale(doc, meta)
    axis = unmirror_axis(meta, name)
    wanted = None if layer is None else layer.upper()
    out = []
    for e in doc.modelspace():
        lay = e.dxf.layer.upper()
        if e.dxftype() not in CURVES or lay == "META" or (wanted and lay != wanted):
            continue
        flat = _flatten(e, tolerance_mm / scale)
        if flat is not None:
            out.append(mirror_points(flat[0] * scale, axis))
    return out



register_format(Format("dxf", (".dxf",), dxf_bytes, read=read_dxf, read_curves=read_dxf_paths,
                       description="DXF R12, mm, layers per region"))
