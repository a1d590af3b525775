"""Edge flips that even out vertex valences: no rim vertex held by a single face.

A Delaunay mesh of a disk leaves *ears* on the rim (a boundary vertex with one face,
whose two free edges leave its bending curvature fixed by a single hinge angle) and a
few interior vertices of valence 8 or 4.  Both stay under subdivision (children keep
their parents' valences), and both carry the largest local error of the relaxed shape
(measured: the worst vertices of the sphere cap's discretisation error are rim ears,
and in the interior a valence-8 vertex).  Flipping the interior edge ``(a, b)`` shared
by faces ``(a, b, c)`` and ``(b, a, d)`` into ``(c, d)``::

        c                c
       / \\              /|\\
      a---b     ->     a | b
       \\ /              \\|/
        d                d

changes the valences of a, b (-1) and c, d (+1).  A flip is made when it lowers
``sum max(|valence - ideal| - 1, 0)^2`` (ideal 6 inside, 4 on the boundary; an ear
costs extra),
keeps both faces counter-clockwise and keeps every new angle above ``min_angle_deg``;
valences one from the ideal cost nothing, so only the 8s, 4s (and ears) are flipped.
"""
from __future__ import annotations

import math

import numpy as np

from maskgen.relax._mesh_conform import triangle_angles_deg
from maskgen.relax.types import Mesh

#: Penalty added to a boundary vertex left with a single face (an ear).
EAR_PENALTY = 4.0


def _cost(valence: int, boundary: bool) -> float:
    """Only valences two or more from the ideal cost anything: a Delaunay mesh's 5s and
    7s are left alone (flipping them too made the annulus's error larger)."""
    if boundary:
        # faces at a rim vertex = valence - 1; an ear has valence 2
        return max(abs(valence - 4) - 1, 0) ** 2 + (EAR_PENALTY if valence <= 2 else 0.0)
    return float(max(abs(valence - 6) - 1, 0) ** 2)


def _ccw(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
    return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))


def _min_angle(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
    out = 180.0
    for a, b, c in ((p, q, r), (q, r, p), (r, p, q)):
        u, v = b - a, c - a
        out = min(out, math.degrees(math.atan2(abs(u[0] * v[1] - u[1] * v[0]), float(u @ v))))
    return out


def even_valences(mesh: Mesh, *, min_angle_deg: float | None = None, passes: int = 4) -> Mesh:
    """``mesh`` with interior edges flipped to even out the valences (module docstring).

    Parameters
    ----------
    mesh : Mesh
        Counter-clockwise faces, no constraint edges inside (the flips ignore
        interfaces: use on disk meshes only).
    min_angle_deg : float, optional
        No flip makes an angle smaller than this (default: the mesh's smallest angle,
        so the worst angle never gets worse).
    passes : int
        Sweeps over the edges; each stops early when nothing changes.

    Returns
    -------
    Mesh
        Same vertices, same number of faces, ``region`` carried with the faces.
    """
    points, faces = mesh.points, mesh.faces.copy()
    if min_angle_deg is None:
        min_angle_deg = float(triangle_angles_deg(points, faces).min())
    n = mesh.n_vertices
    edge_faces: dict[tuple[int, int], list[int]] = {}
    for f, (i, j, k) in enumerate(faces.tolist()):
        for a, b in ((i, j), (j, k), (k, i)):
            edge_faces.setdefault((min(a, b), max(a, b)), []).append(f)
    valence = np.zeros(n, np.int64)           # edges at each vertex
    boundary = np.zeros(n, bool)
    for (a, b), fs in edge_faces.items():
        valence[a] += 1
        valence[b] += 1
        if len(fs) == 1:
            boundary[a] = boundary[b] = True

    def apex(f: int, a: int, b: int) -> int:
        return next(v for v in faces[f].tolist() if v != a and v != b)

    for _ in range(passes):
        changed = False
        for key in list(edge_faces):
            fs = edge_faces.get(key)
            if fs is None or len(fs) != 2:
                continue
            a, b = key
            f, g = fs
            c, d = apex(f, a, b), apex(g, a, b)
            if c == d or (min(c, d), max(c, d)) in edge_faces:
                continue
            before = sum(_cost(int(valence[v]), bool(boundary[v])) for v in (a, b, c, d))
            valence[[a, b]] -= 1
            valence[[c, d]] += 1
            after = sum(_cost(int(valence[v]), bool(boundary[v])) for v in (a, b, c, d))
            pa, pb, pc, pd = points[a], points[b], points[c], points[d]
            # the new faces (c, d, a)-side and (d, c, b)-side, oriented counter-clockwise
            t1, t2 = (a, d, c), (b, c, d)
            if _ccw(*points[list(t1)]) < 0:
                t1, t2 = (a, c, d), (b, d, c)
            ok = (after < before and _ccw(*points[list(t1)]) > 0 and _ccw(*points[list(t2)]) > 0
                  and min(_min_angle(pa, pd, pc), _min_angle(pb, pc, pd)) >= min_angle_deg)
            if not ok:
                valence[[a, b]] += 1
                valence[[c, d]] -= 1
                continue
            faces[f], faces[g] = t1, t2
            del edge_faces[key]
            edge_faces[(min(c, d), max(c, d))] = [f, g]
            for (u, w), face in (((a, c), f), ((a, d), f), ((b, c), g), ((b, d), g)):
                lst = edge_faces[(min(u, w), max(u, w))]
                lst[:] = [face if x in (f, g) else x for x in lst]
            changed = True
        if not changed:
            break
    angles = triangle_angles_deg(points, faces)
    return Mesh(points=points, faces=faces, region=mesh.region.copy(),
                min_angle_deg=float(angles.min()))
