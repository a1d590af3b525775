"""Per-face bending coefficients: ``W_bend = 1/2 theta^T K theta`` with K fixed at set-up.

Each face's discrete second fundamental form ``b`` is a fixed linear combination of
the dihedral angles ``theta_i`` of its three edges, so the bending energy of a face is
a constant quadratic form ``K (3, 3)`` in those angles.  Two constructions:

``QUADRATIC`` (default)
    ``b`` is the constant second fundamental form whose quadratic surface
    ``z = 1/2 u^T b u`` over the face's six-vertex stencil reproduces, to first order,
    the three dihedral angles (measured in the face's target metric).  Exact for
    quadratic surfaces on any triangulation, so it converges under refinement on
    irregular meshes too (the idea of MorphoShell's six-node quadratic patch fit,
    Duffy & Biggins, expressed through hinge angles).  A face with a
    free (boundary) edge has fewer than three angles: ``b`` is then the one of least
    bending energy that matches the angles it has (the free edge may rotate).
``MIDEDGE_AVERAGE``
    The mid-edge normal construction with the normal at each edge the bisector of
    the two face normals: ``b = 2 [[c0 + c1, c0], [c0, c0 + c2]]`` in the edge basis,
    ``c_i = hbar_i theta_i / 2`` (Grinspun et al., "Computing discrete shape
    operators on general meshes", 2006; libshell's MidedgeAverage).  Consistent only
    on meshes whose adjacent triangles pair into parallelograms (structured grids);
    kept for comparison with libshell.
"""
from __future__ import annotations

import enum

import numpy as np

from maskgen.relax._hinge import Topology

# Cartesian basis of symmetric 2 x 2 tensors: b = b11 B0 + b12 B1 + b22 B2.
_SYM_BASIS = np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 1.0], [1.0, 0.0]],
                       [[0.0, 0.0], [0.0, 1.0]]])
#: Faces whose angle-to-curvature map is worse conditioned than this are capped.
MAX_CONDITION = 1e6


class BendingModel(enum.Enum):
    """Discrete second fundamental form (see module docstring)."""

    QUADRATIC = "quadratic"
    MIDEDGE_AVERAGE = "midedge-average"


def material_form(abar_inv: np.ndarray, scale: np.ndarray, alpha: float,
                  beta: float) -> np.ndarray:
    """``S (F, 3, 3)``: ``scale [alpha tr(P)^2 + 2 beta tr(P^2)] = beta^T S beta / 2``.

    ``P = abar^-1 b`` with ``b = sum_m beta_m B_m`` in the basis ``B`` of
    ``(F, 3, 2, 2)`` (Cartesian: b11, b12, b22) and ``abar_inv (F, 2, 2)``.
    """
    d = np.einsum("fab,fmbc->fmac", abar_inv, _sym_basis_like(abar_inv))
    tr = np.einsum("fmaa->fm", d)
    trdd = np.einsum("fmab,fnba->fmn", d, d)
    return 2.0 * scale[:, None, None] * (alpha * tr[:, :, None] * tr[:, None, :] + 2 * beta * trdd)


def _sym_basis_like(m: np.ndarray) -> np.ndarray:
    return np.broadcast_to(_SYM_BASIS, (len(m), 3, 2, 2))


def _sqrtm_spd(a: np.ndarray) -> np.ndarray:
    """Symmetric square root of SPD ``(F, 2, 2)`` matrices (closed form)."""
    s = np.sqrt(a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0])
    t = np.sqrt(a[:, 0, 0] + a[:, 1, 1] + 2 * s)
    return (a + s[:, None, None] * np.eye(2)) / t[:, None, None]


