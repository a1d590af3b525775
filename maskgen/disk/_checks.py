"""Validation and message helpers shared by the disk modules (messages name value and range)."""
from __future__ import annotations

import math

import numpy as np

from maskgen.errors import DesignError
from maskgen.material import NU_RANGE


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


def length(name: str, value, *, allow_zero: bool = False) -> float:
    """A finite length in mm, ``> 0`` (or ``>= 0`` with ``allow_zero``)."""
    if not _is_number(value) or not math.isfinite(value) or value < 0 or (
            value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise DesignError(f"{name}={value!r} must be a finite length in mm {bound}")
    return float(value)


def fraction(name: str, value, *, low_open: bool = True) -> float:
    """A finite number in ``(0, 1]`` (or ``[0, 1]`` with ``low_open=False``)."""
    ok = _is_number(value) and math.isfinite(value) and value <= 1 and (
        value > 0 if low_open else value >= 0)
    if not ok:
        interval = "(0, 1]" if low_open else "[0, 1]"
        raise DesignError(f"{name}={value!r} must be a finite number in {interval}")
    return float(value)


def poisson(nu) -> float:
    """The exponent ``nu`` of ``lambda_perp = lambda_par**-nu`` (docs/physics.md §1), in
    the physical range :data:`maskgen.material.NU_RANGE`."""
    lo, hi = NU_RANGE
    if not _is_number(nu) or not math.isfinite(nu) or not lo <= nu <= hi:
        raise DesignError(f"nu={nu!r} must be a finite number >= {lo:g} and <= {hi:g} (the "
                          "physical range: 0 barromorph, 0.5 LCE, ~2 photo-glass)")
    return float(nu)


def tolerance(name: str, value) -> float:
    """A relative tolerance in [1e-15, 1e-3]."""
    if not _is_number(value) or not 1e-15 <= value <= 1e-3:
        raise DesignError(f"{name}={value!r} must be a number in [1e-15, 1e-3]")
    return float(value)


def count(name: str, value, *, lower: int = 2, upper: int = 10_000_000) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not (
            lower <= value <= upper):
        raise DesignError(f"{name}={value!r} must be an integer in [{lower}, {upper}]")
    return int(value)


def runs(x: np.ndarray, mask: np.ndarray, *, limit: int = 3) -> str:
    """``"[a, b] u [c, d]"``: the sampled ranges of sorted ``x`` where ``mask`` holds."""
    x = np.asarray(x, float)
    mask = np.asarray(mask, bool)
    if not mask.any():
        return "(none)"
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.view(np.int8), [0]])))
    starts, stops = edges[::2], edges[1::2] - 1
    parts = [f"[{x[i]:.6g}, {x[j]:.6g}]" for i, j in zip(starts[:limit], stops[:limit])]
    more = f" and {len(starts) - limit} more" if len(starts) > limit else ""
    return " u ".join(parts) + more
