"""The exact dense QP solver: Goldfarb and Idnani's dual active-set method.

See :mod:`lagmpc.qp._gi`. It works in the whitened variables ``xi = R z`` built from the
accurate factor ``R`` of ``E`` (so its accuracy does not suffer from an ill-conditioned
``E``) and warm-starts from the rows active in a previous solution.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..validation import FloatArray, as_int, as_positive_float
from ._gi import GI_INFEASIBLE, GI_OPTIMAL, gi_solve, gi_workspace
from ._setup import DenseQPData
from .result import QPResult, QPStatus
from .spec import DASET_NUMERICAL, exact_iteration_cap, exact_tolerance

__all__ = ["ActiveSetSolver"]


class ActiveSetSolver:
    """Exact solution of ``min 1/2 x^T E x + F^T x subject to M x <= gamma``.

    Parameters
    ----------
    E : array_like, shape (n, n)
        Symmetric positive definite Hessian.
    M : array_like, shape (n_rows, n)
        Constraint rows.
    feasibility_tol : float
        Largest accepted violation, relative to ``1 + |gamma_i|`` (default 1e-9); a result
        above it is reported as ``NUMERICAL_ERROR``.
    factor : array_like, shape (n, n), optional
        Accurate upper-triangular ``R`` with ``E = R^T R`` (see ``DenseQPData``).
    max_iter : int, optional
        Cap on active-set changes (default ``10 (n + n_rows)``).

    Examples
    --------
    >>> import numpy as np
    >>> r = ActiveSetSolver(np.eye(2), [[1.0, 1.0]]).solve(np.array([-1.0, -1.0]), np.array([1.0]))
    >>> r.status.value, np.round(r.x, 12)
    ('optimal', array([0.5, 0.5]))
    """

    def __init__(self, E: FloatArray, M: FloatArray, *, feasibility_tol: float = 1e-9,
                 factor: FloatArray | None = None, max_iter: int | None = None) -> None:
        self.data = DenseQPData(E, M, factor=factor)
        self.feasibility_tol = as_positive_float("feasibility_tol", feasibility_tol)
        d = self.data
        self.max_iter = (exact_iteration_cap(d.n, d.n_rows) if max_iter is None
                         else as_int("max_iter", max_iter, minimum=1))
        self._lam = np.zeros(d.n_rows)
        self._xi = np.zeros(d.n)
        self._G = np.ascontiguousarray(d.G)
        self._Hs = np.ascontiguousarray(d.Hs)
        self._wsf, self._wsi = gi_workspace(d.n, d.n_rows)

    def solve(self, F: FloatArray | None, gamma: FloatArray, *,
              warm_start: FloatArray | None = None, w: FloatArray | None = None) -> QPResult:
        """Solve for one right-hand side: ``F`` or its whitened form ``w = R^-T F``.

        ``warm_start`` (multipliers of a previous solution, shape (n_rows,)) makes the rows
        with positive multipliers the first candidates to enter the active set.
        """
        d = self.data
        x0, gamma = d.start(F, gamma, w)
        if d.n_rows == 0:
            return QPResult(x0, np.zeros(0), QPStatus.OPTIMAL, 0, 0.0, 0)
        finite = np.isfinite(gamma)
        g = np.where(finite, gamma * d.d, np.inf)
        wv = np.ascontiguousarray(-(d.R @ x0) if w is None else np.asarray(w, dtype=float))
        if warm_start is not None:
            ws = np.asarray(warm_start, dtype=float)
            if ws.shape != (d.n_rows,):
                raise ValueError(
                    f"Parameter warm_start has shape {ws.shape} but should be ({d.n_rows},)")
            warm = np.nonzero(ws > 0)[0].astype(np.int64)
        else:
            warm = np.zeros(0, dtype=np.int64)
        tol = gi_tolerance(wv, g[finite])
        s0 = np.where(finite, g - np.where(finite, d.Ms @ x0, 0.0), np.inf)
        code, it, q = gi_solve(self._G, self._Hs, g, wv, s0, warm, warm.size, tol,
                               self.max_iter, self._xi, self._lam, self._wsf, self._wsi)
        x = scipy.linalg.solve_triangular(d.R, self._xi, check_finite=False)
        lam = self._lam * d.d
        viol = d.violation(x, gamma)
        if code == GI_INFEASIBLE:
            status = QPStatus.INFEASIBLE
        elif code == DASET_NUMERICAL:
            status = QPStatus.NUMERICAL_ERROR
        elif code != GI_OPTIMAL:
            status = QPStatus.ITERATION_LIMIT
        else:
            scale = 1.0 + (float(np.abs(gamma[np.isfinite(gamma)]).max())
                           if np.isfinite(gamma).any() else 0.0)
            ok = viol <= self.feasibility_tol * scale
            status = QPStatus.OPTIMAL if ok else QPStatus.NUMERICAL_ERROR
        return QPResult(x, lam, status, it, viol, q)


def gi_tolerance(w: FloatArray, g: FloatArray) -> float:
    """Violation tolerance of the active-set method (E-norm units, relative to the data)."""
    return float(exact_tolerance(float(np.abs(w).max(initial=0.0)),
                                 float(np.abs(g).max(initial=0.0))))
