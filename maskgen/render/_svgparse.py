"""Read shapes out of any SVG: units, viewBox, transforms, path data, curve flattening.

The result is in *page* millimetres (x right, y down from the top-left corner of the
viewport); :class:`maskgen.render._frame.PageTransform` turns that into layout mm.
Parsing uses :mod:`xml.etree.ElementTree` only.  Supported: ``path`` (all commands,
curves and arcs flattened), ``polyline``, ``polygon``, ``line``, ``rect`` (square
corners), ``circle``, ``ellipse``; ``transform`` on any element (matrix, translate,
scale, rotate, skewX, skewY); root ``width``/``height`` in mm, cm, in, pt, pc, Q or
px (96/in) with ``viewBox`` and ``preserveAspectRatio``.  ``defs``, ``clipPath``,
``mask``, ``symbol``, ``marker``, ``pattern`` and ``display="none"`` subtrees are
skipped; ``use``, text and CSS stylesheets are ignored.
"""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from maskgen.errors import FileFormatError

PX_MM = 25.4 / 96.0
UNIT_MM = {"": PX_MM, "px": PX_MM, "mm": 1.0, "cm": 10.0, "in": 25.4, "pt": 25.4 / 72,
           "pc": 25.4 / 6, "q": 0.25}
SKIP = {"defs", "clipPath", "mask", "symbol", "marker", "pattern", "metadata", "title",
        "desc", "style", "script", "text"}
#: Elements that draw something this parser does not turn into shapes.
UNREAD = {"use", "text", "image", "foreignObject"}
ARITY = {"m": 2, "l": 2, "h": 1, "v": 1, "c": 6, "s": 4, "q": 4, "t": 2, "a": 7, "z": 0}
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_LENGTH = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Z%]*)\s*$")
_TRANSFORM = re.compile(r"(matrix|translate|scale|rotate|skewX|skewY)\s*\(([^)]*)\)")
INKSCAPE_LABEL = "{http://www.inkscape.org/namespaces/inkscape}label"


@dataclass(frozen=True)
class Shape:
    """One subpath: ``points (K, 2) float64`` page mm; ``closed`` if it was closed
    (then the first point is repeated last); ``layers``: lower-case ids and Inkscape
    labels of the groups containing it."""

    points: np.ndarray
    closed: bool
    layers: frozenset[str]
    #: ``paint``: what the element draws once its (inherited) ``fill`` and ``stroke`` are
    #: resolved: "fill" (the default: SVG fills black), "stroke" (fill none, a stroke:
    #: an outline drawn stroke-width wide) or "nothing" (neither).
    paint: str = "fill"


@dataclass(frozen=True)
class SvgDocument:
    """Shapes read, the page height, the root, and what draws but was not read:
    ``unread`` holds ``(description, layers)`` for ``use``, ``text``, ``image`` and
    ``foreignObject`` elements and for clipped or masked elements."""

    shapes: tuple[Shape, ...]
    height_mm: float | None
    root: ET.Element
    unread: tuple[tuple[str, frozenset[str]], ...] = ()


def local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def user_length(text: str | None, default: float = 0.0) -> float:
    """An attribute length in user units (CSS units converted at 96 px/in)."""
    if text is None or not text.strip():
        return default
    match = _LENGTH.match(text)
    if not match or match.group(2).lower() not in UNIT_MM:
        raise FileFormatError(f"SVG length {text!r} is not a number with a unit of "
                              f"{', '.join(u for u in UNIT_MM if u)}")
    return float(match.group(1)) * UNIT_MM[match.group(2).lower()] / PX_MM


def _root_length_mm(text: str | None) -> float | None:
    if text is None or not text.strip() or text.strip().endswith("%"):
        return None
    return user_length(text) * PX_MM


def parse_transform(text: str | None) -> np.ndarray:
    """``transform`` attribute -> 3 x 3 affine matrix acting on column vectors."""
    m = np.eye(3)
    if not text:
        return m
    for name, args in _TRANSFORM.findall(text):
        v = [float(a) for a in _NUMBER.findall(args)]
        t = np.eye(3)
        if name == "matrix" and len(v) == 6:
            t[:2] = [[v[0], v[2], v[4]], [v[1], v[3], v[5]]]
        elif name == "translate" and v:
            t[:2, 2] = [v[0], v[1] if len(v) > 1 else 0.0]
        elif name == "scale" and v:
            t[0, 0], t[1, 1] = v[0], v[1] if len(v) > 1 else v[0]
        elif name == "rotate" and v:
            a = math.radians(v[0])
            cx, cy = (v[1], v[2]) if len(v) == 3 else (0.0, 0.0)
            c, s = math.cos(a), math.sin(a)
            t[:2] = [[c, -s, cx - c * cx + s * cy], [s, c, cy - s * cx - c * cy]]
        elif name in ("skewX", "skewY") and v:
            t[0 if name == "skewX" else 1, 1 if name == "skewX" else 0] = math.tan(math.radians(v[0]))
        else:
            raise FileFormatError(f"SVG transform {name}({args}) has the wrong number of values")
        m = m @ t
    return m


