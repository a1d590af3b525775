"""The optimiser's outcomes: an interrupt keeps the best design so far."""
import numpy as np

from maskgen.design.objective import sphere
from maskgen.design.optimize import DesignProblem, optimise_design
from maskgen.design.space import design_space, director_angle
from maskgen.relax.mesh import mesh_disk


def test_interrupt_returns_the_best_design_so_far():
    mesh = mesh_disk(1.0, size=0.35)
    space = design_space(mesh, phi=director_angle("azimuthal"), nodes="radial", resolution=0.5)
    problem = DesignProblem(space, sphere(curvature_radius=1.5, extent=1.0), thickness=0.05)
    seen = []

    def interrupt_at_the_fourth(k, ev):
        seen.append(ev.value)
        if k == 4:
            raise KeyboardInterrupt

    result = optimise_design(problem, np.full(space.n_params, 0.9), bounds=(0.5, 1.0),
                             max_iter=50, callback=interrupt_at_the_fourth)
    assert result.status == "interrupted" and not result.success and result.nfev == 4
    assert np.isclose(0.5 * (result.rms_mm / problem.target.height) ** 2, min(seen))
