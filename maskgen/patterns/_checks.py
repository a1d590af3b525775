"""Parameter validation shared by the pattern builders (messages name value and range)."""
from __future__ import annotations

import math

from maskgen.errors import PatternError


#: Shortest length a pattern takes, mm: 1 um, below any mask's resolution (1e-308 mm
#: made shapely drop the geometry's rings and fail).
MIN_LENGTH_MM = 1e-3


def positive_length(name: str, value: float, *, upper: float = 10_000.0,
                    lower: float = MIN_LENGTH_MM) -> float:
    """A length in mm, finite, in [lower, upper]."""
    if (not isinstance(value, (int, float)) or not math.isfinite(value)
            or not (value > 0 and lower <= value <= upper)):
        if isinstance(value, (int, float)) and 0 < value < lower:
            raise PatternError(f"{name}={value!r} must be a length in mm in [{lower:g}, {upper:g}]")
        raise PatternError(f"{name}={value!r} must be a length in mm in (0, {upper:g}]")
    return float(value)


def positive_count(name: str, value: int, *, upper: int = 10_000) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= upper:
        raise PatternError(f"{name}={value!r} must be an integer in [1, {upper}]")
    return value
