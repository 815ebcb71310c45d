"""Hildreth's quadratic programming procedure (seed paper eqs. 35-37; Hildreth 1957).

Dual coordinate ascent on ``max_{lam >= 0} -1/2 lam^T H lam - lam^T K`` with
``H = M E^-1 M^T`` and ``K = gamma + M E^-1 F``; the primal point is
``x = -E^-1 (F + M^T lam)``. Unlike the public copies of Wang's ``QPhild`` this one

* returns the unconstrained minimiser only when it is feasible,
* warm-starts from given multipliers (the previous control step's),
* stops on a test of optimality and feasibility, not on the size of the last step,
* reports ``ITERATION_LIMIT`` when the sweep cap is hit, and ``INFEASIBLE`` when the
  multipliers grow along a Farkas direction (confirmed by an NNLS certificate),
* optionally (``polish=True``, the default) finishes, after 1, 2, 4, 8, ... sweeps, with a
  primal active-set method on the dual started from Hildreth's multipliers (see
  :func:`polish_active_set`): Hildreth predicts the active set, a few small linear solves
  make the answer exact. Hildreth's slow tail on nearly parallel rows (bounds at
  consecutive instants) is cut short; ``polish=False`` gives the plain method.

Convergence test (rows scaled so that ``H`` has a unit diagonal, ``s = gamma - M x``):
``max(0, -s) <= tol_E`` and ``sum(lam |s|) + max(lam) sum(max(0, -s)) <= tol_E^2``, where
``tol_E = tol * sqrt(lambda_min(E))``. The left-hand side of the second test estimates
``||x - x*||_E^2`` (it is exact for feasible ``x`` with ``lam = lam*``), so at convergence
``||x - x*||_2`` is about ``tol`` or less.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from .._validation import FloatArray, as_int
from ._setup import DenseQPData
from .result import QPResult, QPStatus

__all__ = ["HildrethSolver", "hildreth_sweeps"]


def hildreth_sweeps(Hs: FloatArray, s: FloatArray, lam: FloatArray, max_sweeps: int,
                    tol_E: float, infeas_ratio: float, offset: int = 0) -> tuple[int, int]:
    """Run Hildreth sweeps in place on scaled data.

    Parameters
    ----------
    Hs : ndarray, shape (n_rows, n_rows)
        Scaled ``H`` (unit diagonal).
    s : ndarray, shape (n_rows,)
        Scaled slacks ``K + Hs @ lam``, updated in place.
    lam : ndarray, shape (n_rows,)
        Scaled multipliers, ``>= 0``, updated in place.
    max_sweeps : int
    tol_E : float
        Convergence tolerance in E-norm units.
    infeas_ratio : float
        Stop and report a suspected infeasibility when the multipliers' direction
        ``y = lam / sum(lam)`` has ``||M^T y||_{E^-1} <= infeas_ratio * (-K^T y)``
        (the caller then seeks a proper certificate). Tested every 25 sweeps.
    offset : int
        Sweeps already done before this call (for the every-25-sweeps schedule).

    Returns
    -------
    (code, sweeps) : tuple of int
        ``code`` 0 = converged, 1 = sweep cap, 2 = infeasibility suspected.
    """
    n = s.shape[0]
    tol2 = tol_E * tol_E
    eps = 2.220446049250313e-16
    k_max = np.max(np.abs(s - Hs @ lam)) if n else 0.0
    h_sum = np.max(np.sum(np.abs(Hs), axis=1)) if n else 0.0
    for sweep in range(1, max_sweeps + 1):
        for i in range(n):
            new = lam[i] - s[i]
            if new < 0.0:
                new = 0.0
            delta = new - lam[i]
            if delta != 0.0:
                lam[i] = new
                s += Hs[:, i] * delta
        lam_max = 0.0
        for i in range(n):
            if lam[i] > lam_max:
                lam_max = lam[i]
        # Slack errors below this floor are rounding noise of the incremental updates.
        floor = 64.0 * eps * (k_max + lam_max * h_sum)
        viol = 0.0
        sum_viol = 0.0
        comp = 0.0
        for i in range(n):
            si = s[i]
            if si < -floor:
                sum_viol -= si + floor
                if -si - floor > viol:
                    viol = -si - floor
            a = abs(si) - floor
            if a > 0.0:
                comp += lam[i] * a
        if floor <= tol_E and viol <= tol_E and comp + lam_max * sum_viol <= tol2:
            return 0, sweep
        if (sweep + offset) % 25 == 0:
            total = lam.sum()
            if total > 0.0:
                y = lam / total
                Ky = y @ s - y @ (Hs @ lam)  # K^T y  with  K = s - Hs lam
                yHy = y @ (Hs @ y)
                if Ky < 0.0 and np.sqrt(max(yHy, 0.0)) <= infeas_ratio * (-Ky):
                    return 2, sweep
    return 1, max_sweeps


class HildrethSolver:
    """Hildreth's method for ``min 1/2 x^T E x + F^T x  s.t.  M x <= gamma``.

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
    polish : bool
        Try the exact multipliers of the current active rows between sweep chunks
        (default true); see the module notes.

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
                 polish: bool = True) -> None:
        self.data = DenseQPData(E, M)
        self.max_sweeps = as_int("max_sweeps", max_sweeps, minimum=1)
        for name, v in (("tol", tol), ("infeasibility_ratio", infeasibility_ratio)):
            if isinstance(v, bool) or not np.isscalar(v) or not np.isfinite(v) or v <= 0:
                raise ValueError(f"Parameter {name} must be a positive finite float, got {v!r}")
        self.tol = float(tol)
        self.infeasibility_ratio = float(infeasibility_ratio)
        self.tol_E = self.tol * np.sqrt(self.data.lam_min_E)
        if not isinstance(polish, bool):
            raise TypeError(f"Parameter polish must be a bool, got {polish!r}")
        self.polish = polish

    def solve(self, F: FloatArray, gamma: FloatArray, *,
              warm_start: FloatArray | None = None) -> QPResult:
        """Solve for one right-hand side.

        Parameters
        ----------
        F : ndarray, shape (n,)
        gamma : ndarray, shape (n_rows,)
            ``+inf`` entries are inactive rows.
        warm_start : ndarray, shape (n_rows,), optional
            Multipliers to start from (e.g. the previous result's ``multipliers``).
        """
        d = self.data
        F, gamma = d.check_rhs(F, gamma)
        x0 = -d.E_inv @ F
        if d.n_rows == 0:
            return QPResult(x0, np.zeros(0), QPStatus.OPTIMAL, 0, 0.0, 0)
        gs = np.where(np.isfinite(gamma), gamma, 1e300) * d.d
        s = gs - d.Ms @ x0
        if s.min() >= -self.tol_E:
            return QPResult(x0, np.zeros(d.n_rows), QPStatus.OPTIMAL, 0,
                            _violation(d, x0, gamma), 0)
        lam = np.zeros(d.n_rows)
        if warm_start is not None:
            w = np.asarray(warm_start, dtype=float)
            if w.shape != (d.n_rows,):
                raise ValueError(
                    f"Parameter warm_start has shape {w.shape} but should be ({d.n_rows},)")
            lam = np.maximum(np.nan_to_num(w / d.d, nan=0.0, posinf=0.0), 0.0)
            lam[~np.isfinite(gamma)] = 0.0
            s = s + d.Hs @ lam
        done = 0
        chunk = 1
        K = s - d.Hs @ lam
        while True:
            budget = min(chunk, self.max_sweeps - done) if self.polish else (
                self.max_sweeps - done)
            code, sweeps = hildreth_sweeps(d.Hs, s, lam, budget, self.tol_E, _SUSPECT_RATIO,
                                           done)
            done += sweeps
            if code == 0:
                status = QPStatus.OPTIMAL
                break
            if self.polish and code == 1:
                lam_p = polish_active_set(d.Hs, K, lam, self.tol_E)
                if lam_p is not None:
                    lam = lam_p
                    status = QPStatus.OPTIMAL
                    break
                chunk *= 2
                if done < self.max_sweeps:
                    continue
            if farkas_certificate(d, s - d.Hs @ lam, lam, self.infeasibility_ratio):
                status = QPStatus.INFEASIBLE
                break
            if code == 1 or done >= self.max_sweeps:
                status = QPStatus.ITERATION_LIMIT
                break
        x = x0 - d.Ps @ lam
        return QPResult(x, lam * d.d, status, done, _violation(d, x, gamma),
                        int(np.count_nonzero(lam)))


