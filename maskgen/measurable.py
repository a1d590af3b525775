"""What a measurement can trust: finite coordinates within a stated bound of the sheet.

The checker and the mask readers refuse geometry they cannot fully measure with
:class:`~maskgen.errors.UnmeasurableError` (``"could not measure: ..."``, exit code 2)
instead of judging what is left of it: a coordinate near 1e308 made shapely's union
overflow and drop a bow-tie's offending edges, and a check then passed.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from maskgen.errors import UnmeasurableError

#: Largest sheet a mask file may describe, mm: the pattern builders' own bound.
MAX_SHEET_MM = 10_000.0
#: Lit coordinates may lie at most this many sheet sizes from the sheet's centre;
#: beyond it float64 geometry loses the sheet's detail (1e308 overflowed to inf).
COORDINATE_BOUND_SHEETS = 1e4


def unmeasurable(source: str, reason: str) -> UnmeasurableError:
    """The one message form for geometry a check cannot fully measure."""
    return UnmeasurableError(f"could not measure: {source}: {reason}")


def check_measurable(lit_rings: Sequence[np.ndarray], sheet_rings: Sequence[np.ndarray],
                     source: str) -> None:
    """Refuse ring coordinates a measurement cannot trust, before any geometry is built.

    Every coordinate must be finite; the sheet (its rings' bounding box, or the lit
    rings' when the file has no sheet) must span at most :data:`MAX_SHEET_MM`; and every
    lit coordinate must lie within :data:`COORDINATE_BOUND_SHEETS` sheet sizes of the
    sheet's centre.  Checked on the raw rings, so no far-away shape can make the union
    overflow and drop another shape's edges.

    Raises
    ------
    UnmeasurableError
        ``"could not measure: <source>: ..."`` naming the offending value.
    """
    for what, rings in (("lit", lit_rings), ("sheet", sheet_rings)):
        for ring in rings:
            ring = np.asarray(ring, dtype=float)
            bad = ~np.isfinite(ring)
            if bad.any():
                raise unmeasurable(source, f"a {what} coordinate is {float(ring[bad][0])!r} "
                                           "(not a finite number)")
    frame = [np.asarray(r, float).reshape(-1, 2) for r in (sheet_rings or lit_rings)]
    if not frame or not sum(len(r) for r in frame):
        return
    pts = np.concatenate(frame)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        size = float(np.max(hi - lo))
    where = "the sheet" if sheet_rings else "the lit region (no sheet layer: its bounding box is the sheet)"
    if not size <= MAX_SHEET_MM:
        raise unmeasurable(source, f"{where} spans {size:.3g} mm; a sheet spans at most "
                                   f"{MAX_SHEET_MM:g} mm")
    if not lit_rings:
        return
    centre = 0.5 * (lo + hi)
    bound = COORDINATE_BOUND_SHEETS * max(size, 1e-9)
    lit = np.concatenate([np.asarray(r, float).reshape(-1, 2) for r in lit_rings])
    far = np.max(np.abs(lit - centre), axis=1)
    k = int(np.argmax(far))
    if far[k] > bound:
        x, y = lit[k]
        raise unmeasurable(source, f"a lit vertex at ({x:.6g}, {y:.6g}) mm lies "
                                   f"{far[k]:.3g} mm from the sheet's centre, beyond "
                                   f"{COORDINATE_BOUND_SHEETS:g} x the sheet size "
                                   f"({bound:.6g} mm)")
