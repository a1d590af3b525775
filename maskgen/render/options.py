"""Rendering options: tone, mirroring, raster resolution, annotations.

Closed sets are enums (converted from text once, at the CLI); everything else lives in
one frozen :class:`RenderOptions`, validated on construction.  Pixels appear only in
:class:`RasterGrid`, the one raster specification the PNG renderer uses.
"""
from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any, Mapping

from maskgen.errors import RenderError
from maskgen.params import Param, canonical, table

#: Largest PNG written, pixels: 400 Mpx is 400 MB of 8-bit grey.
MAX_PIXELS = 400_000_000
DPI_RANGE = (10.0, 100_000.0)
MARGIN_RANGE_MM = (1.0, 1000.0)
#: ``--min-feature``, um (maskgen.relief.MAX_MIN_FEATURE_UM)
MIN_FEATURE_RANGE_UM = (0.0, 1000.0)


class Tone(str, Enum):
    """Which regions of the sheet the mask transmits.

    ``LIT_CLEAR``: lit regions transmit light; the rest of the sheet is drawn opaque.
    ``LIT_OPAQUE``: lit regions are drawn opaque (for a negative process); the rest of
    the sheet is clear.  Outside the sheet the mask is clear for both.
    """

    LIT_CLEAR = "lit-clear"
    LIT_OPAQUE = "lit-opaque"

    @property
    def statement(self) -> str:
        """The tone as mask shops want it stated: ``"lit = clear"`` / ``"lit = opaque"``."""
        return "lit = clear" if self is Tone.LIT_CLEAR else "lit = opaque"


class PngMode(str, Enum):
    """PNG pixel format.

    ``GREY``: 8-bit grey, edges anti-aliased by the exact area of each pixel covered.
    ``BILEVEL``: exact 1-bit (PIL mode ``"1"``, no dithering): a pixel is opaque iff
    its centre lies inside the opaque region.
    """

    GREY = "grey"
    BILEVEL = "1bit"


class OutputFormat(str, Enum):
    """The built-in output formats, chosen from the file extension by :meth:`from_path`.

    The registry (:mod:`maskgen.render.formats`) is the full list: a format registered
    there is rendered by name (``render_bytes(layout, "name", ...)``) without an entry here.
    """

    SVG = "svg"
    PNG = "png"
    DXF = "dxf"
    GDS = "gds"
    HTML = "html"  # the design report (maskgen.report), not a mask

    @classmethod
    def from_path(cls, path: str | os.PathLike) -> "OutputFormat":
        """Format for ``path`` by its (case-insensitive) extension.

        Raises
        ------
        RenderError
            If the extension is not one of ``.svg .png .dxf .gds .gds2 .gdsii .html``.
        """
        from maskgen.render.formats import format_for_path  # the registry of every format

        return cls(format_for_path(path).name)


def _in_range(name: str, value: float, low: float, high: float, unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
            or not low <= value <= high:
        raise RenderError(f"{name}={value!r} must be a number in [{low:g}, {high:g}]{unit}")
    return float(value)


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise RenderError(f"{name}={value!r} must be True or False")
    return value


def _enum(name: str, value: object, kind: type[Enum]) -> Enum:
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in kind)
        raise RenderError(f"{name}={value!r} must be one of {allowed}") from None