_SUSPECT_RATIO = 1e-2


def polish_active_set(Hs: FloatArray, K: FloatArray, lam: FloatArray, tol_E: float,
                      max_iter: int | None = None) -> FloatArray | None:
    """Finish from Hildreth's multipliers with a primal active-set method on the dual.

    The dual ``min 1/2 lam^T Hs lam + K^T lam, lam >= 0`` is a bound-constrained QP. Starting
    from the (feasible) ``lam``, with free set ``F = {lam_i > 0}``: solve ``Hs_FF lam_F = -K_F``;
    if that leaves the orthant, step to the first bound it hits and drop that index; else
    add the row with the most negative slack ``(K + Hs lam)_i`` and repeat. Each step lowers
    the dual objective, so the method terminates; its answer is accepted only when it passes
    the same KKT test as the sweeps, so it never reports a wrong optimum. Returns the new
    multipliers, or ``None`` (then Hildreth's sweeps go on).
    """
    n = K.shape[0]
    lam = lam.copy()
    if not (lam > 0).any():
        return None
    lam[lam < 1e-6 * lam.max()] = 0.0  # any lam >= 0 is a valid start; prune the dust
    free = lam > 0
    eps64 = 64 * np.finfo(float).eps
    kmax = float(np.abs(K).max())
    for _ in range(max_iter if max_iter is not None else 3 * n + 10):
        idx = np.nonzero(free)[0]
        HF = Hs[np.ix_(idx, idx)]
        try:
            sol = np.linalg.solve(HF, -K[idx])
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(HF, -K[idx], rcond=None)[0]
        if not np.isfinite(sol).all():
            return None
        neg = sol < 0
        if neg.any():
            cur = lam[idx]
            ratios = cur[neg] / (cur[neg] - sol[neg])
            k = int(np.argmin(ratios))
            alpha = float(ratios[k])
            lam[idx] = cur + alpha * (sol - cur)
            hit = idx[np.nonzero(neg)[0][k]]
            lam[hit] = 0.0
            lam[lam < 0] = 0.0
            free = lam > 0
            if not free.any():
                return None
            continue
        lam[idx] = sol
        lam[~free] = 0.0
        s = K + Hs[:, idx] @ sol
        out_of = ~free
        j = int(np.argmin(np.where(out_of, s, np.inf))) if out_of.any() else -1
        floor = eps64 * (kmax + float(np.abs(sol).max(initial=0.0)) * idx.size)
        if j < 0 or s[j] >= -floor:
            viol = np.maximum(-s - floor, 0.0)
            comp = float(sol @ np.maximum(np.abs(s[idx]) - floor, 0.0))
            lmax = float(sol.max(initial=0.0))
            if (floor <= tol_E and viol.max() <= tol_E
                    and comp + lmax * float(viol.sum()) <= tol_E * tol_E):
                return lam
            return None
        free[j] = True
        lam[j] = 0.0  # enters the free set at zero; the next solve moves it
    return None


def farkas_certificate(d: DenseQPData, K: FloatArray, lam: FloatArray, ratio: float) -> bool:
    """Whether the rows that carry multipliers prove the constraints infeasible.

    Seeks ``y >= 0``, ``sum(y) = 1`` on the support of ``lam`` minimising ``||M^T y||_{E^-1}``
    (one NNLS), and accepts it when ``||M^T y||_{E^-1} <= ratio * (-K^T y)``: then no point
    within E-distance ``1/ratio`` of the unconstrained minimiser is feasible.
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
    return Ky < 0 and float(np.linalg.norm(G.T @ y)) <= ratio * (-Ky)


def _violation(d: DenseQPData, x: FloatArray, gamma: FloatArray) -> float:
    if d.n_rows == 0:
        return 0.0
    return float(max(0.0, np.max(d.M @ x - gamma)))
