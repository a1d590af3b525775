"""Adaptive composite Gauss quadrature for cumulative integrals, and its inverse.

Every integral of the disk design is cumulative, ``F(x) = int_a^x f``, with ``f >= 0``
(``psi**nu`` for eq. 6, ``lambda**-nu`` for eq. 4, ``sqrt(1 - psi'**2)`` for the
height).  Two hazards (docs/physics.md §4.5):

* the pole of a closed disk, ``f ~ (x - a)**beta`` with ``beta = nu``: the first panel
  uses a Gauss--Jacobi rule with weight ``(x - a)**beta``, folded into the weights
  (``w_j / t_j**beta``), so ``F`` keeps full *relative* accuracy down to ``x -> a``;
* algebraic end-point singularities elsewhere (``sqrt`` at the embedding limit,
  ``psi**nu`` at the far pole of a sphere): panels are bisected where the Gauss rule
  on a panel and on its two halves disagree, which grades the mesh geometrically
  towards the singularity.

A panel ``[l, r]`` is accepted when ``|whole - halves| <= max(rtol * halves, atol)``,
with ``atol = 1e-2 * rtol * F(l)`` so a singular end converges while ``F`` stays
relatively accurate near ``a`` (or ``F(b)`` for heights, ``local=False``); the sum of
the two halves is kept.  Refinement stops with ``converged = False`` when the
integrand's rounding noise exceeds ``rtol`` (dozens of panels whose total disagreement
stops shrinking) or the panel budget runs out.  ``F`` at arbitrary points adds a Gauss
rule on the partial panel.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.special import roots_jacobi

Integrand = Callable[[np.ndarray], np.ndarray]

#: Gauss nodes per panel.  20 nodes resolve an analytic integrand to rounding on a
#: panel a few times narrower than its distance to the nearest singularity.
DEFAULT_ORDER = 20
#: Relative tolerance per panel.
DEFAULT_RTOL = 1e-13
_MAX_LEVELS = 64
#: Refinement stops (``converged = False``) beyond this many panels: an integrand
#: whose rounding noise exceeds ``rtol`` would otherwise be bisected for ever.
DEFAULT_MAX_PANELS = 4000


@lru_cache(maxsize=None)
def _rule(order: int, beta: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``t`` in (0, 1) and weights for ``int_0^1 f(t) dt``, exact for t**beta*poly."""
    if beta == 0.0:
        x, w = leggauss(order)
        return (x + 1.0) / 2.0, w / 2.0
    x, w = roots_jacobi(order, 0.0, beta)
    t = (x + 1.0) / 2.0
    return t, w / 2.0 ** (1.0 + beta) / t**beta


def _panels(f: Integrand, left: np.ndarray, right: np.ndarray, pole: np.ndarray,
            order: int, beta: float) -> np.ndarray:
    """Gauss rule on each panel ``[left, right]`` (``(P,)``); ``pole`` rows use Jacobi."""
    t_l, w_l = _rule(order, 0.0)
    width = right - left
    if beta == 0.0 or not pole.any():
        nodes = left[:, None] + width[:, None] * t_l
        return width * (f(nodes.ravel()).reshape(nodes.shape) @ w_l)
    t_j, w_j = _rule(order, beta)
    t = np.where(pole[:, None], t_j, t_l)
    w = np.where(pole[:, None], w_j, w_l)
    nodes = left[:, None] + width[:, None] * t
    return width * np.einsum("ij,ij->i", f(nodes.ravel()).reshape(nodes.shape), w)


