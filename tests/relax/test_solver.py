"""Newton relaxation: the uniform azimuthal disk becomes the predicted cone (docs/physics.md §4.2)."""
import math

import numpy as np
import pytest

from maskgen.errors import GeometryError
from maskgen.relax import (HessianPolicy, RelaxStatus, ShellEnergy, pinned_dofs, relax)
from tests.relax.shell_helpers import (azimuthal_metric, cone_isometry, cone_semi_angle_deg,
                                       disk_mesh)

LAM = 0.8


def cone_problem(rings=13, lam=LAM, t_over_r=0.02):
    mesh = disk_mesh(rings)                     # R_out = 1 mm: t in mm is t/R
    return mesh, ShellEnergy(mesh, azimuthal_metric(mesh, lam, t_over_r))


def theory_deg(lam):
    return math.degrees(math.asin(lam ** 1.5))


@pytest.fixture(scope="module")
def cone_result():
    mesh, energy = cone_problem()
    return mesh, energy, relax(energy, cone_isometry(mesh, LAM), perturb=1e-3)


def test_disk_relaxes_to_the_predicted_cone(cone_result):
    mesh, _, res = cone_result
    assert mesh.n_vertices > 400
    assert res.success and res.status == "converged" and res.status is RelaxStatus.CONVERGED
    assert res.grad_rel <= 1e-8 or "energy change" in res.message
    assert abs(cone_semi_angle_deg(mesh, res.x) - theory_deg(LAM)) < 0.3
    assert res.nit < 30


def test_energy_decreases_monotonically_and_history_is_consistent(cone_result):
    _, energy, res = cone_result
    h = res.history
    assert len(h.energy) == len(h.grad_norm) == res.nit + 1
    assert len(h.step) == len(h.shift) == len(h.projected) == res.nit
    assert np.all(np.diff(h.energy) <= 0)
    assert h.energy[-1] == pytest.approx(res.energy, rel=1e-12)
    assert res.energy == pytest.approx(res.stretch_energy + res.bend_energy, rel=1e-12)
    assert res.energy == pytest.approx(energy.energy(res.x), rel=1e-12)
    # SWITCH: projected steps first, then the true Hessian with a (small) shift.
    assert h.projected[0] and not h.projected[-1]
    assert np.all(np.isnan(h.shift[h.projected])) and np.all(h.shift[~h.projected] > 0)
    assert not res.x.flags.writeable and not h.energy.flags.writeable


