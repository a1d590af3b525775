"""The design report: one self-contained HTML page (data in, bytes out).

The page needs no network at all: style, script, pictures (inline SVG, PNG as
``data:`` URIs) and the mesh (base64 float32/uint32 arrays) are all inside it, and a
Content-Security-Policy forbids the browser to fetch anything.  Sections, in order:
warnings, the mask at true scale (1 CSS mm per mm, with a scale bar), the predicted
shape as a rotatable 3D view coloured by Gauss curvature with its colour bar, the
measured-vs-predicted figures, plots, the parameters and the provenance.

>>> from maskgen.report.html import DesignReport, html_bytes
>>> page = html_bytes(DesignReport(title="demo", kind="pattern", warnings=("a warning",)))
>>> page[:15], b"a warning" in page
(b'<!DOCTYPE html>', True)
"""
from __future__ import annotations

import base64
import json
import math
import re
from dataclasses import dataclass, field
from html import escape
from typing import Any, Mapping, Sequence

import numpy as np

from maskgen.errors import RenderError
from maskgen.report._assets import CSS, JS
from maskgen.report.shape import ShapeView, gauss_limit
from maskgen.report.svgplot import Plot, plot_svg

#: Largest report written, bytes.
MAX_BYTES = 5_000_000
_CSP = ("default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'; "
        "connect-src 'none'; form-action 'none'; base-uri 'none'")
_PROLOGUE = re.compile(r"^\s*(<\?xml[^>]*\?>)?\s*(<!DOCTYPE[^>]*>)?\s*", re.S)
_METADATA = re.compile(r"<metadata\b.*?</metadata>", re.S)


