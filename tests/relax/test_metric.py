"""Target metric per face: on/off layouts and grey-scale azimuthal disks."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely

from maskgen.errors import GeometryError
from maskgen.patterns import anticone, bistrip, cone
from maskgen.relax.mesh import mesh_disk, mesh_layout
from maskgen.relax.metric import Quadrature, azimuthal_metric, director_metric, onoff_metric
from maskgen.relax.types import MetricField


@pytest.fixture(scope="module")
def cone_case():
    layout = cone(lam_par=0.8, size=20)
    return layout, mesh_layout(layout, size=2.0)


@pytest.fixture(scope="module")
def disk():
    return mesh_disk(10.0, size=1.5)


def identities(n: int) -> np.ndarray:
    return np.broadcast_to(np.eye(2), (n, 2, 2))


def _eig(abar: np.ndarray):
    values, vectors = np.linalg.eigh(abar)      # ascending
    return values, vectors


def test_director_metric_matches_rotation_formula():
    rng = np.random.default_rng(7)
    phi = rng.uniform(-np.pi, np.pi, 20)
    lam, perp = rng.uniform(0.5, 1.0, 20), rng.uniform(1.0, 2.0, 20)
    q = np.stack([np.stack([np.cos(phi), -np.sin(phi)], -1),
                  np.stack([np.sin(phi), np.cos(phi)], -1)], axis=1)
    diag = np.eye(2) * np.stack([lam ** 2, perp ** 2], -1)[:, None, :]
    expected = q @ diag @ np.swapaxes(q, 1, 2)
    np.testing.assert_allclose(director_metric(phi, lam, perp), expected, atol=1e-15)


# -- on/off --------------------------------------------------------------------------------
@pytest.mark.parametrize("director_rad", [0.0, 0.3, -1.2])
def test_onoff_lit_faces_stretch_along_the_director_dark_faces_identity(cone_case, director_rad):
    layout, mesh = cone_case
    layout = dataclasses.replace(layout, director_rad=director_rad)
    field = onoff_metric(mesh, layout, thickness=0.4)
    lit = mesh.region == 1
    centroids = mesh.centroids()
    assert np.array_equal(lit, shapely.contains_xy(layout.lit, *centroids.T))
    assert 0 < lit.sum() < mesh.n_faces
    np.testing.assert_array_equal(field.abar[~lit], identities(int((~lit).sum())))
    values, vectors = _eig(field.abar[lit])
    lam, perp = layout.material.lam_par, layout.material.lam_perp
    np.testing.assert_allclose(values, np.broadcast_to([lam ** 2, perp ** 2], values.shape),
                               rtol=1e-12)
    director = np.array([math.cos(director_rad), math.sin(director_rad)])
    np.testing.assert_allclose(np.abs(vectors[:, :, 0] @ director), 1.0, atol=1e-12)
    np.testing.assert_allclose(field.thickness, 0.4)


def test_onoff_per_face_thickness_and_stored_types(cone_case):
    layout, mesh = cone_case
    t = np.linspace(0.1, 0.5, mesh.n_faces)
    field = onoff_metric(mesh, layout, t)
    assert isinstance(field, MetricField) and field.abar.dtype == np.float64
    assert field.abar.shape == (mesh.n_faces, 2, 2)
    np.testing.assert_array_equal(field.thickness, t)


def test_onoff_mesh_of_another_layout_is_refused(cone_case):
    _, mesh = cone_case
    with pytest.raises(GeometryError, match="disagree"):
        onoff_metric(mesh, anticone(lam_par=0.8, size=20), 0.4)


def test_onoff_region_from_layout_when_mesh_is_unlabelled(cone_case):
    layout, mesh = cone_case
    plain = dataclasses.replace(mesh, region=np.zeros(mesh.n_faces, np.int64))
    field = onoff_metric(plain, layout, 0.4)
    lit = ~np.all(np.isclose(field.abar, np.eye(2)), axis=(1, 2))
    assert np.array_equal(lit, mesh.region == 1)


def test_onoff_bistrip_halves():
    layout = bistrip(lam_par=0.9, join="straight")
    mesh = mesh_layout(layout, size=2.0)
    field = onoff_metric(mesh, layout, 0.2)
    right = mesh.centroids()[:, 0] > 0
    np.testing.assert_allclose(field.abar[right, 0, 0], 0.81)
    np.testing.assert_allclose(field.abar[~right], identities(int((~right).sum())))


@pytest.mark.parametrize("thickness, match", [
    (0.0, "thickness=0.0"), (-1.0, "thickness=-1.0"), (float("inf"), "thickness=inf"),
    (np.array([0.1, 0.2]), r"thickness must be a scalar or \(F,\)"),
])
def test_bad_thickness_raises_naming_the_value(cone_case, thickness, match):
    layout, mesh = cone_case
    with pytest.raises(GeometryError, match=match):
        onoff_metric(mesh, layout, thickness)


def test_bad_face_thickness_names_the_face(cone_case):
    layout, mesh = cone_case
    t = np.full(mesh.n_faces, 0.3)
    t[5] = np.nan
    with pytest.raises(GeometryError, match=r"thickness\[5\]=nan"):
        onoff_metric(mesh, layout, t)


# -- azimuthal ------------------------------------------------------------------------------
def _tangent(points: np.ndarray) -> np.ndarray:
    phi = np.arctan2(points[:, 1], points[:, 0])
    return np.column_stack([-np.sin(phi), np.cos(phi)])


@pytest.mark.parametrize("nu", [0.5, 2.0, 0.0])
def test_uniform_azimuthal_metric_is_along_the_circles(disk, nu):
    field = azimuthal_metric(disk, lambda R: np.full_like(R, 0.8), nu, 1.0, quadrature="centroid")
    tangent = _tangent(disk.centroids())
    along = np.einsum("fi,fij,fj->f", tangent, field.abar, tangent)
    radial = np.column_stack([tangent[:, 1], -tangent[:, 0]])
    across = np.einsum("fi,fij,fj->f", radial, field.abar, radial)
    mixed = np.einsum("fi,fij,fj->f", tangent, field.abar, radial)
    np.testing.assert_allclose(along, 0.64, rtol=1e-12)
    np.testing.assert_allclose(across, 0.8 ** (-2 * nu), rtol=1e-12)
    np.testing.assert_allclose(mixed, 0.0, atol=1e-12)
    det = np.linalg.det(field.abar)
    np.testing.assert_allclose(det, 0.8 ** (2 - 2 * nu), rtol=1e-12)


def test_azimuthal_lambda_sampled_at_the_centroid_radius(disk):
    profile = lambda R: 0.95 - 0.2 * (R / 10.0) ** 2
    field = azimuthal_metric(disk, profile, 0.5, 1.0, quadrature="centroid")
    tangent = _tangent(disk.centroids())
    lam = np.sqrt(np.einsum("fi,fij,fj->f", tangent, field.abar, tangent))
    np.testing.assert_allclose(lam, profile(np.hypot(*disk.centroids().T)), rtol=1e-12)


def test_three_point_rule_is_closer_to_the_face_average(disk):
    profile = lambda R: 0.95 - 0.25 * (R / 10.0) ** 2 + 0.03 * np.sin(R)
    corners = disk.points[disk.faces]
    n = 30
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    up = np.column_stack([(i[i + j < n] + 1 / 3) / n, (j[i + j < n] + 1 / 3) / n])
    down = np.column_stack([(i[i + j < n - 1] + 2 / 3) / n, (j[i + j < n - 1] + 2 / 3) / n])
    bary = np.concatenate([up, down])
    bary = np.column_stack([bary, 1 - bary.sum(axis=1)])     # n^2 equal sub-triangles
    exact = profile(np.linalg.norm(np.einsum("qk,fkd->fqd", bary, corners), axis=2)).mean(axis=1)
    tangent = _tangent(disk.centroids())
    errors = {}
    for rule in ("centroid", Quadrature.THREE_POINT):
        field = azimuthal_metric(disk, profile, 0.5, 1.0, quadrature=rule)
        lam = np.sqrt(np.einsum("fi,fij,fj->f", tangent, field.abar, tangent))
        errors[rule] = np.abs(lam - exact).mean()
    assert errors[Quadrature.THREE_POINT] < 0.7 * errors["centroid"]


def test_azimuthal_accepts_scalar_only_callables_and_per_face_thickness(disk):
    t = np.full(disk.n_faces, 0.05)
    field = azimuthal_metric(disk, lambda R: 0.9 - 0.01 * math.sqrt(R), 0.5, t, quadrature="centroid")
    tangent = _tangent(disk.centroids())
    lam = np.sqrt(np.einsum("fi,fij,fj->f", tangent, field.abar, tangent))
    np.testing.assert_allclose(lam, 0.9 - 0.01 * np.sqrt(np.hypot(*disk.centroids().T)))
    np.testing.assert_array_equal(field.thickness, t)


def test_annulus_metric():
    mesh = mesh_disk(10.0, hole=4.0, size=1.5)
    field = azimuthal_metric(mesh, lambda R: 4.0 / R, 0.5, 0.5, quadrature="3-point")
    assert np.all(np.isfinite(field.abar))


def _edge_lengths2(mesh, abar):
    """Squared target length of each face's edges 01, 12, 20 as that face sees it."""
    p = mesh.points[mesh.faces]
    e = p[:, [1, 2, 0]] - p
    return np.einsum("fka,fab,fkb->fk", e, abar, e)


