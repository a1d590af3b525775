"""Static preview of a relaxed sheet: a shaded 3D view and a plan view of its curvature.

Two panels, matplotlib's object API on the Agg canvas (no pyplot state):

- left, the surface at equal aspect (a millimetre is as long along x, y and z), each
  face coloured by its height and shaded by a light from the upper left, so that a
  cone reads as a cone and not as a dome;
- right, the plan view (deformed x, y) coloured by Gauss curvature with a diverging
  map symmetric about zero (limits from :func:`maskgen.report.shape.gauss_limit`).

Few ticks per axis (at most four) so labels never run together; the title is wrapped,
never cut.
"""
from __future__ import annotations

import io
import textwrap

import numpy as np


def _director_ticks(x: np.ndarray, faces: np.ndarray, reference: np.ndarray, director) -> np.ndarray:
    """The director's line field (:mod:`maskgen.render.director_lines`) carried onto the
    plan view: each tick's ends mapped by the affine map of the reference face holding
    its centre (deformed x, y).  ``(K, 2, 2)`` mm."""
    import shapely

    from maskgen.render.director_lines import line_field_segments

    outline = shapely.MultiPolygon([shapely.Polygon(reference[f]) for f in faces]).buffer(0)
    segs = line_field_segments(director, outline)
    if len(segs) == 0:
        return segs
    from matplotlib.tri import Triangulation

    tri = Triangulation(reference[:, 0], reference[:, 1], faces)
    centre = segs.mean(axis=1)
    face = tri.get_trifinder()(centre[:, 0], centre[:, 1])
    segs, face = segs[face >= 0], face[face >= 0]
    p = reference[faces[face]]                                  # (K, 3, 2) reference corners
    q = x[faces[face]][:, :, :2]                                # (K, 3, 2) deformed x, y
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=-1)
    f = np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]], axis=-1)
    grad = f @ np.linalg.inv(e)                                 # plan-view deformation gradient
    return q[:, None, 0] + np.einsum("kij,kmj->kmi", grad, segs - p[:, None, 0])


def shape_png(x: np.ndarray, faces: np.ndarray, gauss_vertex: np.ndarray, *, title: str = "",
              dpi: int = 110, reference: np.ndarray | None = None, director=None) -> bytes:
    """PNG bytes of the two panels for ``x (N, 3)`` mm, ``faces (F, 3)`` and the
    per-vertex Gauss curvature ``gauss_vertex (N,)`` 1/mm^2 (NaN on the boundary).

    With ``reference (N, 2)`` mm and a patterned ``director``
    (:class:`maskgen.director.DirectorField`) the plan view carries the director as a
    faint line field, carried along by the deformation."""
    from matplotlib import cm, colors
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from maskgen.report.shape import gauss_limit

    x = np.asarray(x, float)
    faces = np.asarray(faces)
    p = x[faces]
    fig = Figure(figsize=(12.0, 5.4), dpi=dpi)
    FigureCanvasAgg(fig)
    lines = textwrap.wrap(title, 120) if title else []
    if lines:
        fig.text(0.5, 0.985, "\n".join(lines), ha="center", va="top", fontsize=10)
    top = 0.93 - 0.035 * len(lines)
    ax = fig.add_axes((0.03, 0.0, 0.54, top + 0.02), projection="3d")
    z_face = p[:, :, 2].mean(axis=1)
    z_norm = colors.Normalize(float(x[:, 2].min()), float(x[:, 2].max()) or 1.0)
    rgba = cm.viridis(z_norm(z_face))
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    light = np.array([-0.45, -0.35, 0.82])
    shade = 0.45 + 0.55 * np.abs(n @ (light / np.linalg.norm(light)))
    rgba[:, :3] *= shade[:, None]
    ax.add_collection3d(Poly3DCollection(p, facecolors=rgba, edgecolors=rgba, linewidths=0.2))
    lo, hi = x.min(axis=0), x.max(axis=0)
    extent = np.maximum(hi - lo, 0.02 * (hi - lo).max())
    pad = 0.02 * extent
    ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
    ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
    ax.set_zlim(lo[2] - pad[2], lo[2] + extent[2] + pad[2])
    ax.set_box_aspect(tuple(extent + 2 * pad), zoom=0.74)
    ax.view_init(elev=24, azim=-58)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.tick_params(labelsize=8, pad=1)
    ax.set_xlabel("x (mm)", fontsize=9, labelpad=2)
    ax.set_ylabel("y (mm)", fontsize=9, labelpad=2)
    ax.set_zlabel("z (mm)", fontsize=9, labelpad=4)
    ax.set_title("shape at equal aspect, coloured by height (yellow high)", fontsize=9, y=0.98)

    plan = fig.add_axes((0.6, 0.1, 0.3, top - 0.14))
    k = np.asarray(gauss_vertex, float)
    known = np.isfinite(k[faces])  # boundary vertices have no curvature: faces average the rest
    k_face = np.where(known, k[faces], 0.0).sum(axis=1) / np.maximum(known.sum(axis=1), 1)
    lim = gauss_limit(k_face)
    k_norm = colors.Normalize(-lim, lim)
    plan.tripcolor(x[:, 0], x[:, 1], faces, facecolors=k_face, cmap=cm.RdBu_r, norm=k_norm,
                   edgecolors="face", linewidth=0.1)
    if director is not None and reference is not None:
        from matplotlib.collections import LineCollection

        from maskgen.render.director_lines import COLOUR, OPACITY

        ticks = _director_ticks(x, faces, np.asarray(reference, float), director)
        plan.add_collection(LineCollection(ticks, colors=COLOUR, alpha=OPACITY, linewidths=0.6))
    plan.set_aspect("equal")
    plan.xaxis.set_major_locator(MaxNLocator(5))
    plan.yaxis.set_major_locator(MaxNLocator(5))
    plan.tick_params(labelsize=8)
    plan.set_xlabel("x (mm)", fontsize=9)
    plan.set_ylabel("y (mm)", fontsize=9)
    plan.set_title("plan view, coloured by Gauss curvature", fontsize=9)
    bar = fig.add_axes((0.92, 0.14, 0.013, top - 0.22))
    fig.colorbar(cm.ScalarMappable(norm=k_norm, cmap=cm.RdBu_r), cax=bar,
                 label=f"Gauss curvature K (1/mm²), saturated at ±{lim:.3g}")
    bar.yaxis.set_major_locator(MaxNLocator(5))
    bar.tick_params(labelsize=8)
    out = io.BytesIO()
    fig.savefig(out, format="png")
    return out.getvalue()