def test_pinned_dofs_remove_rigid_motions_without_forcing(cone_result):
    mesh, energy, res = cone_result
    x0 = cone_isometry(mesh, LAM)
    pins = pinned_dofs(x0, mesh.points)
    assert len(np.unique(pins)) == 6 and len(np.unique(pins // 3)) == 3
    # at the minimum the full gradient, pinned DOFs included, vanishes (no reactions)
    assert np.linalg.norm(energy.gradient(res.x)) < 1e-6 * energy.force_scale


@pytest.mark.parametrize("policy", [HessianPolicy.TRUE, HessianPolicy.PROJECTED])
def test_other_policies_reach_the_same_minimum(cone_result, policy):
    mesh, energy, reference = cone_result
    res = relax(energy, cone_isometry(mesh, LAM), perturb=1e-3, policy=policy, max_iter=40,
                tol=1e-6)
    assert res.energy == pytest.approx(reference.energy, rel=1e-3)
    if policy is HessianPolicy.TRUE:
        assert res.success and not res.history.projected.any()
    else:
        assert res.history.projected.all()


def test_flat_start_descends_and_not_converging_is_a_result():
    mesh, energy = cone_problem(rings=6)
    flat = np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
    res = relax(energy, flat, perturb=1e-2, max_iter=5, seed=3)
    assert not res.success and res.status == "max_iter" and res.nit == 5
    assert np.all(np.diff(res.history.energy) < 0)
    assert np.all(np.isfinite(res.x))


def test_seed_makes_runs_reproducible():
    mesh, energy = cone_problem(rings=6)
    runs = [relax(energy, cone_isometry(mesh, LAM), seed=7, max_iter=3) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].x, runs[1].x)


def test_nonfinite_starts_are_refused():
    mesh, energy = cone_problem(rings=5)
    x0 = cone_isometry(mesh, LAM)
    bad = x0.copy()
    bad[2, 0] = np.nan
    with pytest.raises(GeometryError, match="finite"):
        relax(energy, bad)
    with pytest.raises(GeometryError, match="energy at the start"):
        relax(energy, np.zeros_like(x0), perturb=0.0)
    with pytest.raises(GeometryError):
        relax(energy, x0[:, :2])


class NaNBeyond:
    """Wraps an energy so that trial states far from the start give NaN."""

    def __init__(self, energy, x0, radius):
        self.inner, self.x0, self.radius = energy, x0, radius
        self.mesh, self.force_scale = energy.mesh, energy.force_scale
        self.nan_calls = 0

    def _far(self, x):
        return np.abs(x - self.x0).max() > self.radius

    def energy(self, x):
        if self._far(x):
            self.nan_calls += 1
            return float("nan")
        return self.inner.energy(x)

    def evaluate(self, x, projection):
        return self.inner.evaluate(x, projection)

    def parts(self, x):
        return self.inner.parts(x)


def test_line_search_never_accepts_a_nan_energy():
    mesh, energy = cone_problem(rings=6)
    flat = np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
    wrapped = NaNBeyond(energy, flat, radius=0.02)
    res = relax(wrapped, flat, perturb=1e-3, max_iter=15)
    assert wrapped.nan_calls > 0
    assert np.all(np.isfinite(res.history.energy)) and np.isfinite(res.energy)
    assert np.abs(res.x - flat).max() <= 0.02 + 1e-3
    assert np.all(np.diff(res.history.energy) <= 0)


def test_keyboard_interrupt_keeps_the_current_state():
    mesh, energy = cone_problem(rings=6)
    seen = {}

    def callback(iteration, e, g):
        if iteration == 2:
            raise KeyboardInterrupt
        seen[iteration] = e

    res = relax(energy, cone_isometry(mesh, LAM), perturb=1e-3, callback=callback)
    assert res.status == "interrupted" and not res.success and res.nit == 2
    assert np.all(np.isfinite(res.x))
    assert res.energy < seen[0]


def test_callback_can_stop_and_sees_every_iteration():
    mesh, energy = cone_problem(rings=6)
    calls = []
    res = relax(energy, cone_isometry(mesh, LAM), perturb=1e-3,
                callback=lambda i, e, g: calls.append((i, e, g)) or i == 3)
    assert res.status == "stopped" and res.nit == 3
    assert [c[0] for c in calls] == [0, 1, 2, 3]
    np.testing.assert_allclose([c[1] for c in calls], res.history.energy)


@pytest.mark.parametrize("lam, t_over_r", [(0.999, 0.02), (0.8, 0.002), (0.8, 0.2), (0.5, 0.02)])
def test_extremes_give_finite_converged_results(lam, t_over_r):
    mesh, energy = cone_problem(rings=8, lam=lam, t_over_r=t_over_r)
    res = relax(energy, cone_isometry(mesh, lam), perturb=1e-3, max_iter=100)
    assert np.all(np.isfinite(res.x)) and np.isfinite(res.energy) and np.isfinite(res.grad_norm)
    assert res.success, res.message
    # Near lam = 1 the metric mismatch (~1e-3) no longer dominates bending at t/R = 0.02:
    # the sheet legitimately flattens, so the isometric angle is checked only below.
    if t_over_r <= 0.02 and lam <= 0.8:
        assert abs(cone_semi_angle_deg(mesh, res.x) - theory_deg(lam)) < 0.5
