"""Chords of curved interfaces as read back from mask files.

A polygonised compatible curve is a chain of chords, each at the compatible angle to
the director at its own midpoint.  Writers may split a chord (GDSII fractures
polygons of more than 199 points; DXF and GDS round to 1 nm): a piece of a chord has
its midpoint elsewhere, where the director has turned, so it would look
incompatible by up to half the chord's turn.  The checker therefore joins
consecutive segments that lie on one line (within ``tol`` mm, the files' rounding)
before judging them against a patterned director (docs/director.md §4).
"""
from __future__ import annotations

import numpy as np


def merge_split_chords(segs: np.ndarray, tol: float) -> np.ndarray:
    """Join runs of consecutive collinear segments ``(N, 2, 2)`` mm into one each.

    Segment k+1 continues segment k when it starts where k ends and the shared
    vertex lies within ``tol`` mm of the line joining the run's first point to the
    segment's end.  Returns ``(M, 2, 2)``, M <= N, in the same order.
    """
    if len(segs) < 2:
        return segs
    out = [segs[0].copy()]
    for seg in segs[1:]:
        run = out[-1]
        if np.array_equal(run[1], seg[0]):
            d = seg[1] - run[0]
            n = float(np.hypot(d[0], d[1]))
            if n > 0:
                v = seg[0] - run[0]
                off = abs(d[0] * v[1] - d[1] * v[0]) / n
                ahead = float(v @ d) > 0 and float((seg[1] - seg[0]) @ d) > 0
                if off <= tol and ahead:
                    run[1] = seg[1]
                    continue
        out.append(seg.copy())
    return np.array(out)
