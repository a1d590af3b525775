"""From a design request (target, sheet, director, calibration) to a ready problem.

:func:`make_target` turns a target name or file into a :class:`HeightTarget`;
:func:`build_problem` meshes the sheet, builds the design space and the starting
design.  Everything is a pure function of the values (no files written).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from maskgen.design import objective
from maskgen.design.objective import HeightTarget
from maskgen.design.optimize import DesignProblem
from maskgen.design.space import DesignSpace, Nodes, design_space, director_angle
from maskgen.errors import DesignError, FileFormatError
from maskgen.relax.types import Mesh

#: Named analytic targets.
TARGETS = ("bump", "ridge", "saddle", "dimples", "sphere", "cone")


def _value(values: Mapping[str, Any], key: str, default: float) -> float:
    v = values.get(key)
    return float(default if v is None else v)


def make_target(values: Mapping[str, Any]) -> HeightTarget:
    """The target of ``values["target"]`` (a name of :data:`TARGETS`, a .png or a .csv).

    Lengths default to fractions of the sheet width ``size`` (mm): bump and ridge
    ``width = size / 2``, ``height = width / 10``; dimples ``pitch = size / max(n)``,
    ``depth = pitch / 10``; saddle ``curvature_radius = 2 size``; sphere ``size``;
    cone ``half_angle = 70`` deg.
    """
    name = str(values["target"])
    size = float(values["size"])
    half = size / 2
    if name in ("bump", "ridge"):
        width = _value(values, "width", size / 2)
        make = objective.bump if name == "bump" else objective.ridge
        return make(height=_value(values, "height", width / 10), width=width)
    if name == "dimples":
        counts = str(values.get("counts") or "2x2").lower().split("x")
        try:
            nx, ny = (int(c) for c in counts)
        except ValueError:
            raise DesignError(f"dimples counts={values.get('counts')!r} must be NXxNY, e.g. 2x2") from None
        pitch = _value(values, "pitch", size / max(nx, ny))
        return objective.dimples(nx=nx, ny=ny, pitch=pitch, depth=_value(values, "depth", pitch / 10))
    if name == "saddle":
        return objective.saddle(curvature_radius=_value(values, "curvature_radius", 2 * size),
                                extent=half)
    if name == "sphere":
        return objective.sphere(curvature_radius=_value(values, "curvature_radius", size),
                                extent=half)
    if name == "cone":
        return objective.cone(half_angle_deg=_value(values, "half_angle", 70.0), extent=half)
    path = Path(name)
    suffix = path.suffix.lower()
    if suffix not in (".png", ".csv"):
        raise DesignError(f"target={name!r} must be one of {', '.join(TARGETS)}, a 16-bit height "
                          "PNG or a CSV grid x_mm,y_mm,z_mm")
    if not path.exists():
        raise FileFormatError(f"target={name!r}: no such file")
    return read_png_target(path, values.get("height_scale")) if suffix == ".png" \
        else read_csv_target(path)


def read_png_target(path: Path, height_scale: float | None) -> HeightTarget:
    """A grey height map: full scale (65535 or 255) is ``height_scale`` mm; pixel size
    from the PNG's DPI."""
    from PIL import Image

    if height_scale is None or not (math.isfinite(float(height_scale)) and float(height_scale) > 0):
        raise DesignError(f"height_scale={height_scale!r}: a PNG target needs --height-scale MM > 0 "
                          "(the height of full-scale white)")
    with Image.open(path) as im:
        dpi = im.info.get("dpi")
        data = np.asarray(im.convert("I") if im.mode not in ("I;16", "I") else im, dtype=np.float64)
    if not dpi or not all(d > 0 for d in dpi):
        raise FileFormatError(f"{path}: the PNG has no DPI (pHYs): its pixel size is unknown")
    full = 65535.0 if data.max() > 255 else 255.0
    pixel = 25.4 / float(dpi[0])
    ny, nx = data.shape
    xs = (np.arange(nx) + 0.5) * pixel
    ys = (np.arange(ny) + 0.5) * pixel
    z = data[::-1] / full * float(height_scale)               # image rows are top-down
    return objective.grid_target(path.name, xs, ys, z)


