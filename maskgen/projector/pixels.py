"""The projector's own pixel grid: orthogonal or diamond mirrors, in one raster spec.

Three coordinate systems meet here (all pixel units, no millimetres):

* **native** ``(row, col)``: the controller's image, ``height_px x width_px``, row 0 at
  the top.  Frames are arrays in this order.
* **projector plane** ``(X, Y)``: a geometrically uniform (square) plane, X right,
  Y down, one unit = one column pitch.  The homography to the sample plane ends here,
  so a square in the sample plane is a square in ``(X, Y)`` for both layouts.
* **lattice** ``(u, v)``: a square grid in which every mirror is exactly one unit cell
  ``[i, i+1) x [j, j+1)``; exact area coverage (:mod:`maskgen.render._raster`) and
  bilinear sampling run on it.

Orthogonal mirrors: ``X = col``, ``Y = row`` continuous; mirror ``(r, c)`` covers
``[c, c+1) x [r, r+1)``; the lattice is the native grid itself.

Diamond mirrors (DLP3000, DLP4500): each mirror is a square turned by 45 degrees;
alternate rows are offset by half a column and the row pitch is half the column
pitch, so a square spans twice as many rows as columns::

    row 0   <> <> <> <>        mirror (r, c) centre:
    row 1    <> <> <> <>         X = c + 1/2 + (r mod 2)/2
    row 2   <> <> <> <>          Y = r/2 + 1/2
    row 3    <> <> <> <>       diamond |X - Xc| + |Y - Yc| <= 1/2 (area 1/2)

Turning by 45 degrees makes the diamonds unit squares::

    u = X + Y - 1/2,   v = X - Y + 1/2 + j_off,    j_off = (height_px - 1) // 2
    mirror (r, c) -> lattice cell (row j = c - r//2 + j_off, col i = c + ceil(r/2))

so ``r = i - (j - j_off)`` and ``c = floor((i + j - j_off) / 2)``.  Half the lattice
cells are outside the field (the zig-zag border); they are ignored.  Rendering a
design by exact coverage of each mirror's own footprint in this plane is the
resampling the diamond layout needs (a square stays square).
"""
from __future__ import annotations

import functools
import math
import mmap
from dataclasses import dataclass
from enum import Enum
from typing import Iterator, Sequence

import cv2
import numpy as np

from maskgen.errors import RenderError
from maskgen.render._raster import Edges, coverage_bands

#: Coverage within this of 0 or 1 is rounding residue of the row sums, snapped away.
COVERAGE_EPS = 1e-9
#: Most mirrors a grid may have: 8K (7680 x 4320).  Rendering holds several float64
#: arrays of the grid's size, so a larger grid is refused before anything is allocated.
MAX_MIRRORS = 7680 * 4320


#: Arrays from this size up are embedded in memory that is kept off huge pages.
SPARSE_MIN_BYTES = 8 << 20


def _sparse_zeros(shape: tuple[int, ...], dtype) -> np.ndarray:
    """A zeroed array whose untouched pages stay unallocated.

    numpy asks the kernel for 2 MB transparent huge pages on large arrays, so writing a
    window into a zeroed 4K frame makes the whole band of rows resident (50 MB of a
    66 MB float64 frame for a 1632-row window).  An anonymous mmap advised
    ``MADV_NOHUGEPAGE`` allocates 4 kB pages as they are written: the window's rows
    only (29 MB there).  Falls back to ``np.zeros`` where madvise is not offered.
    """
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    advice = getattr(mmap, "MADV_NOHUGEPAGE", None)
    if nbytes < SPARSE_MIN_BYTES or advice is None:
        return np.zeros(shape, dtype)
    buffer = mmap.mmap(-1, nbytes)
    try:
        buffer.madvise(advice)
    except OSError:
        pass
    return np.frombuffer(buffer, dtype=dtype).reshape(shape)


class PixelLayout(str, Enum):
    """How the mirrors are arranged (see the module docstring)."""

    ORTHOGONAL = "orthogonal"
    DIAMOND = "diamond"