@dataclass(frozen=True)
class RenderOptions:
    """How a layout is drawn.  Change with :func:`dataclasses.replace`.

    Parameters
    ----------
    tone : Tone
        Which regions are opaque (see :class:`Tone`); text values are accepted.
    mirror : bool
        Mirror the whole drawing about the vertical line through the sheet centre,
        for right-reading exposure chrome/emulsion down.  Files record it so readers
        undo it.
    dpi : float
        Raster resolution, dots per inch, in [10, 100000] (PNG only; pixel size
        25.4/dpi mm).
    png_mode : PngMode
        8-bit anti-aliased grey or exact 1-bit.
    margin_mm : float
        Margin around the sheet holding marks, labels and the director arrow, mm, in
        [1, 1000]: the director arrow is always drawn, so the margin is never empty.
    scale_bar, label, marks : bool
        Draw the scale bar, the parameter label, the alignment marks and corner
        squares.  The director arrow cannot be switched off.
    min_feature_um : float or None
        A mask shop's minimum width and space, um, in (0, 1000]: point contacts are split
        and acute corners filleted to it before the mask is drawn
        (:func:`maskgen.relief.relieve`, for the chosen tone); ``None``: drawn as built.

    Raises
    ------
    RenderError
        For a value outside its range, naming the value and the range.
    """

    tone: Tone = Tone.LIT_CLEAR
    mirror: bool = False
    dpi: float = 2400.0
    png_mode: PngMode = PngMode.GREY
    margin_mm: float = 5.0
    scale_bar: bool = True
    label: bool = True
    marks: bool = True
    min_feature_um: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "tone", _enum("tone", self.tone, Tone))
        set_(self, "png_mode", _enum("png_mode", self.png_mode, PngMode))
        set_(self, "dpi", _in_range("dpi", self.dpi, *DPI_RANGE))
        set_(self, "margin_mm", _in_range("margin_mm", self.margin_mm, *MARGIN_RANGE_MM, " mm"))
        for name in ("mirror", "scale_bar", "label", "marks"):
            _flag(name, getattr(self, name))
        if self.min_feature_um is not None:
            value = _in_range("min_feature_um", self.min_feature_um, *MIN_FEATURE_RANGE_UM, " um")
            if value == 0:
                raise RenderError(f"min_feature_um={self.min_feature_um!r} must be in "
                                  f"(0, {MIN_FEATURE_RANGE_UM[1]:g}] um")
            set_(self, "min_feature_um", value)

    @property
    def pixel_mm(self) -> float:
        """Raster pixel size, mm (25.4 / dpi)."""
        return 25.4 / self.dpi

    def as_dict(self) -> dict:
        """Plain values (enums as their text) for reports and file metadata."""
        return {"tone": self.tone.value, "mirror": self.mirror, "dpi": self.dpi,
                "png_mode": self.png_mode.value, "margin_mm": self.margin_mm,
                "scale_bar": self.scale_bar, "label": self.label, "marks": self.marks,
                "min_feature_um": self.min_feature_um}


@dataclass(frozen=True)
class RasterGrid:
    """The one raster specification: square pixels over a page, row 0 at the top.

    Pixel ``(row, col)`` covers page x in ``[col, col + 1) * pixel_mm`` and page y
    (down from the top edge) in ``[row, row + 1) * pixel_mm``.

    Parameters
    ----------
    width_px, height_px : int
        Image size, pixels; together at most :data:`MAX_PIXELS`.
    pixel_mm : float
        Pixel pitch, mm.
    """

    width_px: int
    height_px: int
    pixel_mm: float

    def __post_init__(self) -> None:
        count = self.width_px * self.height_px
        if count > MAX_PIXELS:
            dpi = 25.4 / self.pixel_mm
            fit = dpi * math.sqrt(MAX_PIXELS / count)
            raise RenderError(
                f"a {self.width_px} x {self.height_px} px image ({count / 1e6:.0f} Mpx) at "
                f"{dpi:g} dpi exceeds the {MAX_PIXELS / 1e6:.0f} Mpx limit; use --dpi "
                f"{math.floor(fit):d} or lower"
            )
        if self.width_px < 1 or self.height_px < 1:
            raise RenderError(f"raster size {self.width_px} x {self.height_px} px must be >= 1 x 1")

    @classmethod
    def for_page(cls, width_mm: float, height_mm: float, dpi: float) -> "RasterGrid":
        """Smallest grid of ``25.4/dpi`` mm pixels covering a ``width_mm x height_mm`` page.

        Raises
        ------
        RenderError
            Over :data:`MAX_PIXELS`, naming the largest whole dpi that fits (or saying
            that not even the lowest allowed dpi does).
        """
        width_px, height_px = _page_pixels(width_mm, height_mm, dpi)
        count = width_px * height_px
        if count > MAX_PIXELS:
            best = largest_dpi(lambda d: math.prod(_page_pixels(width_mm, height_mm, d)),
                               MAX_PIXELS, 25.4 * math.sqrt(MAX_PIXELS / (width_mm * height_mm)))
            raise RenderError(f"a {width_px} x {height_px} px image ({count / 1e6:.0f} Mpx) at "
                              f"{dpi:g} dpi exceeds the {MAX_PIXELS / 1e6:.0f} Mpx limit; "
                              + dpi_advice(best, f"a {width_mm:g} x {height_mm:g} mm page"))
        return cls(width_px, height_px, 25.4 / dpi)


