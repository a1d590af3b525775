"""Marks, labels, scale bar and director arrow, laid out in the margin (layout mm).

Everything sits outside the sheet, at least ``gap = min(0.15 m, 1 mm)`` from it, for a
margin ``m``::

    [] pattern, material                                []   <- corner squares
       tone, mirror
       director arrow legend, maskgen version
       +--------------------------------------------+
    #  |                                            |  #    <- box-in-box + cross
       |                   sheet                    |          alignment marks
       +--------------------------------------------+
    [] <-> director                     10 mm  |====|   []  <- scale bar

The director arrow is double-headed (a director is an axis, n = -n) and always drawn.
Text is kept as :class:`TextItem`: SVG writes it as ``<text>``; DXF, GDSII and PNG
convert it to polygons with gdstk's built-in stroke font (ASCII only).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import gdstk
import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box

from maskgen.layout import Layout, as_multipolygon
from maskgen.render._frame import Page, mirror_statement
from maskgen.render._polygons import polygon_rings, split_holes
from maskgen.render.options import RenderOptions

#: gdstk's font: advance per character and descender, as fractions of the font size.
ADVANCE = 9 / 16
DESCENT = 3 / 16


@dataclass(frozen=True)
class TextItem:
    """One line of text; ``(x_mm, y_mm)`` is the lower-left corner of its box (layout mm).

    ``size_mm`` is the full font height (descender to ascender); ``text`` may use any
    Unicode (SVG), ``ascii`` is its plain-ASCII twin for the polygon font.
    """

    x_mm: float
    y_mm: float
    size_mm: float
    text: str
    ascii: str

    @property
    def baseline_mm(self) -> float:
        return self.y_mm + DESCENT * self.size_mm

    def rings(self) -> list[np.ndarray]:
        """Glyph outlines, closed ``(K, 2) float64`` rings in layout mm (hole-free)."""
        polys = gdstk.text(self.ascii, self.size_mm, (self.x_mm, self.y_mm))
        return [np.vstack([p.points, p.points[:1]]) for p in polys]

    def glyphs(self) -> list[tuple[str, float, float]]:
        """``(character, x_mm, y_mm)`` of every character with a glyph: its
        :func:`glyph_rings` scaled by ``size_mm`` and moved to ``(x, y)`` give
        :meth:`rings` (the font is monospaced, ADVANCE per character)."""
        step = ADVANCE * self.size_mm
        return [(ch, self.x_mm + k * step, self.y_mm) for k, ch in enumerate(self.ascii)
                if glyph_rings(ch)]


@lru_cache(maxsize=256)
def glyph_rings(char: str) -> tuple[np.ndarray, ...]:
    """Outline of one character at font size 1 with its box's lower-left corner at the
    origin: closed hole-free ``(K, 2) float64`` rings (none for a space)."""
    return tuple(np.vstack([p.points, p.points[:1]]) for p in gdstk.text(char, 1.0, (0.0, 0.0)))


@dataclass(frozen=True)
class Annotations:
    """What goes in the margin (layout mm, before mirroring)."""

    marks: MultiPolygon
    arrow: Polygon
    scale_bar: MultiPolygon
    texts: tuple[TextItem, ...]

    def mark_rings(self) -> list[np.ndarray]:
        """Hole-free rings of the marks, ``(K, 2) float64`` closed, layout mm."""
        return [r for _, _, r in polygon_rings(MultiPolygon(split_holes(self.marks)))]

    def label_rings(self) -> list[np.ndarray]:
        """Hole-free rings of arrow, scale bar and glyphs, layout mm."""
        return self.shape_rings() + [r for t in self.texts for r in t.rings()]

    def shape_rings(self) -> list[np.ndarray]:
        """Hole-free rings of the arrow and scale bar (the labels but their text), layout mm."""
        return [r for _, _, r in polygon_rings(MultiPolygon([self.arrow, *self.scale_bar.geoms]))]


def label_lines(layout: Layout, options: RenderOptions, version: str) -> list[tuple[str, str]]:
    """The parameter label, top line first, as ``(unicode, ascii)`` pairs."""
    m = layout.material
    warn = "" if layout.compatible else "  INCOMPATIBLE (comparison only)"
    line1 = (f"{layout.name}  λ∥ = {m.lam_par:.6g}  ν = {m.nu:.6g}  θ = ±{m.theta_deg:.4f}°"
             f"  λ⊥ = {m.lam_perp:.6g}{warn}",
             f"{layout.name}  lam_par = {m.lam_par:.6g}  nu = {m.nu:.6g}  theta = +-"
             f"{m.theta_deg:.4f} deg  lam_perp = {m.lam_perp:.6g}{warn}")
    line2 = f"{options.tone.statement} (black = opaque)  {mirror_statement(options.mirror)}"
    line3 = (f"↔ = director  maskgen {version}", f"<-> = director  maskgen {version}")
    if layout.director is not None:  # a patterned director (docs/director.md): name it
        d = layout.director
        where = f" about ({d.center_mm[0]:g}, {d.center_mm[1]:g}) mm" if d.defects and d.kind != "grid" else ""
        line3 = (f"director: {d.spec()}{where}  ↔ = x  maskgen {version}",
                 f"director: {d.spec()}{where}  <-> = x  maskgen {version}")
    return [line1, (line2, line2), line3]


def nice_length(limit_mm: float) -> float:
    """Largest 1, 2 or 5 x 10^k mm not above ``limit_mm``."""
    k = math.floor(math.log10(limit_mm))
    for step in (5.0, 2.0, 1.0):
        if step * 10.0 ** k <= limit_mm:
            return step * 10.0 ** k
    return 10.0 ** (k - 1) * 5.0


def director_arrow(centre: tuple[float, float], length_mm: float, angle_rad: float) -> Polygon:
    """Double-headed arrow of ``length_mm`` along ``angle_rad`` (rad from x), centred."""
    h, L = 0.5 * length_mm, length_mm
    head, shaft, wing = 0.28 * L, 0.05 * L, 0.16 * L
    outline = np.array([[-h, 0], [-h + head, wing], [-h + head, shaft], [h - head, shaft],
                        [h - head, wing], [h, 0], [h - head, -wing], [h - head, -shaft],
                        [-h + head, -shaft], [-h + head, -wing]])
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    rotated = outline @ np.array([[c, s], [-s, c]])
    return Polygon(rotated + np.asarray(centre))


def alignment_mark(cx: float, cy: float, a: float) -> Polygon:
    """Box-in-box frame (coarse) around a thin cross (fine), half-size ``a`` mm."""
    frame = box(cx - a, cy - a, cx + a, cy + a).difference(
        box(cx - 0.7 * a, cy - 0.7 * a, cx + 0.7 * a, cy + 0.7 * a))
    w, arm = 0.04 * a, 0.5 * a
    cross = box(cx - arm, cy - w, cx + arm, cy + w).union(box(cx - w, cy - arm, cx + w, cy + arm))
    return frame.union(cross)


def annotate(layout: Layout, options: RenderOptions, page: Page, version: str) -> Annotations:
    """Lay out marks, label, scale bar and director arrow in the margin of ``page``.

    Parameters
    ----------
    layout : Layout
        Supplies the sheet, material, name and director.
    options : RenderOptions
        Which annotations to draw and the margin ``m`` (mm) they are sized from.
    page : Page
        The sheet's bounding box grown by the margin.
    version : str
        maskgen version for the label.
    """
    sx0, sy0, sx1, sy1 = page.sheet_bounds
    m = page.margin_mm
    width, height = sx1 - sx0, sy1 - sy0
    gap = min(0.15 * m, 1.0)
    shapes = []
    if options.marks:
        c = min(0.3 * m, 3.0)
        for x, y in ((sx0 - gap - c, sy0 - gap - c), (sx1 + gap, sy0 - gap - c),
                     (sx0 - gap - c, sy1 + gap), (sx1 + gap, sy1 + gap)):
            shapes.append(box(x, y, x + c, y + c))
        a = min(0.3 * m, 4.0, 0.4 * height)
        cy = 0.5 * (sy0 + sy1)
        shapes += [alignment_mark(sx0 - 0.5 * m, cy, a), alignment_mark(sx1 + 0.5 * m, cy, a)]
    marks = as_multipolygon(shapely.union_all(shapes)) if shapes else MultiPolygon()

    arrow_len = min(0.6 * m, 10.0, 0.3 * width)
    arrow = director_arrow((sx0 + 0.5 * arrow_len, sy0 - 0.5 * m), arrow_len, layout.director_rad)

    texts: list[TextItem] = []
    bar = MultiPolygon()
    if options.scale_bar:
        length = nice_length(0.3 * width)
        bar = MultiPolygon([box(sx1 - length, sy0 - 0.75 * m, sx1, sy0 - 0.63 * m)])
        size = min(0.25 * m, 2.5)
        words = f"{length:g} mm"
        texts.append(TextItem(sx1 - length, sy0 - 0.55 * m, size, words, words))
    if options.label:
        lines = label_lines(layout, options, version)
        longest = max(len(u) for _, u in lines)
        n = len(lines)
        size = min((m - 2 * gap) / (1.25 * n - 0.05), 3.0, width / (ADVANCE * longest))
        for k, (uni, asc) in enumerate(lines):
            y = sy1 + gap + (n - 1 - k) * 1.25 * size
            texts.append(TextItem(sx0, y, size, uni, asc))
    return Annotations(marks=marks, arrow=arrow, scale_bar=bar, texts=tuple(texts))
