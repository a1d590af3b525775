"""The monodomain start from the target's Gauss curvature (setup.curvature_fit)."""
import numpy as np
import pytest

from maskgen.design.objective import bump, saddle, sphere
from maskgen.design.setup import curvature_fit, make_mesh, target_gauss_curvature
from maskgen.design.space import design_space, director_angle


def test_target_gauss_curvature_matches_closed_forms():
    xy = np.array([[0.0, 0.0], [1.0, -2.0], [3.0, 0.5]])
    # Sphere of radius 20: K = 1/400 everywhere; saddle h = (x^2 - y^2)/(2A):
    # K = -A^-2 / (1 + r^2/A^2)^2; Gaussian bump at its top: (H / sigma^2)^2.
    assert target_gauss_curvature(sphere(curvature_radius=20.0, extent=5.0), xy) == \
        pytest.approx(np.full(3, 1 / 400), rel=1e-4)
    r2 = np.sum(xy ** 2, 1)
    assert target_gauss_curvature(saddle(curvature_radius=10.0, extent=5.0), xy) == \
        pytest.approx(-1e-2 / (1 + r2 / 100) ** 2, rel=1e-4)
    assert target_gauss_curvature(bump(height=1.0, width=10.0), xy[:1]) == \
        pytest.approx([(1 / 2.5 ** 2) ** 2], rel=1e-4)


def test_curvature_fit_solves_the_linearised_monodomain_curvature_on_the_grid():
    # Uniform K = 1/A^2 (sphere): the design's second differences, taken on the node
    # grid reshaped (not the fit's own stencil), satisfy nu lam0^-2 u_XX - lam0^(2 nu) u_YY = K.
    mesh = make_mesh("square", 10.0, 1.25)
    space = design_space(mesh, phi=director_angle("x"), nu=0.5, nodes="grid", resolution=2.5)
    lo, hi = 0.5, 1.0
    target = sphere(curvature_radius=40.0, extent=5.0)
    p, explained = curvature_fit(space, target, lo, hi, regulariser=1e-6)
    lam0 = 0.5 * (lo + hi)
    order = np.lexsort((space.node_xy[:, 0], space.node_xy[:, 1]))       # rows y, columns x
    nx = np.unique(space.node_xy[:, 0]).size
    u = (p[order] / lam0 - 1).reshape(-1, nx)
    s = space.resolution
    uxx = np.diff(u, 2, axis=1)[1:-1, :] / s ** 2
    uyy = np.diff(u, 2, axis=0)[:, 1:-1] / s ** 2
    k = 0.5 * uxx / lam0 ** 2 - lam0 * uyy
    assert k == pytest.approx(np.full(k.shape, 1 / 1600), rel=2e-2)
    assert explained > 0.999
    assert lo <= p.min() and p.max() <= hi
    # A flat target gives the uniform mid-range design.
    flat = bump(height=1e-12, width=5.0)
    assert curvature_fit(space, flat, lo, hi)[0] == pytest.approx(np.full(space.n_params, lam0), abs=1e-9)