@dataclass(frozen=True)
class Picture:
    """A mask or map to show at true size: an SVG document (mm user units) or PNG bytes,
    ``width_mm x height_mm`` on the sheet; ``true_scale=False`` for pictures that are not
    in sample-plane mm (projector frames)."""

    caption: str
    width_mm: float
    height_mm: float
    svg: str | None = None
    png: bytes | None = None
    true_scale: bool = True

    def __post_init__(self) -> None:
        if (self.svg is None) == (self.png is None):
            raise RenderError("a picture is an SVG or a PNG, exactly one of them")
        for name in ("width_mm", "height_mm"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise RenderError(f"{name}={value!r} must be a length in mm > 0")


@dataclass(frozen=True)
class Figure:
    """One measured-vs-predicted quantity (``None`` where there is no number)."""

    name: str
    measured: float | None
    predicted: float | None = None
    unit: str = ""

    @property
    def relative_error(self) -> float | None:
        if self.measured is None or self.predicted in (None, 0):
            return None
        return self.measured / self.predicted - 1.0


@dataclass(frozen=True)
class DesignReport:
    """Everything one report page shows.  ``kind`` is ``pattern``, ``disk``, ``relax`` or
    ``frames``; ``summary`` lines go under the title; ``parameters`` and ``provenance``
    are nested plain values (long lists are summarised, not printed)."""

    title: str
    kind: str
    summary: Sequence[str] = ()
    pictures: Sequence[Picture] = ()
    shape: ShapeView | None = None
    figures: Sequence[Figure] = ()
    plots: Sequence[Plot] = ()
    warnings: Sequence[str] = ()
    parameters: Mapping[str, Any] = field(default_factory=dict)
    provenance: Mapping[str, Any] = field(default_factory=dict)
    notes: Sequence[str] = ()


def _b64(array: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


def _number(value: float) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    value = float(value)
    if not math.isfinite(value):
        return str(value)
    if value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
        return f"{value:.4g}"
    return f"{value:.6g}"


def _value(value: Any) -> str:
    if isinstance(value, (bool, int, float, np.integer, np.floating)) or value is None:
        return f'<span class="mono">{escape(_number(value))}</span>'
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(value)
        if len(items) <= 8 and all(not isinstance(v, (list, tuple, dict, np.ndarray)) for v in items):
            return "[" + ", ".join(_value(v) for v in items) + "]"
        return f"<em>{len(items)} values (in the JSON report)</em>"
    return escape(str(value))


def _rows(data: Mapping[str, Any], prefix: str = "") -> list[str]:
    rows = []
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            rows += _rows(value, name + ".")
        elif isinstance(value, (list, tuple)) and 0 < len(value) <= 12 and \
                all(isinstance(v, Mapping) for v in value):
            for k, item in enumerate(value):
                rows += _rows(item, f"{name}[{k}].")
        else:
            rows.append(f"<tr><th>{escape(name)}</th><td>{_value(value)}</td></tr>")
    return rows


def _table(data: Mapping[str, Any]) -> str:
    return "<table>" + "".join(_rows(data)) + "</table>" if data else "<p>(none)</p>"


def _scale_bar(width_mm: float) -> str:
    """A bar of a round length (1, 2 or 5 x 10^k mm) about a quarter of the width."""
    target = width_mm / 4
    power = 10 ** math.floor(math.log10(target))
    length = max(m * power for m in (1, 2, 5) if m * power <= target)
    label = f"{length:g} mm"
    h = max(width_mm / 25, length / 6)
    return (f'<svg class="scalebar" data-width-mm="{width_mm:g}" data-height-mm="{1.8 * h:g}" '
            f'viewBox="0 0 {width_mm:g} {1.8 * h:g}" xmlns="http://www.w3.org/2000/svg" '
            f'style="width:{width_mm:g}mm;height:{1.8 * h:g}mm">'
            f'<rect x="0" y="{0.15 * h:g}" width="{length:g}" height="{0.35 * h:g}" fill="#000"/>'
            f'<text x="{length * 1.05:g}" y="{0.55 * h:g}" font-size="{0.6 * h:g}" '
            f'font-family="sans-serif">{label}</text></svg>')


def _picture(p: Picture) -> str:
    size = f'data-width-mm="{p.width_mm:g}" data-height-mm="{p.height_mm:g}"'
    style = f'style="width:{p.width_mm:g}mm;height:{p.height_mm:g}mm"'
    if p.svg is not None:
        body = _METADATA.sub("", _PROLOGUE.sub("", p.svg, count=1), count=1)
        body = re.sub(r"<svg\b", f"<svg {size} {style}", body, count=1)
    else:
        src = "data:image/png;base64," + base64.b64encode(p.png).decode("ascii")
        body = f'<img {size} {style} alt="{escape(p.caption)}" src="{src}">'
    bar = _scale_bar(p.width_mm) if p.png is not None and p.true_scale else ""
    return (f'<figure><div class="scaled">{body}</div>{bar}'
            f'<figcaption>{escape(p.caption)}</figcaption></figure>')


def _pictures(pictures: Sequence[Picture]) -> str:
    scaled = [p for p in pictures if p.true_scale]
    other = [p for p in pictures if not p.true_scale]
    out = []
    if scaled:
        zooms = "".join(f'<button type="button" data-zoom="{z}">{t}</button>' for z, t in
                        (("1", "true scale"), ("2", "× 2"), ("5", "× 5"), ("10", "× 10"), ("fit", "fit width")))
        out.append('<h2 id="mask">Mask at true scale</h2><div class="zoomgroup">'
                   f'<div class="zoombar">Zoom: {zooms} <span class="sub">true scale is one CSS '
                   'millimetre per mm on the sheet (exact on paper printed at 100 %)</span></div>'
                   f'<div class="pictures">{"".join(_picture(p) for p in scaled)}</div></div>')
    if other:
        out.append('<h2 id="frames">Frames</h2><div class="pictures">'
                   + "".join(_picture(p) for p in other) + "</div>")
    return "".join(out)


def _shape(shape: ShapeView) -> str:
    lim = gauss_limit(shape.gauss)
    payload = {"x": _b64(shape.x, "<f4"), "faces": _b64(shape.faces, "<u4"),
               "gauss": _b64(shape.gauss, "<f4"), "gaussLimit": lim,
               "gaussLabel": "Gauss curvature K (1/mm²)"}
    extent = shape.x.max(axis=0) - shape.x.min(axis=0)
    k_max = float(np.max(np.abs(shape.gauss))) if shape.gauss.size else 0.0
    text = json.dumps(payload).replace("</", "<\\/")
    return (
        '<h2 id="shape">Predicted shape</h2>'
        f'<p>{escape(shape.source)}: {len(shape.x)} vertices, {len(shape.faces)} triangles; extent '
        f'{extent[0]:.3g} × {extent[1]:.3g} × {extent[2]:.3g} mm; total Gauss curvature (sum of '
        f'interior angle defects) {shape.total_curvature_deg:.4g}°.</p>'
        '<div class="viewctl">Colour by: <label><input type="radio" name="colourby" value="gauss" checked> '
        'Gauss curvature</label><label><input type="radio" name="colourby" value="height"> height</label>'
        '<span class="sub">drag to rotate, wheel to zoom, double-click to reset</span></div>'
        '<div class="viewer"><canvas id="view3d" width="760" height="500" '
        'aria-label="3D view of the predicted shape"></canvas>'
        '<div class="colourbar"><canvas id="colourbar" width="22" height="300"></canvas>'
        '<div class="ticks" id="colourticks"></div></div></div>'
        f'<p class="sub"><span id="colourlabel">Gauss curvature K (1/mm²)</span>: per vertex, angle '
        f'defect over barycentric area; colours saturate at ±{lim:.3g} 1/mm² (largest |K| '
        f'{k_max:.3g} 1/mm²).</p>'
        f'<script type="application/json" id="shape-data">{text}</script>')


def _figures(figures: Sequence[Figure]) -> str:
    if not figures:
        return ""
    rows = []
    for f in figures:
        rel = f.relative_error
        rel_text = "–" if rel is None else f"{100 * rel:+.3g} %"
        rows.append(f"<tr><th>{escape(f.name)}</th><td class=num>{escape(_number(f.measured))}</td>"
                    f"<td class=num>{escape(_number(f.predicted))}</td><td>{escape(f.unit)}</td>"
                    f"<td class=num>{rel_text}</td></tr>")
    return ('<h2 id="figures">Measured against theory</h2><table><tr><th>quantity</th><th>measured'
            '</th><th>predicted</th><th>unit</th><th>error</th></tr>' + "".join(rows) + "</table>")


def html_bytes(report: DesignReport) -> bytes:
    """The report page, UTF-8.

    Raises
    ------
    RenderError
        If the page would exceed :data:`MAX_BYTES` (5 MB).
    """
    warn = ("<div class=warnings><h2 id=warnings>Warnings</h2><ul>"
            + "".join(f"<li>{escape(w)}</li>" for w in report.warnings) + "</ul></div>"
            if report.warnings else '<p class="ok">No warnings.</p>')
    summary = ("<ul class=summary>" + "".join(f"<li>{escape(s)}</li>" for s in report.summary) + "</ul>"
               if report.summary else "")
    plots = ('<h2 id="plots">Plots</h2><div class="plots">'
             + "".join(plot_svg(p, uid=f"p{k}") for k, p in enumerate(report.plots)) + "</div>"
             if report.plots else "")
    notes = "".join(f"<p class=sub>{escape(n)}</p>" for n in report.notes)
    prov_json = json.dumps(report.provenance, default=str, allow_nan=True).replace("</", "<\\/")
    parts = [
        "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8>",
        f'<meta http-equiv="Content-Security-Policy" content="{_CSP}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(report.title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{escape(report.title)}</h1>",
        f'<p class="sub">maskgen design report ({escape(report.kind)})</p>',
        summary, warn, _pictures(report.pictures),
        _shape(report.shape) if report.shape is not None else "",
        _figures(report.figures), plots, notes,
        '<h2 id="parameters">Parameters</h2>', _table(report.parameters),
        '<h2 id="provenance">Provenance</h2>', _table(report.provenance),
        f'<script type="application/json" id="provenance-data">{prov_json}</script>',
        f"<script>{JS}</script></body></html>\n",
    ]
    blob = "".join(parts).encode("utf-8")
    if len(blob) > MAX_BYTES:
        raise RenderError(f"the HTML report would be {len(blob) / 1e6:.1f} MB, over the "
                          f"{MAX_BYTES / 1e6:.0f} MB limit; use a coarser --dpi for the map")
    return blob