def _page_pixels(width_mm: float, height_mm: float, dpi: float) -> tuple[int, int]:
    pixel = 25.4 / dpi
    return (max(1, math.ceil(width_mm / pixel - 1e-9)), max(1, math.ceil(height_mm / pixel - 1e-9)))


def largest_dpi(pixels, limit: int, guess: float) -> int:
    """The largest whole dpi ``d`` with ``pixels(d) <= limit`` (``pixels`` non-decreasing in
    ``d``), searched from ``guess``, the bound that ignores rounding up to whole pixels;
    0 if not even 1 dpi fits."""
    d = max(int(math.floor(guess)) + 1, 1)
    while d > 0 and pixels(d) > limit:
        d -= 1
    return d


def dpi_advice(best: int, what: str, shrink: str = "a smaller sheet or margin",
               lowest: float = DPI_RANGE[0]) -> str:
    """``"use --dpi N or lower"``, or, when ``N`` is below the ``lowest`` allowed dpi,
    what to shrink instead."""
    if best >= lowest:
        return f"use --dpi {best} or lower"
    return f"even the lowest {lowest:g} dpi exceeds it for {what}; use {shrink}"


#: Rendering options as templates ([output]) and the CLI name them; ``margin`` is
#: RenderOptions' ``margin_mm``.
RENDER_PARAMS: dict[str, Param] = table((
    Param("tone", str, Tone.LIT_CLEAR.value, choices=tuple(t.value for t in Tone),
          help="lit-clear: lit regions transmit, the rest of the sheet is opaque; "
               "lit-opaque: lit regions drawn opaque (for a negative process)."),
    Param("mirror", bool, False, flag="--mirror/--no-mirror",
          help="Mirror left-right for right-reading chrome/emulsion-down exposure."),
    Param("dpi", float, 2400.0, low=DPI_RANGE[0], high=DPI_RANGE[1],
          help="PNG resolution, dots per inch (25.4/dpi mm per pixel)."),
    Param("png_mode", str, PngMode.GREY.value, choices=tuple(m.value for m in PngMode),
          help="grey: 8-bit, edges anti-aliased by area coverage; 1bit: exact bilevel for "
               "film plotters."),
    Param("margin", float, 5.0, unit="mm", low=MARGIN_RANGE_MM[0], high=MARGIN_RANGE_MM[1],
          keyword="margin_mm", help="Border around the sheet for marks and labels, mm."),
    Param("marks", bool, True, flag="--marks/--no-marks",
          help="Alignment crosses and corner squares outside the sheet."),
    Param("label", bool, True, flag="--label/--no-label", help="Parameter label outside the sheet."),
    Param("scale_bar", bool, True, flag="--scale-bar/--no-scale-bar",
          help="Scale bar outside the sheet."),
    Param("min_feature", float, None, unit="um", low=MIN_FEATURE_RANGE_UM[0], low_open=True,
          high=MIN_FEATURE_RANGE_UM[1], keyword="min_feature_um",
          help="Mask shop's minimum width/space, um: split point contacts and fillet acute "
               "corners to it (each tip's Omega before/after goes in the report)."),
))


def render_options(values: Mapping[str, Any] | None = None, **kwargs: Any) -> RenderOptions:
    """RenderOptions from template/CLI names (:data:`RENDER_PARAMS`; ``None`` = default).

    >>> render_options(dpi=300, margin=2).margin_mm
    2.0
    """
    given = canonical(RENDER_PARAMS, {**(values or {}), **kwargs}, owner="rendering options")
    v = {p.name: p.default for p in RENDER_PARAMS.values()}
    v.update({k: RENDER_PARAMS[k].check(x, error=RenderError) for k, x in given.items()})
    return RenderOptions(**{RENDER_PARAMS[k].builder_keyword: x for k, x in v.items()})