@dataclass(frozen=True, eq=False)
class Cumulative:
    """``F(x) = int_a^x f`` on ``[a, b]``, callable on arrays.

    Attributes
    ----------
    edges : (P+1,) float64
        Accepted panel edges, ``edges[0] = a``, ``edges[-1] = b``.
    values : (P+1,) float64
        ``F(edges)``, non-decreasing for ``f >= 0``.
    converged : bool
        Whether every panel met the tolerance within the refinement budget.
    error_estimate : float
        Sum of the per-panel ``|whole - halves|`` differences (an upper estimate).
    """

    f: Integrand
    edges: np.ndarray
    values: np.ndarray
    order: int
    beta: float
    converged: bool
    error_estimate: float

    @property
    def a(self) -> float:
        return float(self.edges[0])

    @property
    def b(self) -> float:
        return float(self.edges[-1])

    def panel_index(self, x: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.edges, x, side="right") - 1, 0, self.edges.size - 2)

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        flat = np.clip(x.ravel(), self.a, self.b)
        k = self.panel_index(flat)
        out = self.values[k] + _panels(self.f, self.edges[k], flat, k == 0, self.order, self.beta)
        return out.reshape(x.shape)

    def solve(self, u, *, max_iter: int = 200) -> np.ndarray:
        """``x`` with ``F(x) = u`` for ``u`` in ``[F(a), F(b)]`` (safeguarded Newton).

        Brackets each root between panel edges, starts from the secant there, takes
        Newton steps with ``F' = f`` and bisects whenever a step leaves the bracket,
        so it converges even where ``f -> 0`` (a flat ``F``).
        """
        u = np.asarray(u, dtype=float)
        target = np.clip(u.ravel(), self.values[0], self.values[-1])
        k = np.clip(np.searchsorted(self.values, target, side="right") - 1, 0, self.edges.size - 2)
        lo, hi = self.edges[k].copy(), self.edges[k + 1].copy()
        f_lo, f_hi = self.values[k] - target, self.values[k + 1] - target
        span = f_hi - f_lo
        with np.errstate(invalid="ignore", divide="ignore"):
            x = np.where(span > 0, lo - f_lo * (hi - lo) / span, lo)
        x = np.clip(x, lo, hi)
        active = np.arange(x.size)
        for _ in range(max_iter):
            if active.size == 0:
                break
            xa = x[active]
            residual = self(xa) - target[active]
            lo[active] = np.where(residual <= 0, xa, lo[active])
            hi[active] = np.where(residual >= 0, xa, hi[active])
            with np.errstate(invalid="ignore", divide="ignore"):
                step = residual / self.f(xa)
                new = xa - step
            bad = ~np.isfinite(new) | (new < lo[active]) | (new > hi[active])
            new = np.where(bad, 0.5 * (lo[active] + hi[active]), new)
            x[active] = new
            tol = 4e-16 * np.abs(new) + 1e-300
            done = (residual == 0) | (np.abs(new - xa) <= tol) | (hi[active] - lo[active] <= tol)
            active = active[~done]
        return x.reshape(u.shape)


def _floor(keep: list, left: np.ndarray, both: np.ndarray, rtol: float, local: bool) -> np.ndarray:
    """Absolute tolerance of each active panel: ``1e-2 rtol F(left)`` (or ``F(b)``).

    Relative to the integral *up to* the panel, so a singular end converges while
    ``F`` keeps its relative accuracy next to ``a`` (where ``F`` is small); with
    ``local=False`` relative to the whole integral.
    """
    lefts = np.concatenate([left] + [np.concatenate([k[0], k[1]]) for k in keep])
    values = np.concatenate([both] + [np.concatenate([k[3], k[4]]) for k in keep])
    if not local:
        return np.full(left.shape, max(1e-2 * rtol * abs(float(values.sum())), 1e-300))
    order = np.argsort(lefts, kind="stable")
    before = np.empty_like(values)
    before[order] = np.cumsum(values[order]) - values[order]
    return np.maximum(1e-2 * rtol * np.abs(before[: left.size]), 1e-300)


