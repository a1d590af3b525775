"""Scenes for the shape preview: a design (on/off layout or grey-scale disk) turned
into what the relaxer needs -- a mesh, a target metric, a seed shape -- and the
measurements that say how well the relaxed shape matches theory.

Model only what the scene requires: every scene starts from its exact isometry where
one is known (the pyramid or saddle of docs/physics.md §3.3, the forward shape of a
disk, §4.2), which removes the slow descent and the inverted-tip minima
of the reference codes (§5.3); the ``isometry`` model returns that seed directly (the
t -> 0 limit) without any shell relaxation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Callable

import numpy as np

from maskgen.errors import MaskgenError
from maskgen.layout import Layout
from maskgen.relax import ShellEnergy, relax
from maskgen.relax.measure import (angle_defects, boundary_vertices, cone_semi_angle, fit_sphere,
                                   revolution_axis, revolution_profile, total_curvature_near)
from maskgen.relax.mesh import mesh_disk, mesh_layout
from maskgen.relax.metric import azimuthal_metric, onoff_metric
from maskgen.relax.types import Mesh, MetricField


class Quality(str, Enum):
    DRAFT = "draft"
    NORMAL = "normal"
    FINE = "fine"


#: quality -> (element size as a fraction of the scene length L, relative gradient tol)
PRESETS = {Quality.DRAFT: (1 / 8, 1e-6), Quality.NORMAL: (1 / 16, 1e-8), Quality.FINE: (1 / 32, 1e-9)}


class Model(str, Enum):
    SHELL = "shell"          # Newton relaxation of stretch + bend, seeded by the isometry
    ISOMETRY = "isometry"    # the exact isometry itself (t -> 0), no relaxation


@dataclass(frozen=True)
class Scene:
    """What the relaxer gets and how to judge its answer.

    ``length_mm`` is the scene's length L (half the sheet's smaller side, or the disk
    radius) that thickness and element size are measured against.
    """

    kind: str
    mesh: Mesh
    metric: MetricField
    seed: np.ndarray
    seed_name: str
    length_mm: float
    thickness_mm: float
    layout: Layout | None = None
    design: Any = None
    predictions: dict = field(default_factory=dict)
    start: np.ndarray | None = None  # where the relaxation starts (default: the seed)

    @property
    def start_name(self) -> str:
        return self.seed_name if self.start is None else f"{self.seed_name}, smoothed"


def _check_thickness(t: float, length: float) -> float:
    if not (isinstance(t, (int, float)) and math.isfinite(t) and 0 < t <= 0.5 * length):
        raise MaskgenError(f"thickness={t!r} mm must be in (0, {0.5 * length:g}] mm "
                           f"(up to half the scene length {length:g} mm)")
    return float(t)


def layout_scene(layout: Layout, *, thickness: float, element_size: float) -> Scene:
    """On/off layout: mesh conforming to every interface, refined at tips; pyramid or
    saddle seed where one exists (cone, anti-cone, array), else the flat sheet."""
    x0, y0, x1, y1 = layout.sheet.bounds
    length = 0.5 * min(x1 - x0, y1 - y0)
    if layout.name in ("cone", "anticone", "array"):
        p = layout.params
        length = 0.5 * min(p["width_mm"] / p.get("nx", 1), p["height_mm"] / p.get("ny", 1))
    t = _check_thickness(thickness, length)
    mesh = mesh_layout(layout, size=element_size)
    metric = onoff_metric(mesh, layout, t)
    start = None
    if layout.name in ("cone", "anticone", "array"):
        from maskgen.isometry import isometric_shape

        seed, name = isometric_shape(layout, mesh.points), (
            "pyramid" if layout.name != "anticone" else "saddle")
        if layout.name != "array":
            start = _smoothed(seed, mesh.points)
    else:
        seed, name = np.column_stack([mesh.points, np.zeros(len(mesh.points))]), "flat"
    return Scene("onoff", mesh, metric, seed, name, length, t, layout=layout,
                 predictions=dict(layout.predictions), start=start)


def _smoothed(seed: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The isometry's height refitted as ``r (a0 + a2 cos 2 phi)`` about the tip.

    The folds of the pyramid/saddle are what Newton spends its iterations unfolding;
    this smooth cone (or two-lobed saddle) of the same amplitude starts past them
    (measured: anti-cone 234 -> 98 iterations, cone 44 -> 33, same final energy).
    """
    r = np.hypot(reference[:, 0], reference[:, 1])
    phi = np.arctan2(reference[:, 1], reference[:, 0])
    basis = np.column_stack([r, r * np.cos(2 * phi)])
    coef, *_ = np.linalg.lstsq(basis, seed[:, 2], rcond=None)
    return np.column_stack([seed[:, 0], seed[:, 1], basis @ coef])


