"""The adaptive cumulative quadrature behind eqs 4 and 6: pole, end singularities, inverse."""
import math

import mpmath
import numpy as np
import pytest

from maskgen.disk._quadrature import integrate

mpmath.mp.dps = 30


@pytest.mark.parametrize("beta", [0.1, 0.5, 2.0, 3.7])
def test_jacobi_pole_panel_keeps_relative_accuracy_at_tiny_x(beta):
    cumulative = integrate(lambda x: x ** beta * np.exp(x), 0.0, 2.0, beta=beta)
    assert cumulative.converged
    for x in [1e-12, 1e-6, 1e-2, 0.7, 2.0]:
        exact = mpmath.quad(lambda t: t ** beta * mpmath.exp(t), [0, x])
        assert cumulative(x) == pytest.approx(float(exact), rel=1e-14)


def test_square_root_end_singularity_converges():
    cumulative = integrate(lambda x: np.sqrt(np.clip(1 - x, 0, None)), 0.0, 1.0)
    assert cumulative.converged
    assert cumulative(1.0) == pytest.approx(2 / 3, rel=1e-13)
    x = 1 - 1e-8
    assert cumulative(x) == pytest.approx(2 / 3 * (1 - (1 - x) ** 1.5), rel=1e-13)


@pytest.mark.parametrize("order", [4, 8, 20, 40])
def test_order_is_a_speed_knob_not_an_accuracy_one(order):
    cumulative = integrate(np.sin, 0.0, math.pi, order=order)
    assert cumulative(math.pi) == pytest.approx(2.0, rel=1e-13)
    assert cumulative(1.0) == pytest.approx(1 - math.cos(1.0), rel=1e-13)


def test_lower_order_needs_more_panels():
    panels = [integrate(np.exp, 0.0, 10.0, order=k).edges.size for k in (3, 6, 20)]
    assert panels[0] > panels[1] >= panels[2]


def test_breakpoints_start_panels():
    cumulative = integrate(lambda x: np.abs(x - 0.3), 0.0, 1.0, breakpoints=[0.3])
    assert 0.3 in cumulative.edges
    assert cumulative(1.0) == pytest.approx(0.045 + 0.245, rel=1e-14)


def test_solve_inverts_including_flat_stretches():
    # f vanishes on [1, 2]: F is flat there, Newton must fall back to bisection
    def f(x):
        return np.where((x > 1) & (x < 2), 0.0, 1.0)

    cumulative = integrate(f, 0.0, 3.0, breakpoints=[1.0, 2.0])
    u = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    x = cumulative.solve(u)
    np.testing.assert_allclose(cumulative(x), u, atol=1e-14)
    assert x[1] == pytest.approx(0.5, abs=1e-14)
    assert x[3] == pytest.approx(2.5, abs=1e-14)


def test_noise_limited_integrand_stops_at_the_panel_budget():
    rng = np.random.default_rng(1)

    def noisy(x):
        return 1.0 + 1e-9 * rng.standard_normal(np.shape(x))

    cumulative = integrate(noisy, 0.0, 1.0, max_panels=200)
    assert not cumulative.converged
    assert cumulative.edges.size < 1000
    assert cumulative(1.0) == pytest.approx(1.0, rel=1e-8)