def _viewport(root: ET.Element) -> tuple[np.ndarray, float | None]:
    """Root matrix user units -> page mm, and the page height in mm if known."""
    width, height = _root_length_mm(root.get("width")), _root_length_mm(root.get("height"))
    box = [float(v) for v in _NUMBER.findall(root.get("viewBox", ""))]
    m = np.eye(3)
    if len(box) != 4 or box[2] <= 0 or box[3] <= 0:
        m[0, 0] = m[1, 1] = PX_MM
        return m, height
    vx, vy, vw, vh = box
    width = vw * PX_MM if width is None else width
    height = vh * PX_MM if height is None else height
    sx, sy = width / vw, height / vh
    aspect = root.get("preserveAspectRatio", "xMidYMid meet").split()
    if aspect and aspect[0] != "none":
        s = max(sx, sy) if "slice" in aspect else min(sx, sy)
        align = aspect[0]
        fx = 0.0 if "xMin" in align else (1.0 if "xMax" in align else 0.5)
        fy = 0.0 if "YMin" in align else (1.0 if "YMax" in align else 0.5)
        m[:2] = [[s, 0, -vx * s + fx * (width - vw * s)], [0, s, -vy * s + fy * (height - vh * s)]]
    else:
        m[:2] = [[sx, 0, -vx * sx], [0, sy, -vy * sy]]
    return m, height


def _tokens(d: str):
    """Yield ``(command, [args])`` from path data, arc flags read one digit each."""
    pos, n, cmd = 0, len(d), None
    sep = re.compile(r"[\s,]*")
    while True:
        pos = sep.match(d, pos).end()
        if pos >= n:
            return
        if d[pos].lower() in ARITY:
            cmd = d[pos]
            pos += 1
            if cmd.lower() == "z":
                yield cmd, []
                continue
        elif cmd is None or cmd.lower() == "z":
            raise FileFormatError(f"SVG path data {d[:40]!r}: expected a command at {pos}")
        args = []
        for k in range(ARITY[cmd.lower()]):
            pos = sep.match(d, pos).end()
            if cmd.lower() == "a" and k in (3, 4):
                if pos < n and d[pos] in "01":
                    args.append(float(d[pos]))
                    pos += 1
                    continue
                raise FileFormatError(f"SVG path data: arc flag must be 0 or 1 at {pos}")
            match = _NUMBER.match(d, pos)
            if not match:
                raise FileFormatError(f"SVG path data {d[:40]!r}: expected a number at {pos}")
            args.append(float(match.group()))
            pos = match.end()
        yield cmd, args
        if cmd == "M":
            cmd = "L"
        elif cmd == "m":
            cmd = "l"


def _bezier(ctrl: np.ndarray, tol: float) -> np.ndarray:
    """Points (excluding the start) of a quadratic/cubic Bezier, chord error <= tol."""
    second = ctrl[:-2] - 2 * ctrl[1:-1] + ctrl[2:]
    bound = np.hypot(second[:, 0], second[:, 1]).max() * (0.75 if len(ctrl) == 4 else 0.25)
    n = int(min(max(math.ceil(math.sqrt(bound / tol)), 1), 100_000))
    t = np.linspace(0, 1, n + 1)[1:, None]
    s = 1 - t
    if len(ctrl) == 3:
        return s * s * ctrl[0] + 2 * s * t * ctrl[1] + t * t * ctrl[2]
    return s ** 3 * ctrl[0] + 3 * s * s * t * ctrl[1] + 3 * s * t * t * ctrl[2] + t ** 3 * ctrl[3]