def test_edge_metric_faces_agree_on_every_shared_edge(disk):
    profile = lambda R: 0.95 - 0.25 * (R / 10.0) ** 2
    for rule, agree in (("edges", True), ("centroid", False)):
        l2 = _edge_lengths2(disk, azimuthal_metric(disk, profile, 0.5, 1.0, quadrature=rule).abar)
        f = disk.faces
        a, b = f.ravel(), f[:, [1, 2, 0]].ravel()
        key = np.minimum(a, b) * disk.n_vertices + np.maximum(a, b)
        order = np.argsort(key, kind="stable")
        k, v = key[order], l2.ravel()[order]
        pair = np.flatnonzero(k[1:] == k[:-1])
        mismatch = np.abs(v[pair + 1] / v[pair] - 1).max()
        assert (mismatch < 1e-13) == agree, (rule, mismatch)


def test_edge_metric_uniform_stretch_is_the_exact_length_along_the_director():
    # lam uniform: a chord of a circle about the centre has target length
    # integral of |Q diag(lam, lam^-nu) Q^T e|, which the 3-point rule gets to 1e-6 here
    mesh = mesh_disk(10.0, size=1.5)
    field = azimuthal_metric(mesh, lambda R: np.full_like(R, 0.8), 0.5, 1.0)
    rim = np.flatnonzero(np.isclose(np.hypot(*mesh.points.T), 10.0))
    face = [i for i, f in enumerate(mesh.faces) if np.isin(f, rim).sum() == 2][0]
    a, b = [v for v in mesh.faces[face] if v in rim]
    s = np.linspace(0, 1, 20001)
    xy = mesh.points[a] + s[:, None] * (mesh.points[b] - mesh.points[a])
    e = mesh.points[b] - mesh.points[a]
    phi = np.arctan2(xy[:, 1], xy[:, 0]) + np.pi / 2
    g = director_metric(phi, np.full_like(phi, 0.8), np.full_like(phi, 0.8 ** -0.5))
    exact = np.trapezoid(np.sqrt(np.einsum("a,qab,b->q", e, g, e)), s)
    assert np.sqrt(e @ field.abar[face] @ e) == pytest.approx(exact, rel=1e-6)