def read_csv_target(path: Path) -> HeightTarget:
    """A CSV of ``x_mm,y_mm,z_mm`` rows on a regular grid (header line optional)."""
    rows = []
    with open(path, newline="", encoding="utf-8") as fh:
        for k, row in enumerate(csv.reader(fh)):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                rows.append([float(v) for v in row[:3]])
            except ValueError:
                if k == 0:
                    continue
                raise FileFormatError(f"{path}:{k + 1}: expected x_mm,y_mm,z_mm numbers") from None
    arr = np.asarray(rows, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise FileFormatError(f"{path}: expected rows x_mm,y_mm,z_mm")
    xs, ys = np.unique(arr[:, 0]), np.unique(arr[:, 1])
    if len(xs) * len(ys) != len(arr):
        raise FileFormatError(f"{path}: {len(arr)} rows do not fill a {len(xs)} x {len(ys)} grid")
    z = np.full((len(ys), len(xs)), np.nan)
    z[np.searchsorted(ys, arr[:, 1]), np.searchsorted(xs, arr[:, 0])] = arr[:, 2]
    return objective.grid_target(path.name, xs, ys, z)


def make_mesh(shape: str, size: float, mesh_size: float) -> Mesh:
    """A square sheet of side ``size`` or a disk of diameter ``size``, centred, mm."""
    from shapely.geometry import box

    from maskgen.relax.mesh import mesh_disk, mesh_polygon

    if shape == "disk":
        return mesh_disk(size / 2, size=mesh_size)
    if shape == "square":
        return mesh_polygon(box(-size / 2, -size / 2, size / 2, size / 2), size=mesh_size)
    raise DesignError(f"sheet={shape!r} must be 'square' or 'disk'")


@dataclass(frozen=True, eq=False)
class DesignSetup:
    """A ready design: ``problem``, ``space``, ``target``, ``p0``, ``bounds`` and the
    resolved ``values`` (every default filled in, for the report)."""

    problem: DesignProblem
    space: DesignSpace
    target: HeightTarget
    p0: np.ndarray
    bounds: tuple[float, float]
    values: dict


def build_problem(values: Mapping[str, Any], lambda_range: tuple[float, float]) -> DesignSetup:
    """Mesh, design space, target, start and bounds from ``values``.

    Keys: ``target``, ``size`` (sheet width mm), ``sheet`` (square/disk; default disk
    for a non-uniform director), ``director`` (x, azimuthal, or what maskgen.director
    parses), ``thickness`` (default ``0.01 size``), ``mesh_size`` (default
    ``size / 16``), ``nodes`` (grid/radial/faces), ``design_resolution`` (default
    ``size / 5``), ``smoothness``, ``nu``, and the target's own lengths.  ``lambda_range``
    bounds the design (the calibration's deliverable range, capped at 1: contraction).

    The start: uniform mid-range ``lam_par`` for a non-uniform director (a cone on an
    azimuthal disk); on a uniform one a flat sheet has no first-order response out of
    plane, so the start is lighter where the target is far from its base
    (``lam = lo + (hi - lo) (0.5 + 0.33 |h| / H)``, more area there: it bulges).
    """
    v = dict(values)
    size = float(v["size"])
    if not (math.isfinite(size) and size > 0):
        raise DesignError(f"size={size!r} must be a length in mm > 0")
    director = str(v.get("director") or "x")
    uniform = director in ("x", "uniform")
    v["sheet"] = v.get("sheet") or ("square" if uniform else "disk")
    v["thickness"] = float(v.get("thickness") or 0.01 * size)
    v["mesh_size"] = float(v.get("mesh_size") or size / 16)
    v["nodes"] = Nodes(v.get("nodes") or "grid").value
    v["design_resolution"] = (None if v["nodes"] == "faces"
                              else float(v.get("design_resolution") or size / 5))
    v["smoothness"] = float(v.get("smoothness") or 0.0)
    v["nu"] = float(0.5 if v.get("nu") is None else v["nu"])
    if v["mesh_size"] <= 0 or v["mesh_size"] > size / 2:
        raise DesignError(f"mesh_size={v['mesh_size']!r} must be in (0, size/2 = {size / 2:g}] mm")
    if size / v["mesh_size"] > 200:
        raise DesignError(f"mesh_size={v['mesh_size']!r} gives over 200 elements across the sheet; "
                          "inverse design relaxes the sheet once per step: use a coarser mesh")
    target = make_target(v)
    mesh = make_mesh(v["sheet"], size, v["mesh_size"])
    space = design_space(mesh, phi=director_angle(director), nu=v["nu"], nodes=v["nodes"],
                         resolution=v["design_resolution"])
    lo, hi = float(lambda_range[0]), min(float(lambda_range[1]), 1.0)
    if not lo < hi:
        raise DesignError(f"the calibration delivers lambda_par in [{lo:g}, {hi:g}]: no range to design in")
    p0 = _start(space, target, uniform, lo, hi)
    problem = DesignProblem(space, target, thickness=v["thickness"], smoothness=v["smoothness"])
    return DesignSetup(problem, space, target, p0, (lo, hi), v)


def _start(space: DesignSpace, target: HeightTarget, uniform: bool, lo: float, hi: float):
    if uniform:
        h = np.abs(target(space.node_xy)[0]) / max(target.height, 1e-300)
        return lo + (hi - lo) * (0.5 + 0.33 * np.clip(h, 0, 1))
    return np.full(space.n_params, 0.5 * (lo + hi))


def coarse_to_fine(setup: DesignSetup, max_levels: int = 3) -> tuple[list[DesignProblem], np.ndarray]:
    """The problems of a coarse-to-fine design (:func:`maskgen.design.optimize.
    optimise_coarse_to_fine`) and the start on the coarsest: grids of spacing
    ``r 2^k`` (``r`` the design resolution), ``k = L-1 .. 0``, as many as keep the
    spacing within half the sheet (``size / 2``, at least 3 x 3 nodes), at most
    ``max_levels``.  Radial and per-face designs, and a resolution already that coarse,
    give the one problem of ``setup``."""
    v = setup.values
    if setup.space.nodes is not Nodes.GRID:
        return [setup.problem], setup.p0
    r, size = float(v["design_resolution"]), float(v["size"])
    count = 1
    while count < max_levels and r * 2 ** count <= size / 2 + 1e-9:
        count += 1
    problems = []
    for k in range(count - 1, 0, -1):
        space = design_space(setup.space.mesh, phi=director_angle(str(v.get("director") or "x")),
                             nu=v["nu"], nodes="grid", resolution=r * 2 ** k)
        problems.append(DesignProblem(space, setup.target, thickness=v["thickness"],
                                      smoothness=v["smoothness"]))
    problems.append(setup.problem)
    uniform = str(v.get("director") or "x") in ("x", "uniform")
    return problems, _start(problems[0].space, setup.target, uniform, *setup.bounds)
