"""Nested-dissection ordering of the Hessian's unknowns, from the flat reference sheet.

A sparse factorisation's fill (and so its time and memory) depends on the order of the
unknowns.  The Hessian couples each vertex to those in its faces' six-vertex stencils;
the sheet is planar, so cutting it along a line of vertices splits the matrix graph in
two (George 1973, "Nested dissection of a regular finite element mesh"): number one
half, then the other, then the separator; recurse in each half.  On a planar graph
this gives O(n log n) fill against the O(n^1.5) or so of minimum-degree orderings
that do not see the geometry.  Measured on a 20k-vertex sphere-cap Hessian:
SuperLU fill 44.5M -> 39.5M entries and 5.3 -> 3.3 CPU s against scipy's
``MMD_AT_PLUS_A`` (bench/RESULTS.md, "relax_scale linear algebra"); METIS's order
(through CHOLMOD, not a dependency) gives ~10 % less fill again.

Each cut is a median split along the longer side of the part's bounding box; the
separator is the vertices of one half with a neighbour (in the matrix graph) on the
other half, from whichever half has fewer, so it disconnects the two halves in the matrix, not only in the
mesh.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

#: Parts of at most this many vertices are not cut further (a dense-ish block of
#: 3 * 64 unknowns: cutting smaller only adds bookkeeping).
LEAF_VERTICES = 64


def vertex_graph(indptr: np.ndarray, indices: np.ndarray, n_vertices: int) -> sp.csr_matrix:
    """Vertex adjacency ``(N, N)`` CSR (bool) of a vertex-major 3-DOF-per-vertex pattern."""
    rows = np.repeat(np.arange(len(indptr) - 1) // 3, np.diff(indptr))
    graph = sp.csr_matrix((np.ones(len(rows), bool), (rows, np.asarray(indices) // 3)),
                          shape=(n_vertices, n_vertices))
    graph.sum_duplicates()
    return graph


def nested_dissection(points: np.ndarray, graph: sp.csr_matrix,
                      leaf: int = LEAF_VERTICES) -> np.ndarray:
    """Vertex order ``(N,) int64`` (a permutation): eliminate ``order[0]`` first.

    ``points (N, 2)`` reference positions mm, ``graph (N, N)`` CSR adjacency (symmetric).
    """
    points = np.asarray(points, dtype=np.float64)[:, :2]
    n = len(points)
    indptr, indices = graph.indptr, graph.indices
    side = np.zeros(n, np.int8)        # scratch: 1 on the other half of the part being cut
    out: list[np.ndarray] = []

    def order(part: np.ndarray) -> None:
        # An explicit stack of (part, is_separator): halves first, then the separator.
        stack = [(part, False)]
        while stack:
            part, done = stack.pop()
            if done or len(part) <= leaf:
                out.append(part)
                continue
            p = points[part]
            axis = int(np.argmax(p.max(axis=0) - p.min(axis=0)))
            rank = np.argsort(p[:, axis], kind="stable")
            left, right = part[rank[: len(part) // 2]], part[rank[len(part) // 2:]]
            sep_l, keep_l = _boundary(left, right, side, indptr, indices)
            sep_r, keep_r = _boundary(right, left, side, indptr, indices)
            if len(sep_l) <= len(sep_r):
                sep, small, other = sep_l, keep_l, right
            else:
                sep, small, other = sep_r, keep_r, left
            # popped last-in first-out: the separator comes out after both halves
            stack.append((sep, True))
            stack.append((other, False))
            if len(small):
                stack.append((small, False))

    order(np.arange(n))
    perm = np.concatenate(out) if out else np.zeros(0, np.int64)
    return perm.astype(np.int64)


def _boundary(part, other, side, indptr, indices):
    """``(separator, rest)`` of ``part``: its vertices with a neighbour in ``other``."""
    side[other] = 1
    starts, ends = indptr[part], indptr[part + 1]
    counts = ends - starts
    nbr = indices[np.repeat(ends - counts.cumsum(), counts) + np.arange(counts.sum())]
    hit = np.maximum.reduceat(side[nbr], np.r_[0, counts.cumsum()[:-1]]) > 0
    side[other] = 0
    return part[hit], part[~hit]


def dof_permutation(vertex_order: np.ndarray) -> np.ndarray:
    """DOF order ``(3N,)`` from a vertex order: the three coordinates of a vertex together."""
    return (3 * np.asarray(vertex_order)[:, None] + np.arange(3)).ravel()
