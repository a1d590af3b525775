"""Parameter validation shared by the pattern builders (messages name value and range)."""
from __future__ import annotations

import math

from maskgen.errors import PatternError


def positive_length(name: str, value: float, *, upper: float = 10_000.0) -> float:
    """A length in mm, finite, in (0, upper]."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or not 0 < value <= upper:
        raise PatternError(f"{name}={value!r} must be a length in mm in (0, {upper:g}]")
    return float(value)


def positive_count(name: str, value: int, *, upper: int = 10_000) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= upper:
        raise PatternError(f"{name}={value!r} must be an integer in [1, {upper}]")
    return value
