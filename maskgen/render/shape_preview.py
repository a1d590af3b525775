"""Shaded preview of a relaxed sheet coloured by Gauss curvature (like the paper's figures)."""
from __future__ import annotations

import io

import numpy as np


def shape_png(x: np.ndarray, faces: np.ndarray, gauss_vertex: np.ndarray, *, title: str = "",
              dpi: int = 110) -> bytes:
    """PNG bytes: a 3D view of the faces, coloured by the mean Gauss curvature of their
    vertices (diverging map, symmetric limits at the 98th percentile), with light shading."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    k = np.nan_to_num(gauss_vertex[faces].mean(axis=1), nan=0.0)
    lim = float(np.percentile(np.abs(k), 98)) or 1.0
    norm = colors.Normalize(-lim, lim)
    rgba = cm.coolwarm(norm(k))
    p = x[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    light = np.array([0.3, -0.4, 0.87])
    shade = 0.55 + 0.45 * np.abs(n @ (light / np.linalg.norm(light)))
    rgba[:, :3] *= shade[:, None]
    fig = plt.figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot(projection="3d")
    ax.add_collection3d(Poly3DCollection(p, facecolors=rgba, edgecolors="none"))
    lo, hi = x.min(0), x.max(0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=28, azim=-55)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    sm = cm.ScalarMappable(norm=norm, cmap=cm.coolwarm)
    fig.colorbar(sm, ax=ax, shrink=0.6, label="Gauss curvature K (1/mm²)")
    ax.set_title(title, fontsize=9)
    out = io.BytesIO()
    fig.savefig(out, format="png", dpi=dpi)
    plt.close(fig)
    return out.getvalue()
