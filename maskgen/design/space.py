"""The unknowns of an inverse design: ``lam_par`` on a design grid, and the metric they give.

A design is ``lam_par(x) = W(x) p``: linear interpolation of the parameters ``p (n,)``
from design nodes to any reference point (a sparse matrix ``W``), with a fixed director
angle field ``phi(x)``.  Three node sets (:class:`Nodes`):

``faces``
    one value per mesh face (``W`` the face indicator);
``grid``
    the nodes of a square grid of spacing ``resolution`` mm covering the sheet, bilinear;
``radial``
    nodes at radii ``0, resolution, 2 resolution, ...``, linear in ``R = |x|`` (for the
    axisymmetric validations: a design of ``lam_par(R)`` only).

The metric of a face (docs/physics.md §1) ``abar = Q(phi) diag(lam^2, lam^(-2 nu)) Q^T``
is given either by the target lengths of its edges (``edges``, compatible across edges,
as :func:`maskgen.relax.metric.edge_lengths_metric`; ``lam`` and ``phi`` at the 3-point
Gauss-Legendre points of every edge) or at the face centroid (``centroid``, the only
choice for ``faces``).  :meth:`DesignSpace.pullback` is the chain rule from
``dJ/d abar_fc (F, 3)`` to ``dJ/dp (n,)``.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sp

from maskgen.errors import GeometryError
from maskgen.relax.metric import _GAUSS_S, _GAUSS_W, director_metric
from maskgen.relax.types import Mesh


class Nodes(str, enum.Enum):
    """Where the design's ``lam_par`` values live (module docstring)."""

    FACES = "faces"
    GRID = "grid"
    RADIAL = "radial"


def _metric_derivative(phi: np.ndarray, lam: np.ndarray, nu: float) -> np.ndarray:
    """``d abar / d lam_par (..., 2, 2)`` of ``Q diag(lam^2, lam^(-2 nu)) Q^T``."""
    c, s = np.cos(phi), np.sin(phi)
    along, across = 2 * lam, -2 * nu * lam ** (-2 * nu - 1)
    out = np.empty(np.shape(lam) + (2, 2))
    out[..., 0, 0] = along * c * c + across * s * s
    out[..., 1, 1] = along * s * s + across * c * c
    out[..., 0, 1] = out[..., 1, 0] = (along - across) * c * s
    return out


def _grid_weights(xy: np.ndarray, origin: np.ndarray, step: float, shape: tuple[int, int]):
    """Bilinear interpolation matrix ``(P, nx * ny)`` on a grid (node index ``i * ny + j``)."""
    nx, ny = shape
    u = np.clip((xy[:, 0] - origin[0]) / step, 0, nx - 1 - 1e-12)
    v = np.clip((xy[:, 1] - origin[1]) / step, 0, ny - 1 - 1e-12)
    i, j = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - i, v - j
    rows = np.repeat(np.arange(len(xy)), 4)
    cols = np.stack([i * ny + j, (i + 1) * ny + j, i * ny + j + 1, (i + 1) * ny + j + 1], 1)
    vals = np.stack([(1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv], 1)
    return sp.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(len(xy), nx * ny))


def _radial_weights(xy: np.ndarray, step: float, n: int):
    r = np.clip(np.hypot(xy[:, 0], xy[:, 1]) / step, 0, n - 1 - 1e-12)
    i = np.floor(r).astype(np.int64)
    f = r - i
    rows = np.repeat(np.arange(len(xy)), 2)
    cols = np.stack([i, i + 1], 1).ravel()
    vals = np.stack([1 - f, f], 1).ravel()
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(xy), n))


