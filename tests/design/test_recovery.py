"""Known answers on a small azimuthal disk: a cone target gives back uniform
lam_par = (sin alpha)^(1/(1+nu)) (docs/physics.md §4) away from the tip, starting from
another uniform value.  At the tip the discrete shell (the director's defect, the
mesh) is not the exact cone and the design bends the field there; full-size sphere-cap
and cone recoveries are in bench/design_validation.py."""
import numpy as np

from maskgen.design.objective import cone
from maskgen.design.optimize import DesignProblem, optimise_design
from maskgen.design.space import design_space, director_angle
from maskgen.relax.mesh import mesh_disk


def test_cone_target_recovers_uniform_lambda_away_from_the_tip():
    lam, nu = 0.85, 0.5
    alpha = np.degrees(np.arcsin(lam ** (1 + nu)))
    mesh = mesh_disk(1.0, size=0.25)       # 64 vertices
    space = design_space(mesh, phi=director_angle("azimuthal"), nu=nu, nodes="radial",
                         resolution=0.5)
    problem = DesignProblem(space, cone(half_angle_deg=alpha, extent=1.0), thickness=0.02)
    result = optimise_design(problem, np.full(space.n_params, 0.95), bounds=(0.5, 1.0),
                             max_iter=10)
    assert result.rms_rel < 0.01
    away = space.node_xy[:, 0] >= 0.5
    assert np.all(np.abs(result.p[away] / lam - 1) < 0.02)
