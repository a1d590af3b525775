"""Interface curves for :func:`~maskgen.patterns.snap.snap`: from text, a CSV or a drawing.

All return ``(N, 2) float64`` in mm, y up; errors name the value or the file line.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from maskgen.errors import FileFormatError, PatternError


def parse_points(text: str) -> np.ndarray:
    """``"x,y x,y ..."`` (also ``;``-separated) -> ``(N, 2) float64``; no eval.

    >>> parse_points("0,0 10,0; 10,8").tolist()
    [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0]]
    """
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
    """x,y columns (mm) from a CSV with or without a header (``;`` and decimal commas too)."""
    from maskgen import resources

    resources.require_file_read(path, resources.CURVE_CSV_BYTES_PER_FILE_BYTE, "reading")
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    for encoding in ("utf-8-sig", "cp1252"):  # Excel on Windows still writes cp1252
        try:
            text = raw.decode(encoding)
            break
        except UnicodeDecodeError:
            continue
    else:
        raise FileFormatError(f"{path}: not UTF-8 or Windows-1252 text")
    if "\x00" in text:
        raise FileFormatError(f"{path}: binary data, not a CSV of x,y rows")
    sample = text[:4096]
    delim = ";" if sample.count(";") > sample.count(",") else ","
    rows = []
    for n, row in enumerate(csv.reader(io.StringIO(text, newline=""), delimiter=delim), 1):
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


def curve_from(points: Any = None, input: str | Path | None = None, path_index: int = 0) -> np.ndarray:
    """The curve from exactly one of ``points`` (text or pairs) and ``input`` (a file).

    ``input`` is a ``.csv`` of x,y rows or an SVG/DXF drawing, of which path
    ``path_index`` is taken.
    """
    if (points is None) == (input is None):
        raise PatternError("snap needs exactly one of --points 'x,y x,y ...' or --input FILE")
    if points is not None:
        if isinstance(points, str):
            return parse_points(points)
        arr = np.asarray(points, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise PatternError("points must be a list of [x, y] pairs (mm)")
        return arr
    path = Path(input)
    if not path.exists():
        raise FileFormatError(f"input={str(path)!r}: no such file")
    if path.suffix.lower() == ".csv":
        return read_curve_csv(path)
    from maskgen.render import read_interface_paths

    curves = read_interface_paths(path)
    if not curves:
        raise FileFormatError(f"{path}: no path, polyline or line found")
    if not isinstance(path_index, int) or not 0 <= path_index < len(curves):
        raise PatternError(f"path_index={path_index!r} must be in [0, {len(curves) - 1}] for {path}")
    return curves[path_index]
