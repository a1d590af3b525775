"""Relaxed disk shapes against the design under nested refinement (small meshes)."""
import numpy as np

from maskgen import disk
from maskgen.relax import ShellEnergy, relax
from maskgen.relax.estimate import rigid_align
from maskgen.relax.measure import meridian_distance
from maskgen.relax.mesh import mesh_disk, subdivide
from maskgen.relax.metric import azimuthal_metric


def _forward(design, points):
    shape = design.predicted_shape()
    R = np.hypot(*points.T)
    scale = np.interp(R, shape.R_mm, shape.psi_mm) / np.where(R > 0, R, 1.0)
    return np.column_stack([points * scale[:, None], -np.interp(R, shape.R_mm, shape.z_mm)])


def test_thin_sphere_cap_lies_on_the_design_with_edge_lengths_not_with_face_samples():
    # t/R = 0.0025 (the thin limit), nested meshes of 86 and 315 vertices.  Per-face
    # samples of the metric leave a first-order incompatibility that pushes the rim off
    # the design (measured 6.0 %, 7.4 % of R); edge lengths do not (1.6 %, 0.47 %; the
    # physical rim boundary layer is 0.12 %): the gap widens under refinement.
    d = disk.design(disk.SphereCap(curvature_radius=7.0), 10.0)
    mesh = mesh_disk(10.0, size=2.5, center_size=2.5 / 3, levels=0)
    error = {"edges": [], "centroid": []}
    iterations = {"edges": [], "centroid": []}
    for _ in range(2):
        seed = _forward(d, mesh.points)
        for rule in error:
            metric = azimuthal_metric(mesh, d.lambda_at, d.nu, 0.025, quadrature=rule)
            result = relax(ShellEnergy(mesh, metric), seed, tol=1e-8)
            assert result.success, result.message
            distance = meridian_distance(rigid_align(result.x, seed), d.psi_mm, -np.asarray(d.z_mm))
            error[rule].append(distance.max() / 10.0)
            iterations[rule].append(result.nit)
        mesh = subdivide(mesh, circles=(10.0,))
    assert error["edges"][1] < 0.005                       # the normal preset's 0.5 % target
    assert error["edges"][0] < 0.3 * error["centroid"][0], error
    assert error["edges"][1] < 0.1 * error["centroid"][1], error
    assert error["edges"][1] < 0.5 * error["edges"][0]
    assert iterations["edges"][1] <= 10 < iterations["centroid"][1], iterations