def integrate(f: Integrand, a: float, b: float, *, breakpoints=(), beta: float = 0.0,
              order: int = DEFAULT_ORDER, rtol: float = DEFAULT_RTOL,
              initial: int = 4, max_panels: int = DEFAULT_MAX_PANELS,
              local: bool = True) -> Cumulative:
    """Cumulative integral of ``f >= 0`` on ``[a, b]`` by adaptive composite Gauss rules.

    Parameters
    ----------
    f : callable
        Vectorised integrand, ``(N,) float64 -> (N,) float64``, finite inside ``(a, b)``.
    a, b : float
        Interval, ``a < b`` (same unit as ``x``, mm here).
    breakpoints : sequence of float
        Points where ``f`` is not smooth (knots of a spline); panels start there.
    beta : float
        ``f ~ (x - a)**beta`` at ``a`` (``beta > 0`` switches on the Jacobi pole panel).
    order : int
        Gauss nodes per panel (knob: more nodes, fewer panels).
    rtol : float
        Relative tolerance per panel.
    initial : int
        Panels per span between breakpoints before refinement (1 with over 15 breakpoints).
    max_panels : int
        Refinement budget beyond the initial panels; exhausted, the result is returned
        with ``converged = False``.
    local : bool
        Keep ``F(x)`` relatively accurate for all ``x`` (True), or only relative to
        ``F(b)`` (False: enough for a height, and robust to noise where ``F`` is tiny).
    """
    spans = np.unique(np.concatenate([[a, b], np.asarray(breakpoints, float)]))
    spans = spans[(spans >= a) & (spans <= b)]
    if spans.size > 16:  # many breakpoints (spline knots) already resolve the integrand
        initial = 1
    frac = np.linspace(0.0, 1.0, initial + 1)
    edges = (spans[:-1, None] + np.diff(spans)[:, None] * frac).ravel()
    edges = np.unique(edges)
    left, right = edges[:-1], edges[1:]
    whole = _panels(f, left, right, left == a, order, beta)
    keep: list[tuple[np.ndarray, ...]] = []
    error = 0.0
    converged = False
    budget = left.size + max_panels
    stalled, last_diff = 0, math.inf
    for _ in range(_MAX_LEVELS):
        mid = 0.5 * (left + right)
        halves = np.stack([_panels(f, left, mid, left == a, order, beta),
                           _panels(f, mid, right, np.zeros_like(mid, bool), order, beta)])
        both = halves.sum(axis=0)
        diff = np.abs(whole - both)
        ok = diff <= np.maximum(rtol * np.abs(both), _floor(keep, left, both, rtol, local))
        ok |= (right - left) <= 8e-16 * max(abs(a), abs(b))  # cannot split further
        error += float(diff[ok].sum())
        keep.append((left[ok], mid[ok], right[ok], halves[0][ok], halves[1][ok]))
        if ok.all():
            converged = True
            break
        bad = ~ok
        # Rounding noise above rtol shows as a total disagreement that halving many
        # panels no longer shrinks (a singularity or a jump shrinks it by >= 2 a level).
        total_diff = float(diff[bad].sum())
        stalled = stalled + 1 if bad.sum() >= 64 and total_diff > 0.7 * last_diff else 0
        last_diff = total_diff
        if stalled >= 3 or sum(k[0].size for k in keep) + 2 * int(bad.sum()) > budget:
            error += float(diff[bad].sum())
            keep.append((left[bad], mid[bad], right[bad], halves[0][bad], halves[1][bad]))
            break
        left = np.concatenate([left[bad], mid[bad]])
        right = np.concatenate([mid[bad], right[bad]])
        whole = np.concatenate([halves[0][bad], halves[1][bad]])
    else:
        error += float(np.abs(whole).sum())
        keep.append((left, 0.5 * (left + right), right, whole / 2, whole / 2))
    lefts = np.concatenate([np.concatenate([k[0], k[1]]) for k in keep])
    pieces = np.concatenate([np.concatenate([k[3], k[4]]) for k in keep])
    order_ = np.argsort(lefts, kind="stable")
    lefts, pieces = lefts[order_], pieces[order_]
    edges = np.append(lefts, b)
    values = np.concatenate([[0.0], np.cumsum(pieces)])
    return Cumulative(f, edges, values, order, float(beta), converged, error)
