"""Goldfarb-Idnani dual active-set method on the whitened QP (numba-compatible).

With ``E = R^T R`` and ``xi = R z`` the QP ``min 1/2 z^T E z + F^T z  s.t.  M z <= gamma``
becomes ``min 1/2 ||xi||^2 + w^T xi  s.t.  G xi <= g`` with ``w = R^-T F``,
``G = diag(d) M R^-1`` (unit rows) and ``g = diag(d) gamma``. The Hessian is the identity,
so the method of Goldfarb and Idnani (Math. Programming 27, 1983) needs only a QR
factorisation ``N_A = Q R_A`` of the active constraint normals, updated by Givens rotations
when a constraint enters or leaves. It starts from the unconstrained minimiser ``xi = -w``,
adds violated constraints one at a time (rows in ``warm`` first, then the most violated),
and keeps the multipliers non-negative by partial steps that drop constraints; linearly
dependent constraints take a pure dual step. It terminates finitely with the exact optimum
or a proof of infeasibility (no dual step direction can reduce the violation).

Working with the orthogonal factor in the primal space (rather than a Cholesky factor of the
Gram matrix ``G_A G_A^T``, which squares its conditioning) keeps the answer accurate when
active rows are nearly parallel -- as bounds at consecutive instants of a smooth Laguerre
basis are.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit_fast, njit_fast_inner
from .spec import DASET_NUMERICAL, DOUBLE, GI_INFEASIBLE, GI_MAX_ITER, GI_OPTIMAL

__all__ = ["GI_INFEASIBLE", "GI_MAX_ITER", "GI_OPTIMAL", "gi_solve", "gi_workspace",
           "gi_workspace_sizes"]

_DEP_TOL = DOUBLE.gi_dep
_RATIO_TOL = DOUBLE.gi_ratio
_IMPLIED = 2
"""``in_A`` of a row implied by the active rows (dependent on them, its violation their
rounding): not a candidate until a constraint leaves the active set."""


@njit_fast_inner
def _add(QT: np.ndarray, R: np.ndarray, q: int, d: np.ndarray) -> None:
    """Append the column with ``Q^T n_p = d`` to the factorisation (in place; ``QT = Q^T``)."""
    n = QT.shape[0]
    for j in range(n - 1, q, -1):
        if d[j] == 0.0:
            continue
        a = d[j - 1]
        b = d[j]
        h = np.hypot(a, b)
        c = a / h
        s = b / h
        d[j - 1] = h
        d[j] = 0.0
        for i in range(n):
            x = QT[j - 1, i]
            y = QT[j, i]
            QT[j - 1, i] = c * x + s * y
            QT[j, i] = -s * x + c * y
    for i in range(q + 1):
        R[i, q] = d[i]


@njit_fast_inner
def _drop(QT: np.ndarray, R: np.ndarray, q: int, k: int) -> None:
    """Remove active column ``k`` of ``R`` (``q`` active) and re-triangularise (in place)."""
    n = QT.shape[0]
    for col in range(k, q - 1):
        for i in range(q):
            R[i, col] = R[i, col + 1]
    for i in range(q):
        R[i, q - 1] = 0.0
    for j in range(k, q - 1):
        a = R[j, j]
        b = R[j + 1, j]
        if b == 0.0:
            continue
        h = np.hypot(a, b)
        c = a / h
        s = b / h
        for col in range(j, q - 1):
            x = R[j, col]
            y = R[j + 1, col]
            R[j, col] = c * x + s * y
            R[j + 1, col] = -s * x + c * y
        R[j + 1, j] = 0.0
        for i in range(n):
            x = QT[j, i]
            y = QT[j + 1, i]
            QT[j, i] = c * x + s * y
            QT[j + 1, i] = -s * x + c * y


def gi_workspace_sizes(n: int, m: int) -> tuple[int, int]:
    """Lengths ``(n_float, n_int)`` of :func:`gi_solve`'s work buffers for ``n`` variables
    and ``m`` rows."""
    return 2 * n * n + 4 * n + 1, n + 1 + m


def gi_workspace(n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Preallocated work buffers of :func:`gi_solve` for ``n`` variables and ``m`` rows."""
    nf, ni = gi_workspace_sizes(n, m)
    return np.zeros(nf), np.zeros(ni, dtype=np.int64)


