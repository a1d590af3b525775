"""Sparse linear solves for the Newton steps: SuperLU, reused as a PCG preconditioner.

The Hessian's pattern is fixed and its values change slowly from one Newton step to
the next, but scipy's SuperLU cannot reuse a symbolic analysis.  So the last
factorisation is kept and used to precondition conjugate gradients on the new
matrix; only when CG stalls (or meets negative curvature) is the matrix factorised
again.  A fresh factorisation in symmetric mode with diagonal pivots is an
``L D L^T``, whose pivot signs tell whether the matrix is positive definite.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from maskgen._cio import captured_fds
from maskgen.errors import ResourceError


class NewtonLinearSolver:
    """Solve ``(H + shift I) p = rhs`` with ``pinned`` DOFs held at zero.

    Parameters
    ----------
    n : int
        Number of DOFs.
    pinned : (6,) int64
        DOFs removed (their rows and columns become identity rows).
    reuse : bool
        Precondition CG with the last factorisation before factorising anew.
    cg_rtol : float
        Relative residual at which a CG solve is accepted (inexact Newton).
    cg_maxiter : int
        CG iterations before giving up and factorising.  One iteration (two
        triangular solves and a product) costs about 1/30 of a factorisation on
        meshes of 500-5,000 vertices (measured), hence the default; a count, not a
        timer, so that runs are reproducible.
    """

    def __init__(self, n: int, pinned: np.ndarray, *, reuse: bool = True,
                 cg_rtol: float = 1e-4, cg_maxiter: int = 30) -> None:
        self.n, self.pinned = n, np.asarray(pinned)
        self.reuse, self.cg_rtol, self.cg_maxiter = reuse, cg_rtol, cg_maxiter
        self._structure = None
        self._lu = None
        self.factorisations = 0
        self.cg_iterations = 0

    def _masks(self, h: sp.csr_matrix):
        key = (h.nnz, hash(h.indptr.tobytes()))
        if self._structure is None or self._structure[0] != key:
            rows = np.repeat(np.arange(self.n), np.diff(h.indptr))
            pin = np.zeros(self.n, bool)
            pin[self.pinned] = True
            diag = np.flatnonzero(rows == h.indices)
            self._structure = (key, pin[rows] | pin[h.indices], diag, diag[pin[rows[diag]]])
        return self._structure[1:]

    def _prepare(self, h, shift: float) -> sp.csr_matrix:
        h = h.tocsr()
        if not h.has_sorted_indices:
            h.sort_indices()
        off, diag, diag_pinned = self._masks(h)
        data = h.data.copy()
        data[off] = 0.0
        data[diag] += shift
        data[diag_pinned] = 1.0
        return sp.csr_matrix((data, h.indices, h.indptr), shape=h.shape)

    def _pcg(self, mat: sp.csr_matrix, rhs: np.ndarray):
        """Preconditioned CG; None on negative curvature or no convergence."""
        x = np.zeros_like(rhs)
        r = rhs.copy()
        z = self._lu.solve(r)
        d = z.copy()
        rz = r @ z
        target = self.cg_rtol * np.linalg.norm(rhs)
        for k in range(1, self.cg_maxiter + 1):
            md = mat @ d
            curvature = d @ md
            if not curvature > 0:
                return None
            step = rz / curvature
            x += step * d
            r -= step * md
            if np.linalg.norm(r) <= target:
                self.cg_iterations += k
                if k > self.cg_maxiter // 2:    # drifting away from the factorised matrix
                    self._lu = None
                return x
            z = self._lu.solve(r)
            rz, rz_old = r @ z, rz
            d = z + (rz / rz_old) * d
        return None

    def solve(self, h, rhs: np.ndarray, shift: float = 0.0, *, inertia: bool = True):
        """Return ``(p, positive_definite)``; ``p`` is None if the matrix is singular.

        ``positive_definite`` is exact after a factorisation and "no negative
        curvature met" after a CG solve.  ``inertia=False`` (a matrix positive
        semi-definite by construction, shifted) skips reading the pivots, which copies
        the whole U factor out of SuperLU (~1 s at 20k vertices), and reports True.
        """
        mat = self._prepare(h, shift)
        rhs = np.array(rhs, dtype=np.float64)
        rhs[self.pinned] = 0.0
        if self.reuse and self._lu is not None:
            p = self._pcg(mat, rhs)
            if p is not None:
                p[self.pinned] = 0.0
                return p, True
        try:
            with captured_fds(1, 2):  # SuperLU prints "Can't expand MemType" when out of memory
                lu = sla.splu(mat.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                              options=dict(SymmetricMode=True))
        except RuntimeError:            # exactly singular
            self._lu = None
            return None, False
        except (MemoryError, SystemError):  # SuperLU's failed malloc surfaces as SystemError
            raise ResourceError(
                f"the sparse factorisation of a {mat.shape[0]}-unknown Hessian ran out of memory "
                "(the process may use less than --max-memory says); use a larger --mesh-size "
                "or --quality draft") from None
        self.factorisations += 1
        definite = (not inertia) or bool(np.all(lu.perm_r == lu.perm_c)
                                          and np.all(lu.U.diagonal() > 0))
        self._lu = lu if definite else None
        p = lu.solve(rhs)
        p[self.pinned] = 0.0
        return p, definite
