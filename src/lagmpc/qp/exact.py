"""An exact dense QP solver: least-distance programming by non-negative least squares.

``min 1/2 x^T E x + F^T x  s.t.  M x <= gamma`` with ``E = R^T R`` becomes, for
``z = R (x - x0)``, ``x0 = -E^-1 F``, the least-distance problem ``min ||z||`` subject to
``G z >= h`` (``G = -M R^-1``, ``h = M x0 - gamma``). Lawson and Hanson (*Solving Least Squares
Problems*, 1974, ch. 23) solve it exactly and finitely through one NNLS problem

    min_{u >= 0} || [G^T; h^T] u - e_{n+1} ||,

whose residual ``r`` gives ``z = -r[:n] / r[n]`` and the multipliers ``u / -r[n]``; a zero
residual proves infeasibility. The NNLS is scipy's Lawson-Hanson active-set solver. The
active set it finds is then polished by one equality-constrained solve.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from .._validation import FloatArray
from ._setup import DenseQPData
from .result import QPResult, QPStatus

__all__ = ["ExactSolver"]


class ExactSolver:
    """Exact solution of ``min 1/2 x^T E x + F^T x  s.t.  M x <= gamma``.

    Parameters
    ----------
    E : array_like, shape (n, n)
        Symmetric positive definite Hessian.
    M : array_like, shape (n_rows, n)
        Constraint rows.
    feasibility_tol : float
        Largest accepted violation, relative to ``1 + |gamma_i|`` (default 1e-9).

    Examples
    --------
    >>> import numpy as np
    >>> r = ExactSolver(np.eye(2), [[1.0, 1.0]]).solve(np.array([-1.0, -1.0]), np.array([1.0]))
    >>> r.status.value, np.round(r.x, 12)
    ('optimal', array([0.5, 0.5]))
    """

    def __init__(self, E: FloatArray, M: FloatArray, *, feasibility_tol: float = 1e-9) -> None:
        self.data = DenseQPData(E, M)
        if not np.isscalar(feasibility_tol) or not feasibility_tol > 0:
            raise ValueError(
                f"Parameter feasibility_tol must be a positive float, got {feasibility_tol!r}")
        self.feasibility_tol = float(feasibility_tol)

    def solve(self, F: FloatArray, gamma: FloatArray, *,
              warm_start: FloatArray | None = None) -> QPResult:
        """Solve for one right-hand side (``warm_start`` is accepted and ignored)."""
        d = self.data
        F, gamma = d.check_rhs(F, gamma)
        x0 = -d.E_inv @ F
        if d.n_rows == 0:
            return QPResult(x0, np.zeros(0), QPStatus.OPTIMAL, 0, 0.0, 0)
        finite = np.isfinite(gamma)
        gs = np.where(finite, gamma, 0.0) * d.d
        K = gs - d.Ms @ x0  # slack of x0 (scaled)
        lam = np.zeros(d.n_rows)
        if (K[finite] >= 0).all():
            return QPResult(x0, lam, QPStatus.OPTIMAL, 0, _violation(d, x0, gamma), 0)
        idx = np.nonzero(finite)[0]
        G = -d.G[idx]  # rows: (-M R^-1) scaled, unit norm
        h = -K[idx]
        n = d.n
        A = np.vstack([G.T, h[None, :]])  # (n+1, n_c)
        b = np.zeros(n + 1)
        b[n] = 1.0
        u, _ = scipy.optimize.nnls(A, b, maxiter=50 * (A.shape[1] + n + 1))
        r = A @ u - b
        if -r[n] <= 1e-12:
            return QPResult(x0, lam, QPStatus.INFEASIBLE, int(np.count_nonzero(u)),
                            _violation(d, x0, gamma), 0)
        lam_c = u / (-r[n])
        active = idx[lam_c > 0]
        lam[idx] = lam_c
        x = x0 - d.Ps @ lam
        # Polish on the active set: Hs_AA lam_A = -K_A.
        if active.size:
            HA = d.Hs[np.ix_(active, active)]
            lam_A, *_ = np.linalg.lstsq(HA, -K[active], rcond=None)
            if (lam_A >= 0).all():
                lam2 = np.zeros(d.n_rows)
                lam2[active] = lam_A
                x2 = x0 - d.Ps @ lam2
                if _violation(d, x2, gamma) <= _violation(d, x, gamma) + 1e-15:
                    x, lam = x2, lam2
        viol = _violation(d, x, gamma)
        ok = viol <= self.feasibility_tol * (1.0 + float(np.max(np.abs(gamma[finite]))))
        status = QPStatus.OPTIMAL if ok else QPStatus.NUMERICAL_ERROR
        return QPResult(x, lam * d.d, status, int(active.size), viol,
                        int(np.count_nonzero(lam)))


def _violation(d: DenseQPData, x: FloatArray, gamma: FloatArray) -> float:
    g = np.where(np.isfinite(gamma), gamma, np.inf)
    return float(max(0.0, np.max(d.M @ x - g)))