@njit_fast
def gi_solve(G: np.ndarray, Hs: np.ndarray, g: np.ndarray, w: np.ndarray, s: np.ndarray,
             warm: np.ndarray, n_warm: int, tol: float, max_iter: int, xi: np.ndarray,
             lam: np.ndarray, wsf: np.ndarray, wsi: np.ndarray) -> tuple[int, int, int]:
    """Solve ``min 1/2 ||xi||^2 + w^T xi  s.t.  G xi <= g``.

    Parameters
    ----------
    G : ndarray, shape (m, n)
        Unit-norm constraint rows.
    Hs : ndarray, shape (m, m)
        ``G G^T``; used to update the slacks in ``O(m |A|)`` per step instead of ``O(m n)``.
    g : ndarray, shape (m,)
        Right-hand sides (``+inf`` rows are ignored).
    w : ndarray, shape (n,)
    s : ndarray, shape (m,)
        On entry the slacks ``g - G xi`` of ``xi = -w``; updated in place. Before declaring
        optimality they are recomputed from ``xi`` directly.
    warm : ndarray of int, shape (>= n_warm,)
        Rows to try first, in order (e.g. the previous active set).
    tol : float
        A row counts as violated when ``G_i xi - g_i > tol``.
    max_iter : int
        Cap on steps.
    xi, lam : ndarray
        Outputs: the solution (n,) and the multipliers per row (m,).
    wsf, wsi : ndarray
        Work buffers from :func:`gi_workspace` (no allocation here).

    Returns
    -------
    (code, iterations, n_active)
        ``code``: 0 optimal, 2 infeasible, 3 iteration limit, 4 numerical (a violation
        that was the rounding of the active rows, found after dual steps for it).
    """
    m, n = G.shape
    QT = wsf[:n * n].reshape((n, n))  # Q^T: rows are the columns of Q (contiguous updates)
    R = wsf[n * n:2 * n * n].reshape((n, n))
    o = 2 * n * n
    u = wsf[o:o + n + 1]
    d = wsf[o + n + 1:o + 2 * n + 1]
    z = wsf[o + 2 * n + 1:o + 3 * n + 1]
    r = wsf[o + 3 * n + 1:o + 4 * n + 1]
    A = wsi[:n + 1]
    in_A = wsi[n + 1:n + 1 + m]
    for i in range(n):
        for j in range(n):
            QT[i, j] = 0.0
            R[i, j] = 0.0
        QT[i, i] = 1.0
    for i in range(n + 1):
        u[i] = 0.0
        A[i] = -1
    for i in range(m):
        in_A[i] = 0
    for i in range(n):
        xi[i] = -w[i]
    q = int(np.int64(0))  # int64 from the start: a literal 0 compiles _add twice (jit notes)
    it = 0
    code = GI_MAX_ITER
    wi = 0
    while it < max_iter:
        p = -1
        sp = 0.0
        while wi < n_warm and p < 0:
            i = warm[wi]
            wi += 1
            if in_A[i] != 0 or not np.isfinite(g[i]):
                continue
            if s[i] < -tol:
                p = i
                sp = s[i]
        if p < 0:
            worst = -tol
            for i in range(m):
                if in_A[i] == 0 and s[i] < worst and np.isfinite(g[i]):
                    worst = s[i]
                    p = i
            if p < 0:
                # confirm on slacks recomputed from xi (the updates accumulate rounding)
                for i in range(m):
                    if np.isfinite(g[i]):
                        v = g[i]
                        for j in range(n):
                            v -= G[i, j] * xi[j]
                        s[i] = v
                        if in_A[i] == 0 and v < worst:
                            worst = v
                            p = i
                if p < 0:
                    code = GI_OPTIMAL
                    break
            sp = worst
        # Confirm the violation on the slack recomputed from xi (O(n)): the updated slacks
        # carry the rounding of every step, which grows with the multipliers. At a
        # degenerate vertex (equal bounds: a row and its opposite both binding, through
        # nearly dependent rows with large multipliers) it exceeds tol, and a row dependent
        # on the active ones, violated by that rounding only, was certified infeasible.
        v = g[p]
        for j in range(n):
            v -= G[p, j] * xi[j]
        if v >= -tol:
            s[p] = v
            continue
        # GI form: n_p^T xi >= b_p with n_p = -G_p; sp = n_p^T xi - b_p < 0
        up = 0.0
        while True:
            it += 1
            for i in range(n):
                v = 0.0
                for j in range(n):
                    v -= QT[i, j] * G[p, j]
                d[i] = v
            zz = 0.0
            for i in range(q, n):
                zz += d[i] * d[i]
            for i in range(n):
                z[i] = 0.0
            for j in range(q, n):
                dj = d[j]
                for i in range(n):
                    z[i] += QT[j, i] * dj
            for i in range(q - 1, -1, -1):
                v = d[i]
                for j in range(i + 1, q):
                    v -= R[i, j] * r[j]
                r[i] = v / R[i, i]
            dependent = zz <= _DEP_TOL
            rmin = 0.0  # a pure dual step ignores the rounding of r (gi_ratio)
            if dependent:
                for j in range(q):
                    rmin = max(rmin, abs(r[j]))
                rmin *= _RATIO_TOL
            t1 = np.inf
            k = int(np.int64(-1))
            for j in range(q):
                if r[j] > rmin:
                    tj = u[j] / r[j]
                    if tj < t1:
                        t1 = tj
                        k = j
            t2 = np.inf if dependent else -sp / zz
            t = t1 if t1 < t2 else t2
            if not np.isfinite(t):
                # p depends on the active rows (n_p = N_A r) and no multiplier limits the dual
                # step. [1; -r] proves infeasibility if p stays violated when the active rows
                # hold with equality: g_p - sum_j r_j g_A(j) < -tol. Otherwise those rows imply
                # p and its violation is their rounding (equal bounds: p is the opposite of an
                # active row): p is set aside until a constraint leaves.
                c = g[p]
                for j in range(q):
                    c -= r[j] * g[A[j]]
                if c < -tol:
                    code = GI_INFEASIBLE
                    break
                if up > 0.0:  # dual steps were taken for a row that is not violated
                    code = DASET_NUMERICAL
                    break
                in_A[p] = _IMPLIED
                break
            if not dependent:
                for i in range(n):
                    xi[i] += t * z[i]
                sp += t * zz
                # s -= t G z with G z = -Hs[:, p] + Hs[:, A] r (rows: Hs is symmetric)
                for i in range(m):
                    s[i] += t * Hs[p, i]
                for j in range(q):
                    c = t * r[j]
                    row = A[j]
                    for i in range(m):
                        s[i] -= c * Hs[row, i]
            for j in range(q):
                u[j] -= t * r[j]
            up += t
            if t == t2:  # full step: p becomes active
                _add(QT, R, q, d)
                A[q] = p
                u[q] = up
                in_A[p] = 1
                q += 1
                break
            in_A[A[k]] = 0  # partial step: drop constraint k
            for i in range(m):  # the rows it implied are candidates again
                if in_A[i] == _IMPLIED:
                    in_A[i] = 0
            _drop(QT, R, q, k)
            for j in range(k, q - 1):
                A[j] = A[j + 1]
                u[j] = u[j + 1]
            q -= 1
            A[q] = -1
            u[q] = 0.0
            if it >= max_iter:
                break
        if code in (GI_INFEASIBLE, DASET_NUMERICAL):
            break
    for i in range(m):
        lam[i] = 0.0
    for j in range(q):
        lam[A[j]] = u[j] if u[j] > 0.0 else 0.0
    return code, it, q