def test_edge_metric_is_second_order_where_centroid_samples_are_first_order():
    # The exact isometry of a designed sphere cap (its forward shape) strains the faces
    # of nested meshes by O(h^2) with edge lengths and by O(h) with centroid samples.
    from maskgen import disk as disk_design
    from maskgen.relax.mesh import subdivide

    d = disk_design.design(disk_design.SphereCap(curvature_radius=7.0), 10.0)
    shape = d.predicted_shape()
    mesh = mesh_disk(10.0, size=2.5)
    h, worst = [], {"edges": [], "centroid": []}
    for level in range(3):
        R = np.hypot(*mesh.points.T)
        scale = np.interp(R, shape.R_mm, shape.psi_mm) / np.where(R > 0, R, 1)
        x = np.column_stack([mesh.points * scale[:, None], np.interp(R, shape.R_mm, shape.z_mm)])
        chord2 = np.sum((x[mesh.faces[:, [1, 2, 0]]] - x[mesh.faces]) ** 2, axis=2)
        for rule in worst:
            l2 = _edge_lengths2(mesh, azimuthal_metric(mesh, d.lambda_at, 0.5, 1.0, quadrature=rule).abar)
            worst[rule].append(np.abs(chord2 / l2 - 1).max())
        h.append(2.5 / 2 ** level)
        mesh = subdivide(mesh, circles=(10.0,))
    slope = {rule: np.polyfit(np.log(h), np.log(err), 1)[0] for rule, err in worst.items()}
    assert slope["edges"] > 1.8 and slope["centroid"] < 1.2, slope