def disk_scene(design, *, thickness: float, element_size: float,
               lambda_at: Callable | None = None, quadrature: str = "centroid") -> Scene:
    """Grey-scale disk: graded disk/annulus mesh, azimuthal metric, forward-shape seed."""
    length = design.radius
    t = _check_thickness(thickness, length)
    lam = lambda_at or design.lambda_at
    mesh = mesh_disk(design.radius, hole=design.hole, size=element_size,
                     center_size=element_size / 3 if design.hole == 0 else None)
    metric = azimuthal_metric(mesh, lam, design.nu, t, quadrature=quadrature)
    shape = design.predicted_shape()
    R = np.hypot(mesh.points[:, 0], mesh.points[:, 1])
    psi = np.interp(R, shape.R_mm, shape.psi_mm)
    z = np.interp(R, shape.R_mm, np.nan_to_num(shape.z_mm, nan=float(np.nanmax(shape.z_mm))))
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(R > 0, psi / np.where(R > 0, R, 1), 0.0)
    seed = np.column_stack([mesh.points * scale[:, None], -z])
    return Scene("disk", mesh, metric, seed, "forward isometry", length, t, design=design,
                 predictions={"rim_radius_mm": design.rim_radius, "height_mm": design.height})


@dataclass(frozen=True)
class Preview:
    """A scene's answer: final positions, which model gave them, and the solver result."""

    scene: Scene
    x: np.ndarray
    model: Model
    result: Any  # RelaxResult, or None for the isometry model
    stretch_energy: float
    bend_energy: float
    energy_density: np.ndarray  # (N,) per-vertex, mu * mm (energy per reference area)


def run_preview(scene: Scene, *, model: Model = Model.SHELL, tol: float = 1e-8,
                max_iter: int = 300, seed: int = 0, callback=None) -> Preview:
    energy = ShellEnergy(scene.mesh, scene.metric)
    if model is Model.ISOMETRY:
        x, result = scene.seed, None
    else:
        start = scene.seed if scene.start is None else scene.start
        result = relax(energy, start, tol=tol, max_iter=max_iter, seed=seed, callback=callback)
        x = result.x
    parts = energy.parts(x)
    faces = scene.mesh.faces
    area = np.abs(scene.mesh.face_areas())
    dens = (parts.stretch_density + parts.bend_density)
    n = scene.mesh.n_vertices
    per_vertex = (np.bincount(faces.ravel(), weights=np.repeat(dens * area, 3), minlength=n)
                  / np.maximum(np.bincount(faces.ravel(), weights=np.repeat(area, 3), minlength=n), 1e-300))
    return Preview(scene, x, model, result, float(parts.stretch), float(parts.bend), per_vertex)