def _arc(p0, rx, ry, phi_deg, large, sweep, p1, tol: float) -> np.ndarray:
    """Points (excluding the start) of an SVG elliptical arc (SVG 1.1 appendix F.6.5)."""
    rx, ry = abs(rx), abs(ry)
    if rx == 0 or ry == 0 or np.allclose(p0, p1, rtol=0, atol=0):
        return p1[None, :]
    phi = math.radians(phi_deg)
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = (p0 - p1) / 2
    x1, y1 = float(c * dx + s * dy), float(-s * dx + c * dy)
    aspect = ry / rx
    if not math.isfinite(aspect) or aspect == 0:  # radii too unequal for floats: a line
        return p1[None, :]
    # radii too small for the chord are scaled up to fit (F.6.6), written so a radius of
    # 1e-300 does not overflow (x1 / rx)**2
    fit_rx = math.hypot(x1, y1 / aspect)
    if fit_rx > rx:
        rx, ry = fit_rx, fit_rx * aspect
    num = max(rx * rx * ry * ry - rx * rx * y1 * y1 - ry * ry * x1 * x1, 0.0)
    den = rx * rx * y1 * y1 + ry * ry * x1 * x1
    if not (den > 0 and math.isfinite(num / den)):  # radii that underflow: a straight line
        return p1[None, :]
    k = math.sqrt(num / den)
    if large == sweep:
        k = -k
    cxp, cyp = k * rx * y1 / ry, -k * ry * x1 / rx
    centre = np.array([c * cxp - s * cyp, s * cxp + c * cyp]) + (p0 + p1) / 2
    t0 = math.atan2((y1 - cyp) / ry, (x1 - cxp) / rx)
    t1 = math.atan2((-y1 - cyp) / ry, (-x1 - cxp) / rx)
    dt = t1 - t0
    if sweep and dt < 0:
        dt += 2 * math.pi
    elif not sweep and dt > 0:
        dt -= 2 * math.pi
    r = max(rx, ry)
    step = 2 * math.acos(1 - tol / r) if tol < r else math.pi / 2
    n = int(min(max(math.ceil(abs(dt) / step), 1), 100_000))
    t = t0 + dt * np.linspace(0, 1, n + 1)[1:]
    ex, ey = rx * np.cos(t), ry * np.sin(t)
    pts = np.column_stack([c * ex - s * ey, s * ex + c * ey]) + centre
    pts[-1] = p1
    return pts


def path_subpaths(d: str, tol: float) -> list[tuple[np.ndarray, bool]]:
    """Flatten path data to ``[(points (K, 2) user units, closed)]``; tol in user units."""
    out: list[tuple[np.ndarray, bool]] = []
    pts: list[np.ndarray] = []
    cur = start = np.zeros(2)
    last_ctrl, last_cmd = None, ""

    def flush(closed: bool) -> None:
        nonlocal pts
        if len(pts) > 1 or (pts and closed):
            arr = np.vstack(pts)
            if closed and not np.array_equal(arr[0], arr[-1]):
                arr = np.vstack([arr, arr[:1]])
            if len(arr) > 1:
                out.append((arr, closed))
        pts = []

    for cmd, a in _tokens(d):
        rel = cmd.islower()
        op = cmd.lower()
        base = cur if rel else np.zeros(2)
        if op == "m":
            flush(False)
            cur = start = base + a[:2]
            pts = [cur[None, :]]
        elif op == "z":
            flush(True)
            cur = start
        else:
            if not pts:
                pts = [cur[None, :]]
            if op == "l":
                new = [base + a[:2]]
            elif op == "h":
                new = [np.array([a[0] + (cur[0] if rel else 0.0), cur[1]])]
            elif op == "v":
                new = [np.array([cur[0], a[0] + (cur[1] if rel else 0.0)])]
            elif op in "cs":
                c2, end = base + a[-4:-2], base + a[-2:]
                if op == "c":
                    c1 = base + a[:2]
                else:
                    c1 = 2 * cur - last_ctrl if last_cmd in "cs" and last_ctrl is not None else cur
                new = [_bezier(np.array([cur, c1, c2, end]), tol)]
                last_ctrl = c2
            elif op in "qt":
                end = base + a[-2:]
                if op == "q":
                    c1 = base + a[:2]
                else:
                    c1 = 2 * cur - last_ctrl if last_cmd in "qt" and last_ctrl is not None else cur
                new = [_bezier(np.array([cur, c1, end]), tol)]
                last_ctrl = c1
            else:  # arc
                new = [_arc(cur, a[0], a[1], a[2], bool(a[3]), bool(a[4]), base + a[5:7], tol)]
            block = np.vstack(new)
            pts.append(block)
            cur = block[-1].copy()
        last_cmd = op if op in "csqt" else ""
    flush(False)
    return out


def _element_subpaths(el: ET.Element, tag: str, tol: float) -> list[tuple[np.ndarray, bool]]:
    g = el.get
    if tag == "path":
        return path_subpaths(g("d", ""), tol)
    if tag in ("polyline", "polygon"):
        v = np.array([float(x) for x in _NUMBER.findall(g("points", ""))])
        if len(v) < 4:
            return []
        p = v[: len(v) // 2 * 2].reshape(-1, 2)
        closed = tag == "polygon"
        return [(np.vstack([p, p[:1]]) if closed else p, closed)]
    if tag == "line":
        p = np.array([[user_length(g("x1")), user_length(g("y1"))],
                      [user_length(g("x2")), user_length(g("y2"))]])
        return [(p, False)]
    if tag == "rect":
        x, y, w, h = (user_length(g(k)) for k in ("x", "y", "width", "height"))
        if w <= 0 or h <= 0:
            return []
        return [(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h], [x, y]]), True)]
    if tag in ("circle", "ellipse"):
        cx, cy = user_length(g("cx")), user_length(g("cy"))
        rx = user_length(g("r")) if tag == "circle" else user_length(g("rx"))
        ry = rx if tag == "circle" else user_length(g("ry"))
        if rx <= 0 or ry <= 0:
            return []
        r = max(rx, ry)
        n = max(8, math.ceil(2 * math.pi / (2 * math.acos(1 - tol / r)))) if tol < r else 8
        t = np.linspace(0, 2 * math.pi, n + 1)
        p = np.column_stack([cx + rx * np.cos(t), cy + ry * np.sin(t)])
        p[-1] = p[0]
        return [(p, True)]
    return []