@pytest.mark.parametrize("profile, nu, quadrature, match", [
    (lambda R: 0.0 * R, 0.5, "centroid", r"lam_par_of_R\(.* mm\) = 0.0"),
    (lambda R: np.full_like(R, np.nan), 0.5, "centroid", "lam_par_of_R"),
    (lambda R: -R, 0.5, "3-point", "lam_par_of_R"),
    (lambda R: 0.9 + 0 * R, -0.5, "centroid", "nu=-0.5"),
    (lambda R: 0.9 + 0 * R, float("nan"), "centroid", "nu=nan"),
    (lambda R: 0.9 + 0 * R, 0.5, "gauss", "quadrature='gauss'"),
    (0.9, 0.5, "centroid", "callable"),
])
def test_azimuthal_bad_input(disk, profile, nu, quadrature, match):
    with pytest.raises(GeometryError, match=match):
        azimuthal_metric(disk, profile, nu, 1.0, quadrature=quadrature)


def test_chord_correction_turns_arc_lengths_into_chords():
    # a flat sheet wrapped on a cylinder of radius rho: every target (arc) length is the
    # reference length; the flat faces' edges are the chords, shorter by O(h^2)
    from maskgen.relax.mesh import mesh_polygon
    from maskgen.relax.metric import chord_corrected_metric
    from maskgen.relax.types import MetricField
    from shapely.geometry import box

    rho = 3.0
    errors = []
    for size in (0.8, 0.4):
        mesh = mesh_polygon(box(-2, -2, 2, 2), size=size)
        flat = MetricField(abar=np.broadcast_to(np.eye(2), (mesh.n_faces, 2, 2)).copy(),
                           thickness=np.full(mesh.n_faces, 0.1))
        def surface(xy):
            return np.stack([rho * np.sin(xy[..., 0] / rho), xy[..., 1],
                             rho * (1 - np.cos(xy[..., 0] / rho))], axis=-1)

        fixed = chord_corrected_metric(mesh, flat, surface)
        worst = []
        for metric in (flat, fixed):
            for a, b in ((0, 1), (1, 2), (2, 0)):
                e = mesh.points[mesh.faces[:, b]] - mesh.points[mesh.faces[:, a]]
                length = np.sqrt(np.einsum("fa,fab,fb->f", e, metric.abar, e))
                chord = np.linalg.norm(surface(mesh.points[mesh.faces[:, b]])
                                       - surface(mesh.points[mesh.faces[:, a]]), axis=1)
                worst.append(np.max(np.abs(length / chord - 1)))
        errors.append((max(worst[:3]), max(worst[3:])))
    (arc_h, chord_h), (arc_h2, chord_h2) = errors
    assert chord_h < 0.01 * arc_h and chord_h2 < 0.01 * arc_h2
    assert arc_h / arc_h2 == pytest.approx(4, rel=0.3)      # arc excess O(h^2)
    assert chord_h / chord_h2 > 12                          # what is left: O(h^4)
