"""From plain option values (command line or template) to a Layout.

One table, ``PATTERNS``, says which keys each pattern takes and their defaults; the
pattern commands and ``maskgen build`` both go through :func:`build_layout`, so a
template and the equivalent command line give the same mask.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from maskgen.errors import FileFormatError, PatternError, TemplateError
from maskgen.layout import Layout
from maskgen import patterns

MATERIAL_DEFAULTS = {"lambda": 0.9, "nu": 0.5}

#: pattern -> {key: default}; ``None`` means "not set" (the builder decides).
PATTERNS: dict[str, dict[str, Any]] = {
    "cone": {**MATERIAL_DEFAULTS, "size": 20.0, "width": None, "height": None},
    "anticone": {**MATERIAL_DEFAULTS, "size": 20.0, "width": None, "height": None},
    "array": {**MATERIAL_DEFAULTS, "size": 40.0, "width": None, "height": None, "nx": 2, "ny": 2},
    "bistrip": {**MATERIAL_DEFAULTS, "size": None, "width": 40.0, "height": 10.0,
                "join": "zigzag", "teeth": 4, "pitch": None, "lit_side": "right"},
    "snap": {**MATERIAL_DEFAULTS, "tooth": 1.0, "points": None, "input": None,
             "path_index": 0, "closed": None, "lit_side": None, "sheet": None,
             "size": None, "width": None, "height": None, "corner_deg": 30.0},
}


def parse_points(text: str) -> np.ndarray:
    """``"x,y x,y ..."`` (also ``;``-separated) -> ``(N, 2) float64``; no eval."""
    pairs = [p for p in text.replace(";", " ").split() if p]
    out = []
    for p in pairs:
        parts = p.split(",")
        if len(parts) != 2:
            raise PatternError(f"points: {p!r} is not an 'x,y' pair (mm)")
        try:
            out.append([float(parts[0]), float(parts[1])])
        except ValueError:
            raise PatternError(f"points: {p!r} is not an 'x,y' pair of numbers (mm)") from None
    if len(out) < 2:
        raise PatternError(f"points={text!r} must hold at least 2 'x,y' pairs (mm)")
    return np.array(out)


def read_curve_csv(path: Path) -> np.ndarray:
    """x,y columns (mm) from a CSV with or without a header."""
    rows = []
    with open(path, newline="", encoding="utf-8-sig") as fh:
        sample = fh.read(4096)
        fh.seek(0)
        delim = ";" if sample.count(";") > sample.count(",") else ","
        for n, row in enumerate(csv.reader(fh, delimiter=delim), 1):
            cells = [c.strip().replace(",", ".") if delim == ";" else c.strip() for c in row]
            if not cells or not cells[0] or cells[0].startswith("#"):
                continue
            try:
                rows.append([float(cells[0]), float(cells[1])])
            except (ValueError, IndexError):
                if rows:
                    raise FileFormatError(f"{path}:{n}: {row!r} is not an x,y pair of numbers") from None
                continue  # a header line
    if len(rows) < 2:
        raise FileFormatError(f"{path}: needs at least 2 x,y rows (mm)")
    return np.array(rows)


def _curve(values: dict) -> np.ndarray:
    pts, src = values.get("points"), values.get("input")
    if (pts is None) == (src is None):
        raise PatternError("snap needs exactly one of --points 'x,y x,y ...' or --input FILE")
    if pts is not None:
        if isinstance(pts, str):
            return parse_points(pts)
        arr = np.asarray(pts, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise PatternError("points must be a list of [x, y] pairs (mm)")
        return arr
    path = Path(src)
    if not path.exists():
        raise FileFormatError(f"input={str(path)!r}: no such file")
    if path.suffix.lower() == ".csv":
        return read_curve_csv(path)
    from maskgen.render import read_interface_paths

    curves = read_interface_paths(path)
    index = values.get("path_index", 0)
    if not curves:
        raise FileFormatError(f"{path}: no path, polyline or line found")
    if not isinstance(index, int) or not 0 <= index < len(curves):
        raise PatternError(f"path_index={index!r} must be in [0, {len(curves) - 1}] for {path}")
    return curves[index]


def resolve(pattern: str, given: dict) -> dict:
    """Defaults overlaid with the values given (None = not given); unknown keys refused."""
    if pattern not in PATTERNS:
        raise TemplateError(f"pattern={pattern!r} must be one of {', '.join(PATTERNS)}")
    spec = PATTERNS[pattern]
    unknown = sorted(set(given) - set(spec))
    if unknown:
        raise TemplateError(f"unknown key(s) {', '.join(unknown)} for pattern {pattern!r}; "
                            f"allowed: {', '.join(spec)}")
    values = dict(spec)
    values.update({k: v for k, v in given.items() if v is not None})
    return values


def build_layout(pattern: str, given: dict) -> Layout:
    """The layout for ``pattern`` from option values (see ``PATTERNS``)."""
    v = resolve(pattern, given)
    lam, nu = v["lambda"], v["nu"]
    if pattern in ("cone", "anticone", "array"):
        size = v["size"]
        builder = getattr(patterns, pattern)
        kw = {"lam_par": lam, "nu": nu, "size": size, "width": v["width"], "height": v["height"]}
        if pattern == "array":
            kw.update(nx=v["nx"], ny=v["ny"])
        return builder(**kw)
    if pattern == "bistrip":
        width = v["size"] if v["size"] is not None and given.get("width") is None else v["width"]
        height = v["size"] if v["size"] is not None and given.get("height") is None else v["height"]
        return patterns.bistrip(lam_par=lam, nu=nu, width=width, height=height, join=v["join"],
                                teeth=v["teeth"], pitch=v["pitch"], lit_side=v["lit_side"])
    # snap
    curve = _curve(v)
    bounds = v["sheet"]
    if isinstance(bounds, str):
        try:
            bounds = tuple(float(b) for b in bounds.split(","))
        except ValueError:
            raise PatternError(f"sheet={v['sheet']!r} must be 'x0,y0,x1,y1' in mm") from None
    if bounds is not None and len(bounds) != 4:
        raise PatternError(f"sheet={v['sheet']!r} must be 'x0,y0,x1,y1' in mm")
    if bounds is None and any(v[k] is not None for k in ("size", "width", "height")):
        w = v["width"] if v["width"] is not None else v["size"]
        h = v["height"] if v["height"] is not None else v["size"]
        if w is None or h is None:
            raise PatternError("snap: give --size, or both --width and --height (mm)")
        for name, val in (("width", w), ("height", h)):
            if not (math.isfinite(val) and val > 0):
                raise PatternError(f"{name}={val!r} must be a length in mm > 0")
        cx, cy = (curve.min(axis=0) + curve.max(axis=0)) / 2
        bounds = (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
    return patterns.snap(curve, lam_par=lam, nu=nu, tooth=v["tooth"], closed=v["closed"],
                         sheet_bounds=bounds, lit_side=v["lit_side"], corner_deg=v["corner_deg"])
