"""Reading sampled director fields: CSV grids and 16-bit angle images (docs/director.md §1)."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from maskgen.director.field import MAX_GRID_NODES, Grid
from maskgen.errors import FileFormatError


def read_grid_csv(path: str | Path) -> Grid:
    """A CSV of ``x_mm,y_mm,angle_deg`` rows (any order, header optional) on a full grid."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not UTF-8 text (a CSV of x_mm,y_mm,angle_deg rows)") from None
    rows = []
    for n, row in enumerate(csv.reader(io.StringIO(text, newline="")), 1):
        cells = [c.strip() for c in row]
        if not cells or not cells[0] or cells[0].startswith("#"):
            continue
        try:
            rows.append([float(cells[0]), float(cells[1]), float(cells[2])])
        except (ValueError, IndexError):
            if rows or n > 1:
                raise FileFormatError(f"{path}:{n}: {row!r} is not x_mm,y_mm,angle_deg "
                                      "(three numbers)") from None
    if len(rows) > MAX_GRID_NODES:
        raise FileFormatError(f"{path}: {len(rows)} rows; a director grid holds at most "
                              f"{MAX_GRID_NODES} nodes")
    data = np.array(rows, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(data)):
        k = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        raise FileFormatError(f"{path}: data row {k + 1} holds a value that is not a finite number")
    xs, ix = np.unique(data[:, 0], return_inverse=True)
    ys, iy = np.unique(data[:, 1], return_inverse=True)
    if len(xs) < 2 or len(ys) < 2:
        raise FileFormatError(f"{path}: a director grid needs at least 2 distinct x and y values; "
                              f"got {len(xs)} x {len(ys)}")
    if len(data) != len(xs) * len(ys):
        raise FileFormatError(f"{path}: {len(data)} rows do not fill the {len(xs)} x {len(ys)} grid "
                              "of their x and y values (every node once)")
    angles = np.full((len(ys), len(xs)), np.nan)
    angles[iy.ravel(), ix.ravel()] = np.radians(data[:, 2])
    if np.isnan(angles).any():
        raise FileFormatError(f"{path}: a grid node appears twice and another is missing")
    return Grid(xs, ys, angles)


def read_grid_image(path: str | Path, dpi: float, center_mm=(0.0, 0.0)) -> Grid:
    """A 16-bit grey image: ``angle_deg = 180 * value / 65535``, pixel pitch 25.4/dpi mm,
    the image centred on ``center_mm``, y up (the top row is the largest y)."""
    from PIL import Image

    if not (isinstance(dpi, (int, float)) and math.isfinite(dpi) and 1 <= dpi <= 1e6):
        raise FileFormatError(f"dpi={dpi!r} must be a resolution in [1, 1e6] dots per inch")
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"director image {path}: no such file")
    try:
        with Image.open(path) as image:
            image.load()
            mode = image.mode
            img = np.asarray(image, dtype=np.float64)
    except (OSError, ValueError) as exc:
        raise FileFormatError(f"director image {path}: not a readable image ({exc})") from None
    if mode not in ("I;16", "I;16B", "I;16L", "I"):
        raise FileFormatError(f"{path}: a director image must be 16-bit grey (angle = 180 deg x "
                              f"value / 65535); got PIL mode {mode!r}")
    if img.ndim != 2:
        raise FileFormatError(f"{path}: a director image must be one grey channel (16-bit); "
                              f"got shape {img.shape}")
    if img.size > MAX_GRID_NODES:
        raise FileFormatError(f"{path}: {img.shape[1]} x {img.shape[0]} pixels; at most "
                              f"{MAX_GRID_NODES} for a director image")
    if img.max() > 65535 or img.min() < 0:
        raise FileFormatError(f"{path}: values must be 16-bit (0..65535)")
    pitch = 25.4 / float(dpi)
    h, w = img.shape
    xs = center_mm[0] + (np.arange(w) - (w - 1) / 2) * pitch
    ys = center_mm[1] + (np.arange(h) - (h - 1) / 2) * pitch
    angles = np.radians(180.0 * img[::-1].astype(float) / 65535.0)
    return Grid(xs, ys, angles)