@dataclass(frozen=True, eq=False)
class DesignSpace:
    """Design parameters ``p`` (``lam_par`` at the nodes) -> target metric per face.

    Build with :func:`design_space`.  Attributes: ``mesh``; ``nodes`` (:class:`Nodes`);
    ``node_xy (n, 2)`` mm (radial: ``(R, 0)``); ``nu``; ``edges`` (bool: edge-length
    metric); ``neighbours (K, 2)`` pairs of adjacent nodes (smoothness);
    ``resolution`` mm (NaN for faces).
    """

    mesh: Mesh
    nodes: Nodes
    node_xy: np.ndarray
    nu: float
    edges: bool
    neighbours: np.ndarray
    resolution: float
    _phi: Callable = None                      # type: ignore[assignment]
    _w_centroid: sp.csr_matrix = None          # type: ignore[assignment]
    _w_edges: sp.csr_matrix = None             # type: ignore[assignment]
    _edge_data: tuple = None                   # type: ignore[assignment]

    @property
    def n_params(self) -> int:
        return len(self.node_xy)

    def lam_at(self, p: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """``lam_par`` interpolated at reference points ``xy (P, 2)`` mm."""
        return self._weights(np.asarray(xy, float)) @ np.asarray(p, float)

    def _weights(self, xy: np.ndarray) -> sp.csr_matrix:
        if self.nodes is Nodes.GRID:
            origin, step, shape = self._grid
            return _grid_weights(xy, origin, step, shape)
        if self.nodes is Nodes.RADIAL:
            return _radial_weights(xy, self.resolution, self.n_params)
        raise GeometryError("a per-face design has values only at the faces")

    @property
    def _grid(self):
        nx = int(np.unique(self.node_xy[:, 0]).size)
        ny = self.n_params // nx
        return self.node_xy[0], self.resolution, (nx, ny)

    def face_lam(self, p: np.ndarray) -> np.ndarray:
        """``lam_par`` at the face centroids ``(F,)``."""
        return self._w_centroid @ np.asarray(p, float)

    def metric(self, p: np.ndarray) -> np.ndarray:
        """Cartesian target metric ``abar (F, 2, 2)`` of the design ``p (n,)``."""
        return self._metric(np.asarray(p, float))[0]

    def _metric(self, p: np.ndarray):
        mesh = self.mesh
        cent = mesh.centroids()
        lam_c = self._w_centroid @ p
        if np.any(~(lam_c > 0)):
            raise GeometryError(f"lam_par must be > 0 on every face; got min {lam_c.min():g}")
        phi_c = self._phi(cent)
        abar = director_metric(phi_c, lam_c, lam_c ** -self.nu)
        if not self.edges:
            return abar, None
        inverse, vec, phi_q, e_inv = self._edge_data
        lam_q = (self._w_edges @ p).reshape(-1, 3)
        g = director_metric(phi_q, lam_q, lam_q ** -self.nu)               # (E, 3, 2, 2)
        sq = np.einsum("ea,eqab,eb->eq", vec, g, vec)
        length = np.sqrt(sq) @ _GAUSS_W
        l2 = (length ** 2)[inverse].reshape(-1, 3)                         # 01, 12, 20
        abar_e = np.empty((mesh.n_faces, 2, 2))
        abar_e[:, 0, 0], abar_e[:, 1, 1] = l2[:, 0], l2[:, 2]
        abar_e[:, 0, 1] = abar_e[:, 1, 0] = 0.5 * (l2[:, 0] + l2[:, 2] - l2[:, 1])
        det = abar_e[:, 0, 0] * abar_e[:, 1, 1] - abar_e[:, 0, 1] ** 2
        ok = det > 1e-12 * np.square(l2.max(axis=1))
        abar[ok] = np.einsum("fba,fbc,fcd->fad", e_inv, abar_e, e_inv)[ok]
        return abar, (ok, lam_q, phi_q, sq, length)

    def pullback(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``dJ/dp (n,)`` from ``q = dJ/d abar_fc (F, 3)`` (components a11, a12, a22)."""
        p = np.asarray(p, float)
        _, state = self._metric(p)
        cent = self.mesh.centroids()
        lam_c = self._w_centroid @ p
        dc = _metric_derivative(self._phi(cent), lam_c, self.nu)
        per_face = q[:, 0] * dc[:, 0, 0] + q[:, 1] * dc[:, 0, 1] + q[:, 2] * dc[:, 1, 1]
        if not self.edges:
            return self._w_centroid.T @ per_face
        ok, lam_q, phi_q, sq, length = state
        inverse, vec, _, e_inv = self._edge_data
        grad = self._w_centroid.T @ np.where(ok, 0.0, per_face)
        # dJ/d abar (symmetric matrix G) -> in the edge basis Ge = E^-1 G E^-T.
        gm = np.empty((len(q), 2, 2))
        gm[:, 0, 0], gm[:, 1, 1] = q[:, 0], q[:, 2]
        gm[:, 0, 1] = gm[:, 1, 0] = 0.5 * q[:, 1]
        ge = np.einsum("fab,fbc,fdc->fad", e_inv, gm, e_inv)
        dl2 = np.stack([ge[:, 0, 0] + ge[:, 0, 1], -ge[:, 0, 1], ge[:, 1, 1] + ge[:, 0, 1]], 1)
        dl2 = dl2 * ok[:, None]
        d_len2 = np.bincount(inverse, dl2.ravel(), len(length))
        d_len = 2 * length * d_len2
        dg = _metric_derivative(phi_q, lam_q, self.nu)
        dsq = np.einsum("ea,eqab,eb->eq", vec, dg, vec)
        d_lam_q = d_len[:, None] * _GAUSS_W[None, :] * dsq / (2 * np.sqrt(sq))
        return grad + self._w_edges.T @ d_lam_q.ravel()

    def smoothness(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``R = mean over neighbour pairs of (p_i - p_j)^2`` and its gradient ``(n,)``."""
        if len(self.neighbours) == 0:
            return 0.0, np.zeros_like(p)
        i, j = self.neighbours[:, 0], self.neighbours[:, 1]
        d = p[i] - p[j]
        k = len(d)
        grad = np.bincount(i, 2 * d / k, len(p)) - np.bincount(j, 2 * d / k, len(p))
        return float(np.mean(d * d)), grad


def director_angle(kind: str) -> Callable[[np.ndarray], np.ndarray]:
    """Director angle field ``phi(xy (..., 2) mm) -> (...) rad``.

    ``x`` (monodomain) and ``azimuthal`` (about the origin) here; any other text goes to
    :func:`maskgen.director.parse_director` (radial, spiral:DEG, grids), if installed.
    """
    if kind in ("x", "uniform"):
        return lambda xy: np.zeros(np.shape(xy)[:-1])
    if kind == "azimuthal":
        return lambda xy: np.arctan2(xy[..., 1], xy[..., 0]) + math.pi / 2
    try:
        from maskgen.director import parse_director
    except ImportError:
        raise GeometryError(f"director={kind!r} must be 'x' or 'azimuthal'") from None
    field = parse_director(kind)

    def angle(xy):
        xy = np.asarray(xy, dtype=float)
        return np.asarray(field.angle_rad(xy.reshape(-1, 2))).reshape(xy.shape[:-1])
    return angle


def design_space(mesh: Mesh, *, phi: Callable[[np.ndarray], np.ndarray], nu: float = 0.5,
                 nodes: Nodes | str = Nodes.GRID, resolution: float | None = None,
                 edges: bool | None = None) -> DesignSpace:
    """The design space of ``mesh`` (see the module docstring).

    Parameters
    ----------
    mesh : Mesh
        Reference sheet, mm.
    phi : callable
        Director angle ``xy (..., 2) mm -> (...) rad`` (:func:`director_angle`).
    nu : float
        ``lam_perp = lam_par^(-nu)`` (>= 0).
    nodes : {"grid", "radial", "faces"}
    resolution : float, optional
        Node spacing, mm (> 0; grid/radial).  Default: twice the mean edge length.
    edges : bool, optional
        Edge-length metric (default: True except for ``faces``).

    Raises
    ------
    GeometryError
        Bad ``nu``, ``resolution``, or ``edges=True`` with per-face values.
    """
    try:
        nodes = Nodes(nodes)
    except ValueError:
        raise GeometryError(f"nodes={nodes!r} must be 'grid', 'radial' or 'faces'") from None
    if not (isinstance(nu, (int, float)) and math.isfinite(nu) and nu >= 0):
        raise GeometryError(f"nu={nu!r} must be a finite number >= 0")
    edges = (nodes is not Nodes.FACES) if edges is None else bool(edges)
    if edges and nodes is Nodes.FACES:
        raise GeometryError("a per-face design has no values on the edges: use edges=False")
    pts, faces = mesh.points, mesh.faces
    cent = mesh.centroids()
    a, b = faces.ravel(), faces[:, [1, 2, 0]].ravel()
    n = len(pts)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    mean_edge = float(np.mean(np.linalg.norm(pts[b[first]] - pts[a[first]], axis=1)))
    if nodes is Nodes.FACES:
        node_xy = cent
        w_c = sp.identity(mesh.n_faces, format="csr")
        # Faces sharing an edge are neighbours.
        owner = np.repeat(np.arange(mesh.n_faces), 3)
        order = np.argsort(inverse, kind="stable")
        ids = inverse[order]
        pair = np.flatnonzero(ids[1:] == ids[:-1])
        neighbours = np.stack([owner[order][pair], owner[order][pair + 1]], 1)
        resolution = float("nan")
    else:
        resolution = 2 * mean_edge if resolution is None else float(resolution)
        if not (math.isfinite(resolution) and resolution > 0):
            raise GeometryError(f"resolution={resolution!r} must be a length in mm > 0")
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if nodes is Nodes.GRID:
            nx = max(2, math.ceil((hi[0] - lo[0]) / resolution - 1e-9) + 1)
            ny = max(2, math.ceil((hi[1] - lo[1]) / resolution - 1e-9) + 1)
            gx = lo[0] + resolution * np.arange(nx) - 0.5 * ((nx - 1) * resolution - (hi[0] - lo[0]))
            gy = lo[1] + resolution * np.arange(ny) - 0.5 * ((ny - 1) * resolution - (hi[1] - lo[1]))
            node_xy = np.column_stack([np.repeat(gx, ny), np.tile(gy, nx)])
            idx = np.arange(nx * ny).reshape(nx, ny)
            neighbours = np.concatenate([np.stack([idx[:-1].ravel(), idx[1:].ravel()], 1),
                                         np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1)])
            w_c = _grid_weights(cent, node_xy[0], resolution, (nx, ny))
        else:
            r_max = float(np.hypot(pts[:, 0], pts[:, 1]).max())
            count = max(2, math.ceil(r_max / resolution - 1e-9) + 1)
            node_xy = np.column_stack([resolution * np.arange(count), np.zeros(count)])
            neighbours = np.stack([np.arange(count - 1), np.arange(1, count)], 1)
            w_c = _radial_weights(cent, resolution, count)
        # Nodes no face touches would be free: tie them through the smoothness only;
        # they do not change the metric, so their gradient is zero (L-BFGS-B keeps them).
    space = DesignSpace(mesh=mesh, nodes=nodes, node_xy=node_xy, nu=float(nu), edges=edges,
                        neighbours=np.asarray(neighbours, np.int64), resolution=resolution,
                        _phi=phi, _w_centroid=w_c.tocsr())
    if edges:
        p0, q0 = pts[a[first]], pts[b[first]]
        vec = q0 - p0
        xq = (p0[:, None, :] + _GAUSS_S[None, :, None] * vec[:, None, :]).reshape(-1, 2)
        corners = pts[faces]
        basis = np.stack([corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]], -1)
        e_inv = np.linalg.inv(basis)
        object.__setattr__(space, "_w_edges", space._weights(xq).tocsr())
        object.__setattr__(space, "_edge_data",
                           (inverse, vec, phi(xq).reshape(-1, 3), e_inv))
    return space