def _dihedral_max_deg(x: np.ndarray, faces: np.ndarray, keep_vertex: np.ndarray) -> float:
    """Largest dihedral (fold) angle, deg, over interior edges whose ends are both kept."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    fid = np.tile(np.arange(len(faces)), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, fid = key[order], fid[order]
    same = np.all(key[1:] == key[:-1], axis=1)
    f1, f2, edges = fid[:-1][same], fid[1:][same], key[:-1][same]
    p = x[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    ok = keep_vertex[edges[:, 0]] & keep_vertex[edges[:, 1]]
    if not ok.any():
        return 0.0
    cosang = np.clip(np.einsum("ij,ij->i", n[f1[ok]], n[f2[ok]]), -1, 1)
    return float(np.degrees(np.arccos(cosang)).max())


def measure(preview: Preview) -> dict:
    """Measured shape quantities against the scene's theory (lengths mm, angles deg)."""
    s, x, mesh = preview.scene, preview.x, preview.scene.mesh
    out: dict[str, Any] = {}
    if s.kind == "onoff":
        lay = s.layout
        tips = lay.tips
        pts = np.array([[t.x_mm, t.y_mm] for t in tips]) if tips else np.zeros((0, 2))
        radius = 0.3 * s.length_mm
        if len(pts) > 1:
            d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            radius = min(radius, 0.45 * float(d.min()))
        out["tip_radius_mm"] = radius
        defect, _ = angle_defects(x, mesh.faces)  # once for all tips
        out["tips"] = [{"x_mm": t.x_mm, "y_mm": t.y_mm, "predicted_deg": math.degrees(t.angle_rad),
                        "measured_deg": math.degrees(total_curvature_near(
                            x, mesh, (t.x_mm, t.y_mm), radius, defect))}
                       for t in tips]
        far = np.ones(mesh.n_vertices, bool)
        for p in pts:
            far &= np.hypot(*(mesh.points - p).T) > max(radius, 3 * s.thickness_mm)
        far &= ~boundary_vertices(mesh.faces, mesh.n_vertices)
        out["max_fold_angle_deg_away_from_tips"] = _dihedral_max_deg(x, mesh.faces, far)
        if lay.name in ("cone", "anticone"):
            x0, y0, x1, y1 = lay.sheet.bounds
            corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
            idx = [int(np.argmin(np.hypot(*(mesh.points - c).T))) for c in corners]
            tip = int(np.argmin(np.hypot(*mesh.points.T)))
            c = x[idx].mean(0)
            _, _, vt = np.linalg.svd(x[idx] - c)
            normal = vt[2]
            h = float((x[tip] - c) @ normal)
            key = "pyramid_height_mm" if lay.name == "cone" else None
            if key:
                ref = np.asarray(s.seed[idx]).mean(0)
                pred_sign = np.sign((s.seed[tip] - ref) @ normal) or 1.0
                out["apex_height_mm"] = abs(h) * (1.0 if np.sign(h) == pred_sign else -1.0)
                out["apex_height_predicted_mm"] = float(lay.predictions["pyramid_height_mm"])
                out["apex_height_relative_error"] = out["apex_height_mm"] / out["apex_height_predicted_mm"] - 1
                # the far field: mean height over the corners of the ring 0.4 l .. 0.6 l
                # from the tip (the tip itself is blunted over a length ~ t)
                r = np.hypot(*mesh.points.T)
                ring = (r > 0.4 * s.length_mm) & (r < 0.6 * s.length_mm)
                out["far_field_height_mm"] = float(abs(((x[ring] - c) @ normal).mean()))
    else:
        d = s.design
        R = np.hypot(*mesh.points.T)
        out_r = d.radius
        kind = d.kind
        if kind == "cone" or (kind == "profile" and False):
            sel = np.hypot(*mesh.centroids().T)
            sel = (sel > 0.3 * out_r) & (sel < 0.8 * out_r)
            alpha, axis = cone_semi_angle(x, mesh.faces, sel)
            out["cone_semi_angle_deg"] = math.degrees(alpha)
            out["cone_semi_angle_predicted_deg"] = math.degrees(math.asin(min(1.0, d.target.sin_alpha)))
            tip = int(np.argmin(R))
            rim = R > 0.98 * out_r
            out["apex_height_mm"] = float(abs((x[tip] - x[rim].mean(0)) @ axis))
            out["apex_height_predicted_mm"] = float(d.height)
        if kind == "sphere":
            sel = R < 0.95 * out_r
            _, radius, rms = fit_sphere(x[sel])
            out["sphere_radius_mm"] = radius
            out["sphere_radius_predicted_mm"] = float(d.target.curvature_radius)
            out["sphere_fit_rms_mm"] = rms
        point, axis = revolution_axis(x, mesh.points)
        psi, z = revolution_profile(x, point, axis)
        target = np.asarray(d.lambda_at(np.clip(R, d.hole, d.radius))) * R
        err = psi - target
        out["profile_error_max_mm"] = float(np.max(np.abs(err)))
        out["profile_error_rms_mm"] = float(np.sqrt(np.mean(err**2)))
        out["profile_error_relative"] = out["profile_error_max_mm"] / out_r
        if kind == "cylinder":
            sel = R > d.hole + 0.1 * (d.radius - d.hole)
            out["cylinder_radius_mm"] = float(np.mean(psi[sel]))
            out["cylinder_radius_predicted_mm"] = float(d.target.inner_radius)
    defect, _ = angle_defects(x, mesh.faces)
    out["total_gauss_curvature_deg"] = float(np.degrees(np.nansum(defect)))
    return out
