"""Hildreth's quadratic programming procedure (seed paper eqs. 35-37; Hildreth 1957).

Dual coordinate ascent on ``max_{lam >= 0} -1/2 lam^T H lam - lam^T K`` with
``H = M E^-1 M^T`` and ``K = gamma + M E^-1 F``; the primal point is
``x = -E^-1 (F + M^T lam)``. Unlike the public copies of Wang's ``QPhild`` this one

* returns the unconstrained minimiser only when it is feasible,
* warm-starts from given multipliers (the previous control step's),
* stops on a test of optimality and feasibility, not on the size of the last step,
* reports ``ITERATION_LIMIT`` when the sweep cap is hit, or ``INFEASIBLE`` when at the cap
  the multipliers have grown along a direction that an NNLS Farkas certificate confirms,

Hildreth's method converges linearly, slowly when active rows are nearly parallel (bounds
at consecutive instants of a smooth Laguerre basis): on the binding quadrotor scenarios it
hits its cap on most constrained steps, which is why the controllers fall back to the exact
dual active-set solver (:class:`~lagmpc.qp.ActiveSetSolver`).

Convergence test (rows scaled so that ``H`` has a unit diagonal, ``s = gamma - M x``):
``max(0, -s) <= tol_E`` and ``sum(lam |s|) + max(lam) sum(max(0, -s)) <= tol_E^2``, where
``tol_E = tol * sqrt(lambda_min(E))``. The left-hand side of the second test estimates
``||x - x*||_E^2`` (it is exact for feasible ``x`` with ``lam = lam*``), so at convergence
``||x - x*||_2`` is about ``tol`` or less.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from ..validation import FloatArray, as_int, as_positive_float
from ._hildreth_kernel import hildreth_sweeps
from ._setup import DenseQPData
from .result import QPResult, QPStatus

__all__ = ["HildrethSolver", "farkas_certificate"]


class HildrethSolver:
    """Hildreth's method for ``min 1/2 x^T E x + F^T x subject to M x <= gamma``.

    Build once for fixed ``E`` and ``M``; each :meth:`solve` takes a new ``F`` and ``gamma``.

    Parameters
    ----------
    E : array_like, shape (n, n)
        Symmetric positive definite Hessian.
    M : array_like, shape (n_rows, n)
        Constraint rows (no all-zero row).
    max_sweeps : int
        Cap on full sweeps over the rows (default 500).
    tol : float
        Target accuracy of ``x`` in the Euclidean norm (default 1e-8); see module notes.
    infeasibility_ratio : float
        Farkas test ratio (default 1e-6): INFEASIBLE means no feasible point lies within
        E-distance ``1/infeasibility_ratio`` of the unconstrained minimiser.
    factor : array_like, shape (n, n), optional
        Accurate upper-triangular ``R`` with ``E = R^T R`` (see ``DenseQPData``).

    Examples
    --------
    >>> import numpy as np
    >>> s = HildrethSolver(np.eye(2), [[1.0, 1.0]])
    >>> r = s.solve(np.array([-1.0, -1.0]), np.array([1.0]))
    >>> r.status.value, np.round(r.x, 6)
    ('optimal', array([0.5, 0.5]))
    """

    def __init__(self, E: FloatArray, M: FloatArray, *, max_sweeps: int = 500,
                 tol: float = 1e-8, infeasibility_ratio: float = 1e-6,
                 factor: FloatArray | None = None) -> None:
        self.data = DenseQPData(E, M, factor=factor)
        self.max_sweeps = as_int("max_sweeps", max_sweeps, minimum=1)
        self.tol = as_positive_float("tol", tol)
        self.infeasibility_ratio = as_positive_float("infeasibility_ratio", infeasibility_ratio)
        self.tol_E = self.tol * np.sqrt(self.data.lam_min_E)
        self._Hs = np.ascontiguousarray(self.data.Hs)

    def solve(self, F: FloatArray | None, gamma: FloatArray, *,
              warm_start: FloatArray | None = None, w: FloatArray | None = None) -> QPResult:
        """Solve for one right-hand side.

        Parameters
        ----------
        F : ndarray, shape (n,), or None
            Linear term (or give ``w``).
        gamma : ndarray, shape (n_rows,)
            ``+inf`` entries are inactive rows.
        warm_start : ndarray, shape (n_rows,), optional
            Multipliers to start from (e.g. the previous result's ``multipliers``).
        w : ndarray, shape (n,), optional
            Whitened linear term ``R^-T F`` in place of ``F``, with ``R`` the factor of ``E``.
        """
        d = self.data
        x0, gamma = d.start(F, gamma, w)
        if d.n_rows == 0:
            return QPResult(x0, np.zeros(0), QPStatus.OPTIMAL, 0, 0.0, 0)
        gs = np.where(np.isfinite(gamma), gamma, 1e300) * d.d
        s = gs - d.Ms @ x0
        if s.min() >= -self.tol_E:
            return QPResult(x0, np.zeros(d.n_rows), QPStatus.OPTIMAL, 0,
                            d.violation(x0, gamma), 0)
        K = s.copy()
        lam = np.zeros(d.n_rows)
        if warm_start is not None:
            w = np.asarray(warm_start, dtype=float)
            if w.shape != (d.n_rows,):
                raise ValueError(
                    f"Parameter warm_start has shape {w.shape} but should be ({d.n_rows},)")
            lam = np.maximum(np.nan_to_num(w / d.d, nan=0.0, posinf=0.0), 0.0)
            lam[~np.isfinite(gamma)] = 0.0
            s = s + d.Hs @ lam
        code, done = hildreth_sweeps(self._Hs, K, s, lam, self.max_sweeps, self.tol_E, d.h_sum)
        if code == 0:
            status = QPStatus.OPTIMAL
        elif farkas_certificate(d, K, lam, self.infeasibility_ratio, tol=self.tol_E):
            status = QPStatus.INFEASIBLE
        else:
            status = QPStatus.ITERATION_LIMIT
        x = x0 - d.Ps @ lam
        return QPResult(x, lam * d.d, status, done, d.violation(x, gamma),
                        int(np.count_nonzero(lam)))


def farkas_certificate(d: DenseQPData, K: FloatArray, lam: FloatArray, ratio: float, *,
                       tol: float = 0.0) -> bool:
    """Whether the rows that carry multipliers prove the constraints infeasible.

    Seeks ``y >= 0``, ``sum(y) = 1`` on the support of ``lam`` minimising ``||M^T y||_{E^-1}``
    (one NNLS), and accepts it when ``-K^T y > tol`` and ``||M^T y||_{E^-1} <= ratio *
    (-K^T y)``: then no point within E-distance ``1/ratio`` of the unconstrained minimiser
    is feasible. ``tol`` (scaled units, e.g. the solver's ``tol_E``) is the rounding level of
    ``K^T y``: a row and its exact opposite with equal bounds give ``M^T y = 0`` and
    ``K^T y = 0`` up to rounding, which is no proof.
    """
    S = np.nonzero(lam > 0)[0]
    if S.size == 0:
        return False
    G = d.G[S]  # unit rows, M R^-1 scaled
    A = np.vstack([G.T, np.ones((1, S.size))])
    b = np.zeros(A.shape[0])
    b[-1] = 1.0
    y, _ = scipy.optimize.nnls(A, b, maxiter=50 * (A.shape[0] + A.shape[1]))
    total = y.sum()
    if total <= 0.5:
        return False
    y /= total
    Ky = float(K[S] @ y)
    return -Ky > tol and float(np.linalg.norm(G.T @ y)) <= ratio * (-Ky)
