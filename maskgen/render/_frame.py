"""The page around a sheet, the one page transform (mirror and y flip), file metadata.

Layout coordinates are mm, y up.  Page coordinates (SVG user units, PNG pixels times
the pixel size) are mm from the page's top-left corner, y down::

    layout (y up)                     page (y down)
    ^ y                               (0, 0) +----------> X
    |   +-------+                            |  +-------+
    |   | sheet |        to_page            |  | sheet |
    |   +-------+       -------->           |  +-------+
    +------------> x                         v Y

Mirroring reflects x about the vertical line through the sheet centre before the
flip.  :class:`PageTransform` is the only place either happens, in both directions.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from enum import Enum
from typing import Any, Mapping

import numpy as np

from maskgen.errors import FileFormatError
from maskgen.render.options import RenderOptions

#: Key under which maskgen stores its metadata in every file format.
METADATA_KEY = "maskgen"
FRAME_NOTE = ("layout coordinates are mm with y up; SVG/PNG page coordinates are mm "
              "(pixels x pixel size) from the page top-left with y down: "
              "X = x' - page_origin_mm[0], Y = page_top_mm - y, where x' = "
              "2 mirror_axis_x_mm - x when mirrored, else x")


@dataclass(frozen=True)
class PageTransform:
    """Layout mm (y up) <-> page mm (y down from the top-left corner).

    Parameters
    ----------
    x0_mm : float
        Layout x of the page's left edge, mm.
    top_mm : float
        Layout y of the page's top edge, mm.
    mirror_axis_x_mm : float or None
        Layout x of the mirror line, mm; ``None`` for no mirroring.
    """

    x0_mm: float
    top_mm: float
    mirror_axis_x_mm: float | None = None

    def to_page(self, xy: np.ndarray) -> np.ndarray:
        """``(N, 2)`` layout mm -> ``(N, 2) float64`` page mm."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        x = xy[:, 0] if self.mirror_axis_x_mm is None else 2 * self.mirror_axis_x_mm - xy[:, 0]
        return np.column_stack([x - self.x0_mm, self.top_mm - xy[:, 1]])

    def from_page(self, xy: np.ndarray) -> np.ndarray:
        """``(N, 2)`` page mm -> ``(N, 2) float64`` layout mm (inverse of :meth:`to_page`)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        x = xy[:, 0] + self.x0_mm
        if self.mirror_axis_x_mm is not None:
            x = 2 * self.mirror_axis_x_mm - x
        return np.column_stack([x, self.top_mm - xy[:, 1]])


@dataclass(frozen=True)
class Page:
    """The drawing: the sheet's bounding box grown by the margin on every side, mm."""

    x0: float
    y0: float
    x1: float
    y1: float
    sheet_bounds: tuple[float, float, float, float]
    margin_mm: float

    @classmethod
    def around(cls, sheet_bounds: tuple[float, float, float, float], margin_mm: float) -> "Page":
        sx0, sy0, sx1, sy1 = map(float, sheet_bounds)
        m = float(margin_mm)
        return cls(sx0 - m, sy0 - m, sx1 + m, sy1 + m, (sx0, sy0, sx1, sy1), m)

    @property
    def width_mm(self) -> float:
        return self.x1 - self.x0

    @property
    def height_mm(self) -> float:
        return self.y1 - self.y0

    @property
    def mirror_axis_x_mm(self) -> float:
        """The sheet centre's x, mm: mirroring about it maps the page onto itself."""
        return 0.5 * (self.sheet_bounds[0] + self.sheet_bounds[2])

    def transform(self, mirror: bool) -> PageTransform:
        return PageTransform(self.x0, self.y1, self.mirror_axis_x_mm if mirror else None)


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars/arrays, tuples and enums made plain JSON.

    Non-finite floats become the strings ``"inf"``, ``"-inf"``, ``"nan"`` (strict JSON
    has no infinity).
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, Enum):
        return jsonable(value.value)
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def file_metadata(provenance: Mapping[str, Any], options: RenderOptions, page: Page) -> dict:
    """What every output file records: provenance plus tone, mirror and the frame."""
    meta = jsonable(dict(provenance))
    meta.update({
        "units": "mm",
        "tone": options.tone.value,
        "tone_statement": options.tone.statement,
        "mirror": options.mirror,
        "mirror_axis_x_mm": page.mirror_axis_x_mm,
        "mirror_statement": mirror_statement(options.mirror),
        "page_origin_mm": [page.x0, page.y0],
        "page_top_mm": page.y1,
        "page_size_mm": [page.width_mm, page.height_mm],
        "frame": FRAME_NOTE,
        "render_options": options.as_dict(),
    })
    return meta


def mirror_statement(mirror: bool) -> str:
    return ("mirrored: right-reading chrome/emulsion down" if mirror
            else "not mirrored: right-reading chrome/emulsion up")


def dumps(meta: Mapping[str, Any]) -> str:
    """Compact one-line strict JSON (ASCII only, so it survives DXF R12 and GDSII)."""
    return json.dumps(jsonable(meta), separators=(",", ":"), allow_nan=False, ensure_ascii=True)


def loads(text: str, source: str) -> dict:
    """Parse stored metadata JSON, raising :class:`FileFormatError` naming ``source``."""
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FileFormatError(f"{source}: maskgen metadata is not valid JSON ({exc.msg} at "
                              f"char {exc.pos})") from None
    if not isinstance(meta, dict):
        raise FileFormatError(f"{source}: maskgen metadata must be a JSON object")
    return meta


def unmirror_axis(meta: Mapping[str, Any], source: str) -> float | None:
    """The mirror axis recorded in ``meta`` (mm), or ``None`` if the file is not mirrored."""
    if not meta.get("mirror"):
        return None
    axis = meta.get("mirror_axis_x_mm")
    if not isinstance(axis, (int, float)) or isinstance(axis, bool) or not math.isfinite(axis):
        raise FileFormatError(f"{source}: mirrored file without a finite mirror_axis_x_mm "
                              f"(got {axis!r})")
    return float(axis)
