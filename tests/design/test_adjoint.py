"""The adjoint gradient against central finite differences (docs/design.md §2)."""
import numpy as np
import pytest
from shapely.geometry import box

from maskgen.design.adjoint import SYM_BASIS, metric_sensitivity
from maskgen.design.objective import bump, sphere
from maskgen.design.optimize import DesignProblem
from maskgen.design.space import design_space, director_angle
from maskgen.relax import MetricField, ShellEnergy
from maskgen.relax.mesh import mesh_disk, mesh_polygon
from maskgen.relax.metric import director_metric


@pytest.fixture(scope="module")
def disk():
    return mesh_disk(1.0, size=0.35)


def test_mixed_derivative_matches_central_differences(disk):
    """q_fc = lam . dg/dabar_fc (stretch and bend) vs central differences of the gradient."""
    rng = np.random.default_rng(0)
    c = disk.centroids()
    lam = 0.85 + 0.1 * rng.random(disk.n_faces)
    abar = director_metric(np.arctan2(c[:, 1], c[:, 0]) + np.pi / 2, lam, lam ** -0.5)
    t = np.full(disk.n_faces, 0.4)            # thick: bending is ~20 % of the sensitivity
    x = np.column_stack([disk.points * 0.95, 0.3 * (disk.points ** 2).sum(1)
                         + 0.05 * rng.standard_normal(disk.n_vertices)])
    direction = rng.standard_normal(x.shape)
    q = metric_sensitivity(ShellEnergy(disk, MetricField(abar, t)), x, direction)
    h = 1e-6
    for f in rng.choice(disk.n_faces, 5, replace=False):
        for comp in range(3):
            work = []
            for sign in (1, -1):
                moved = abar.copy()
                moved[f] += sign * h * SYM_BASIS[comp]
                work.append(np.sum(ShellEnergy(disk, MetricField(moved, t)).gradient(x) * direction))
            fd = (work[0] - work[1]) / (2 * h)
            assert abs(q[f, comp] - fd) <= 1e-6 * np.abs(q).max()


@pytest.mark.parametrize("nodes, edges, director", [("grid", True, "azimuthal"),
                                                    ("faces", False, "x")])
def test_pullback_matches_central_differences(disk, nodes, edges, director):
    space = design_space(disk, phi=director_angle(director), nodes=nodes, resolution=0.5,
                         edges=edges)
    rng = np.random.default_rng(1)
    p = 0.85 + 0.1 * rng.random(space.n_params)
    q = rng.standard_normal((disk.n_faces, 3))

    def linear(p):
        a = space.metric(p)
        return np.sum(q[:, 0] * a[:, 0, 0] + q[:, 1] * a[:, 0, 1] + q[:, 2] * a[:, 1, 1])

    h = 1e-6
    fd = np.array([(linear(p + h * e) - linear(p - h * e)) / (2 * h) for e in np.eye(len(p))])
    assert np.abs(space.pullback(p, q) - fd).max() <= 1e-6 * np.abs(fd).max()


def _check_adjoint(problem, p, h=3e-4):
    """Fourth-order central differences (truncation ~h^4) of relaxations to 1e-11."""
    ev = problem.evaluate(p)
    assert ev.relaxed and ev.stable

    def value(q):
        return problem.evaluate(q, gradient=False).value

    # Along the gradient itself and one seeded random direction.
    rng = np.random.default_rng(2)
    for v in (ev.grad / np.linalg.norm(ev.grad), rng.standard_normal(len(p)) / np.sqrt(len(p))):
        fd = (8 * (value(p + h * v) - value(p - h * v))
              - (value(p + 2 * h * v) - value(p - 2 * h * v))) / (12 * h)
        assert abs(ev.grad @ v - fd) <= 1e-6 * np.linalg.norm(ev.grad)


def test_adjoint_gradient_matches_finite_differences_azimuthal_disk():
    mesh = mesh_disk(1.0, size=0.25)
    space = design_space(mesh, phi=director_angle("azimuthal"), nodes="radial", resolution=0.34)
    problem = DesignProblem(space, sphere(curvature_radius=1.2, extent=1.0), thickness=0.05,
                            relax_tol=1e-11)
    _check_adjoint(problem, np.linspace(0.95, 0.8, space.n_params))


def test_adjoint_gradient_matches_finite_differences_monodomain_bump():
    mesh = mesh_polygon(box(-1, -1, 1, 1), size=0.5)
    space = design_space(mesh, phi=director_angle("x"), nodes="grid", resolution=1.0)
    target = bump(height=0.15, width=1.2)
    problem = DesignProblem(space, target, thickness=0.05, relax_tol=1e-11, smoothness=0.1)
    h = np.abs(target(space.node_xy)[0]) / target.height
    _check_adjoint(problem, 0.85 + 0.1 * h)
