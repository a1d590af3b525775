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

import math
from dataclasses import dataclass, field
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
    _index: tuple = field(init=False, repr=False, compare=False)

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
        rows, cols = np.mgrid[0:self.height_px, 0:self.width_px].astype(np.int32)
        if self.diamond:
            li = cols + (rows + 1) // 2
            lj = cols - rows // 2 + self.j_off
        else:
            li, lj = cols, rows
        object.__setattr__(self, "_index", (lj.astype(np.int32), li.astype(np.int32)))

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

    def subsamples(self, k: int, r0: int = 0, r1: int | None = None) -> np.ndarray:
        """``k x k`` evenly spread points inside each mirror of rows ``r0:r1``.

        Returns ``(rows, W, k*k, 2) float64`` plane coordinates (the lattice cell's
        sub-grid mapped back, so each point carries the same share of the mirror's area).
        """
        r1 = self.height_px if r1 is None else r1
        lj, li = self._index[0][r0:r1], self._index[1][r0:r1]
        offs = (np.arange(k) + 0.5) / k
        du, dv = np.meshgrid(offs, offs)
        uv = np.stack([li[..., None] + du.ravel(), lj[..., None] + dv.ravel()], axis=-1)
        return self.lattice_to_plane(uv)

    # -- lattice images ---------------------------------------------------------------
    def to_lattice(self, values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Scatter a native ``(H, W)`` array into the lattice (cells off the field = ``fill``)."""
        out = np.full(self.lattice_shape, fill, dtype=np.result_type(values, np.float32))
        out[self._index] = values
        return out

    def from_lattice(self, lattice: np.ndarray) -> np.ndarray:
        """Gather the native ``(H, W)`` array from a lattice image."""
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
        cov = np.clip(self.from_lattice(out), 0.0, 1.0)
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