@dataclass(frozen=True, eq=False)
class ProjectorGrid:
    """Native mirror grid with its projector-plane and lattice geometry.

    Parameters
    ----------
    width_px, height_px : int
        Native columns and rows, px.
    layout : PixelLayout
        Orthogonal or diamond mirrors.
    """

    width_px: int
    height_px: int
    layout: PixelLayout = PixelLayout.ORTHOGONAL

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "layout", PixelLayout(self.layout))
        except ValueError:
            raise RenderError(f"layout={self.layout!r} must be one of "
                              f"{', '.join(m.value for m in PixelLayout)}") from None
        for name in ("width_px", "height_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 20000:
                raise RenderError(f"{name}={v!r} must be an integer in [1, 20000] px")
        if self.width_px * self.height_px > MAX_MIRRORS:
            raise RenderError(f"a {self.width_px} x {self.height_px} px grid has "
                              f"{self.width_px * self.height_px} mirrors; at most {MAX_MIRRORS} "
                              "(7680 x 4320) are supported")

    @functools.cached_property
    def _index(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lj, li)``: the lattice cell of every native mirror, ``(H, W) int32`` each.

        Built on first use (it is as large as two frames); the per-row work uses
        :meth:`lattice_cells` instead.
        """
        rows = np.arange(self.height_px, dtype=np.int32)[:, None]
        cols = np.arange(self.width_px, dtype=np.int32)[None, :]
        return tuple(np.ascontiguousarray(np.broadcast_to(a, self.shape))
                     for a in self.lattice_cells(rows, cols))

    def lattice_cells(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(lj, li)``: lattice row and column of mirrors ``(rows, cols)`` (broadcast, int)."""
        if self.diamond:
            return cols - rows // 2 + self.j_off, cols + (rows + 1) // 2
        lj, li = np.broadcast_arrays(rows, cols)
        return lj, li

    @property
    def diamond(self) -> bool:
        return self.layout is PixelLayout.DIAMOND

    @property
    def shape(self) -> tuple[int, int]:
        """Native ``(rows, cols)``."""
        return self.height_px, self.width_px

    @property
    def j_off(self) -> int:
        return (self.height_px - 1) // 2 if self.diamond else 0

    @property
    def lattice_shape(self) -> tuple[int, int]:
        """Lattice ``(rows, cols)``: the native shape, or ~``(W + H/2)`` squared for diamonds."""
        if not self.diamond:
            return self.shape
        return self.width_px + self.j_off, self.width_px + self.height_px // 2

    @property
    def mirror_area(self) -> float:
        """Area of one mirror in projector-plane units (column pitch squared): 1 or 1/2."""
        return 0.5 if self.diamond else 1.0

    @property
    def plane_size(self) -> tuple[float, float]:
        """Width and height of the field's bounding box in the projector plane, px."""
        if self.diamond:
            return self.width_px + 0.5, self.height_px / 2 + 0.5
        return float(self.width_px), float(self.height_px)

    @property
    def field_box(self) -> tuple[float, float, float, float]:
        """``(X0, Y0, X1, Y1)``: the rectangle wholly covered by mirrors, plane px."""
        if self.diamond:
            return 0.5, 0.5, float(self.width_px), self.height_px / 2
        return 0.0, 0.0, float(self.width_px), float(self.height_px)

    @property
    def field_centre(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.field_box
        return 0.5 * (x0 + x1), 0.5 * (y0 + y1)

    # -- coordinates ------------------------------------------------------------------
    def plane_to_lattice(self, xy: np.ndarray) -> np.ndarray:
        """``(..., 2)`` plane ``(X, Y)`` -> lattice ``(u, v)`` (float64)."""
        xy = np.asarray(xy, dtype=float)
        if not self.diamond:
            return xy.copy()
        x, y = xy[..., 0], xy[..., 1]
        return np.stack([x + y - 0.5, x - y + 0.5 + self.j_off], axis=-1)

    def lattice_to_plane(self, uv: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`plane_to_lattice`."""
        uv = np.asarray(uv, dtype=float)
        if not self.diamond:
            return uv.copy()
        u, v = uv[..., 0], uv[..., 1] - self.j_off
        return np.stack([0.5 * (u + v), 0.5 * (u - v + 1.0)], axis=-1)

    def mirror_centres(self, r0: int = 0, r1: int | None = None) -> np.ndarray:
        """Plane coordinates of the mirror centres of native rows ``r0:r1``, ``(rows, W, 2)``."""
        r1 = self.height_px if r1 is None else r1
        rows, cols = np.mgrid[r0:r1, 0:self.width_px].astype(float)
        if self.diamond:
            return np.stack([cols + 0.5 + 0.5 * (rows % 2), 0.5 * rows + 0.5], axis=-1)
        return np.stack([cols + 0.5, rows + 0.5], axis=-1)

    @property
    def lattice_matrix(self) -> np.ndarray:
        """``(3, 3)``: homogeneous lattice ``(u, v, 1)`` -> plane ``(X, Y, 1)`` (affine)."""
        if not self.diamond:
            return np.eye(3)
        j = float(self.j_off)
        return np.array([[0.5, 0.5, -0.5 * j], [0.5, -0.5, 0.5 * (j + 1.0)], [0.0, 0.0, 1.0]])

    @staticmethod
    def subsample_offsets(k: int) -> np.ndarray:
        """``(k*k, 2)``: lattice offsets ``(du, dv)`` of ``k x k`` points inside a mirror.

        Each mirror is one lattice cell ``[i, i+1) x [j, j+1)``; the points are the
        centres of its ``k x k`` equal sub-squares, so each carries the same share of
        the mirror's area.  Plane coordinates follow with :attr:`lattice_matrix`.
        """
        offs = (np.arange(k) + 0.5) / k
        du, dv = np.meshgrid(offs, offs)
        return np.stack([du.ravel(), dv.ravel()], axis=-1)

    # -- lattice images ---------------------------------------------------------------
    def to_lattice(self, values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Scatter a native ``(H, W)`` array into the lattice (cells off the field = ``fill``)."""
        dtype = np.result_type(values, np.float32)
        if not self.diamond:  # the lattice is the native grid
            return np.array(values, dtype=dtype)
        out = np.full(self.lattice_shape, fill, dtype=dtype)
        out[self._index] = values
        return out

    def from_lattice(self, lattice: np.ndarray) -> np.ndarray:
        """Gather the native ``(H, W)`` array from a lattice image."""
        if not self.diamond:
            return lattice
        return lattice[self._index]

    def coverage(self, rings: Sequence[np.ndarray], weights: Sequence[float]) -> np.ndarray:
        """Exact area fraction of each mirror inside weighted rings (plane coordinates).

        Parameters
        ----------
        rings : sequence of (K, 2) float64
            Closed rings in the projector plane, px (last point == first).
        weights : sequence of float
            +1 fills a polygon, -1 cuts a hole (orientation does not matter).

        Returns
        -------
        (H, W) float64
            Coverage in [0, 1] per native mirror.
        """
        lat = [self.plane_to_lattice(r) for r in rings]
        edges = Edges.from_rings(lat, weights)
        rows, cols = self.lattice_shape
        out = np.zeros((rows, cols))
        for r0, cover in coverage_bands(edges, cols, rows):
            out[r0:r0 + len(cover)] = cover
        cov = np.clip(self.from_lattice(out), 0.0, 1.0, out=None if self.diamond else out)
        # the running sums along rows leave ~1e-16 residue right of every edge: snap it
        cov[cov < COVERAGE_EPS] = 0.0
        cov[cov > 1.0 - COVERAGE_EPS] = 1.0
        return cov

    def sample(self, values: np.ndarray, xy: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Bilinear interpolation of native ``values (H, W)`` at plane points ``(..., 2)``.

        Mirror values sit at their lattice cell centres; points off the field get ``fill``.
        """
        lattice = self.to_lattice(np.asarray(values, dtype=np.float32), fill).astype(np.float32)
        uv = self.plane_to_lattice(xy)
        shape = uv.shape[:-1]
        flat = uv.reshape(-1, 2)
        width = 4096  # cv2.remap wants maps below 32767 px on a side: fold the points
        n = len(flat)
        rows = max(1, -(-n // width))
        maps = np.full((rows * width, 2), -1e6, dtype=np.float32)
        maps[:n] = flat - 0.5
        out = np.empty(rows * width, dtype=np.float64)
        for r0 in range(0, rows, 32000):
            block = maps[r0 * width:(r0 + 32000) * width].reshape(-1, width, 2)
            res = cv2.remap(lattice, block[..., 0], block[..., 1], interpolation=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=float(fill))
            out[r0 * width:r0 * width + res.size] = res.ravel()
        out = out[:n]
        return out.reshape(shape)

    def row_bands(self, band_rows: int = 128) -> Iterator[tuple[int, int]]:
        """``(r0, r1)`` native row bands, for memory-bounded per-mirror work."""
        for r0 in range(0, self.height_px, band_rows):
            yield r0, min(r0 + band_rows, self.height_px)

    def blur(self, values: np.ndarray, sigma_px: float) -> np.ndarray:
        """Gaussian low-pass with ``sigma_px`` column pitches in the plane (both layouts)."""
        if sigma_px <= 0:
            return np.asarray(values, dtype=float)
        sx = float(sigma_px)
        sy = 2.0 * sx if self.diamond else sx  # diamond rows are half a column pitch apart
        k = lambda s: 2 * int(math.ceil(3 * s)) + 1  # noqa: E731
        return cv2.GaussianBlur(np.asarray(values, dtype=np.float64), (k(sx), k(sy)), sx, sigmaY=sy,
                                borderType=cv2.BORDER_REPLICATE)

    def window(self, box: tuple[float, float, float, float], margin_px: float = 0.0,
               align: int = 8) -> "GridWindow":
        """The native rows and columns of every mirror meeting a plane box, plus a margin.

        Parameters
        ----------
        box : (X0, Y0, X1, Y1)
            Projector-plane rectangle, px.
        margin_px : float
            Grown by this on every side, plane px (column pitches).
        align : int
            First row and column rounded down to a multiple of this (even, so a diamond
            window keeps the full grid's row parity; 8 keeps the Bayer dither's phase).
        """
        x0, y0, x1, y1 = (float(v) for v in box)
        m = float(margin_px)
        if self.diamond:  # mirror (r, c) spans X in [c, c + 3/2], Y in [r/2, r/2 + 1]
            r0, r1 = math.floor(2 * (y0 - m)) - 2, math.ceil(2 * (y1 + m)) + 1
            c0, c1 = math.floor(x0 - m) - 2, math.ceil(x1 + m) + 1
        else:
            r0, r1 = math.floor(y0 - m), math.ceil(y1 + m)
            c0, c1 = math.floor(x0 - m), math.ceil(x1 + m)
        r0 = min(max(r0, 0), self.height_px - 1) // align * align
        c0 = min(max(c0, 0), self.width_px - 1) // align * align
        r1, c1 = min(max(r1, r0 + 1), self.height_px), min(max(c1, c0 + 1), self.width_px)
        return GridWindow(self, r0, r1, c0, c1)

    def whole(self) -> "GridWindow":
        """The window that is the whole grid."""
        return GridWindow(self, 0, self.height_px, 0, self.width_px)


@dataclass(frozen=True, eq=False)
class GridWindow:
    """Native rows ``row0:row1`` and columns ``col0:col1`` of a grid: a grid of its own.

    A design usually lights a small part of the field; its frame is computed on the
    window of mirrors that holds it and embedded in the full grid at the end (dark
    elsewhere).  The window's plane is the full grid's plane shifted by
    :attr:`plane_offset` -- for diamond mirrors this needs an even ``row0``, which
    keeps every row's half-column offset -- so each mirror has the same footprint,
    translated.

    Parameters
    ----------
    full : ProjectorGrid
    row0, row1, col0, col1 : int
        Native rows and columns, half-open, px.
    """

    full: ProjectorGrid
    row0: int
    row1: int
    col0: int
    col1: int

    def __post_init__(self) -> None:
        h, w = self.full.shape
        if not (0 <= self.row0 < self.row1 <= h and 0 <= self.col0 < self.col1 <= w):
            raise RenderError(f"window rows {self.row0}:{self.row1}, cols {self.col0}:{self.col1} "
                              f"must lie within the {w} x {h} px grid")
        if self.full.diamond and self.row0 % 2:
            raise RenderError(f"a diamond-grid window must start on an even row, not {self.row0}")

    @functools.cached_property
    def grid(self) -> ProjectorGrid:
        if self.is_whole:
            return self.full
        return ProjectorGrid(self.col1 - self.col0, self.row1 - self.row0, self.full.layout)

    @property
    def shape(self) -> tuple[int, int]:
        return self.row1 - self.row0, self.col1 - self.col0

    @property
    def is_whole(self) -> bool:
        return self.shape == self.full.shape

    @property
    def slices(self) -> tuple[slice, slice]:
        return slice(self.row0, self.row1), slice(self.col0, self.col1)

    @property
    def plane_offset(self) -> tuple[float, float]:
        """Full-grid plane position of the window plane's origin, px."""
        return float(self.col0), self.row0 / 2 if self.full.diamond else float(self.row0)

    @property
    def plane_shift(self) -> np.ndarray:
        """``(3, 3)``: homogeneous full-grid plane px -> window plane px."""
        dx, dy = self.plane_offset
        return np.array([[1.0, 0.0, -dx], [0.0, 1.0, -dy], [0.0, 0.0, 1.0]])

    def crop(self, values: np.ndarray) -> np.ndarray:
        """The window's part of a full-grid ``(H, W, ...)`` array (a view)."""
        return np.asarray(values)[self.slices]

    def embed(self, values: np.ndarray, fill: float = 0) -> np.ndarray:
        """A full-grid array holding window ``values (h, w, ...)`` and ``fill`` elsewhere.

        With ``fill == 0`` the array is allocated zeroed, so memory pages outside the
        window are never touched (a large, mostly dark frame costs the window's size).
        """
        values = np.asarray(values)
        if self.is_whole:
            return values
        shape = self.full.shape + values.shape[2:]
        out = _sparse_zeros(shape, values.dtype) if fill == 0 else np.full(shape, fill, values.dtype)
        out[self.slices] = values
        return out

    def take(self, values: np.ndarray, source: "GridWindow") -> np.ndarray:
        """This window's part of ``values`` known on window ``source`` (0 where it is not)."""
        values = np.asarray(values)
        out = np.zeros(self.shape + values.shape[2:], values.dtype)
        r0, r1 = max(self.row0, source.row0), min(self.row1, source.row1)
        c0, c1 = max(self.col0, source.col0), min(self.col1, source.col1)
        if r0 < r1 and c0 < c1:
            out[r0 - self.row0:r1 - self.row0, c0 - self.col0:c1 - self.col0] = \
                values[r0 - source.row0:r1 - source.row0, c0 - source.col0:c1 - source.col0]
        return out

    def rim_value(self, values: np.ndarray) -> float | None:
        """The one value window ``values`` hold on every window edge inside the grid.

        ``None`` if the edges are not uniform; 0 for the whole grid (no such edge).  A
        stage that gives every dark mirror the same value gave it on the rim, so
        embedding with it (:meth:`embed`) changes nothing.
        """
        v = np.asarray(values)
        h, w = self.full.shape
        rims = [r for r, inside in ((v[0], self.row0 > 0), (v[-1], self.row1 < h),
                                    (v[:, 0], self.col0 > 0), (v[:, -1], self.col1 < w)) if inside]
        if not rims:
            return 0
        first = rims[0].flat[0]
        return first.item() if all(np.all(r == first) for r in rims) else None
