"""Positive semi-definite projection of element Hessian blocks (``HessianProjection.CLAMP``).

Each block's negative eigenvalues are clamped to zero (batched ``np.linalg.eigh``, one
LAPACK call per block).  Blocks known to be PSD are skipped: a stretching block is PSD
whenever its face's stress is (``energy._stretch_terms``), which on relaxed or nearly
isometric sheets is about half the faces.

Measured and not kept (bench/RESULTS.md, "relax_scale PSD projection"): clamping in
each element's coordinates relative to its first vertex (the lower-right
``3(k-1)``-square block, translations being in the null space: 6 x 6 eigenproblems
for stretching instead of 9 x 9, 9 x 9 for hinges instead of 12 x 12).  It is PSD
too and cheaper, but a different projection (the nearest PSD matrix in another
metric), and from a flat start it doubled the Newton iterations on the cone (59 -> 103,
43 -> 92, 49 -> 99, 59 -> 50 over four seeds): its projected steps reached the switch
to the true Hessian sooner and the true-Hessian phase then took longer.
"""
from __future__ import annotations

import numpy as np


#: Blocks per batched eigh: bounds the temporaries (eigenvectors, scaled copy, product)
#: to a few MB instead of three more copies of all blocks (~200 MB at 20k vertices).
CHUNK = 4096


def clamp(blocks: np.ndarray, needed: np.ndarray | None = None) -> np.ndarray:
    """Project symmetric blocks ``(B, n, n)`` to PSD by clamping eigenvalues at 0.

    ``needed (B,) bool`` marks the blocks to project; the others are returned as they
    are (the caller knows them PSD).  Returns a new array.
    """
    out = np.array(blocks, dtype=np.float64, copy=True)
    idx = np.arange(len(out)) if needed is None else np.flatnonzero(needed)
    for start in range(0, len(idx), CHUNK):
        part = idx[start:start + CHUNK]
        w, v = np.linalg.eigh(out[part])
        out[part] = np.matmul(v * np.maximum(w, 0.0)[:, None, :], v.transpose(0, 2, 1))
    return out