def _style(el: ET.Element) -> dict[str, str]:
    """Presentation attributes overridden by the ``style`` attribute (CSS is ignored)."""
    out = {k: el.get(k).strip() for k in ("fill", "stroke", "fill-opacity", "stroke-width",
                                          "stroke-opacity") if el.get(k) is not None}
    for item in el.get("style", "").split(";"):
        key, sep, value = item.partition(":")
        if sep and key.strip() in ("fill", "stroke", "fill-opacity", "stroke-width", "stroke-opacity"):
            out[key.strip()] = value.replace("!important", "").strip()
    return out


def _paints(value: str | None, opacity: str | None) -> bool:
    if value is None or value.lower() in ("none", "transparent"):
        return False
    try:
        return float((opacity or "1").rstrip("%")) > 0
    except ValueError:
        return True


def _paint(style: dict[str, str]) -> str:
    """"fill", "stroke" or "nothing" for a resolved (inherited) style."""
    if _paints(style.get("fill", "black"), style.get("fill-opacity")):
        return "fill"
    width = style.get("stroke-width", "1")
    try:
        wide = user_length(width, 1.0) > 0
    except (ValueError, FileFormatError):
        wide = True
    return "stroke" if wide and _paints(style.get("stroke"), style.get("stroke-opacity")) else "nothing"


def _hidden(el: ET.Element) -> bool:
    style = el.get("style", "").replace(" ", "")
    return el.get("display") == "none" or "display:none" in style


def parse_svg(data: bytes, tolerance_mm: float = 1e-3, source: str = "SVG") -> SvgDocument:
    """Every shape of an SVG document, flattened to page mm within ``tolerance_mm``."""
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise FileFormatError(f"{source}: not well-formed XML ({exc})") from None
    if local(root.tag) != "svg":
        raise FileFormatError(f"{source}: root element is <{local(root.tag)}>, not <svg>")
    top, height = _viewport(root)
    shapes: list[Shape] = []
    unread: list[tuple[str, frozenset[str]]] = []

    def walk(el: ET.Element, ctm: np.ndarray, layers: frozenset[str], inherited: dict) -> list:
        """Read ``el``; return its children to walk (a stack, not recursion: 3000 nested
        groups exceeded Python's recursion limit)."""
        tag = local(el.tag)
        painted = {**inherited, **_style(el)}
        if _hidden(el):
            return []
        if tag == "g":
            names = {v.strip().lower() for v in (el.get("id"), el.get(INKSCAPE_LABEL)) if v}
            layers = layers | names
        if tag in UNREAD:
            unread.append((f"<{tag}>", layers))
        if tag in SKIP or tag in UNREAD:
            return []
        style = el.get("style", "").replace(" ", "")
        if el.get("clip-path") or el.get("mask") or "clip-path:" in style or "mask:" in style:
            unread.append((f"a clipped or masked <{tag}>", layers))
        ctm = ctm @ parse_transform(el.get("transform"))
        scale = float(np.linalg.svd(ctm[:2, :2], compute_uv=False).max())
        if scale > 0:
            for pts, closed in _element_subpaths(el, tag, tolerance_mm / scale):
                with np.errstate(all="ignore"):  # 1e999 reads as inf; the reader refuses it
                    mm = pts @ ctm[:2, :2].T + ctm[:2, 2]
                shapes.append(Shape(mm, closed, layers, _paint(painted)))
        return [(child, ctm, layers, painted) for child in el]

    stack = [(root, top, frozenset(), {})]
    while stack:
        stack.extend(reversed(walk(*stack.pop())))  # document order
    return SvgDocument(tuple(shapes), height, root, tuple(unread))


def metadata_text(root: ET.Element, key: str) -> str | None:
    """Text of the ``<metadata>`` child element whose local name is ``key`` (or None)."""
    for meta in root.iter():
        if local(meta.tag) != "metadata":
            continue
        for child in meta.iter():
            if local(child.tag) == key and child.text and child.text.strip():
                return child.text.strip()
    return None
