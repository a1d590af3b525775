"""Small inline-SVG line plots for the HTML report: axes, readable ticks, a legend.

No matplotlib: the report must be text that a browser draws, and a figure must stay
a few kilobytes.  Tick labels are chosen by the "nice numbers" rule (steps of 1, 2 or
5 times a power of ten, about five per axis) and are never closer than their width.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from html import escape
from typing import Sequence

import numpy as np

from maskgen.errors import RenderError

#: Colour-blind-safe series colours (Okabe and Ito).
COLOURS = ("#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000")
_MAX_POINTS = 600  # points kept per series (a plot is a few kB whatever the input)


@dataclass(frozen=True)
class Series:
    """One curve: ``x, y (N,) float64``; ``style`` is ``"line"``, ``"dash"`` or ``"dots"``."""

    label: str
    x: np.ndarray
    y: np.ndarray
    style: str = "line"

    def __post_init__(self) -> None:
        x = np.asarray(self.x, float).ravel()
        y = np.asarray(self.y, float).ravel()
        if x.shape != y.shape:
            raise RenderError(f"series {self.label!r}: x has {x.size} points, y {y.size}")
        if self.style not in ("line", "dash", "dots"):
            raise RenderError(f"series style={self.style!r} must be 'line', 'dash' or 'dots'")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)


@dataclass(frozen=True)
class Plot:
    """A figure: title, axis labels (with units), series; ``log_y`` for residual decay,
    ``equal_aspect`` for shapes (profiles) so that a millimetre is as long on both axes."""

    title: str
    xlabel: str
    ylabel: str
    series: Sequence[Series] = field(default_factory=tuple)
    log_y: bool = False
    equal_aspect: bool = False


def nice_ticks(lo: float, hi: float, count: int = 5) -> np.ndarray:
    """About ``count`` round tick values covering ``[lo, hi]`` (steps 1, 2, 5 x 10^k).

    >>> nice_ticks(0.0, 10.0).tolist()
    [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    """
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return np.array([0.0])
    if hi <= lo:
        hi = lo + (abs(lo) or 1.0)
    raw = (hi - lo) / max(count, 1)
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1, 2, 5, 10) if m * power >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks = np.arange(first, hi + 0.5 * step, step)
    ticks = ticks[ticks <= hi + 1e-9 * step]
    return np.round(ticks / step) * step


def _label(value: float, step: float) -> str:
    if value == 0:
        return "0"
    if abs(value) >= 1e5 or abs(value) < 1e-3:
        return f"{value:.1e}".replace("e-0", "e-").replace("e+0", "e")
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    return f"{value:.{decimals}f}"


def _thin(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if x.size <= _MAX_POINTS:
        return x, y
    keep = np.unique(np.linspace(0, x.size - 1, _MAX_POINTS).round().astype(int))
    return x[keep], y[keep]


def plot_svg(plot: Plot, *, uid: str = "plot", width: int = 440, height: int = 280) -> str:
    """The plot as an ``<svg>`` element (pixels; text in the page's font); ``uid`` makes
    its clip path's id unique in the page."""
    left, right, top, bottom = 62, 12, 28, 44
    pw, ph = width - left - right, height - top - bottom
    finite = [(s, np.isfinite(s.x) & np.isfinite(s.y) & ((s.y > 0) if plot.log_y else True))
              for s in plot.series]
    xs = np.concatenate([s.x[m] for s, m in finite] or [np.zeros(0)])
    ys = np.concatenate([s.y[m] for s, m in finite] or [np.zeros(0)])
    if plot.log_y and ys.size:
        ys = np.log10(ys)
    x0, x1 = (float(xs.min()), float(xs.max())) if xs.size else (0.0, 1.0)
    y0, y1 = (float(ys.min()), float(ys.max())) if ys.size else (0.0, 1.0)
    if x1 <= x0:
        x0, x1 = x0 - (abs(x0) or 1) * 0.5, x1 + (abs(x1) or 1) * 0.5
    if y1 <= y0:
        y0, y1 = y0 - (abs(y0) or 1) * 0.5, y1 + (abs(y1) or 1) * 0.5
    pad = 0.04 * (y1 - y0)
    y0, y1 = y0 - pad, y1 + pad
    if any(s.style == "dots" for s in plot.series):  # keep markers off the frame
        pad = 0.04 * (x1 - x0)
        x0, x1 = x0 - pad, x1 + pad
    if plot.equal_aspect:  # widen the short range so both axes have the same mm per pixel
        scale = max((x1 - x0) / pw, (y1 - y0) / ph)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        x0, x1 = cx - scale * pw / 2, cx + scale * pw / 2
        y0, y1 = cy - scale * ph / 2, cy + scale * ph / 2

    def px(v):
        return left + (np.asarray(v) - x0) / (x1 - x0) * pw

    def py(v):
        v = np.log10(v) if plot.log_y else np.asarray(v)
        return top + ph - (v - y0) / (y1 - y0) * ph

    out = [f'<svg class="plot" xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'viewBox="0 0 {width} {height}" role="img" aria-label="{escape(plot.title)}">',
           f'<text x="{left + pw / 2:.1f}" y="16" text-anchor="middle" class="pt">{escape(plot.title)}</text>',
           f'<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="#888"/>']
    xt = nice_ticks(x0, x1, max(2, pw // 70))
    step = float(xt[1] - xt[0]) if xt.size > 1 else 1.0
    for t in xt:
        X = float(px(t))
        out.append(f'<line x1="{X:.1f}" y1="{top}" x2="{X:.1f}" y2="{top + ph}" class="grid"/>')
        out.append(f'<text x="{X:.1f}" y="{top + ph + 14}" text-anchor="middle">{_label(t, step)}</text>')
    if plot.log_y:
        yt = np.arange(math.floor(y0), math.ceil(y1) + 1)
        yt = yt[(yt >= y0) & (yt <= y1)]
        if yt.size > 6:
            yt = yt[:: math.ceil(yt.size / 6)]
        ylabels = [(float(top + ph - (t - y0) / (y1 - y0) * ph), f"1e{int(t)}") for t in yt]
    else:
        yt = nice_ticks(y0, y1, max(2, ph // 45))
        ystep = float(yt[1] - yt[0]) if yt.size > 1 else 1.0
        ylabels = [(float(py(t)), _label(t, ystep)) for t in yt]
    for Y, text in ylabels:
        out.append(f'<line x1="{left}" y1="{Y:.1f}" x2="{left + pw}" y2="{Y:.1f}" class="grid"/>')
        out.append(f'<text x="{left - 5}" y="{Y + 4:.1f}" text-anchor="end">{text}</text>')
    out.append(f'<text x="{left + pw / 2:.1f}" y="{height - 8}" text-anchor="middle">{escape(plot.xlabel)}</text>')
    out.append(f'<text transform="translate(13 {top + ph / 2:.1f}) rotate(-90)" text-anchor="middle">'
               f'{escape(plot.ylabel)}</text>')
    out.append(f'<clipPath id="{uid}-clip"><rect x="{left}" y="{top}" width="{pw}" height="{ph}"/></clipPath>')
    out.append(f'<g clip-path="url(#{uid}-clip)">')
    for k, (s, mask) in enumerate(finite):
        colour = COLOURS[k % len(COLOURS)]
        x, y = _thin(s.x[mask], s.y[mask])
        if not x.size:
            continue
        X, Y = px(x), py(y)
        if s.style == "dots":
            out.extend(f'<circle cx="{a:.1f}" cy="{b:.1f}" r="2.6" fill="{colour}"/>' for a, b in zip(X, Y))
        else:
            dash = ' stroke-dasharray="6 4"' if s.style == "dash" else ""
            points = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(X, Y))
            out.append(f'<polyline points="{points}" fill="none" stroke="{colour}" stroke-width="1.8"{dash}/>')
    out.append("</g>")
    named = [(k, s) for k, s in enumerate(plot.series) if s.label]
    box = 34 + 6.4 * max((len(s.label) for _, s in named), default=0)  # legend width, px
    x_box = left + pw - 4 - box
    for row, (k, s) in enumerate(named if len(named) > 1 else []):
        colour = COLOURS[k % len(COLOURS)]
        y = top + 12 + 15 * row
        dash = ' stroke-dasharray="6 4"' if s.style == "dash" else ""
        mark = (f'<circle cx="{x_box + 14:.1f}" cy="{y - 4}" r="2.6" fill="{colour}"/>' if s.style == "dots" else
                f'<line x1="{x_box + 4:.1f}" y1="{y - 4}" x2="{x_box + 24:.1f}" y2="{y - 4}" '
                f'stroke="{colour}" stroke-width="1.8"{dash}/>')
        out.append(f'<rect x="{x_box:.1f}" y="{y - 12}" width="{box:.1f}" height="15" fill="#fff" opacity="0.85"/>')
        out.append(mark + f'<text x="{x_box + 30:.1f}" y="{y}">{escape(s.label)}</text>')
    out.append("</svg>")
    return "".join(out)