def _gradient_2d(u: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Gradient (..., 2) of the linear interpolant of ``z (..., 3)`` on ``u (..., 3, 2)``."""
    e1, e2 = u[..., 1, :] - u[..., 0, :], u[..., 2, :] - u[..., 0, :]
    dz1, dz2 = z[..., 1] - z[..., 0], z[..., 2] - z[..., 0]
    det = e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0]
    # Solve [e1 e2]^T g = (dz1, dz2).
    gx = (dz1 * e2[..., 1] - dz2 * e1[..., 1]) / det
    gy = (dz2 * e1[..., 0] - dz1 * e2[..., 0]) / det
    return np.stack([gx, gy], axis=-1)


def angle_map(points: np.ndarray, abar: np.ndarray, topo: Topology) -> np.ndarray:
    """``L (F, 3, 3)``: first-order dihedral angles ``theta_i = L[i] . (b11, b12, b22)``.

    Row i is the angle at the edge opposite vertex i of a face, for the quadratic
    surface ``z = 1/2 u^T b u`` over the reference points, measured with the face's
    target metric ``abar (F, 2, 2)``; zero rows at free edges.  With ``P = abar^(1/2)``
    and the interpolated height gradients ``G`` of the hinge's two triangles,
    ``theta = e x P^-1 (G_B - G_A)`` with ``e`` the unit edge direction ``P d / |P d|``.
    """
    n_faces = len(abar)
    inner = topo.face_hinge >= 0
    hinge = np.maximum(topo.face_hinge, 0)
    if topo.n_hinges == 0:
        return np.zeros((n_faces, 3, 3))
    u = points[topo.hinges[hinge]]                              # (F, 3, 4, 2)
    u = u - u[:, :, :1]
    quad = 0.5 * np.stack([u[..., 0] ** 2, 2 * u[..., 0] * u[..., 1], u[..., 1] ** 2], -1)
    tri_a, tri_b = u[:, :, [0, 1, 2]], u[:, :, [1, 0, 3]]
    jump = (_gradient_2d(tri_b[:, :, None], np.moveaxis(quad[:, :, [1, 0, 3]], -1, 2))
            - _gradient_2d(tri_a[:, :, None], np.moveaxis(quad[:, :, [0, 1, 2]], -1, 2)))
    p = _sqrtm_spd(abar)
    p_inv = np.linalg.inv(p)
    tilt = np.einsum("fab,fimb->fima", p_inv, jump)             # (F, 3, m, 2)
    edge = np.einsum("fab,fib->fia", p, u[:, :, 1] - u[:, :, 0])
    edge /= np.linalg.norm(edge, axis=-1, keepdims=True)
    ell = edge[:, :, None, 0] * tilt[..., 1] - edge[:, :, None, 1] * tilt[..., 0]
    return ell * inner[:, :, None]


def quadratic_form(points: np.ndarray, faces: np.ndarray, abar: np.ndarray,
                   topo: Topology, target_areas: np.ndarray, thickness: np.ndarray,
                   alpha: float, beta: float,
                   model: BendingModel = BendingModel.QUADRATIC) -> np.ndarray:
    """Bending coefficients ``K (F, 3, 3)``, mu * mm^3 / rad^2 (see module docstring).

    ``abar (F, 2, 2)`` Cartesian target metric; ``target_areas (F,)`` mm^2;
    ``thickness (F,)`` mm; ``alpha, beta`` in units of mu.
    """
    abar_inv = np.linalg.inv(abar)
    s = material_form(abar_inv, target_areas * thickness ** 3 / 24.0, alpha, beta)
    inner = topo.face_hinge >= 0
    if model is BendingModel.MIDEDGE_AVERAGE:
        return _midedge_average(points, faces, abar, target_areas, s) * (
            inner[:, :, None] & inner[:, None, :])
    ell = angle_map(points, abar, topo)
    # Least-energy b matching the known angles: K = (L S^-1 L^T)^-1 on the inner slots.
    m = np.einsum("fia,fab,fjb->fij", ell, np.linalg.inv(s), ell)
    # Free edges carry no angle: a placeholder diagonal (the face's mean) keeps the
    # matrix invertible, and their rows and columns are zeroed afterwards.
    diag = np.einsum("fii->fi", m)
    mean = diag.sum(1) / np.maximum(inner.sum(1), 1)
    m = m + np.einsum("f,fi,ij->fij", np.where(mean > 0, mean, 1.0), ~inner, np.eye(3))
    w, v = np.linalg.eigh(m)
    floor = np.maximum(w[:, -1:], 1e-300) / MAX_CONDITION
    k = np.einsum("fij,fj,fkj->fik", v, 1.0 / np.maximum(w, floor), v)
    return k * (inner[:, :, None] & inner[:, None, :])


def _midedge_average(points, faces, abar, target_areas, s) -> np.ndarray:
    p = points[faces]
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=-1)     # (F, 2, 2) columns
    abar_e = np.einsum("fka,fkl,flb->fab", e, abar, e)
    length2 = np.stack([abar_e[:, 0, 0] + abar_e[:, 1, 1] - 2 * abar_e[:, 0, 1],
                        abar_e[:, 1, 1], abar_e[:, 0, 0]], axis=1)    # edge opposite i
    height = 2 * target_areas[:, None] / np.sqrt(length2)
    basis_e = np.zeros((3, 2, 2))                                      # edge-basis b per c_i
    basis_e[0] = 2.0
    basis_e[1, 0, 0] = basis_e[2, 1, 1] = 2.0
    e_inv = np.linalg.inv(e)
    # Cartesian b = E^-T b_e E^-1, expressed in (b11, b12, b22).
    cart = np.einsum("fba,ibc,fcd->fiad", e_inv, basis_e, e_inv)      # (F, i, 2, 2)
    coeff = np.stack([cart[..., 0, 0], cart[..., 0, 1], cart[..., 1, 1]], -1)
    coeff = coeff * (0.5 * height)[:, :, None]                          # (F, i, m)
    return np.einsum("fim,fmn,fjn->fij", coeff, s, coeff)
