"""Director fields: the in-plane direction ``n(x)`` an LCE sheet was made with.

A director is an axis (``n`` and ``-n`` are the same material), so every field here
is a *line field*: angles are meaningful mod 180 deg.  Four analytic kinds and two
file forms (docs/director.md §1)::

    x            n = (1, 0)                                  (a monodomain)
    azimuthal    n = e_phi     about the centre c            (concentric circles)
    radial       n = e_r       about c
    spiral:A     n = cos A e_r + sin A e_phi                 (A deg from the radial
                                                              direction: log spirals)
    FILE.csv     rows x_mm,y_mm,angle_deg on a regular grid
    FILE.png     a 16-bit grey image, angle_deg = 180 * value / 65535, with its DPI

Grids are interpolated bilinearly on ``(cos 2a, sin 2a)`` -- the line field's own
representation, so 179 deg and 1 deg average to 0 deg, not 90 -- and the angle taken
back as ``atan2 / 2``.  Defects (the centre of an azimuthal, radial or spiral field;
a grid cell round which the doubled angle winds) are found and reported
(:attr:`DirectorField.defects`); at a defect the angle returned is finite (the
nearest grid node's, or the x axis at an analytic centre), never NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from maskgen.errors import FileFormatError, GeometryError

#: Kinds of analytic field (a grid has kind "grid").
ANALYTIC = ("uniform", "azimuthal", "radial", "spiral")
#: Largest grid (nodes) a file may hold: 4096 x 4096 float64 angles is 134 MB.
MAX_GRID_NODES = 4096 * 4096
#: A bilinear doubled-angle vector shorter than this is a defect's core: its angle is
#: taken from the nearest node instead (the direction of a near-zero vector is noise).
CORE_NORM = 1e-9


@dataclass(frozen=True)
class Defect:
    """A point where the director is undefined: ``charge`` in turns (+1 for an
    azimuthal or radial centre, +-1/2 for a grid's half-integer defects)."""

    x_mm: float
    y_mm: float
    charge: float

    def as_dict(self) -> dict:
        return {"x_mm": self.x_mm, "y_mm": self.y_mm, "charge": self.charge}


@dataclass(frozen=True)
class Grid:
    """A director sampled on a regular grid: ``xs (nx,)``, ``ys (ny,)`` mm increasing,
    ``angle_rad (ny, nx)`` float64 (row j at ``ys[j]``)."""

    xs: np.ndarray
    ys: np.ndarray
    angle_rad: np.ndarray

    def __post_init__(self) -> None:
        xs, ys = np.asarray(self.xs, float), np.asarray(self.ys, float)
        a = np.asarray(self.angle_rad, float)
        if xs.ndim != 1 or ys.ndim != 1 or len(xs) < 2 or len(ys) < 2:
            raise FileFormatError(f"a director grid needs at least 2 x 2 nodes; got "
                                  f"{len(np.ravel(xs))} x {len(np.ravel(ys))}")
        if a.shape != (len(ys), len(xs)):
            raise FileFormatError(f"director grid angles have shape {a.shape}; "
                                  f"expected (ny, nx) = ({len(ys)}, {len(xs)})")
        if not (np.all(np.diff(xs) > 0) and np.all(np.diff(ys) > 0)):
            raise FileFormatError("director grid x and y must increase strictly")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
            raise FileFormatError("director grid holds a value that is not a finite number")
        for name, v in (("xs", xs), ("ys", ys), ("angle_rad", a)):
            object.__setattr__(self, name, v)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return float(self.xs[0]), float(self.ys[0]), float(self.xs[-1]), float(self.ys[-1])

    def splines(self):
        """Bicubic interpolating splines of ``cos 2a`` and ``sin 2a`` (None below 4 x 4)."""
        cached = self.__dict__.get("_splines", False)
        if cached is False:
            cached = None
            if len(self.xs) >= 4 and len(self.ys) >= 4:
                from scipy.interpolate import RectBivariateSpline

                cached = tuple(RectBivariateSpline(self.ys, self.xs, v, kx=3, ky=3, s=0)
                               for v in (np.cos(2 * self.angle_rad), np.sin(2 * self.angle_rad)))
            object.__setattr__(self, "_splines", cached)
        return cached

    def turn_length_mm(self) -> float:
        """Shortest length over which the sampled director turns by one radian, mm."""
        d = 2 * self.angle_rad

        def step(a, b):
            return np.abs(np.mod(b - a + np.pi, 2 * np.pi) - np.pi) / 2

        rate = max(float(np.max(step(d[:, :-1], d[:, 1:]) / np.diff(self.xs)[None, :], initial=0)),
                   float(np.max(step(d[:-1], d[1:]) / np.diff(self.ys)[:, None], initial=0)))
        span = max(self.xs[-1] - self.xs[0], self.ys[-1] - self.ys[0])
        return float(span if rate == 0 else min(span, 1.0 / rate))


@dataclass(frozen=True)
class DirectorField:
    """An in-plane director field, mm, y up.

    Parameters
    ----------
    kind : {"uniform", "azimuthal", "radial", "spiral", "grid"}
    center_mm : (float, float)
        Centre of the azimuthal, radial and spiral fields, mm.
    angle_deg : float
        ``uniform``: director angle to the x axis; ``spiral``: angle from the radial
        direction (0 radial, 90 azimuthal), deg.
    grid : Grid, optional
        The samples of a ``grid`` field.
    source : str
        The text the field was made from (``"azimuthal"``, ``"spiral:30"``, a file
        name), for provenance and ``--director`` round trips.
    """

    kind: str
    center_mm: tuple[float, float] = (0.0, 0.0)
    angle_deg: float = 0.0
    grid: Grid | None = None
    source: str = ""
    _defects: tuple[Defect, ...] = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in (*ANALYTIC, "grid"):
            raise GeometryError(f"director kind={self.kind!r} must be one of "
                                f"{', '.join((*ANALYTIC, 'grid'))}")
        cx, cy = (float(v) for v in self.center_mm)
        if not (math.isfinite(cx) and math.isfinite(cy)):
            raise GeometryError(f"center={self.center_mm!r} must be two finite numbers (mm)")
        object.__setattr__(self, "center_mm", (cx, cy))
        if not math.isfinite(self.angle_deg):
            raise GeometryError(f"director angle_deg={self.angle_deg!r} must be finite")
        if (self.kind == "grid") != (self.grid is not None):
            raise GeometryError("a grid director needs its grid, and only a grid director has one")
        if self.kind in ("azimuthal", "radial", "spiral"):
            defects = (Defect(cx, cy, 1.0),)
        elif self.kind == "grid":
            defects = _grid_defects(self.grid)
        else:
            defects = ()
        object.__setattr__(self, "_defects", defects)
        if not self.source:
            object.__setattr__(self, "source", self.spec())

    # -- construction shortcuts -------------------------------------------------------
    @classmethod
    def uniform(cls, angle_deg: float = 0.0) -> DirectorField:
        return cls("uniform", angle_deg=float(angle_deg))

    @classmethod
    def azimuthal(cls, center_mm=(0.0, 0.0)) -> DirectorField:
        return cls("azimuthal", center_mm=tuple(center_mm))

    @classmethod
    def radial(cls, center_mm=(0.0, 0.0)) -> DirectorField:
        return cls("radial", center_mm=tuple(center_mm))

    @classmethod
    def spiral(cls, angle_deg: float, center_mm=(0.0, 0.0)) -> DirectorField:
        return cls("spiral", center_mm=tuple(center_mm), angle_deg=float(angle_deg))

    # -- what the field is ----------------------------------------------------------
    @property
    def defects(self) -> tuple[Defect, ...]:
        """Points where the director is undefined (reported, never a NaN)."""
        return self._defects

    @property
    def is_uniform(self) -> bool:
        return self.kind == "uniform"

    @property
    def spiral_angle_rad(self) -> float:
        """Angle from the radial direction of the analytic centred kinds, rad."""
        return {"azimuthal": math.pi / 2, "radial": 0.0}.get(self.kind, math.radians(self.angle_deg))

    def spec(self) -> str:
        """The ``--director`` text that makes this field again (a grid: its source)."""
        if self.kind == "uniform":
            return "x" if self.angle_deg == 0 else f"uniform:{self.angle_deg:g}"
        if self.kind == "spiral":
            return f"spiral:{self.angle_deg:g}"
        if self.kind == "grid":
            return self.source
        return self.kind

    def describe(self) -> dict:
        """Plain values for reports and file metadata."""
        out = {"kind": self.kind, "spec": self.spec(), "center_mm": list(self.center_mm),
               "defects": [d.as_dict() for d in self.defects]}
        if self.kind in ("uniform", "spiral"):
            out["angle_deg"] = self.angle_deg
        if self.grid is not None:
            out["grid_nodes"] = [len(self.grid.xs), len(self.grid.ys)]
            out["grid_bounds_mm"] = list(self.grid.bounds)
        return out

    def distance_to_defect(self, xy: np.ndarray) -> np.ndarray:
        """``(N,)`` distance (mm) from each point to the nearest defect (inf if none)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        if not self.defects:
            return np.full(len(xy), np.inf)
        d = np.array([[p.x_mm, p.y_mm] for p in self.defects])
        return np.min(np.hypot(xy[:, None, 0] - d[None, :, 0], xy[:, None, 1] - d[None, :, 1]), axis=1)

    def turn_length_mm(self, xy: np.ndarray) -> np.ndarray:
        """``(N,)`` length (mm) over which the director near each point turns by about a
        radian: the distance to the centre of a centred field, the sampled field's
        shortest turning length (and the distance to any defect) on a grid, inf for a
        uniform field."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        if self.kind == "uniform":
            return np.full(len(xy), np.inf)
        d = self.distance_to_defect(xy)
        if self.grid is not None:
            d = np.minimum(d, self.grid.turn_length_mm())
        return d

    def covers(self, bounds: tuple[float, float, float, float], tol: float = 1e-9) -> bool:
        """Whether the field is defined over the rectangle ``(x0, y0, x1, y1)`` mm."""
        if self.grid is None:
            return True
        gx0, gy0, gx1, gy1 = self.grid.bounds
        x0, y0, x1, y1 = bounds
        span = max(gx1 - gx0, gy1 - gy0)
        return x0 >= gx0 - tol * span and y0 >= gy0 - tol * span and \
            x1 <= gx1 + tol * span and y1 <= gy1 + tol * span

    # -- evaluation -----------------------------------------------------------------
    def vectors(self, xy: np.ndarray) -> np.ndarray:
        """Unit director vectors ``(..., 2)`` at points ``xy (..., 2)`` mm.

        Analytic kinds give the smooth orientation of their formula (``e_phi``
        counter-clockwise for the azimuthal field); a grid gives the line field's
        direction with an arbitrary sign.  At a defect: ``(1, 0)``.
        """
        xy = np.asarray(xy, dtype=float)
        if self.kind == "uniform":
            a = math.radians(self.angle_deg)
            return np.broadcast_to(np.array([math.cos(a), math.sin(a)]), xy.shape).copy()
        if self.kind == "grid":
            a = self.angle_rad(xy)
            return np.stack([np.cos(a), np.sin(a)], axis=-1)
        dx = xy[..., 0] - self.center_mm[0]
        dy = xy[..., 1] - self.center_mm[1]
        r = np.hypot(dx, dy)
        at_centre = r == 0
        r = np.where(at_centre, 1.0, r)
        er = np.stack([np.where(at_centre, 1.0, dx / r), np.where(at_centre, 0.0, dy / r)], axis=-1)
        ephi = np.stack([-er[..., 1], er[..., 0]], axis=-1)
        alpha = self.spiral_angle_rad
        n = math.cos(alpha) * er + math.sin(alpha) * ephi
        n[at_centre] = (1.0, 0.0)
        return n

    def vector_at(self, x: float, y: float) -> tuple[float, float]:
        """:meth:`vectors` at one point, in plain floats (the tracer's right-hand side
        calls it at every stage: numpy's per-call overhead would dominate)."""
        if self.kind == "uniform":
            a = math.radians(self.angle_deg)
            return math.cos(a), math.sin(a)
        if self.kind == "grid":
            n = self.vectors(np.array([[x, y]]))[0]
            return float(n[0]), float(n[1])
        dx, dy = x - self.center_mm[0], y - self.center_mm[1]
        r = math.hypot(dx, dy)
        if r == 0:
            return 1.0, 0.0
        ca, sa = math.cos(self.spiral_angle_rad), math.sin(self.spiral_angle_rad)
        ex, ey = dx / r, dy / r
        return ca * ex - sa * ey, ca * ey + sa * ex

    def angle_rad(self, xy: np.ndarray) -> np.ndarray:
        """Director angle to the x axis, rad, in ``(-pi/2, pi/2]``, at ``xy (..., 2)`` mm."""
        xy = np.asarray(xy, dtype=float)
        if self.kind != "grid":
            n = self.vectors(xy)
            return _fold(np.arctan2(n[..., 1], n[..., 0]))
        return _fold(_grid_angle(self.grid, xy))


def _fold(a: np.ndarray) -> np.ndarray:
    """Line angles into ``(-pi/2, pi/2]``."""
    a = np.mod(a + np.pi / 2, np.pi) - np.pi / 2
    return np.where(a <= -np.pi / 2, a + np.pi, a)


def _cell(coords: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cell index and fraction of ``values`` on the increasing ``coords`` (clamped)."""
    i = np.clip(np.searchsorted(coords, values, side="right") - 1, 0, len(coords) - 2)
    f = np.clip((values - coords[i]) / (coords[i + 1] - coords[i]), 0.0, 1.0)
    return i, f


def _grid_angle(grid: Grid, xy: np.ndarray) -> np.ndarray:
    """Interpolation of ``(cos 2a, sin 2a)``: bicubic splines (C2, so compatible curves
    through them can be traced and measured to 1e-9) on grids of at least 4 x 4 nodes,
    bilinear on smaller ones; points outside are clamped to the grid's edge."""
    shape = xy.shape[:-1]
    pts = xy.reshape(-1, 2)
    i, fx = _cell(grid.xs, pts[:, 0])
    j, fy = _cell(grid.ys, pts[:, 1])
    splines = grid.splines()
    if splines is not None:
        x = np.clip(pts[:, 0], grid.xs[0], grid.xs[-1])
        y = np.clip(pts[:, 1], grid.ys[0], grid.ys[-1])
        c, s = splines[0].ev(y, x), splines[1].ev(y, x)
    else:
        c2, s2 = np.cos(2 * grid.angle_rad), np.sin(2 * grid.angle_rad)

        def bilinear(v):
            return ((1 - fx) * (1 - fy) * v[j, i] + fx * (1 - fy) * v[j, i + 1]
                    + (1 - fx) * fy * v[j + 1, i] + fx * fy * v[j + 1, i + 1])

        c, s = bilinear(c2), bilinear(s2)
    a = 0.5 * np.arctan2(s, c)
    core = np.hypot(c, s) < CORE_NORM
    if core.any():  # inside a defect's core: the nearest node's angle, not noise
        ni = np.where(fx[core] < 0.5, i[core], i[core] + 1)
        nj = np.where(fy[core] < 0.5, j[core], j[core] + 1)
        a[core] = grid.angle_rad[nj, ni]
    return a.reshape(shape)


def _grid_defects(grid: Grid) -> tuple[Defect, ...]:
    """Cells round which the doubled angle winds by +-2 pi (charge +-1/2 each)."""
    d = 2 * grid.angle_rad

    def step(a, b):  # the doubled-angle change from a to b, wrapped to (-pi, pi]
        return np.mod(b - a + np.pi, 2 * np.pi) - np.pi

    a00, a10, a11, a01 = d[:-1, :-1], d[:-1, 1:], d[1:, 1:], d[1:, :-1]
    winding = step(a00, a10) + step(a10, a11) + step(a11, a01) + step(a01, a00)
    turns = np.rint(winding / (2 * np.pi)).astype(int)
    jj, ii = np.nonzero(turns)
    xc = 0.5 * (grid.xs[ii] + grid.xs[ii + 1])
    yc = 0.5 * (grid.ys[jj] + grid.ys[jj + 1])
    return tuple(Defect(float(x), float(y), 0.5 * float(t)) for x, y, t in zip(xc, yc, turns[jj, ii]))


def parse_director(spec: str, *, center_mm=(0.0, 0.0), dpi: float | None = None) -> DirectorField:
    """The field named by ``--director`` text.

    ``x`` | ``uniform:DEG`` | ``azimuthal`` | ``radial`` | ``spiral:DEG`` | a ``.csv``
    grid | a ``.png``/``.tif`` 16-bit angle image (``dpi`` required).

    >>> parse_director("spiral:30").spiral_angle_rad == math.radians(30)
    True
    >>> parse_director("azimuthal", center_mm=(1, 2)).defects[0].as_dict()
    {'x_mm': 1.0, 'y_mm': 2.0, 'charge': 1.0}
    """
    if isinstance(spec, DirectorField):
        return spec
    if not isinstance(spec, str) or not spec.strip():
        raise GeometryError(f"director={spec!r} must be x, azimuthal, radial, spiral:ANGLE or a "
                            "file (.csv grid, 16-bit .png/.tif image)")
    text = spec.strip()
    low = text.lower()
    if low in ("x", "uniform"):
        return DirectorField.uniform(0.0)
    if low in ("azimuthal", "radial"):
        return DirectorField(low, center_mm=tuple(center_mm), source=low)
    for kind in ("spiral", "uniform"):
        if low.startswith(kind + ":"):
            try:
                angle = float(text.split(":", 1)[1])
            except ValueError:
                angle = math.nan
            if not (math.isfinite(angle) and -180 <= angle <= 180):
                raise GeometryError(f"director={spec!r}: the angle must be a number of degrees "
                                    "in [-180, 180]")
            if kind == "uniform":
                return DirectorField.uniform(angle)
            return DirectorField.spiral(angle, center_mm)
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".png", ".tif", ".tiff"):
        raise GeometryError(f"director={spec!r} must be x, azimuthal, radial, spiral:ANGLE or a "
                            "file (.csv grid, 16-bit .png/.tif image)")
    if not path.exists():
        raise FileFormatError(f"director={spec!r}: no such file")
    from maskgen.director.files import read_grid_csv, read_grid_image

    if suffix == ".csv":
        return DirectorField("grid", grid=read_grid_csv(path), source=str(path))
    if dpi is None:
        raise GeometryError(f"director={spec!r} is an image: give its resolution with --director-dpi "
                            "(dots per inch)")
    return DirectorField("grid", center_mm=tuple(center_mm),
                         grid=read_grid_image(path, dpi, center_mm), source=str(path))


def field_from_metadata(meta: dict | None) -> DirectorField | None:
    """The analytic field a file's metadata ``director`` entry records (None for a
    uniform director or a grid, whose samples the metadata does not carry)."""
    if not isinstance(meta, dict) or not isinstance(meta.get("director"), dict):
        return None
    d = meta["director"]
    kind = d.get("kind")
    if kind not in ("azimuthal", "radial", "spiral"):
        return None
    try:
        centre = tuple(float(v) for v in d.get("center_mm", (0.0, 0.0)))
        angle = float(d.get("angle_deg", 0.0))
        return DirectorField(kind, center_mm=centre, angle_deg=angle)
    except (TypeError, ValueError, GeometryError):
        raise FileFormatError(f"director={d!r} in the metadata is not a director field") from None


def parse_center(text) -> tuple[float, float]:
    """``"X,Y"`` (mm) or a pair -> ``(x, y)`` finite floats."""
    try:
        parts = text.replace(";", ",").split(",") if isinstance(text, str) else list(text)
        x, y = (float(p) for p in parts)
    except (TypeError, ValueError):
        raise GeometryError(f"center={text!r} must be 'X,Y' in mm") from None
    if not (math.isfinite(x) and math.isfinite(y) and abs(x) <= 1e4 and abs(y) <= 1e4):
        raise GeometryError(f"center={text!r} must be two finite numbers in [-10000, 10000] mm")
    return x, y
